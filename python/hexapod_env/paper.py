"""Reproduce the paper's figures and check its claims.

``python -m hexapod_env.paper --out DIR`` writes ``fig06.png``, ``fig08.png``, ``fig09.png``,
``fig10.png``, ``fig11.png``, ``fig12.png``, ``foot_slip.png``, ``paper.json`` (every number,
with the commit it ran at) and ``claims.md`` to DIR, from the Rust core with the paper's
parameters (α = 15, μa = μc = 3, ν in Hz: docs/paper.md, "Units and frames"). With ``--sim``
it first runs the MuJoCo measurements of ``hexapod_env.measure_sim`` into DIR; claims.md
includes them whenever DIR holds their ``sim.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

from hexapod_env.core import (  # noqa: E402
    Controller,
    CpgNetwork,
    gait_names,
    gait_table,
    measure_transition,
)

GAITS = gait_names()
FREQUENCIES = (0.5, 1.0, 2.0, 3.0)
SETTLE_RAD = 0.05
LEGS = range(6)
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


def _lanes(ax: plt.Axes, t: Array, y: Array, label: str, switch: Sequence[float] = ()) -> None:
    for i in LEGS:
        ax.plot(t, y[:, i], lw=1.2, label=f"{label} {i + 1}")
    for s in switch:
        ax.axvline(s, color="k", ls="--", lw=0.8)
    ax.grid(alpha=0.3)


def fig06(out: Path) -> None:
    """Fig. 6: outputs, z and u of legs 1–3 in rice gait at ν = 3 Hz."""
    ctl = Controller()
    ctl.set_command(gait="rice", step_size=0.05, step_height=0.03, frequency=3.0)
    dt, n = 0.001, 3000
    r, z, u, t = [], [], [], []
    neutral = np.array([ctl.geometry.neutral_foot(i) for i in LEGS])
    for _ in range(n):
        o = ctl.step(dt)
        d = o["foot_positions"] - neutral
        r.append(ctl.output)
        z.append(d[:, 2])
        u.append(d[:, 0])
        t.append(o["time"])
    keep = np.array(t) >= 2.0
    ta = np.array(t)[keep]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, data, name in zip(axes, (r, z, u), ("r [m]", "z [m]", "u [m]"), strict=True):
        a = np.array(data)[keep]
        for i in range(3):
            ax.plot(ta, a[:, i], label=f"leg {i + 1}")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[0].set_title("Fig. 6: rice gait, ν = 3 Hz, 50 mm steps, 30 mm high (legs 4–6 = 1–3)")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "fig06.png", dpi=110)
    plt.close(fig)


def fig08(out: Path) -> None:
    """Fig. 8: step size 5 → 70 mm and height 10 → 50 mm at once, μa = μc = 3."""
    ctl = Controller(max_step_height=0.06)
    ctl.set_command(gait="tripod", step_size=0.005, step_height=0.01, frequency=1.0)
    dt = 0.005
    neutral = ctl.geometry.neutral_foot(0)
    t, r, foot = [], [], []
    for k in range(int(10.0 / dt)):
        if k == int(3.0 / dt):
            ctl.set_command(step_size=0.07, step_height=0.05)
        o = ctl.step(dt)
        t.append(o["time"])
        r.append(ctl.output[0])
        foot.append(o["foot_positions"][0] - neutral)
    f = np.array(foot)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.plot(t, np.array(r) * 1000)
    a1.axvline(3.0, color="k", ls="--", lw=0.8)
    a1.set_xlabel("t [s]")
    a1.set_ylabel("r₁ [mm]")
    a1.set_title("oscillator 1: amplitude and offset change together")
    a1.grid(alpha=0.3)
    sc = a2.scatter(f[:, 0] * 1000, f[:, 2] * 1000, c=t, s=3, cmap="viridis")
    a2.set_xlabel("u along the heading [mm]")
    a2.set_ylabel("z [mm]")
    a2.set_title("foot 1 path (colour: time)")
    a2.set_aspect("equal")
    a2.grid(alpha=0.3)
    fig.colorbar(sc, ax=a2, label="t [s]")
    fig.suptitle("Fig. 8: step size 5 → 70 mm and step height 10 → 50 mm at t = 3 s")
    fig.tight_layout()
    fig.savefig(out / "fig08.png", dpi=110)
    plt.close(fig)


def fig09(out: Path) -> None:
    """Fig. 9: transitions through all gaits while ν changes 2.5 → 7.5 Hz."""
    net = CpgNetwork("wave", 2.5)
    events = [
        (1.0, {"gait": "tetrapod"}),
        (2.0, {"gait": "rice", "frequency": 5.0}),
        (3.0, {"gait": "tripod", "frequency": 7.5}),
        (4.0, {"gait": "wave", "frequency": 5.0}),
    ]
    s = net.simulate(5.0, 0.0005, events=events)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    switches = [e[0] for e in events]
    _lanes(a1, s["t"], s["output"], "osc", switches)
    a1.set_ylabel("r")
    a1.legend(ncol=6, fontsize=8, loc="upper right")
    a1.set_title("Fig. 9: wave → tetrapod → rice → tripod → wave, ν 2.5 → 5 → 7.5 → 5 Hz")
    _lanes(a2, s["t"], s["coupling_term"], "D", switches)
    a2.set_ylabel("D_i (eq. 17)")
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "fig09.png", dpi=110)
    plt.close(fig)


def _rice_to_tripod(out: Path, name: str, title: str, net: CpgNetwork, at: float) -> None:
    s = net.simulate(8.0, 0.001, events=[(at, {"gait": "tripod"})])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    _lanes(a1, s["t"], s["output"], "osc", [at])
    a1.set_ylabel("r")
    a1.legend(ncol=6, fontsize=8, loc="upper right")
    a1.set_title(title)
    _lanes(a2, s["t"], s["phase_rate"] / math.pi, "θ̇/π", [at])
    a2.axhline(1.0, color="grey", lw=0.6)
    a2.axhline(3.0, color="grey", lw=0.6)
    a2.set_ylabel("θ̇_i / (π·1 Hz)")
    a2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)


def _perturbed(net: CpgNetwork, amount: float) -> CpgNetwork:
    net.set_phases([p + amount * k for k, p in enumerate(net.phase)])
    return net


def figs10_12(out: Path) -> None:
    """Fig. 10–12: rice → tripod with the modified and the traditional networks."""
    _rice_to_tripod(
        out,
        "fig10.png",
        "Fig. 10: modified CPG (α = 15), rice → tripod at t = 4.1 s, ν = 1 Hz",
        CpgNetwork("rice", 1.0),
        4.1,
    )
    for name, lam in (("fig11.png", 15.0), ("fig12.png", 5.0)):
        net = _perturbed(CpgNetwork("rice", 1.0, variant="traditional", coupling=lam), 1e-3)
        _rice_to_tripod(
            out,
            name,
            f"Fig. {name[3:5]}: traditional CPG (λ = {lam:g}), rice → tripod at t = 4 s, ν = 1 Hz",
            net,
            4.0,
        )


def stance_speed_spread(profile: str, gait: str, seconds: float = 4.0) -> tuple[Array, Array]:
    """Spread (max − min) of the stance feet's speeds at each instant [m/s], after 4 s."""
    ctl = Controller(stance_profile=profile)
    ctl.set_command(gait=gait, step_size=0.05, step_height=0.03, frequency=1.0)
    dt = 0.002
    for _ in range(int(4.0 / dt)):
        prev = ctl.step(dt)
    t, spread = [], []
    for _ in range(int(seconds / dt)):
        o = ctl.step(dt)
        stance = ~(o["swing"] | prev["swing"])
        v = np.linalg.norm(o["foot_positions"] - prev["foot_positions"], axis=1) / dt
        if stance.sum() >= 2:
            t.append(o["time"])
            spread.append(float(v[stance].max() - v[stance].min()))
        prev = o
    return np.array(t), np.array(spread)


