"""The measurements behind claims.md that need no physics: every network's gait transitions
through the core's ``measure_transition`` and the three lower bounds on their time, a
frequency change mid-transition, forward Euler at the paper's control period, the phase
rates' jumps and accelerations, and the controller's peak joint speed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.core import (
    Controller,
    CpgNetwork,
    gait_names,
    gait_table,
    measure_transition,
)

GAITS = gait_names()
FREQUENCIES = (0.5, 1.0, 2.0, 3.0)
SETTLE_RAD = 0.05
Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Variant:
    """A network configuration compared in claims.md."""

    title: str
    kwargs: dict[str, float | str]
    perturb: float = 0.0


VARIANTS = (
    Variant("modified (the paper's network, α = 15)", {"variant": "modified"}),
    Variant(
        "leader-locked (this project's variant, κ = 80; not the paper's)",
        {"variant": "leader_locked"},
    ),
    Variant(
        "consensus (this project's variant, κ = 80; not the paper's)",
        {"variant": "consensus"},
    ),
    Variant("traditional, λ = 15 (ref. [31])", {"variant": "traditional", "coupling": 15.0}, 1e-3),
    Variant("traditional, λ = 5 (ref. [31])", {"variant": "traditional", "coupling": 5.0}, 1e-3),
)


@dataclass(frozen=True)
class Row:
    """One measured transition."""

    nu: float
    start: str
    to: str
    settle_s: float
    bound_s: float
    min_rate: float
    max_rate: float
    invalid: int

    @property
    def periods(self) -> float:
        return self.settle_s * self.nu

    @property
    def ratio(self) -> float:
        return self.settle_s / self.bound_s

    @property
    def bounds(self) -> tuple[float, float, float]:
        """The leader-fixed, threshold-matched and free-leader bounds [s] (``bounds``)."""
        return bounds(self.start, self.to, self.nu)

    @property
    def ratios(self) -> tuple[float, float, float]:
        """Transition time over each of the three bounds."""
        lead, thresh, free = self.bounds
        return self.settle_s / lead, self.settle_s / thresh, self.settle_s / free


def needed_shifts(start: str, to: str) -> Array:
    """Each leg's phase shift against leg 1 from ``start``'s phases to ``to``'s, the short
    way, in (−π, π] (a tie at ±π counts as +π, as eq. 17's wrap does here) [rad]."""
    a = np.array(gait_table(start)[0])
    b = np.array(gait_table(to)[0])
    e = np.mod(b - a + math.pi, 2 * math.pi) - math.pi
    e[np.abs(e + math.pi) < 1e-9] = math.pi
    return e


def bounds(start: str, to: str, nu: float) -> tuple[float, float, float]:
    """Lower bounds on the transition time [s] for phase rates within 2πν ± πν (a leg gains
    at most π rad per period on another at 2πν):

    - leader-fixed: leg 1 held at 2πν, every follower shifts its whole ``e_i``:
      max_i |e_i| / (πν);
    - threshold-matched: the same, but the settle test stops at SETTLE_RAD:
      max_i (|e_i| − SETTLE_RAD)⁺ / (πν);
    - free-leader: the leader may also move within (πν, 3πν), so all legs shift by a common
      s plus their e_i: min_s max_i |wrap(e_i − s)| / (πν) (leg 1's e is 0)."""
    e = needed_shifts(start, to)
    lead = float(np.abs(e).max()) / (math.pi * nu)
    thresh = max(0.0, float(np.abs(e).max()) - SETTLE_RAD) / (math.pi * nu)
    s = np.linspace(-math.pi, math.pi, 7201)
    d = np.abs(np.mod(e[None, :] - s[:, None] + math.pi, 2 * math.pi) - math.pi)
    free = float(d.max(axis=1).min()) / (math.pi * nu)
    return lead, thresh, free


def measure(v: Variant) -> list[Row]:
    """All 12 ordered pairs at every frequency for one variant."""
    rows = []
    for nu in FREQUENCIES:
        for a in GAITS:
            for b in GAITS:
                if a == b:
                    continue
                m = measure_transition(a, b, nu, 8.0, 0.001, perturb=v.perturb, **v.kwargs)
                rows.append(
                    Row(
                        nu,
                        a,
                        b,
                        m["settle_s"],
                        m["bound_s"],
                        m["min_rate"] / (math.pi * nu),
                        m["max_rate"] / (math.pi * nu),
                        m["invalid_turning_points"],
                    )
                )
    return rows


@dataclass(frozen=True)
class FrequencyChange:
    """One transition with the frequency changed half a period after the switch."""

    start: str
    to: str
    after_hz: float
    settle_s: float
    settle_cycles: float
    min_rate: float
    max_rate: float


def frequency_change(after_hz: float, start: str, to: str, dt: float = 1e-3) -> FrequencyChange:
    """Fig. 9's situation for one pair: the paper's network at 1 Hz switches gait at t = 0 and
    the frequency becomes ``after_hz`` at 0.5 s. The settle time (the last instant the largest
    pair error is ≥ SETTLE_RAD) is also counted in the leader's cycles, ∫ν dt; the phase rates
    in units of π times the frequency in force."""
    net = CpgNetwork(start, 1.0)
    net.set_gait(to)
    t = cycles = settle = settle_cycles = 0.0
    lo, hi = math.inf, -math.inf
    changed = False
    while t < 8.0 - 1e-12:
        if not changed and t >= 0.5 - 1e-12:
            net.set_frequency([after_hz] * 6)
            changed = True
        nu = float(net.frequency[0])
        net.step(dt)
        t += dt
        cycles += nu * dt
        r = net.phase_rate / (math.pi * net.frequency)
        lo, hi = min(lo, float(r.min())), max(hi, float(r.max()))
        if net.max_phase_error() >= SETTLE_RAD:
            settle, settle_cycles = t, cycles
    return FrequencyChange(start, to, after_hz, settle, settle_cycles, lo, hi)


def frequency_changes() -> list[FrequencyChange]:
    """Every ordered pair with the frequency kept at 1 Hz, raised to 2 Hz and lowered to
    0.5 Hz half a period after the switch."""
    return [
        frequency_change(f, a, b) for a in GAITS for b in GAITS if a != b for f in (1.0, 2.0, 0.5)
    ]


def euler_35ms(nu: float = 1.0, dt: float = 0.035) -> dict[str, dict[str, float]]:
    """Every ordered pair with forward Euler at ``dt`` (one substep a step): how many settle
    (largest pair error below SETTLE_RAD from some step to the end of 8 s), the slowest in
    periods and over the free-leader bound, and the phase-rate extremes [πν]."""
    nets: dict[str, dict[str, Any]] = {
        "modified (paper)": {"variant": "modified"},
        "leader-locked, κ = 80": {"variant": "leader_locked"},
        "consensus, κ = 80": {"variant": "consensus"},
        "consensus, κ = 40": {"variant": "consensus", "lock_gain": 40.0},
    }
    out: dict[str, dict[str, float]] = {}
    for name, kw in nets.items():
        settled, worst, worst_ratio = 0, 0.0, 0.0
        lo, hi = math.inf, -math.inf
        for a in GAITS:
            for b in GAITS:
                if a == b:
                    continue
                net = CpgNetwork(a, nu, integrator="euler", max_substep_s=dt, **kw)
                net.set_gait(b)
                last_bad, t = 0.0, 0.0
                for _ in range(round(8.0 / dt)):
                    r = net.phase_rate / (math.pi * nu)
                    lo, hi = min(lo, float(r.min())), max(hi, float(r.max()))
                    net.step(dt)
                    t += dt
                    if net.max_phase_error() >= SETTLE_RAD:
                        last_bad = t
                if last_bad < 8.0 - 1.5 * dt:
                    settled += 1
                    worst = max(worst, last_bad * nu)
                    worst_ratio = max(worst_ratio, last_bad / bounds(a, b, nu)[2])
        out[name] = {
            "settled": settled,
            "worst_periods": worst,
            "worst_free_ratio": worst_ratio,
            "min_rate": lo,
            "max_rate": hi,
        }
    return out


def peak_phase_acceleration(variant: str, nu: float = 1.0, dt: float = 1e-3) -> float:
    """The largest |θ̈| [rad/s²] of any leg over the 12 transitions at ``nu``: the largest
    change of θ̇ between consecutive samples ``dt`` apart, over ``dt``, from the step after
    the switch on (a jump of θ̇, as eq. 17's at ±π, counts as its change over one step)."""
    worst = 0.0
    for a in GAITS:
        for b in GAITS:
            if a == b:
                continue
            s = CpgNetwork(a, nu, variant=variant).simulate(4.0, dt, events=[(1.0, {"gait": b})])
            step = np.abs(np.diff(s["phase_rate"], axis=0))
            after = s["t"][1:] > 1.0 + 2.5 * dt
            worst = max(worst, float(step[after].max()) / dt)
    return worst


def largest_rate_jump(nu: float = 1.0, dt: float = 1e-3) -> tuple[float, float]:
    """The largest change of any θ̇ between consecutive samples [rad/s] over all 12
    transitions of the paper's network, and in steady walking."""
    worst = steady = 0.0
    for a in GAITS:
        for b in GAITS:
            if a == b:
                continue
            s = CpgNetwork(a, nu).simulate(4.0, dt, events=[(1.0, {"gait": b})])
            jump = np.abs(np.diff(s["phase_rate"], axis=0))
            before = s["t"][1:] < 1.0
            worst = max(worst, float(jump[~before].max()))
            steady = max(steady, float(jump[before].max()))
    return worst, steady


def peak_joint_speed(gait: str, hz: float) -> float:
    """The largest joint speed [rad/s] the controller commands over 2 s of steady walking
    (50 mm steps, 30 mm high) at ``hz``."""
    ctl = Controller()
    ctl.set_command(gait=gait, step_size=0.05, step_height=0.03, frequency=hz)
    peak = 0.0
    for k in range(3000):
        o = ctl.step(0.002)
        if k >= 2000:
            peak = max(peak, float(np.abs(o["joint_velocities"]).max()))
    return peak


#: "No effect" of a frequency change on a transition: its length in the leader's cycles
#: within this many cycles of the same transition at a constant frequency.
NO_EFFECT_CYCLES = 0.1


def verdict(met: int, cases: int) -> str:
    """The verdict of a claim tested on ``cases`` cases, ``met`` of which meet its
    criterion: "holds" when all do, "partly holds" when at least half do, "does not hold"
    otherwise (and for no case at all)."""
    if not 0 <= met <= cases:
        raise ValueError(f"met = {met}: expected 0 ..= cases = {cases}")
    if cases and met == cases:
        return "holds"
    if cases and 2 * met >= cases:
        return "partly holds"
    return "does not hold"
