"""Regenerates every figure docs/performance.md quotes (no training), into one file.

    bash scripts/measure.sh          # set-up, builds, then this script
    .venv/bin/python scripts/measure.py [--out results/measure] [--skip-sim]

Writes ``OUT/measure.json`` (every figure, the commit it ran at, the machine's core count
and how long each part took) and, through ``python -m hexapod_env.paper --sim``, the paper's
figures, ``paper.json``, ``sim.json`` and ``claims.md`` into OUT. Parts:

- ``paper``: the CPG's claims and the MuJoCo measurements (``hexapod_env.paper``);
- ``tick``, ``policy``, ``packets``: the criterion medians of the Rust benches [ns];
- ``batch_controller``: ``scripts/bench_batch.py``'s leg-ticks per second;
- ``emulator_rate``: control cycles per second over the emulated bus (the hexapod-emulator
  crate's ``emulator_rate`` example);
- ``robot_loop``: ``hexapod walk`` against ``hexapod emulate`` for 10 s at 50 and 100 Hz,
  the log's summary line;
- ``log_replay``: that 100 Hz log replayed in MuJoCo (``hexapod_env.log_replay``);
- ``replay_watchdog``: how long after a policy's last valid action the gait stops.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
HEXAPOD = TARGET / "release" / "hexapod"
PY = sys.executable


def sh(*cmd: str, cwd: Path = ROOT, timeout: float = 1800) -> str:
    """Runs ``cmd``; its stdout, or ``RuntimeError`` with its stderr."""
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return r.stdout


def commit_id(out: Path) -> str:
    """HEAD, ``+dirty`` when tracked files outside ``out`` (which a run rewrites) differ."""
    head = sh("git", "rev-parse", "HEAD").strip()
    spec = ["--", "."]
    if out.resolve().is_relative_to(ROOT):
        spec.append(f":(exclude){out.resolve().relative_to(ROOT)}")
    dirty = sh("git", "status", "--porcelain", "--untracked-files=no", *spec).strip()
    return head + ("+dirty" if dirty else "")


def criterion(package: str, bench: str) -> dict[str, float]:
    """Runs one criterion bench (1 s warm-up, 3 s of samples); medians [ns] by bench id."""
    sh(
        "cargo", "bench", "-q", "-p", package, "--bench", bench, "--",
        "--warm-up-time", "1", "--measurement-time", "3",
    )  # fmt: skip
    out: dict[str, float] = {}
    root = TARGET / "criterion"
    for est in root.glob("**/new/estimates.json"):
        bench_id = str(est.parent.parent.relative_to(root))
        out[bench_id] = float(json.loads(est.read_text())["median"]["point_estimate"])
    return out


def batch_controller() -> dict[str, float]:
    """M leg-ticks per second of ``BatchController(1024)`` per tick length and integrator."""
    out = {}
    for dt, integrator in (("0.001", "rk4"), ("0.005", "rk4"), ("0.02", "rk4"), ("0.001", "euler")):
        text = sh(
            PY, "scripts/bench_batch.py", "--dt", dt, "--seconds", "3", "--integrator", integrator
        )
        m = re.search(r"([\d.]+) M leg-ticks/s", text)
        if m is None:
            raise RuntimeError(f"bench_batch.py printed no rate: {text}")
        out[f"dt={dt} {integrator}"] = float(m.group(1))
    return out


def emulator_rate() -> dict[str, float]:
    """Cycles per second over the emulated bus with 2 and 4 reads per cycle."""
    out = {}
    for reads in ("2", "4"):
        text = sh(
            "cargo", "run", "-q", "--release", "-p", "hexapod-emulator",
            "--example", "emulator_rate", "--", reads, "3",
        )  # fmt: skip
        m = re.search(r"(\d+) cycles/s .* (\d+) reads/s", text)
        if m is None:
            raise RuntimeError(f"emulator_rate printed no rate: {text}")
        out[f"{reads} reads: cycles/s"] = float(m.group(1))
        out[f"{reads} reads: reads/s"] = float(m.group(2))
    return out


def walk_on_emulator(tmp: Path, loop_hz: int) -> tuple[dict[str, Any], Path]:
    """``hexapod walk`` for 10 s at ``loop_hz`` against ``hexapod emulate``: the summary."""
    emu = subprocess.Popen(
        [str(HEXAPOD), "emulate"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert emu.stdout is not None
        port = emu.stdout.readline().strip()
        cfg = tmp / f"robot_{loop_hz}.toml"
        cfg.write_text(f"loop_hz = {loop_hz}.0\n")
        log = tmp / f"walk_{loop_hz}.jsonl"
        sh(
            str(HEXAPOD), "walk", "--port", port, "--config", str(cfg), "--duration", "10",
            "--log", str(log),
        )  # fmt: skip
    finally:
        emu.terminate()
        emu.communicate(timeout=10)
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    summary = lines[-1]
    cycles = [x for x in lines if x["type"] == "cycle" and x["phase"] == "walk"]
    reads = [len(x.get("reads", [])) for x in cycles]
    summary["reads_per_cycle_median"] = float(np.median(reads)) if reads else 0.0
    return summary, log


def log_replay(log: Path) -> dict[str, float]:
    """The log's goal stream in MuJoCo: distance walked and |sim − robot| present positions."""
    from hexapod_env.log_replay import replay_log

    out = replay_log(log)
    d = np.abs(out["sim_ticks"] - out["robot_ticks"])
    d = d[np.isfinite(d)]
    moved = out["base_xyz"][-1] - out["base_xyz"][0]
    return {
        "forward_m": float(moved[0]),
        "median_tick_difference": float(np.median(d)),
        "p95_tick_difference": float(np.percentile(d, 95)),
        "reads_compared": int(d.size),
    }