def foot_slip(out: Path) -> dict[tuple[str, str], float]:
    """The foot-slip figure; returns the largest spread per (profile, gait) [m/s]."""
    worst: dict[tuple[str, str], float] = {}
    fig, axes = plt.subplots(len(GAITS), 1, figsize=(10, 8), sharex=True)
    for ax, gait in zip(axes, GAITS, strict=True):
        for profile in ("cubic", "linear"):
            t, s = stance_speed_spread(profile, gait)
            worst[(profile, gait)] = float(s.max())
            ax.plot(t, s * 1000, label=f"{profile} stance")
        ax.set_ylabel(f"{gait}\n[mm/s]")
        ax.set_ylim(-10, 250)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[0].set_title(
        "Spread of stance-foot speeds at each instant (kinematic, body frame), 50 mm at 1 Hz"
    )
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "foot_slip.png", dpi=110)
    plt.close(fig)
    return worst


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


def _table(rows: list[Row]) -> str:
    lines = [
        "| ν [Hz] | from → to | time [s] | periods | / leader-fixed | / threshold | "
        "/ free-leader | min rate [πν] | max rate [πν] | invalid turning points |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        q = r.ratios
        lines.append(
            f"| {r.nu:g} | {r.start} → {r.to} | {r.settle_s:.3f} | {r.periods:.2f} | "
            f"{q[0]:.2f} | {q[1]:.2f} | {q[2]:.2f} | {r.min_rate:.2f} | {r.max_rate:.2f} | "
            f"{r.invalid} |"
        )
    return "\n".join(lines)


def _summary(title: str, rows: list[Row]) -> str:
    inside = all(1.0 < r.min_rate and r.max_rate < 3.0 for r in rows)
    invalid = sum(r.invalid for r in rows)
    settled = [r for r in rows if not math.isnan(r.settle_s)]
    worst = max(settled, key=lambda r: r.periods)
    worst_ratio = {nu: max(r.ratio for r in rows if r.nu == nu) for nu in FREQUENCIES}
    ratios = ", ".join(f"{nu:g} Hz: {x:.2f}×" for nu, x in worst_ratio.items())
    lo = min(r.min_rate for r in rows)
    hi = max(r.max_rate for r in rows)
    three = [max(r.ratios[k] for r in settled) for k in range(3)]
    return (
        f"- **{title}**: phase rates {'stay' if inside else 'do not stay'} inside (πν, 3πν) "
        f"(observed {lo:.2f}–{hi:.2f} πν); {invalid} invalid turning points in all "
        f"{len(rows)} transitions; {len(settled)}/{len(rows)} settle within 8 s; "
        f"the slowest takes {worst.periods:.2f} periods ({worst.start} → {worst.to} at "
        f"{worst.nu:g} Hz); worst ratio to the leader-fixed bound per frequency: {ratios}; "
        f"worst ratio over all to the leader-fixed, threshold-matched and free-leader bounds: "
        f"{three[0]:.2f}×, {three[1]:.2f}×, {three[2]:.2f}×."
    )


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
                net = CpgNetwork(a, nu, integrator="euler", max_substep=dt, **kw)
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


#: The AX-12A's no-load speed at 12 V [rad/s] (59 rpm).
AX12_NO_LOAD_RAD_S = 59.0 * 2.0 * math.pi / 60.0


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


def commit_id(out: Path) -> str:
    """The checkout's commit id (``+dirty`` with uncommitted changes to tracked files outside
    the output folder ``out``)."""
    from hexapod_env.measure_sim import commit_id as cid

    return cid(exclude=out)


def _head(cols: list[str]) -> str:
    """A markdown table's header and rule."""
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols)


