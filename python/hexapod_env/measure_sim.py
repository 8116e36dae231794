"""The paper's claims measured in MuJoCo (``HexapodCPG-v0``'s physics, driven open-loop).

``python -m hexapod_env.measure_sim --out DIR`` writes ``sim.json`` (every number, with the
commit it ran at) and the figures ``sim_slip.png``, ``sim_omni.png``, ``sim_fig7.png``,
``sim_fig9.png`` and ``sim_per_leg.png`` to DIR. ``python -m hexapod_env.paper`` turns
``sim.json`` into claims.md.

Every run is one ``HexapodCPGEnv`` on flat ground (no randomisation, no scenario) fed a
fixed CPG command through the env's action table, so the numbers are those of the env a
policy trains in. After each policy step every recorded physics state (one physics step apart) is
replayed with ``mj_forward`` and measured:

- **contact**: a foot's touch sensor reads more than ``CONTACT_N``;
- **slip**: the horizontal speed of the foot's material point at the ground (the sphere's
  lowest point, ``v + ω × (−r ẑ)``), integrated while the foot is in contact: sliding, not
  rolling;
- **stability margin**: the distance of the centre of mass's ground projection inside the
  support polygon of the feet in contact (negative outside it, or with fewer than three
  feet down): the static stability margin;
- **velocity** in the body's yaw frame, **roll**, **pitch** and **height** of the body.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

from hexapod_env.core import BatchEngine, Controller, gait_names  # noqa: E402
from hexapod_env.envs.batch import LEGS, STATE_SPEC  # noqa: E402
from hexapod_env.envs.cpg_env import HexapodCPGEnv  # noqa: E402

Array = npt.NDArray[np.float64]
GAITS = gait_names()
#: A foot is in contact when its touch sensor reads more than this [N].
CONTACT_N = 1.0
#: The walking command of every run unless stated: 50 mm steps, 30 mm high, 1 Hz.
STEP_M, HEIGHT_M, FREQ_HZ = 0.05, 0.03, 1.0
#: Settling time before anything is measured [s].
SETTLE_S = 3.0
#: MuJoCo's step, at which every state is recorded [s]: the pipeline spec's default.
PHYSICS_DT_S = float(BatchEngine.defaults()["physics_dt_s"])


def commit_id(exclude: Path | None = None) -> str:
    """The checkout's commit id, with ``+dirty`` when tracked files differ from it; files
    under ``exclude`` (the output folder, which a run rewrites) do not count."""
    where = Path(__file__).resolve().parents[2]  # the checkout: python/hexapod_env/..
    spec = ["--", "."]
    if exclude is not None:
        try:
            spec.append(f":(exclude){exclude.resolve().relative_to(where)}")
        except ValueError:
            pass  # outside the checkout: nothing of it is tracked
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", *spec],
            cwd=where,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


@dataclass
class Command:
    """A CPG command, as the env's per-leg action table expresses it."""

    gait: str = "tripod"
    step_size: Sequence[float] | float = STEP_M
    step_height: Sequence[float] | float = HEIGHT_M
    direction: float = 0.0
    turn: float = 0.0
    frequency: float = FREQ_HZ


def action(env: HexapodCPGEnv, c: Command) -> Array:
    """The action of the env's table that decodes to ``c`` (the core's encoder); a command
    outside the env's action ranges is refused, where the encoder would clamp it."""
    size = np.broadcast_to(np.asarray(c.step_size, dtype=np.float64), (6,))
    height = np.broadcast_to(np.asarray(c.step_height, dtype=np.float64), (6,))
    for name, values, (lo, hi) in (
        ("step_size", size, env.step_size_range_m),
        ("step_height", height, env.step_height_range_m),
        ("frequency", np.array([c.frequency]), env.frequency_range_hz),
        ("turn", np.array([c.turn]), (-1.0, 1.0)),
    ):
        if not np.all((values >= lo) & (values <= hi)):
            raise ValueError(
                f"command {c} is outside the env's action ranges: {name} in [{lo}, {hi}]"
            )
    return env.batch.engine.encode_action(
        gait=c.gait,
        step_size=size.tolist(),
        step_height=height.tolist(),
        direction=c.direction,
        turn=c.turn,
        frequency=c.frequency,
    )


