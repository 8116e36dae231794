"""Energy plausibility of the simulated servos: do they chatter, and is the walking power
one an AX-12A can give?

For the default servos and for each ``--servo-params`` file, on flat ground:

- standing: 5 s holding the ``home`` pose (constant set-points);
- walking: 20 s of the calibrated tripod baseline at a held 0.1 m/s forward command;

per physics step (400 Hz) the actuator torque ``τ = clip(kp (set-point − q), ±1.5 N·m)``,
the joint speed ``q̇`` and the gross mechanical measure ``Σ|τ q̇|`` (the env's energy term is the
servos' electrical power instead, ``ax12::power``) (``τ`` with the actuator's
velocity term when ``kv_nm_s_rad`` is set). Reported: the mean power
standing and walking [W], the cost of transport ``E / (m g d)``, the share of the joint
speed's and the torque's variance above the servo's bandwidth (Welch spectra), the largest
peak above it, and the AX-12A's rated figures. Into the folder ``--out`` (default
``results/energy``) it writes, per servo model, ``NAME.json`` and ``NAME.md``: ``energy``
for the default servos, ``energy_X`` for a file ``servo_params_X.toml`` (or ``X.toml``);
and ``manifest.json``. By default both committed models, the default servos and
``simreal/servo_params_back_emf.toml`` (``energy.*``, ``energy_back_emf.*``)::

    .venv/bin/python scripts/energy.py [--servo-params default|FILE ...] [--walk-s 20]
        [--out results/energy]

A smoke run, ``--walk-s 2``, takes seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import welch

from hexapod_env.ax12 import NO_LOAD_SPEED_RAD_S, STALL_TORQUE_NM
from hexapod_env.baselines import make_baseline
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.manifest import Manifest

ROOT = Path(__file__).resolve().parents[1]
#: AX-12A, e-manual: stall current 1.5 A at 12 V (the stall torque and the no-load speed:
#: hexapod_env.ax12).
STALL_CURRENT_A, SUPPLY_V = 1.5, 12.0
#: Largest mechanical output of a DC motor: a quarter of stall torque × no-load speed.
MAX_MECHANICAL_W = STALL_TORQUE_NM * NO_LOAD_SPEED_RAD_S / 4.0
#: Frequencies above which a joint's motion counts as chatter [Hz].
BANDS_HZ = (10.0, 25.0)
#: ``--servo-params``' word for the default servos.
DEFAULT = "default"
#: The servo models of the committed figures (``results/energy``).
COMMITTED = (DEFAULT, "simreal/servo_params_back_emf.toml")


def output_name(servo_params: str) -> str:
    """The stem of a servo model's outputs: ``energy`` for the default servos,
    ``energy_X`` for ``…/servo_params_X.toml`` (or ``…/X.toml``)."""
    if servo_params == DEFAULT:
        return "energy"
    return "energy_" + Path(servo_params).stem.removeprefix("servo_params_")


def servo_bandwidth_hz(env: HexapodCPGEnv) -> float:
    """Natural frequency of the stiffest servo loop: sqrt(kp / (armature + link inertia))."""
    m = env.model
    kp = float(m.actuator_gainprm[0, 0])
    dofs = m.jnt_dofadr[m.actuator_trnid[:, 0]]
    # The tibia's own inertia is the smallest: its loop is the fastest.
    inertia = float(m.dof_armature[dofs].min()) + 0.02 * 0.0535**2
    return math.sqrt(kp / inertia) / (2.0 * math.pi)


def record(env: HexapodCPGEnv, steps: int, standing: bool) -> dict[str, np.ndarray]:
    b = env.unwrapped.batch
    nq = env.model.nq
    taus, qds, base = [], [], []
    m = env.model
    gain, b1, b2 = (m.actuator_gainprm[:, 0], m.actuator_biasprm[:, 1], m.actuator_biasprm[:, 2])
    lim = m.actuator_forcerange[:, 1].copy()

    def torque(sp: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.clip(gain * sp + b1 * q + b2 * qd, -lim, lim)

    if standing:
        home = env.data.qpos[7:].copy()
        for _ in range(steps):
            states = env.advance(np.tile(home, (b.setpoints.shape[1], 1))).copy()
            q, qd = states[:, 1 + 7 : 1 + nq], states[:, 1 + nq + 6 : 1 + nq + 6 + 18]
            taus.append(torque(home, q, qd))
            qds.append(qd)
            base.append(states[:, 1:4])
    else:
        policy = make_baseline("tripod", env)
        obs = env.pin_command([0.1, 0.0, 0.0])
        for _ in range(steps):
            action, _ = policy.predict(obs)
            obs, *_ = env.step(action)
            # Copies: the batch's buffers are overwritten by the next step.
            states, sp = b.states[0].copy(), b.setpoints[0].copy()
            q, qd = states[:, 1 + 7 : 1 + nq], states[:, 1 + nq + 6 : 1 + nq + 6 + 18]
            taus.append(torque(sp, q, qd))
            qds.append(qd)
            base.append(states[:, 1:4])
    return {"tau": np.concatenate(taus), "qd": np.concatenate(qds), "base": np.concatenate(base)}


def analyse(
    x: dict[str, np.ndarray], dt: float, mass: float, bw: float, damping: float
) -> dict[str, Any]:
    tau, qd = x["tau"], x["qd"]
    power = np.abs(tau * qd).sum(axis=1)
    # The motor's output: the actuator's torque less the joint damping (with the default
    # model, the motor's back-EMF line: the simulated servo's net torque is τ − c q̇).
    net = (tau - damping * qd) * qd
    positive = np.clip(tau * qd, 0.0, None).sum(axis=1)
    t = len(power) * dt
    dist = float(np.linalg.norm(x["base"][-1, :2] - x["base"][0, :2]))
    out: dict[str, Any] = {
        "seconds": t,
        "mean_power_w": float(power.mean()),
        "peak_power_w": float(power.max()),
        "mean_positive_power_w": float(positive.mean()),
        "energy_j": float(power.sum() * dt),
        "distance_m": dist,
        "cost_of_transport": float(power.sum() * dt / (mass * 9.81 * dist))
        if dist > 0.05
        else None,
        "rms_torque_nm": float(np.sqrt((tau**2).mean())),
        "max_joint_power_w": float(np.abs(tau * qd).max()),
        "mean_net_output_w": float(np.clip(net, 0.0, None).sum(axis=1).mean()),
        "max_joint_net_output_w": float(net.max()),
        "damping_share_of_energy": float((damping * qd**2).sum() / max(power.sum(), 1e-300)),
    }
    fs = 1.0 / dt
    for name, sig in (("qd", qd), ("tau", tau)):
        f, p = welch(sig - sig.mean(axis=0), fs=fs, nperseg=min(1024, len(sig)), axis=0)
        total = p.sum(axis=0)
        ps = p.sum(axis=1)
        for band in (bw, *BANDS_HZ):
            share = p[f > band].sum(axis=0) / np.maximum(total, 1e-300)
            out[f"{name}_variance_above_{band:.1f}hz_median"] = float(np.median(share))
            out[f"{name}_variance_above_{band:.1f}hz_max"] = float(np.max(share))
        hi = f > BANDS_HZ[0]
        k = int(np.argmax(ps[hi]))
        out[f"{name}_peak_above_{BANDS_HZ[0]:.0f}hz"] = float(f[hi][k])
    return out


def energy(servo_params: Path | None, walk_s: float) -> dict[str, Any]:
    """The figures of one servo model: the default servos (``None``) or a parameter file."""
    kw: dict[str, Any] = {} if servo_params is None else {"servo_params": str(servo_params)}
    res: dict[str, Any] = {
        "servo_params": None
        if servo_params is None
        else str(servo_params.resolve().relative_to(ROOT))
    }
    env = HexapodCPGEnv(**kw)
    dt = float(env.model.opt.timestep)
    mass = float(env.unwrapped.batch.mass)
    bw = servo_bandwidth_hz(env)
    res["servo_bandwidth_hz"] = bw
    for name, standing, seconds in (("standing", True, 5.0), ("walking", False, walk_s)):
        env.reset(seed=0)
        steps = int(round(seconds / env.unwrapped.batch.policy_dt_s))
        x = record(env, steps, standing)
        m = env.model
        damping = float(m.dof_damping[m.jnt_dofadr[m.actuator_trnid[0, 0]]])
        r = analyse(x, dt, mass, bw, damping)
        res[name] = r
    res["ax12a"] = {
        "max_mechanical_w_per_servo": MAX_MECHANICAL_W,
        "max_mechanical_w_18": 18 * MAX_MECHANICAL_W,
        "stall_electrical_w_per_servo": SUPPLY_V * STALL_CURRENT_A,
    }
    return res


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--servo-params",
        nargs="+",
        default=list(COMMITTED),
        metavar="default|FILE",
        help="the servo models: 'default' (the default servos) or a servo parameter file, "
        f"each written as NAME.json/.md (module doc); default: {' '.join(COMMITTED)}",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results" / "energy",
        help="output folder (default results/energy)",
    )
    p.add_argument(
        "--walk-s", type=float, default=20.0, help="seconds of walking per model (default 20)"
    )
    a = p.parse_args(argv)
    names = [output_name(sp) for sp in a.servo_params]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        p.error(f"--servo-params: two models would write {', '.join(twice)}")
    if a.walk_s <= 0:
        p.error(f"--walk-s = {a.walk_s}: must be positive")
    man = Manifest.start(seeds=[0], producer="energy")
    a.out.mkdir(parents=True, exist_ok=True)
    for sp, name in zip(a.servo_params, names, strict=True):
        res = energy(None if sp == DEFAULT else Path(sp), a.walk_s)
        (a.out / f"{name}.json").write_text(json.dumps(res, indent=2) + "\n")
        (a.out / f"{name}.md").write_text(markdown(res))
        print(markdown(res))
    man.finish(a.out)
    return 0


def markdown(res: dict[str, Any]) -> str:
    s, w, ax = res["standing"], res["walking"], res["ax12a"]
    bw = res["servo_bandwidth_hz"]

    def row(name: str, key: str, f: str = "{:.3g}") -> str:
        vs, vw = s.get(key), w.get(key)
        show = lambda v: "–" if v is None else f.format(v)  # noqa: E731
        return f"| {name} | {show(vs)} | {show(vw)} |"

    return "\n".join(
        [
            "# Energy plausibility of the simulated servos",
            "",
            "Written by `scripts/energy.py` (servo parameters: "
            f"{res['servo_params'] or 'defaults'}; servo loop bandwidth {bw:.1f} Hz).",
            "",
            "| | standing (5 s) | walking (tripod, 0.1 m/s) |",
            "|---|---|---|",
            row("mean Σ|τ q̇| [W]", "mean_power_w"),
            row("mean positive mechanical power [W]", "mean_positive_power_w"),
            row("peak Σ|τ q̇| [W]", "peak_power_w"),
            row("largest single-joint |τ q̇| [W]", "max_joint_power_w"),
            row("mean net output Σ max((τ − c q̇) q̇, 0) [W]", "mean_net_output_w"),
            row("largest single-joint net output [W]", "max_joint_net_output_w"),
            row("share of Σ|τ q̇| the joint damping takes", "damping_share_of_energy"),
            row("RMS torque [N·m]", "rms_torque_nm"),
            row("cost of transport E/(m g d)", "cost_of_transport"),
            row(
                f"q̇ variance above {bw:.1f} Hz (median joint)",
                f"qd_variance_above_{bw:.1f}hz_median",
            ),
            row("q̇ variance above 10 Hz (median joint)", "qd_variance_above_10.0hz_median"),
            row("q̇ variance above 25 Hz (median joint)", "qd_variance_above_25.0hz_median"),
            row("τ variance above 10 Hz (median joint)", "tau_variance_above_10.0hz_median"),
            row("τ variance above 25 Hz (median joint)", "tau_variance_above_25.0hz_median"),
            row("largest q̇ peak above 10 Hz [Hz]", "qd_peak_above_10hz"),
            "",
            f"AX-12A (e-manual, 12 V): at most {ax['max_mechanical_w_per_servo']:.2f} W of "
            f"mechanical output per servo (stall torque × no-load speed / 4), "
            f"{ax['max_mechanical_w_18']:.1f} W for 18; {ax['stall_electrical_w_per_servo']:.0f} W "
            "electrical per servo at stall.",
            "",
        ]
    )


if __name__ == "__main__":
    sys.exit(main())
