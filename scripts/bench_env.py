"""HexapodCPG-v0 speed: env.step against the same number of bare mj_step calls, and
steps per second for one and two workers (gymnasium AsyncVectorEnv, SB3 SubprocVecEnv).

The bare steps replay the very physics the env ran: the same start state and the same
servo set-points (recorded during the env steps), so contacts and solver work are equal and
the difference is the env's own cost. (Stepping on from the final pose with a frozen control
would measure a robot standing still: cheaper physics, a flattering baseline.)

    .venv/bin/python scripts/bench_env.py [--steps 300]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import hexapod_env  # noqa: F401
from hexapod_env.envs.cpg_env import HexapodCPGEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=300)
    a = p.parse_args()
    env = HexapodCPGEnv()
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(5):
        env.step(action)
    m, d = env.model, env.data
    start = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(m, d, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    recorded: list[np.ndarray] = []
    advance = env._advance_rollout

    def recording(setpoints: np.ndarray) -> tuple[float, bool]:
        recorded.append(setpoints)
        return advance(setpoints)

    env._advance_rollout = recording  # type: ignore[method-assign]
    t0 = time.perf_counter()
    for _ in range(a.steps):
        env.step(action)
    t_env = (time.perf_counter() - t0) / a.steps
    ctrl = np.concatenate(recorded)
    n = env.ticks * env.substeps
    mujoco.mj_setState(m, d, start, mujoco.mjtState.mjSTATE_INTEGRATION)
    t0 = time.perf_counter()
    for row in ctrl:
        d.ctrl[:] = row
        mujoco.mj_step(m, d)
    t_bare = (time.perf_counter() - t0) / a.steps
    print(
        f"env.step {t_env * 1e3:.3f} ms vs {n} bare mj_step {t_bare * 1e3:.3f} ms: "
        f"overhead {100 * (t_env / t_bare - 1):.1f} % ({1 / t_env:.0f} env steps/s)"
    )
    shape = env.action_space.shape
    for workers in (1, 2):
        vec = gym.make_vec("HexapodCPG-v0", num_envs=workers, vectorization_mode="async")
        vec.reset(seed=0)
        rate = steps_per_s(vec.step, workers, shape, a.steps)
        print(f"AsyncVectorEnv with {workers} worker(s): {rate:.0f} env steps/s")
        vec.close()
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    for workers in (1, 2):
        sb3 = make_vec_env("HexapodCPG-v0", n_envs=workers, vec_env_cls=SubprocVecEnv, seed=0)
        sb3.reset()
        rate = steps_per_s(sb3.step, workers, shape, a.steps)
        print(f"SubprocVecEnv with {workers} worker(s): {rate:.0f} env steps/s")
        sb3.close()


def steps_per_s(step: Callable[[Any], Any], workers: int, shape: tuple[int, ...], n: int) -> float:
    """Env steps per second of a vector env's ``step``, after 5 warm-up steps."""
    acts = np.zeros((workers, *shape), dtype=np.float32)
    for _ in range(5):
        step(acts)
    t0 = time.perf_counter()
    for _ in range(n):
        step(acts)
    return workers * n / (time.perf_counter() - t0)


if __name__ == "__main__":
    main()
