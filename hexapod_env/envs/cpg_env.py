"""``HexapodCPG-v0``: the paper's hexapod in MuJoCo, driven through the Rust core.

Description
-----------
A policy chooses the CPG command of the paper's controller (gait, per-leg step size and step
height, direction of travel, turning, frequency) every ``policy_dt``; the Rust core turns it
into AX-12A servo goals at the servo command rate ``control_dt`` (50 Hz, like the robot
runtime); the simulated servos (``hexapod_core::servo::ServoBank``, the same model as the
emulated bus) move their set-points towards the goals at the commanded moving speed, and
MuJoCo's position actuators follow the set-points every ``physics_dt``.

Action space (``Box(-1, 1)``; values outside are clipped, NaN or inf raise ``ValueError``)
-----------------------------------------------------------------------------------------
| index (per_leg) | index (shared) | meaning | mapping from [-1, 1] |
|---|---|---|---|
| 0–3 | 0–3 | gait scores: wave, tetrapod, rice, tripod | argmax with hysteresis (below) |
| 4–9 | 4 | step size per leg (shared: one for all) | linear onto ``step_size_range`` [m] |
| 10–15 | 5 | step height per leg (shared: one) | linear onto ``step_height_range`` [m] |
| 16 | 6 | direction of travel | × π [rad], 0 = forward, π/2 = left |
| 17 | 7 | turn | × 1 (−1 right on the spot … +1 left) |
| 18 | 8 | frequency | linear onto ``frequency_range`` [Hz] |

The gait changes only when the new best score beats the current gait's score by
``gait_hysteresis``, so noise cannot chatter; the CPG's smooth transition does the switch.

Observation space (``Box(-1e3, 1e3)``, float64)
-----------------------------------------------
The core's observation (``hexapod_core::observation``; what the robot can sense): joint
positions (18) [rad], joint speeds from the present-speed register (18) [rad/s], loads (18)
[fraction of stall torque], IMU gyro/accelerometer/quaternion (10, with ``use_imu``), CPG
sin θ and cos θ (12), amplitudes (6) [m], offsets (6) [m], gait one-hot (4), CPG command
(16); then the task command: velocity (x, y) in the body frame [m/s] and yaw rate [rad/s]
(3). With ``privileged_obs``: body orientation quaternion (4), linear velocity (3) [m/s] and
angular velocity (3) [rad/s] in the world frame, foot contacts (6).

Rewards (each in ``info``; the reward is their sum)
---------------------------------------------------
| term | value | weight keyword |
|---|---|---|
| ``reward_velocity`` | w · exp(−‖v_xy − v_cmd‖² / 0.01) | ``w_velocity`` (1.0) |
| ``reward_yaw`` | w · exp(−(ω_z − ω_cmd)² / 0.25) | ``w_yaw`` (0.5) |
| ``reward_energy`` | −w · ∫ Σ|τ·q̇| dt over the step (mechanical energy, J) | ``w_energy`` (0.05) |
| ``reward_stability`` | −w · (roll² + pitch² + (100 · Δh)²) | ``w_stability`` (0.2) |
| ``reward_fall`` | −w on the step that ends in a fall | ``w_fall`` (10.0) |

``info`` also carries ``cost_of_transport`` (energy / (m g distance) over the episode so far),
``gait``, ``command`` (v_x, v_y, yaw rate), ``velocity`` (the measured v_x, v_y in the body's
heading frame and yaw rate, comparable with ``command``), ``energy`` (the step's mechanical
energy [J]), ``distance`` (from the start [m]) and ``sim_diverged``.

Arguments (besides the weights, ranges and timings above)
---------------------------------------------------------
| keyword | default | meaning |
|---|---|---|
| ``action_mode`` | ``"per_leg"`` | ``"shared"``: one step size and one step height for all legs |
| ``privileged_obs`` / ``use_imu`` | False | append the privileged block / the IMU block |
| ``terrain`` | ``"flat"`` | ``"rough"`` or ``"slope"`` (below) |
| ``disabled_legs`` | () | legs (0–5) whose servos give no torque: a broken, limp leg |
| ``friction_range`` | None | ground friction sampled per episode |
| ``mass_scale_range`` | None | each body's mass and inertia scaled per episode |
| ``servo_gain_range`` | None | each servo's position gain scaled per episode |
| ``latency_ticks_range`` | None | command latency in 20 ms ticks (0–4), sampled per episode |
| ``stepper`` | ``"rollout"`` | ``"loop"``: one ``mj_step`` per set-point (the reference) |

``"rough"`` is a heightfield of smooth bumps up to ``rough_height`` [m], new and seeded every
episode; ``"slope"`` tilts the floor by ``slope_deg`` about y. The latency delays the policy's
command by whole control ticks before it reaches the core.

Starting state: the ``home`` keyframe, standing in tripod. Each episode samples a command
(speed from ``command_speed_range``, direction uniform, yaw rate from ``command_yaw_range``)
and resamples it every ``command_resample_s``.

Episode end: terminated on a fall (body below ``fall_height`` above the ground, or tilted beyond
``fall_tilt``) or a diverging simulation (``info["sim_diverged"] = True``); truncated after
``max_episode_s``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import numpy.typing as npt
from mujoco import rollout

from hexapod_env.core import Controller, SimServos, gait_names
from hexapod_env.envs.action import CpgActionInterface

GAITS = gait_names()
LEGS = ["LF", "LM", "LR", "RR", "RM", "RF"]
Array = npt.NDArray[np.float64]
#: Bounds of the observation box: finite (Gymnasium warns on infinite ones) and far beyond
#: anything the robot reports (joint speeds < 15 rad/s, accelerations < 200 m/s²).
OBS_BOUND = 1.0e3
#: Entries of the core's observation without the IMU block (hexapod_core::observation).
CORE_OBS_LEN = 98
#: What a rollout carries from step to step.
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _import_triton_before_egl() -> None:
    """torch's triton (imported lazily by torch, e.g. when stable-baselines3 loads a model)
    segfaults when it is imported after an EGL context exists in the process; imported
    before, both work. The env's renderer is where this process makes its context, so the
    import happens here, once, where triton is installed at all."""
    try:
        import triton  # noqa: F401
    except ImportError:
        pass


def model_path() -> Path:
    """The scene file: next to the package when installed, else the repository's mjcf/."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "mjcf" / "scene.xml", here.parent / "mjcf" / "scene.xml"):
        if candidate.exists():
            return candidate
    raise FileNotFoundError("mjcf/scene.xml not found next to hexapod_env or in its parent")


