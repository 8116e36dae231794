"""A stable-baselines3 ``VecEnv`` whose envs live in Ray actors, on any node of a cluster.

``RayVecEnv(env_id, num_workers=K, envs_per_worker=M)`` starts K actors
(``train/env_actor.py``), each hosting a native vector env of M envs, spread over the
cluster's nodes (Ray's ``SPREAD`` strategy), each with ``cpus_per_worker`` CPUs and as many
rollout threads. Env ``k·M + j`` is env ``j`` of actor ``k``; ``train.train --env-workers K
--envs-per-worker M`` trains on it. Everything else is ``train/vec_env.py``'s
``NativeVecEnv`` of K·M envs: the same seeds (``seed(s)`` gives env ``i`` the seed ``s + i``
at the next reset), the same autoreset, infos and episode statistics, so the observations
and rewards are those of the local vector env, bit for bit (tests/test_cluster.py).

A step sends each actor its M actions at once (``step_async``) and waits for all
(``step_wait``), at most ``step_timeout_s``. An actor that died (its process or its node) or
did not answer in time is replaced by a new one, placed wherever Ray finds room; its envs
start new episodes (seeded from fresh entropy: a crash is not reproducible either), the
cut episodes end as truncated (SB3 bootstraps them from their last observation), and their
``info["env_worker_restarted"]`` is True (False for every other env and step). An actor
that cannot be recreated within ``start_timeout_s``, or that died more than
``max_restarts`` times, stops training with an ``EnvWorkerError`` naming it and its envs.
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

from train.cluster import ClusterError, require_ray
from train.env_actor import EnvActor
from train.vec_env import INFO_KEYS, episode_info

#: Allowed numbers of actors and of envs per actor.
MAX_WORKERS = 1024
MAX_ENVS_PER_WORKER = 4096
#: The info key that flags the envs of a recreated actor.
RESTARTED = "env_worker_restarted"


class EnvWorkerError(ClusterError):
    """An env actor died and could not be recreated: training cannot go on."""


def _check_count(name: str, value: object, top: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 1 <= value <= top:
        raise ValueError(f"{name} = {value!r} is out of range: allowed 1 ..= {top}")
    return int(value)


class RayVecEnv(VecEnv):
    """K Ray actors of M envs each, as one ``VecEnv`` of K·M envs (module docstring)."""

    def __init__(
        self,
        env_id: str,
        num_workers: int,
        envs_per_worker: int,
        env_kwargs: dict[str, Any] | None = None,
        *,
        cpus_per_worker: int = 1,
        resources: dict[str, float] | None = None,
        step_timeout_s: float = 300.0,
        start_timeout_s: float = 300.0,
        max_restarts: int = 3,
    ) -> None:
        self.num_workers = _check_count("num_workers", num_workers, MAX_WORKERS)
        self.envs_per_worker = _check_count("envs_per_worker", envs_per_worker, MAX_ENVS_PER_WORKER)
        self.cpus_per_worker = _check_count("cpus_per_worker", cpus_per_worker, 1024)
        for name, t in (("step_timeout_s", step_timeout_s), ("start_timeout_s", start_timeout_s)):
            if not (isinstance(t, int | float) and 0.0 < t <= 86_400.0):
                raise ValueError(f"{name} = {t!r} is out of range: allowed (0, 86400] seconds")
        if not (isinstance(max_restarts, int) and 0 <= max_restarts <= 1000):
            raise ValueError(f"max_restarts = {max_restarts!r} is out of range: allowed 0 ..= 1000")
        self._ray = require_ray()
        if not self._ray.is_initialized():
            raise ClusterError("RayVecEnv needs a Ray connection: call train.cluster.connect()")
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.resources = dict(resources or {})
        self.step_timeout_s = float(step_timeout_s)
        self.start_timeout_s = float(start_timeout_s)
        self.max_restarts = max_restarts
        self.restarts = [0] * self.num_workers
        self._actor_cls = self._ray.remote(EnvActor)
        actors = [self._spawn() for _ in range(self.num_workers)]
        self._actors: list[Any] = [None] * self.num_workers
        self.node_ids: list[str] = [""] * self.num_workers
        for k, actor in enumerate(actors):
            self._actors[k] = actor
            self.node_ids[k] = self._await_start(k, actor, "started")
        obs_space, act_space = self._ray.get(self._actors[0].spaces.remote())
        n = self.num_workers * self.envs_per_worker
        super().__init__(n, obs_space, act_space)
        self._refs: list[Any] | None = None
        self._last_obs = np.zeros((n, *obs_space.shape), dtype=obs_space.dtype)
        self._returns = np.zeros(n)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._t0 = time.monotonic()

    # ------------------------------------------------------------------ actors
    def _slice(self, k: int) -> slice:
        return slice(k * self.envs_per_worker, (k + 1) * self.envs_per_worker)

    def _spawn(self) -> Any:
        return self._actor_cls.options(
            num_cpus=self.cpus_per_worker,
            resources=self.resources,
            scheduling_strategy="SPREAD",
            max_restarts=0,
        ).remote(
            self.env_id,
            self.envs_per_worker,
            self.env_kwargs,
            self.cpus_per_worker,
            INFO_KEYS,
        )

    def _await_start(self, k: int, actor: Any, what: str) -> str:
        ray = self._ray
        s = self._slice(k)
        try:
            return str(ray.get(actor.node_id.remote(), timeout=self.start_timeout_s))
        except (ray.exceptions.GetTimeoutError, ray.exceptions.RayActorError) as e:
            ray.kill(actor)
            reason = (
                f"no node had room for it ({self.cpus_per_worker} CPU"
                f"{', ' + str(self.resources) if self.resources else ''}) within "
                f"{self.start_timeout_s:g} s"
                if isinstance(e, ray.exceptions.GetTimeoutError)
                else f"it died at start: {e}"
            )
            raise EnvWorkerError(
                f"env worker {k} (envs {s.start} ..= {s.stop - 1}) could not be {what}: {reason}"
            ) from None

    def _restart(self, k: int, why: str) -> npt.NDArray[np.float64]:
        """Replaces actor ``k`` and resets its envs; returns their first observations."""
        ray = self._ray
        s = self._slice(k)
        self.restarts[k] += 1
        try:
            ray.kill(self._actors[k])
        except Exception:  # noqa: BLE001 - the old actor is gone either way
            pass
        if self.restarts[k] > self.max_restarts:
            raise EnvWorkerError(
                f"env worker {k} (envs {s.start} ..= {s.stop - 1}) failed "
                f"{self.restarts[k]} times (max_restarts = {self.max_restarts}); last: {why}"
            )
        print(f"env worker {k} (envs {s.start} ..= {s.stop - 1}) {why}: recreating it", flush=True)
        actor = self._spawn()
        self.node_ids[k] = self._await_start(k, actor, f"recreated after it {why}")
        self._actors[k] = actor
        try:
            return np.asarray(
                ray.get(actor.reset.remote(None), timeout=self.start_timeout_s), dtype=np.float64
            )
        except (ray.exceptions.GetTimeoutError, ray.exceptions.RayActorError) as e:
            raise EnvWorkerError(
                f"env worker {k} (envs {s.start} ..= {s.stop - 1}) was recreated after it "
                f"{why} but its reset failed: {e}"
            ) from None

    def _gather(self, refs: list[Any]) -> list[tuple[Any, str | None]]:
        """Each actor's answer, or None and why it has none (died or timed out)."""
        ray = self._ray
        lost = (ray.exceptions.RayActorError, ray.exceptions.ObjectLostError)
        end = time.monotonic() + self.step_timeout_s
        try:
            return [(r, None) for r in ray.get(refs, timeout=self.step_timeout_s)]
        except (ray.exceptions.GetTimeoutError, *lost):
            pass
        # One answer is an error (or late): wait out the others' time before judging them.
        left = max(0.0, end - time.monotonic())
        ready, _ = ray.wait(refs, num_returns=len(refs), timeout=left)
        done = set(ready)
        out: list[tuple[Any, str | None]] = []
        for ref in refs:
            if ref not in done:
                out.append((None, f"did not answer within {self.step_timeout_s:g} s"))
                continue
            try:
                out.append((ray.get(ref), None))
            except lost as e:
                out.append((None, f"died ({type(e).__name__})"))
        return out

    # ------------------------------------------------------------------ VecEnv
    def reset(self) -> VecEnvObs:
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        refs = [
            a.reset.remote(seeds[self._slice(k)] if seeds is not None else None)
            for k, a in enumerate(self._actors)
        ]
        obs = np.empty_like(self._last_obs)
        for k, (o, why) in enumerate(self._gather(refs)):
            obs[self._slice(k)] = o if why is None else self._restart(k, why)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._last_obs = obs
        return obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        want = (self.num_envs, *self.action_space.shape)
        if a.shape != want:
            raise ValueError(f"actions have shape {a.shape}, expected {want}")
        self._refs = [actor.step.remote(a[self._slice(k)]) for k, actor in enumerate(self._actors)]

    def step_wait(self) -> VecEnvStepReturn:
        assert self._refs is not None, "step_async first"
        refs, self._refs = self._refs, None
        n = self.num_envs
        obs = np.empty_like(self._last_obs)
        rewards = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        for k, (res, why) in enumerate(self._gather(refs)):
            s = self._slice(k)
            if why is not None:
                obs[s] = self._restart(k, why)
                dones[s] = True
                for i in range(s.start, s.stop):
                    infos[i] = {
                        "terminal_observation": self._last_obs[i].copy(),
                        "TimeLimit.truncated": True,
                        RESTARTED: True,
                    }
                self._returns[s] = 0.0
                self._lengths[s] = 0
                continue
            o, r, terminated, truncated, info, finals = res
            obs[s] = o
            rewards[s] = r.astype(np.float32)
            d = terminated | truncated
            dones[s] = d
            self._returns[s] += r
            self._lengths[s] += 1
            for j in range(self.envs_per_worker):
                i = s.start + j
                e: dict[str, Any] = {key: info[key][j] for key in INFO_KEYS}
                e[RESTARTED] = False
                if d[j]:
                    e["terminal_observation"] = np.array(finals[j])
                    e["TimeLimit.truncated"] = bool(truncated[j] and not terminated[j])
                    e["episode"] = episode_info(self._returns[i], self._lengths[i], self._t0)
                    self._returns[i] = 0.0
                    self._lengths[i] = 0
                infos[i] = e
        self._last_obs = obs
        return obs.copy(), rewards, dones, infos

    def legs_out(self) -> list[tuple[int, ...]]:
        """Per env, the legs without torque now (privileged; the warm start's teacher)."""
        refs = [a.legs_out.remote() for a in self._actors]
        out: list[tuple[int, ...]] = []
        for part in self._ray.get(refs, timeout=self.step_timeout_s):
            out += [tuple(x) for x in part]
        return out

    def close(self) -> None:
        ray = self._ray
        refs = [a.close.remote() for a in self._actors]
        try:
            ray.wait(refs, num_returns=len(refs), timeout=min(self.step_timeout_s, 30.0))
        finally:
            for a in self._actors:
                ray.kill(a)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        idx = list(self._get_indices(indices))
        workers = sorted({i // self.envs_per_worker for i in idx})
        values = dict(
            zip(
                workers,
                self._ray.get([self._actors[k].get_attr.remote(attr_name) for k in workers]),
                strict=True,
            )
        )
        return [values[i // self.envs_per_worker] for i in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"cannot set {attr_name!r} on the envs of an env actor")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        raise AttributeError(f"the envs of an env actor have no method {method_name!r}")

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        # Episode statistics come from this adapter, as SB3's Monitor would give them.
        from stable_baselines3.common.monitor import Monitor

        return [wrapper_class is Monitor for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self._ray.get(self._actors[0].render.remote(), timeout=self.step_timeout_s)]
