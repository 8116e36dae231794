"""See what the robot and the simulation did: Rerun recordings of robot logs, their MuJoCo
replays and simulated episodes (the ``viz`` extra, ``pip install ".[viz]"``).

``python -m hexapod_env.view LOG.jsonl`` turns a telemetry log of ``hexapod walk|replay
--log`` (``rust/hexapod-cli/src/log.rs``) into a recording::

    python -m hexapod_env.view walk.jsonl --save walk.rrd   # a file (the default: LOG.rrd)
    python -m hexapod_env.view walk.jsonl --spawn           # the native viewer
    python -m hexapod_env.view walk.jsonl --web             # the web viewer, until Ctrl-C
    python -m hexapod_env.view walk.jsonl --sim --save walk.rrd   # and its MuJoCo replay

``python -m hexapod_env.log_replay LOG --rerun FILE.rrd`` writes the same robot-and-replay
recording, and ``python -m train.evaluate --rerun`` one recording per controller and
scenario (``record_episode``). The time axis ``t`` is the log's (seconds since the port was
opened) or the episode's time.

Entity paths: the robot under ``robot/``, the simulation under ``sim/``, with the same paths
below, so the two show side by side in one recording. ``ROOT`` is either; a path is left out
where its source does not know it (a robot log has no body pose, contacts or rewards).

| path | what |
|---|---|
| ``ROOT/body`` | the body's pose in the world (the robot: standing, beside a replay) |
| ``ROOT/body/legs`` | the legs from the present positions, through the core's forward kinematics |
| ``ROOT/body/goal`` | the goal pose, a ghost |
| ``ROOT/body/feet`` | the feet (simulation: green where they touch the ground) |
| ``ROOT/trajectory`` | the path of the body (static) |
| ``ROOT/joint/{LF_coxa…RF_tibia}/goal``, ``…/present`` | goal and present position [ticks] |
| ``ROOT/load/{joint}`` | load [fraction of the stall torque, signed] |
| ``ROOT/voltage/{joint}``, ``ROOT/temperature/{joint}`` | [V], [°C] |
| ``ROOT/cpg/phase/{LF…RF}`` | the CPG phase θ of each leg [rad, 0 … 2π] |
| ``ROOT/gait`` | the gait (index in ``gait_names()``: wave, tetrapod, rice, tripod); |
|  | ``ROOT/gait/switch`` the switches as text |
| ``ROOT/command/step_size/{leg}``, ``…/step_height/{leg}`` [m], ``…/direction`` [rad], |
|  | ``…/turn``, ``…/frequency`` [Hz]: the CPG command |
| ``ROOT/velocity/{vx,vy,yaw}/command``, ``…/measured`` | task command against the measured |
|  | velocity [m/s, rad/s] (the robot: the task command of a policy only) |
| ``ROOT/clamped`` | joints clamped per cycle, and the clamped joints as text when they change |
| ``ROOT/missed`` | servo reads without a reply per cycle |
| ``ROOT/contact/{leg}`` | foot contact (1) or not (0) |
| ``ROOT/reward/{velocity,yaw,energy,stability,fall}``, ``…/total`` | the reward terms |
| ``ROOT/events`` | the log's events (``start``, ``fault``, ``watchdog``, ``stop``, …), a text log |

A log line that cannot be read (not JSON, e.g. a truncated last line; a field missing) is
left out and reported with its line number on stderr; the rest is converted.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.ax12 import angles_to_ticks, signed_load, ticks_to_angles
from hexapod_env.core import RobotGeometry, gait_names
from hexapod_env.envs.batch import LEGS
from hexapod_env.log_replay import TelemetryLog, parse_log, replay_cycles

Array = npt.NDArray[np.float64]
#: The time axis of every recording [s].
TIMELINE = "t"
#: The Rerun application of the recordings.
APPLICATION_ID = "hexapod"
JOINTS = ("coxa", "femur", "tibia")
#: The 18 joints in the core's order (``3·leg + joint``).
JOINT_NAMES = [f"{leg}_{j}" for leg in LEGS for j in JOINTS]
#: Text-log levels of the events (others are INFO).
EVENT_LEVELS = {
    "fault": "ERROR",
    "recovery failed": "ERROR",
    "watchdog": "WARN",
    "rejected": "WARN",
    "clamp": "WARN",
}
REWARD_TERMS = ("velocity", "yaw", "energy", "stability", "fall")
#: The legs of the robot and of the simulation, and the goal pose's ghost.
LEG_COLORS = {"robot": (40, 120, 220, 255), "sim": (170, 90, 220, 255)}
LEG_COLOR, GOAL_COLOR = LEG_COLORS["robot"], (255, 160, 40, 110)
#: Where the robot of a log stands when its replay is beside it (y [m]): next to the
#: simulated robot rather than inside it (a log holds no body position).
BESIDE_SIM_Y = 0.4
CONTACT_COLOR, AIR_COLOR = (40, 200, 80, 255), (150, 150, 150, 255)


@dataclass
class Run:
    """What a robot or a simulation did, one row per cycle or step at times ``t`` [s]; an
    array is NaN where a value was not measured that row, a field None where the source does
    not know it."""

    t: Array
    #: Present and goal positions (n, 18) [ticks].
    present: Array
    goal: Array | None = None
    #: Load (n, 18) [signed fraction of the stall torque], voltage [V], temperature [°C].
    load: Array | None = None
    voltage: Array | None = None
    temperature: Array | None = None
    #: CPG phases (n, 6) [rad] and the gait per row.
    cpg_phase: Array | None = None
    gait: list[str] | None = None
    #: The CPG command: step_size, step_height (n, 6), direction, turn, frequency (n,).
    command: dict[str, Array] | None = None
    #: Task command and measured velocity (n, 3): v_x, v_y [m/s], yaw rate [rad/s].
    task: Array | None = None
    velocity: Array | None = None
    #: Joints clamped per row, missed reads per row.
    clamped: list[list[int]] | None = None
    missed: Array | None = None
    #: Body pose (n, 7): position [m] and orientation quaternion (w, x, y, z) in the world.
    body: Array | None = None
    contacts: npt.NDArray[np.bool_] | None = None
    #: Reward terms by name (n,).
    rewards: dict[str, Array] | None = None
    #: (t, what, detail) of each event.
    events: list[tuple[float, str, str]] = field(default_factory=list)
    #: The servo map (18 signs and offsets [rad]) turning ticks into joint angles.
    signs: Array = field(default_factory=lambda: np.ones(18))
    offsets: Array = field(default_factory=lambda: np.zeros(18))


def _rerun() -> Any:
    try:
        import rerun
    except ImportError:
        raise ImportError(
            "hexapod_env.view needs the viz extra: pip install '.[viz]' (rerun-sdk)"
        ) from None
    return rerun


def command_arrays(commands: list[dict[str, Any]], direction_key: str) -> dict[str, Array]:
    """The CPG commands of a run as arrays over time; the direction of travel is
    ``direction_key`` in them (``direction`` in a log, ``heading`` in the controller's dict)."""
    keys = {
        "step_size": "step_size",
        "step_height": "step_height",
        "direction": direction_key,
        "turn": "turn",
        "frequency": "frequency",
    }
    return {k: np.array([c[src] for c in commands], dtype=float) for k, src in keys.items()}


def leg_points(geometry: RobotGeometry, q: Array) -> Array:
    """The stick figure of joint angles ``q`` (n, 18) [rad]: per row and leg the hip, the
    coxa's end, the knee and the foot (n, 6, 4, 3) in the body frame [m]; the foot from the
    core's forward kinematics (eq. (5)), the joints between along its chain."""
    n = q.shape[0]
    out = np.empty((n, 6, 4, 3))
    mount = geometry.mount_angles
    r, l1, l2 = geometry.hip_radius, geometry.coxa, geometry.femur
    for leg in range(6):
        qs = q[:, 3 * leg : 3 * leg + 3]
        a = mount[leg]
        a1 = a + qs[:, 0]
        radial = np.stack([np.cos(a1), np.sin(a1), np.zeros(n)], axis=1)
        hip = np.array([r * math.cos(a), r * math.sin(a), 0.0])
        out[:, leg, 0] = hip
        out[:, leg, 1] = hip + l1 * radial
        out[:, leg, 2] = out[:, leg, 1] + l2 * np.cos(qs[:, 1])[:, None] * radial
        out[:, leg, 2, 2] += l2 * np.sin(qs[:, 1])
        out[:, leg, 3] = [geometry.forward(leg, list(row)) for row in qs]
    return out


def _forward_fill(x: Array) -> Array:
    """Each NaN replaced by the last value before it in its column (NaN before the first)."""
    out = x.copy()
    for k in range(1, len(out)):
        gap = np.isnan(out[k])
        out[k, gap] = out[k - 1, gap]
    return out


# ---------------------------------------------------------------------- sources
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
        command = command_arrays(commands, "direction")
    phases = [c.get("cpg_phase") for c in cycles]
    tasks = [c.get("task") for c in cycles]
    signs = np.asarray(start.get("signs", np.ones(18)), dtype=float)
    offsets = np.asarray(start.get("offsets_rad", np.zeros(18)), dtype=float)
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
        from hexapod_env.log_replay import foot_contacts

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
            command=command_arrays(cmds, "heading"),
            task=np.array([nan3 if i is None else i["command"] for i in infos], dtype=float),
            velocity=np.array([nan3 if i is None else i["velocity"] for i in infos], dtype=float),
            body=np.array([r["qpos"] for r in rows]).reshape(n, 7),
            contacts=np.array([r["contacts"] for r in rows]).reshape(n, 6),
            rewards=rewards,
        )


