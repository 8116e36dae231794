"""``HexapodCPG-v0``: the paper's hexapod in MuJoCo, driven through the Rust core.

Description
-----------
``HexapodCPGEnv`` is one env of ``hexapod_env.envs.batch.HexapodBatch``, the code path it
shares with the native vector env (``gymnasium.make_vec("HexapodCPG-v0", num_envs=N)``,
``hexapod_env.envs.vector_env``): env ``i`` of a vector env seeded ``s`` gives the same
observations, rewards and terminations, bit for bit, as this env seeded ``s``.

A policy chooses the CPG command of the paper's controller (gait, per-leg step size and step
height, direction of travel, turning, frequency) every ``policy_dt``; the Rust core turns it
into AX-12A servo goals at the servo command rate ``control_dt`` (50 Hz, like the robot
runtime); the simulated servos (``hexapod_core::servo::ServoBank``, the same model as the
emulated bus) move their set-points towards the goals at the commanded moving speed, and
MuJoCo's position actuators follow the set-points every ``physics_dt``.

Action space (``Box(-1, 1)``; values outside are clipped; NaN, inf, another shape or a
non-numeric dtype raise ``ValueError``)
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
Computed by the core (``hexapod_core::engine::TaskParams``); each weight and kernel width is
a keyword whose default (in brackets) lives in the core, ``BatchEngine.defaults()``.

| term | value | weight keyword |
|---|---|---|
| ``reward_velocity`` | w · exp(−‖v_xy − v_cmd‖² / ``velocity_width``) | ``w_velocity`` (1.0) |
| ``reward_yaw`` | w · exp(−(ω_z − ω_cmd)² / ``yaw_width``) | ``w_yaw`` (0.5) |
| ``reward_energy`` | −w · ∫ Σ|τ·q̇| dt over the step (energy, J) | ``w_energy`` (0.05) |
| ``reward_stability`` | −w · (roll² + pitch² + (``height_scale`` · Δh)²) | ``w_stability`` (0.2) |
| ``reward_fall`` | −w on the step that ends in a fall | ``w_fall`` (10.0) |

Kernel widths and scale: ``velocity_width`` 0.01 (m/s)², ``yaw_width`` 0.25 (rad/s)²,
``height_scale`` 100 /m.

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
| ``physics_dt`` / ``control_dt`` / ``policy_dt`` | 0.002 / 0.02 / 0.1 s | the timings |
| ``fall_height`` / ``fall_tilt`` | 0.04 m / 60° | the fall test (core defaults) |
| ``spec`` | None | a pipeline spec (TOML text or ``.toml`` file) under the keywords |
| ``servo_params`` | None | servo parameters (``envs.servo_model``; a ``hexapod_env.sysid`` file) |
| scenario keywords | off | payload, pushes, delays, locked joints, leg failures |

The pipeline spec is ``hexapod_core::spec``; the scenario keywords are listed in
``hexapod_env.envs.scenarios``. The stance profile of eq. (23) is the spec's
``trajectory.stance_profile``: ``spec='trajectory.stance_profile = "cubic"'`` walks with the
printed cubic stance, ``"linear"`` (the default) with constant stance speed (docs/paper.md,
"Eq. (23): the stance profile").

Every argument is checked when the env is made: a bad one raises ``ValueError`` naming it,
its value and what is allowed.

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
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import numpy.typing as npt

from hexapod_env.envs.batch import (
    CORE_OBS_LEN,
    GAITS,
    LEGS,
    OBS_BOUND,
    STATE_SPEC,
    HexapodBatch,
)
from hexapod_env.envs.terrain import model_path

__all__ = ["CORE_OBS_LEN", "GAITS", "LEGS", "OBS_BOUND", "HexapodCPGEnv", "model_path"]
Array = npt.NDArray[np.float64]
#: Steppers: MuJoCo's rollout, or the reference loop of one mj_step per set-point.
STEPPERS = ("rollout", "loop")


def _import_triton_before_egl() -> None:
    """torch's triton (imported lazily by torch, e.g. when stable-baselines3 loads a model)
    segfaults when it is imported after an EGL context exists in the process; imported
    before, both work. The env's renderer is where this process makes its context, so the
    import happens here, once, where triton is installed at all."""
    try:
        import triton  # noqa: F401
    except ImportError:
        pass


class Renderer:
    """Offscreen (``rgb_array``) or passive-viewer (``human``) rendering of one env."""

    def __init__(self, mode: str | None, width: int, height: int) -> None:
        self.mode, self.width, self.height = mode, width, height
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None

    def render(self, model: mujoco.MjModel, data: mujoco.MjData) -> npt.NDArray[np.uint8] | None:
        mujoco.mj_forward(model, data)
        if self.mode == "rgb_array":
            if self._renderer is None or self._renderer.model is not model:
                _import_triton_before_egl()
                self.close()
                self._renderer = mujoco.Renderer(model, self.height, self.width)
            cam = mujoco.MjvCamera()
            cam.lookat[:] = [data.qpos[0], data.qpos[1], 0.05]
            cam.distance, cam.azimuth, cam.elevation = 0.9, 135.0, -25.0
            self._renderer.update_scene(data, cam)
            return self._renderer.render()
        if self.mode == "human":
            if self._viewer is None:
                from mujoco import viewer

                self._viewer = viewer.launch_passive(model, data)
            self._viewer.sync()
        return None

    def invalidate(self) -> None:
        """The ground changed (a new rough heightfield): upload it again on the next frame."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


