"""The public names of the Rust core (``hexapod_env._core``), re-exported."""

from hexapod_env import _core
from hexapod_env._core import (
    ActionDecoder,
    BatchController,
    BatchEngine,
    Controller,
    CpgNetwork,
    Policy,
    RobotGeometry,
    ServoFault,
    ServoFaultError,
    SimServos,
    gait_names,
    gait_table,
    measure_transition,
    pipeline_spec,
    pipeline_spec_difference,
    robot_spec_difference,
    spec_keywords,
)

#: The legs (LF LM LR RR RM RF) and a leg's joints (coxa femur tibia), in the core's order.
LEG_NAMES: tuple[str, ...] = tuple(_core.LEG_NAMES)
JOINT_NAMES: tuple[str, ...] = tuple(_core.JOINT_NAMES)
#: The 18 servos' joints in the core's order (servo ``k`` = joint ``k % 3`` of leg ``k // 3``).
SERVO_NAMES = tuple(f"{leg}_{joint}" for leg in LEG_NAMES for joint in JOINT_NAMES)

__all__ = [
    "JOINT_NAMES",
    "LEG_NAMES",
    "SERVO_NAMES",
    "ActionDecoder",
    "BatchController",
    "BatchEngine",
    "Controller",
    "CpgNetwork",
    "Policy",
    "RobotGeometry",
    "ServoFault",
    "ServoFaultError",
    "SimServos",
    "gait_names",
    "gait_table",
    "measure_transition",
    "pipeline_spec",
    "pipeline_spec_difference",
    "robot_spec_difference",
    "spec_keywords",
]
