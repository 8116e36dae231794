"""Type stubs of the Rust extension module ``hexapod_env._core`` (checked by mypy.stubtest)."""

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any, NotRequired, TypedDict, Unpack, final

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "CENTER_TICK",
    "CLOCKWISE_BIT",
    "DEFAULT_TASK_COMMAND",
    "JOINT_NAMES",
    "LEG_NAMES",
    "MAGNITUDE_MASK",
    "MAX_MAGNITUDE",
    "MAX_TICK",
    "NO_LOAD_SPEED_RAD_S",
    "RAD_PER_TICK",
    "RAD_S_PER_SPEED_UNIT",
    "STALL_TORQUE_NM",
    "ActionDecoder",
    "BatchController",
    "BatchEngine",
    "Controller",
    "CpgNetwork",
    "Policy",
    "RobotGeometry",
    "RobotRuntime",
    "ServoFault",
    "ServoFaultError",
    "SetpointFilter",
    "SimServoParams",
    "SimServos",
    "__version__",
    "gait_names",
    "gait_table",
    "measure_transition",
    "pipeline_spec",
    "pipeline_spec_difference",
    "robot_spec_difference",
    "spec_keywords",
]

_FloatArray = npt.NDArray[np.float64]

# The legs (LF LM LR RR RM RF) and the joints of a leg (coxa femur tibia), in the core's order.
LEG_NAMES: list[str]
JOINT_NAMES: list[str]
# The task command (v_x, v_y [m/s], yaw rate [rad/s]) a replay starts with unless told another.
DEFAULT_TASK_COMMAND: list[float]

# The AX-12A's units (the ax12 crate's).
CENTER_TICK: int
MAX_TICK: int
RAD_PER_TICK: float
RAD_S_PER_SPEED_UNIT: float
NO_LOAD_SPEED_RAD_S: float
STALL_TORQUE_NM: float
CLOCKWISE_BIT: int
MAGNITUDE_MASK: int
MAX_MAGNITUDE: int
_SixFloats = float | Sequence[float] | npt.ArrayLike

class _TickResult(TypedDict):
    joint_angles: _FloatArray
    joint_velocities: _FloatArray
    servo_goals: npt.NDArray[np.uint16]
    foot_positions: _FloatArray
    swing: npt.NDArray[np.bool_]
    time: float

class _Transition(TypedDict):
    settle_s: float
    bound_s: float
    min_rate: float
    max_rate: float
    invalid_turning_points: int

class _CommandDict(TypedDict):
    gait: str
    step_size: _FloatArray
    step_height: _FloatArray
    direction: float
    turn: float
    frequency: float
    body_height: float
    body_shift: list[float]
    foot_radial: list[float]
    foot_tangential: list[float]

class _CommandFields(TypedDict, total=False):
    """The keywords of one command (``Controller.set_command``, the encoders); a field not
    given, or None, keeps its value. Lengths in metres, angles in radians."""

    gait: str | None
    step_size: _SixFloats | None
    step_height: _SixFloats | None
    direction: float | None
    turn: float | None
    frequency: float | None
    body_height: float | None
    body_shift: Sequence[float] | None
    foot_radial: _SixFloats | None
    foot_tangential: _SixFloats | None

class _CpgKeywords(TypedDict, total=False):
    """The ``[cpg]`` fields of the pipeline spec (``hexapod_core::cpg::CpgParams``); None
    keeps the core's default."""

    variant: str | None
    alpha: float | None
    coupling: float | None
    coupling_amplitude_ref: float | None
    lock_gain: float | None
    mu_a: float | None
    mu_c: float | None
    damping: float | None
    integrator: str | None
    max_substep_s: float | None

class _ControllerKeywords(_CpgKeywords, total=False):
    """The ``[cpg]`` and ``[trajectory]`` fields of the pipeline spec; None keeps the
    core's default."""

    max_step_height_m: float | None
    stance_profile: str | None
    mu_yaw: float | None
    yaw_damping: float | None
    height_blend_amplitude_m: float | None

class _BatchCommandFields(TypedDict, total=False):
    """The keywords of ``BatchController.set_command``: those of one command, each one value
    for every controller or one per controller."""

    gait: str | Sequence[str] | None
    step_size: npt.ArrayLike | None
    step_height: npt.ArrayLike | None
    direction: npt.ArrayLike | None
    turn: npt.ArrayLike | None
    frequency: npt.ArrayLike | None
    body_height: npt.ArrayLike | None
    body_shift: npt.ArrayLike | None
    foot_radial: npt.ArrayLike | None
    foot_tangential: npt.ArrayLike | None

