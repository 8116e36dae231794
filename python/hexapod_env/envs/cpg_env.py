"""``HexapodCPG-v0``: the paper's hexapod in MuJoCo, driven through the Rust core.

The spec (action and observation spaces, rewards, starting state, episode end, every
argument and its default) is the docstring of ``HexapodCPGEnv``; the modules it is built
from: ``batch`` (the step it shares with the vector env), ``options`` (the keywords),
``tasks`` (task commands and rewards), ``terrain``, ``randomization``, ``scenarios``,
``servo_model``.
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
    STATS,
    HexapodBatch,
)
from hexapod_env.envs.tasks import TASK_COMMAND_LEN
from hexapod_env.envs.terrain import model_path

__all__ = ["CORE_OBS_LEN", "GAITS", "LEGS", "OBS_BOUND", "HexapodCPGEnv", "model_path"]
Array = npt.NDArray[np.float64]
#: Steppers: MuJoCo's rollout, or the reference loop of one mj_step per set-point.
STEPPERS = ("rollout", "loop")
#: The rendered image's size [px] (``width``, ``height``) unless the env is told another.
RENDER_WIDTH, RENDER_HEIGHT = 480, 360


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
    """``HexapodCPG-v0``: the paper's hexapod in MuJoCo, driven through the Rust core.

    Description
    -----------
    ``HexapodCPGEnv`` is one env of ``hexapod_env.envs.batch.HexapodBatch``, the code path it
    shares with the native vector env (``gymnasium.make_vec("HexapodCPG-v0", num_envs=N)``,
    ``hexapod_env.envs.vector_env``): env ``i`` of a vector env seeded ``s`` gives the same
    observations, rewards and terminations, bit for bit, as this env seeded ``s``.

    A policy chooses the CPG command of the paper's controller (gait, per-leg step size and
    step height, direction of travel, turning, frequency) every ``policy_dt_s``; the Rust core
    turns it into AX-12A servo goals at the servo command rate ``control_dt_s`` (50 Hz, like the
    robot runtime); the simulated servos (``hexapod_core::servo::ServoBank``, the same model as
    the emulated bus) move their set-points towards the goals at the commanded moving speed,
    and MuJoCo's position actuators follow the set-points every ``physics_dt_s``.

    Action space (``Box(-1, 1)``; values outside are clipped; NaN, inf, another shape or a
    non-numeric dtype raise ``ValueError``)
    -------------------------------------------------------------------------------------
    | index (per_leg) | index (shared) | meaning | mapping from [-1, 1] |
    |---|---|---|---|
    | 0–3 | 0–3 | gait scores: wave, tetrapod, rice, tripod | argmax with hysteresis (below) |
    | 4–9 | 4 | step size per leg (shared: one for all) | linear onto ``step_size_range_m`` [m] |
    | 10–15 | 5 | step height per leg (shared: one) | linear onto ``step_height_range_m`` [m] |
    | 16 | 6 | direction of travel | × π [rad], 0 = forward, π/2 = left |
    | 17 | 7 | turn | × 1 (−1 right on the spot … +1 left) |
    | 18 | 8 | frequency | linear onto ``frequency_range_hz`` [Hz] |

    The gait changes only when the new best score beats the current gait's score by
    ``gait_hysteresis``, so noise cannot chatter; the CPG's smooth transition does the switch.

    ``action_mode="per_leg_posture"`` (35 entries; ``hexapod_core::action``): 0–4 gait scores
    (wave, tetrapod, rice, tripod, four_leg: the four-leg gait parking the two legs with the
    shortest steps), 5–10 step sizes, 11–16 step heights, 17–19 direction, turn, frequency,
    then the posture (docs/architecture.md, "Posture"): 20 body height (linear onto ±30 mm),
    21–22 body shift x, y (× 60 mm), 23–28 radial foot placement (linear onto ±50 mm), 29–34
    tangential foot placement (× 60 mm). A posture out of reach is scaled towards the paper's
    stance until it is reachable.

    Observation space (``Box(-1e3, 1e3)``, float64)
    -----------------------------------------------
    The core's observation (``hexapod_core::observation``: what the robot can sense), then the
    task command; ``observation_structure`` gives each slice as name → (start, stop), from the
    core's ``BatchEngine.observation_structure``. Legs are LF, LM, LR, RR, RM, RF (the paper's
    1–6); joint ``k = 3·leg + j`` with j = coxa, femur, tibia.

    | index | slice | observation | unit |
    |---|---|---|---|
    | 0–17 | ``joint_position`` | joint angle k, from the present position | rad |
    | 18–35 | ``joint_speed`` | joint speed k, from the present-speed register | rad/s |
    | 36–53 | ``joint_load`` | load of joint k, signed fraction of the stall torque | 1 |
    | 54–59 | ``contact`` | foot i on the ground (1) or not (0), estimated from the servos | 1 |
    | 60–61 | ``odometry`` | v_x, v_y of the body from leg odometry, body frame | m/s |
    | 62 | ``odometry`` | yaw rate from leg odometry | rad/s |
    | 63–68 | ``phase`` | sin θ_i of the CPG, leg i = 0 … 5 | 1 |
    | 69–74 | ``phase`` | cos θ_i | 1 |
    | 75–80 | ``amplitude`` | a_i, the CPG's step-size state | m |
    | 81–86 | ``offset`` | c_i, the CPG's offset state (encodes the step height) | m |
    | 87–90 | ``gait`` | one-hot of wave, tetrapod, rice, tripod (all 0: a custom gait) | 1 |
    | 91–96 | ``command`` | the CPG command's step size per leg | m |
    | 97–102 | ``command`` | its step height per leg | m |
    | 103–104 | ``command`` | cos δ, sin δ of its direction of travel δ | 1 |
    | 105 | ``command`` | its turn | 1 |
    | 106 | ``command`` | its frequency | Hz |
    | 107–108 | ``task_command`` | commanded velocity v_x, v_y in the body's yaw frame | m/s |
    | 109 | ``task_command`` | commanded yaw rate | rad/s |

    ``contact`` and ``odometry`` are the core's proprioceptive estimate
    (``hexapod_core::estimate``), computed from the servos' position, speed and load
    registers alone, the same way on the robot; ``scripts/estimator_accuracy.py`` measures
    them against the simulator. With ``use_imu`` the ``imu`` slice follows ``odometry``
    (63–72: gyro (3) [rad/s], accelerometer (3) [m/s²], orientation quaternion w, x, y, z
    (4), with the noise model of ``imu_gyro_noise``, ``imu_accel_noise`` and
    ``imu_gyro_bias``: white noise per reading and a gyro bias per episode) and every later
    index
    moves up by its 10 entries. With ``privileged_obs`` the privileged block follows the task
    command: ``orientation`` (the body's quaternion, 4), ``linear_velocity`` (3) [m/s] and
    ``angular_velocity`` (3) [rad/s] in the world frame, ``foot_contact`` (6, 1 or 0); zeros
    on a diverged step.

    Rewards (each in ``info``; the reward is their sum)
    ---------------------------------------------------
    Computed by the core (``hexapod_core::engine::TaskParams``). Each weight and kernel width
    is a keyword; its default is the core's (``BatchEngine.defaults()``), given here in the
    Arguments table.

    | term | value | keywords |
    |---|---|---|
    | ``reward_velocity`` | w · exp(−‖v̄_xy − v_cmd‖² / ``velocity_width``) | ``w_velocity`` |
    | ``reward_yaw`` | w · exp(−(ω̄_z − ω_cmd)² / ``yaw_width``) | ``w_yaw`` |
    | ``reward_energy`` | −w · the servos' electrical energy over the step [J] | ``w_energy`` |
    | ``reward_stability`` | −w · (roll² + pitch² + (``height_scale`` · Δh)²) | ``w_stability`` |
    | ``reward_fall`` | −w on the step that ends in a fall | ``w_fall`` |

    v̄ and ω̄ are the body's velocity in its yaw frame and its yaw rate averaged over the
    policy step. The kernel widths are a quarter of the square of the largest default
    command (0.15 m/s, 0.4 rad/s), as legged_gym scales its kernels to its command range, so
    that a robot that stands still or ignores a turn loses most of the term (the derivation
    is in ``hexapod_core::engine::TaskParams``); scale them with ``command_speed_range`` and
    ``command_yaw_range``. The electrical power of a servo is the AX-12A's DC-motor model,
    copper loss I²R plus back-EMF power, never negative (``ax12::power``).

    ``info`` also carries ``cost_of_transport`` (electrical energy / (m g distance) over the
    episode so far), ``gait``, ``command`` (v_x, v_y, yaw rate), ``velocity`` (the measured
    v̄_x, v̄_y in the body's yaw frame and ω̄_z, comparable with ``command``), ``energy``
    (the step's electrical energy [J]), ``distance`` (from the start [m]) and
    ``sim_diverged``. ``reset`` gives the same keys, with nothing done yet: every term,
    energy, distance and velocity 0, the gait ``tripod``.

    Starting state
    --------------
    The ``home`` keyframe, standing in tripod. Each episode samples a task command (speed
    from ``command_speed_range``, direction uniform, yaw rate from ``command_yaw_range``) and
    resamples it every ``command_resample_s``.

    Episode end
    -----------
    Terminated on a fall (body below ``fall_height_m`` above the ground, or tilted beyond
    ``fall_tilt_rad``) or a diverging simulation (``info["sim_diverged"] = True``); truncated
    after ``max_episode_s``.

    Arguments
    ---------
    Every argument is a keyword (``render_mode`` may also come first) and is checked when the
    env is made: a bad one raises ``ValueError`` naming it, its value and what is allowed; an
    unknown one ``TypeError``. Each default is written once, in the definition each table
    names (``tests/test_env.py`` checks the tables against them).

    The env's own (this signature, ``HexapodCPGEnv.__init__``):

    | keyword | default | meaning |
    |---|---|---|
    | ``render_mode`` | ``None`` | ``"rgb_array"`` or ``"human"`` |
    | ``width`` | ``480`` | rendered width [px] |
    | ``height`` | ``360`` | rendered height [px] |
    | ``stepper`` | ``"rollout"`` | ``"loop"``: one ``mj_step`` per set-point (the reference) |

    The pipeline spec's keywords (``spec_keywords()``, each the name of a field of the spec,
    ``hexapod_core::spec``; defaults: ``BatchEngine.defaults()``). They are laid over
    ``spec``, field by field; ``task.slope_tan`` follows ``terrain``:

    | keyword | default | meaning |
    |---|---|---|
    | ``spec`` | ``None`` | a spec under the keywords: TOML text, a ``.toml`` file or a dict |
    | ``action_mode`` | ``"per_leg"`` | ``"shared"``: one step and height; ``"per_leg_posture"`` |
    | ``step_size_range_m`` | ``(0.0, 0.08)`` | step sizes the action maps onto [m] |
    | ``step_height_range_m`` | ``(0.0, 0.05)`` | step heights the action maps onto [m] |
    | ``frequency_range_hz`` | ``(0.5, 2.0)`` | frequencies the action maps onto [Hz] |
    | ``gait_hysteresis`` | ``0.1`` | score margin of a gait switch |
    | ``control_dt_s`` | ``0.02`` | servo command period [s] |
    | ``physics_dt_s`` | ``0.0025`` | MuJoCo's step [s] (``0.002``: the accuracy reference) |
    | ``ticks_per_step`` | ``5`` | servo commands per policy step (0.1 s) |
    | ``substeps`` | ``8`` | MuJoCo steps per servo command (follows the two periods) |
    | ``use_imu`` | ``False`` | add the IMU block to the observation |
    | ``w_velocity`` | ``1.0`` | weight of ``reward_velocity`` |
    | ``w_yaw`` | ``0.5`` | weight of ``reward_yaw`` |
    | ``w_energy`` | ``0.02`` | weight of ``reward_energy`` [1/J] |
    | ``w_stability`` | ``0.2`` | weight of ``reward_stability`` |
    | ``w_fall`` | ``10.0`` | weight of ``reward_fall`` |
    | ``velocity_width`` | ``0.005625`` | kernel width of ``reward_velocity`` [(m/s)²] |
    | ``yaw_width`` | ``0.04`` | kernel width of ``reward_yaw`` [(rad/s)²] |
    | ``height_scale`` | ``100.0`` | scale of the height error in ``reward_stability`` [1/m] |
    | ``fall_height_m`` | ``0.04`` | a fall: body lower above the ground [m] |
    | ``fall_tilt_rad`` | ``math.pi / 3`` | a fall: body tilted further [rad] (60°) |
    | ``stall_torque_nm`` | ``1.5`` | stall torque, the load register's full scale [N·m] |

    The env's options (``envs.options.EnvOptions``):

    | keyword | default | meaning |
    |---|---|---|
    | ``privileged_obs`` | ``False`` | add the privileged block to the observation |
    | ``command_speed_range`` | ``(0.0, 0.15)`` | commanded speed [m/s] |
    | ``command_yaw_range`` | ``(-0.4, 0.4)`` | commanded yaw rate [rad/s] |
    | ``command_resample_s`` | ``5.0`` | a new task command after [s] |
    | ``max_episode_s`` | ``20.0`` | truncation [s] |
    | ``terrain`` | ``"flat"`` | ``"rough"`` or ``"slope"`` (below) |
    | ``slope_deg`` | ``8.0`` | the slope's tilt about y [°] |
    | ``rough_height`` | ``0.015`` | the rough ground's largest bump [m] |
    | ``disabled_legs`` | ``()`` | legs (0–5) whose servos give no torque: a limp leg |
    | ``imu_gyro_noise`` | ``0.0006`` | IMU gyro white noise per reading, σ [rad/s] |
    | ``imu_accel_noise`` | ``0.026`` | IMU accelerometer white noise per reading, σ [m/s²] |
    | ``imu_gyro_bias`` | ``0.005`` | IMU gyro bias per axis and episode, σ [rad/s] |

    Domain randomisation, per episode (``envs.randomization.Randomization``; ``None``:
    nominal):

    | keyword | default | meaning |
    |---|---|---|
    | ``friction_range`` | ``None`` | ground friction sampled per episode |
    | ``mass_scale_range`` | ``None`` | each body's mass and inertia scaled per episode |
    | ``servo_gain_range`` | ``None`` | each servo's position gain scaled per episode |
    | ``latency_ticks_range`` | ``None`` | command latency in control ticks, per episode |

    Scenarios (``envs.scenarios.Scenario``; off by default):

    | keyword | default | meaning |
    |---|---|---|
    | ``payload_fraction`` | ``0.0`` | extra mass, a share of the robot's (or a range) |
    | ``push_impulse`` | ``0.0`` | a lateral push [N·s] |
    | ``push_time_range`` | ``(2.0, 8.0)`` | when the push comes [s] |
    | ``observation_delay_ticks`` | ``0`` | the servo readings' age [control ticks] |
    | ``locked_joints`` | ``()`` | servos (3·leg + joint) stuck at their start angle |
    | ``failed_legs`` | ``()`` | legs that lose torque at ``failure_time_s`` |
    | ``failure_time_s`` | ``4.0`` | when ``failed_legs`` fail [s] |
    | ``random_failure_prob`` | ``0.0`` | per episode, the chance of random leg failures |
    | ``random_failure_max_legs`` | ``2`` | at most this many random legs fail |
    | ``random_failure_time_range`` | ``(1.0, 10.0)`` | when random failures come [s] |

    The simulated servos (``HexapodBatch``):

    | keyword | default | meaning |
    |---|---|---|
    | ``servo_params`` | ``None`` | servo parameters (``envs.servo_model``; a sysid file) |

    ``servo_params=None`` keeps the model's own servos. The stance profile of eq. (23) is the
    pipeline spec's ``trajectory.stance_profile``: ``spec='trajectory.stance_profile =
    "cubic"'`` walks with the printed cubic stance, ``"linear"`` (the default) with constant
    stance speed (docs/paper.md, "Eq. (23): the stance profile"). ``"rough"`` is a heightfield
    of smooth bumps up to ``rough_height``, new and seeded every episode; ``"slope"`` tilts
    the floor by ``slope_deg`` about y. The latency delays the policy's command by whole
    control ticks before it reaches the core.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        stepper: str = "rollout",
        width: int = RENDER_WIDTH,
        height: int = RENDER_HEIGHT,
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
        self.policy_dt_s = b.policy_dt_s
        #: Physics steps per control tick.
        self.substeps = b.engine.physics_steps // b.engine.ticks_per_step
        self.command_index = b.command_index
        #: The observation's slices: name → (start, stop) (the core's layout, then the
        #: task command and the optional privileged block).
        self.observation_structure = b.observation_structure
        spec = b.spec
        self.action_mode: str = spec["action_mode"]
        self.step_size_range_m: tuple[float, float] = spec["step_size_range_m"]
        self.step_height_range_m: tuple[float, float] = spec["step_height_range_m"]
        self.frequency_range_hz: tuple[float, float] = spec["frequency_range_hz"]
        self.gait_hysteresis: float = spec["gait_hysteresis"]
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(b.action_len,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(
            -OBS_BOUND, OBS_BOUND, shape=(b.obs_len,), dtype=np.float64
        )
        self._renderer = Renderer(render_mode, width, height)
        self._reset_done = False

    def encode_action(self, command: dict[str, Any]) -> npt.NDArray[np.float32]:
        """The action of this env's table that decodes to ``command`` (``Controller.set_command``'s
        keywords; the core's encoder, ``BatchEngine.encode_action``)."""
        return self.batch.engine.encode_action(**command).astype(np.float32)

    # ---------------------------------------------------------------- gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Array, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self.batch.reset_env(0, self.np_random).copy()
        if self.options.terrain == "rough":
            self._renderer.invalidate()
        self._reset_done = True
        return obs, self.batch.info(0, reset=True)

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
        terminated = bool(s[STATS["terminated"]])
        truncated = bool(self.batch.truncated()[0]) and not terminated
        if self.render_mode == "human":
            self.render()
        return obs[0].copy(), float(s[STATS["reward"]]), terminated, truncated, self.batch.info(0)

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
        if c.shape != (TASK_COMMAND_LEN,) or not np.isfinite(c).all():
            raise ValueError(f"command = {command!r}: expected three finite numbers")
        b = self.batch
        b.commands[0] = c
        b.next_resample[0] = math.inf
        obs = b.obs[0].copy()
        obs[b.command_index : b.command_index + TASK_COMMAND_LEN] = c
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
