"""Reproduce the paper's figures and check its claims.

``python -m hexapod_env.paper --out DIR`` writes ``fig06.png``, ``fig08.png``, ``fig09.png``,
``fig10.png``, ``fig11.png``, ``fig12.png``, ``foot_slip.png`` and ``claims.md`` to DIR, from
the Rust core with the paper's parameters (α = 15, μa = μc = 3, ν in Hz: docs/paper.md,
"Units and frames", reads the paper's "rad·s⁻¹" labels so).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

from hexapod_env.core import Controller, CpgNetwork, gait_names, measure_transition  # noqa: E402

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
        "| ν [Hz] | from → to | time [s] | periods | / bound | min rate [πν] | "
        "max rate [πν] | invalid turning points |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.nu:g} | {r.start} → {r.to} | {r.settle_s:.3f} | {r.periods:.2f} | "
            f"{r.ratio:.2f} | {r.min_rate:.2f} | {r.max_rate:.2f} | {r.invalid} |"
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
    return (
        f"- **{title}**: phase rates {'stay' if inside else 'do not stay'} inside (πν, 3πν) "
        f"(observed {lo:.2f}–{hi:.2f} πν); {invalid} invalid turning points in all "
        f"{len(rows)} transitions; {len(settled)}/{len(rows)} settle within 8 s; "
        f"the slowest takes {worst.periods:.2f} periods ({worst.start} → {worst.to} at "
        f"{worst.nu:g} Hz); worst ratio to the time-optimal bound per frequency: {ratios}."
    )


def claims(out: Path, slip: dict[tuple[str, str], float]) -> str:
    """Writes claims.md and returns its text."""
    measured = {v.title: measure(v) for v in VARIANTS}
    mod = measured[VARIANTS[0].title]
    lead = measured[VARIANTS[1].title]
    t15 = measured[VARIANTS[2].title]
    t5 = measured[VARIANTS[3].title]
    about_one = sum(1 for r in mod if 0.5 <= r.periods <= 1.5)
    slowest = max(mod, key=lambda r: r.periods)
    slip_lines = "\n".join(
        f"| {g} | {slip[('cubic', g)] * 1000:.1f} | {slip[('linear', g)] * 1000:.1f} |"
        for g in GAITS
    )
    rice_tripod_15 = [r for r in t15 if (r.start, r.to) == ("rice", "tripod")]
    rice_tripod_5 = [r for r in t5 if (r.start, r.to) == ("rice", "tripod")]
    text = f"""# The paper's claims, measured

Produced by `python -m hexapod_env.paper --out DIR` from the Rust core (`hexapod_env._core`).

## Definitions

- **Transition time**: from the gait switch until every pairwise phase error
  |wrap(θ_j − θ_i − Δφ_ij)| is below {SETTLE_RAD} rad and stays there until the end of the
  8 s run; also given in periods (× ν).
- **Time-optimal bound** (docs/paper.md, "The time-optimal bound"): with θ̇ limited to
  2πν ± πν a follower gains at most π per period on the leader, so no transition ends before
  max_i |needed shift_i| / (πν), the needed shift of each leg measured against leg 1 the
  short way. "/ bound" is the ratio.
- **Phase rates** in units of πν: the paper claims they stay inside (1, 3).
- **Invalid turning point**: a local extremum of some r_i (sampled every 1 ms) farther than
  1e-3·a from c ± a (the paper's third smoothness condition).
- Integration: RK4 in 5 ms substeps at 1 ms steps. The traditional network starts 1 mrad ×
  leg index off the exact rice/… phases: exactly on them every coupling sum is zero by
  symmetry (an unstable equilibrium), and only rounding would start the transition.

## Verdicts

- *"Transition between any two gaits in about one period 1/ν"*: **partly holds.**
  {about_one} of 48 transitions take 0.5–1.5 periods; the slowest,
  {slowest.start} → {slowest.to} at {slowest.nu:g} Hz, takes {slowest.periods:.2f} periods.
  Tripod → tetrapod takes over two periods at every frequency because one follower starts
  exactly opposite its target and eq. (17)'s wrap sends it the long way relative to the
  others (the tie is broken towards +π; broken the other way, the reverse pair is the slow one).
- *"θ̇ stays inside [πν, 3πν], the output never reverses, no invalid turning points"*:
  **holds** for the paper's network: min {min(r.min_rate for r in mod):.3f} πν,
  max {max(r.max_rate for r in mod):.3f} πν, {sum(r.invalid for r in mod)} invalid turning points.
- *"The output is derivable w.r.t. time"*: **does not hold exactly.** eq. (17) is
  discontinuous where a pair error crosses ±π (sin(x/2) jumps from +1 to −1), so θ̇, and with
  it ṙ, jumps there: visible as a kink of oscillator 6 just after the switch in fig10.png.
  r itself stays continuous and no turning point is invalid.
- *"The traditional CPG distorts or lags"*: **holds.** With λ = 15 rice → tripod settles in
  {rice_tripod_15[1].settle_s:.2f} s at 1 Hz by running oscillators backwards (phase rates
  down to {min(r.min_rate for r in rice_tripod_15):.1f} πν) with
  {sum(r.invalid for r in rice_tripod_15)} invalid turning points over the four frequencies;
  with λ = 5 it takes {rice_tripod_5[1].settle_s:.2f} s and still has
  {sum(r.invalid for r in rice_tripod_5)}. Its transition time does not scale with 1/ν: fast
  at 0.5 Hz, slow relative to the period at 3 Hz.
- *"Step size and step height are independent"*: **holds** (Rust test
  `controller::tests::step_size_and_step_height_are_independent`: within 2 % through every
  cycle of a change of the other), because μa = μc keeps c/a constant during a change.
- *"In stance the horizontal velocity of all feet is linear in time to avoid sliding"*:
  **does not hold for eq. (23) as printed.** Its cubic stance profile makes stance feet move
  at different speeds at the same instant in every gait but tripod (table below,
  foot_slip.png); the linear profile, this project's default, removes the spread.

## Foot slip (kinematic): largest spread of stance-foot speeds at one instant [mm/s]

| gait | printed cubic | linear |
|---|---|---|
{slip_lines}

Measured from the foot targets in the body frame, 50 mm steps at 1 Hz. The slip on the
ground in simulation is measured with the MuJoCo environment.

## Summary per network

{chr(10).join(_summary(title, rows) for title, rows in measured.items())}

The leader-locked variant is this project's, not the paper's: eq. (18) unchanged, each
follower coupled only to oscillator 1 with D_i = κ sin(wrap(θ_1 − θ_i − Δφ_i1)/2), κ = 80,
so that each follower runs near the largest rate change eq. (18) allows until it is close to
its target. Worst ratio to the bound: {max(r.ratio for r in lead):.2f}× (target ≤ 1.2×).

"""
    for title, rows in measured.items():
        text += f"## {title}\n\n{_table(rows)}\n\n"
    (out / "claims.md").write_text(text)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hexapod_env.paper", description=__doc__)
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    fig06(out)
    fig08(out)
    fig09(out)
    figs10_12(out)
    slip = foot_slip(out)
    claims(out, slip)
    print(f"wrote {out}/fig06.png … fig12.png, foot_slip.png, claims.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
