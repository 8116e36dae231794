"""How coarse can MuJoCo's step be? Each gait's held commands at a coarser physics step
against the 2 ms reference: the speed along each commanded motion (the yaw rate when turning),
the servos' tracking, falls.

    .venv/bin/python scripts/physics_accuracy.py [--dts 0.0025 0.004] [--workers 2]
    .venv/bin/python scripts/physics_accuracy.py --smoke --out OUT

Every (gait, motion, frequency, step size) of the grid is held from a reset, as
``train.envelope`` holds a command (the same settling and averaging), once at the reference
step ``physics_dt_s = 0.002`` and once at each coarser step; everything else is the
default spec. Per held command and step it records the mean body velocity over the
measurement, the speed along the commanded motion (the yaw rate for turning), whether the
robot fell, and the servos' tracking: the median over the measurement of |set-point −
joint angle| of the 18 position actuators at the end of each policy step, in AX-12A ticks.

The same check of the reference against itself with every body's mass scaled by a draw
within ±0.1 % (``mass_scale_range``) is the noise floor: how far the check's measures move
under a perturbation far below what is known of the robot, with the step unchanged.

The accuracy check a coarser step passes (each on every held command of the grid):

- the speed along the commanded motion within 3 % of the reference's (of at least
  ``FLOOR_MPS`` or ``FLOOR_RADPS``, so that a standstill is not judged by its noise);
- the tracking's median within 1 tick of the reference's;
- no fall where the reference does not fall.

Writes ``OUT/physics_accuracy.json`` (every measurement, every comparison, the verdict per
step), ``OUT/physics_accuracy.md`` and ``OUT/manifest.json``.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing as mp
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "python"))

from hexapod_env.ax12 import RAD_PER_TICK  # noqa: E402
from hexapod_env.manifest import Manifest  # noqa: E402
from train import envelope, seeds  # noqa: E402

REFERENCE_DT_S = 0.002
#: The noise floor's perturbation: each body's mass scaled by a draw in this range.
NOISE_MASS_SCALE = (0.999, 1.001)
#: The relative tolerance on the speed along the commanded motion.
SPEED_TOLERANCE = 0.03
#: The tolerance on the tracking's median [ticks].
TRACKING_TOLERANCE_TICKS = 1.0
#: Speeds below these are judged against them (a relative error of a standstill is noise).
FLOOR_MPS = 0.01
FLOOR_RADPS = 0.05
GAITS = ("wave", "tetrapod", "rice", "tripod")
MOTIONS = ("forward", "backward", "sideways", "turn")
FREQUENCIES_HZ = (1.0, 2.0)
STEP_SIZES_M = (0.04, 0.08)


def hold(job: tuple[float, bool, str, str, float, float]) -> dict[str, Any]:
    """One held command at one physics step, nominal or with the noise floor's perturbed
    masses: its velocity, tracking and fall."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    dt, perturbed, gait, motion, freq, step = job
    env = HexapodCPGEnv(physics_dt_s=dt, mass_scale_range=NOISE_MASS_SCALE if perturbed else None)
    direction, turn = envelope.MOTIONS[motion]
    model = env.batch.models[0]
    # Each position actuator's joint angle (the state; actuator_length would need mj_forward).
    qadr = model.jnt_qposadr[model.actuator_trnid[:, 0]]
    tracking: list[np.ndarray] = []

    def track(env: Any) -> None:
        d = env.batch.data(0)
        tracking.append(np.abs(d.ctrl - d.qpos[qadr]) / RAD_PER_TICK)

    m = envelope.hold(env, gait, step, freq, direction, turn, on_measured=track)
    env.close()
    mean = np.array([m.vx_mps, m.vy_mps, m.yaw_rate_radps])
    along = (
        float(mean[0] * np.cos(direction) + mean[1] * np.sin(direction))
        if turn == 0.0
        else float(np.sign(turn) * mean[2])
    )
    return {
        "physics_dt_s": dt,
        "perturbed": perturbed,
        "gait": gait,
        "motion": motion,
        "frequency_hz": freq,
        "step_size_m": step,
        "vx_mps": float(mean[0]),
        "vy_mps": float(mean[1]),
        "yaw_rate_radps": float(mean[2]),
        "along": along,
        "tracking_median_ticks": float(np.median(tracking)) if tracking else float("nan"),
        "fell": m.fell,
    }


def compare(ref: dict[str, Any], m: dict[str, Any]) -> dict[str, Any]:
    """One held command at a coarser step against the reference: the check's three parts."""
    floor = FLOOR_RADPS if m["motion"] == "turn" else FLOOR_MPS
    rel = abs(m["along"] - ref["along"]) / max(abs(ref["along"]), floor)
    dtrack = m["tracking_median_ticks"] - ref["tracking_median_ticks"]
    new_fall = m["fell"] and not ref["fell"]
    return {
        "speed_rel_error": rel,
        "tracking_diff_ticks": dtrack,
        "new_fall": new_fall,
        "passes": bool(
            rel <= SPEED_TOLERANCE and abs(dtrack) <= TRACKING_TOLERANCE_TICKS and not new_fall
        ),
    }


