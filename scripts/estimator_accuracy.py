"""Accuracy of the core's proprioceptive estimate (``hexapod_core::estimate``) against the
simulator's truth: the observation's ``contact`` block against MuJoCo's foot contacts, and
its ``odometry`` block (v_x, v_y, yaw rate from leg odometry, no IMU) against the body's
true velocity in its yaw frame at the same instant.

For every calibrated fixed gait (wave, tetrapod, rice, tripod) and held command (speeds
0.03, 0.07, 0.11 m/s forward and to the left, and 0.07 m/s forward while asked for
0.3 rad/s of yaw, with the baseline's turning gain at 1 so that it does turn), one episode on
flat ground per seed with the ground friction, the masses and the servo gains drawn per
episode (``RANDOMIZATION``: so each seed is another robot on another floor), the first 2 s
left out (the start-up). Reported per gait and speed:
the velocity RMSE ``sqrt(mean ‖v_est − v_true‖²)`` [m/s] and as a % of the commanded speed,
the yaw-rate RMSE [rad/s], and the contact precision and recall.

The seeds are validation seeds (``train.seeds.ESTIMATOR``); the estimator's thresholds were
chosen on other episodes (training seed 3, nominal robot, flat ground). Writes
``metrics.json``, ``report.md`` and ``manifest.json`` into ``--out`` (default
``results/estimator``); a smoke run, ``--episodes 1 --seconds 2.5``, takes seconds::

    .venv/bin/python -m scripts.estimator_accuracy [--episodes 4] [--seconds 8] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.baselines import GAITS, CalibratedGaitBaseline
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.manifest import Manifest
from train.seeds import ESTIMATOR, take

SPEEDS_M_S = (0.03, 0.07, 0.11)
#: Directions of travel [rad]: forward, left.
DIRECTIONS_RAD = (0.0, math.pi / 2)
#: The turning case: speed [m/s] forward, yaw rate [rad/s].
TURN = (0.07, 0.3)
#: Left out at the start of each episode [s].
SKIP_S = 2.0
#: Drawn per episode: the ``full`` preset's randomisation (``train/hyperparams/ppo.yml``).
RANDOMIZATION = {
    "friction_range": (0.6, 1.0),
    "mass_scale_range": (0.9, 1.1),
    "servo_gain_range": (0.8, 1.2),
}


def true_velocity(env: HexapodCPGEnv) -> np.ndarray:
    """The body's v_x, v_y in its yaw frame and its yaw rate, now."""
    d = env.data
    w, x, y, z = d.qpos[3:7]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array(
        [c * d.qvel[0] + s * d.qvel[1], -s * d.qvel[0] + c * d.qvel[1], float(d.qvel[5])]
    )


