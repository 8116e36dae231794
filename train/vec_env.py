"""The native vector env (``hexapod_env.envs.vector_env``) as a stable-baselines3 ``VecEnv``.

``train.train`` uses it whenever ``n_envs > 1``: all envs step in one process, in one
``mujoco.rollout`` call over every core, instead of one subprocess per env. Seeds are per
env as with SB3's own vector envs (``seed(s)`` → env ``i`` gets ``s + i`` at the next
reset); the autoreset is SB3's: a finished env is reset in the same step, with its last
observation in ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` set when
the episode ran out of time. ``info["episode"]`` (return ``r``, length ``l``, time ``t``)
comes at the end of every episode, as SB3's ``Monitor`` writes it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

#: Per-env info keys copied from the vector env's info into SB3's per-env dicts.
INFO_KEYS = (
    "reward_velocity",
    "reward_yaw",
    "reward_energy",
    "reward_stability",
    "reward_fall",
    "gait",
    "command",
    "velocity",
    "energy",
    "distance",
    "cost_of_transport",
    "sim_diverged",
)


def episode_info(ret: float, length: int, t0: float) -> dict[str, Any]:
    """``info["episode"]`` of an episode that ended now, as SB3's ``Monitor`` writes it: the
    return rounded to 6 decimals, the length, and the time since ``t0`` (``time.monotonic``)."""
    return {"r": round(float(ret), 6), "l": int(length), "t": round(time.monotonic() - t0, 6)}


class NativeVecEnv(VecEnv):
    """``n_envs`` envs of ``env_id`` in one native vector env (``gymnasium.make_vec``)."""

    def __init__(
        self,
        env_id: str,
        n_envs: int,
        env_kwargs: dict[str, Any] | None = None,
        num_threads: int | None = None,
    ) -> None:
        import hexapod_env  # noqa: F401  (registers the env)

        kwargs = dict(env_kwargs or {})
        if num_threads is not None:
            kwargs["num_threads"] = num_threads
        self.venv = gym.make_vec(
            env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs
        )
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: npt.NDArray[np.float64] | None = None
        self._returns = np.zeros(n_envs)
        self._lengths = np.zeros(n_envs, dtype=np.int64)
        self._t0 = time.monotonic()

    def reset(self) -> VecEnvObs:
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, _ = self.venv.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async first"
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            d: dict[str, Any] = {k: info[k][i] for k in INFO_KEYS}
            if dones[i]:
                d["terminal_observation"] = info["final_obs"][i]
                d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                d["episode"] = episode_info(self._returns[i], self._lengths[i], self._t0)
                self._returns[i] = 0.0
                self._lengths[i] = 0
            infos.append(d)
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"cannot set {attr_name!r} on the envs of a native vector env")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"the envs of a native vector env have no method {method_name!r}")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        # Episode statistics come from this adapter, as SB3's Monitor would give them.
        from stable_baselines3.common.monitor import Monitor

        return [wrapper_class is Monitor for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self.venv.render()]
