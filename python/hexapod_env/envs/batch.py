"""``HexapodBatch``: N simulated hexapods stepped together, the one code path of the single
env (a batch of one) and of the native vector env.

A policy step is two calls into the Rust core and one ``mujoco.rollout`` call:
``BatchEngine.act`` (decode the actions, tick the CPG controllers, move the simulated servos:
the set-points of the whole step, for every env, without the GIL), the rollout (all N
MuJoCo datas, one thread per core, a persistent thread pool), and ``BatchEngine.finish``
(energy, velocity, reward terms, fall test and observation, for every env, without the
GIL). Python keeps what needs a random generator or MuJoCo's own objects: the per-env
random streams, task commands, resets, domain randomisation and the optional IMU and
privileged blocks.
"""

from __future__ import annotations

import os
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
from mujoco import rollout

from hexapod_env.core import LEG_NAMES, BatchEngine, gait_names
from hexapod_env.envs.options import check_keywords, split_options
from hexapod_env.envs.randomization import JOINTS_PER_LEG, ModelVariation
from hexapod_env.envs.scenarios import EpisodeEvents, draw, push_velocity
from hexapod_env.envs.servo_model import SetpointFilter, SimServoParams, apply_to_model
from hexapod_env.envs.tasks import REWARD_NAMES, TASK_COMMAND_LEN, sample_command
from hexapod_env.envs.terrain import build_model, slope_tan

Array = npt.NDArray[np.float64]
GAITS = gait_names()
#: The ``info`` gait labels by the stats' gait index (the core's, ``BatchEngine.gait_labels``).
_GAIT_LABELS = np.array(BatchEngine.gait_labels(), dtype=object)
#: The legs in the core's order (``hexapod_env.core.LEG_NAMES``).
LEGS = LEG_NAMES
#: What a rollout carries from step to step.
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: Bounds of the observation box: finite (Gymnasium warns on infinite ones) and far beyond
#: anything the robot reports (joint speeds < 15 rad/s, accelerations < 200 m/s²).
OBS_BOUND = 1.0e3
#: The privileged block, appended with ``privileged_obs``: its slices and their lengths
#: (body orientation quaternion, linear and angular velocity in the world frame, foot
#: contacts).
PRIVILEGED_BLOCKS = (
    ("orientation", 4),
    ("linear_velocity", 3),
    ("angular_velocity", 3),
    ("foot_contact", 6),
)
PRIVILEGED_LEN = sum(n for _, n in PRIVILEGED_BLOCKS)
#: The observation's slices without and with the IMU block: name → (start, stop).
OBSERVATION_STRUCTURE = BatchEngine.observation_structure(False)
OBSERVATION_STRUCTURE_IMU = BatchEngine.observation_structure(True)
#: Entries of the core's observation without the IMU block (before the task command).
CORE_OBS_LEN = OBSERVATION_STRUCTURE["task_command"][0]
#: Entries of the IMU block: gyro (3), accelerometer (3), quaternion (4).
IMU_LEN = OBSERVATION_STRUCTURE_IMU["imu"][1] - OBSERVATION_STRUCTURE_IMU["imu"][0]
#: The core's step statistics (``BatchEngine.stats_names()``): name → column.
STATS = {name: k for k, name in enumerate(BatchEngine.stats_names())}
#: The columns of the reward terms and of the measured velocity (v_x, v_y, yaw rate).
REWARD_COLUMNS = [STATS[name] for name in REWARD_NAMES]
VELOCITY_COLUMNS = [STATS["velocity_x"], STATS["velocity_y"], STATS["yaw_rate"]]


