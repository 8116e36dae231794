"""Train a gait-selection policy: ``python -m train.train --algo ppo --preset quick``.

Writes a run folder (layout in ``train/runs.py``): the resolved config, the final and the
best model with their VecNormalize statistics, the warm-started model before RL, checkpoints,
tensorboard logs and, last, ``evaluation.json``. Every file is written atomically and the
folder is locked while training (``train/durable.py``), so a kill at any moment leaves whole
files: ``--resume`` continues from the newest checkpoint that loads. Seeds:
``--seed`` is a training seed, the evaluations during training run on validation seeds
(``train/seeds.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

from train import seeds
from train.cluster import ClusterError  # imports no Ray (only its functions do)
from train.config import ConfigError, algo_kwargs, cli_overrides, resolve
from train.durable import (
    PARTIAL_SUFFIX,
    DiskFull,
    FolderLocked,
    RunLock,
    atomic_save,
    atomic_write_text,
    remove_partials,
)
from train.runs import (
    RunError,
    checkpoint_files,
    load_vecnormalize,
    newest_checkpoint,
    read_config,
)

ENV_ID = "HexapodCPG-v0"


def _vec(env_id: str, kwargs: dict[str, Any], n: int, seed: int) -> Any:
    """The training envs: the native vector env (train/vec_env.py, every core in one
    process) for more than one env, SB3's DummyVecEnv for one."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    if n > 1:
        from train.vec_env import NativeVecEnv

        venv: Any = NativeVecEnv(env_id, n, kwargs)
    else:

        def thunk() -> Any:
            from stable_baselines3.common.monitor import Monitor

            import hexapod_env  # noqa: F401  (registers the env)

            return Monitor(gym.make(env_id, **kwargs))

        venv = DummyVecEnv([thunk])
    venv.seed(seed)
    return venv


def _eval_vec(env_id: str, kwargs: dict[str, Any], episodes: int) -> Any:
    """The evaluation env: one env of the native vector env per evaluation episode, so that
    an evaluation's episodes step together on every core. ``restart()`` (called before every
    evaluation) seeds env ``i``'s next episode with the validation block's ``i``-th seed, so
    every evaluation meets the same episodes and "best" compares like with like; each env
    computes what a single env reset with its seed computes, bit for bit
    (``tests/test_vector_env.py``)."""
    from train.vec_env import NativeVecEnv

    first = seeds.take(seeds.EVAL_DURING_TRAINING, episodes)[0]

    class EvalVecEnv(NativeVecEnv):
        def restart(self) -> None:
            self.seed(first)  # env i: first + i, the block's i-th seed

    venv = EvalVecEnv(env_id, episodes, kwargs)
    venv.restart()
    return venv


# ---- env actors on a Ray cluster (train/ray_vec_env.py; needs the cluster extra) ----
def _ray_vec(env_id: str, kwargs: dict[str, Any], workers: dict[str, int], seed: int) -> Any:
    """The training envs in ``workers["workers"]`` Ray actors of ``workers["envs_per_worker"]``
    envs each (the cluster of ``RAY_ADDRESS``, else one started here)."""
    from train.cluster import ENV_PACKAGES, check_nodes, connect
    from train.ray_vec_env import RayVecEnv

    connect(None)
    check_nodes(ENV_PACKAGES)
    venv = RayVecEnv(env_id, workers["workers"], workers["envs_per_worker"], kwargs)
    print(
        f"env workers: {venv.num_workers} x {venv.envs_per_worker} envs on nodes "
        f"{', '.join(n[:8] for n in venv.node_ids)}",
        flush=True,
    )
    venv.seed(seed)
    return venv


def _check_env_workers(env_workers: int | None, envs_per_worker: int | None) -> dict[str, int]:
    """``--env-workers K --envs-per-worker M``: both or neither, each in range."""
    from train.ray_vec_env import MAX_ENVS_PER_WORKER, MAX_WORKERS

    if (env_workers is None) != (envs_per_worker is None):
        raise ConfigError("--env-workers and --envs-per-worker go together: give both")
    for name, v, top in (
        ("--env-workers", env_workers, MAX_WORKERS),
        ("--envs-per-worker", envs_per_worker, MAX_ENVS_PER_WORKER),
    ):
        if not 1 <= int(v or 0) <= top:
            raise ConfigError(f"{name} = {v} is out of range: allowed 1 ..= {top}")
    return {"workers": int(env_workers or 0), "envs_per_worker": int(envs_per_worker or 0)}


# ---- end of the env actors ----


