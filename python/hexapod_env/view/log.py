"""The robot's side of a telemetry log as a ``Run`` (``hexapod_env.view``)."""

from __future__ import annotations

import numpy as np

from hexapod_env.ax12 import signed_load
from hexapod_env.log_replay import TelemetryLog, servo_map_of
from hexapod_env.view.run import Run, command_arrays


def robot_run(log: TelemetryLog) -> Run:
    """The robot's side of a telemetry log: every cycle (pose, walk, settle), each servo's
    reads at the cycles that made them (the latest, where a cycle read a servo twice), the
    events."""
    start = log.start
    assert start is not None
    ids = [int(i) for i in start.get("ids", range(1, 19))]
    index = {sid: k for k, sid in enumerate(ids)}
    cycles = log.cycles
    n = len(cycles)
    present, load = np.full((n, 18), np.nan), np.full((n, 18), np.nan)
    voltage, temperature = np.full((n, 18), np.nan), np.full((n, 18), np.nan)
    missed = np.zeros(n)
    for k, c in enumerate(cycles):
        for r in c.get("reads", []):
            j = index.get(r.get("id")) if isinstance(r, dict) else None
            if j is None:
                continue
            if r.get("missed"):
                missed[k] += 1
            if "position" in r:
                present[k, j] = r["position"]
                load[k, j] = r.get("load", np.nan)
            if "voltage" in r:
                voltage[k, j] = r["voltage"]
                temperature[k, j] = r.get("temperature", np.nan)
    commands = [c.get("command") for c in cycles]
    command = None
    if n and all(isinstance(x, dict) for x in commands):
        command = command_arrays(commands)
    phases = [c.get("cpg_phase") for c in cycles]
    tasks = [c.get("task") for c in cycles]
    signs, offsets = servo_map_of(start)
    return Run(
        t=np.array([c["t"] for c in cycles], dtype=float),
        present=present,
        goal=np.array([[g[0] for g in c["goals"]] for c in cycles], dtype=float).reshape(n, 18),
        load=signed_load(load),
        voltage=voltage,
        temperature=temperature,
        cpg_phase=np.array(phases, dtype=float).reshape(n, 6)
        if n and all(p is not None for p in phases)
        else None,
        gait=[x["gait"] for x in commands] if command is not None else None,
        command=command,
        task=np.array([x if x is not None else [np.nan] * 3 for x in tasks], dtype=float)
        if any(x is not None for x in tasks)
        else None,
        clamped=[list(c.get("clamped", [])) for c in cycles],
        missed=missed,
        events=[(float(e["t"]), e["what"], str(e.get("detail", ""))) for e in log.events],
        signs=signs,
        offsets=offsets,
    )