def _sim_claims(sim: dict[str, Any]) -> str:
    """The MuJoCo section of claims.md from ``sim.json``."""
    slip = sim["slip"]
    slip_rows = "\n".join(
        f"| {g} | {slip[f'cubic/{g}']['slip_speed_mm_s']:.1f} | "
        f"{slip[f'linear/{g}']['slip_speed_mm_s']:.1f} | "
        f"{slip[f'cubic/{g}']['slip_per_cycle_mm']:.1f} | "
        f"{slip[f'linear/{g}']['slip_per_cycle_mm']:.1f} | "
        f"{slip[f'cubic/{g}']['speed_m_s']:.3f} | {slip[f'linear/{g}']['speed_m_s']:.3f} |"
        for g in GAITS
    )
    worse = [
        g
        for g in GAITS
        if slip[f"cubic/{g}"]["slip_per_cycle_mm"] > slip[f"linear/{g}"]["slip_per_cycle_mm"]
    ]
    omni = sim["omni"]
    degs = sorted({int(k.split("/")[1]) for k in omni})
    omni_rows = []
    for g in GAITS:
        sp = [omni[f"{g}/{d}"]["speed_m_s"] for d in degs]
        er = [abs(omni[f"{g}/{d}"]["direction_error_deg"]) for d in degs]
        fell = sum(bool(omni[f"{g}/{d}"]["fell"]) for d in degs)
        omni_rows.append(
            f"| {g} | {min(sp):.3f}–{max(sp):.3f} | {max(er):.1f} | {np.mean(er):.1f} | {fell} |"
        )
    f7_rows = []
    for name, r in sim["fig7"].items():
        for phase in ("before", "during", "after"):
            x = r[phase]
            f7_rows.append(
                f"| {name.replace('->', ' → ')} | {phase} | {x['speed_m_s']:.3f} | "
                f"{1e3 * x['height_min_m']:.1f}–{1e3 * x['height_max_m']:.1f} | "
                f"{x['roll_max_deg']:.2f} | {x['pitch_max_deg']:.2f} | "
                f"{round(1e3 * x['margin_p5_m'])} | {100 * x['unstable_share']:.1f} |"
            )
    f9_rows = []
    for name, r in sim["fig9"].items():
        for phase in ("during", "after"):
            x = r[phase]
            f9_rows.append(
                f"| {name.replace('->', '→')} | {phase} | {x['speed_m_s']:.3f} | "
                f"{x['roll_max_deg']:.2f} | {x['pitch_max_deg']:.2f} | "
                f"{round(1e3 * x['margin_p5_m'])} | "
                f"{100 * x['unstable_share']:.1f} | {r['fell']} |"
            )
    legs = sim["per_leg"]["legs"]
    leg_rows = "\n".join(
        f"| {r['leg']} | {1e3 * r['step_size_m']:.0f} | {1e3 * r['stride_m']:.1f} | "
        f"{1e3 * r['step_height_m']:.0f} | {1e3 * r['target_lift_m']:.1f} | "
        f"{1e3 * r['lift_m']:.1f} |"
        for r in legs
    )
    stride_err = max(abs(r["stride_m"] - r["step_size_m"]) / r["step_size_m"] for r in legs)
    lift_ratio = [r["lift_m"] / r["step_height_m"] for r in legs]
    falls_f7 = sum(bool(r["fell"]) for r in sim["fig7"].values())
    nan_free = all(math.isfinite(omni[k]["speed_m_s"]) for k in omni)
    if not worse:
        slip_verdict = "the linear profile slips less in no gait"
    elif len(worse) == len(GAITS):
        slip_verdict = "the linear profile slips less in every gait"
    else:
        better = [g for g in GAITS if g not in worse]
        slip_verdict = (
            f"the linear profile slips less in {', '.join(worse)}; not in {', '.join(better)}"
        )
    omni_err = max(abs(omni[k]["direction_error_deg"]) for k in omni)
    omni_falls = sum(bool(omni[k]["fell"]) for k in omni)
    omni_spread = max(
        1
        - min(omni[f"{g}/{d}"]["speed_m_s"] for d in degs)
        / max(omni[f"{g}/{d}"]["speed_m_s"] for d in degs)
        for g in GAITS
    )
    omni_ok = nan_free and omni_falls == 0 and omni_err < 5.0 and omni_spread < 0.1
    tilt_f7 = max(
        max(r["during"]["roll_max_deg"], r["during"]["pitch_max_deg"]) for r in sim["fig7"].values()
    )
    f7_ok = falls_f7 == 0 and tilt_f7 < 2.0
    f9 = sim["fig9"]
    f9_falls = sum(bool(r["fell"]) for r in f9.values())
    tilt_f9 = max(
        max(r["during"]["roll_max_deg"], r["during"]["pitch_max_deg"]) for r in f9.values()
    )
    f9_ok = f9_falls == 0 and tilt_f9 < 2.0
    stride_word = "holds" if stride_err < 0.1 else "does not hold"
    lift_word = "holds" if min(lift_ratio) > 0.9 else "partly holds"
    h_slip = _head(
        [
            "gait",
            "slip speed cubic [mm/s]",
            "linear",
            "slip per cycle cubic [mm]",
            "linear",
            "speed cubic [m/s]",
            "linear",
        ]
    )
    h_f7 = _head(
        [
            "transition",
            "window",
            "speed [m/s]",
            "height [mm]",
            "max roll [°]",
            "max pitch [°]",
            "margin p5 [mm]",
            "unstable [%]",
        ]
    )
    h_leg = _head(
        [
            "leg",
            "step size [mm]",
            "stride [mm]",
            "step height [mm]",
            "controller's lift [mm]",
            "lift in MuJoCo [mm]",
        ]
    )
    return f"""## Measured in MuJoCo

From `python -m hexapod_env.measure_sim` (commit `{sim["commit"]}`, numbers in `sim.json`).
The env `HexapodCPG-v0` on flat ground, driven open-loop with fixed CPG commands through its
action table: 50 mm steps, 30 mm high, 1 Hz unless stated; measured after 3 s of walking on
every 2 ms physics state. Contact: touch sensor above 1 N. Slip: the horizontal speed of the
foot's material point at the ground, integrated in contact (sliding, not rolling). Stability
margin: distance of the centre of mass's ground projection inside the support polygon of
the feet in contact (negative outside, or with fewer than three feet down); p5 is its 5th
percentile over the window, "unstable" the share of the window with a negative margin.

- *"In stance the horizontal velocity of all feet is linear in time to avoid sliding"*
  (eq. 23's stance profile, in physics): **{slip_verdict}.** Measure: slip per foot per
  cycle over 6 s, printed cubic against linear (`trajectory.stance_profile` of the pipeline
  spec). Figure: `sim_slip.png`.

{h_slip}
{slip_rows}

- *Omnidirectional walking* (δ ≠ 0, eq. 25): **{"holds" if omni_ok else "does not hold"}**
  (criterion: no fall, every direction error below 5°, each gait's speed within 10 % over
  all δ). Measure: δ = 0, 30, …, 330° for each gait, 4 s each; speed reached and direction
  error of the mean velocity in the body's heading frame: largest error {omni_err:.1f}°,
  {omni_falls} falls, speeds within {100 * omni_spread:.0f} % per gait. Figure:
  `sim_omni.png`.

| gait | speed over all δ [m/s] | largest direction error [°] | mean [°] | falls |
|---|---|---|---|---|
{chr(10).join(omni_rows)}

- *Fig. 7: tetrapod → tripod and tripod → rice while walking, stable during the transition*:
  **{"holds" if f7_ok else "does not hold"} in simulation** (criterion: no fall and body
  tilt below 2° through the transition; measured {falls_f7} falls, largest tilt
  {tilt_f7:.2f}°). Measure: body speed, height, roll, pitch and stability margin 3 s before
  the switch, 2 s from it, and 3 s after. Figure: `sim_fig7.png`.

{h_f7}
{chr(10).join(f7_rows)}

- *Fig. 9: "changing the gait while changing the velocity has no effect"* (in physics):
  **{"holds" if f9_ok else "does not hold"} in simulation** (the same criterion as Fig. 7;
  {f9_falls} falls, largest tilt {tilt_f9:.2f}°). Measure: rice → tripod at 1 Hz with the
  frequency raised to 1.5 Hz half a period after the switch, against the same transition
  at a constant 1 Hz. Figure: `sim_fig9.png`.

| run | window | speed [m/s] | max roll [°] | max pitch [°] | margin p5 [mm] | unstable [%] | fell |
|---|---|---|---|---|---|---|---|
{chr(10).join(f9_rows)}

- *Independent step size and step height per leg*: **{stride_word} for the stride,
  {lift_word} for the lift** (criterion:
  within 10 %). Measure: tripod at 1 Hz with six different step sizes
  and heights; stride = the foot's travel along x in the body frame (1st to 99th
  percentile), lift = its highest point above its median stance height, over 6 s. The
  controller's foot targets lift exactly by the command; in MuJoCo the feet reach
  {100 * min(lift_ratio):.0f}–{100 * max(lift_ratio):.0f} % of it (the gap is the
  simulated servos' and actuators' tracking of the targets); strides are within
  {100 * stride_err:.0f} % of the step size. Figure: `sim_per_leg.png`.

{h_leg}
{leg_rows}

"""


