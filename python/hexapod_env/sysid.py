"""Fit the simulation's servo to a robot's servos from a ``hexapod sysid`` log.

``hexapod sysid --log LOG`` excites the servos one leg at a time with the body on a stand
(``rust/hexapod-robot/src/runtime/sysid.rs``); its log has the 18 goals of every cycle and
the present positions of the excited leg's servos with the time of each read. This module
replays the goals through the simulated servos (the core's set-point motion, then the
opt-in set-point filter and MuJoCo's position actuators, ``hexapod_env.envs.servo_model``)
with the robot's body held in the air, and fits the servo parameters with scipy's
least squares so that the simulated present positions match the logged ones::

    python -m hexapod_env.sysid LOG --out servo_params.toml
    # then: gym.make("HexapodCPG-v0", servo_params="servo_params.toml")

A log that is not a ``hexapod sysid`` log, one with less than ``MIN_EXCITATION_S`` of
excitation, or one in which an excited leg's joint did not move is refused with the reason.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
from mujoco import rollout
from scipy.optimize import least_squares

from hexapod_env.ax12 import CENTER_TICK, MAX_TICK, RAD_PER_TICK
from hexapod_env.core import JOINT_NAMES, LEG_NAMES, BatchEngine, SimServos
from hexapod_env.envs.servo_model import SetpointFilter, SimServoParams, apply_to_model
from hexapod_env.envs.terrain import model_path

Array = npt.NDArray[np.float64]

#: Function evaluations of the least-squares fit unless told another.
MAX_EVALUATIONS = 200
#: Least excitation a fit takes [s].
MIN_EXCITATION_S = 5.0
#: Least span of a joint's goals for it to count as excited [ticks].
MIN_SPAN_TICKS = 10
#: Least reads of an excited joint.
MIN_READS = 50
#: The parameters fitted (the force limit is the AX-12A's stall torque, kept).
FITTED = (
    "kp_nm_rad",
    "damping_nm_s_rad",
    "armature_kg_m2",
    "frictionloss_nm",
    "max_speed_rad_s",
    "delay_s",
    "backlash_rad",
)
#: The simulation state the rollout records (time first, then qpos).
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: Physics step of the fit [s]: the env's, the pipeline spec's default.
PHYSICS_DT = float(BatchEngine.defaults()["physics_dt_s"])
LEGS = LEG_NAMES
JOINTS = JOINT_NAMES


@dataclass
class SysidLog:
    """A ``hexapod sysid`` log: the cycles' send times ``t`` (n,), their goals in joint-frame
    ticks (n, 18) and moving speeds (n, 18), and every read: its cycle, joint, time and
    position in joint-frame ticks."""

    t: Array
    goals: npt.NDArray[np.uint16]
    speeds: npt.NDArray[np.uint16]
    read_cycle: npt.NDArray[np.int64]
    read_joint: npt.NDArray[np.int64]
    read_t: Array
    read_ticks: Array
    legs: list[int]


def _joint_ticks(ticks: Array, sign: Array, offset: Array) -> Array:
    """Servo ticks → the ticks of the joint angle as a servo with sign +1 and offset 0."""
    q = ((ticks - CENTER_TICK) * RAD_PER_TICK - offset) / sign
    return CENTER_TICK + q / RAD_PER_TICK


def read_sysid_log(path: str | Path) -> SysidLog:
    """Reads and checks a log (``ValueError`` with the reason)."""
    start: dict[str, Any] | None = None
    info: dict[str, Any] | None = None
    cycles = []
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e})") from None
    for n, line in enumerate(text.splitlines(), 1):
        try:
            x = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{n}: not a JSON line ({e})") from None
        kind = x.get("type") if isinstance(x, dict) else None
        if kind == "start":
            start = x
        elif kind == "sysid":
            info = x
        elif kind == "cycle" and x.get("phase") == "sysid":
            cycles.append(x)
    if start is None or info is None:
        raise ValueError(f"{path}: no 'start' and 'sysid' lines: not a log of hexapod sysid")
    ids = list(start["ids"])
    sign = np.asarray(info["signs"], dtype=float)
    offset = np.asarray(info["offsets_rad"], dtype=float)
    if len(ids) != 18 or sign.shape != (18,) or offset.shape != (18,):
        raise ValueError(f"{path}: the start and sysid lines must name 18 servos")
    if not cycles:
        raise ValueError(f"{path}: no sysid cycles: the excitation did not run")
    t = np.array([c["t"] for c in cycles], dtype=float)
    span = float(t[-1] - t[0])
    if span < MIN_EXCITATION_S:
        raise ValueError(
            f"{path}: too short: {span:.2f} s of excitation, at least {MIN_EXCITATION_S} s needed"
        )
    raw = np.array([c["goals"] for c in cycles], dtype=float)
    if raw.shape != (len(cycles), 18, 2):
        raise ValueError(f"{path}: every cycle must have 18 goals of [position, speed]")
    goals = np.rint(_joint_ticks(raw[:, :, 0], sign, offset)).clip(0, MAX_TICK).astype(np.uint16)
    speeds = raw[:, :, 1].astype(np.uint16)
    rc, rj, rt, rp = [], [], [], []
    for i, c in enumerate(cycles):
        for r in c["reads"]:
            if "position" in r and r.get("id") in ids and "t" in r:
                k = ids.index(r["id"])
                rc.append(i)
                rj.append(k)
                rt.append(float(r["t"]))
                rp.append(float(r["position"]))
    read_joint = np.array(rj, dtype=np.int64)
    ticks = np.array(rp, dtype=float)
    if ticks.size:
        ticks = _joint_ticks(ticks, sign[read_joint], offset[read_joint])
    legs = [int(x) for x in info["legs"]]
    for leg in legs:
        for j in range(3):
            k = 3 * leg + j
            g = goals[:, k].astype(float)
            span_ticks = float(g.max() - g.min())
            n_reads = int((read_joint == k).sum())
            name = f"{LEGS[leg]} {JOINTS[j]}"
            if span_ticks < MIN_SPAN_TICKS:
                raise ValueError(
                    f"{path}: joint {name} has no excitation: its goals span "
                    f"{span_ticks:.0f} ticks, at least {MIN_SPAN_TICKS} needed"
                )
            if n_reads < MIN_READS:
                raise ValueError(
                    f"{path}: joint {name} has {n_reads} position reads, "
                    f"at least {MIN_READS} needed"
                )
    return SysidLog(
        t=t,
        goals=goals,
        speeds=speeds,
        read_cycle=np.array(rc, dtype=np.int64),
        read_joint=read_joint,
        read_t=np.array(rt, dtype=float),
        read_ticks=ticks,
        legs=legs,
    )


def stand_model() -> mujoco.MjModel:
    """The robot with its body held in the air (no free joint, no floor contact)."""
    spec = mujoco.MjSpec.from_file(str(model_path()))
    base = spec.body("base")
    for j in list(base.joints):
        spec.delete(j)
    base.pos = [0.0, 0.0, 0.5]
    for k in list(spec.keys):
        spec.delete(k)
    m = spec.compile()
    m.opt.timestep = PHYSICS_DT
    return m


class StandSim:
    """The simulated servos on the stand, for one set of parameters at a time."""

    def __init__(self) -> None:
        self.model = stand_model()
        self.data = mujoco.MjData(self.model)
        self.rollout = rollout.Rollout(nthread=0)

    def run(self, log: SysidLog, params: SimServoParams) -> Array:
        """The simulated joint angles at every read of ``log`` [joint-frame ticks]."""
        m, d = self.model, self.data
        apply_to_model(params, m)
        mujoco.mj_resetData(m, d)
        q0 = (log.goals[0].astype(float) - CENTER_TICK) * RAD_PER_TICK
        d.qpos[:] = q0
        d.ctrl[:] = q0
        mujoco.mj_forward(m, d)
        servos = SimServos(q0.copy())
        filt = SetpointFilter(params, 1, m.nu, PHYSICS_DT)
        filt.reset(0, q0)
        n = len(log.t)
        dts = np.diff(log.t, append=log.t[-1] + np.median(np.diff(log.t)))
        steps = np.maximum(1, np.rint(dts / PHYSICS_DT).astype(int))
        total = int(steps.sum())
        control = np.empty((1, total, m.nu))
        times = np.empty(total + 1)
        times[0] = log.t[0]
        row = 0
        for i in range(n):
            goals = np.stack([log.goals[i], log.speeds[i]], axis=1).astype(np.uint16)
            k = int(steps[i])
            control[0, row : row + k] = servos.follow(goals, PHYSICS_DT, k)
            times[row + 1 : row + k + 1] = log.t[i] + PHYSICS_DT * np.arange(1, k + 1)
            row += k
        filt.apply(control)
        state0 = np.empty((1, mujoco.mj_stateSize(m, STATE)))
        mujoco.mj_getState(m, d, state0[0], STATE)
        states = np.empty((1, total, state0.shape[1]))
        self.rollout.rollout(
            [m],
            [d],
            state0,
            control,
            nstep=total,
            initial_warmstart=None,
            state=states,
            skip_checks=True,
        )
        qs = np.concatenate([q0[None], states[0, :, 1 : 1 + m.nq]])
        out = np.empty(log.read_t.size)
        for k in np.unique(log.read_joint):
            sel = log.read_joint == k
            out[sel] = np.interp(log.read_t[sel], times, qs[:, k])
        return CENTER_TICK + out / RAD_PER_TICK


def errors_ticks(log: SysidLog, params: SimServoParams, sim: StandSim | None = None) -> Array:
    """Simulated minus logged present position at every read [ticks]."""
    s = sim if sim is not None else StandSim()
    return s.run(log, params) - log.read_ticks


@dataclass
class FitResult:
    """The fitted parameters and the errors before and after [ticks]."""

    params: SimServoParams
    before: Array
    after: Array
    evaluations: int


def _to_x(p: SimServoParams) -> Array:
    return np.array([getattr(p, name) for name in FITTED], dtype=float)


#: Bounds of the fit (inside the allowed ranges, where the AX-12A can be).
FIT_BOUNDS: dict[str, tuple[float, float]] = {
    "kp_nm_rad": (1.0, 60.0),
    "damping_nm_s_rad": (0.01, 2.0),
    "armature_kg_m2": (1e-4, 0.05),
    "frictionloss_nm": (0.0, 0.3),
    "max_speed_rad_s": (1.0, 12.0),
    "delay_s": (0.0, 0.05),
    "backlash_rad": (0.0, 0.05),
}
#: Scale of each parameter for the optimiser.
FIT_SCALE = np.array([5.0, 0.1, 0.005, 0.02, 1.0, 0.005, 0.005])


def fit(
    log: SysidLog, start: SimServoParams | None = None, max_evaluations: int = MAX_EVALUATIONS
) -> FitResult:
    """Least squares (scipy's trust-region reflective, soft-L1 loss against outliers such as
    a read taken mid-cycle) of the simulated positions to the logged ones."""
    p0 = start if start is not None else SimServoParams()
    sim = StandSim()
    base = p0.as_dict()

    def params_of(x: Array) -> SimServoParams:
        d = dict(base)
        for name, v in zip(FITTED, x, strict=True):
            lo, hi = FIT_BOUNDS[name]
            d[name] = float(min(max(v, lo), hi))
        return SimServoParams(**d)

    def residual(x: Array) -> Array:
        return errors_ticks(log, params_of(x), sim)

    x0 = np.clip(
        _to_x(p0),
        [FIT_BOUNDS[n][0] for n in FITTED],
        [FIT_BOUNDS[n][1] for n in FITTED],
    )
    before = residual(x0)
    r = least_squares(
        residual,
        x0,
        bounds=([FIT_BOUNDS[n][0] for n in FITTED], [FIT_BOUNDS[n][1] for n in FITTED]),
        x_scale=FIT_SCALE,
        diff_step=0.05 * FIT_SCALE / np.maximum(np.abs(x0), FIT_SCALE),
        loss="soft_l1",
        f_scale=1.0,
        max_nfev=max_evaluations,
    )
    p = params_of(r.x)
    return FitResult(params=p, before=before, after=residual(r.x), evaluations=int(r.nfev))


def summary(err: Array) -> dict[str, float]:
    """Median and 95th percentile of the absolute error [ticks]."""
    a = np.abs(err)
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hexapod_env.sysid", description=__doc__)
    p.add_argument("log", type=Path, help="a hexapod sysid --log file")
    p.add_argument("--out", type=Path, required=True, help="the servo parameters (TOML)")
    p.add_argument("--max-evaluations", type=int, default=MAX_EVALUATIONS)
    a = p.parse_args(argv)
    try:
        log = read_sysid_log(a.log)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    r = fit(log, max_evaluations=a.max_evaluations)
    b, f = summary(r.before), summary(r.after)
    header = (
        f"# fitted by python -m hexapod_env.sysid from {a.log.name}: {log.read_t.size} reads;\n"
        f"# |error| median {b['median']:.2f} -> {f['median']:.2f} ticks, "
        f"95th percentile {b['p95']:.2f} -> {f['p95']:.2f} ticks\n"
    )
    a.out.write_text(header + r.params.to_toml())
    print(header, end="")
    for k, v in r.params.as_dict().items():
        print(f"{k} = {v:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