# ---------------------------------------------------------------------- writing
def open_recording(
    name: str,
    save: Path | None = None,
    spawn: bool = False,
    web: bool = False,
    blueprint: Any = None,
) -> Any:
    """A recording stream named ``name`` with one sink: a file, the native viewer or the web
    viewer (a gRPC server the served web viewer connects to); ``blueprint`` its layout."""
    rr = _rerun()
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.send_recording_name(name)
    if save is not None:
        rec.save(save, default_blueprint=blueprint)
    elif spawn:
        rec.spawn(default_blueprint=blueprint)
    elif web:
        uri = rec.serve_grpc(default_blueprint=blueprint)
        rr.serve_web_viewer(connect_to=uri)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def default_blueprint(roots: list[str], episode: bool = False) -> Any:
    """The layout a recording opens with: the 3D pose and the events on the left, plots of
    one servo, the CPG, the gait and (a robot log) the loads or (an episode) the velocity,
    the rewards and the contacts on the right."""
    rrb = _rerun().blueprint

    def plot(name: str, *paths: str) -> Any:
        return rrb.TimeSeriesView(
            name=name, origin="/", contents=[f"+ /{r}/{p}" for r in roots for p in paths]
        )

    first = roots[0]
    if episode:  # the camera follows the walking robot
        eye = rrb.EyeControls3D(
            position=(0.5, -0.9, 0.6),
            look_target=(0.0, 0.0, 0.05),
            tracking_entity=f"/{first}/body",
        )
    else:
        eye = rrb.EyeControls3D(position=(0.75, -0.6, 0.5), look_target=(0.15, 0.2, 0.0))
    plots = [
        plot("LF femur: goal and present [ticks]", "joint/LF_femur/**"),
        rrb.TimeSeriesView(
            name="CPG phase [rad]", origin="/", contents=[f"+ /{first}/cpg/phase/**"]
        ),
        plot("gait (0 wave, 1 tetrapod, 2 rice, 3 tripod)", "gait"),
    ]
    if episode:
        plots += [
            plot("v_x: command and measured [m/s]", "velocity/vx/**"),
            plot("reward terms", "reward/**"),
            plot("foot contacts", "contact/**"),
        ]
    else:
        plots += [plot("load [fraction of stall]", "load/**")]
    texts = [f"+ /{r}/{p}" for r in roots for p in ("events", "gait/switch", "clamped")]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="pose", origin="/", eye_controls=eye),
                rrb.TextLogView(name="events", origin="/", contents=texts),
                row_shares=[3, 1],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        # Opens at the end of the recording (scrub the time line back from there).
        rrb.TimePanel(timeline=TIMELINE, play_state="following", state="collapsed"),
        collapse_panels=True,
    )


