"""``Run``: what a robot or a simulation did, the one shape every recording is written from
(``hexapod_env.view``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.core import JOINT_NAMES as JOINTS  # noqa: F401 (hexapod_env.view exports it)
from hexapod_env.core import SERVO_NAMES

Array = npt.NDArray[np.float64]
#: The 18 joints in the core's order (``3·leg + joint``).
JOINT_NAMES = list(SERVO_NAMES)
REWARD_TERMS = ("velocity", "yaw", "energy", "stability", "fall")


@dataclass
class Run:
    """What a robot or a simulation did, one row per cycle or step at times ``t`` [s]; an
    array is NaN where a value was not measured that row, a field None where the source does
    not know it."""

    t: Array
    #: Present and goal positions (n, 18) [ticks].
    present: Array
    goal: Array | None = None
    #: Load (n, 18) [signed fraction of the stall torque], voltage [V], temperature [°C].
    load: Array | None = None
    voltage: Array | None = None
    temperature: Array | None = None
    #: CPG phases (n, 6) [rad] and the gait per row.
    cpg_phase: Array | None = None
    gait: list[str] | None = None
    #: The CPG command: step_size, step_height (n, 6), direction, turn, frequency (n,).
    command: dict[str, Array] | None = None
    #: Task command and measured velocity (n, 3): v_x, v_y [m/s], yaw rate [rad/s].
    task: Array | None = None
    velocity: Array | None = None
    #: Joints clamped per row, missed reads per row.
    clamped: list[list[int]] | None = None
    missed: Array | None = None
    #: Body pose (n, 7): position [m] and orientation quaternion (w, x, y, z) in the world.
    body: Array | None = None
    contacts: npt.NDArray[np.bool_] | None = None
    #: Reward terms by name (n,).
    rewards: dict[str, Array] | None = None
    #: (t, what, detail) of each event.
    events: list[tuple[float, str, str]] = field(default_factory=list)
    #: The servo map (18 signs and offsets [rad]) turning ticks into joint angles.
    signs: Array = field(default_factory=lambda: np.ones(18))
    offsets: Array = field(default_factory=lambda: np.zeros(18))


#: The CPG command's keys, the same in a log's ``command`` and the controller's dict.
COMMAND_KEYS = ("step_size", "step_height", "direction", "turn", "frequency")
#: The posture's keys and their shapes (a log written before the posture has none: zero).
POSTURE_KEYS = {"body_height": (), "body_shift": (2,), "foot_radial": (6,), "foot_tangential": (6,)}


def command_arrays(commands: list[dict[str, Any]]) -> dict[str, Array]:
    """The CPG commands of a run (a log's or the controller's) as arrays over time, with
    the commanded posture."""
    out = {k: np.array([c[k] for c in commands], dtype=float) for k in COMMAND_KEYS}
    for k, shape in POSTURE_KEYS.items():
        out[k] = np.array([c.get(k, np.zeros(shape)) for c in commands], dtype=float)
    return out
