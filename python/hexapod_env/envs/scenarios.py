"""Scenarios where the choice of gait matters: payload, lateral pushes, a slow telemetry
link, a locked joint, and legs that fail mid-episode (each an env keyword; off by default).

- ``payload_fraction`` (0.0): extra mass on the body, as a share of the robot's own mass;
  a ``(low, high)`` pair is sampled per episode.
- ``push_impulse`` (0.0 N·s): a lateral push at a random time in ``push_time_range``
  ((2.0, 8.0) s): the body's velocity changes by impulse / mass, left or right at random.
- ``observation_delay_ticks`` (0): the servo readings the policy sees are this many
  control ticks old (fewer than a policy step).
- ``locked_joints`` (()): servos (``3·leg + joint``) stuck at their starting angle.
- ``failed_legs`` (()): legs (0–5) whose servos lose torque at ``failure_time_s`` (4.0 s).
- ``random_failure_prob`` (0.0): per episode, the chance that 1 …
  ``random_failure_max_legs`` (2) random legs fail at a random time in
  ``random_failure_time_range`` ((1.0, 10.0) s); for training.

Draws come from the env's own random stream at reset, after those of the domain
randomisation and only for the options that are on, so episodes without scenarios are the
same as before and every scenario is seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.core import JOINT_NAMES, LEG_NAMES

Array = npt.NDArray[np.float64]
#: Legs and servos (the core's).
LEGS = len(LEG_NAMES)
JOINTS = LEGS * len(JOINT_NAMES)


def _pair(name: str, v: Any, lo: float, hi: float) -> tuple[float, float]:
    ok = (
        isinstance(v, tuple | list)
        and len(v) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        and lo <= v[0] <= v[1] <= hi
    )
    if not ok:
        raise ValueError(f"{name} = {v!r}: expected (low, high) with {lo} <= low <= high <= {hi}")
    return float(v[0]), float(v[1])


def _legs(name: str, v: Any, n: int) -> tuple[int, ...]:
    items = tuple(v)
    if not all(isinstance(x, int | np.integer) and 0 <= x < n for x in items):
        raise ValueError(f"{name} = {list(items)}: entries are whole numbers 0 ..= {n - 1}")
    return tuple(sorted({int(x) for x in items}))


@dataclass(frozen=True)
class Scenario:
    """The scenario keywords (module docstring), checked."""

    payload_fraction: float | tuple[float, float] = 0.0
    push_impulse: float = 0.0
    push_time_range: tuple[float, float] = (2.0, 8.0)
    observation_delay_ticks: int = 0
    locked_joints: tuple[int, ...] = ()
    failed_legs: tuple[int, ...] = ()
    failure_time_s: float = 4.0
    random_failure_prob: float = 0.0
    random_failure_max_legs: int = 2
    random_failure_time_range: tuple[float, float] = (1.0, 10.0)
    payload: tuple[float, float] = field(init=False, default=(0.0, 0.0))

    def __post_init__(self) -> None:
        p = self.payload_fraction
        if isinstance(p, tuple | list):
            pair = _pair("payload_fraction", p, 0.0, 5.0)
        elif isinstance(p, int | float) and not isinstance(p, bool) and 0.0 <= p <= 5.0:
            pair = (float(p), float(p))
        else:
            raise ValueError(f"payload_fraction = {p!r}: expected 0 ..= 5 or a (low, high) pair")
        object.__setattr__(self, "payload", pair)
        for name, v, hi in (
            ("push_impulse", self.push_impulse, 100.0),
            ("failure_time_s", self.failure_time_s, 1e6),
            ("random_failure_prob", self.random_failure_prob, 1.0),
        ):
            if not (isinstance(v, int | float) and not isinstance(v, bool) and 0.0 <= v <= hi):
                raise ValueError(f"{name} = {v!r} is out of range: allowed 0 ..= {hi}")
        _pair("push_time_range", self.push_time_range, 0.0, 1e6)
        _pair("random_failure_time_range", self.random_failure_time_range, 0.0, 1e6)
        d = self.observation_delay_ticks
        if not (isinstance(d, int | np.integer) and not isinstance(d, bool) and d >= 0):
            raise ValueError(f"observation_delay_ticks = {d!r}: expected a whole number >= 0")
        m = self.random_failure_max_legs
        if not (isinstance(m, int | np.integer) and 1 <= m <= LEGS):
            raise ValueError(f"random_failure_max_legs = {m!r}: allowed 1 ..= {LEGS}")
        object.__setattr__(
            self, "locked_joints", _legs("locked_joints", self.locked_joints, JOINTS)
        )
        object.__setattr__(self, "failed_legs", _legs("failed_legs", self.failed_legs, LEGS))

    @property
    def active(self) -> bool:
        return (
            self.payload != (0.0, 0.0)
            or self.push_impulse > 0
            or bool(self.locked_joints)
            or bool(self.failed_legs)
            or self.random_failure_prob > 0
        )


@dataclass
class EpisodeEvents:
    """One env's scenario events of the current episode."""

    push_at_s: float = math.inf
    push_sign: float = 1.0
    fail_at_s: float = math.inf
    fail_legs: tuple[int, ...] = ()
    failed: bool = False
    pushed: bool = False


def draw(s: Scenario, rng: np.random.Generator) -> tuple[float, EpisodeEvents]:
    """The payload fraction and the events of an episode (draws only for options that are
    on, in this order: payload, push, random failure)."""
    ev = EpisodeEvents()
    lo, hi = s.payload
    payload = float(rng.uniform(lo, hi)) if hi > lo else lo
    if s.push_impulse > 0:
        ev.push_at_s = float(rng.uniform(*s.push_time_range))
        ev.push_sign = 1.0 if rng.random() < 0.5 else -1.0
    if s.failed_legs:
        ev.fail_at_s, ev.fail_legs = s.failure_time_s, s.failed_legs
    if s.random_failure_prob > 0 and rng.random() < s.random_failure_prob:
        k = int(rng.integers(1, s.random_failure_max_legs + 1))
        legs = rng.choice(LEGS, size=k, replace=False)
        ev.fail_at_s = float(rng.uniform(*s.random_failure_time_range))
        ev.fail_legs = tuple(sorted({*ev.fail_legs, *(int(x) for x in legs)}))
    return payload, ev


def push_velocity(impulse: float, mass: float, quat: Array, sign: float) -> Array:
    """The body's velocity change [m/s] (world frame, x and y) of a lateral push: impulse /
    mass along the body's y axis (left for sign +1), horizontal."""
    w, x, y, z = quat
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    dv = sign * impulse / mass
    return np.array([-math.sin(yaw) * dv, math.cos(yaw) * dv])
