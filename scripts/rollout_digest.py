"""A seeded rollout of the simulated env, digested: the check that a refactor changes no
number. Run it on the code before and after; equal digests mean equal observations,
rewards, terminations and info values, bit for bit.

    .venv/bin/python scripts/rollout_digest.py [--steps N] [--out results/rollout_digest]
        [--npz FILE.npz]

Four configurations, each a native vector env of 4 envs seeded 0-3 for N steps (default
300, with automatic resets) under uniform random actions from a fixed stream: the default
env; rough ground with domain randomisation, command latency and an observation delay; a
leg that fails mid-episode with pushes and the IMU block; and fitted servo parameters
whose set-points go through the speed limit, the backlash and the delay.

Prints each configuration's SHA-256 digest and writes them to ``OUT/rollout_digest.json``
with ``OUT/manifest.json``. ``rollout_digest.md`` beside them is written by hand: it
compares the digests of two commits. A smoke run, ``--steps 2``, takes seconds.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hexapod_env  # noqa: F401  (registers the env)
from hexapod_env.manifest import Manifest

#: Envs per configuration, seeded 0 ..= ENVS - 1.
ENVS = 4

CONFIGS: dict[str, dict[str, Any]] = {
    "default": {},
    "rough_randomised": {
        "terrain": "rough",
        "friction_range": [0.6, 1.0],
        "mass_scale_range": [0.9, 1.1],
        "servo_gain_range": [0.8, 1.2],
        "latency_ticks_range": [0, 1],
        "observation_delay_ticks": 1,
    },
    "leg_failure_imu": {
        "failed_legs": (1,),
        "failure_time_s": 2.0,
        "push_impulse": 1.0,
        "push_time_range": [1.0, 3.0],
        "use_imu": True,
        "max_episode_s": 6.0,
    },
    "servo_filter": {
        "servo_params": {
            "kp_nm_rad": 12.0,
            "max_speed_rad_s": 4.0,
            "backlash_rad": 0.01,
            "delay_s": 0.005,
        },
    },
}


def rollout(kwargs: dict[str, Any], steps: int) -> dict[str, np.ndarray]:
    venv = gym.make_vec("HexapodCPG-v0", num_envs=ENVS, **kwargs)
    rng = np.random.default_rng(12345)
    obs, info = venv.reset(seed=0)
    rows: dict[str, list[np.ndarray]] = {"obs": [obs], "reward": [], "terminated": []}
    rows.update({"truncated": [], "velocity": [], "energy": []})
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, venv.action_space.shape)
        obs, reward, terminated, truncated, info = venv.step(action)
        rows["obs"].append(obs)
        rows["reward"].append(reward)
        rows["terminated"].append(terminated)
        rows["truncated"].append(truncated)
        rows["velocity"].append(info["velocity"])
        rows["energy"].append(info["energy"])
    venv.close()
    return {k: np.asarray(v) for k, v in rows.items()}


def digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        h.update(k.encode())
        h.update(np.ascontiguousarray(arrays[k]).tobytes())
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=300, help="steps per configuration (default 300)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/rollout_digest"),
        help="output folder: rollout_digest.json, manifest.json (default results/rollout_digest)",
    )
    p.add_argument("--npz", type=Path, help="also write every array to this .npz")
    a = p.parse_args(argv)
    if a.steps < 1:
        p.error(f"--steps = {a.steps}: must be at least 1")
    if a.out.suffix == ".npz":
        p.error(f"--out {a.out}: --out is the output folder now; the arrays go to --npz FILE")
    man = Manifest.start(seeds=list(range(ENVS)), producer="rollout_digest")
    saved: dict[str, np.ndarray] = {}
    digests: dict[str, str] = {}
    for name, kwargs in CONFIGS.items():
        arrays = rollout(kwargs, a.steps)
        digests[name] = digest(arrays)
        print(f"{name}: {digests[name]}")
        saved.update({f"{name}/{k}": v for k, v in arrays.items()})
    if a.npz is not None:
        np.savez_compressed(a.npz, **saved)  # type: ignore[arg-type]
    doc = {"commit": man.commit, "steps": a.steps, "envs": ENVS, "digests": digests}
    man.publish(a.out, "rollout_digest", doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