def _time(rr: Any, t: Array) -> list[Any]:
    return [rr.TimeColumn(TIMELINE, duration=t)]


def _scalars(rec: Any, path: str, t: Array, values: Array) -> None:
    """One time series, its NaN rows left out."""
    rr = _rerun()
    ok = np.isfinite(values)
    if ok.any():
        rec.send_columns(
            path, indexes=_time(rr, t[ok]), columns=rr.Scalars.columns(scalars=values[ok])
        )


def _text(rec: Any, path: str, rows: list[tuple[float, str, str]]) -> None:
    """A text log: (t, level, text) per row."""
    rr = _rerun()
    if rows:
        rec.send_columns(
            path,
            indexes=_time(rr, np.array([r[0] for r in rows])),
            columns=rr.TextLog.columns(text=[r[2] for r in rows], level=[r[1] for r in rows]),
        )


def _strips(
    rec: Any, path: str, t: Array, points: Array, color: tuple[int, ...], radius: float
) -> None:
    """Per row the six legs (n, 6, 4, 3) as line strips."""
    rr = _rerun()
    n = len(t)
    rec.log(path, rr.LineStrips3D.from_fields(colors=[color], radii=[radius]), static=True)
    cols = rr.LineStrips3D.columns(strips=list(points.reshape(n * 6, 4, 3)))
    rec.send_columns(path, indexes=_time(rr, t), columns=cols.partition([6] * n))


