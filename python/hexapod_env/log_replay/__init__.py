"""Replay a robot telemetry log in MuJoCo: the same goal stream, simulated.

``hexapod walk|replay --log FILE`` writes one ``cycle`` line per control cycle with the 18
goals it sent (``rust/hexapod-robot/src/log.rs``). ``replay_log`` feeds those goals, at the
log's loop rate, to the simulated AX-12A servos and MuJoCo exactly as the env does with the
core's goals, and returns what the simulation did next to what the robot reported, so the
two can be compared on one command stream::

    python -m hexapod_env.log_replay walk.jsonl      # prints the comparison
    python -m hexapod_env.log_replay walk.jsonl --servo-params servo_params.toml   # a fitted servo
    python -m hexapod_env.log_replay walk.jsonl --config robot.toml   # its sim_servo_params
    python -m hexapod_env.log_replay walk.jsonl --rerun walk.rrd   # and a Rerun recording

``--rerun FILE.rrd`` (the viz extra) writes the robot's log and the replay into one recording,
the robot under ``robot/`` and the simulation under ``sim/`` (``hexapod_env.view``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from hexapod_env.ax12 import angles_to_ticks
from hexapod_env.core import SimServos
from hexapod_env.envs.cpg_env import HexapodCPGEnv

#: The line types of a telemetry log (``rust/hexapod-robot/src/log.rs``).
LINE_TYPES = ("start", "cycle", "sysid", "event", "summary")


@dataclass
class TelemetryLog:
    """The lines of a telemetry log by type, each with its line number ``n`` added."""

    start: dict[str, Any] | None = None
    cycles: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    summary: dict[str, Any] | None = None
    #: The lines left out: ``"FILE:N: why"``.
    problems: list[str] = field(default_factory=list)


def _finite(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _line_problem(x: Any) -> str | None:
    """Why a decoded line is unusable (None: usable)."""
    if not isinstance(x, dict):
        return f"expected a JSON object, got {type(x).__name__}"
    kind = x.get("type")
    if kind not in LINE_TYPES:
        return f"type = {kind!r}: expected one of {', '.join(LINE_TYPES)}"
    if kind in ("cycle", "event", "start") and not _finite(x.get("t")):
        return f"{kind} line with t = {x.get('t')!r}: expected a finite number of seconds"
    if kind == "start" and not (_finite(x.get("loop_hz")) and x["loop_hz"] > 0):
        return f"start line with loop_hz = {x.get('loop_hz')!r}: expected a positive number"
    if kind == "cycle":
        g = x.get("goals")
        if not (
            isinstance(g, list)
            and len(g) == 18
            and all(isinstance(p, list) and len(p) == 2 and all(map(_finite, p)) for p in g)
        ):
            return "cycle line whose goals are not 18 [position, speed] pairs"
        if not isinstance(x.get("reads", []), list):
            return f"cycle line with reads = {x['reads']!r}: expected a list"
    if kind == "event" and not isinstance(x.get("what"), str):
        return f"event line with what = {x.get('what')!r}: expected a string"
    return None


def parse_log(path: str | Path, strict: bool = True) -> TelemetryLog:
    """Every line of a telemetry log, by type. A file without a ``start`` line raises
    ``ValueError``; so does, after that, the first line that is not JSON (a truncated last
    line), not an object or lacks a field its type needs, naming its line number. With
    ``strict=False`` such lines are left out and named in ``problems`` instead."""
    log = TelemetryLog()
    for n, line in enumerate(Path(path).read_text(errors="replace").splitlines(), 1):
        if not line.strip():
            continue
        try:
            x = json.loads(line)
        except json.JSONDecodeError as e:
            why: str | None = f"not a JSON line ({e})"
        else:
            why = _line_problem(x)
        if why is not None:
            log.problems.append(f"{path}:{n}: {why}")
            continue
        x["n"] = n
        kind = x["type"]
        if kind == "start" and log.start is None:
            log.start = x
        elif kind == "cycle":
            log.cycles.append(x)
        elif kind == "event":
            log.events.append(x)
        elif kind == "summary":
            log.summary = x
    if log.start is None:
        raise ValueError(f"{path}: no 'start' line: not a telemetry log of hexapod walk/replay")
    if strict and log.problems:
        raise ValueError(log.problems[0])
    return log


def read_log(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The ``start`` line and the walk and settle ``cycle`` lines of a telemetry log (a bad
    line raises ``ValueError`` naming it: a comparison is made on whole logs only)."""
    log = parse_log(path)
    assert log.start is not None
    return log.start, [c for c in log.cycles if c.get("phase") != "pose"]


