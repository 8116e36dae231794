"""The task: the velocity command an episode asks the robot to follow, and the reward for
following it. The reward terms are computed by the core's policy-step engine
(``hexapod_core::engine::TaskParams``); their weights and kernel widths are env keywords, the
``[task]`` fields of the pipeline spec (``spec_keywords()``), whose defaults are the core's."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hexapod_env.core import BatchEngine

Array = npt.NDArray[np.float64]
#: The task command's slice of the observation (the core's layout, ``task_command``).
TASK_COMMAND_SLICE = BatchEngine.observation_structure(False)["task_command"]
#: Entries of the task command: v_x, v_y [m/s] in the body's yaw frame, yaw rate [rad/s].
TASK_COMMAND_LEN = TASK_COMMAND_SLICE[1] - TASK_COMMAND_SLICE[0]
#: The reward terms, in the order of the core's step statistics (each also in ``info``).
REWARD_NAMES = BatchEngine.reward_names()


def sample_command(
    rng: np.random.Generator,
    speed_range: tuple[float, float],
    yaw_range: tuple[float, float],
) -> Array:
    """A task command (v_x, v_y [m/s] in the body's yaw frame, yaw rate [rad/s]): speed
    from ``speed_range``, direction uniform, yaw rate from ``yaw_range``."""
    speed = rng.uniform(*speed_range)
    direction = rng.uniform(-math.pi, math.pi)
    yaw = rng.uniform(*yaw_range)
    return np.array([speed * math.cos(direction), speed * math.sin(direction), yaw])