class _ActionKeywords(TypedDict, total=False):
    """The ``[action]`` keywords of the pipeline spec (``spec_keywords()``); None keeps the
    spec's value."""

    action_mode: str | None
    step_size_range_m: tuple[float, float] | None
    step_height_range_m: tuple[float, float] | None
    frequency_range_hz: tuple[float, float] | None
    gait_hysteresis: float | None

class _SpecKeywords(_ActionKeywords, total=False):
    """Every keyword of the pipeline spec (``spec_keywords()``): the value fields of its
    ``[action]``, ``[timings]`` and ``[task]`` tables and ``use_imu``, by their field names;
    None keeps the spec's value."""

    use_imu: bool | None
    control_dt_s: float | None
    physics_dt_s: float | None
    ticks_per_step: int | None
    substeps: int | None
    w_velocity: float | None
    w_yaw: float | None
    w_energy: float | None
    w_stability: float | None
    w_fall: float | None
    velocity_width: float | None
    yaw_width: float | None
    height_scale: float | None
    fall_height_m: float | None
    fall_tilt_rad: float | None
    slope_tan: float | None
    stall_torque_nm: float | None

def gait_names() -> list[str]: ...
def gait_table(name: str) -> tuple[list[float], float, float]: ...
def measure_transition(
    start: str,
    to: str,
    frequency: float,
    duration: float = 8.0,
    dt: float = 0.001,
    *,
    perturb: float = 0.0,
    **fields: Unpack[_CpgKeywords],
) -> _Transition: ...

@final
class CpgNetwork:
    def __new__(
        cls,
        gait: str | None = None,
        frequency: float | None = None,
        *,
        phases: _SixFloats | None = None,
        **fields: Unpack[_CpgKeywords],
    ) -> CpgNetwork: ...
    def set_gait(self, name: str) -> None: ...
    def set_frequency(self, hz: _SixFloats) -> None: ...
    def set_amplitude(self, x: _SixFloats) -> None: ...
    def set_offset(self, x: _SixFloats) -> None: ...
    def set_phases(self, x: _SixFloats) -> None: ...
    def settle(self) -> None: ...
    def step(self, dt: float) -> _FloatArray: ...
    def simulate(
        self,
        duration: float,
        dt: float,
        events: list[tuple[float, dict[str, Any]]] | None = None,
    ) -> dict[str, npt.NDArray[Any]]: ...
    def max_phase_error(self) -> float: ...
    @property
    def phase(self) -> _FloatArray: ...
    @property
    def phase_rate(self) -> _FloatArray: ...
    @property
    def amplitude(self) -> _FloatArray: ...
    @property
    def offset(self) -> _FloatArray: ...
    @property
    def output(self) -> _FloatArray: ...
    @property
    def coupling_term(self) -> _FloatArray: ...
    @property
    def psi(self) -> _FloatArray: ...
    @property
    def frequency(self) -> _FloatArray: ...
    @property
    def gait(self) -> str: ...
    @property
    def time(self) -> float: ...
    @property
    def variant(self) -> str: ...

@final
class RobotGeometry:
    @staticmethod
    def paper() -> RobotGeometry: ...
    @staticmethod
    def from_toml(path: str | PathLike[str]) -> RobotGeometry: ...
    @staticmethod
    def from_toml_str(text: str) -> RobotGeometry: ...
    def to_toml(self) -> str: ...
    def neutral_foot(self, leg: int) -> _FloatArray: ...
    def forward(self, leg: int, q: Sequence[float]) -> _FloatArray: ...
    def inverse(self, leg: int, target: Sequence[float]) -> tuple[_FloatArray, bool]: ...
    def jacobian(self, leg: int, q: Sequence[float]) -> _FloatArray: ...
    @property
    def hip_radius(self) -> float: ...
    @property
    def coxa(self) -> float: ...
    @property
    def femur(self) -> float: ...
    @property
    def tibia(self) -> float: ...
    @property
    def body_height(self) -> float: ...
    @property
    def mount_angles(self) -> _FloatArray: ...
    @property
    def joint_limits(self) -> _FloatArray: ...

@final
class Controller:
    def __new__(
        cls,
        geometry: RobotGeometry | None = None,
        *,
        spec: str | None = None,
        **fields: Unpack[_ControllerKeywords],
    ) -> Controller: ...
    def set_command(self, **fields: Unpack[_CommandFields]) -> None: ...
    def step(self, dt: float) -> _TickResult: ...
    def stability_margin(
        self,
        parked: Sequence[int] = ...,
        settle: float = 4.0,
        duration: float = 2.0,
        dt: float = 0.01,
    ) -> _Margin: ...
    def damage_posture(self, parked: Sequence[int]) -> _DamagePosture: ...
    @property
    def command(self) -> _CommandDict: ...
    @property
    def time(self) -> float: ...
    @property
    def phase(self) -> _FloatArray: ...
    @property
    def output(self) -> _FloatArray: ...
    def observation(
        self,
        position: npt.NDArray[np.uint16],
        speed: npt.NDArray[np.uint16],
        load: npt.NDArray[np.uint16],
        imu: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None,
    ) -> _FloatArray: ...
    @property
    def geometry(self) -> RobotGeometry: ...

