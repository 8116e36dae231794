"""claims.md and paper.json: each of the paper's claims with its verdict, its measure and its
numbers (``hexapod_env.paper.measures``; the MuJoCo section from ``sim_claims``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from hexapod_env.ax12 import NO_LOAD_SPEED_RAD_S
from hexapod_env.paper.measures import (
    FREQUENCIES,
    GAITS,
    NO_EFFECT_CYCLES,
    SETTLE_RAD,
    VARIANTS,
    Row,
    euler_35ms,
    frequency_changes,
    largest_rate_jump,
    measure,
    peak_joint_speed,
    peak_phase_acceleration,
    verdict,
)
from hexapod_env.paper.sim_claims import sim_section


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


def commit_id(out: Path) -> str:
    """The checkout's commit id (``+dirty`` with uncommitted changes to tracked files outside
    the output folder ``out``)."""
    from hexapod_env.measure_sim import commit_id as cid

    return cid(exclude=out)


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
    about_one_word = verdict(about_one, len(mod))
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
    shifts = [
        abs(c.settle_cycles - same[(c.start, c.to)].settle_cycles)
        for c in changes
        if c.after_hz != 1.0
    ]
    shift = max(shifts)
    no_effect = sum(x <= NO_EFFECT_CYCLES for x in shifts)
    fig9_word = verdict(no_effect, len(shifts))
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

- *"Transition between any two gaits in about one period 1/ν"*: **{about_one_word}.**
  Measure: transition time of the paper's network for all 12 ordered pairs at 0.5, 1, 2 and
  3 Hz. {about_one} of {len(mod)} take 0.5–1.5 periods; the fastest, {fastest.start} → {fastest.to}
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
- *Fig. 9: "changing the gait while changing the velocity has no effect"*: **{fig9_word}
  for the network** (criterion: the transition's length in the leader's cycles within
  {NO_EFFECT_CYCLES} cycles of the same transition at a constant 1 Hz). Measure: every
  ordered pair at 1 Hz, with the frequency kept, raised to 2 Hz or lowered to 0.5 Hz half a
  period after the switch; transition time in seconds and in the leader's cycles (∫ν dt).
  {no_effect} of the {len(shifts)} frequency changes meet it; the largest difference is
  {shift:.3f} cycles. θ̇ stays within {fc_lo:.3f}–{fc_hi:.3f} π times the frequency in
  force.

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
(50 mm steps, 30 mm high) against the AX-12A's no-load speed of {NO_LOAD_SPEED_RAD_S:.2f} rad/s:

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
        text += sim_section(sim)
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