def make_env(stance_profile: str = "linear") -> HexapodCPGEnv:
    """The env with eq. (23)'s stance profile ``cubic`` (as printed) or ``linear``."""
    spec = f'trajectory.stance_profile = "{stance_profile}"'
    return HexapodCPGEnv(
        spec=spec,
        action_mode="per_leg",
        max_episode_s=1.0e6,
        command_resample_s=1.0e6,
    )


@dataclass
class Trace:
    """Per physics step (``PHYSICS_DT_S``) of a run."""

    t: list[float] = field(default_factory=list)
    contact: list[Array] = field(default_factory=list)
    slip_speed: list[Array] = field(default_factory=list)
    foot_world: list[Array] = field(default_factory=list)
    foot_body: list[Array] = field(default_factory=list)
    margin: list[float] = field(default_factory=list)
    velocity: list[Array] = field(default_factory=list)
    roll: list[float] = field(default_factory=list)
    pitch: list[float] = field(default_factory=list)
    yaw: list[float] = field(default_factory=list)
    height: list[float] = field(default_factory=list)
    fell: bool = False

    def arrays(self) -> dict[str, Array]:
        return {k: np.asarray(v) for k, v in self.__dict__.items() if isinstance(v, list)}


def _segment_distance(c: Array, a: Array, b: Array) -> float:
    ab = b - a
    u = 0.0 if not ab.any() else float(np.clip(np.dot(c - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    return float(np.linalg.norm(c - (a + u * ab)))


def support_margin(points: Array, com: Array) -> float:
    """Signed distance [m] of ``com`` (xy) inside the convex hull of ``points`` (k, 2):
    positive inside, negative outside; with fewer than three feet (or collinear ones) the
    negated distance to the point or segment they span; −inf with none."""
    if len(points) == 0:
        return -math.inf
    pts = sorted({(float(p[0]), float(p[1])) for p in points})
    c = np.asarray(com[:2], dtype=np.float64)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    hull: list[tuple[float, float]] = []
    if len(pts) >= 3:
        for seq in (pts, pts[::-1]):
            part: list[tuple[float, float]] = []
            for p in seq:
                while len(part) >= 2 and cross(part[-2], part[-1], p) <= 0:
                    part.pop()
                part.append(p)
            hull.extend(part[:-1])
    if len(hull) < 3:
        return -_segment_distance(c, np.array(pts[0]), np.array(pts[-1]))
    cc = (float(c[0]), float(c[1]))
    n = len(hull)
    signed = min(
        cross(hull[k], hull[(k + 1) % n], cc) / math.dist(hull[k], hull[(k + 1) % n])
        for k in range(n)
    )
    if signed >= 0:
        return signed
    return -min(
        _segment_distance(c, np.array(hull[k]), np.array(hull[(k + 1) % n])) for k in range(n)
    )


class Probe:
    """Measures every recorded physics state of one env."""

    def __init__(self, env: HexapodCPGEnv) -> None:
        self.env = env
        m = env.model
        self.m = m
        self.d = mujoco.MjData(m)
        self.feet = [m.geom(f"{leg}_foot").id for leg in LEGS]
        self.sites = [m.site(f"{leg}_foot_site").id for leg in LEGS]
        self.radius = np.array([m.geom_size[g, 0] for g in self.feet])
        adr = [m.sensor_adr[m.sensor(f"{leg}_foot_touch").id] for leg in LEGS]
        self.touch = np.array(adr)
        self.base = m.body("base").id
        self.dt = float(m.opt.timestep)
        self._vel = np.zeros(6)

    def record(self, trace: Trace, states: Array) -> None:
        m, d = self.m, self.d
        for s in states:
            mujoco.mj_setState(m, d, s, STATE_SPEC)
            mujoco.mj_forward(m, d)
            contact = d.sensordata[self.touch] > CONTACT_N
            slip = np.zeros(6)
            for k, g in enumerate(self.feet):
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_GEOM, g, self._vel, 0)
                w, v = self._vel[:3], self._vel[3:]
                vc = v + np.cross(w, np.array([0.0, 0.0, -self.radius[k]]))
                slip[k] = math.hypot(vc[0], vc[1])
            q = d.qpos[3:7]
            w0, x, y, z = q
            roll = math.atan2(2 * (w0 * x + y * z), 1 - 2 * (x * x + y * y))
            pitch = math.asin(max(-1.0, min(1.0, 2 * (w0 * y - z * x))))
            yaw = math.atan2(2 * (w0 * z + x * y), 1 - 2 * (y * y + z * z))
            cy, sy = math.cos(yaw), math.sin(yaw)
            vx, vy = d.qvel[0], d.qvel[1]
            feet = d.site_xpos[self.sites].copy()
            rot = d.xmat[self.base].reshape(3, 3)
            body = (feet - d.xpos[self.base]) @ rot
            com = d.subtree_com[self.base]
            trace.t.append(float(d.time))
            trace.contact.append(contact)
            trace.slip_speed.append(slip)
            trace.foot_world.append(feet)
            trace.foot_body.append(body)
            trace.margin.append(support_margin(feet[contact, :2], com[:2]))
            trace.velocity.append(np.array([cy * vx + sy * vy, -sy * vx + cy * vy, d.qvel[5]]))
            trace.roll.append(roll)
            trace.pitch.append(pitch)
            trace.yaw.append(yaw)
            trace.height.append(float(d.qpos[2]))


def run(
    schedule: Callable[[float], Command],
    seconds: float,
    stance_profile: str = "linear",
    seed: int = 0,
) -> Trace:
    """Walks ``seconds`` of simulated time with the command ``schedule(t)`` (t at the start
    of each 0.1 s policy step) and measures every physics state."""
    env = make_env(stance_profile)
    env.reset(seed=seed)
    probe = Probe(env)
    trace = Trace()
    steps = round(seconds / env.policy_dt_s)
    for k in range(steps):
        _, _, terminated, _, _ = env.step(action(env, schedule(k * env.policy_dt_s)))
        probe.record(trace, env.batch.states[0])
        if terminated:
            trace.fell = True
            break
    env.close()
    return trace


def _window(a: dict[str, Array], t0: float, t1: float) -> Array:
    return (a["t"] >= t0) & (a["t"] < t1)


def stance_slip(
    a: dict[str, Array], t0: float, t1: float, dt: float, hz: float
) -> dict[str, float]:
    """Slip between ``t0`` and ``t1``: the mean slip speed of the feet in contact [mm/s] and
    the slip of one foot per cycle [mm] (all feet's slip / (6 × cycles))."""
    w = _window(a, t0, t1)
    contact, speed = a["contact"][w], a["slip_speed"][w]
    total = float((speed * contact).sum() * dt)
    cycles = (t1 - t0) * hz
    return {
        "slip_speed_mm_s": 1e3 * float(speed[contact].mean()),
        "slip_per_cycle_mm": 1e3 * total / (6 * cycles),
        "speed_m_s": float(a["velocity"][w, 0].mean()),
    }


def slip_study() -> dict[str, Any]:
    """Foot slip on the ground with the printed cubic and the linear stance, per gait."""
    out: dict[str, Any] = {}
    seconds = SETTLE_S + 6.0
    for profile in ("cubic", "linear"):
        for gait in GAITS:
            tr = run(lambda t, g=gait: Command(gait=g), seconds, profile)
            a = tr.arrays()
            r = stance_slip(a, SETTLE_S, seconds, PHYSICS_DT_S, FREQ_HZ)
            r["fell"] = tr.fell
            out[f"{profile}/{gait}"] = r
    return out


def _steady(a: dict[str, Array], t0: float, t1: float) -> dict[str, float]:
    w = _window(a, t0, t1)
    v = a["velocity"][w]
    mean = v[:, :2].mean(axis=0)
    return {
        "speed_m_s": float(np.hypot(*mean)),
        "direction_deg": math.degrees(math.atan2(mean[1], mean[0])),
        "yaw_rate_rad_s": float(v[:, 2].mean()),
        "roll_max_deg": math.degrees(float(np.abs(a["roll"][w]).max())),
        "pitch_max_deg": math.degrees(float(np.abs(a["pitch"][w]).max())),
        "height_min_m": float(a["height"][w].min()),
        "height_max_m": float(a["height"][w].max()),
        "margin_p5_m": float(np.percentile(a["margin"][w], 5)),
        "margin_median_m": float(np.median(a["margin"][w])),
        "unstable_share": float((a["margin"][w] < 0).mean()),
    }


def omni_study(step_deg: int = 30) -> dict[str, Any]:
    """Walking in every direction δ = 0 … 330° per gait: speed reached, direction error."""
    out: dict[str, Any] = {}
    seconds = SETTLE_S + 4.0
    for gait in GAITS:
        for deg in range(0, 360, step_deg):
            delta = math.radians(deg)
            tr = run(lambda t, g=gait, d=delta: Command(gait=g, direction=d), seconds)
            s = _steady(tr.arrays(), SETTLE_S, seconds)
            err = math.remainder(math.radians(s["direction_deg"]) - delta, 2 * math.pi)
            out[f"{gait}/{deg}"] = {
                "speed_m_s": s["speed_m_s"],
                "direction_error_deg": math.degrees(err),
                "yaw_rate_rad_s": s["yaw_rate_rad_s"],
                "fell": tr.fell,
            }
    return out


#: Fig. 7's transitions while walking, and when each switch happens [s].
FIG7 = (("tetrapod", "tripod"), ("tripod", "rice"))
SWITCH_S = 6.0
#: Window lengths: steady walking before and after, and the transition itself [s].
STEADY_S, TRANSITION_S = 3.0, 2.0


def transition_study() -> dict[str, Any]:
    """Fig. 7 in simulation: body height, roll, pitch, speed and the stability margin through
    each transition, against steady walking in the old and the new gait."""
    out: dict[str, Any] = {}
    end = SWITCH_S + TRANSITION_S + STEADY_S
    for a_gait, b_gait in FIG7:
        tr = run(
            lambda t, a=a_gait, b=b_gait: Command(gait=a if t < SWITCH_S - 1e-9 else b),
            end,
        )
        arr = tr.arrays()
        out[f"{a_gait}->{b_gait}"] = {
            "before": _steady(arr, SWITCH_S - STEADY_S, SWITCH_S),
            "during": _steady(arr, SWITCH_S, SWITCH_S + TRANSITION_S),
            "after": _steady(arr, SWITCH_S + TRANSITION_S, end),
            "fell": tr.fell,
            "trace": {k: arr[k][::10].tolist() for k in ("t", "height", "roll", "pitch", "margin")}
            | {"speed": arr["velocity"][::10, 0].tolist()},
        }
    return out


def frequency_change_study() -> dict[str, Any]:
    """Fig. 9's claim: a frequency change during a transition. Rice → tripod at 1 Hz; half
    a period after the switch the frequency goes to 1.5 Hz (or stays)."""
    out: dict[str, Any] = {}
    end = SWITCH_S + TRANSITION_S + STEADY_S
    change_at = SWITCH_S + 0.5
    for label, f_after in (("constant 1 Hz", 1.0), ("1 -> 1.5 Hz mid-transition", 1.5)):
        tr = run(
            lambda t, fa=f_after: Command(
                gait="rice" if t < SWITCH_S - 1e-9 else "tripod",
                frequency=FREQ_HZ if t < change_at - 1e-9 else fa,
            ),
            end,
        )
        arr = tr.arrays()
        out[label] = {
            "during": _steady(arr, SWITCH_S, SWITCH_S + TRANSITION_S),
            "after": _steady(arr, SWITCH_S + TRANSITION_S, end),
            "fell": tr.fell,
            "trace": {k: arr[k][::10].tolist() for k in ("t", "margin", "roll", "pitch")},
        }
    return out


#: The per-leg command: six different step sizes and heights (LF … RF).
PER_LEG_SIZE = (0.02, 0.03, 0.04, 0.05, 0.06, 0.07)
PER_LEG_HEIGHT = (0.04, 0.035, 0.03, 0.025, 0.02, 0.015)


def per_leg_study() -> dict[str, Any]:
    """Each leg its own step size and height (tripod, 1 Hz): each foot's stride (its travel
    along x in the body frame) and lift (its highest point above its stance height)."""
    seconds = SETTLE_S + 6.0
    tr = run(
        lambda t: Command(gait="tripod", step_size=PER_LEG_SIZE, step_height=PER_LEG_HEIGHT),
        seconds,
    )
    a = tr.arrays()
    w = _window(a, SETTLE_S, seconds)
    body, world, contact = a["foot_body"][w], a["foot_world"][w], a["contact"][w]
    # The controller's own foot targets for the same command, without physics.
    ctl = Controller()
    ctl.set_command(gait="tripod", step_size=list(PER_LEG_SIZE), step_height=list(PER_LEG_HEIGHT))
    targets = []
    for k in range(round(seconds / PHYSICS_DT_S)):
        o = ctl.step(PHYSICS_DT_S)
        if k * PHYSICS_DT_S >= SETTLE_S:
            targets.append(o["foot_positions"])
    tgt = np.array(targets)
    legs = []
    for leg in range(6):
        x = body[:, leg, 0]
        z = world[:, leg, 2]
        ground = float(np.median(z[contact[:, leg]])) if contact[:, leg].any() else math.nan
        legs.append(
            {
                "leg": LEGS[leg],
                "step_size_m": PER_LEG_SIZE[leg],
                "step_height_m": PER_LEG_HEIGHT[leg],
                "stride_m": float(np.percentile(x, 99) - np.percentile(x, 1)),
                "lift_m": float(z.max() - ground),
                "target_stride_m": float(tgt[:, leg, 0].max() - tgt[:, leg, 0].min()),
                "target_lift_m": float(tgt[:, leg, 2].max() - tgt[:, leg, 2].min()),
            }
        )
    return {"legs": legs, "fell": tr.fell}


def _fig_slip(res: dict[str, Any], out: Path) -> None:
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(GAITS))
    for k, profile in enumerate(("cubic", "linear")):
        a1.bar(
            x + 0.2 * (2 * k - 1),
            [res[f"{profile}/{g}"]["slip_speed_mm_s"] for g in GAITS],
            0.4,
            label=f"{profile} stance",
        )
        a2.bar(
            x + 0.2 * (2 * k - 1),
            [res[f"{profile}/{g}"]["slip_per_cycle_mm"] for g in GAITS],
            0.4,
            label=f"{profile} stance",
        )
    for ax, lab in (
        (a1, "slip speed of feet in contact [mm/s]"),
        (a2, "slip per foot per cycle [mm]"),
    ):
        ax.set_xticks(x, GAITS)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, axis="y")
    a1.legend()
    fig.suptitle(
        "Foot slip in MuJoCo: eq. (23)'s printed cubic stance against linear (50 mm, 1 Hz)"
    )
    fig.tight_layout()
    fig.savefig(out / "sim_slip.png", dpi=110)
    plt.close(fig)


