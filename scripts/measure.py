"""Regenerates every figure docs/performance.md quotes (no training), into one file.

    bash scripts/measure.sh          # set-up, builds, then this script
    .venv/bin/python scripts/measure.py [--out results/measure] [--skip-sim] [--smoke]

Writes ``OUT/measure.json`` (every figure, the commit it ran at, the machine's core count
and how long each part took), ``OUT/manifest.json`` and, through
``python -m hexapod_env.paper --sim``, the paper's figures, ``paper.json``, ``sim.json``,
``claims.md`` and ``stability.md`` into OUT. Parts:

- ``paper``: the CPG's claims and the MuJoCo measurements (``hexapod_env.paper``);
- ``tick``, ``policy``, ``packets``: the criterion medians of the Rust benches [ns];
- ``batch_controller``: ``scripts/bench_batch.py``'s leg-ticks per second;
- ``emulator_rate``: control cycles per second over the emulated bus (the hexapod-emulator
  crate's ``emulator_rate`` example);
- ``robot_loop``: ``hexapod walk`` against ``hexapod emulate`` for 10 s at 50 and 100 Hz,
  the log's summary line;
- ``log_replay``: that 100 Hz log replayed in MuJoCo (``hexapod_env.log_replay``);
- ``replay_watchdog``: how long after a policy's last valid action the gait stops.

``--smoke`` runs every part at a tiny size, as a check of the script (its figures mean
nothing): the paper's figures without MuJoCo, claims.md and paper.json
(``python -m hexapod_env.paper --smoke``), criterion's shortest runs (into a temporary
folder, not target/criterion), 0.1 s per bench_batch.py rate, 0.5 s per emulator rate, 1 s
walks with the robot config's fastest move to the stance (``pose_speed_rad_s = 3``); the
replay watchdog's test has no smaller size.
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

from hexapod_env.manifest import Manifest

ROOT = Path(__file__).resolve().parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
HEXAPOD = TARGET / "release" / "hexapod"
PY = sys.executable


def commit_id(out: Path) -> str:
    """HEAD, ``+dirty`` when tracked files outside ``out`` (which a run rewrites) differ."""
    head = sh("git", "rev-parse", "HEAD").strip()
    spec = ["--", "."]
    if out.resolve().is_relative_to(ROOT):
        spec.append(f":(exclude){out.resolve().relative_to(ROOT)}")
    dirty = sh("git", "status", "--porcelain", "--untracked-files=no", *spec).strip()
    return head + ("+dirty" if dirty else "")


#: The size of the parts [s]: criterion's warm-up and samples, each bench_batch.py rate,
#: each emulator rate, each walk (and what the walks' robot config adds); the smoke's
#: (module doc).
FULL = {
    "warm_up_s": "1",
    "measure_s": "3",
    "batch_s": "3",
    "emulator_s": "3",
    "walk_s": "10",
    "config": "",
}
SMOKE = {
    "warm_up_s": "0.01",
    "measure_s": "0.01",
    "batch_s": "0.1",
    "emulator_s": "0.5",
    "walk_s": "1",
    "config": "pose_speed_rad_s = 3.0\n",
}


def sh(
    *cmd: str, cwd: Path = ROOT, timeout: float = 1800, env: dict[str, str] | None = None
) -> str:
    """Runs ``cmd`` (with ``env`` added to the environment); its stdout, or ``RuntimeError``
    with its stderr."""
    r = subprocess.run(
        cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
        env=None if env is None else {**os.environ, **env},
    )  # fmt: skip
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return r.stdout


def criterion(
    package: str, bench: str, size: dict[str, str] = FULL, home: Path | None = None
) -> dict[str, float]:
    """Runs one criterion bench (``size``'s warm-up and sample seconds: 1 s and 3 s);
    medians [ns] by bench id. With ``home``, criterion writes there (``CRITERION_HOME``), not
    under target/criterion, and the smoke's fewest samples, resamples and no plots."""
    quick = ["--sample-size", "10", "--nresamples", "1000", "--noplot"] if home else []
    sh(
        "cargo", "bench", "-q", "-p", package, "--bench", bench, "--",
        "--warm-up-time", size["warm_up_s"], "--measurement-time", size["measure_s"], *quick,
        env=None if home is None else {"CRITERION_HOME": str(home)},
    )  # fmt: skip
    out: dict[str, float] = {}
    root = TARGET / "criterion" if home is None else home
    for est in root.glob("**/new/estimates.json"):
        bench_id = str(est.parent.parent.relative_to(root))
        out[bench_id] = float(json.loads(est.read_text())["median"]["point_estimate"])
    return out


def batch_controller(size: dict[str, str] = FULL) -> dict[str, float]:
    """M leg-ticks per second of ``BatchController(1024)`` per tick length and integrator,
    each measured for ``size``'s seconds (3 s)."""
    out = {}
    seconds = size["batch_s"]
    for dt, integrator in (("0.001", "rk4"), ("0.005", "rk4"), ("0.02", "rk4"), ("0.001", "euler")):
        text = sh(
            PY, "scripts/bench_batch.py", "--dt", dt, "--seconds", seconds,
            "--integrator", integrator,
        )  # fmt: skip
        m = re.search(r"([\d.]+) M leg-ticks/s", text)
        if m is None:
            raise RuntimeError(f"bench_batch.py printed no rate: {text}")
        out[f"dt={dt} {integrator}"] = float(m.group(1))
    return out


def emulator_rate(size: dict[str, str] = FULL) -> dict[str, float]:
    """Cycles per second over the emulated bus with 2 and 4 reads per cycle, each for
    ``size``'s seconds (3 s)."""
    out = {}
    for reads in ("2", "4"):
        text = sh(
            "cargo", "run", "-q", "--release", "-p", "hexapod-emulator",
            "--example", "emulator_rate", "--", reads, size["emulator_s"],
        )  # fmt: skip
        m = re.search(r"(\d+) cycles/s .* (\d+) reads/s", text)
        if m is None:
            raise RuntimeError(f"emulator_rate printed no rate: {text}")
        out[f"{reads} reads: cycles/s"] = float(m.group(1))
        out[f"{reads} reads: reads/s"] = float(m.group(2))
    return out


def walk_on_emulator(
    tmp: Path, loop_hz: int, size: dict[str, str] = FULL
) -> tuple[dict[str, Any], Path]:
    """``hexapod walk`` for ``size``'s seconds (10 s) at ``loop_hz`` against
    ``hexapod emulate``: the summary."""
    emu = subprocess.Popen(
        [str(HEXAPOD), "emulate"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert emu.stdout is not None
        port = emu.stdout.readline().strip()
        cfg = tmp / f"robot_{loop_hz}.toml"
        cfg.write_text(f"loop_hz = {loop_hz}.0\n" + size["config"])
        log = tmp / f"walk_{loop_hz}.jsonl"
        sh(
            str(HEXAPOD), "walk", "--port", port, "--config", str(cfg),
            "--duration", size["walk_s"], "--log", str(log),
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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=ROOT / "results" / "measure", help="output folder")
    p.add_argument("--skip-sim", action="store_true", help="paper figures without MuJoCo")
    p.add_argument(
        "--smoke", action="store_true", help="every part at a tiny size, as a check (module doc)"
    )
    a = p.parse_args(argv)
    manifest = Manifest.start(seeds=[], producer="measure")
    out: Path = a.out
    out.mkdir(parents=True, exist_ok=True)
    size = SMOKE if a.smoke else FULL
    res: dict[str, Any] = {"commit": commit_id(out), "cpu_count": os.cpu_count(), "seconds": {}}

    def part(name: str, f: Any) -> None:
        t0 = time.monotonic()
        res[name] = f()
        res["seconds"][name] = round(time.monotonic() - t0, 1)
        print(f"measure: {name} done in {res['seconds'][name]} s", flush=True)

    # Relative to the repository (the commands run there): no machine path in the output.
    rel = out.resolve().relative_to(ROOT) if out.resolve().is_relative_to(ROOT) else out
    paper_args = ["-m", "hexapod_env.paper", "--out", str(rel)]
    sim = ["--smoke"] if a.smoke else [] if a.skip_sim else ["--sim"]
    part("paper", lambda: sh(PY, *paper_args, *sim).strip())
    with tempfile.TemporaryDirectory() as tmp:
        home = Path(tmp) / "criterion" if a.smoke else None
        part("tick", lambda: criterion("hexapod-core", "tick", size, home))
        part("policy", lambda: criterion("hexapod-core", "policy", size, home))
        part("packets", lambda: criterion("dynamixel", "packets", size, home))
        part("batch_controller", lambda: batch_controller(size))
        part("emulator_rate", lambda: emulator_rate(size))
        logs: dict[int, Path] = {}

        def loops() -> dict[str, Any]:
            r = {}
            for hz in (50, 100):
                r[f"{hz} Hz"], logs[hz] = walk_on_emulator(Path(tmp), hz, size)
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
    manifest.finish(out)
    print(f"wrote {out / 'measure.json'} ({sum(res['seconds'].values()):.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