class HexapodBatch:
    """``num_envs`` hexapods, one MuJoCo model and data each (so terrain and randomisation
    are per env), one core engine for all. See the module docstring."""

    def __init__(self, num_envs: int, num_threads: int | None = None, **kwargs: Any) -> None:
        if not isinstance(num_envs, int | np.integer) or isinstance(num_envs, bool):
            raise ValueError(f"num_envs = {num_envs!r}: expected an integer >= 1")
        if num_envs < 1:
            raise ValueError(f"num_envs = {num_envs} is out of range: allowed 1 ..= 100000")
        # Opt-in servo parameters (hexapod_env.envs.servo_model); None: the model's own.
        servo_spec = kwargs.pop("servo_params", None)
        self.servo_params = SimServoParams.load(servo_spec) if servo_spec is not None else None
        check_keywords(kwargs)
        engine_kwargs, self.options = split_options(dict(kwargs))
        o = self.options
        self.n = int(num_envs)
        self.models = [build_model(o.terrain, o.slope_deg, o.rough_height) for _ in range(self.n)]
        if self.servo_params is not None:
            for m in self.models:
                apply_to_model(self.servo_params, m)
        m0 = self.models[0]
        self.mass = float(m0.body_subtreemass[m0.body("base").id])
        self.state_size = mujoco.mj_stateSize(m0, STATE_SPEC)
        self.engine = BatchEngine(
            self.n,
            nq=m0.nq,
            nv=m0.nv,
            state_size=self.state_size,
            mass=self.mass,
            slope_tan=slope_tan(o.terrain, o.slope_deg),
            **engine_kwargs,
        )
        #: Every engine keyword with the value in force (the spec's or the core's defaults,
        #: keywords laid over them).
        self.spec: dict[str, Any] = dict(self.engine.resolved)
        #: The resolved pipeline spec as TOML (run folders and policy files carry it).
        self.spec_toml: str = self.engine.spec
        for m in self.models:
            m.opt.timestep = self.spec["physics_dt_s"]
        self.options.check(self.engine.ticks_per_step)
        self.variations = [ModelVariation(m, o.disabled_legs) for m in self.models]
        self.datas = [mujoco.MjData(m) for m in self.models]
        self._stale = np.zeros(self.n, dtype=bool)
        self.home = m0.key("home").id
        self.foot_geoms = [m0.geom(f"{leg}_foot").id for leg in LEGS]
        self.physics_dt_s = float(self.spec["physics_dt_s"])
        self.use_imu = bool(self.spec["use_imu"])
        self.policy_dt_s = self.engine.ticks_per_step * float(self.spec["control_dt_s"])
        self.command_index = self.engine.command_index
        self.obs_len = self.engine.observation_len + (PRIVILEGED_LEN if o.privileged_obs else 0)
        #: The observation's slices, name → (start, stop), as Gymnasium's MuJoCo envs give them.
        self.observation_structure: dict[str, tuple[int, int]] = dict(
            OBSERVATION_STRUCTURE_IMU if self.use_imu else OBSERVATION_STRUCTURE
        )
        if o.privileged_obs:
            k = self.engine.observation_len
            for name, n_k in PRIVILEGED_BLOCKS:
                self.observation_structure[name] = (k, k + n_k)
                k += n_k
        self.action_len = self.engine.action_len
        sp = self.servo_params
        self.servo_filter = (
            SetpointFilter(sp, self.n, m0.nu, self.physics_dt_s)
            if sp is not None and sp.filters_setpoints
            else None
        )
        steps = self.engine.physics_steps
        n = self.n
        self.setpoints = np.zeros((n, steps, m0.nu))
        self.states = np.zeros((n, steps, self.state_size))
        self.state0 = np.zeros((n, self.state_size))
        self.obs = np.zeros((n, self.obs_len))
        self._core_obs = (
            self.obs if not o.privileged_obs else np.zeros((n, self.engine.observation_len))
        )
        self.stats = np.zeros((n, len(BatchEngine.stats_names())))
        self.commands = np.zeros((n, TASK_COMMAND_LEN))
        self.time = np.zeros(n)
        self.next_resample = np.zeros(n)
        self.imu = np.zeros((n, IMU_LEN)) if self.use_imu else None
        self.rngs: list[np.random.Generator | None] = [None] * n
        #: Each env's IMU noise stream and gyro bias of the episode (``use_imu``).
        self.imu_rngs: list[np.random.Generator | None] = [None] * n
        self.gyro_bias = np.zeros((n, 3))
        sc = o.scenario
        for i in range(n):
            self.engine.set_observation_delay(i, sc.observation_delay_ticks)
        self.base_body = m0.body("base").id
        #: Each env's scenario events of the episode under way.
        self.events = [EpisodeEvents() for _ in range(n)]
        self.lock_angles = np.zeros((n, m0.nu))
        self._locked = np.array(sc.locked_joints, dtype=np.int64)
        threads = num_threads if num_threads is not None else (os.cpu_count() or 1)
        # One env: step in the calling thread; more: one thread per core, each with its
        # own scratch MjData (the rollout's workspace; every env's state is in `state0`).
        nthread = 0 if self.n == 1 else max(1, min(threads, self.n))
        self._rollout = rollout.Rollout(nthread=nthread)
        self._scratch = [mujoco.MjData(m0) for _ in range(max(1, nthread))]

    # ------------------------------------------------------------------ reset
    def reset_env(self, i: int, rng: np.random.Generator) -> Array:
        """Starts env ``i``'s episode with the random stream ``rng``; returns its
        observation (a view into ``self.obs``)."""
        o, var, d = self.options, self.variations[i], self.datas[i]
        self.rngs[i] = rng
        latency = var.randomize(rng, o.randomization, o.terrain == "rough")
        m = self.models[i]
        if o.scenario.active:
            payload, self.events[i] = draw(o.scenario, rng)
            if payload > 0:
                # A payload carried like the body itself: its mass, and its inertia in scale.
                b, m_base = self.base_body, float(m.body_mass[self.base_body])
                m.body_mass[b] = m_base + payload * self.mass
                m.body_inertia[b] *= m.body_mass[b] / m_base
        mujoco.mj_resetDataKeyframe(m, d, self.home)
        mujoco.mj_forward(m, d)
        self._stale[i] = False
        self.lock_angles[i] = d.qpos[7:]
        self.engine.reset(i, d.qpos, var.actuators(), latency)
        if self.servo_filter is not None:
            self.servo_filter.reset(i, d.qpos[7:])
        self.time[i] = 0.0
        self._sample_command(i)
        if self.use_imu:
            # The noise has its own stream, spawned from the episode's seed sequence without
            # drawing from it, so that it changes no other draw of the episode.
            self.imu_rngs[i] = r = rng.spawn(1)[0]
            self.gyro_bias[i] = r.normal(0.0, o.imu_gyro_bias, 3)
        mujoco.mj_getState(m, d, self.state0[i], STATE_SPEC)
        imu = self._imu_of(i) if self.use_imu else None
        self.engine.observe_reset(
            i, d.qpos, d.qvel, d.ctrl, tuple(self.commands[i]), self._core_obs[i], imu
        )
        if o.privileged_obs:
            self._privileged(i)
        return self.obs[i]

    def _sample_command(self, i: int) -> None:
        o, rng = self.options, self.rngs[i]
        assert rng is not None
        self.commands[i] = sample_command(rng, o.command_speed_range, o.command_yaw_range)
        self.next_resample[i] = self.time[i] + o.command_resample_s

    # ------------------------------------------------------------------ step
    def check_actions(self, actions: npt.ArrayLike) -> Array:
        """The actions as a C-contiguous (n, action_len) float64 array; ``ValueError`` for
        another shape, a non-numeric type or a non-finite entry (naming the env and the
        entry). Nothing changes on error."""
        a = np.asarray(actions)
        if a.dtype.kind not in "fiu" or a.dtype == np.bool_:
            raise ValueError(f"actions must be a real numeric array, got dtype {a.dtype}")
        shape = (self.n, self.action_len)
        if a.shape != shape:
            raise ValueError(f"actions have shape {a.shape}, expected {shape}")
        a = np.ascontiguousarray(a, dtype=np.float64)
        if not np.isfinite(a).all():
            i, k = (int(x) for x in np.argwhere(~np.isfinite(a))[0])
            raise ValueError(f"env {i}: action[{k}] = {a[i, k]} is not finite")
        return a

    def step(self, actions: npt.ArrayLike) -> tuple[Array, Array]:
        """Steps every env by one policy step; returns the observations and the stats
        (``BatchEngine.stats_names()``), both views into buffers the next step overwrites."""
        a = self.check_actions(actions)
        self.engine.act(a, self.setpoints)
        if self.servo_filter is not None:
            self.servo_filter.apply(self.setpoints)
        if self.options.scenario.active:
            self._scenario_events()
        # The rollout's datas are its threads' workspaces: each env's state goes in through
        # `state0` and comes out in `states`; the solver starts each policy step cold (no
        # warm start passed), so the result does not depend on which thread ran an env.
        self._rollout.rollout(
            self.models,
            self._scratch,
            self.state0,
            self.setpoints,
            skip_checks=True,  # shapes and types are fixed here, checked once by the tests
            nstep=self.setpoints.shape[1],
            initial_warmstart=None,
            state=self.states,
            sensordata=None,
        )
        return self._after_physics()

    def _scenario_events(self) -> None:
        """Locked joints hold their set-points; pushes and leg failures that are due happen
        at the start of this step."""
        if self._locked.size:
            self.setpoints[:, :, self._locked] = self.lock_angles[:, None, self._locked]
        sc, qvel = self.options.scenario, 1 + self.models[0].nq
        for i, ev in enumerate(self.events):
            t = self.time[i] + 1e-9
            if not ev.pushed and t >= ev.push_at_s:
                quat = self.state0[i, 1 + 3 : 1 + 7]
                self.state0[i, qvel : qvel + 2] += push_velocity(
                    sc.push_impulse, self.mass, quat, ev.push_sign
                )
                ev.pushed = True
            if not ev.failed and t >= ev.fail_at_s:
                m = self.models[i]
                for leg in ev.fail_legs:
                    for j in range(JOINTS_PER_LEG):
                        m.actuator_gainprm[JOINTS_PER_LEG * leg + j, 0] = 0.0
                        m.actuator_biasprm[JOINTS_PER_LEG * leg + j, 1] = 0.0
                self.engine.set_actuators(i, self.variations[i].actuators())
                ev.failed = True

    def _after_physics(self) -> tuple[Array, Array]:
        """Everything of a step after the physics: divergence, task commands, the core's
        reward and observation, each env's MjData brought to the state reached."""
        # MuJoCo resets a simulation whose accelerations blow up (a warning, time back to
        # 0): a state time that did not advance by the step's length is a divergence, as a
        # non-finite state is (the core checks that).
        advanced = self.states[:, -1, 0] - self.state0[:, 0]
        diverged_by_reset = np.abs(advanced - self.policy_dt_s) > 0.5 * self.physics_dt_s
        self.time += self.policy_dt_s
        for i in np.flatnonzero(self.time >= self.next_resample):
            self._sample_command(int(i))
        final = self.states[:, -1]
        # Each env's MjData follows its state lazily (`data(i)`), but one env's at once: a
        # single env's user reads `env.data` after every step.
        self.state0[:] = final
        self._stale[:] = True
        if self.n == 1:
            self.data(0)
        if self.use_imu:
            for i in range(self.n):
                self._forward(i)
                self._imu_of(i, out=self.imu[i])  # type: ignore[index]
        self.engine.finish(
            self.states,
            self.setpoints,
            self.commands,
            diverged_by_reset,
            self._core_obs,
            self.stats,
            self.imu,
        )
        if self.options.privileged_obs:
            for i in range(self.n):
                if self.stats[i, STATS["sim_diverged"]] == 0.0:
                    if not self.use_imu:
                        self._forward(i)
                    self._privileged(i)
                else:
                    self.obs[i] = 0.0
        return self.obs, self.stats

    def advance(self, i: int, setpoints: npt.ArrayLike) -> Array:
        """Steps env ``i``'s physics alone with the given servo set-points ((k, 18) [rad],
        one row per physics step), without the controller (the replay of a robot log);
        returns the recorded states (k, state_size)."""
        sp = np.ascontiguousarray(setpoints, dtype=np.float64)
        m = self.models[i]
        if sp.ndim != 2 or sp.shape[1] != m.nu or not np.isfinite(sp).all():
            raise ValueError(f"setpoints must be a finite (k, {m.nu}) array, got {sp.shape}")
        if self.servo_filter is not None:
            sp = sp.copy()
            self.servo_filter.apply(sp[None], i)
        states = np.empty((1, sp.shape[0], self.state_size))
        rollout.Rollout(nthread=0).rollout(
            [m], [self._scratch[0]], self.state0[i : i + 1], sp[None], state=states
        )
        d = self.datas[i]
        self.state0[i] = states[0, -1]
        mujoco.mj_setState(m, d, self.state0[i], STATE_SPEC)
        d.ctrl[:] = sp[-1]
        self._stale[i] = False
        return states[0]

    def truncated(self) -> npt.NDArray[np.bool_]:
        """Which envs reached the episode's length."""
        return self.time >= self.options.max_episode_s - 1e-9

    # ------------------------------------------------------------------ pieces
    def data(self, i: int) -> mujoco.MjData:
        """Env ``i``'s MjData, in the state its last step reached (positions, velocities,
        the last set-points as controls; forces and contacts need ``mj_forward``)."""
        d = self.datas[i]
        if self._stale[i]:
            mujoco.mj_setState(self.models[i], d, self.state0[i], STATE_SPEC)
            d.ctrl[:] = self.setpoints[i, -1]
            self._stale[i] = False
        return d

    def _forward(self, i: int) -> None:
        """Positions, contacts, forces and sensors of env ``i``'s state reached (a physics
        step leaves those of the state one step before; the default observation needs none
        of them). Changes no state."""
        mujoco.mj_forward(self.models[i], self.data(i))

    def _imu_of(self, i: int, out: Array | None = None) -> Array:
        """Env ``i``'s IMU reading: the simulated sensors with the noise model of
        ``EnvOptions`` (``hexapod_env.envs.options``: white noise and a gyro bias)."""
        d, o, r = self.data(i), self.options, self.imu_rngs[i]
        v = np.concatenate(
            [d.sensor("imu_gyro").data, d.sensor("imu_accel").data, d.sensor("imu_quat").data]
        )
        if r is not None:
            v[0:3] += self.gyro_bias[i] + r.normal(0.0, o.imu_gyro_noise, 3)
            v[3:6] += r.normal(0.0, o.imu_accel_noise, 3)
        if out is not None:
            out[:] = v
            return out
        return v

    def _privileged(self, i: int) -> None:
        d, k = self.data(i), self.engine.observation_len
        self.obs[i, :k] = self._core_obs[i]
        contacts = np.zeros(6)
        for c in d.contact[: d.ncon]:
            for leg, g in enumerate(self.foot_geoms):
                if g in (c.geom1, c.geom2):
                    contacts[leg] = 1.0
        self.obs[i, k:] = np.concatenate([d.qpos[3:7], d.qvel[:3], d.qvel[3:6], contacts])

    def legs_out(self, i: int) -> tuple[int, ...]:
        """Env ``i``'s legs without torque now: the disabled legs and those of a failure
        that has happened. Privileged (the robot does not know it): for a teacher and for
        reports, never in the observation."""
        ev = self.events[i]
        failed = ev.fail_legs if ev.failed else ()
        return tuple(sorted({*self.options.disabled_legs, *failed}))

    def infos(self, envs: npt.ArrayLike | None = None, *, reset: bool = False) -> dict[str, Any]:
        """The ``info`` of the last step of the envs ``envs`` (all if None), each key an
        array over them: every reward term, the gait in force, the task command, the body's
        velocity and yaw rate, the step's energy, distance and cost of transport, and whether
        the physics diverged. ``reset``: the same keys for envs just reset (nothing done yet:
        the terms 0, the gait the tripod every episode starts in, the body at rest)."""
        idx = np.arange(self.n) if envs is None else np.asarray(envs, dtype=np.int64)
        st = self.stats[idx].copy()
        if reset:
            st[:] = 0.0
            st[:, STATS["gait"]] = GAITS.index("tripod")
        gait = np.minimum(st[:, STATS["gait"]].astype(np.int64), len(GAITS))
        out: dict[str, Any] = {
            name: st[:, k] for name, k in zip(REWARD_NAMES, REWARD_COLUMNS, strict=True)
        }
        out.update(
            gait=_GAIT_LABELS[gait],
            command=self.commands[idx].copy(),
            velocity=st[:, VELOCITY_COLUMNS],
            energy=st[:, STATS["energy"]],
            distance=st[:, STATS["distance"]],
            cost_of_transport=st[:, STATS["cost_of_transport"]],
            sim_diverged=st[:, STATS["sim_diverged"]] != 0.0,
        )
        return out

    def info(self, i: int, *, reset: bool = False) -> dict[str, Any]:
        """Env ``i``'s ``info`` (:meth:`infos`), with Python scalars where a key holds one
        number."""
        return {
            k: (v[0].copy() if v.ndim > 1 else v.tolist()[0])
            for k, v in self.infos([i], reset=reset).items()
        }
