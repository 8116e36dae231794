"""The AX-12A on the Python side, in one place (the core's are in
``rust/hexapod-core/src/servo.rs``): its stall torque and no-load speed, position ticks, the
load register, and the servo map that turns ticks into joint angles."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hexapod_env.core import BatchEngine

Array = npt.NDArray[np.float64]
#: The stall torque at 12 V [N·m]: the core's (``BatchEngine.defaults()["stall_torque"]``),
#: the unit of the load register and the model's actuator force range.
STALL_TORQUE_NM = float(BatchEngine.defaults()["stall_torque"])
#: The no-load speed at 12 V (59 rpm) [rad/s]: the core's set-point speed limit.
NO_LOAD_SPEED_RAD_S = 59.0 * 2.0 * math.pi / 60.0

#: One position tick [rad]: 300° over 1024 ticks.
RAD_PER_TICK = 300.0 / 1024.0 * math.pi / 180.0
#: The tick of the centre of travel (angle 0 before the servo map).
CENTER_TICK = 512.0
#: The largest position tick.
MAX_TICK = 1023
#: Load register: magnitude bits and the direction bit (AX-12A e-manual).
LOAD_MAGNITUDE, LOAD_DIRECTION = 0x3FF, 0x400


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