def summary(cmp: list[dict[str, Any]]) -> dict[str, Any]:
    """One step's verdict over its comparisons with the reference."""
    return {
        "passes": all(c["passes"] for c in cmp),
        "commands_passing": sum(c["passes"] for c in cmp),
        "commands": len(cmp),
        "speed_rel_error_max": max(c["speed_rel_error"] for c in cmp),
        "speed_rel_error_median": float(np.median([c["speed_rel_error"] for c in cmp])),
        "tracking_diff_ticks_max": max(abs(c["tracking_diff_ticks"]) for c in cmp),
        "new_falls": sum(c["new_fall"] for c in cmp),
        "comparisons": cmp,
    }


def run(dts: list[float], grid: list[tuple[str, str, float, float]], workers: int) -> Any:
    """Every held command at the reference, at the reference with perturbed masses (the
    noise floor), and at each coarser step; the verdicts per step and the noise floor's."""
    runs = [(REFERENCE_DT_S, False), (REFERENCE_DT_S, True), *((dt, False) for dt in dts)]
    jobs = [(dt, perturbed, *g) for dt, perturbed in runs for g in grid]
    if workers <= 1:
        rows = [hold(j) for j in jobs]
    else:
        with mp.get_context("forkserver").Pool(workers) as pool:
            rows = pool.map(hold, jobs, chunksize=2)
    key = lambda r: (r["gait"], r["motion"], r["frequency_hz"], r["step_size_m"])  # noqa: E731
    ref_rows = [r for r in rows if r["physics_dt_s"] == REFERENCE_DT_S]
    ref = {key(r): r for r in ref_rows if not r["perturbed"]}
    noise = summary([{**compare(ref[key(r)], r), **r} for r in ref_rows if r["perturbed"]])
    verdicts = {}
    for dt in dts:
        cmp = [
            {**compare(ref[key(r)], r), **r}
            for r in rows
            if r["physics_dt_s"] == dt and not r["perturbed"]
        ]
        verdicts[str(dt)] = summary(cmp)
    return rows, verdicts, noise


def markdown(verdicts: dict[str, Any], noise: dict[str, Any], command: str, n: int) -> str:
    lines = [
        "# The physics step against the 2 ms reference",
        "",
        f"`{command}`: {n} held commands (gait × motion × frequency × step size), each at "
        f"{REFERENCE_DT_S * 1e3:g} ms and at each coarser step. Passes: every command's "
        f"speed along its motion within {SPEED_TOLERANCE:.0%} of the reference's (of at least "
        f"{FLOOR_MPS} m/s or {FLOOR_RADPS} rad/s), the servos' median tracking within "
        f"{TRACKING_TOLERANCE_TICKS:g} tick, and no new fall.",
        "",
        "| physics step | passes | commands passing | speed error: median / max | "
        "tracking difference max [ticks] | new falls |",
        "|---|---|---|---|---|---|",
    ]
    named = {f"{REFERENCE_DT_S * 1e3:g} ms, masses ±0.1 % (noise floor)": noise}
    named |= {f"{float(dt) * 1e3:g} ms": v for dt, v in verdicts.items()}
    for label, v in named.items():
        lines.append(
            f"| {label} | {'yes' if v['passes'] else 'no'} | "
            f"{v['commands_passing']}/{v['commands']} | {v['speed_rel_error_median']:.1%} / "
            f"{v['speed_rel_error_max']:.1%} | {v['tracking_diff_ticks_max']:.2f} | "
            f"{v['new_falls']} |"
        )
    lines += [
        "",
        f"The noise floor holds every command at {REFERENCE_DT_S * 1e3:g} ms with each body's "
        f"mass scaled by a draw in {NOISE_MASS_SCALE[0]:g}–{NOISE_MASS_SCALE[1]:g} (reset seed "
        f"{seeds.CALIBRATION.start}): the same check, under a perturbation far below what is "
        "known of the robot, with the step unchanged.",
    ]
    for label, v in named.items():
        worst = sorted(v["comparisons"], key=lambda c: -c["speed_rel_error"])[:5]
        lines += ["", f"Largest speed errors at {label}:", ""]
        for c in worst:
            lines.append(
                f"- {c['gait']} {c['motion']} {c['frequency_hz']:g} Hz {c['step_size_m']:g} m: "
                f"{c['speed_rel_error']:.1%} (tracking {c['tracking_diff_ticks']:+.2f} ticks)"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--dts", type=float, nargs="+", default=[0.0025, 1 / 300, 0.004, 0.005])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "physics_accuracy")
    p.add_argument("--smoke", action="store_true", help="one command, one coarser step")
    a = p.parse_args(argv)
    for dt in a.dts:
        if not 0.0 < dt <= 0.02:
            p.error(f"--dts: {dt} is outside (0, 0.02] s")
    manifest = Manifest.start([seeds.CALIBRATION.start], producer="physics_accuracy")
    grid = list(itertools.product(GAITS, MOTIONS, FREQUENCIES_HZ, STEP_SIZES_M))
    dts = a.dts
    if a.smoke:
        grid, dts = [("tripod", "forward", 2.0, 0.04)], [0.004]
    rows, verdicts, noise = run(dts, grid, 1 if a.smoke else a.workers)
    command = " ".join([".venv/bin/python", "scripts/physics_accuracy.py", *sys.argv[1:]])
    doc = {
        "reference_dt_s": REFERENCE_DT_S,
        "noise_mass_scale": NOISE_MASS_SCALE,
        "verdicts": verdicts,
        "noise_floor": noise,
        "measurements": rows,
    }
    text = markdown(verdicts, noise, command, len(grid))
    manifest.publish(a.out, "physics_accuracy", doc, text, indent=1)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
