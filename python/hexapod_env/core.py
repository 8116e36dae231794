"""The public names of the Rust core (``hexapod_env._core``), re-exported."""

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
)

__all__ = [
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
]
