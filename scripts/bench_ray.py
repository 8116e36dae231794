"""Experience collection in Ray actors (``train/ray_vec_env.py``) against the local native
vector env (``train/vec_env.py``) at equal cores, the overhead per step, and the learner's
cost, on this machine; with them, a paper estimate for clusters of 16-core nodes.

    .venv/bin/python scripts/bench_ray.py [--rounds 7] [--steps 40] [--out results/bench_ray]
    .venv/bin/python scripts/bench_ray.py --smoke --out DIR   # every path, tiny

Needs the cluster extra. It starts a Ray instance here (``--address local``: loopback only,
one CPU per core) and measures, through stable-baselines3's ``VecEnv`` interface
(``step_async`` + ``step_wait``, the robust preset's envs, every one walking with all actions 0), in
``--rounds`` rounds of ``--steps`` vector steps per configuration in turn (a slow spell of
the machine hits all of them; the median over the rounds is reported):

- ``local N=16``: the native vector env of 16 envs over every core (the training default);
- ``ray 2x8``: two env actors of 8 envs, one CPU (one rollout thread) each: the same cores;
- ``local N=32`` and ``ray 2x16``: the same with 16 envs per actor, as the estimate's
  actors hold (one Ray call then carries twice the physics), in a phase of their own;
- ``ray 1x16``: one actor of 16 envs with every core, against ``local N=16`` measured beside
  it (a second phase: the actor needs every core), the same work behind one Ray call per
  step, so the difference is the overhead per step;
- ``local N=8, 1 thread``: the rate of one core;
- a bare Ray round trip: an actor that answers a step of 16 envs' arrays at once (no env).

The learner: PPO with the robust preset's hyperparameters (16 envs, 4096 env steps per
update, 10 epochs of batches of 1024, ``target_kl``) learns three rollouts from the local
vector env; per env step, the time of collecting (policy and normalisation included) and the
time of the update, medians over the rollouts after the first.

The estimate for N nodes of 16 cores, one actor of 16 envs per core (the robust preset's
400 000 env steps; SB3 steps, then updates, on one process): per env step, the envs' physics
on ``16 N`` cores at the measured per-core rate of the actors, plus the head's serial work
(SB3's own work per step, measured on envs that cost nothing, and a bare Ray round trip per
actor of 16 envs) and the update. Writes ``OUT/bench_ray.json``, ``OUT/bench_ray.md`` and
``OUT/manifest.json``.

``--smoke`` runs every configuration, the round trip, the learner and the estimate at a tiny
size, to check that they still run: one round of 2 vector steps after one warm-up step, 10
round trips, and a learner of 2 envs, 16 vector steps per rollout, one epoch of one batch;
its figures mean nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from hexapod_env.manifest import Manifest  # noqa: E402
from train import cluster  # noqa: E402

ENV_ID = "HexapodCPG-v0"
NODE_CORES = 16
ROBUST_STEPS = 400_000
#: The learner's hyperparameters in a smoke run (over the robust preset's).
SMOKE_LEARNER = {"n_envs": 2, "n_steps": 16, "batch_size": 32, "n_epochs": 1}


def _stepper(venv: Any) -> Callable[[int], None]:
    a = np.zeros((venv.num_envs, *venv.action_space.shape), dtype=np.float32)
    venv.seed(0)
    venv.reset()

    def run(k: int) -> None:
        for _ in range(k):
            venv.step_async(a)
            venv.step_wait()

    return run


def _rates(
    configs: dict[str, tuple[Callable[[int], None], int]],
    rounds: int,
    steps: int,
    warm_up: int = 3,
) -> Any:
    """Median env steps per second and seconds per vector step of each configuration."""
    times: dict[str, list[float]] = {k: [] for k in configs}
    for run, _ in configs.values():
        run(warm_up)
    for _ in range(rounds):
        for name, (run, _) in configs.items():
            t0 = time.perf_counter()
            run(steps)
            times[name].append((time.perf_counter() - t0) / steps)
    return {
        name: {
            "envs": n,
            "env_steps_per_s": round(n / statistics.median(times[name]), 1),
            "s_per_vector_step": statistics.median(times[name]),
            "rounds_s_per_vector_step": times[name],
        }
        for name, (_, n) in configs.items()
    }


def _null_vec_env(like: Any) -> Any:
    """A VecEnv with ``like``'s spaces and size whose steps cost nothing."""
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class Null(VecEnv):
        def __init__(self) -> None:
            super().__init__(like.num_envs, like.observation_space, like.action_space)
            self.obs = np.zeros((like.num_envs, *like.observation_space.shape))

        def reset(self) -> Any:
            return self.obs.copy()

        def step_async(self, actions: Any) -> None:
            pass

        def step_wait(self) -> Any:
            n = self.num_envs
            return self.obs.copy(), np.zeros(n, np.float32), np.zeros(n, bool), [{}] * n

        def close(self) -> None:
            pass

        def get_attr(self, name: str, indices: Any = None) -> list[Any]:
            return [None] * self.num_envs

        def set_attr(self, name: str, value: Any, indices: Any = None) -> None:
            pass

        def env_method(self, name: str, *args: Any, indices: Any = None, **kw: Any) -> list:
            return []

        def env_is_wrapped(self, wrapper: Any, indices: Any = None) -> list[bool]:
            return [False] * self.num_envs

    return Null()