def _resolved_spec(cfg: dict[str, Any]) -> str:
    """The pipeline spec (hexapod_core::spec) the run's env resolves to: the run folder
    carries it, and the exported policy file with it."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv(**dict(cfg["hyperparams"].get("env_kwargs") or {}))
    return env.batch.spec_toml


#: What a run folder holds besides its config and spec: removed by ``--overwrite``, and by a
#: resume that finds no complete checkpoint (it starts the run afresh from its config).
RUN_OUTPUTS = (
    "model.zip",
    "vecnormalize.pkl",
    "best_model.zip",
    "best_vecnormalize.pkl",
    "warm_start_model.zip",
    "warm_start_vecnormalize.pkl",
    "evaluation.json",
    "checkpoints",
    "eval",
    "tb",
)


def _clear_outputs(out: Path) -> None:
    for name in RUN_OUTPUTS:
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink(missing_ok=True)


def _save_pair(model: Any, venv: Any, model_file: Path, stats_file: Path) -> None:
    """A model and its statistics, each written atomically: the statistics first, so that a
    model file never stands without the statistics it was saved with."""
    atomic_save(stats_file, lambda tmp: venv.save(str(tmp)))
    atomic_save(model_file, lambda tmp: model.save(tmp))


def train(
    algo: str,
    preset: str,
    seed: int,
    out: Path,
    resume: bool = False,
    overrides: dict[str, Any] | None = None,
    progress: bool = True,
    env_workers: int | None = None,
    envs_per_worker: int | None = None,
    overwrite: bool = False,
) -> Path:
    """Trains into the run folder ``out`` while holding its lock (train/durable.py).

    A fresh training refuses a folder that already holds a run unless ``overwrite``; a resume
    continues from the newest checkpoint that loads, skipping (and naming) damaged ones, and
    starts afresh from the folder's config when none is left.
    """
    out = Path(out)
    try:
        with RunLock(out):
            stale = remove_partials(out)
            if stale:
                print(f"removed {len(stale)} partial file(s) of a killed writer", flush=True)
            return _train_locked(
                algo,
                preset,
                seed,
                out,
                resume,
                overrides,
                progress,
                env_workers,
                envs_per_worker,
                overwrite,
            )
    except FolderLocked as e:
        raise RunError(str(e)) from None
    except DiskFull as e:
        newest = newest_checkpoint(out)
        where = f"{newest[1]} ({newest[0]} env steps)" if newest else "none yet"
        raise RunError(
            f"{e.strerror}; the newest complete checkpoint: {where}. Free space, then --resume"
        ) from None


def _train_locked(
    algo: str,
    preset: str,
    seed: int,
    out: Path,
    resume: bool,
    overrides: dict[str, Any] | None,
    progress: bool,
    env_workers: int | None,
    envs_per_worker: int | None,
    overwrite: bool,
) -> Path:
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        EvalCallback,
    )
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.manifest import source_state
    from train.warm_start import warm_start

    torch.set_num_threads(1)
    t_setup = time.monotonic()
    # Wall time per phase [s] (evaluation.json's phases_s; scripts/bench_train.py reads it):
    # set-up, warm start, collection (env steps, policy inference, the adapter), PPO
    # updates, evaluations during training, checkpoints, and the final saves.
    phases = dict.fromkeys(
        ("setup", "warm_start", "collect", "update", "eval", "checkpoint", "final"), 0.0
    )
    commit, dirty = source_state()
    workers = None
    if env_workers is not None or envs_per_worker is not None:
        workers = _check_env_workers(env_workers, envs_per_worker)
        overrides = {**(overrides or {}), "n_envs": workers["workers"] * workers["envs_per_worker"]}
    checkpoint = None
    if resume:
        cfg = read_config(out)
        workers = workers or cfg.get("env_workers")
        checkpoint = newest_checkpoint(out)
        if checkpoint is None:
            print(
                f"{out}: no complete checkpoint; starting the run afresh from its config",
                flush=True,
            )
            _clear_outputs(out)
            resume = False
        else:
            for why in checkpoint[3]:
                print(f"skipped a damaged checkpoint: {why}", flush=True)
    else:
        if (out / "config.yml").exists() and not overwrite:
            state = "finished" if (out / "evaluation.json").exists() else "unfinished"
            raise RunError(
                f"{out}: holds a {state} run already; --resume continues it, --overwrite "
                "replaces it"
            )
        cfg = resolve(algo, ENV_ID, preset, seed, overrides)
        if workers:
            cfg["env_workers"] = workers  # the training envs live in Ray actors
        _clear_outputs(out)
        atomic_write_text(out / "spec.toml", _resolved_spec(cfg))
        # The config last: a folder with a config is a run (a resume needs only the config).
        atomic_write_text(out / "config.yml", yaml.safe_dump(cfg, sort_keys=False))
    hp = cfg["hyperparams"]
    env_kwargs = dict(hp.get("env_kwargs") or {})
    n_envs = int(hp["n_envs"])
    seed = int(cfg["seed"])
    seeds.check_training_seed(seed, n_envs)
    cls = {"ppo": PPO, "sac": SAC}[cfg["algo"]]
    if workers:
        venv = _ray_vec(cfg["env_id"], env_kwargs, workers, seed)
    else:
        venv = _vec(cfg["env_id"], env_kwargs, n_envs, seed)
    norm = dict(hp.get("normalize") or {})
    eval_episodes = int(hp.get("eval_episodes", 5))
    eval_env = VecNormalize(
        _eval_vec(cfg["env_id"], env_kwargs, eval_episodes),
        training=False,
        norm_reward=False,
        norm_obs=norm.get("norm_obs", True),
        clip_obs=norm.get("clip_obs", 10.0),
    )
    t0 = time.monotonic()
    phases["setup"] = t0 - t_setup
    warm: dict[str, float] = {}
    if checkpoint is not None:
        done_steps, model_file, stats, _ = checkpoint
        print(f"resuming from {model_file} ({done_steps} env steps)", flush=True)
        vn = load_vecnormalize(stats)
        vn.set_venv(venv)
        venv = vn
        model = cls.load(model_file, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
    else:
        venv = VecNormalize(venv, **norm)
        model = cls(
            env=venv,
            seed=seed,
            device="cpu",
            tensorboard_log=str(out / "tb"),
            verbose=0,
            **algo_kwargs(hp),
        )
        done_steps = 0
        ws = hp.get("warm_start")
        if ws:
            t_ws = time.monotonic()
            warm = warm_start(model, venv, env_kwargs, seed=seed, **ws)
            phases["warm_start"] = time.monotonic() - t_ws
            print(f"warm start from {ws['baseline']}: {warm}", flush=True)
            # The behaviour-cloned policy before RL: the report's warm-start-only row.
            _save_pair(
                model, venv, out / "warm_start_model.zip", out / "warm_start_vecnormalize.pkl"
            )

    class SaveOnBest(BaseCallback):
        def _on_step(self) -> bool:
            _save_pair(model, venv, out / "best_model.zip", out / "best_vecnormalize.pkl")
            return True

    class DurableCheckpoint(BaseCallback):
        """CheckpointCallback's files (model_N_steps.zip, model_vecnormalize_N_steps.pkl),
        each written atomically, the statistics first: a checkpoint's model file exists only
        once both are whole."""

        def __init__(self, save_freq: int) -> None:
            super().__init__()
            self.save_freq = save_freq

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                t = time.monotonic()
                (out / "checkpoints").mkdir(exist_ok=True)
                _save_pair(model, venv, *checkpoint_files(out, self.num_timesteps))
                phases["checkpoint"] += time.monotonic() - t
            return True

    class SeededEval(EvalCallback):
        """EvalCallback on the same seeded episodes every time; the starting policy (the
        warm start) is evaluated first, so the best model is never worse than it."""

        def _init_callback(self) -> None:
            super()._init_callback()
            # EvalCallback rewrites its log in place; it writes a partial file here instead,
            # which _on_step renames over the log once whole.
            self.log_path = str(out / "eval" / f".evaluations{PARTIAL_SUFFIX}.npz")

        def _on_training_start(self) -> None:
            super()._on_training_start()
            log = out / "eval" / "evaluations.npz"
            if resume and log.exists():
                # Continue the log and the best score instead of starting them afresh, so a
                # resumed run neither forgets its evaluations nor replaces a better model. The
                # evaluations after the checkpoint are dropped (they are made again); the best
                # score keeps them, as best_model.zip does.
                import numpy as np

                try:
                    d = np.load(log)
                    t = [int(x) for x in d["timesteps"]]
                    results, lengths = d["results"], d["ep_lengths"]
                except Exception as e:  # noqa: BLE001 - a damaged log: start it afresh
                    print(f"{log}: not readable ({e}); the evaluation log restarts", flush=True)
                    return
                keep = [i for i, x in enumerate(t) if x <= done_steps]
                self.evaluations_timesteps = [t[i] for i in keep]
                self.evaluations_results = [list(results[i]) for i in keep]
                self.evaluations_length = [list(lengths[i]) for i in keep]
                if len(results):
                    self.best_mean_reward = float(np.max(np.mean(results, axis=1)))
            elif not resume:
                self._evaluate_now()

        def _evaluate_now(self) -> None:
            freq, self.eval_freq, calls = self.eval_freq, 1, self.n_calls
            self.n_calls = 0
            self._on_step()
            self.eval_freq, self.n_calls = freq, calls

        def _on_step(self) -> bool:
            t = time.monotonic()
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.venv.restart()
            go_on = super()._on_step()
            partial = Path(str(self.log_path))
            if partial.exists():
                atomic_save(out / "eval" / "evaluations.npz", partial.rename)
            phases["eval"] += time.monotonic() - t
            return go_on

    class PhaseClock(BaseCallback):
        """Splits model.learn's wall time into collection (rollout start to end, less the
        evaluations and checkpoints inside it) and updates (the rest). Reads the clock only."""

        def __init__(self) -> None:
            super().__init__()
            self.start = self.rollout = self.inside = 0.0

        def _on_training_start(self) -> None:
            self.start = time.monotonic()

        def _on_rollout_start(self) -> None:
            self.rollout = time.monotonic()
            self.inside = phases["eval"] + phases["checkpoint"]

        def _on_rollout_end(self) -> None:
            inside = phases["eval"] + phases["checkpoint"] - self.inside
            phases["collect"] += time.monotonic() - self.rollout - inside

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            learn = time.monotonic() - self.start
            phases["update"] = learn - phases["collect"] - phases["eval"] - phases["checkpoint"]

    callbacks = CallbackList(
        [
            PhaseClock(),  # first: its clock starts before the first evaluation
            SeededEval(
                eval_env,
                callback_on_new_best=SaveOnBest(),
                log_path=str(out / "eval"),
                eval_freq=max(int(hp.get("eval_freq", 20000)) // n_envs, 1),
                n_eval_episodes=eval_episodes,
                deterministic=True,
                verbose=0,
            ),
            DurableCheckpoint(max(int(hp.get("checkpoint_freq", 50000)) // n_envs, 1)),
        ]
    )
    remaining = int(hp["total_timesteps"]) - done_steps
    if remaining > 0:
        model.learn(
            remaining,
            callback=callbacks,
            progress_bar=progress,
            reset_num_timesteps=not resume,
            tb_log_name=cfg["algo"],
        )
    t_final = time.monotonic()
    _save_pair(model, venv, out / "model.zip", out / "vecnormalize.pkl")
    if not (out / "best_model.zip").exists():
        _save_pair(model, venv, out / "best_model.zip", out / "best_vecnormalize.pkl")
    evaluation = _own_evaluation(out)
    evaluation.update(
        warm_start=warm,
        timesteps=int(model.num_timesteps),
        wall_time_s=round(time.monotonic() - t0, 1),
        phases_s={
            **{k: round(v, 4) for k, v in phases.items()},
            "final": round(time.monotonic() - t_final, 4),
        },
        cpus=os.cpu_count(),
        # The code it was trained with: the commit at the start, and whether the tree
        # differed from it.
        commit=commit,
        dirty=dirty,
        load_average_end=[round(x, 2) for x in os.getloadavg()],
    )
    # Last: a run folder with an evaluation.json is a finished run.
    atomic_write_text(out / "evaluation.json", json.dumps(evaluation, indent=2))
    venv.close()
    eval_env.close()
    return out


def _own_evaluation(out: Path) -> dict[str, Any]:
    import numpy as np

    log = out / "eval" / "evaluations.npz"
    if not log.exists():
        return {"evaluations": []}
    d = np.load(log)
    rows = [
        {"timesteps": int(t), "mean_return": float(r.mean()), "std_return": float(r.std())}
        for t, r in zip(d["timesteps"], d["results"], strict=True)
    ]
    best = max(rows, key=lambda r: r["mean_return"]) if rows else None
    return {"evaluations": rows, "best": best}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m train.train", description=__doc__)
    p.add_argument("--algo", default="ppo", choices=["ppo", "sac"])
    p.add_argument("--preset", default="quick", help="a preset of train/hyperparams/ALGO.yml")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, help="run folder (default runs/ALGO_PRESET_sSEED)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue --out from its newest complete checkpoint (afresh from its config if none)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace the run --out holds, if it holds one"
    )
    p.add_argument("--timesteps", type=int, help="override total_timesteps")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=YAML",
        help="override a hyperparameter, e.g. --set n_envs=1",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--env-workers",
        type=int,
        metavar="K",
        help="collect in K Ray actors (train/ray_vec_env.py; the cluster of RAY_ADDRESS, "
        "else a Ray started here); n_envs becomes K x M",
    )
    p.add_argument("--envs-per-worker", type=int, metavar="M", help="envs in each env actor")
    a = p.parse_args(argv)
    out = a.out or Path("runs") / f"{a.algo}_{a.preset}_s{a.seed}"
    try:
        overrides = cli_overrides(a.set, a.timesteps)
    except ValueError as e:
        p.error(str(e))
    try:
        run = train(
            a.algo,
            a.preset,
            a.seed,
            out,
            a.resume,
            overrides,
            not a.no_progress,
            a.env_workers,
            a.envs_per_worker,
            a.overwrite,
        )
    except (ConfigError, RunError, seeds.SeedError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ClusterError as e:  # Ray missing, nodes that differ, an env actor lost for good
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"run written to {run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
