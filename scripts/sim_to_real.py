"""The sim-to-real figures: the simulation against the emulator's hidden ground truth.

``hexapod emulate --truth simreal/truth_hidden.toml --baud 1000000`` is the robot: servos
of the physical model of ``rust/hexapod-emulator/src/truth/`` with parameters unlike the
simulation's defaults, on a wire timed at 1 Mbps. This script, with the robot config's
``loop_hz = 100``:

1. runs the 100 Hz loop for 60 s (``hexapod walk``) and reads its summary;
2. logs two excitations (``hexapod sysid``): leg LF for the fit, leg RM with another
   amplitude, speed and chirp as the held-out trajectory;
3. logs a 10 s walk for ``hexapod_env.log_replay``;
4. fits the simulation's servo (``hexapod_env.sysid``) on the LF log and reports the error
   on the held-out RM log with the defaults and with the fit, the fitted parameters next to
   the truth's nearest equivalents, and the replay comparison before and after.

Writes ``results.json``, ``results.md``, ``servo_params_fitted.toml`` and the run's
``manifest.json`` into OUT (``--out``, default ``results/sim_to_real/``)::

    .venv/bin/python scripts/sim_to_real.py [--hexapod target/release/hexapod] [--out DIR]

``--smoke`` checks the script in about 20 s (its figures mean nothing): a 1 s loop,
excitations of 1.2 s chirps and one step per joint (the 5 s a fit takes at least), a 1 s walk
for the replay, 2 fit evaluations, and the robot config's fastest move to the base pose
(``pose_speed_rad_s = 3``); ``--loop-s`` and ``--max-evaluations`` given still win.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.envs.servo_model import SimServoParams
from hexapod_env.log_replay import replay_log
from hexapod_env.manifest import Manifest
from hexapod_env.sysid import FITTED, errors_ticks, fit, read_sysid_log, summary

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "sim_to_real"
TICK = 300.0 / 1024.0 * math.pi / 180.0
#: The robot config of every run (missed replies are tolerated on a loaded machine: the
#: loop's own figures say how many there were).
CONFIG = "loop_hz = 100.0\nmax_missed_replies = 50\n"
FIT_ARGS = ["--legs", "LF", "--max-speed", "6", "--amplitude-deg", "12", "--chirp-s", "8"]
HELD_OUT_ARGS = ["--legs", "RM", "--max-speed", "5", "--amplitude-deg", "18", "--chirp-s", "6"]
#: The length of the walk for the replay [s].
REPLAY_S = 10.0
#: The smoke's sizes (module doc): the loop [s], fit evaluations, the replay's walk [s], the
#: excitations' chirps and steps, and what the robot config adds.
SMOKE_LOOP_S, SMOKE_EVALUATIONS, SMOKE_REPLAY_S = 1.0, 2, 1.0
SMOKE_CHIRP_S, SMOKE_STEPS = "1.2", "1"
SMOKE_CONFIG = "pose_speed_rad_s = 3.0\n"


class Emulator:
    def __init__(self, hexapod: Path, truth: Path) -> None:
        self.proc = subprocess.Popen(
            [str(hexapod), "emulate", "--truth", str(truth), "--baud", "1000000"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self.proc.stdout is not None
        self.path = self.proc.stdout.readline().strip()

    def close(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        self.proc.wait(timeout=10)


def run(hexapod: Path, truth: Path, cfg: Path, *args: str) -> subprocess.CompletedProcess:
    """One command against a fresh emulator (the servos start from rest each time)."""
    emu = Emulator(hexapod, truth)
    try:
        return subprocess.run(
            [str(hexapod), *args, "--port", emu.path, "--config", str(cfg)],
            capture_output=True,
            text=True,
            timeout=900,
        )
    finally:
        emu.close()


def smoke_excitation(args: list[str]) -> list[str]:
    """``hexapod sysid``'s `args` with the smoke's chirps and steps (module doc)."""
    out = list(args)
    out[out.index("--chirp-s") + 1] = SMOKE_CHIRP_S
    return [*out, "--steps", SMOKE_STEPS]


def loop_figures(log: Path) -> dict[str, Any]:
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    s = next(x for x in lines if x.get("type") == "summary")
    walk = [x for x in lines if x.get("type") == "cycle" and x["phase"] == "walk"]
    reads = [len(x["reads"]) for x in walk]
    return {
        "cycles": s["cycles"],
        "rate_hz": s["rate_hz"],
        "jitter_mean_us": s["jitter_mean_us"],
        "jitter_max_us": s["jitter_max_us"],
        "overruns": s["overruns"],
        "missed_replies": s["missed_replies"],
        "reads_per_cycle_mean": float(np.mean(reads)),
        "reads_per_cycle_min": int(np.min(reads)),
    }


def truth_equivalents(t: dict[str, float]) -> dict[str, float | None]:
    """The simulation's parameters the truth's physics comes nearest to (docs/sim-to-real.md)."""
    scale = t["supply_voltage_v"] / t["rated_voltage_v"]
    emf = t["stall_torque_nm"] / t["no_load_speed_rad_s"]
    return {
        # Full torque over the default compliance slope (32 ticks), at the supply voltage.
        "kp_nm_rad": t["stall_torque_nm"] * scale / (32 * TICK),
        "damping_nm_s_rad": emf + t["viscous_nm_s_rad"],
        "armature_kg_m2": t["rotor_inertia_kg_m2"] * t["gear_ratio"] ** 2,
        "frictionloss_nm": t["coulomb_nm"],
        # The steady speed at full drive: the back-EMF line less the friction.
        "max_speed_rad_s": (t["stall_torque_nm"] * scale - t["coulomb_nm"])
        / (emf + t["viscous_nm_s_rad"]),
        "delay_s": None,
        "backlash_rad": t["backlash_rad"],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument(
        "--hexapod",
        type=Path,
        default=ROOT / "target" / "release" / "hexapod",
        help="the hexapod binary",
    )
    p.add_argument(
        "--truth",
        type=Path,
        default=ROOT / "simreal" / "truth_hidden.toml",
        help="the emulator's hidden ground truth",
    )
    p.add_argument("--loop-s", type=float, help="length of the 100 Hz loop [s] (60; smoke 1)")
    p.add_argument(
        "--max-evaluations", type=int, help="the fit's evaluations at most (120; smoke 2)"
    )
    p.add_argument("--out", type=Path, default=OUT, help="output folder")
    p.add_argument(
        "--smoke", action="store_true", help="a check of the script in seconds (module doc)"
    )
    a = p.parse_args(argv)
    if a.loop_s is None:
        a.loop_s = SMOKE_LOOP_S if a.smoke else 60.0
    if a.max_evaluations is None:
        a.max_evaluations = SMOKE_EVALUATIONS if a.smoke else 120
    manifest = Manifest.start(seeds=[], producer="sim_to_real")
    with tempfile.TemporaryDirectory(prefix="sim_to_real_") as work:
        code = measure(a, Path(work))
    if code == 0:
        manifest.finish(a.out)
    return code


def measure(a: argparse.Namespace, work: Path) -> int:
    """The steps of the module doc, with the logs in ``work``; writes into ``a.out``."""
    out: Path = a.out
    config = CONFIG + (SMOKE_CONFIG if a.smoke else "")
    replay_s = SMOKE_REPLAY_S if a.smoke else REPLAY_S
    cfg = work / "robot.toml"
    cfg.write_text(config)
    started = time.time()
    res: dict[str, Any] = {"truth_file": str(a.truth.relative_to(ROOT)), "config": config}

    # 1. The loop on the timed wire.
    walk60 = work / "walk60.jsonl"
    r = run(a.hexapod, a.truth, cfg, "walk", "--duration", str(a.loop_s), "--log", str(walk60))
    if r.returncode != 0:
        print(r.stderr, file=sys.stderr)
        return 1
    res["loop_100hz_1mbps"] = {"duration_s": a.loop_s, **loop_figures(walk60)}
    print("loop:", res["loop_100hz_1mbps"])

    # 2. Excitations.
    logs = {}
    excitations = {"fit": FIT_ARGS, "held_out": HELD_OUT_ARGS}
    if a.smoke:
        excitations = {k: smoke_excitation(v) for k, v in excitations.items()}
    for name, args in excitations.items():
        log = work / f"sysid_{name}.jsonl"
        r = run(a.hexapod, a.truth, cfg, "sysid", *args, "--log", str(log))
        if r.returncode != 0:
            print(r.stderr, file=sys.stderr)
            return 1
        logs[name] = log
        res[f"sysid_{name}"] = {"args": args, "summary": r.stderr.strip().splitlines()[-1]}

    # 3. A walk for the replay.
    walk10 = work / "walk10.jsonl"
    r = run(a.hexapod, a.truth, cfg, "walk", "--duration", f"{replay_s:g}", "--log", str(walk10))
    if r.returncode != 0:
        print(r.stderr, file=sys.stderr)
        return 1

    # 4. The fit (heavy: the timing figures are taken by now).
    os.nice(19)
    fit_log = read_sysid_log(logs["fit"])
    held = read_sysid_log(logs["held_out"])
    t0 = time.time()
    result = fit(fit_log, max_evaluations=a.max_evaluations)
    res["fit"] = {
        "reads": int(fit_log.read_t.size),
        "evaluations": result.evaluations,
        "wall_s": time.time() - t0,
        "train_before": summary(result.before),
        "train_after": summary(result.after),
    }
    defaults = SimServoParams()
    before = errors_ticks(held, defaults)
    after = errors_ticks(held, result.params)
    b, f = summary(before), summary(after)
    res["held_out"] = {
        "reads": int(held.read_t.size),
        "defaults": b,
        "fitted": f,
        "reduction_median": 1.0 - f["median"] / b["median"],
        "reduction_p95": 1.0 - f["p95"] / b["p95"],
    }
    truth = tomllib.loads(a.truth.read_text())
    eq = truth_equivalents(truth)
    res["parameters"] = {
        n: {
            "default": getattr(defaults, n),
            "fitted": getattr(result.params, n),
            "truth_equivalent": eq[n],
            "fitted_vs_truth": None
            if eq[n] in (None, 0.0)
            else getattr(result.params, n) / eq[n] - 1.0,
        }
        for n in FITTED
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "servo_params_fitted.toml").write_text(
        "# python scripts/sim_to_real.py: fitted to hexapod sysid on simreal/truth_hidden.toml\n"
        + result.params.to_toml()
    )

    # The replay of the walk, before and after.
    rep = {}
    for name, kw in (("defaults", {}), ("fitted", {"servo_params": result.params})):
        x = replay_log(walk10, **kw)
        d = np.abs(x["sim_ticks"] - x["robot_ticks"])
        rep[name] = {
            "median": float(np.nanmedian(d)),
            "p95": float(np.nanpercentile(d, 95)),
            "reads": int(np.isfinite(d).sum()),
        }
    res["replay_walk_10s"] = rep
    res["wall_s"] = time.time() - started
    (out / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    (out / "results.md").write_text(markdown(res))
    print(markdown(res))
    return 0


def fmt(v: float | None) -> str:
    return "–" if v is None else f"{v:.4g}"


def markdown(res: dict[str, Any]) -> str:
    lp = res["loop_100hz_1mbps"]
    h = res["held_out"]
    rows = [
        "| parameter | default | fitted | truth's equivalent | fitted / truth − 1 |",
        "|---|---|---|---|---|",
    ]
    for n, v in res["parameters"].items():
        rel = v["fitted_vs_truth"]
        rows.append(
            f"| `{n}` | {fmt(v['default'])} | {fmt(v['fitted'])} | {fmt(v['truth_equivalent'])} "
            f"| {'–' if rel is None else f'{100 * rel:+.0f} %'} |"
        )
    rp = res["replay_walk_10s"]
    return "\n".join(
        [
            "# Sim-to-real against the emulator's hidden truth",
            "",
            f"Written by `scripts/sim_to_real.py` (truth: `{res['truth_file']}`).",
            "",
            "| held-out error (leg RM) [ticks] | median | 95th percentile |",
            "|---|---|---|",
            f"| simulation defaults | {h['defaults']['median']:.2f} | {h['defaults']['p95']:.2f} |",
            f"| fitted (leg LF) | {h['fitted']['median']:.2f} | {h['fitted']['p95']:.2f} |",
            f"| reduction | {100 * h['reduction_median']:.0f} % "
            f"| {100 * h['reduction_p95']:.0f} % |",
            "",
            *rows,
            "",
            "| replay of a 10 s walk [ticks] | median | 95th percentile |",
            "|---|---|---|",
            f"| simulation defaults | {rp['defaults']['median']:.2f} "
            f"| {rp['defaults']['p95']:.2f} |",
            f"| fitted | {rp['fitted']['median']:.2f} | {rp['fitted']['p95']:.2f} |",
            "",
            f"100 Hz loop, {lp['duration_s']:.0f} s on the wire timed at 1 Mbps, 18 servos: "
            f"{lp['rate_hz']:.2f} Hz over {lp['cycles']} cycles, jitter mean "
            f"{lp['jitter_mean_us']:.0f} µs / max {lp['jitter_max_us']:.0f} µs, "
            f"{lp['overruns']} overruns, {lp['missed_replies']} missed replies, "
            f"{lp['reads_per_cycle_mean']:.2f} telemetry reads per cycle "
            f"(at least {lp['reads_per_cycle_min']}).",
            "",
        ]
    )


if __name__ == "__main__":
    sys.exit(main())