class _Echo:
    """An actor that answers a step at once with a step's worth of arrays (no env)."""

    def __init__(self, obs_len: int, n: int) -> None:
        from train.vec_env import INFO_KEYS

        self.result = (
            np.zeros((n, obs_len)),
            np.zeros(n),
            np.zeros(n, dtype=bool),
            np.zeros(n, dtype=bool),
            {k: np.zeros(n) for k in INFO_KEYS},
            [None] * n,
        )

    def step(self, actions: Any) -> Any:
        return self.result


def _echo(ray: Any, obs_len: int, n: int, calls: int = 300) -> float:
    """Median seconds of one Ray round trip of a step's actions and answer (no env)."""
    actor = ray.remote(num_cpus=1)(_Echo).remote(obs_len, n)
    a = np.zeros((n, 19), dtype=np.float32)
    ray.get(actor.step.remote(a))
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        ray.get(actor.step.remote(a))
        times.append(time.perf_counter() - t0)
    ray.kill(actor)
    return statistics.median(times)


def _learner(kwargs: dict[str, Any], overrides: dict[str, Any] | None = None) -> dict[str, float]:
    """PPO with the robust preset's hyperparameters (and ``overrides``) on the local vector
    env: collection and update time per env step (medians over the rollouts after the
    first)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from train.config import algo_kwargs, load_hyperparams
    from train.vec_env import NativeVecEnv

    torch.set_num_threads(1)
    hp = {**load_hyperparams("ppo", ENV_ID, "robust"), **(overrides or {})}
    n = int(hp["n_envs"])
    venv = VecNormalize(NativeVecEnv(ENV_ID, n, {**hp["env_kwargs"], **kwargs}), **hp["normalize"])
    model = PPO(env=venv, seed=0, device="cpu", verbose=0, **algo_kwargs(hp))
    marks: list[tuple[str, float]] = []

    class Clock(BaseCallback):
        def _on_rollout_start(self) -> None:
            marks.append(("start", time.perf_counter()))

        def _on_rollout_end(self) -> None:
            marks.append(("end", time.perf_counter()))

        def _on_step(self) -> bool:
            return True

    per_update = n * int(hp["n_steps"])
    model.learn(2 * per_update + 1, callback=Clock())  # three rollouts
    marks.append(("start", time.perf_counter()))  # the last update ends where learn returns
    collect, update = [], []
    for i in range(0, len(marks) - 2, 2):
        (_, s), (_, e), (_, s2) = marks[i], marks[i + 1], marks[i + 2]
        collect.append((e - s) / per_update)
        update.append((s2 - e) / per_update)
    # SB3's own work per step (policy, normalisation, rollout buffer, callbacks): the same
    # model collecting from envs that cost nothing.
    model.set_env(VecNormalize(_null_vec_env(venv), **hp["normalize"]))
    marks.clear()
    model.learn(per_update, callback=Clock(), reset_num_timesteps=False)
    null_collect = (marks[1][1] - marks[0][1]) / per_update
    venv.close()
    return {
        "env_steps_per_update": per_update,
        "collect_s_per_env_step": statistics.median(collect[1:]),
        "update_s_per_env_step": statistics.median(update[1:]),
        "sb3_s_per_env_step": null_collect,
        "rollouts_collect_s_per_env_step": collect,
        "rollouts_update_s_per_env_step": update,
    }


def _estimate(per_core: float, head_s: float, update_s: float) -> list[dict[str, Any]]:
    rows = []
    for nodes in (1, 10, 100):
        physics_s = 1.0 / (nodes * NODE_CORES * per_core)
        step_s = physics_s + head_s + update_s
        rows.append(
            {
                "nodes": nodes,
                "cores": nodes * NODE_CORES,
                "collection_env_steps_per_s": round(1.0 / (physics_s + head_s), 1),
                "training_env_steps_per_s": round(1.0 / step_s, 1),
                "robust_preset_wall_s": round(ROBUST_STEPS * step_s, 1),
                "share_learner": round((head_s + update_s) / step_s, 3),
            }
        )
    return rows


def _busy() -> str:
    load = os.getloadavg()
    return f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--rounds", type=int, default=7, help="rounds per phase (default 7)")
    p.add_argument("--steps", type=int, default=40, help="vector steps per round (default 40)")
    p.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results" / "bench_ray",
        help="output folder: bench_ray.json, bench_ray.md, manifest.json "
        "(default results/bench_ray)",
    )
    p.add_argument("--note", default="", help="a remark recorded with the figures")
    p.add_argument(
        "--smoke",
        action="store_true",
        help="every path at a tiny size (module doc); sets --rounds 1 --steps 2",
    )
    a = p.parse_args(argv)
    if a.smoke:
        a.rounds, a.steps = 1, 2
    if a.rounds < 1 or a.steps < 1:
        p.error(f"--rounds = {a.rounds}, --steps = {a.steps}: each must be at least 1")
    warm_up, echo_calls = (1, 10) if a.smoke else (3, 300)
    man = Manifest.start(seeds=[0], producer="bench_ray")
    cores = os.cpu_count() or 1
    busy = _busy()
    ray = cluster.connect("local")
    from train.config import load_hyperparams
    from train.ray_vec_env import RayVecEnv
    from train.vec_env import NativeVecEnv

    # The robust preset's envs (rough ground, failures, pushes...), as in the estimate.
    kwargs: dict[str, Any] = dict(load_hyperparams("ppo", ENV_ID, "robust")["env_kwargs"])
    per = max(1, 16 // cores)
    spread_name = f"ray {cores}x{per}"
    wide_name = f"ray {cores}x16"
    # Phase 1 at equal cores; phase 2 (the overhead) needs every core for one actor.
    phase1 = {
        "local N=16": NativeVecEnv(ENV_ID, 16, kwargs),
        spread_name: RayVecEnv(ENV_ID, cores, per, kwargs, cpus_per_worker=1),
        "local N=8, 1 thread": NativeVecEnv(ENV_ID, 8, kwargs, num_threads=1),
    }
    rates = _rates(
        {k: (_stepper(v), v.num_envs) for k, v in phase1.items()}, a.rounds, a.steps, warm_up
    )
    for v in phase1.values():
        v.close()
    # The same at 16 envs per actor (its own phase: Ray has one CPU per core for actors).
    wide = {
        f"local N={16 * cores}": NativeVecEnv(ENV_ID, 16 * cores, kwargs),
        wide_name: RayVecEnv(ENV_ID, cores, 16, kwargs, cpus_per_worker=1),
    }
    rates.update(
        _rates({k: (_stepper(v), v.num_envs) for k, v in wide.items()}, a.rounds, a.steps, warm_up)
    )
    for v in wide.values():
        v.close()
    phase2 = {
        "local N=16 (with ray 1x16)": NativeVecEnv(ENV_ID, 16, kwargs),
        "ray 1x16": RayVecEnv(ENV_ID, 1, 16, kwargs, cpus_per_worker=cores),
    }
    rates.update(
        _rates(
            {k: (_stepper(v), v.num_envs) for k, v in phase2.items()}, a.rounds, a.steps, warm_up
        )
    )
    for v in phase2.values():
        v.close()
    echo_s = _echo(ray, phase2["ray 1x16"].observation_space.shape[0], 16, echo_calls)
    ray.shutdown()
    learner = _learner({}, SMOKE_LEARNER if a.smoke else None)

    local = rates["local N=16"]
    spread = rates[spread_name]
    overhead_s = (
        rates["ray 1x16"]["s_per_vector_step"]
        - rates["local N=16 (with ray 1x16)"]["s_per_vector_step"]
    )
    # The estimate's actors hold 16 envs each: their measured rate per core.
    per_core = rates[wide_name]["env_steps_per_s"] / cores
    # The head's serial work per env step: SB3's own (measured on envs that cost nothing)
    # and one bare Ray round trip per actor of 16 envs.
    head_s = learner["sb3_s_per_env_step"] + echo_s / 16
    result = {
        "commit": man.commit,
        "cores": cores,
        "machine": busy + (f"; {a.note}" if a.note else ""),
        "rounds": a.rounds,
        "steps_per_round": a.steps,
        "rates": rates,
        "ray_over_local_at_equal_cores": round(
            spread["env_steps_per_s"] / local["env_steps_per_s"], 3
        ),
        "ray_over_local_16_envs_per_actor": round(
            rates[wide_name]["env_steps_per_s"] / rates[f"local N={16 * cores}"]["env_steps_per_s"],
            3,
        ),
        "overhead_us_per_vector_step": round(overhead_s * 1e6, 1),
        "overhead_us_per_env_step": round(overhead_s * 1e6 / 16, 2),
        "ray_round_trip_us_no_env": round(echo_s * 1e6, 1),
        "actor_env_steps_per_s_per_core": round(per_core, 1),
        "learner": learner,
        "head_us_per_env_step": round(head_s * 1e6, 1),
        # What any number of nodes tends to: the head's serial work and the update alone.
        "head_bound_env_steps_per_s": round(1.0 / (head_s + learner["update_s_per_env_step"]), 1),
        "estimate_16_core_nodes": _estimate(per_core, head_s, learner["update_s_per_env_step"]),
    }
    if a.smoke:
        result["smoke"] = True
    md = _markdown(result, spread_name=spread_name, wide_name=wide_name)
    man.publish(a.out, "bench_ray", result, md)
    print(md)
    return 0


def _markdown(r: dict[str, Any], spread_name: str, wide_name: str) -> str:
    lines = [
        f"# Ray-actor collection (`scripts/bench_ray.py`, commit {r['commit']})",
        "",
        f"{r['cores']} cores; {r['machine']}; medians of {r['rounds']} rounds of "
        f"{r['steps_per_round']} vector steps.",
        "",
        "| configuration | envs | env steps/s |",
        "|---|---|---|",
    ]
    for name, v in r["rates"].items():
        lines.append(f"| {name} | {v['envs']} | {v['env_steps_per_s']:.0f} |")
    ln = r["learner"]
    lines += [
        "",
        f"- {spread_name} / local N=16 (equal cores): **{r['ray_over_local_at_equal_cores']:.3f}**",
        f"- {wide_name} / local N={16 * r['cores']} (equal cores, 16 envs per actor): "
        f"**{r['ray_over_local_16_envs_per_actor']:.3f}**",
        f"- overhead of one Ray call per vector step (ray 1x16 - local N=16): "
        f"{r['overhead_us_per_vector_step']:.0f} µs per step of 16 envs, "
        f"{r['overhead_us_per_env_step']:.1f} µs per env step; a bare Ray round trip of "
        f"a step's arrays (no env): {r['ray_round_trip_us_no_env']:.0f} µs",
        f"- actors' rate per core: {r['actor_env_steps_per_s_per_core']:.0f} env steps/s",
        f"- PPO, robust preset ({ln['env_steps_per_update']} env steps per update): collecting "
        f"{ln['collect_s_per_env_step'] * 1e6:.0f} µs per env step (env, policy, "
        f"normalisation), update {ln['update_s_per_env_step'] * 1e6:.0f} µs per env step; "
        f"SB3's own work (policy, normalisation, buffer; envs that cost nothing) "
        f"{ln['sb3_s_per_env_step'] * 1e6:.0f} µs per env step; the head's serial work per "
        f"env step (that plus a bare Ray round trip per 16 envs): "
        f"{r['head_us_per_env_step']:.0f} µs",
        "",
        "Estimate for nodes of 16 cores (robust preset, 400 000 env steps; collection, then "
        "the update, on one head process; any number of nodes stays below 1 / (head + "
        f"update) = {r['head_bound_env_steps_per_s']:.0f} env steps/s):",
        "",
        "| nodes | cores | collection env steps/s | training env steps/s | robust preset wall "
        "time | head's share |",
        "|---|---|---|---|---|---|",
    ]
    for e in r["estimate_16_core_nodes"]:
        lines.append(
            f"| {e['nodes']} | {e['cores']} | {e['collection_env_steps_per_s']:.0f} | "
            f"{e['training_env_steps_per_s']:.0f} | {e['robust_preset_wall_s'] / 60:.1f} min | "
            f"{e['share_learner']:.0%} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
