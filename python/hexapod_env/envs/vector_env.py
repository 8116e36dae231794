"""The native vector env of ``HexapodCPG-v0``: ``gymnasium.make_vec("HexapodCPG-v0",
num_envs=N)``.

All N envs step in one ``HexapodBatch`` step: one call into the Rust core for the actions,
one ``mujoco.rollout`` call for the N MuJoCo datas (one thread per core, a persistent
thread pool), one call into the core for rewards and observations. Env ``i`` is, bit for
bit, the single ``HexapodCPGEnv`` with the same seed (``hexapod_env.envs.cpg_env``: the same
code path, a batch of one).

Conventions (Gymnasium 1.x):
- autoreset ``SAME_STEP``: an env that terminates or truncates is reset within the same
  ``step``; the returned observation is the new episode's, and ``info["final_obs"]`` /
  ``info["final_info"]`` (masks ``_final_obs`` / ``_final_info``) hold the last one's, as
  stable-baselines3 expects. Rewards, terminations and truncations are the finished step's.
- ``reset(seed=s)`` seeds env ``i`` with ``s + i``; ``seed=[s0, s1, ...]`` seeds each env.
- ``info`` holds arrays with one entry per env, each key with its ``_key`` mask.
- ``render()`` draws env 0.
- A wrong-shaped batch of actions, a non-numeric one, NaN or inf in any env's action raise
  ``ValueError`` naming the env and the entry; then no env's state has changed.
- A diverging simulation ends that env's episode alone (``info["sim_diverged"]``) and resets
  it; the others go on.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from hexapod_env.envs.batch import OBS_BOUND, STATS, HexapodBatch
from hexapod_env.envs.cpg_env import RENDER_HEIGHT, RENDER_WIDTH, Renderer, check_render_mode

Array = npt.NDArray[np.float64]


class HexapodCPGVectorEnv(VectorEnv):
    """N ``HexapodCPG-v0`` envs stepped together (module docstring). Keywords: those of
    ``HexapodCPGEnv``, plus ``num_threads`` (the rollout's threads; default: every core)."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        *,
        num_threads: int | None = None,
        width: int = RENDER_WIDTH,
        height: int = RENDER_HEIGHT,
        **kwargs: Any,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        if num_threads is not None and not (isinstance(num_threads, int) and num_threads >= 1):
            raise ValueError(f"num_threads = {num_threads!r}: expected an integer >= 1")
        self.batch = HexapodBatch(num_envs, num_threads=num_threads, **kwargs)
        b = self.batch
        self.num_envs = b.n
        self.render_mode = render_mode
        self.single_action_space = gym.spaces.Box(
            -1.0, 1.0, shape=(b.action_len,), dtype=np.float32
        )
        self.single_observation_space = gym.spaces.Box(
            -OBS_BOUND, OBS_BOUND, shape=(b.obs_len,), dtype=np.float64
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, b.n)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, b.n)
        self.policy_dt_s = b.policy_dt_s
        self.command_index = b.command_index
        #: The observation's slices, name → (start, stop) (``HexapodCPGEnv``'s).
        self.observation_structure = b.observation_structure
        self.mass = b.mass
        self._renderer = Renderer(render_mode, width, height)
        self._rngs: list[np.random.Generator | None] = [None] * b.n
        self._every = np.ones(b.n, dtype=bool)
        self._every.setflags(write=False)
        self._ready = False

    # ------------------------------------------------------------------ seeding
    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(n)]
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seed has {len(seeds)} entries, expected one per env ({n})")
        return seeds

    def _rng(self, i: int, seed: int | None) -> np.random.Generator:
        """Env ``i``'s random stream: new for a seed, else the running one (as a single
        env's ``np_random``), made from entropy the first time."""
        rng = self._rngs[i]
        if seed is not None or rng is None:
            rng, _ = seeding.np_random(seed)
            self._rngs[i] = rng
        return rng

    # ------------------------------------------------------------------ API
    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Array, dict[str, Any]]:
        seeds = self._seeds(seed)
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        mask = None
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask has shape {mask.shape}, expected ({self.num_envs},)")
        for i in range(self.num_envs):
            if mask is None or mask[i]:
                self.batch.reset_env(i, self._rng(i, seeds[i]))
        self._ready = True
        if self.batch.options.terrain == "rough":
            self._renderer.invalidate()
        every = np.ones(self.num_envs, dtype=bool) if mask is None else mask
        return self.batch.obs.copy(), self._masked(self.batch.infos(reset=True), every)

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[Array, Array, npt.NDArray[np.bool_], npt.NDArray[np.bool_], dict[str, Any]]:
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        b = self.batch
        obs, stats = b.step(actions)
        rewards = stats[:, STATS["reward"]].copy()
        terminated = stats[:, STATS["terminated"]] != 0.0
        truncated = b.truncated() & ~terminated
        infos = self._masked(b.infos(), self._every)
        done = np.flatnonzero(terminated | truncated)
        if done.size:
            final_obs = np.full(self.num_envs, None, dtype=object)
            final_info: dict[str, Any] = {}
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[done] = True
            for key, value in infos.items():
                if not key.startswith("_"):
                    final_info[key] = value.copy()
                    final_info[f"_{key}"] = mask.copy()
            for i in done:
                final_obs[i] = obs[i].copy()
            for i in done:
                b.reset_env(int(i), self._rng(int(i), None))
            if b.options.terrain == "rough" and 0 in done:
                self._renderer.invalidate()
            infos["final_obs"], infos["_final_obs"] = final_obs, mask
            infos["final_info"], infos["_final_info"] = final_info, mask.copy()
        return b.obs.copy(), rewards, terminated, truncated, infos

    @staticmethod
    def _masked(infos: dict[str, Any], mask: npt.NDArray[np.bool_]) -> dict[str, Any]:
        """Gymnasium's vector ``info``: each key with its mask ``_key``."""
        for key in list(infos):
            infos[f"_{key}"] = mask
        return infos

    def legs_out(self) -> list[tuple[int, ...]]:
        """Per env, the legs without torque now (``HexapodBatch.legs_out``; privileged)."""
        return [self.batch.legs_out(i) for i in range(self.num_envs)]

    def render(self) -> npt.NDArray[np.uint8] | None:
        return self._renderer.render(self.batch.models[0], self.batch.data(0))

    def close_extras(self, **kwargs: Any) -> None:
        self._renderer.close()