def _fig_omni(res: dict[str, Any], out: Path) -> None:
    fig = plt.figure(figsize=(11, 4.5))
    a1 = fig.add_subplot(1, 2, 1, projection="polar")
    a2 = fig.add_subplot(1, 2, 2)
    degs = sorted({int(k.split("/")[1]) for k in res})
    for g in GAITS:
        sp = [res[f"{g}/{d}"]["speed_m_s"] for d in degs]
        er = [res[f"{g}/{d}"]["direction_error_deg"] for d in degs]
        a1.plot(np.radians(degs + [degs[0]]), sp + [sp[0]], marker="o", ms=3, label=g)
        a2.plot(degs, er, marker="o", ms=3, label=g)
    a1.set_title("speed reached [m/s] against δ", fontsize=10)
    a2.set_xlabel("commanded direction δ [°]")
    a2.set_ylabel("direction error [°]")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    fig.suptitle("Omnidirectional walking in MuJoCo (50 mm, 30 mm, 1 Hz)")
    fig.tight_layout()
    fig.savefig(out / "sim_omni.png", dpi=110)
    plt.close(fig)


def _fig_fig7(res: dict[str, Any], out: Path) -> None:
    fig, axes = plt.subplots(5, 2, figsize=(11, 9), sharex=True)
    for col, (name, r) in enumerate(res.items()):
        tr = r["trace"]
        t = np.array(tr["t"])
        rows = (
            ("height", 1e3, "height [mm]"),
            ("roll", 180 / math.pi, "roll [°]"),
            ("pitch", 180 / math.pi, "pitch [°]"),
            ("speed", 1.0, "v_x [m/s]"),
            ("margin", 1e3, "stability margin [mm]"),
        )
        for ax, (k, scale, label) in zip(axes[:, col], rows, strict=True):
            y = np.clip(np.array(tr[k]), -0.2, None) * scale
            ax.plot(t, y, lw=0.8)
            ax.axvline(SWITCH_S, color="k", ls="--", lw=0.8)
            ax.axvspan(SWITCH_S, SWITCH_S + TRANSITION_S, color="orange", alpha=0.15)
            ax.set_ylabel(label, fontsize=8)
            ax.grid(alpha=0.3)
        axes[0, col].set_title(name.replace("->", " → "))
        axes[-1, col].set_xlabel("t [s]")
    fig.suptitle("Fig. 7 in MuJoCo: transitions while walking (switch at the dashed line)")
    fig.tight_layout()
    fig.savefig(out / "sim_fig7.png", dpi=110)
    plt.close(fig)


