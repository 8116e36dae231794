"""Soak and benchmark runs of the robot runtime, larger than the test command's, against the
emulated AX-12A bus; writes their figures to results/soak/soak.json.

``.venv/bin/python scripts/soak.py [--repeats 3] [--soak-s 120] [--commands 1000000]``
(after ``cargo build --release -p hexapod-cli``):

- loop rate at 50 Hz with no bus faults, ``--drop 0.2`` and ``--drop 0.2 --corrupt 0.2``
  (10 s walks, each repeated; the medians and every run);
- the replay watchdog's latency (rust/hexapod-robot/tests/replay_watchdog.rs);
- 10^6 random stdin lines against the shadow controller
  (rust/hexapod-robot/tests/random_commands.rs);
- a ``--soak-s`` walk with stdin commands every 0.1 s, sampling the walking process's
  resident set every second: its growth after a 20 s warm-up.

Speed figures depend on the machine's load: they are medians of repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "target" / "release" / "hexapod"
OUT = Path(__file__).resolve().parents[1] / "results" / "soak" / "soak.json"
WALK_S = "10"
WARM_UP_S = 20.0
# Bus-fault runs: a read fails after its retry 13 % of the time at 20 % drop + 20 % corrupt,
# so the default 5 misses in a row happen by chance about once a minute.
CONFIG = "latency_us = 2000\nmax_missed_replies = 20\n"
FAULTS = {
    "none": [],
    "drop 0.2": ["--drop", "0.2"],
    "drop 0.2, corrupt 0.2": ["--drop", "0.2", "--corrupt", "0.2"],
}


def emulator(*faults: str) -> tuple[subprocess.Popen[str], str]:
    p = subprocess.Popen(
        [str(HEXAPOD), "emulate", *faults],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert p.stdout is not None
    return p, p.stdout.readline().strip()


def stop(p: subprocess.Popen[str]) -> None:
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=10)


def summary(log: Path) -> dict[str, Any]:
    last = json.loads(log.read_text().splitlines()[-1])
    assert last["type"] == "summary", last
    return last


def loop_rate(tmp: Path, faults: list[str], seed: int) -> dict[str, Any]:
    emu, port = emulator(*faults, "--seed", str(seed))
    cfg, log = tmp / "robot.toml", tmp / "walk.jsonl"
    cfg.write_text(CONFIG)
    try:
        r = subprocess.run(
            [str(HEXAPOD), "walk", "--port", port, "--config", str(cfg), "--duration", WALK_S]
            + ["--log", str(log)],
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        stop(emu)
    if r.returncode != 0:
        raise RuntimeError(r.stderr)
    s = summary(log)
    return {k: s[k] for k in ("cycles", "rate_hz", "overruns", "jitter_max_us", "missed_replies")}


def cargo_test(test: str, env: dict[str, str] | None = None) -> dict[str, Any]:
    r = subprocess.run(
        ["cargo", "test", "--release", "-q", "-p", "hexapod-robot", "--test", test]
        + ["--", "--nocapture"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        timeout=1800,
    )
    if r.returncode != 0:
        raise RuntimeError(r.stdout + r.stderr)
    line = next(x for x in r.stdout.splitlines() if x.startswith("{"))
    return json.loads(line)


def rss_kib(pid: int) -> int:
    status = Path(f"/proc/{pid}/status").read_text()
    m = re.search(r"VmRSS:\s+(\d+) kB", status)
    assert m is not None
    return int(m.group(1))


def soak(tmp: Path, seconds: float) -> dict[str, Any]:
    emu, port = emulator("--drop", "0.05", "--corrupt", "0.05")
    cfg, log = tmp / "robot.toml", tmp / "soak.jsonl"
    cfg.write_text(CONFIG)
    p = subprocess.Popen(
        [str(HEXAPOD), "walk", "--port", port, "--config", str(cfg), "--stdin"]
        + ["--log", str(log)],
        stdin=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert p.stdin is not None
    samples: list[tuple[float, int]] = []
    t0 = time.monotonic()
    k = 0
    try:
        while (t := time.monotonic() - t0) < seconds:
            k += 1
            p.stdin.write(
                f"step_size={0.02 + 0.02 * (k % 3):.2f} frequency={0.8 + 0.1 * (k % 5):.1f}\n"
            )
            if k % 50 == 0:
                p.stdin.write("step_size=9\n")  # refused: out of range
            p.stdin.flush()
            if k % 10 == 0:
                samples.append((t, rss_kib(p.pid)))
            time.sleep(0.1)
        p.stdin.write("stop\n")
        p.stdin.flush()
        p.communicate(timeout=30)
    finally:
        stop(emu)
    warm = [r for t, r in samples if t >= WARM_UP_S]
    s = summary(log)
    return {
        "seconds": seconds,
        "stdin_lines": k,
        "rss_kib_after_warm_up": warm[0],
        "rss_kib_end": warm[-1],
        "rss_kib_max_after_warm_up": max(warm),
        "rss_growth_percent": 100.0 * (max(warm) - warm[0]) / warm[0],
        "rate_hz": s["rate_hz"],
        "overruns": s["overruns"],
        "cycles": s["cycles"],
        "exit_code": p.returncode,
    }


def main(argv: list[str] | None = None) -> int:
    a = argparse.ArgumentParser(description=__doc__)
    a.add_argument("--repeats", type=int, default=3)
    a.add_argument("--soak-s", type=float, default=120.0)
    a.add_argument("--commands", type=int, default=1_000_000)
    args = a.parse_args(argv)
    if not HEXAPOD.exists():
        print(f"{HEXAPOD} missing: cargo build --release -p hexapod-cli", file=sys.stderr)
        return 2
    results: dict[str, Any] = {"machine": "2 cores shared with other jobs; medians of repeats"}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        rates: dict[str, Any] = {}
        for name, faults in FAULTS.items():
            runs = [loop_rate(tmp, faults, seed) for seed in range(1, args.repeats + 1)]
            rates[name] = {
                "median_rate_hz": statistics.median(r["rate_hz"] for r in runs),
                "median_overrun_percent": statistics.median(
                    100.0 * r["overruns"] / r["cycles"] for r in runs
                ),
                "runs": runs,
            }
            print(name, json.dumps(rates[name]), flush=True)
        results["loop_rate_50hz_10s_walks"] = rates
        results["replay_watchdog"] = cargo_test("replay_watchdog")
        print("watchdog", json.dumps(results["replay_watchdog"]), flush=True)
        results["random_commands"] = cargo_test(
            "random_commands", {"HEXAPOD_RANDOM_COMMANDS": str(args.commands)}
        )
        print("commands", json.dumps(results["random_commands"]), flush=True)
        results["soak"] = soak(tmp, args.soak_s)
        print("soak", json.dumps(results["soak"]), flush=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(f"written {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
