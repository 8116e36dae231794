"""hexapod_env: CPG gait control of a six-legged robot.

The locomotion core (CPG network, foot trajectories, leg kinematics, AX-12A servo commands)
is Rust, in the private module ``hexapod_env._core``; ``hexapod_env.core`` re-exports it.
"""

import gymnasium as _gym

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

_gym.register(id="HexapodCPG-v0", entry_point="hexapod_env.envs:HexapodCPGEnv")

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
