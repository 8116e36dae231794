"""Sweeps on a Ray cluster: ``python -m train.sweep --address auto --algo ppo --preset robust
--seeds 0-4 --out DIR``.

Ray Tune runs each trial as one ``train.train`` run (``train/train.py``) on whichever node has
``--cpus-per-trial`` CPUs free. A trial trains into a folder on its own node, then sends it,
packed, to a collector actor on the head, which unpacks it into ``DIR/runs/NAME/``: the run
folders end up on the head with no shared file system. A trial whose node dies (or that
fails otherwise) is retried up to ``--max-failures`` times, on any node (Tune's
``FailureConfig``). When every trial is done, ``python -m train.evaluate --runs DIR/runs/*``
builds the multi-seed report into ``DIR/report/`` (``--report-args`` passes options to it,
``--no-report`` skips it).

Trials: without ``--search``, one per seed of ``--seeds`` (``0-4``, ``0,3,7`` or both), named
``ALGO_PRESET_sSEED``, all with the preset and the ``--set KEY=YAML`` overrides. With
``--search optuna --trials N --metric M``, Optuna (``ray.tune.search.optuna``) samples the
hyperparameters of ``--space KEY=DIST`` (``loguniform:LO:HI``, ``uniform:LO:HI``,
``randint:LO:HI``, ``choice:A,B,...``) for N trials, each trained on one seed (trial ``i``
on the ``i``-th seed of ``--seeds``, cyclically), named ``ALGO_PRESET_tI_sSEED``, and
maximises M, which is ``best_mean_return`` (the best evaluation during training, on
validation seeds) or ``last_mean_return`` (the final evaluation); the report then covers the
best trial. Nothing is tuned on test seeds.

``DIR/sweep.json`` lists every trial: its run folder, the node it finished on, how many
times it started, its status and metrics. ``DIR/tune/`` is Tune's experiment state: after an
interruption (Ctrl-C, a lost head process), ``--resume`` continues the sweep; finished trials
are not run again, unfinished and failed ones are started afresh.

Before anything starts, every node's versions are checked against this machine's
(``train/cluster.py``); a node with another version or a missing package is named and the
sweep refused.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import shlex
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from train import seeds
from train.cluster import ADDRESS_HELP, TRAIN_PACKAGES, ClusterError, check_nodes, connect
from train.config import ConfigError, cli_overrides, resolve
from train.trials import METRICS, TRIAL_KEYS, run_name

ENV_ID = "HexapodCPG-v0"
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")
#: The Tune experiment's folder inside ``--out``.
TUNE_NAME = "tune"
#: A hold on trials for tests of a lost node (tests/test_cluster.py): when this environment
#: variable of the nodes names a folder that holds a file ``hold``, a trial that starts writes
#: ``<folder>/<name>.<node id>.held`` and waits, before it trains, until ``hold`` is gone, so
#: that its node can be removed while the trial runs, whatever the speed of the machine.
HOLD_ENV = "HEXAPOD_TRIAL_HOLD"
MAX_TRIALS = 10_000


class SweepError(ValueError):
    """Bad sweep arguments or a sweep folder that cannot be used; names the field."""


# ---------------------------------------------------------------------------- arguments
def parse_seeds(text: str) -> list[int]:
    """``0-4``, ``0,3,7`` or ``0-2,9`` → the seeds, each a training seed (train/seeds.py)."""
    out: list[int] = []
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise SweepError(f"--seeds {text!r}: {part!r} is not N or N-M") from None
        if b < a:
            raise SweepError(f"--seeds {text!r}: {part!r} runs backwards")
        out += range(a, b + 1)
    if len(out) != len(set(out)):
        raise SweepError(f"--seeds {text!r}: a seed is given twice")
    for s in out:
        if s not in seeds.TRAINING:
            raise SweepError(
                f"--seeds: {s} is out of range: training seeds are "
                f"{seeds.TRAINING.start} ..= {seeds.TRAINING.stop - 1} (train/seeds.py)"
            )
    return out


def parse_space(items: list[str]) -> dict[str, tuple[str, list[Any]]]:
    """``KEY=DIST:ARGS`` items → {key: (distribution, arguments)}."""
    space: dict[str, tuple[str, list[Any]]] = {}
    for item in items:
        key, sep, spec = item.partition("=")
        dist, _, args = spec.partition(":")
        if not sep or not key:
            raise SweepError(f"--space {item!r}: expected KEY=DIST:ARGS")
        if dist not in DISTRIBUTIONS:
            raise SweepError(
                f"--space {key}: distribution {dist!r}: expected one of {DISTRIBUTIONS}"
            )
        if dist == "choice":
            values = [yaml.safe_load(v) for v in args.split(",") if v != ""]
            if len(values) < 2:
                raise SweepError(f"--space {key}=choice:{args}: give at least two values")
        else:
            lo_hi = args.split(":")
            try:
                values = [float(v) for v in lo_hi]
            except ValueError:
                raise SweepError(f"--space {key}={spec}: LO:HI must be numbers") from None
            if len(values) != 2 or not (math.isfinite(values[0]) and values[0] < values[1]):
                raise SweepError(f"--space {key}={spec}: expected LO:HI with LO < HI")
            if dist == "loguniform" and values[0] <= 0:
                raise SweepError(f"--space {key}={spec}: loguniform needs 0 < LO")
            if dist == "randint":
                values = [int(values[0]), int(values[1])]
        space[key] = (dist, values)
    return space


def _tune_space(space: dict[str, tuple[str, list[Any]]]) -> dict[str, Any]:
    from ray import tune

    make = {
        "loguniform": lambda v: tune.loguniform(v[0], v[1]),
        "uniform": lambda v: tune.uniform(v[0], v[1]),
        "randint": lambda v: tune.randint(v[0], v[1] + 1),  # HI included
        "choice": lambda v: tune.choice(v),
    }
    return {key: make[dist](values) for key, (dist, values) in space.items()}


def _pack(folder: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        tar.add(folder, arcname=".")
    return buf.getvalue()


class Collector:
    """A Ray actor on the head: unpacks each finished trial's run folder into ``root``."""

    def __init__(self, root: str) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def store(self, name: str, blob: bytes) -> str:
        dest = self.root / name
        part = self.root / f".{name}.partial"
        shutil.rmtree(part, ignore_errors=True)
        part.mkdir()
        with tarfile.open(fileobj=io.BytesIO(blob), mode="r:gz") as tar:
            tar.extractall(part, filter="data")
        if dest.exists():
            shutil.rmtree(dest)
        part.rename(dest)
        return str(dest)