class _Readings(TypedDict):
    position: npt.NDArray[np.uint16]
    speed: npt.NDArray[np.uint16]
    load: npt.NDArray[np.uint16]

class _SimServoFields(TypedDict, total=False):
    """The keys of ``SimServoParams`` (``SimServoParams.ranges()`` gives their ranges)."""

    kp_nm_rad: float
    damping_nm_s_rad: float
    armature_kg_m2: float
    frictionloss_nm: float
    max_speed_rad_s: float
    delay_s: float
    backlash_rad: float
    force_limit_nm: float
    kv_nm_s_rad: float

@final
class SimServoParams:
    def __new__(cls, **fields: Unpack[_SimServoFields]) -> SimServoParams: ...
    def replace(self, **fields: Unpack[_SimServoFields]) -> SimServoParams: ...
    @staticmethod
    def load(spec: SimServoParams | dict[str, float] | str | PathLike[str]) -> SimServoParams: ...
    @staticmethod
    def ranges() -> dict[str, tuple[float, float]]: ...
    def as_dict(self) -> dict[str, float]: ...
    def to_toml(self) -> str: ...
    @property
    def filters_setpoints(self) -> bool: ...
    @property
    def kp_nm_rad(self) -> float: ...
    @property
    def damping_nm_s_rad(self) -> float: ...
    @property
    def armature_kg_m2(self) -> float: ...
    @property
    def frictionloss_nm(self) -> float: ...
    @property
    def max_speed_rad_s(self) -> float: ...
    @property
    def delay_s(self) -> float: ...
    @property
    def backlash_rad(self) -> float: ...
    @property
    def force_limit_nm(self) -> float: ...
    @property
    def kv_nm_s_rad(self) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class SetpointFilter:
    def __new__(
        cls, params: SimServoParams, n: int, nu: int, physics_dt_s: float
    ) -> SetpointFilter: ...
    def reset(self, i: int, q: Sequence[float] | _FloatArray) -> None: ...
    def apply(self, setpoints: _FloatArray, env: int = 0) -> None: ...
    def played(self, i: int) -> _FloatArray: ...

@final
class SimServos:
    def __new__(
        cls,
        angles: _FloatArray,
        geometry: RobotGeometry | None = None,
        signs: _FloatArray | None = None,
        offsets_rad: _FloatArray | None = None,
    ) -> SimServos: ...
    def follow(self, goals: npt.NDArray[np.uint16], dt: float, substeps: int) -> _FloatArray: ...
    def drive(
        self, controller: Controller, ticks: int, control_dt_s: float, dt: float, substeps: int
    ) -> _FloatArray: ...
    def readings(
        self,
        angles: _FloatArray,
        velocities: _FloatArray,
        torques: _FloatArray,
        stall_torque_nm: float | None = None,
    ) -> _Readings: ...

class _Decoded(TypedDict):
    gait: str
    step_size: list[float]
    step_height: list[float]
    direction: float
    turn: float
    frequency: float
    body_height: NotRequired[float]
    body_shift: NotRequired[list[float]]
    foot_radial: NotRequired[list[float]]
    foot_tangential: NotRequired[list[float]]

class _Margin(TypedDict):
    min_m: float
    mean_m: float
    unstable_fraction: float

class _DamagePosture(_Margin):
    body_height: float
    body_shift: list[float]
    foot_radial: list[float]
    foot_tangential: list[float]

@final
class ActionDecoder:
    def __new__(
        cls,
        spec: str | None = None,
        **fields: Unpack[_ActionKeywords],
    ) -> ActionDecoder: ...
    def decode(self, action: Sequence[float] | _FloatArray) -> _Decoded: ...

@final
class Policy:
    def __new__(cls, path: str | PathLike[str]) -> Policy: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def metadata(self) -> dict[str, str]: ...
    def act(self, obs: Sequence[float] | _FloatArray) -> _FloatArray: ...
    def act_batch(self, obs: _FloatArray) -> _FloatArray: ...

