"""hexapod_env: CPG gait control of a six-legged robot.

The locomotion core (CPG network, foot trajectories, leg kinematics, AX-12A servo commands)
is Rust, in the private module ``hexapod_env._core``; ``hexapod_env.core`` re-exports it.
"""

from hexapod_env._core import __version__
from hexapod_env.core import (
    BatchController,
    Controller,
    CpgNetwork,
    RobotGeometry,
    SimServos,
    gait_names,
    gait_table,
    measure_transition,
)

__all__ = [
    "BatchController",
    "Controller",
    "CpgNetwork",
    "RobotGeometry",
    "SimServos",
    "__version__",
    "gait_names",
    "gait_table",
    "measure_transition",
]
