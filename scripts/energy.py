"""Energy plausibility of the simulated servos: do they chatter, and is the walking power
one an AX-12A can give?

For the default servos (and for any ``--servo-params`` file) on flat ground:

- standing: 5 s holding the ``home`` pose (constant set-points);
- walking: 20 s of the calibrated tripod baseline at a held 0.1 m/s forward command;

per physics step (500 Hz) the actuator torque ``τ = clip(kp (set-point − q), ±1.5 N·m)``,
the joint speed ``q̇`` and the gross mechanical measure ``Σ|τ q̇|`` (the env's energy term is the
servos' electrical power instead, ``ax12::power``) (``τ`` with the actuator's
velocity term when ``kv_nm_s_rad`` is set). Reported: the mean power
standing and walking [W], the cost of transport ``E / (m g d)``, the share of the joint
speed's and the torque's variance above the servo's bandwidth (Welch spectra), the largest
peak above it, and the AX-12A's rated figures. Writes ``results/energy/energy.json`` and
``results/energy/energy.md`` (or ``--out``)::

    .venv/bin/python scripts/energy.py [--servo-params FILE] [--out results/energy/energy]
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

ROOT = Path(__file__).resolve().parents[1]
#: AX-12A, e-manual: stall current 1.5 A at 12 V (the stall torque and the no-load speed:
#: hexapod_env.ax12).
STALL_CURRENT_A, SUPPLY_V = 1.5, 12.0
#: Largest mechanical output of a DC motor: a quarter of stall torque × no-load speed.
MAX_MECHANICAL_W = STALL_TORQUE_NM * NO_LOAD_SPEED_RAD_S / 4.0
#: Frequencies above which a joint's motion counts as chatter [Hz].
BANDS_HZ = (10.0, 25.0)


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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--servo-params", type=Path, default=None)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "energy" / "energy")
    p.add_argument("--walk-s", type=float, default=20.0)
    a = p.parse_args(argv)
    kw: dict[str, Any] = {} if a.servo_params is None else {"servo_params": str(a.servo_params)}
    res: dict[str, Any] = {
        "servo_params": None
        if a.servo_params is None
        else str(a.servo_params.resolve().relative_to(ROOT))
    }
    env = HexapodCPGEnv(**kw)
    dt = float(env.model.opt.timestep)
    mass = float(env.unwrapped.batch.mass)
    bw = servo_bandwidth_hz(env)
    res["servo_bandwidth_hz"] = bw
    for name, standing, seconds in (("standing", True, 5.0), ("walking", False, a.walk_s)):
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
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.with_suffix(".json").write_text(json.dumps(res, indent=2) + "\n")
    a.out.with_suffix(".md").write_text(markdown(res))
    print(markdown(res))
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
