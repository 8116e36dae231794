"""The command ``python -m hexapod_env.view`` (the package's docstring), and the two
recordings it and other commands make: of a telemetry log and of a simulated episode."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import hexapod_env.view as view
from hexapod_env.core import RobotGeometry
from hexapod_env.log_replay import TelemetryLog, parse_log
from hexapod_env.view.log import robot_run
from hexapod_env.view.recording import default_blueprint, open_recording, write_run
from hexapod_env.view.sim import EpisodeRecorder, replay_run

#: Where the robot of a log stands when its replay is beside it (y [m]): next to the
#: simulated robot rather than inside it (a log holds no body position).
BESIDE_SIM_Y = 0.4


def _geometry(log: TelemetryLog) -> RobotGeometry:
    """The log's geometry (its ``start`` line), else the paper's."""
    text = (log.start or {}).get("geometry")
    return RobotGeometry.from_toml_str(text) if isinstance(text, str) else RobotGeometry.paper()


def record_log(
    path: str | Path,
    save: Path | None = None,
    spawn: bool = False,
    web: bool = False,
    sim: bool = False,
    replayed: dict[str, Any] | None = None,
    **env_kwargs: Any,
) -> list[str]:
    """A recording of a telemetry log (``robot/``; with ``sim`` its MuJoCo replay under
    ``sim/``, ``replay_run``, ``env_kwargs`` for the env); returns the lines left out, each
    ``FILE:N: why``, which also go to stderr."""
    log = parse_log(path, strict=False)
    for p in log.problems:
        print(f"warning: {p}: line left out", file=sys.stderr)
    robot = robot_run(log)
    roots = ["robot", "sim"] if sim else ["robot"]
    rec = open_recording(Path(path).stem, save, spawn, web, default_blueprint(roots))
    write_run(rec, "robot", robot, _geometry(log), BESIDE_SIM_Y if sim else 0.0)
    if sim:
        sim_run = replay_run(log, robot, replayed, **env_kwargs)
        write_run(rec, "sim", sim_run, RobotGeometry.paper())
    rec.flush()
    if save is not None:
        rec.disconnect()
    return log.problems


def record_episode(
    env: Any, ctl: Any, seed: int, save: Path, name: str, root: str = "sim"
) -> dict[str, Any]:
    """A recording (file ``save``) of one episode of controller ``ctl`` (``predict`` like
    stable-baselines3's) in ``env`` from ``reset(seed=seed)``; returns the steps and the
    return."""
    obs, _ = env.reset(seed=seed)
    recorder = EpisodeRecorder(env)
    recorder.add()
    ret, done, steps = 0.0, False, 0
    while not done:
        action, _ = ctl.predict(obs, deterministic=True)
        obs, reward, term, trunc, info = env.step(action)
        recorder.add(info)
        ret += float(reward)
        steps += 1
        done = term or trunc
    rec = open_recording(name, save, blueprint=default_blueprint([root], episode=True))
    write_run(rec, root, recorder.run(), RobotGeometry.paper())
    rec.flush()
    rec.disconnect()
    return {"steps": steps, "return": ret, "path": str(save)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m hexapod_env.view",
        description=view.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", type=Path, help="a telemetry log (hexapod walk|replay --log)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--save", type=Path, metavar="FILE.rrd", help="write a file (default LOG.rrd)")
    out.add_argument("--spawn", action="store_true", help="open the native viewer")
    out.add_argument("--web", action="store_true", help="serve the web viewer until Ctrl-C")
    p.add_argument("--sim", action="store_true", help="add the MuJoCo replay under sim/")
    p.add_argument("--servo-params", type=Path, help="the replay's simulated servo (--sim)")
    a = p.parse_args(argv)
    save = a.save if a.save or a.spawn or a.web else a.log.with_suffix(".rrd")
    kw = {} if a.servo_params is None else {"servo_params": str(a.servo_params)}
    try:
        problems = record_log(a.log, save, a.spawn, a.web, a.sim, **kw)
    except (OSError, ValueError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if save is not None:
        print(f"wrote {save}: view it with `rerun {save}`")
    if problems:
        print(f"{len(problems)} line(s) of {a.log} left out (above)", file=sys.stderr)
    if a.web:
        print("serving the web viewer; Ctrl-C stops it")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0
