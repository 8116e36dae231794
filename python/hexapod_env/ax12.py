"""The AX-12A on the Python side: its units come from the core (``rust/ax12``, exposed by
``hexapod_env._core``): stall torque and no-load speed, position ticks, the load register; and
the servo map that turns ticks into joint angles."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hexapod_env import _core

Array = npt.NDArray[np.float64]
#: The stall torque at 12 V [N·m]: the unit of the load register and the model's actuator
#: force range.
STALL_TORQUE_NM = float(_core.STALL_TORQUE_NM)
#: The no-load speed at 12 V (59 rpm) [rad/s]: the core's set-point speed limit.
NO_LOAD_SPEED_RAD_S = float(_core.NO_LOAD_SPEED_RAD_S)
#: One position tick [rad]: 300° over 1024 ticks.
RAD_PER_TICK = float(_core.RAD_PER_TICK)
#: The tick of the centre of travel (angle 0 before the servo map).
CENTER_TICK = float(_core.CENTER_TICK)
#: The largest position tick.
MAX_TICK = int(_core.MAX_TICK)
#: Load register: magnitude bits and the direction bit (AX-12A e-manual).
LOAD_MAGNITUDE, LOAD_DIRECTION = int(_core.MAGNITUDE_MASK), int(_core.CLOCKWISE_BIT)


def signed_load(raw: Array) -> Array:
    """Load registers → signed fractions of the stall torque (NaN stays NaN)."""
    out = np.full(raw.shape, np.nan)
    ok = np.isfinite(raw)
    r = raw[ok].astype(np.int64)
    out[ok] = np.where(r & LOAD_DIRECTION, -1.0, 1.0) * (r & LOAD_MAGNITUDE) / LOAD_MAGNITUDE
    return out


def ticks_to_angles(ticks: Array, signs: Array | float, offsets: Array | float) -> Array:
    """Servo ticks → joint angles [rad] through the servo map (``hexapod_core::servo``)."""
    return ((ticks - CENTER_TICK) * RAD_PER_TICK - offsets) / signs


def angles_to_ticks(q: Array, signs: Array | float, offsets: Array | float) -> Array:
    """Joint angles [rad] → servo ticks (unrounded) through the servo map."""
    return CENTER_TICK + (signs * q + offsets) / RAD_PER_TICK
