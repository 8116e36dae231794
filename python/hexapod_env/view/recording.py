"""Writing a ``Run`` into a Rerun recording: the stream, its layout and every entity path of
the table in ``hexapod_env.view``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.ax12 import ticks_to_angles
from hexapod_env.core import RobotGeometry, gait_names
from hexapod_env.envs.batch import LEGS
from hexapod_env.view.run import JOINT_NAMES, Run

Array = npt.NDArray[np.float64]
#: The time axis of every recording [s].
TIMELINE = "t"
#: The Rerun application of the recordings.
APPLICATION_ID = "hexapod"
#: Text-log levels of the events (others are INFO).
EVENT_LEVELS = {
    "fault": "ERROR",
    "recovery failed": "ERROR",
    "watchdog": "WARN",
    "rejected": "WARN",
    "clamp": "WARN",
}
#: The legs of the robot and of the simulation, and the goal pose's ghost.
LEG_COLORS = {"robot": (40, 120, 220, 255), "sim": (170, 90, 220, 255)}
LEG_COLOR, GOAL_COLOR = LEG_COLORS["robot"], (255, 160, 40, 110)
CONTACT_COLOR, AIR_COLOR = (40, 200, 80, 255), (150, 150, 150, 255)


def _rerun() -> Any:
    try:
        import rerun
    except ImportError:
        raise ImportError(
            "hexapod_env.view needs the viz extra: pip install '.[viz]' (rerun-sdk)"
        ) from None
    return rerun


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
        index = np.array(
            [
                names.index(g) if g in names else len(names) if g.startswith("four_leg") else np.nan
                for g in run.gait
            ]
        )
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
        for key in ("direction", "turn", "frequency", "body_height"):
            _scalars(rec, f"{root}/command/{key}", t, run.command[key])
        for i, axis in enumerate(("x", "y")):
            _scalars(rec, f"{root}/command/body_shift/{axis}", t, run.command["body_shift"][:, i])
        for key in ("foot_radial", "foot_tangential"):
            for leg, name in enumerate(LEGS):
                _scalars(rec, f"{root}/command/{key}/{name}", t, run.command[key][:, leg])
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