class HexapodCPGEnv(CpgActionInterface, gym.Env):
    """The spec is the module docstring (action, observation, rewards, episode end)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        action_mode: str = "per_leg",
        privileged_obs: bool = False,
        use_imu: bool = False,
        physics_dt: float = 0.002,
        control_dt: float = 0.02,
        policy_dt: float = 0.1,
        step_size_range: tuple[float, float] = (0.0, 0.08),
        step_height_range: tuple[float, float] = (0.0, 0.05),
        frequency_range: tuple[float, float] = (0.5, 2.0),
        gait_hysteresis: float = 0.1,
        command_speed_range: tuple[float, float] = (0.0, 0.15),
        command_yaw_range: tuple[float, float] = (-0.4, 0.4),
        command_resample_s: float = 5.0,
        w_velocity: float = 1.0,
        w_yaw: float = 0.5,
        w_energy: float = 0.05,
        w_stability: float = 0.2,
        w_fall: float = 10.0,
        fall_height: float = 0.04,
        fall_tilt: float = math.radians(60),
        max_episode_s: float = 20.0,
        terrain: str = "flat",
        slope_deg: float = 8.0,
        rough_height: float = 0.015,
        disabled_legs: tuple[int, ...] | list[int] = (),
        friction_range: tuple[float, float] | None = None,
        mass_scale_range: tuple[float, float] | None = None,
        servo_gain_range: tuple[float, float] | None = None,
        latency_ticks_range: tuple[int, int] | None = None,
        stepper: str = "rollout",
        width: int = 480,
        height: int = 360,
    ) -> None:
        self._init_actions(
            action_mode, step_size_range, step_height_range, frequency_range, gait_hysteresis
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: expected one of rgb_array, human")
        ticks = control_dt / physics_dt
        decisions = policy_dt / control_dt
        if abs(ticks - round(ticks)) > 1e-9 or abs(decisions - round(decisions)) > 1e-9:
            raise ValueError(
                f"control_dt = {control_dt} must be a multiple of physics_dt = {physics_dt} "
                f"and policy_dt = {policy_dt} a multiple of control_dt"
            )
        self.render_mode = render_mode
        self.privileged_obs = privileged_obs
        self.use_imu = use_imu
        self.control_dt = control_dt
        self.policy_dt = policy_dt
        self.substeps = round(ticks)
        self.ticks = round(decisions)
        self.command_speed_range = command_speed_range
        self.command_yaw_range = command_yaw_range
        self.command_resample_s = command_resample_s
        self.weights = {
            "velocity": w_velocity,
            "yaw": w_yaw,
            "energy": w_energy,
            "stability": w_stability,
            "fall": w_fall,
        }
        self.fall_height = fall_height
        self.fall_tilt = fall_tilt
        self.max_episode_s = max_episode_s
        self.width, self.height = width, height

        if stepper not in ("rollout", "loop"):
            raise ValueError(f"stepper = {stepper!r}: expected 'rollout' or 'loop'")
        self.stepper = stepper
        if terrain not in ("flat", "rough", "slope"):
            raise ValueError(f"terrain = {terrain!r}: expected 'flat', 'rough' or 'slope'")
        bad_legs = [leg for leg in disabled_legs if leg not in range(6)]
        if bad_legs:
            raise ValueError(f"disabled_legs = {list(disabled_legs)}: legs are 0 ..= 5")
        self.terrain = terrain
        self.slope_deg = slope_deg
        self._tan_slope = math.tan(math.radians(slope_deg))
        self.rough_height = rough_height
        self.disabled_legs = tuple(sorted(set(disabled_legs)))
        self.randomization = {
            "friction": friction_range,
            "mass_scale": mass_scale_range,
            "servo_gain": servo_gain_range,
            "latency_ticks": latency_ticks_range,
        }
        lat = latency_ticks_range
        if lat is not None and not (0 <= lat[0] <= lat[1] < round(decisions)):
            raise ValueError(
                f"latency_ticks_range = {lat}: allowed 0 ..= {round(decisions) - 1} control ticks"
            )
        self.model = self._build_model()
        self.model.opt.timestep = physics_dt
        self.data = mujoco.MjData(self.model)
        self.home = self.model.key("home").id
        self.mass = float(self.model.body_subtreemass[self.model.body("base").id])
        self.foot_geoms = [self.model.geom(f"{leg}_foot").id for leg in LEGS]
        self.floor = self.model.geom("floor").id
        self.controller = Controller()
        self.servos: SimServos | None = None
        self._nominal = {
            "friction": self.model.geom_friction.copy(),
            "mass": self.model.body_mass.copy(),
            "inertia": self.model.body_inertia.copy(),
            "gain": self.model.actuator_gainprm.copy(),
            "bias": self.model.actuator_biasprm.copy(),
        }
        self._latency = 0
        self._pending: list[dict[str, Any]] = []
        self._disable_legs()
        self._actuators: tuple[Array, ...] = ()
        self._cache_actuators()
        self._rollout = rollout.Rollout(nthread=0)
        self._state_size = mujoco.mj_stateSize(self.model, STATE_SPEC)
        self._state0 = np.empty(self._state_size)
        self._states: Array | None = None
        self._warmstart = np.empty((1, self.model.nv))
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None

        #: Index of the task command (v_x, v_y, yaw rate) in the observation.
        self.command_index = CORE_OBS_LEN + (10 if use_imu else 0)
        obs_len = self.command_index + 3 + (16 if privileged_obs else 0)
        self.observation_space = gym.spaces.Box(
            -OBS_BOUND, OBS_BOUND, shape=(obs_len,), dtype=np.float64
        )
        self._time = 0.0
        self._energy = 0.0
        self._start_xy = np.zeros(2)
        self._command = np.zeros(3)
        self._next_resample = 0.0
        self._h0 = 0.0
        self._warning_count = 0

    # ---------------------------------------------------------------- model and options
    def _build_model(self, seed: int = 0) -> mujoco.MjModel:
        """The scene with the chosen terrain: flat, a seeded rough heightfield, or a slope."""
        spec = mujoco.MjSpec.from_file(str(model_path()))
        if self.terrain == "slope":
            floor = spec.geom("floor")
            floor.quat = [
                math.cos(math.radians(self.slope_deg) / 2),
                0.0,
                math.sin(math.radians(self.slope_deg) / 2),
                0.0,
            ]
        elif self.terrain == "rough":
            z = self._rough_field(np.random.default_rng(seed))
            n = z.shape[0]
            hf = spec.add_hfield()
            hf.name = "rough"
            hf.nrow = hf.ncol = n
            hf.size = [2.0, 2.0, self.rough_height, 0.01]
            hf.userdata = z.ravel().tolist()
            floor = spec.geom("floor")
            floor.conaffinity = 0
            floor.contype = 0
            floor.pos = [0.0, 0.0, -self.rough_height]  # out of sight under the bumps
            g = spec.worldbody.add_geom()
            g.name = "rough_ground"
            g.type = mujoco.mjtGeom.mjGEOM_HFIELD
            g.hfieldname = "rough"
            g.pos = [0.0, 0.0, -self.rough_height / 2]
            g.friction = [0.8, 0.02, 0.001]
        return spec.compile()

    @staticmethod
    def _rough_field(rng: np.random.Generator, n: int = 96) -> Array:
        """Smooth bumps: white noise blurred over 5 cells, normalised to [0, 1]."""
        z = rng.random((n, n))
        kernel = np.ones(5) / 5
        for axis in (0, 1):
            z = np.apply_along_axis(lambda r: np.convolve(r, kernel, mode="same"), axis, z)
        return (z - z.min()) / max(float(z.max() - z.min()), 1e-9)

    def _disable_legs(self) -> None:
        """A broken leg: its three servos give no torque (limp), as after a failure."""
        for leg in self.disabled_legs:
            for j in range(3):
                a = 3 * leg + j
                self.model.actuator_gainprm[a, 0] = 0.0
                self.model.actuator_biasprm[a, 1] = 0.0
                self._nominal["gain"][a, 0] = 0.0
                self._nominal["bias"][a, 1] = 0.0

    def _randomize(self) -> None:
        """Domain randomisation at reset; each range None (the default) leaves it nominal."""
        m, r, nom = self.model, self.randomization, self._nominal
        m.geom_friction[:] = nom["friction"]
        m.body_mass[:] = nom["mass"]
        m.body_inertia[:] = nom["inertia"]
        m.actuator_gainprm[:] = nom["gain"]
        m.actuator_biasprm[:] = nom["bias"]
        if r["friction"] is not None:
            m.geom_friction[:, 0] = nom["friction"][:, 0] * 0 + self.np_random.uniform(
                *r["friction"]
            )
        if r["mass_scale"] is not None:
            k = self.np_random.uniform(*r["mass_scale"], size=m.nbody)
            m.body_mass[:] = nom["mass"] * k
            m.body_inertia[:] = nom["inertia"] * k[:, None]
        if r["servo_gain"] is not None:
            k = self.np_random.uniform(*r["servo_gain"], size=m.nu)
            m.actuator_gainprm[:, 0] = nom["gain"][:, 0] * k
            m.actuator_biasprm[:, 1] = nom["bias"][:, 1] * k
        if self.terrain == "rough":
            # A new seeded heightfield per episode: the same seed, the same ground.
            n = int(m.hfield_nrow[0])
            m.hfield_data[:] = self._rough_field(self.np_random, n).ravel()
            if self._renderer is not None:  # re-created with the new ground on the next render
                self._renderer.close()
                self._renderer = None
        lat = r["latency_ticks"]
        self._latency = int(self.np_random.integers(lat[0], lat[1] + 1)) if lat is not None else 0
        self._pending = []

    # ---------------------------------------------------------------- command and action
    def _sample_command(self) -> None:
        speed = self.np_random.uniform(*self.command_speed_range)
        direction = self.np_random.uniform(-math.pi, math.pi)
        yaw = self.np_random.uniform(*self.command_yaw_range)
        self._command = np.array([speed * math.cos(direction), speed * math.sin(direction), yaw])
        self._next_resample = self._time + self.command_resample_s

    # ---------------------------------------------------------------- gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Array, dict[str, Any]]:
        super().reset(seed=seed)
        self._randomize()
        self._cache_actuators()
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.home)
        mujoco.mj_forward(self.model, self.data)
        self.controller = Controller()
        self._reset_actions()
        self.controller.set_command(gait="tripod")
        self.servos = SimServos(self.data.qpos[7:].copy())
        self._time = 0.0
        self._energy = 0.0
        self._start_xy = self.data.qpos[:2].copy()
        self._h0 = self._height()
        self._warning_count = self._warnings()
        self._sample_command()
        return self._observation(), {"command": self._command.copy()}

    def step(self, action: npt.ArrayLike) -> tuple[Array, float, bool, bool, dict[str, Any]]:
        cmd = self.decode_action(action)
        assert self.servos is not None, "call reset() first"
        self._pending.append(cmd)
        if self._latency == 0:
            self.controller.set_command(**self._pending.pop(0))
        d = self.data
        setpoints = self._setpoints()
        if self.stepper == "rollout":
            energy, diverged = self._advance_rollout(setpoints)
        else:
            energy, diverged = self._advance_loop(setpoints)
        # MuJoCo counts warnings until the next reset: one look per policy step suffices.
        if self._warnings() > self._warning_count:
            diverged = True
        self._time += self.policy_dt
        self._energy += energy
        if self._time >= self._next_resample:
            self._sample_command()
        obs = self._observation() if not diverged else np.zeros(self.observation_space.shape)
        # The body's state as plain floats: a few dozen scalar operations, cheaper in Python
        # floats than in numpy scalars or small arrays.
        x, y, z, qw, qx, qy, qz = d.qpos[:7].tolist()
        vx, vy, _, _, _, yaw_rate = d.qvel[:6].tolist()
        height = self._height_at(x, z)
        roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
        fell = bool(
            diverged
            or height < self.fall_height
            or abs(roll) > self.fall_tilt
            or abs(pitch) > self.fall_tilt
        )
        if diverged:
            v_fwd = v_side = yaw_rate = distance = 0.0
        else:
            # Linear velocity in the body's heading frame.
            yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
            c, sn = math.cos(yaw), math.sin(yaw)
            v_fwd, v_side = c * vx + sn * vy, -sn * vx + c * vy
            dxy = np.array((x, y)) - self._start_xy
            distance = math.sqrt(float(dxy @ dxy))  # = np.linalg.norm, bit for bit
        terms = self._reward_terms(
            v_fwd, v_side, yaw_rate, energy, roll, pitch, height, fell, diverged
        )
        reward = float(sum(terms.values()))
        info: dict[str, Any] = dict(terms)
        info.update(
            gait=self._gait,
            command=self._command.copy(),
            velocity=np.array([v_fwd, v_side, yaw_rate]),
            energy=energy,
            distance=distance,
            cost_of_transport=self._energy / (self.mass * 9.81 * distance) if distance > 0 else 0.0,
            sim_diverged=diverged,
        )
        truncated = self._time >= self.max_episode_s - 1e-9
        if self.render_mode == "human":
            self.render()
        return obs, reward, fell, truncated and not fell, info

    # ---------------------------------------------------------------- stepping
    def _setpoints(self) -> Array:
        """The servo set-points of one policy step, (ticks · substeps, 18) [rad]: the core
        is open-loop within a policy step, so they are known before the physics runs."""
        assert self.servos is not None, "call reset() first"
        args = (self.control_dt, self.model.opt.timestep, self.substeps)
        lat = self._latency if self._pending else 0
        if lat == 0:
            return self.servos.drive(self.controller, self.ticks, *args)
        # Command latency: the policy's command reaches the core `lat` ticks late.
        early = self.servos.drive(self.controller, lat, *args)
        self.controller.set_command(**self._pending.pop(0))
        return np.concatenate([early, self.servos.drive(self.controller, self.ticks - lat, *args)])

    def _power(self, q: Array, qd: Array, ctrl: Array) -> Array:
        """Mechanical power Σ|τ q̇| per row [W] (τ from `_torque`)."""
        return np.abs(self._torque(q, qd, ctrl) * qd).sum(axis=-1)

    def _torque(self, q: Array, qd: Array, ctrl: Array) -> Array:
        """The position actuators' torques [N·m] as MuJoCo computes them: gain · ctrl + bias
        (b0 + b1 q + b2 q̇), clamped to the force range (gear 1, no activation)."""
        gain, b0, b1, b2, lo, hi = self._actuators
        tau = gain * ctrl
        tau += b0
        tau += b1 * q
        tau += b2 * qd
        return np.minimum(np.maximum(tau, lo, out=tau), hi, out=tau)

    def _cache_actuators(self) -> None:
        """Contiguous copies of the actuator parameters `_torque` uses (after randomisation)."""
        m = self.model
        self._actuators = tuple(
            np.ascontiguousarray(a)
            for a in (
                m.actuator_gainprm[:, 0],
                m.actuator_biasprm[:, 0],
                m.actuator_biasprm[:, 1],
                m.actuator_biasprm[:, 2],
                m.actuator_forcerange[:, 0],
                m.actuator_forcerange[:, 1],
            )
        )

    def _advance_loop(self, setpoints: Array) -> tuple[float, bool]:
        """The reference: one mj_step per set-point from Python."""
        m, d = self.model, self.data
        energy = 0.0
        for ctrl in setpoints:
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d)
            energy += float(self._power(d.qpos[7:], d.qvel[6:], ctrl)) * m.opt.timestep
        return energy, not np.isfinite(d.qpos).all()

    def _advance_rollout(self, setpoints: Array) -> tuple[float, bool]:
        """The same steps in one `mujoco.rollout` call (bit-identical to the loop, tested).
        The rollout steps `data` itself, so it ends in the state reached, as the loop does."""
        m, d = self.model, self.data
        n = setpoints.shape[0]
        if self._states is None or self._states.shape[1] != n:
            self._states = np.empty((1, n, self._state_size))
        mujoco.mj_getState(m, d, self._state0, STATE_SPEC)
        self._warmstart[0] = d.qacc_warmstart
        self._rollout.rollout(
            [m],
            [d],
            self._state0[None],
            setpoints[None],
            skip_checks=True,  # shapes and types are fixed here, checked once by the tests
            nstep=n,
            initial_warmstart=self._warmstart,
            state=self._states,
            sensordata=None,
        )
        states = self._states[0]
        q = states[:, 1 + 7 : 1 + m.nq]
        qd = states[:, 1 + m.nq + 6 : 1 + m.nq + m.nv]
        energy = float(self._power(q, qd, setpoints).sum()) * m.opt.timestep
        return energy, not np.isfinite(states[-1]).all()

    # ---------------------------------------------------------------- pieces
    def _forward(self) -> None:
        """Positions, contacts, forces and sensors of the state reached. A physics step leaves
        those of the state 2 ms before (as Gymnasium's MujocoEnv does); the default
        observation needs none of them (loads come from `_torque`), so `step` calls this only
        for the IMU, the privileged block and rendering. It changes no state."""
        mujoco.mj_forward(self.model, self.data)

    def _warnings(self) -> int:
        return int(self.data.warning.number.sum())  # the array view: 3 µs, not 70

    def _height(self) -> float:
        """Body height above the ground under it [m] (`_height_at`)."""
        return self._height_at(float(self.data.qpos[0]), float(self.data.qpos[2]))

    def _height_at(self, x: float, z: float) -> float:
        """Body height above the ground under it [m] at body x, z: on the slope (tilted
        about y through the origin, ``z = −x tan(slope)``) the world z alone would read
        walking downhill as a fall and uphill as a stability error; rough bumps are centred
        on 0."""
        if self.terrain == "slope":
            return z + x * self._tan_slope
        return z

    def _reward_terms(
        self,
        v_fwd: float,
        v_side: float,
        yaw_rate: float,
        energy: float,
        roll: float,
        pitch: float,
        height: float,
        fell: bool,
        diverged: bool,
    ) -> dict[str, float]:
        w = self.weights
        if diverged:
            return {
                "reward_velocity": 0.0,
                "reward_yaw": 0.0,
                "reward_energy": 0.0,
                "reward_stability": 0.0,
                "reward_fall": -w["fall"],
            }
        cmd_x, cmd_y, cmd_yaw = self._command.tolist()
        e, dh = np.array((v_fwd - cmd_x, v_side - cmd_y)), height - self._h0
        return {
            # numpy's dot (not ex² + ey²): the bits of the runs the README reports.
            "reward_velocity": w["velocity"] * math.exp(-float(e @ e) / 0.01),
            "reward_yaw": w["yaw"] * math.exp(-((yaw_rate - cmd_yaw) ** 2) / 0.25),
            "reward_energy": -w["energy"] * energy,
            "reward_stability": -w["stability"] * (roll**2 + pitch**2 + (100.0 * dh) ** 2),
            "reward_fall": -w["fall"] if fell else 0.0,
        }

    def _observation(self) -> Array:
        d = self.data
        assert self.servos is not None
        q, qd = d.qpos[7:].copy(), d.qvel[6:].copy()
        r = self.servos.readings(q, qd, self._torque(q, qd, d.ctrl), 1.5)
        if self.use_imu or self.privileged_obs:
            self._forward()  # sensors and contacts of the state reached
        imu = None
        if self.use_imu:
            imu = (
                d.sensor("imu_gyro").data.tolist(),
                d.sensor("imu_accel").data.tolist(),
                d.sensor("imu_quat").data.tolist(),
            )
        parts = [
            self.controller.observation(r["position"], r["speed"], r["load"], imu),
            self._command,
        ]
        if self.privileged_obs:
            contacts = np.zeros(6)
            for i in range(d.ncon):
                c = d.contact[i]
                for k, g in enumerate(self.foot_geoms):
                    if g in (c.geom1, c.geom2):
                        contacts[k] = 1.0
            parts += [d.qpos[3:7], d.qvel[:3], d.qvel[3:6], contacts]
        return np.concatenate(parts).astype(np.float64)

    def render(self) -> npt.NDArray[np.uint8] | None:
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                _import_triton_before_egl()
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._forward()
            cam = mujoco.MjvCamera()
            cam.lookat[:] = [self.data.qpos[0], self.data.qpos[1], 0.05]
            cam.distance, cam.azimuth, cam.elevation = 0.9, 135.0, -25.0
            self._renderer.update_scene(self.data, cam)
            return self._renderer.render()
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._forward()
            self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