def check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode = {render_mode!r}: expected one of {', '.join(modes)}")


class HexapodCPGEnv(gym.Env):
    """The spec is the module docstring (action, observation, rewards, episode end)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        stepper: str = "rollout",
        width: int = 480,
        height: int = 360,
        **kwargs: Any,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        if stepper not in STEPPERS:
            raise ValueError(f"stepper = {stepper!r}: expected 'rollout' or 'loop'")
        self.render_mode = render_mode
        self.stepper = stepper
        self.batch = HexapodBatch(1, **kwargs)
        b = self.batch
        self.options = b.options
        self.model, self.data = b.models[0], b.datas[0]
        self.mass = b.mass
        self.policy_dt = b.policy_dt
        #: Physics steps per control tick.
        self.substeps = b.engine.physics_steps // b.engine.ticks_per_step
        self.command_index = b.command_index
        #: The observation's slices: name → (start, stop) (the core's layout, then the
        #: task command and the optional privileged block).
        self.observation_structure = b.observation_structure
        spec = b.spec
        self.action_mode: str = spec["action_mode"]
        self.step_size_range: tuple[float, float] = spec["step_size_range"]
        self.step_height_range: tuple[float, float] = spec["step_height_range"]
        self.frequency_range: tuple[float, float] = spec["frequency_range"]
        self.gait_hysteresis: float = spec["gait_hysteresis"]
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(b.action_len,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(
            -OBS_BOUND, OBS_BOUND, shape=(b.obs_len,), dtype=np.float64
        )
        self._renderer = Renderer(render_mode, width, height)
        self._reset_done = False

    # ---------------------------------------------------------------- gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Array, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self.batch.reset_env(0, self.np_random).copy()
        if self.options.terrain == "rough":
            self._renderer.invalidate()
        self._reset_done = True
        return obs, {"command": self.batch.commands[0].copy()}

    def step(self, action: npt.ArrayLike) -> tuple[Array, float, bool, bool, dict[str, Any]]:
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action)
        if a.ndim != 1:
            raise ValueError(f"action has shape {a.shape}, expected {self.action_space.shape}")
        if self.stepper == "loop":
            obs, stats = self._step_loop(a[None])
        else:
            obs, stats = self.batch.step(a[None])
        s = stats[0]
        terminated = bool(s[6])
        truncated = bool(self.batch.truncated()[0]) and not terminated
        if self.render_mode == "human":
            self.render()
        return obs[0].copy(), float(s[5]), terminated, truncated, self.batch.info(0)

    def _step_loop(self, actions: Array) -> tuple[Array, Array]:
        """The reference stepper: the batch's step with one mj_step per set-point from Python
        instead of the rollout (tested bit-identical)."""
        b = self.batch
        m = self.model

        class Loop:
            def rollout(
                self, models: Any, datas: Any, state0: Array, control: Array, **kw: Any
            ) -> None:
                out, d = kw["state"], datas[0]
                mujoco.mj_setState(m, d, state0[0], STATE_SPEC)
                d.qacc_warmstart[:] = 0.0
                for t, ctrl in enumerate(control[0]):
                    d.ctrl[:] = ctrl
                    mujoco.mj_step(m, d)
                    mujoco.mj_getState(m, d, out[0, t], STATE_SPEC)

        fast, b._rollout = b._rollout, Loop()  # type: ignore[assignment]
        try:
            return b.step(actions)
        finally:
            b._rollout = fast

    def advance(self, setpoints: npt.ArrayLike) -> Array:
        """Steps the physics alone with servo set-points ((k, 18) [rad], one row per physics
        step), bypassing the controller: the replay of a robot log's goals. Returns the
        recorded states (k, state_size)."""
        return self.batch.advance(0, setpoints)

    def pin_command(self, command: npt.ArrayLike) -> Array:
        """Holds the task command at ``command`` (v_x, v_y [m/s], yaw rate [rad/s]) for the
        rest of the episode (no resampling); returns the observation with it."""
        c = np.asarray(command, dtype=np.float64)
        if c.shape != (3,) or not np.isfinite(c).all():
            raise ValueError(f"command = {command!r}: expected three finite numbers")
        b = self.batch
        b.commands[0] = c
        b.next_resample[0] = math.inf
        obs = b.obs[0].copy()
        obs[b.command_index : b.command_index + 3] = c
        return obs

    def body_height(self) -> float:
        """The body's height above the ground under it [m] (on the slope, above the tilted
        floor)."""
        x, z = float(self.data.qpos[0]), float(self.data.qpos[2])
        o = self.options
        return z + x * math.tan(math.radians(o.slope_deg)) if o.terrain == "slope" else z

    def render(self) -> npt.NDArray[np.uint8] | None:
        return self._renderer.render(self.model, self.data)

    def close(self) -> None:
        self._renderer.close()