def write_run(rec: Any, root: str, run: Run, geometry: RobotGeometry, stand_y: float = 0.0) -> None:
    """Every path of ``run`` under ``root`` (the module's table); a run without a body pose
    stands at (0, ``stand_y``) [m]."""
    rr = _rerun()
    t = run.t
    n = len(t)
    if n == 0:
        _text(rec, f"{root}/events", _event_rows(run))
        return
    # 3D: the body, the legs from the present positions, the goal pose, the feet.
    color = LEG_COLORS.get(root, LEG_COLOR)
    if run.body is None:
        rec.log(
            f"{root}/body",
            rr.Transform3D(translation=[0.0, stand_y, geometry.body_height]),
            static=True,
        )
    else:
        xyzw = run.body[:, [4, 5, 6, 3]]
        rec.send_columns(
            f"{root}/body",
            indexes=_time(rr, t),
            columns=rr.Transform3D.columns(translation=run.body[:, :3], quaternion=xyzw),
        )
        rec.log(
            f"{root}/trajectory",
            rr.LineStrips3D([run.body[:, :3]], colors=[color], radii=[0.002]),
            static=True,
        )
    q = _forward_fill(ticks_to_angles(run.present, run.signs, run.offsets))
    known = np.isfinite(q).all(axis=1)
    if known.any():
        legs = leg_points(geometry, q[known])
        _strips(rec, f"{root}/body/legs", t[known], legs, color, 0.004)
        feet = legs[:, :, 3].reshape(-1, 3)
        if run.contacts is None:
            colors = np.tile(color, (len(feet), 1))
        else:
            c = run.contacts[known].reshape(-1)
            colors = np.where(c[:, None], CONTACT_COLOR, AIR_COLOR)
        cols = rr.Points3D.columns(positions=feet, colors=colors, radii=np.full(len(feet), 0.008))
        rec.send_columns(
            f"{root}/body/feet",
            indexes=_time(rr, t[known]),
            columns=cols.partition([6] * int(known.sum())),
        )
    if run.goal is not None:
        goal_q = ticks_to_angles(run.goal, run.signs, run.offsets)
        _strips(rec, f"{root}/body/goal", t, leg_points(geometry, goal_q), GOAL_COLOR, 0.002)
    # Per servo: goal against present position, load, voltage, temperature.
    for k, name in enumerate(JOINT_NAMES):
        _scalars(rec, f"{root}/joint/{name}/present", t, run.present[:, k])
        if run.goal is not None:
            _scalars(rec, f"{root}/joint/{name}/goal", t, run.goal[:, k])
        for label, x in (
            ("load", run.load),
            ("voltage", run.voltage),
            ("temperature", run.temperature),
        ):
            if x is not None:
                _scalars(rec, f"{root}/{label}/{name}", t, x[:, k])
    # The CPG and the command.
    if run.cpg_phase is not None:
        for leg, name in enumerate(LEGS):
            _scalars(rec, f"{root}/cpg/phase/{name}", t, np.mod(run.cpg_phase[:, leg], 2 * math.pi))
    if run.gait is not None:
        names = gait_names()
        index = np.array([names.index(g) if g in names else np.nan for g in run.gait])
        _scalars(rec, f"{root}/gait", t, index)
        switches = [
            (float(t[k]), "INFO", f"gait {run.gait[k - 1] if k else '-'} -> {run.gait[k]}")
            for k in range(n)
            if k == 0 or run.gait[k] != run.gait[k - 1]
        ]
        _text(rec, f"{root}/gait/switch", switches)
    if run.command is not None:
        for key in ("step_size", "step_height"):
            for leg, name in enumerate(LEGS):
                _scalars(rec, f"{root}/command/{key}/{name}", t, run.command[key][:, leg])
        for key in ("direction", "turn", "frequency"):
            _scalars(rec, f"{root}/command/{key}", t, run.command[key])
    for label, v in (("command", run.task), ("measured", run.velocity)):
        if v is not None:
            for i, axis in enumerate(("vx", "vy", "yaw")):
                _scalars(rec, f"{root}/velocity/{axis}/{label}", t, v[:, i])
    # Clamps, missed reads, contacts, rewards, events.
    if run.clamped is not None:
        _scalars(rec, f"{root}/clamped", t, np.array([len(c) for c in run.clamped], dtype=float))
        changes = [
            (float(t[k]), "WARN" if c else "INFO", _clamp_text(c))
            for k, c in enumerate(run.clamped)
            if (k == 0 and c) or (k > 0 and c != run.clamped[k - 1])
        ]
        _text(rec, f"{root}/clamped", changes)
    if run.missed is not None:
        _scalars(rec, f"{root}/missed", t, run.missed)
    if run.contacts is not None:
        for leg, name in enumerate(LEGS):
            _scalars(rec, f"{root}/contact/{name}", t, run.contacts[:, leg].astype(float))
    if run.rewards is not None:
        for term, x in run.rewards.items():
            _scalars(rec, f"{root}/reward/{term}", t, x)
    _text(rec, f"{root}/events", _event_rows(run))


def _clamp_text(joints: list[int]) -> str:
    if not joints:
        return "no joint clamped"
    return "clamped: " + ", ".join(JOINT_NAMES[j] if 0 <= j < 18 else str(j) for j in joints)


def _event_rows(run: Run) -> list[tuple[float, str, str]]:
    return [(t, EVENT_LEVELS.get(w, "INFO"), f"{w}: {d}") for t, w, d in run.events]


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
        description=__doc__,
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


if __name__ == "__main__":
    sys.exit(main())