def claims(
    out: Path, slip: dict[tuple[str, str], float], sim: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Writes claims.md and paper.json; returns the numbers."""
    measured = {v.title: measure(v) for v in VARIANTS}
    mod = measured[VARIANTS[0].title]
    lead = measured[VARIANTS[1].title]
    cons = measured[VARIANTS[2].title]
    t15 = measured[VARIANTS[3].title]
    t5 = measured[VARIANTS[4].title]
    euler = euler_35ms()
    euler_rows = "\n".join(
        f"| {name} | {r['settled']}/12 | "
        + (
            f"{r['worst_periods']:.2f} | {r['worst_free_ratio']:.2f}× | "
            if r["settled"]
            else "– | – | "
        )
        + f"{r['min_rate']:.2f}–{r['max_rate']:.2f} |"
        for name, r in euler.items()
    )
    about_one = sum(1 for r in mod if 0.5 <= r.periods <= 1.5)
    slowest = max(mod, key=lambda r: r.periods)
    fastest = min(mod, key=lambda r: r.periods)
    slip_lines = "\n".join(
        f"| {g} | {slip[('cubic', g)] * 1000:.1f} | {slip[('linear', g)] * 1000:.1f} |"
        for g in GAITS
    )
    rice_tripod_15 = [r for r in t15 if (r.start, r.to) == ("rice", "tripod")]
    rice_tripod_5 = [r for r in t5 if (r.start, r.to) == ("rice", "tripod")]
    changes = frequency_changes()
    same = {(c.start, c.to): c for c in changes if c.after_hz == 1.0}
    shift = max(abs(c.settle_cycles - same[(c.start, c.to)].settle_cycles) for c in changes)
    fc_lo = min(c.min_rate for c in changes)
    fc_hi = max(c.max_rate for c in changes)
    fc_rows = "\n".join(
        f"| {c.start} → {c.to} | "
        + " | ".join(
            f"{x.settle_s:.2f} s, {x.settle_cycles:.2f} cycles"
            for x in changes
            if (x.start, x.to) == (c.start, c.to)
        )
        + " |"
        for c in changes
        if c.after_hz == 1.0
    )
    jump, steady_jump = largest_rate_jump()
    speeds = {f"{g}/{hz:g}": peak_joint_speed(g, hz) for g in GAITS for hz in (1.0, 2.0, 3.0)}
    speed_rows = "\n".join(
        f"| {g} | " + " | ".join(f"{speeds[f'{g}/{hz:g}']:.1f}" for hz in (1.0, 2.0, 3.0)) + " |"
        for g in GAITS
    )
    commit = commit_id(out)
    text = f"""# The paper's claims, measured

Written by `python -m hexapod_env.paper --out DIR` (commit `{commit}`; every number is also
in `paper.json`) from the Rust core (`hexapod_env._core`). The errata and departures are in
docs/paper.md.

## Definitions

- **Transition time**: from the gait switch until every pairwise phase error
  |wrap(θ_j − θ_i − Δφ_ij)| is below {SETTLE_RAD} rad and stays there until the end of the
  8 s run; also given in periods (× ν).
- **Time-optimal bound** (docs/paper.md, "The time-optimal bound"): with θ̇ limited to
  2πν ± πν a follower gains at most π per period on the leader, so no transition ends before
  max_i |needed shift_i| / (πν), the needed shift of each leg measured against leg 1 the
  short way: the **leader-fixed** bound. The **threshold-matched** bound subtracts the
  settle test's {SETTLE_RAD} rad from the largest shift; the **free-leader** bound lets leg 1
  move within (πν, 3πν) too: min over a common shift s of max_i |wrap(e_i − s)| / (πν).
  "/ …" columns are the transition time over each bound.
- **Phase rates** in units of πν: the paper claims they stay inside (1, 3).
- **Invalid turning point**: a local extremum of some r_i (sampled every 1 ms) farther than
  1e-3·a from c ± a (the paper's third smoothness condition).
- Integration: RK4 in 5 ms substeps at 1 ms steps. The traditional network starts 1 mrad ×
  leg index off the exact rice/… phases: exactly on them every coupling sum is zero by
  symmetry (an unstable equilibrium), and only rounding would start the transition.

## Verdicts of the CPG's claims

- *"Transition between any two gaits in about one period 1/ν"*: **partly holds.**
  Measure: transition time of the paper's network for all 12 ordered pairs at 0.5, 1, 2 and
  3 Hz. {about_one} of 48 take 0.5–1.5 periods; the fastest, {fastest.start} → {fastest.to}
  at {fastest.nu:g} Hz, {fastest.periods:.2f} periods; the slowest, {slowest.start} →
  {slowest.to} at {slowest.nu:g} Hz, {slowest.periods:.2f} periods. Tripod → tetrapod takes
  over two periods at every frequency: one follower starts exactly opposite its target and
  eq. (17)'s tie at ±π sends it the long way relative to the others.
- *"θ̇ stays inside [πν, 3πν], the output never reverses, no invalid turning points"*:
  **holds** for the paper's network. Measure: the extremes of θ̇ and the invalid turning
  points of all 48 transitions: min {min(r.min_rate for r in mod):.3f} πν,
  max {max(r.max_rate for r in mod):.3f} πν, {sum(r.invalid for r in mod)} invalid turning
  points.
- *"The output is derivable w.r.t. time"*: **does not hold exactly.** Measure: the largest
  change of any θ̇ between consecutive 1 ms samples over the 12 transitions at 1 Hz:
  {jump:.2f} rad/s, against {steady_jump:.2e} rad/s in steady walking. Eq. (17) jumps where a
  pair error crosses ±π (sin(x/2) goes from +1 to −1), so θ̇, and with it ṙ, jumps there
  (the kink of oscillator 6 just after the switch in fig10.png); r itself stays continuous.
- *Fig. 9: "changing the gait while changing the velocity has no effect"*: **holds for the
  network.** Measure: every ordered pair at 1 Hz, with the frequency kept, raised to 2 Hz
  or lowered to 0.5 Hz half a period after the switch; transition time in seconds and in
  the leader's cycles (∫ν dt). In cycles the three differ by at most {shift:.2f} per pair;
  θ̇ stays within {fc_lo:.3f}–{fc_hi:.3f} π times the frequency in force.

| transition | 1 Hz kept | → 2 Hz at 0.5 s | → 0.5 Hz at 0.5 s |
|---|---|---|---|
{fc_rows}

- *"The traditional CPG distorts or lags"*: **holds.** Measure: the same 48 transitions
  with ref. [31]'s network. With λ = 15 rice → tripod settles in
  {rice_tripod_15[1].settle_s:.2f} s at 1 Hz by running oscillators backwards (phase rates
  down to {min(r.min_rate for r in rice_tripod_15):.1f} πν) with
  {sum(r.invalid for r in rice_tripod_15)} invalid turning points over the four frequencies;
  with λ = 5 it takes {rice_tripod_5[1].settle_s:.2f} s and still has
  {sum(r.invalid for r in rice_tripod_5)}.
- *"Step size and step height are independent"*: **holds** for the controller's foot
  targets. Measure: the Rust test
  `controller::tests::step_size_and_step_height_are_independent` (each within 2 % through
  every cycle of a change of the other); μa = μc keeps c/a constant during a change. Per leg
  in physics: below.
- *"In stance the horizontal velocity of all feet is linear in time to avoid sliding"*:
  **does not hold for eq. (23) as printed.** Measure: the largest spread of the stance
  feet's speeds at one instant (foot targets in the body frame, 50 mm steps at 1 Hz, 4 s):
  the cubic profile makes stance feet move at different speeds in every gait but tripod
  (table, foot_slip.png); the linear profile, this project's default, removes the spread.
  Slip on the ground: the MuJoCo section below.

| gait | printed cubic [mm/s] | linear [mm/s] |
|---|---|---|
{slip_lines}

## The controller's frequency cap (docs/paper.md, "The frequency cap")

Not a claim of the paper. The largest joint speed the controller commands in steady walking
(50 mm steps, 30 mm high) against the AX-12A's no-load speed of {AX12_NO_LOAD_RAD_S:.2f} rad/s:

| gait | 1 Hz [rad/s] | 2 Hz | 3 Hz |
|---|---|---|---|
{speed_rows}

## Summary per network

{chr(10).join(_summary(title, rows) for title, rows in measured.items())}

The leader-locked variant is this project's, not the paper's (docs/paper.md, "The
leader-locked variant"). Worst ratio to the leader-fixed bound: {max(r.ratio for r in lead):.2f}×.

The consensus variant is this project's too (docs/paper.md, "The consensus variant"): every
leg, the leader included, couples to the centre of the shortest arc holding all θ_j − φ_j.
Worst ratio to the free-leader bound over the 48 transitions:
{max(r.ratios[2] for r in cons):.2f}× (target ≤ 1.1×), phase rates
{min(r.min_rate for r in cons):.3f}–{max(r.max_rate for r in cons):.3f} πν,
{sum(r.invalid for r in cons)} invalid turning points; no less smooth than the paper's network:
its largest phase acceleration over the transitions at 1 Hz is
{peak_phase_acceleration("consensus"):.0f} rad/s² against
{peak_phase_acceleration("modified"):.0f} rad/s² for the paper's (whose largest comes from
eq. 17's jumps at ±π), from the step after the switch on.

Forward Euler at the paper's 35 ms control period (one substep per step, 1 Hz, every ordered
pair, 8 s; settled = the largest pair error below {SETTLE_RAD} rad to the end):

| network | settled | slowest [periods] | / free-leader bound | phase rates [πν] |
|---|---|---|---|---|
{euler_rows}

"""
    if sim is not None:
        text += _sim_claims(sim)
    for title, rows in measured.items():
        text += f"## {title}\n\n{_table(rows)}\n\n"
    (out / "claims.md").write_text(text)
    numbers: dict[str, Any] = {
        "commit": commit,
        "transitions": {
            title: [r.__dict__ | {"periods": r.periods, "ratio": r.ratio} for r in rows]
            for title, rows in measured.items()
        },
        "frequency_change": [c.__dict__ for c in changes],
        "largest_rate_jump_rad_s": jump,
        "euler_35ms": euler,
        "peak_joint_speed_rad_s": speeds,
        "steady_rate_jump_rad_s": steady_jump,
        "stance_speed_spread_m_s": {f"{p}/{g}": v for (p, g), v in slip.items()},
    }
    (out / "paper.json").write_text(json.dumps(numbers, indent=1, sort_keys=True) + "\n")
    return numbers


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hexapod_env.paper", description=__doc__)
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--sim", action="store_true", help="also run the MuJoCo measurements (a few minutes)"
    )
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.sim:
        from hexapod_env.measure_sim import measure_all

        measure_all(out)
    fig06(out)
    fig08(out)
    fig09(out)
    figs10_12(out)
    slip = foot_slip(out)
    sim_path = out / "sim.json"
    sim = json.loads(sim_path.read_text()) if sim_path.exists() else None
    claims(out, slip, sim)
    print(f"wrote {out}/fig06.png … fig12.png, foot_slip.png, paper.json, claims.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
