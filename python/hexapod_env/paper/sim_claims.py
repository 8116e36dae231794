"""The MuJoCo section of claims.md, from ``hexapod_env.measure_sim``'s ``sim.json``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hexapod_env.paper.measures import GAITS, verdict


def _head(cols: list[str]) -> str:
    """A markdown table's header and rule."""
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols)


def sim_section(sim: dict[str, Any]) -> str:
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
    stride_errs = [abs(r["stride_m"] - r["step_size_m"]) / r["step_size_m"] for r in legs]
    stride_err = max(stride_errs)
    lift_ratio = [r["lift_m"] / r["step_height_m"] for r in legs]
    lift_met = sum(abs(x - 1.0) <= 0.1 for x in lift_ratio)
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
    # One case per gait: no fall, every direction error below 5°, speeds within 10 %.
    omni_met = sum(
        all(math.isfinite(omni[f"{g}/{d}"]["speed_m_s"]) for d in degs)
        and not any(omni[f"{g}/{d}"]["fell"] for d in degs)
        and max(abs(omni[f"{g}/{d}"]["direction_error_deg"]) for d in degs) < 5.0
        and 1
        - min(omni[f"{g}/{d}"]["speed_m_s"] for d in degs)
        / max(omni[f"{g}/{d}"]["speed_m_s"] for d in degs)
        < 0.1
        for g in GAITS
    )
    omni_word = verdict(omni_met, len(GAITS)) if nan_free else "does not hold"

    def _tilt(r: dict[str, Any]) -> float:
        return max(r["during"]["roll_max_deg"], r["during"]["pitch_max_deg"])

    # One case per transition: no fall and a tilt below 2° through it.
    tilt_f7 = max(_tilt(r) for r in sim["fig7"].values())
    f7_met = sum(not r["fell"] and _tilt(r) < 2.0 for r in sim["fig7"].values())
    f7_word = verdict(f7_met, len(sim["fig7"]))
    f9 = sim["fig9"]
    # The claim is about the runs that change the frequency; the constant one is the reference.
    changing = {k: r for k, r in f9.items() if not k.startswith("constant")}
    f9_falls = sum(bool(r["fell"]) for r in changing.values())
    tilt_f9 = max(_tilt(r) for r in changing.values())
    f9_met = sum(not r["fell"] and _tilt(r) < 2.0 for r in changing.values())
    f9_word = verdict(f9_met, len(changing))
    f9_runs = "the one transition" if len(changing) == 1 else f"the {len(changing)} transitions"
    stride_word = verdict(sum(e <= 0.1 for e in stride_errs), len(legs))
    lift_word = verdict(lift_met, len(legs))
    # The frequency change's run against the same transition at a constant frequency.
    f9_tilts = {
        name: max(max(r[ph]["roll_max_deg"], r[ph]["pitch_max_deg"]) for ph in ("during", "after"))
        for name, r in f9.items()
    }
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
every physics state. Contact: touch sensor above 1 N. Slip: the horizontal speed of the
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

- *Omnidirectional walking* (δ ≠ 0, eq. 25): **{omni_word}** (criterion, per gait: no
  fall, every direction error below 5°, the gait's speed within 10 % over all δ;
  {omni_met} of {len(GAITS)} gaits meet it). Measure: δ = 0, 30, …, 330° for each gait, 4 s
  each; speed reached and direction error of the mean velocity in the body's yaw frame:
  largest error {omni_err:.1f}°, {omni_falls} falls, speeds within
  {100 * omni_spread:.0f} % per gait. Figure: `sim_omni.png`.

| gait | speed over all δ [m/s] | largest direction error [°] | mean [°] | falls |
|---|---|---|---|---|
{chr(10).join(omni_rows)}

- *Fig. 7: tetrapod → tripod and tripod → rice while walking, stable during the transition*:
  **{f7_word} in simulation** (criterion, per transition: no fall and body tilt below 2°
  through it; {f7_met} of {len(sim["fig7"])} meet it; measured {falls_f7} falls, largest
  tilt {tilt_f7:.2f}°). Measure: body speed, height, roll, pitch and stability margin 3 s
  before the switch, 2 s from it, and 3 s after. Figure: `sim_fig7.png`.

{h_f7}
{chr(10).join(f7_rows)}

- *Fig. 9: "changing the gait while changing the velocity has no effect"* (in physics):
  **{f9_word} in simulation for {f9_runs} measured** (the same
  criterion as Fig. 7; {f9_met} of {len(changing)} meet it; {f9_falls} falls, largest tilt
  {tilt_f9:.2f}°), which does
  not show that the change has no effect: the largest tilt per run is
  {", ".join(f"{k.replace('->', '→')} {v:.2f}°" for k, v in f9_tilts.items())}. Measure:
  rice → tripod at 1 Hz with the frequency raised to 1.5 Hz half a period after the switch,
  against the same transition at a constant 1 Hz. Figure: `sim_fig9.png`.

| run | window | speed [m/s] | max roll [°] | max pitch [°] | margin p5 [mm] | unstable [%] | fell |
|---|---|---|---|---|---|---|---|
{chr(10).join(f9_rows)}

- *Independent step size and step height per leg*: **{stride_word} for the stride,
  {lift_word} for the lift** (criterion: within 10 % on every leg; {lift_met} of
  {len(legs)} legs meet it for the lift). Measure: tripod at 1 Hz with six different step sizes
  and heights; stride = the foot's travel along x in the body frame (1st to 99th
  percentile), lift = its highest point above its median stance height, over 6 s. The
  controller's foot targets lift exactly by the command; in MuJoCo the feet reach
  {100 * min(lift_ratio):.0f}–{100 * max(lift_ratio):.0f} % of it (the gap is the
  simulated servos' and actuators' tracking of the targets); strides are within
  {100 * stride_err:.0f} % of the step size. Figure: `sim_per_leg.png`.

{h_leg}
{leg_rows}

"""
