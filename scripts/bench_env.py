"""HexapodCPG-v0 speed: env.step against the same number of bare mj_step calls, and
steps per second for one and two workers (gymnasium AsyncVectorEnv, SB3 SubprocVecEnv).

The bare steps replay the very physics the env ran: the same start state and the same
servo set-points (recorded during the env steps), so contacts and solver work are equal and
the difference is the env's own cost. Env and bare steps alternate in short blocks, so a
slow spell of the machine hits both; the script reports the median overhead over blocks.
(Stepping on from the final pose with a frozen control would measure a robot standing
still: cheaper physics, a flattering baseline.)

    .venv/bin/python scripts/bench_env.py [--steps 300] [--block 10]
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
    p.add_argument("--block", type=int, default=10, help="env steps per interleaved block")
    a = p.parse_args()
    env = HexapodCPGEnv()
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(5):
        env.step(action)
    m, d = env.model, env.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.empty(mujoco.mj_stateSize(m, spec))
    end = np.empty_like(start)
    recorded: list[np.ndarray] = []
    advance = env._advance_rollout

    def recording(setpoints: np.ndarray) -> tuple[float, bool]:
        recorded.append(setpoints)
        return advance(setpoints)

    env._advance_rollout = recording  # type: ignore[method-assign]
    # Interleaved blocks: `block` env steps, then the same physics bare from the same start
    # state, so both see the same moment of this (noisy, shared) machine. The bare replay
    # ends in the env's end state bit for bit (checked), and the env carries on from there.
    t_env, t_bare = [], []
    for _ in range(a.steps // a.block):
        mujoco.mj_getState(m, d, start, spec)
        recorded.clear()
        t0 = time.perf_counter()
        for _ in range(a.block):
            env.step(action)
        t_env.append((time.perf_counter() - t0) / a.block)
        mujoco.mj_getState(m, d, end, spec)
        ctrl = np.concatenate(recorded)
        mujoco.mj_setState(m, d, start, spec)
        t0 = time.perf_counter()
        for row in ctrl:
            d.ctrl[:] = row
            mujoco.mj_step(m, d)
        t_bare.append((time.perf_counter() - t0) / a.block)
        mujoco.mj_getState(m, d, start, spec)
        assert np.array_equal(start, end), "the bare replay left the env's physics"
    n = env.ticks * env.substeps
    ratio = np.array(t_env) / np.array(t_bare) - 1
    q1, med, q3 = np.percentile(100 * ratio, [25, 50, 75])
    total = 100 * (sum(t_env) / sum(t_bare) - 1)
    print(
        f"env.step {1e3 * float(np.median(t_env)):.3f} ms vs {n} bare mj_step "
        f"{1e3 * float(np.median(t_bare)):.3f} ms (medians of {len(t_env)} blocks of "
        f"{a.block}): overhead median {med:.1f} % (quartiles {q1:.1f}, {q3:.1f}; "
        f"all blocks {total:.1f} %), {1 / float(np.median(t_env)):.0f} env steps/s"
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
