"""Replay a robot telemetry log in MuJoCo: the same goal stream, simulated.

``hexapod walk|replay --log FILE`` writes one ``cycle`` line per control cycle with the 18
goals it sent (``rust/hexapod-cli/src/log.rs``). ``replay_log`` feeds those goals, at the
log's loop rate, to the simulated AX-12A servos and MuJoCo exactly as the env does with the
core's goals, and returns what the simulation did next to what the robot reported, so the
two can be compared on one command stream::

    python -m hexapod_env.replay walk.jsonl      # prints the comparison
    python -m hexapod_env.replay walk.jsonl --servo-params servo_params.toml   # a fitted servo
    python -m hexapod_env.replay walk.jsonl --config robot.toml   # its sim_servo_params
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.core import SimServos
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.servo_model import servo_params_of_config


def read_log(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The ``start`` line and the ``cycle`` lines of a telemetry log."""
    start: dict[str, Any] | None = None
    cycles = []
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        try:
            x = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{n}: not a JSON line ({e})") from None
        if x.get("type") == "start":
            start = x
        elif x.get("type") == "cycle" and x.get("phase") != "pose":
            cycles.append(x)
    if start is None:
        raise ValueError(f"{path}: no 'start' line: not a telemetry log of hexapod walk/replay")
    return start, cycles


def replay_log(path: str | Path, **env_kwargs: Any) -> dict[str, Any]:
    """Simulates the log's goal stream; returns per cycle the simulated joint angles
    ``sim_q`` (n, 18) [rad], the robot's reported present positions ``robot_ticks`` (n, 18,
    NaN where a servo was not read that cycle), the simulated present positions
    ``sim_ticks`` (n, 18), the body position ``base_xyz`` (n, 3) and the times ``t``."""
    start, cycles = read_log(path)
    if not cycles:
        raise ValueError(f"{path}: no walk or settle cycles to replay")
    dt = 1.0 / float(start["loop_hz"])
    env = HexapodCPGEnv(control_dt=dt, policy_dt=dt, **env_kwargs)
    env.reset(seed=0)
    servos = SimServos(env.data.qpos[7:].copy())
    ids = list(start["ids"])
    n = len(cycles)
    sim_q = np.empty((n, 18))
    sim_ticks = np.empty((n, 18))
    robot = np.full((n, 18), np.nan)
    base = np.empty((n, 3))
    rad_per_tick = 300.0 / 1024.0 * np.pi / 180.0
    for k, c in enumerate(cycles):
        goals = np.asarray(c["goals"], dtype=np.uint16)
        setpoints = servos.follow(goals, env.model.opt.timestep, env.substeps)
        env.advance(setpoints)
        sim_q[k] = env.data.qpos[7:]
        sim_ticks[k] = 512.0 + sim_q[k] / rad_per_tick
        base[k] = env.data.qpos[:3]
        for r in c["reads"]:
            if "position" in r and r["id"] in ids:
                robot[k, ids.index(r["id"])] = r["position"]
    env.close()
    return {
        "t": np.array([c["t"] for c in cycles]),
        "sim_q": sim_q,
        "sim_ticks": sim_ticks,
        "robot_ticks": robot,
        "base_xyz": base,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hexapod_env.replay", description=__doc__)
    p.add_argument("log", type=Path)
    p.add_argument("--servo-params", type=Path, help="the simulated servo (hexapod_env.sysid)")
    p.add_argument("--config", type=Path, help="a robot config: its sim_servo_params file")
    a = p.parse_args(argv)
    try:
        params = a.servo_params
        if params is None and a.config is not None:
            params = servo_params_of_config(a.config)
        kw = {} if params is None else {"servo_params": str(params)}
        r = replay_log(a.log, **kw)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    d = np.abs(r["sim_ticks"] - r["robot_ticks"])
    moved = r["base_xyz"][-1, :2] - r["base_xyz"][0, :2]
    print(f"{len(r['t'])} cycles over {r['t'][-1] - r['t'][0]:.2f} s")
    print(f"simulated body moved {np.linalg.norm(moved):.3f} m ({moved[0]:+.3f}, {moved[1]:+.3f})")
    print(
        f"present position, simulation vs robot: median {np.nanmedian(d):.1f} ticks, "
        f"95th percentile {np.nanpercentile(d, 95):.1f} ticks over {np.isfinite(d).sum()} reads"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