def _fig_fig9(res: dict[str, Any], out: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for name, r in res.items():
        tr = r["trace"]
        t = np.array(tr["t"])
        axes[0].plot(t, np.clip(np.array(tr["margin"]), -0.2, None) * 1e3, lw=0.8, label=name)
        axes[1].plot(t, np.degrees(np.array(tr["roll"])), lw=0.8, label=name)
    for ax in axes:
        ax.axvline(SWITCH_S, color="k", ls="--", lw=0.8)
        ax.axvline(SWITCH_S + 0.5, color="grey", ls=":", lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("stability margin [mm]")
    axes[1].set_ylabel("roll [°]")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("Rice → tripod at 6 s; the frequency changes at 6.5 s (dotted) or not")
    fig.tight_layout()
    fig.savefig(out / "sim_fig9.png", dpi=110)
    plt.close(fig)


def _fig_per_leg(res: dict[str, Any], out: Path) -> None:
    legs = res["legs"]
    x = np.arange(6)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    a1.bar(x - 0.2, [1e3 * r["step_size_m"] for r in legs], 0.4, label="commanded step size")
    a1.bar(x + 0.2, [1e3 * r["stride_m"] for r in legs], 0.4, label="measured stride")
    a2.bar(x - 0.27, [1e3 * r["step_height_m"] for r in legs], 0.27, label="commanded height")
    a2.bar(x, [1e3 * r["target_lift_m"] for r in legs], 0.27, label="controller's foot target")
    a2.bar(x + 0.27, [1e3 * r["lift_m"] for r in legs], 0.27, label="measured lift")
    for ax, lab in ((a1, "[mm]"), (a2, "[mm]")):
        ax.set_xticks(x, [r["leg"] for r in legs])
        ax.set_ylabel(lab)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Each leg its own step size and height, tripod at 1 Hz, in MuJoCo")
    fig.tight_layout()
    fig.savefig(out / "sim_per_leg.png", dpi=110)
    plt.close(fig)


def measure_all(out: Path) -> dict[str, Any]:
    """Every study, its figure, and ``sim.json``."""
    out.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"commit": commit_id(exclude=out)}
    res["slip"] = slip_study()
    _fig_slip(res["slip"], out)
    res["omni"] = omni_study()
    _fig_omni(res["omni"], out)
    res["fig7"] = transition_study()
    _fig_fig7(res["fig7"], out)
    res["fig9"] = frequency_change_study()
    _fig_fig9(res["fig9"], out)
    res["per_leg"] = per_leg_study()
    _fig_per_leg(res["per_leg"], out)
    slim = json.loads(json.dumps(res))
    for group in ("fig7", "fig9"):
        for r in slim[group].values():
            r.pop("trace", None)
    (out / "sim.json").write_text(json.dumps(slim, indent=1, sort_keys=True) + "\n")
    return res


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hexapod_env.measure_sim", description=__doc__)
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args(argv)
    measure_all(args.out)
    print(f"wrote {args.out}/sim.json and sim_*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