def replay_watchdog() -> dict[str, float]:
    """The failing-policy watchdog's latency (the hexapod-robot test ``replay_watchdog``)."""
    text = sh(
        "cargo", "test", "-q", "--release", "-p", "hexapod-robot", "--test", "replay_watchdog",
        "--", "--nocapture",
    )  # fmt: skip
    for line in text.splitlines():
        if line.startswith("{") and "latency_s" in line:
            return {k: float(v) for k, v in json.loads(line).items()}
    raise RuntimeError(f"replay_watchdog printed no latency: {text[-500:]}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "measure")
    p.add_argument("--skip-sim", action="store_true", help="paper figures without MuJoCo")
    a = p.parse_args()
    out: Path = a.out
    out.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"commit": commit_id(out), "cpu_count": os.cpu_count(), "seconds": {}}

    def part(name: str, f: Any) -> None:
        t0 = time.monotonic()
        res[name] = f()
        res["seconds"][name] = round(time.monotonic() - t0, 1)
        print(f"measure: {name} done in {res['seconds'][name]} s", flush=True)

    # Relative to the repository (the commands run there): no machine path in the output.
    rel = out.resolve().relative_to(ROOT) if out.resolve().is_relative_to(ROOT) else out
    paper_args = ["-m", "hexapod_env.paper", "--out", str(rel)]
    part("paper", lambda: sh(PY, *paper_args, *([] if a.skip_sim else ["--sim"])).strip())
    part("tick", lambda: criterion("hexapod-core", "tick"))
    part("policy", lambda: criterion("hexapod-core", "policy"))
    part("packets", lambda: criterion("dynamixel", "packets"))
    part("batch_controller", batch_controller)
    part("emulator_rate", emulator_rate)
    with tempfile.TemporaryDirectory() as tmp:
        logs: dict[int, Path] = {}

        def loops() -> dict[str, Any]:
            r = {}
            for hz in (50, 100):
                r[f"{hz} Hz"], logs[hz] = walk_on_emulator(Path(tmp), hz)
            return r

        part("robot_loop", loops)
        part("log_replay", lambda: log_replay(logs[100]))
    part("replay_watchdog", replay_watchdog)
    # Criterion keeps every bench it ever ran under target/: keep each part's own ids.
    for name, prefixes in (
        ("tick", ("controller_tick/", "parts/")),
        ("policy", ("policy_act",)),
        ("packets", ("sync_write",)),
    ):
        res[name] = {k: v for k, v in res[name].items() if k.startswith(prefixes)}
    (out / "measure.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    print(f"wrote {out / 'measure.json'} ({sum(res['seconds'].values()):.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