def servo_map_of(start: dict[str, Any]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The servo signs and offsets [rad] (18 each) of a log's ``start`` line; a log without
    them is of the default map (+1, 0)."""
    signs = np.asarray(start.get("signs", np.ones(18)), dtype=np.float64)
    offsets = np.asarray(start.get("offsets_rad", np.zeros(18)), dtype=np.float64)
    return signs, offsets


def replay_log(path: str | Path, **env_kwargs: Any) -> dict[str, Any]:
    """Simulates the log's goal stream (``replay_cycles`` of its walk and settle cycles)."""
    start, cycles = read_log(path)
    if not cycles:
        raise ValueError(f"{path}: no walk or settle cycles to replay")
    return replay_cycles(start, cycles, **env_kwargs)


def replay_cycles(
    start: dict[str, Any], cycles: list[dict[str, Any]], **env_kwargs: Any
) -> dict[str, Any]:
    """Simulates the goals of ``cycles`` at the ``start`` line's loop rate; returns per cycle
    the simulated joint angles ``sim_q`` (n, 18) [rad], the robot's reported present
    positions ``robot_ticks`` (n, 18, NaN where a servo was not read that cycle), the
    simulated present positions ``sim_ticks`` (n, 18, through the robot's servo map), the
    body position ``base_xyz`` (n, 3), its orientation ``base_quat`` (n, 4, w x y z), the
    foot contacts ``contacts`` (n, 6) and the times ``t``."""
    dt = 1.0 / float(start["loop_hz"])
    env = HexapodCPGEnv(control_dt_s=dt, ticks_per_step=1, **env_kwargs)
    env.reset(seed=0)
    # The goals are in the robot's ticks: its servo map turns them into joint angles.
    signs, offsets = servo_map_of(start)
    servos = SimServos(env.data.qpos[7:].copy(), signs=signs, offsets_rad=offsets)
    ids = list(start["ids"])
    n = len(cycles)
    sim_q = np.empty((n, 18))
    sim_ticks = np.empty((n, 18))
    robot = np.full((n, 18), np.nan)
    base = np.empty((n, 7))
    contacts = np.zeros((n, 6), dtype=bool)
    for k, c in enumerate(cycles):
        goals = np.asarray(c["goals"], dtype=np.uint16)
        setpoints = servos.follow(goals, env.model.opt.timestep, env.substeps)
        env.advance(setpoints)
        sim_q[k] = env.data.qpos[7:]
        sim_ticks[k] = angles_to_ticks(sim_q[k], signs, offsets)
        base[k] = env.data.qpos[:7]
        contacts[k] = foot_contacts(env)
        for r in c["reads"]:
            if "position" in r and r["id"] in ids:
                robot[k, ids.index(r["id"])] = r["position"]
    env.close()
    return {
        "t": np.array([c["t"] for c in cycles]),
        "sim_q": sim_q,
        "sim_ticks": sim_ticks,
        "robot_ticks": robot,
        "base_xyz": base[:, :3],
        "base_quat": base[:, 3:],
        "contacts": contacts,
    }


def foot_contacts(env: HexapodCPGEnv) -> npt.NDArray[np.bool_]:
    """Which feet (LEGS order) touch anything in the env's state now."""
    d = env.batch.data(0)
    mujoco.mj_forward(env.model, d)
    feet = env.batch.foot_geoms
    out = np.zeros(6, dtype=bool)
    for c in d.contact[: d.ncon]:
        for leg, g in enumerate(feet):
            if g in (c.geom1, c.geom2):
                out[leg] = True
    return out