def trial(
    config: dict[str, Any],
    collector: Any = None,
    algo: str = "ppo",
    preset: str = "quick",
    overrides: dict[str, Any] | None = None,
) -> None:
    """One Tune trial: a ``train.train`` run in a folder on this node, sent to the head."""
    import ray
    from ray import tune

    from train.train import train

    node = ray.get_runtime_context().get_node_id()
    name, seed = run_name(algo, preset, config)
    print(f"trial {name} started on node {node}", flush=True)
    _hold(name, node)
    searched = {k: v for k, v in config.items() if k not in TRIAL_KEYS}
    with tempfile.TemporaryDirectory(prefix="hexapod-trial-") as tmp:
        run = Path(tmp) / name
        train(algo, preset, seed, run, overrides={**(overrides or {}), **searched}, progress=False)
        evaluation = json.loads((run / "evaluation.json").read_text())
        dest = ray.get(collector.store.remote(name, _pack(run)))
    rows = evaluation.get("evaluations") or []
    best = evaluation.get("best") or {}
    tune.report(
        {
            "run": name,
            "run_folder": dest,
            "seed": seed,
            "node_id": node,
            "best_mean_return": float(best.get("mean_return", float("nan"))),
            "last_mean_return": float(rows[-1]["mean_return"]) if rows else float("nan"),
            "timesteps": int(evaluation.get("timesteps", 0)),
            "train_wall_time_s": float(evaluation.get("wall_time_s", 0.0)),
        }
    )


