"""The task: the velocity command an episode asks the robot to follow. Its reward terms are
computed by the core's policy-step engine (``hexapod_core::engine::TaskParams``)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def sample_command(
    rng: np.random.Generator,
    speed_range: tuple[float, float],
    yaw_range: tuple[float, float],
) -> Array:
    """A task command (v_x, v_y [m/s] in the body's heading frame, yaw rate [rad/s]): speed
    from ``speed_range``, direction uniform, yaw rate from ``yaw_range``."""
    speed = rng.uniform(*speed_range)
    direction = rng.uniform(-math.pi, math.pi)
    yaw = rng.uniform(*yaw_range)
    return np.array([speed * math.cos(direction), speed * math.sin(direction), yaw])
