"""HexapodCPG-v0 throughput: one env, the native vector env, Gymnasium's AsyncVectorEnv and
SB3's SubprocVecEnv, side by side in one run; the native vector env against a bare
``mujoco.rollout`` of the same physics; memory per env.

    .venv/bin/python scripts/bench_env.py [--rounds 7] [--steps 40] [--out results/bench_env]
    .venv/bin/python scripts/bench_env.py --smoke --out DIR   # every configuration, tiny

Every configuration is built once, then measured in ``--rounds`` rounds, each a block of
``--steps`` policy steps per configuration in turn, so that a slow spell of the machine hits
all of them; the table gives the median env steps per second over the rounds. Every env
walks in tripod with the action table's middle values (all actions 0) and resets when its
episode ends.

The bare rollout replays the physics the N = 16 vector env ran in its measured blocks: the
same start states, the same servo set-points, the same models, the same thread count, into
the same output arrays (recorded while the vector env stepped), so the difference is the
vector env's own cost: action decoding, CPG ticks and servo model, reward, observation,
``info`` and Python.

Peak memory per env: the peak resident size of a process that builds the native vector env
of 17 envs and steps it, minus that of a process with one env, over 16 (each in a fresh
interpreter).

Writes ``OUT/bench_env.json`` (every figure, the machine's core count and the commit),
``OUT/bench_env.md`` and ``OUT/manifest.json``. ``--smoke`` checks that every configuration
still builds and steps, in seconds: one round of 2 steps, one warm-up step, one worker for
AsyncVectorEnv and SubprocVecEnv (each SubprocVecEnv worker imports torch), and the peak
memory from 2 envs against 1; its figures mean nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from mujoco import rollout

import hexapod_env  # noqa: F401  (registers the env)
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.vector_env import HexapodCPGVectorEnv
from hexapod_env.manifest import Manifest

Stepper = Callable[[int], None]


def single() -> Stepper:
    env = HexapodCPGEnv()
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape)

    def run(k: int) -> None:
        for _ in range(k):
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    return run


def native(n: int, record: list[Any] | None = None) -> tuple[Stepper, HexapodCPGVectorEnv]:
    venv = HexapodCPGVectorEnv(n)
    venv.reset(seed=0)
    a = np.zeros((n, 19))
    batch = venv.batch
    if record is not None:
        inner = batch._rollout

        class Recording:
            """Keeps the start states and set-points of every rollout call."""

            def rollout(self, models: Any, datas: Any, s0: Any, sp: Any, **kw: Any) -> Any:
                record.append((s0.copy(), sp.copy()))
                return inner.rollout(models, datas, s0, sp, **kw)

        batch._rollout = Recording()  # type: ignore[assignment]

    def run(k: int) -> None:
        for _ in range(k):
            venv.step(a)

    return run, venv


def bare(venv: HexapodCPGVectorEnv, record: list[Any]) -> Stepper:
    """The recorded physics of the vector env, rollout calls only."""
    b = venv.batch
    pool = rollout.Rollout(nthread=len(b._scratch))
    scratch = b._scratch
    states = np.empty_like(b.states)
    pos = [0]

    def run(k: int) -> None:
        for _ in range(k):
            s0, sp = record[pos[0] % len(record)]
            pos[0] += 1
            pool.rollout(
                b.models,
                scratch,
                s0,
                sp,
                skip_checks=True,
                nstep=sp.shape[1],
                initial_warmstart=None,
                state=states,
                sensordata=None,
            )

    return run


def async_env(n: int) -> Stepper:
    venv = gym.make_vec("HexapodCPG-v0", num_envs=n, vectorization_mode="async")
    venv.reset(seed=0)
    a = np.zeros((n, 19), dtype=np.float32)

    def run(k: int) -> None:
        for _ in range(k):
            venv.step(a)

    return run


def subproc(n: int) -> Stepper:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    def make() -> Any:
        import hexapod_env as _registers  # noqa: F401  (in the worker process)

        return gym.make("HexapodCPG-v0")

    venv = SubprocVecEnv([make] * n, start_method="forkserver")
    venv.seed(0)
    venv.reset()
    a = np.zeros((n, 19), dtype=np.float32)

    def run(k: int) -> None:
        for _ in range(k):
            venv.step(a)

    return run


PEAK_RSS = """
import resource, sys, numpy as np
import hexapod_env
from hexapod_env.envs.vector_env import HexapodCPGVectorEnv
n = int(sys.argv[1])
v = HexapodCPGVectorEnv(n); v.reset(seed=0)
for _ in range(20): v.step(np.zeros((n, 19)))
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def peak_rss_kib(n: int) -> int:
    out = subprocess.run(
        [sys.executable, "-c", PEAK_RSS, str(n)], capture_output=True, text=True, check=True
    )
    return int(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--rounds", type=int, default=7, help="interleaved rounds (default 7)")
    p.add_argument("--steps", type=int, default=40, help="policy steps per block (default 40)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/bench_env"),
        help="output folder: bench_env.json, bench_env.md, manifest.json "
        "(default results/bench_env)",
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help="a tiny run of every configuration (module doc); sets --rounds 1 --steps 2",
    )
    a = p.parse_args()
    if a.smoke:
        a.rounds, a.steps = 1, 2
    if a.rounds < 1 or a.steps < 1:
        p.error(f"--rounds = {a.rounds}, --steps = {a.steps}: each must be at least 1")
    warm_up, workers, big = (1, 1, 2) if a.smoke else (5, 2, 17)
    man = Manifest.start(seeds=[0], producer="bench_env")
    # First, while this process is small: Linux keeps the parent's peak RSS across the
    # child's exec, so a child started from a large parent would report the parent's peak.
    rss1, rss_big = peak_rss_kib(1), peak_rss_kib(big)
    record: list[Any] = []
    run16, venv16 = native(16, record)
    w = f"{workers} worker{'s' if workers > 1 else ''}"
    configs: dict[str, tuple[int, Stepper]] = {
        "single env (1 core)": (1, single()),
        "native vector env, N = 2": (2, native(2)[0]),
        "native vector env, N = 8": (8, native(8)[0]),
        "native vector env, N = 16": (16, run16),
        f"AsyncVectorEnv, {w}": (workers, async_env(workers)),
        f"SubprocVecEnv, {w}": (workers, subproc(workers)),
    }
    # Warm up every configuration (first rollouts, page faults, worker start-up), and fill
    # the recording the bare rollout replays.
    for _, run in configs.values():
        run(warm_up)
    record.clear()
    rates: dict[str, list[float]] = {name: [] for name in configs}
    rates["bare rollout of the N = 16 physics"] = []
    bare16: Stepper | None = None
    for r in range(a.rounds):
        for name, (n, run) in configs.items():
            t0 = time.perf_counter()
            run(a.steps)
            rates[name].append(n * a.steps / (time.perf_counter() - t0))
        if bare16 is None:
            bare16 = bare(venv16, record)
        t0 = time.perf_counter()
        bare16(a.steps)
        rates["bare rollout of the N = 16 physics"].append(
            16 * a.steps / (time.perf_counter() - t0)
        )
        print(f"round {r + 1}/{a.rounds} done", flush=True)
    median = {k: float(np.median(v)) for k, v in rates.items()}
    base = median["single env (1 core)"]
    vec16 = median["native vector env, N = 16"]
    bare_rate = median["bare rollout of the N = 16 physics"]
    result = {
        "commit": man.commit,
        "cores": os.cpu_count(),
        "rounds": a.rounds,
        "steps_per_block": a.steps,
        "env_steps_per_s_median": median,
        "env_steps_per_s_all": rates,
        "ratio_to_single_env": {k: v / base for k, v in median.items()},
        "native16_step_cost_over_bare_rollout": bare_rate / vec16,
        "peak_rss_kib": {"1 env": rss1, f"{big} envs": rss_big},
        "peak_memory_per_env_mib": (rss_big - rss1) / (big - 1) / 1024,
    }
    if a.smoke:
        result["smoke"] = True
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "bench_env.json").write_text(json.dumps(result, indent=2) + "\n")
    lines = [
        f"`{' '.join(['.venv/bin/python', 'scripts/bench_env.py', *sys.argv[1:]])}` at commit "
        f"{result['commit']}, {result['cores']} cores; median of {a.rounds} interleaved rounds "
        f"of {a.steps} policy steps each.",
        "",
        "| configuration | env steps/s | × single env |",
        "|---|---|---|",
    ]
    for k, v in median.items():
        lines.append(f"| {k} | {v:.0f} | {v / base:.2f} |")
    lines += [
        "",
        f"Native vector env (N = 16) step cost / bare rollout of the same physics: "
        f"{result['native16_step_cost_over_bare_rollout']:.3f}.",
        f"Peak memory per env: {result['peak_memory_per_env_mib']:.2f} MiB "
        f"(peak RSS {rss1 / 1024:.0f} MiB with 1 env, {rss_big / 1024:.0f} MiB with {big}).",
    ]
    (a.out / "bench_env.md").write_text("\n".join(lines) + "\n")
    man.finish(a.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
