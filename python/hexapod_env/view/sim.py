"""The simulation's side as a ``Run``: the MuJoCo replay of a telemetry log, and a simulated
episode of ``HexapodCPGEnv`` (``hexapod_env.view``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hexapod_env.ax12 import angles_to_ticks
from hexapod_env.log_replay import TelemetryLog, foot_contacts, replay_cycles
from hexapod_env.view.run import REWARD_TERMS, Run, command_arrays


def replay_run(
    log: TelemetryLog, robot: Run, replayed: dict[str, Any] | None = None, **env_kwargs: Any
) -> Run:
    """The MuJoCo replay of the log's walk and settle cycles (``hexapod_env.log_replay``; or
    ``replayed``, what ``replay_cycles`` returned for them), in the robot's ticks (its servo
    map)."""
    assert log.start is not None
    cycles = [c for c in log.cycles if c.get("phase") != "pose"]
    if not cycles:
        raise ValueError("no walk or settle cycles to replay")
    r = replayed if replayed is not None else replay_cycles(log.start, cycles, **env_kwargs)
    if len(r["t"]) != len(cycles):
        raise ValueError(f"the replay has {len(r['t'])} cycles, the log {len(cycles)}")
    keep = np.array([c.get("phase") != "pose" for c in log.cycles])
    present = angles_to_ticks(r["sim_q"], robot.signs, robot.offsets)
    return Run(
        t=r["t"],
        present=present,
        goal=None if robot.goal is None else robot.goal[keep],
        cpg_phase=None if robot.cpg_phase is None else robot.cpg_phase[keep],
        gait=None if robot.gait is None else [str(g) for g in np.asarray(robot.gait)[keep]],
        body=np.concatenate([r["base_xyz"], r["base_quat"]], axis=1),
        contacts=r["contacts"],
        signs=robot.signs,
        offsets=robot.offsets,
    )


class EpisodeRecorder:
    """Collects a simulated episode of ``HexapodCPGEnv`` step by step (``add`` after each
    ``reset`` and ``step``) into a ``Run``."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.rows: list[dict[str, Any]] = []

    def add(self, info: dict[str, Any] | None = None) -> None:
        """One row: the state the env is in now, and the step's ``info`` (None after a
        reset)."""
        env = self.env
        b = env.batch
        d = b.data(0)
        cmd = b.engine.command(0)
        row: dict[str, Any] = {
            "t": float(b.time[0]),
            "qpos": d.qpos[:7].copy(),
            "q": d.qpos[7:].copy(),
            "contacts": foot_contacts(env),
            "phase": np.asarray(b.engine.phase(0), dtype=float).copy(),
            "gait": b.engine.gait(0),
            "command": cmd,
            "info": info,
        }
        self.rows.append(row)

    def run(self) -> Run:
        rows = self.rows
        n = len(rows)
        zero = np.zeros(18)
        nan3 = [np.nan] * 3
        infos = [r["info"] for r in rows]
        rewards = {
            term: np.array([np.nan if i is None else i[f"reward_{term}"] for i in infos])
            for term in REWARD_TERMS
        }
        rewards["total"] = np.sum([rewards[t] for t in REWARD_TERMS], axis=0)
        cmds = [r["command"] for r in rows]
        return Run(
            t=np.array([r["t"] for r in rows]),
            present=angles_to_ticks(np.array([r["q"] for r in rows]).reshape(n, 18), 1.0, zero),
            cpg_phase=np.array([r["phase"] for r in rows]).reshape(n, 6),
            gait=[r["gait"] for r in rows],
            command=command_arrays(cmds),
            task=np.array([nan3 if i is None else i["command"] for i in infos], dtype=float),
            velocity=np.array([nan3 if i is None else i["velocity"] for i in infos], dtype=float),
            body=np.array([r["qpos"] for r in rows]).reshape(n, 7),
            contacts=np.array([r["contacts"] for r in rows]).reshape(n, 6),
            rewards=rewards,
        )
