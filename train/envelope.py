"""Each gait's reachable envelope: forward, backward, sideways and turning speed against
frequency and step size, measured open-loop in MuJoCo.

``python -m train.envelope --out results/envelope/envelope.json``
``[--md results/envelope/envelope.md]``

writes the measurements (and the table) and ``manifest.json`` (``hexapod_env.manifest``, the
producer ``envelope`` of ``results/producers.toml``) in the folder of ``--out``. A smoke run
(the test command's) is the same at one frequency and one step size:
``--frequencies 1 --step-sizes 0.04 --out OUT/envelope.json --md OUT/envelope.md``.

One measurement holds one CPG command (gait, step size, step height, direction of travel,
turn, frequency) from the start of an episode: after ``settle`` (the CPG's transition from the
starting tripod and the body's acceleration, at least ``SETTLE_PERIODS`` periods) the body's
velocity in its direction frame (``info["velocity"]``) is averaged over ``MEASURE_PERIODS``
periods (at least ``MEASURE_MIN_S``). Reported per measurement: the mean forward, sideways
and yaw velocity, the per-step spread of the velocity about that mean, the servos' electrical
power (``info["energy"]``),
the mean stability term of the reward, the slip ratio (speed along the commanded direction /
the no-slip foot speed a ν / β) and whether the robot fell. The episodes are reset with
calibration seeds (``train/seeds.py``) on flat ground; the command the env samples plays no
part (the controller is driven directly).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import multiprocessing as mp
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

# STEP_HEIGHT_M: the step height of every measurement [m], the baselines'.
from hexapod_env.baselines import FOOT_RADIUS_M, STEP_HEIGHT_M
from hexapod_env.core import gait_names, gait_table
from train import seeds

#: Periods [1/ν] left for the gait transition and the body's acceleration before measuring.
SETTLE_PERIODS = 2.5
#: At least this long [s] before measuring.
SETTLE_MIN_S = 1.5
#: Periods averaged per measurement, and at least this long [s].
MEASURE_PERIODS = 3.0
MEASURE_MIN_S = 3.0
#: Motions of the sweep: name → (direction of travel [rad], turn).
MOTIONS: dict[str, tuple[float, float]] = {
    "forward": (0.0, 0.0),
    "backward": (math.pi, 0.0),
    "sideways": (math.pi / 2, 0.0),
    "turn": (0.0, 1.0),
}
FREQUENCIES_HZ = (0.5, 0.75, 1.0, 1.5, 2.0)
STEP_SIZES_M = (0.02, 0.04, 0.06, 0.08)


@dataclass
class Measurement:
    """One held command and what the body did (velocities in the body's direction frame)."""

    gait: str
    motion: str
    frequency_hz: float
    step_size_m: float
    direction_rad: float
    turn: float
    vx_mps: float
    vy_mps: float
    yaw_rate_radps: float
    #: RMS of the per-step velocity (v_x, v_y) about its mean [m/s].
    v_spread_mps: float
    #: RMS of the per-step yaw rate about its mean [rad/s].
    yaw_spread_radps: float
    power_w: float
    stability: float
    #: Speed along the commanded direction / the no-slip foot speed a ν / β (translation),
    #: or yaw rate · foot radius / a ν / β (turning).
    slip_ratio: float
    fell: bool


def action_for(env: Any, command: dict[str, Any]) -> Any:
    """The env action that decodes to ``command`` (the baselines' encoding)."""
    from hexapod_env.baselines import FixedGaitBaseline

    return FixedGaitBaseline(env, command["gait"]).action(command)


def hold(
    env: Any,
    gait: str,
    step_size_m: float,
    frequency_hz: float,
    direction_rad: float = 0.0,
    turn: float = 0.0,
    seed: int = seeds.CALIBRATION.start,
    foot_radius_m: float = FOOT_RADIUS_M,
    motion: str = "",
    settle_s: float | None = None,
    measure_s: float | None = None,
    on_measured: Callable[[Any], None] | None = None,
) -> Measurement:
    """Holds one command from reset and measures the body's steady velocity: after
    ``settle_s``, over ``measure_s`` (None: the module doc's, ``SETTLE_PERIODS`` and
    ``MEASURE_PERIODS`` with their least seconds). ``on_measured(env)`` after each measured
    step: what else a caller records."""
    command = {
        "gait": gait,
        "step_size": step_size_m,
        "step_height": STEP_HEIGHT_M,
        "direction": direction_rad,
        "turn": turn,
        "frequency": frequency_hz,
    }
    action = action_for(env, command)
    settle = max(SETTLE_MIN_S, SETTLE_PERIODS / frequency_hz) if settle_s is None else settle_s
    measure = max(MEASURE_MIN_S, MEASURE_PERIODS / frequency_hz) if measure_s is None else measure_s
    n_settle = round(settle / env.policy_dt_s)
    n_measure = round(measure / env.policy_dt_s)
    env.reset(seed=seed)
    vel, energy, stab, fell = [], 0.0, [], False
    for k in range(n_settle + n_measure):
        _, _, term, _, info = env.step(action)
        if term:
            fell = True
            break
        if k >= n_settle:
            vel.append(info["velocity"])
            energy += float(info["energy"])
            stab.append(float(info["reward_stability"]))
            if on_measured is not None:
                on_measured(env)
    v = np.array(vel) if vel else np.full((1, 3), np.nan)
    mean = v.mean(axis=0)
    duty = gait_table(gait)[2]
    foot_speed = step_size_m * frequency_hz / duty
    if turn == 0.0:
        along = mean[0] * math.cos(direction_rad) + mean[1] * math.sin(direction_rad)
    else:
        along = math.copysign(1.0, turn) * mean[2] * foot_radius_m
    return Measurement(
        gait=gait,
        motion=motion,
        frequency_hz=frequency_hz,
        step_size_m=step_size_m,
        direction_rad=direction_rad,
        turn=turn,
        vx_mps=float(mean[0]),
        vy_mps=float(mean[1]),
        yaw_rate_radps=float(mean[2]),
        v_spread_mps=float(np.sqrt(np.mean(np.sum((v[:, :2] - mean[:2]) ** 2, axis=1)))),
        yaw_spread_radps=float(np.sqrt(np.mean((v[:, 2] - mean[2]) ** 2))),
        power_w=energy / max(len(vel) * env.policy_dt_s, 1e-9),
        stability=float(np.mean(stab)) if stab else float("nan"),
        slip_ratio=float(along / foot_speed) if foot_speed > 0 else float("nan"),
        fell=fell,
    )


def _job(args: tuple[str, str, float, float, dict[str, Any]]) -> dict[str, Any]:
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    gait, motion, freq, step, env_kwargs = args
    env = HexapodCPGEnv(**env_kwargs)
    direction, turn = MOTIONS[motion]
    m = hold(env, gait, step, freq, direction, turn, motion=motion)
    env.close()
    return asdict(m)


def sweep(
    gaits: list[str],
    motions: list[str],
    frequencies: list[float],
    step_sizes: list[float],
    env_kwargs: dict[str, Any] | None = None,
    workers: int = 1,
) -> list[dict[str, Any]]:
    """Every (gait, motion, frequency, step size) held once; the measurements."""
    jobs = [
        (g, m, f, a, dict(env_kwargs or {}))
        for g, m, f, a in itertools.product(gaits, motions, frequencies, step_sizes)
    ]
    if workers <= 1:
        return [_job(j) for j in jobs]
    with mp.get_context("forkserver").Pool(workers) as pool:
        return pool.map(_job, jobs, chunksize=4)


def envelope(rows: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, float]]]:
    """Per gait and motion, the largest speed reached without a fall (m/s, or rad/s for
    turning) and the frequency and step size that reached it."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for r in rows:
        if r["fell"]:
            continue
        direction, turn = r["direction_rad"], r["turn"]
        if turn:
            speed = abs(r["yaw_rate_radps"])
        else:
            speed = r["vx_mps"] * math.cos(direction) + r["vy_mps"] * math.sin(direction)
        best = out.setdefault(r["gait"], {}).get(r["motion"])
        if best is None or speed > best["speed"]:
            out[r["gait"]][r["motion"]] = {
                "speed": float(speed),
                "frequency_hz": r["frequency_hz"],
                "step_size_m": r["step_size_m"],
            }
    return out


def markdown(rows: list[dict[str, Any]], env: dict[str, Any], cmd: str) -> str:
    """The table of every measurement and the envelope per gait."""
    lines = [
        "# Reachable envelope of the fixed gaits",
        "",
        f"`{cmd}`; flat ground, step height {STEP_HEIGHT_M} m, one held command per row "
        "(settled, then averaged; `train/envelope.py`). Speeds along the commanded direction "
        "[m/s]; turning on the spot (turn = 1): yaw rate [rad/s]. Slip ratio: achieved / "
        "no-slip speed.",
        "",
        "## Largest speed reached without a fall",
        "",
        "| gait | " + " | ".join(MOTIONS) + " |",
        "|---|" + "---|" * len(MOTIONS),
    ]
    for g, per in env.items():
        cells = []
        for m in MOTIONS:
            e = per.get(m)
            unit = "rad/s" if m == "turn" else "m/s"
            cells.append(
                f"{e['speed']:.3f} {unit} ({e['frequency_hz']:g} Hz, {e['step_size_m']:g} m)"
                if e
                else "–"
            )
        lines.append(f"| {g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Every measurement",
        "",
        "| gait | motion | ν [Hz] | a [m] | v_x [m/s] | v_y [m/s] | ω [rad/s] | slip ratio "
        "| v spread [m/s] | power [W] | fell |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['gait']} | {r['motion']} | {r['frequency_hz']:g} | {r['step_size_m']:g} "
            f"| {r['vx_mps']:.3f} | {r['vy_mps']:.3f} | {r['yaw_rate_radps']:.3f} "
            f"| {r['slip_ratio']:.2f} | {r['v_spread_mps']:.3f} | {r['power_w']:.2f} "
            f"| {'yes' if r['fell'] else ''} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m train.envelope", description=__doc__)
    p.add_argument("--out", type=Path, required=True, help="JSON of every measurement")
    p.add_argument("--md", type=Path, help="also a Markdown table")
    p.add_argument(
        "--gaits", nargs="+", default=gait_names(), choices=gait_names(), help="default: all"
    )
    p.add_argument(
        "--motions", nargs="+", default=list(MOTIONS), choices=list(MOTIONS), help="default: all"
    )
    p.add_argument(
        "--frequencies",
        nargs="+",
        type=float,
        default=list(FREQUENCIES_HZ),
        help=f"CPG frequencies [Hz] (default {' '.join(map(str, FREQUENCIES_HZ))})",
    )
    p.add_argument(
        "--step-sizes",
        nargs="+",
        type=float,
        default=list(STEP_SIZES_M),
        help=f"step sizes [m] (default {' '.join(map(str, STEP_SIZES_M))})",
    )
    p.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    a = p.parse_args(argv)
    from hexapod_env.manifest import Manifest

    # Every measurement is reset with the first calibration seed (``hold``).
    manifest = Manifest.start(seeds=[seeds.CALIBRATION.start], producer="envelope")
    t0 = time.monotonic()
    rows = sweep(a.gaits, a.motions, a.frequencies, a.step_sizes, workers=a.workers)
    env = envelope(rows)
    cmd = "python -m train.envelope " + " ".join(argv if argv is not None else sys.argv[1:])
    a.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"command": cmd, "wall_time_s": round(time.monotonic() - t0, 1)}
    a.out.write_text(json.dumps({**doc, "envelope": env, "measurements": rows}) + "\n")
    if a.md:
        a.md.write_text(markdown(rows, env, cmd))
    manifest.finish(a.out.parent)
    print(json.dumps(env, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