def episode(
    env: HexapodCPGEnv, gait: str, command: np.ndarray, seed: int, seconds: float, turn: bool
) -> dict[str, np.ndarray]:
    st = env.observation_structure
    contact, odo = slice(*st["contact"]), slice(*st["odometry"])
    truth_contact = slice(*st["foot_contact"])
    policy = CalibratedGaitBaseline(env, gait, yaw_gain=1.0 if turn else None)
    env.reset(seed=seed)
    obs = env.pin_command(command)
    steps = round(seconds / env.policy_dt_s)
    skip = round(SKIP_S / env.policy_dt_s)
    rows: dict[str, list[np.ndarray]] = {"est_c": [], "true_c": [], "est_v": [], "true_v": []}
    for t in range(steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
        if t < skip:
            continue
        rows["est_c"].append(obs[contact] > 0.5)
        rows["true_c"].append(obs[truth_contact] > 0.5)
        rows["est_v"].append(obs[odo].copy())
        rows["true_v"].append(true_velocity(env))
    return {k: np.array(v) for k, v in rows.items()}


def score(rows: list[dict[str, np.ndarray]], speed: float) -> dict[str, Any]:
    est_c = np.concatenate([r["est_c"] for r in rows])
    true_c = np.concatenate([r["true_c"] for r in rows])
    est_v = np.concatenate([r["est_v"] for r in rows])
    true_v = np.concatenate([r["true_v"] for r in rows])
    tp = int((est_c & true_c).sum())
    e = est_v - true_v
    v_rmse = float(np.sqrt((e[:, :2] ** 2).sum(axis=1).mean()))
    return {
        "samples": len(est_v),
        "velocity_rmse_m_s": v_rmse,
        "velocity_rmse_pct_of_command": 100.0 * v_rmse / speed,
        "yaw_rate_rmse_rad_s": float(np.sqrt((e[:, 2] ** 2).mean())),
        "mean_true_speed_m_s": float(np.linalg.norm(true_v[:, :2], axis=1).mean()),
        "contact_precision": tp / max(int(est_c.sum()), 1),
        "contact_recall": tp / max(int(true_c.sum()), 1),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=4, help="episodes (seeds) per case")
    p.add_argument("--seconds", type=float, default=8.0, help="length of an episode [s]")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/estimator"),
        help="output folder: metrics.json, report.md, manifest.json (default results/estimator)",
    )
    a = p.parse_args()
    if a.episodes < 1 or a.seconds <= SKIP_S:
        p.error(
            f"--episodes = {a.episodes}, --seconds = {a.seconds:g}: at least 1 episode, longer "
            f"than the {SKIP_S:g} s left out at the start"
        )
    seeds = take(ESTIMATOR, a.episodes)
    manifest = Manifest.start(seeds, producer="estimator")
    env = HexapodCPGEnv(privileged_obs=True, **RANDOMIZATION)
    cases: list[dict[str, Any]] = []
    pooled: list[dict[str, np.ndarray]] = []
    for gait in GAITS:
        plan = [(s, d, 0.0) for s in SPEEDS_M_S for d in DIRECTIONS_RAD] + [(TURN[0], 0.0, TURN[1])]
        for speed, direction, yaw in plan:
            cmd = np.array([speed * math.cos(direction), speed * math.sin(direction), yaw])
            rows = [episode(env, gait, cmd, s, a.seconds, yaw != 0.0) for s in seeds]
            pooled += rows
            case = {
                "gait": gait,
                "speed_m_s": speed,
                "direction_rad": direction,
                "yaw_rate_rad_s": yaw,
            }
            case.update(score(rows, speed))
            cases.append(case)
            print(json.dumps(case))
    overall = score(pooled, float(np.mean([c["speed_m_s"] for c in cases])))
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "metrics.json").write_text(
        json.dumps({"overall": overall, "cases": cases}, indent=2) + "\n"
    )
    lines = [
        "# Proprioceptive estimate against the simulator",
        "",
        "Written by `scripts/estimator_accuracy.py` (its docstring says how); "
        f"{a.episodes} episode(s) of {a.seconds:g} s per case, validation seeds {seeds}, "
        f"flat ground with {RANDOMIZATION} drawn per episode, the calibrated fixed gaits at "
        "held commands. No IMU: velocity from leg odometry only.",
        "",
        "| gait | command | velocity RMSE [m/s] | % of command | yaw-rate RMSE [rad/s] | "
        "contact precision | contact recall |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        where = "left" if c["direction_rad"] else "forward"
        what = f"{c['speed_m_s']:.2f} m/s {where}"
        if c["yaw_rate_rad_s"]:
            what += f", {c['yaw_rate_rad_s']:.1f} rad/s"
        lines.append(
            f"| {c['gait']} | {what} | {c['velocity_rmse_m_s']:.3f} | "
            f"{c['velocity_rmse_pct_of_command']:.0f} % | {c['yaw_rate_rmse_rad_s']:.3f} | "
            f"{c['contact_precision']:.3f} | {c['contact_recall']:.3f} |"
        )
    lines += [
        "",
        f"All cases pooled: velocity RMSE {overall['velocity_rmse_m_s']:.3f} m/s, yaw-rate "
        f"RMSE {overall['yaw_rate_rmse_rad_s']:.3f} rad/s, contact precision "
        f"{overall['contact_precision']:.3f}, recall {overall['contact_recall']:.3f}.",
        "",
    ]
    (a.out / "report.md").write_text("\n".join(lines))
    manifest.finish(a.out)
    print(f"wrote {a.out}/report.md")


if __name__ == "__main__":
    main()
