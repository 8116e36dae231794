"""A 10 s posture-changing walk of the robot runtime on the emulated bus, in real time: a
command script (``hexapod_core::script``) that changes the body height, shift and foot
placement every 0.5 s and switches between the tripod and the four-leg gait, run by
``hexapod walk --script`` against ``hexapod emulate``. Measures from the telemetry log the
loop rate of the walk cycles (cycles per second of log time, and the longest gap between
two cycles), and checks every goal the runtime sent against its joint's tick range
(the geometry's joint limits through the default servo map). Writes OUT/posture_walk.json
and its manifest (OUT: ``--out``, default results/posture_walk).

``.venv/bin/python scripts/posture_walk.py [--out DIR] [--smoke]`` (after
``cargo build --release -p hexapod-cli``); about 15 s. ``--smoke`` walks 2 s (four postures)
with the robot config's fastest move to the stance (``pose_speed_rad_s = 3``), as a check of
the script in about 5 s.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.core import RobotGeometry
from hexapod_env.manifest import Manifest

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "target" / "release" / "hexapod"
OUT = ROOT / "results" / "posture_walk"
WALK_S = 10.0
#: The smoke's walk [s] and robot config (module doc).
SMOKE_WALK_S, SMOKE_CONFIG = 2.0, "pose_speed_rad_s = 3.0\n"
#: Postures cycled through (body height, shift x, shift y, radial, tangential [m]) and the
#: gait of each, every CHANGE_S.
POSTURES = [
    ("tripod", (0.0, 0.0, 0.0, 0.0, 0.0)),
    ("tripod", (-0.01, 0.02, -0.02, -0.02, 0.0)),
    ("four_leg:LF+LM", (0.0, -0.03, -0.03, -0.03, 0.01)),
    ("four_leg:LF+LM", (0.01, -0.02, -0.03, -0.02, 0.02)),
    ("tripod", (0.02, 0.0, 0.0, -0.01, -0.01)),
]
CHANGE_S = 0.5
CONTROL_HZ = 50.0


def script(walk_s: float = WALK_S) -> str:
    lines = ["# t, gait, step, height, direction, turn, frequency, body h, x, y, radial, tang."]
    for k in range(int(walk_s / CHANGE_S)):
        gait, p = POSTURES[k % len(POSTURES)]
        step = 0.03 if gait.startswith("four_leg") else 0.04
        lines.append(
            f"{k * CHANGE_S:.1f}, {gait}, {step}, 0.03, 0.0, 0.0, 1.0, " + ", ".join(map(str, p))
        )
    return "\n".join(lines) + "\n"


def goal_limits() -> list[tuple[int, int]]:
    rad_per_tick = 300 / 1024 * np.pi / 180
    lim = RobotGeometry.paper().joint_limits
    return [
        (round(512 + lo / rad_per_tick), round(512 + hi / rad_per_tick))
        for _ in range(6)
        for lo, hi in lim
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=OUT, help="output folder")
    p.add_argument(
        "--smoke",
        action="store_true",
        help=f"a {SMOKE_WALK_S:g} s walk with a faster move to the stance, as a check",
    )
    a = p.parse_args(argv)
    out: Path = a.out
    walk_s = SMOKE_WALK_S if a.smoke else WALK_S
    manifest = Manifest.start([], producer="posture_walk")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        (tmp / "walk.csv").write_text(script(walk_s))
        (tmp / "robot.toml").write_text(SMOKE_CONFIG if a.smoke else "")
        emu = subprocess.Popen(
            [str(HEXAPOD), "emulate"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        assert emu.stdout is not None
        port = emu.stdout.readline().strip()
        try:
            r = subprocess.run(
                [str(HEXAPOD), "walk", "--port", port, "--config", str(tmp / "robot.toml")]
                + ["--script", str(tmp / "walk.csv"), "--duration", str(walk_s)]
                + ["--log", str(tmp / "log.jsonl")],
                capture_output=True,
                text=True,
                timeout=120,
            )
        finally:
            emu.send_signal(signal.SIGINT)
            emu.communicate(timeout=10)
        lines = [json.loads(x) for x in (tmp / "log.jsonl").read_text().splitlines()]
    if r.returncode != 0:
        print(r.stderr)
    cycles = [x for x in lines if x.get("type") == "cycle" and x["phase"] == "walk"]
    t = np.array([c["t"] for c in cycles])
    gaps = np.diff(t)
    limits = goal_limits()
    outside = sum(
        not (limits[j][0] <= g[0] <= limits[j][1]) for c in cycles for j, g in enumerate(c["goals"])
    )
    postures = {tuple(c["command"]["body_shift"]) + (c["command"]["gait"],) for c in cycles}
    res: dict[str, Any] = {
        "exit_code": r.returncode,
        "walk_s": walk_s,
        "walk_cycles": len(cycles),
        "rate_hz": float((len(t) - 1) / (t[-1] - t[0])) if len(t) > 1 else 0.0,
        "target_rate_hz": CONTROL_HZ,
        "longest_gap_ms": float(1000 * gaps.max()) if len(gaps) else 0.0,
        "gaps_over_30ms": int(np.sum(gaps > 0.030)),
        "goals_checked": len(cycles) * 18,
        "goals_outside_limits": int(outside),
        "clamped_joint_cycles": int(sum(len(c["clamped"]) for c in cycles)),
        "distinct_commanded_postures": len(postures),
    }
    res["passed"] = bool(r.returncode == 0 and outside == 0 and res["rate_hz"] >= 0.98 * CONTROL_HZ)
    manifest.publish(out, "posture_walk", res, indent=1)
    print(json.dumps(res, indent=1))
    # A smoke checks that the producer runs; its rate at that size depends on the load.
    return 0 if res["passed"] or a.smoke else 1


if __name__ == "__main__":
    raise SystemExit(main())