def _hold(name: str, node: str) -> None:
    """Waits while ``HOLD_ENV``'s folder holds ``hold``, saying so in ``<name>.<node>.held``."""
    folder = os.environ.get(HOLD_ENV)
    if not folder:
        return
    gate = Path(folder) / "hold"
    if not gate.exists():
        return
    (Path(folder) / f"{name}.{node}.held").write_text("")
    while gate.exists():
        time.sleep(0.05)


# ---------------------------------------------------------------------------- the sweep
def sweep(
    out: Path,
    algo: str,
    preset: str,
    seed_list: list[int],
    overrides: dict[str, Any],
    *,
    address: str = "local",
    search: str | None = None,
    trials: int | None = None,
    metric: str = "best_mean_return",
    space: dict[str, tuple[str, list[Any]]] | None = None,
    cpus_per_trial: int = 1,
    max_failures: int = 3,
    resume: bool = False,
) -> dict[str, Any]:
    """Runs (or with ``resume`` continues) the sweep; returns ``sweep.json``'s content."""
    out = out.resolve()
    exp = out / TUNE_NAME
    if metric not in METRICS:
        raise SweepError(f"--metric = {metric!r}: expected one of {', '.join(METRICS)}")
    if search not in (None, "optuna"):
        raise SweepError(f"--search = {search!r}: expected optuna")
    if search and not space:
        raise SweepError("--search optuna needs at least one --space KEY=DIST:ARGS")
    if space and not search:
        raise SweepError("--space is for --search optuna")
    if search and not (isinstance(trials, int) and 1 <= trials <= MAX_TRIALS):
        raise SweepError(f"--trials = {trials!r} is out of range: allowed 1 ..= {MAX_TRIALS}")
    if not 1 <= cpus_per_trial <= 1024:
        raise SweepError(f"--cpus-per-trial = {cpus_per_trial} is out of range: allowed 1 ..= 1024")
    if not 0 <= max_failures <= 100:
        raise SweepError(f"--max-failures = {max_failures} is out of range: allowed 0 ..= 100")
    # A bad preset or override fails here, before any node works on it.
    resolve(algo, ENV_ID, preset, seed_list[0], {**overrides, **{k: 0 for k in space or {}}})
    ray = connect(address)
    from ray import tune

    if resume:
        if not tune.Tuner.can_restore(str(exp)):
            raise SweepError(f"--resume: {exp} holds no sweep to continue")
    elif exp.exists():
        raise SweepError(f"--out {out} already holds a sweep: --resume continues it")
    check_nodes(TRAIN_PACKAGES)
    out.mkdir(parents=True, exist_ok=True)
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    head = ray.get_runtime_context().get_node_id()
    collector = (
        ray.remote(Collector)
        .options(
            num_cpus=0,
            scheduling_strategy=NodeAffinitySchedulingStrategy(node_id=head, soft=False),
        )
        .remote(str(out / "runs"))
    )
    trainable = tune.with_resources(
        tune.with_parameters(
            trial, collector=collector, algo=algo, preset=preset, overrides=overrides
        ),
        {"cpu": cpus_per_trial},
    )
    from train.sweep_tune import Ledger, SeedCycle

    ledger = Ledger(out / "sweep.json", algo, preset)
    if resume:
        tuner = tune.Tuner.restore(
            str(exp), trainable, resume_unfinished=True, restart_errored=True
        )
    else:
        if search:
            from ray.tune.search.optuna import OptunaSearch

            param_space = _tune_space(space or {})
            optuna = OptunaSearch(metric=metric, mode="max", seed=seed_list[0])
            tune_config = tune.TuneConfig(
                search_alg=SeedCycle(optuna, seed_list), num_samples=int(trials or 0)
            )
        else:
            param_space = {"seed": tune.grid_search(seed_list)}
            tune_config = tune.TuneConfig()
        tuner = tune.Tuner(
            trainable,
            param_space=param_space,
            tune_config=tune_config,
            run_config=tune.RunConfig(
                name=TUNE_NAME,
                storage_path=str(out),
                failure_config=tune.FailureConfig(max_failures=max_failures),
                callbacks=[ledger],
                verbose=0,
            ),
        )
    results = tuner.fit()
    data = json.loads((out / "sweep.json").read_text()) if (out / "sweep.json").is_file() else {}
    data.setdefault("trials", {})
    errors = [str(r.error) for r in results if r.error is not None]
    data.update(
        algo=algo,
        preset=preset,
        seeds=seed_list,
        overrides=overrides,
        search=search,
        metric=metric,
        errors=errors,
    )
    (out / "sweep.json").write_text(json.dumps(data, indent=2, sort_keys=True))
    ray.shutdown()
    return data


