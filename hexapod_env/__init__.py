"""hexapod_env: CPG gait control of a six-legged robot.

The locomotion core (CPG network, foot trajectories, leg kinematics, AX-12A servo commands)
is Rust, in ``hexapod_env._core``; this package is its Python face.
"""

from hexapod_env._core import __version__, gait_names, gait_table

__all__ = ["__version__", "gait_names", "gait_table"]
