"""The body of an env actor of ``train/ray_vec_env.py``: a native vector env of M envs
(``gymnasium.make_vec``) on whichever node Ray places it.

It needs only what the env needs (``hexapod_env``, Gymnasium, NumPy, MuJoCo), not
stable-baselines3 or torch: a node that only collects experience does not train. Ray makes
this class an actor in ``train/ray_vec_env.py``; nothing here imports Ray.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

#: What ``step`` returns: observations, rewards, terminations, truncations, the per-env info
#: arrays named in ``info_keys`` and, per env, the finished episode's last observation or None.
StepResult = tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.bool_],
    npt.NDArray[np.bool_],
    dict[str, Any],
    list[npt.NDArray[np.float64] | None],
]


class EnvActor:
    """``num_envs`` envs of ``env_id`` in one native vector env, with ``num_threads`` rollout
    threads (the actor's CPUs)."""

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        env_kwargs: dict[str, Any],
        num_threads: int,
        info_keys: tuple[str, ...],
    ) -> None:
        import hexapod_env  # noqa: F401  (registers the env in this process)

        self.venv = gym.make_vec(
            env_id,
            num_envs=num_envs,
            vectorization_mode="vector_entry_point",
            num_threads=num_threads,
            **env_kwargs,
        )
        self.info_keys = info_keys

    def node_id(self) -> str:
        """The Ray node this actor runs on."""
        import ray

        return str(ray.get_runtime_context().get_node_id())

    def spaces(self) -> tuple[gym.Space, gym.Space]:  # type: ignore[type-arg]
        return self.venv.single_observation_space, self.venv.single_action_space

    def reset(self, seeds: list[int | None] | None) -> npt.NDArray[np.float64]:
        obs, _ = self.venv.reset(seed=seeds)
        return np.asarray(obs)

    def step(self, actions: npt.NDArray[np.float32]) -> StepResult:
        obs, rewards, terminated, truncated, info = self.venv.step(actions)
        infos = {k: info[k] for k in self.info_keys}
        finals: list[npt.NDArray[np.float64] | None] = [None] * len(rewards)
        if "final_obs" in info:
            for i in np.flatnonzero(info["_final_obs"]):
                finals[int(i)] = info["final_obs"][i]
        return obs, rewards, terminated, truncated, infos, finals

    def legs_out(self) -> list[tuple[int, ...]]:
        return list(self.venv.unwrapped.legs_out())  # type: ignore[attr-defined]

    def get_attr(self, name: str) -> Any:
        return getattr(self.venv, name)

    def render(self) -> npt.NDArray[np.uint8] | None:
        return self.venv.render()  # type: ignore[return-value]

    def close(self) -> None:
        self.venv.close()
