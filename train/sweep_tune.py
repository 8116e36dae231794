"""The Tune pieces of a sweep (``train/sweep.py``): the ledger (``sweep.json``, kept by a
Tune callback) and the seed cycle of a search (each suggested trial gets the next seed)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ray import tune
from ray.tune.search import Searcher

from train.trials import METRICS, TRIAL_KEYS, run_name


class Ledger(tune.Callback):  # type: ignore[misc]
    """A Tune callback that keeps ``sweep.json`` (every trial's node, starts, failures and
    status) and prints one line per event. Tune keeps it with the experiment; on a resume it
    reads ``sweep.json`` again, so the counts carry over."""

    def __init__(self, path: Path, algo: str, preset: str) -> None:
        self.path, self.algo, self.preset = path, algo, preset
        self.data: dict[str, Any] = {"trials": {}}

    def __getstate__(self) -> dict[str, Any]:
        return {"path": self.path, "algo": self.algo, "preset": self.preset}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["path"], state["algo"], state["preset"])  # type: ignore[misc]

    def setup(self, **info: Any) -> None:
        if self.path.is_file():
            self.data = json.loads(self.path.read_text())

    def _entry(self, trial: Any) -> tuple[str, dict[str, Any]]:
        name, seed = run_name(self.algo, self.preset, trial.config)
        entry = self.data["trials"].setdefault(
            name, {"seed": seed, "starts": 0, "failures": 0, "status": "pending"}
        )
        entry["trial_id"] = trial.trial_id
        return name, entry

    def _save(self) -> None:
        tmp = self.path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.data, indent=2, sort_keys=True))
        tmp.replace(self.path)

    def on_trial_start(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
        name, entry = self._entry(trial)
        entry["starts"] += 1
        entry["status"] = "running"
        self._save()

    def on_trial_recover(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
        name, entry = self._entry(trial)
        entry["failures"] += 1
        entry["status"] = "retrying"
        print(f"trial {name} failed (failure {entry['failures']}): retrying it", flush=True)
        self._save()

    def on_trial_complete(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
        name, entry = self._entry(trial)
        result = dict(trial.last_result or {})
        entry["status"] = "finished"
        for key in ("run_folder", "node_id", *METRICS, "timesteps", "train_wall_time_s"):
            if key in result:
                entry[key] = result[key]
        entry["params"] = {k: v for k, v in trial.config.items() if k not in TRIAL_KEYS}
        print(
            f"trial {name} finished on node {entry.get('node_id')}: best_mean_return = "
            f"{entry.get('best_mean_return')}",
            flush=True,
        )
        self._save()

    def on_trial_error(self, iteration: int, trials: list[Any], trial: Any, **info: Any) -> None:
        name, entry = self._entry(trial)
        entry["failures"] += 1
        entry["status"] = "error"
        print(f"trial {name} failed for good (failure {entry['failures']})", flush=True)
        self._save()


class SeedCycle(Searcher):  # type: ignore[misc]
    """Wraps a searcher: suggestion ``i`` gets ``trial_index = i`` and the ``i``-th seed of
    ``seeds`` (cyclically) besides the searched keys, which are the searcher's alone."""

    def __init__(self, searcher: Searcher, seeds: list[int]) -> None:
        self.searcher, self.seeds, self.count = searcher, list(seeds), 0
        super().__init__(metric=searcher.metric, mode=searcher.mode)

    def set_search_properties(
        self, metric: str | None, mode: str | None, config: dict[str, Any], **spec: Any
    ) -> bool:
        return bool(self.searcher.set_search_properties(metric, mode, config, **spec))

    def suggest(self, trial_id: str) -> dict[str, Any] | None:
        s = self.searcher.suggest(trial_id)
        if isinstance(s, dict):
            s = {**s, "seed": self.seeds[self.count % len(self.seeds)], "trial_index": self.count}
            self.count += 1
        return s  # type: ignore[no-any-return]

    def on_trial_result(self, trial_id: str, result: dict[str, Any]) -> None:
        self.searcher.on_trial_result(trial_id, result)

    def on_trial_complete(
        self, trial_id: str, result: dict[str, Any] | None = None, error: bool = False
    ) -> None:
        self.searcher.on_trial_complete(trial_id, result=result, error=error)

    # Tune saves a wrapper's state with get_state and the wrapped searcher on its own.
    def get_state(self) -> dict[str, Any]:
        return {"count": self.count, "seeds": list(self.seeds)}

    def set_state(self, state: dict[str, Any]) -> None:
        self.count, self.seeds = int(state["count"]), list(state["seeds"])

    def save(self, checkpoint_path: str) -> None:
        self.searcher.save(checkpoint_path)

    def restore(self, checkpoint_path: str) -> None:
        self.searcher.restore(checkpoint_path)
