"""hexapod_env: CPG gait control of a six-legged robot.

The locomotion core (CPG network, foot trajectories, leg kinematics, AX-12A servo commands)
is Rust, in the private module ``hexapod_env._core``; ``hexapod_env.core`` re-exports it.
"""

import gymnasium as _gym

from hexapod_env._core import __version__
from hexapod_env.core import *  # noqa: F403  (the public names, listed once in core.py)
from hexapod_env.core import __all__ as _core_names
from hexapod_env.envs.real_env import RealHexapodEnv

_gym.register(
    id="HexapodCPG-v0",
    entry_point="hexapod_env.envs:HexapodCPGEnv",
    vector_entry_point="hexapod_env.envs.vector_env:HexapodCPGVectorEnv",
)

__all__ = [*_core_names, "RealHexapodEnv", "__version__"]
