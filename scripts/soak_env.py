"""The simulated env under hostile actions, and its memory over a long run.

    .venv/bin/python scripts/soak_env.py [--steps 100000] [--out results/soak_env]

Steps the native vector env (16 envs, the robust preset's options: rough ground,
randomisation, payload, pushes, random leg failures) for ``--steps`` env steps with hostile
actions: most batches mix values far outside [-1, 1] (up to ±1e300), exact bounds and zeros,
and every 50th batch is malformed (NaN or inf in one env's action, another shape, a
non-numeric dtype), which must raise ``ValueError`` and leave every env as it was: a twin
vector env steps every good batch and no bad one, and the two must stay equal bit for bit.
Counts any other exception, non-finite observation or reward, diverged simulation and
MuJoCo warning, and samples the resident set every 5000 env steps; the growth is taken
after a warm-up of the first 10 000 env steps. Writes ``OUT/soak_env.json`` and
``OUT/manifest.json``; a smoke run, ``--steps 800`` (50 batches: one malformed, no
resident-set sample), takes seconds.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from hexapod_env.envs.vector_env import HexapodCPGVectorEnv
from hexapod_env.manifest import Manifest

N = 16
KWARGS = {
    "terrain": "rough",
    "friction_range": (0.4, 1.0),
    "mass_scale_range": (0.9, 1.1),
    "servo_gain_range": (0.8, 1.2),
    "latency_ticks_range": (0, 2),
    "payload_fraction": (0.0, 0.6),
    "push_impulse": 0.3,
    "push_time_range": (2.0, 15.0),
    "random_failure_prob": 0.5,
}
WARM_UP = 10_000
SAMPLE_EVERY = 5_000


def rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def hostile(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(-1.5, 1.5, (N, 19))
    mask = rng.random((N, 19))
    a[mask < 0.1] = rng.choice([1e300, -1e300, 1e3, -1e3, 1.0, -1.0, 0.0, 1e-300], size=1)[0]
    return a


def malformed(rng: np.random.Generator, k: int) -> object:
    good = rng.uniform(-1, 1, (N, 19))
    kind = k % 5
    if kind == 0:
        good[rng.integers(N), rng.integers(19)] = np.nan
        return good
    if kind == 1:
        good[rng.integers(N), rng.integers(19)] = -np.inf
        return good
    if kind == 2:
        return good[:, :9]
    if kind == 3:
        return good.astype(complex)
    return np.array([["x"] * 19] * N)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--steps", type=int, default=100_000, help="env steps, all envs together (default 1e5)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/soak_env"),
        help="output folder: soak_env.json, manifest.json (default results/soak_env)",
    )
    a = p.parse_args()
    if a.steps < 1:
        p.error(f"--steps = {a.steps}: must be at least 1")
    man = Manifest.start(seeds=[0], producer="soak_env")
    commit = man.commit  # at the start: the code that runs
    venv = HexapodCPGVectorEnv(N, **KWARGS)
    twin = HexapodCPGVectorEnv(N, **KWARGS)
    venv.reset(seed=0)
    twin.reset(seed=0)
    rng = np.random.default_rng(0)
    counts = {
        "env_steps": 0,
        "batches": 0,
        "refused_as_valueerror": 0,
        "bad_input_changed_state": 0,
        "other_exceptions": 0,
        "non_finite_obs_or_reward": 0,
        "sim_diverged": 0,
        "episodes_ended": 0,
    }
    rss: list[tuple[int, int]] = []
    t0 = time.perf_counter()
    k = 0
    while counts["env_steps"] < a.steps:
        k += 1
        if k % 50 == 0:
            try:
                venv.step(malformed(rng, k // 50))
            except ValueError:
                counts["refused_as_valueerror"] += 1
            except Exception:  # noqa: BLE001  (counted: the soak must report it, not die)
                counts["other_exceptions"] += 1
        act = hostile(rng)
        try:
            obs, r, term, trunc, info = venv.step(act)
            # The twin sees every good batch and no bad one: the two stay equal bit for bit.
            o2, r2, *_ = twin.step(act)
            if obs.tobytes() != o2.tobytes() or r.tobytes() != r2.tobytes():
                counts["bad_input_changed_state"] += 1
        except Exception:  # noqa: BLE001
            counts["other_exceptions"] += 1
            continue
        counts["batches"] += 1
        counts["env_steps"] += N
        if not (np.isfinite(obs).all() and np.isfinite(r).all()):
            counts["non_finite_obs_or_reward"] += 1
        counts["sim_diverged"] += int(np.sum(info["sim_diverged"]))
        counts["episodes_ended"] += int(np.sum(term | trunc))
        if counts["env_steps"] % SAMPLE_EVERY < N:
            rss.append((counts["env_steps"], rss_kib()))
    after = [kib for steps, kib in rss if steps >= WARM_UP]
    growth = (max(after) - after[0]) / after[0] if len(after) > 1 else 0.0
    warnings = sum(int(d.warning.number.sum()) for d in venv.batch._scratch + twin.batch._scratch)
    result = {
        "commit": commit,
        "command": f".venv/bin/python scripts/soak_env.py --steps {a.steps}",
        **counts,
        "mujoco_warnings": warnings,
        "wall_s": round(time.perf_counter() - t0, 1),
        "rss_kib": rss,
        "rss_growth_after_warm_up": growth,
    }
    man.publish(a.out, "soak_env", result)
    print(json.dumps({k: v for k, v in result.items() if k != "rss_kib"}, indent=2))


if __name__ == "__main__":
    main()