@final
class ServoFault:
    """A servo fault: which servo, what it read, what was allowed."""

    @property
    def kind(self) -> str: ...
    @property
    def servo_id(self) -> int: ...
    @property
    def joint(self) -> int: ...
    @property
    def reading(self) -> float: ...
    @property
    def limit(self) -> tuple[float, float]: ...
    @property
    def alarms(self) -> list[str]: ...
    @property
    def message(self) -> str: ...

class ServoFaultError(RuntimeError):
    """A servo fault that refused the start; ``.fault`` is the ``ServoFault``."""

    fault: ServoFault

@final
class RobotRuntime:
    def __new__(
        cls,
        config: str | None = None,
        port: str | None = None,
        log: str | None = None,
        spec: str | None = None,
    ) -> RobotRuntime: ...
    @property
    def period(self) -> float: ...
    @property
    def action_len(self) -> int: ...
    def encode_action(self, **fields: Unpack[_CommandFields]) -> _FloatArray: ...
    @property
    def observation_len(self) -> int: ...
    @property
    def action_table(self) -> dict[str, Any]: ...
    @property
    def ticks_per_step(self) -> int: ...
    @property
    def gait(self) -> str: ...
    def reset_policy(self) -> None: ...
    def start(self) -> None: ...
    def step(
        self, action: _FloatArray, task: Sequence[float]
    ) -> tuple[_FloatArray, ServoFault | None]: ...
    def observation(self, task: Sequence[float]) -> _FloatArray: ...
    def settle(self) -> None: ...
    def close(self) -> None: ...

@final
class BatchController:
    def __new__(
        cls,
        n: int,
        geometry: RobotGeometry | None = None,
        *,
        spec: str | None = None,
        **fields: Unpack[_ControllerKeywords],
    ) -> BatchController: ...
    def __len__(self) -> int: ...
    def set_command(self, **fields: Unpack[_BatchCommandFields]) -> None: ...
    def step(self, dt: float) -> _TickResult: ...
    def command(self, k: int) -> _CommandDict: ...

@final
class BatchEngine:
    """N simulated robots' policy steps (``hexapod_core::engine``); keywords left out take
    the core's defaults (``BatchEngine.defaults()``)."""

    def __new__(
        cls,
        n: int,
        *,
        nq: int,
        nv: int,
        state_size: int,
        mass: float,
        geometry: RobotGeometry | None = None,
        spec: str | None = None,
        **fields: Unpack[_SpecKeywords],
    ) -> BatchEngine: ...
    @staticmethod
    def defaults() -> dict[str, Any]: ...
    @property
    def resolved(self) -> dict[str, Any]: ...
    @property
    def spec(self) -> str: ...
    def __len__(self) -> int: ...
    @property
    def action_len(self) -> int: ...
    def encode_action(self, **fields: Unpack[_CommandFields]) -> _FloatArray: ...
    @property
    def observation_len(self) -> int: ...
    @property
    def command_index(self) -> int: ...
    @property
    def physics_steps(self) -> int: ...
    @property
    def ticks_per_step(self) -> int: ...
    @staticmethod
    def stats_names() -> list[str]: ...
    @staticmethod
    def observation_structure(use_imu: bool = False) -> dict[str, tuple[int, int]]: ...
    @staticmethod
    def reward_names() -> list[str]: ...
    @staticmethod
    def gait_labels() -> list[str]: ...
    def reset(
        self, env: int, qpos: _FloatArray, actuators_: _FloatArray, latency_ticks: int
    ) -> None: ...
    def set_actuators(self, env: int, actuators_: _FloatArray) -> None: ...
    def set_observation_delay(self, env: int, ticks: int) -> None: ...
    def observe_reset(
        self,
        env: int,
        qpos: _FloatArray,
        qvel: _FloatArray,
        ctrl: _FloatArray,
        task_command: tuple[float, float, float],
        out: _FloatArray,
        imu: _FloatArray | None = None,
    ) -> None: ...
    def act(self, actions: _FloatArray, setpoints: _FloatArray) -> None: ...
    def finish(
        self,
        states: _FloatArray,
        setpoints: _FloatArray,
        task_commands: _FloatArray,
        warned: npt.NDArray[np.bool_],
        obs: _FloatArray,
        stats: _FloatArray,
        imu: _FloatArray | None = None,
    ) -> None: ...
    def gait(self, env: int) -> str: ...
    def command(self, env: int) -> _CommandDict: ...
    def phase(self, env: int) -> _FloatArray: ...

def pipeline_spec(spec: str | Mapping[str, Any] | None = None) -> str: ...
def spec_keywords() -> list[str]: ...
def pipeline_spec_difference(a: str, b: str) -> str | None: ...
def robot_spec_difference(config: str | PathLike[str] | None, spec: str) -> str | None: ...