def build_report(out: Path, data: dict[str, Any], report_args: list[str]) -> int:
    """``train.evaluate`` over the gathered run folders (the best trial's with a search)."""
    done = {n: t for n, t in data["trials"].items() if t.get("status") == "finished"}
    if not done:
        print("error: no trial finished: no report", file=sys.stderr)
        return 1
    if data.get("search"):
        metric = data["metric"]
        best = max(done, key=lambda n: float(done[n].get(metric, float("-inf"))))
        names = [best]
    else:
        names = sorted(done)
    runs = [str(out / "runs" / n) for n in names]
    cmd = [sys.executable, "-m", "train.evaluate", "--runs", *runs, "--out", str(out / "report")]
    print("report:", shlex.join(["python", *cmd[1:]]), flush=True)
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(_root()), os.environ.get("PYTHONPATH")])),
    }
    return subprocess.run([*cmd, *report_args], env=env, check=False).returncode


def _root() -> Path:
    return Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m train.sweep",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--address", default="local", help=ADDRESS_HELP)
    p.add_argument("--algo", default="ppo", choices=["ppo", "sac"])
    p.add_argument("--preset", default="quick", help="a preset of train/hyperparams/ALGO.yml")
    p.add_argument("--seeds", default="0-4", help="training seeds: 0-4, 0,3,7 or 0-2,9")
    p.add_argument("--out", type=Path, required=True, help="the sweep's folder (on the head)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=YAML")
    p.add_argument("--timesteps", type=int, help="override total_timesteps")
    p.add_argument("--search", choices=["optuna"], help="search hyperparameters with Optuna")
    p.add_argument("--trials", type=int, help="trials of the search")
    p.add_argument("--metric", default="best_mean_return", choices=METRICS)
    p.add_argument(
        "--space", action="append", default=[], metavar="KEY=DIST:ARGS", help="searched key"
    )
    p.add_argument("--cpus-per-trial", type=int, default=1)
    p.add_argument("--max-failures", type=int, default=3, help="retries of a failed trial")
    p.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    p.add_argument("--report-args", default="", help="options for train.evaluate, one string")
    p.add_argument("--no-report", action="store_true", help="no multi-seed report")
    a = p.parse_args(argv)
    try:
        overrides = cli_overrides(a.set, a.timesteps)
    except ValueError as e:
        p.error(str(e))
    try:
        seed_list = parse_seeds(a.seeds)
        data = sweep(
            a.out,
            a.algo,
            a.preset,
            seed_list,
            overrides,
            address=a.address,
            search=a.search,
            trials=a.trials,
            metric=a.metric,
            space=parse_space(a.space),
            cpus_per_trial=a.cpus_per_trial,
            max_failures=a.max_failures,
            resume=a.resume,
        )
    except (SweepError, ConfigError, ClusterError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    failed = data["errors"]
    for err in failed:
        print(f"trial error: {err}", file=sys.stderr)
    print(f"sweep written to {a.out.resolve() / 'sweep.json'}", flush=True)
    expected = a.trials if a.search else len(seed_list)
    finished = sum(t.get("status") == "finished" for t in data["trials"].values())
    if finished < int(expected or 0):
        print(
            f"the sweep stopped with {finished} of {expected} trials finished: the same "
            "command with --resume continues it",
            file=sys.stderr,
        )
        return 1
    rc = 0 if a.no_report else build_report(a.out.resolve(), data, shlex.split(a.report_args))
    return 1 if failed else rc


if __name__ == "__main__":
    sys.exit(main())
