"""Soak and benchmark runs of the robot runtime, larger than the test command's, against the
emulated AX-12A bus; writes their figures to OUT/soak.json and the run's manifest to
OUT/manifest.json (OUT: ``--out``, default results/soak).

``.venv/bin/python scripts/soak.py [--repeats 3] [--walk-s 10] [--soak-s 120]
[--warm-up-s 20] [--commands 1000000] [--out results/soak] [--smoke]`` (after
``cargo build --release -p hexapod-cli``):

- loop rate at 50 Hz with no bus faults, ``--drop 0.2`` and ``--drop 0.2 --corrupt 0.2``
  (``--walk-s`` walks, each repeated; the medians and every run);
- the replay watchdog's latency (rust/hexapod-robot/tests/replay_watchdog.rs);
- ``--commands`` (10^6) random stdin lines against the shadow controller
  (rust/hexapod-robot/tests/random_commands.rs);
- a ``--soak-s`` walk with stdin commands every 0.1 s, sampling the walking process's
  resident set every second: its growth after the ``--warm-up-s`` warm-up.

Speed figures depend on the machine's load: they are medians of repeats. ``--smoke`` is a
check of the script in seconds (its figures mean nothing): one repeat of 1 s walks, 1000
random lines, a 2.5 s soak with a 0.5 s warm-up, unless the flags say otherwise, and the
robot config's fastest move to the stance (``pose_speed_rad_s = 3``) to start sooner.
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
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from hexapod_env.manifest import Manifest

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "target" / "release" / "hexapod"
OUT = ROOT / "results" / "soak"


@dataclass(frozen=True)
class Size:
    """How large a run is (the flags of the same names)."""

    #: Walks per bus-fault setting, and each one's length [s].
    repeats: int
    walk_s: float
    #: Random stdin lines against the shadow controller.
    commands: int
    #: The soak walk's length and its warm-up before the RSS counts [s].
    soak_s: float
    warm_up_s: float


#: The full run's sizes and the smoke's (module doc).
FULL = Size(repeats=3, walk_s=10.0, commands=1_000_000, soak_s=120.0, warm_up_s=20.0)
SMOKE = Size(repeats=1, walk_s=1.0, commands=1000, soak_s=2.5, warm_up_s=0.5)

# Bus-fault runs: a read fails after its retry 13 % of the time at 20 % drop + 20 % corrupt,
# so the default 5 misses in a row happen by chance about once a minute.
CONFIG = "latency_us = 2000\nmax_missed_replies = 20\n"
#: Added to CONFIG in the smoke (module doc).
SMOKE_CONFIG = "pose_speed_rad_s = 3.0\n"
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


def loop_rate(
    tmp: Path, faults: list[str], seed: int, walk_s: float, config: str = CONFIG
) -> dict[str, Any]:
    emu, port = emulator(*faults, "--seed", str(seed))
    cfg, log = tmp / "robot.toml", tmp / "walk.jsonl"
    cfg.write_text(config)
    try:
        r = subprocess.run(
            [str(HEXAPOD), "walk", "--port", port, "--config", str(cfg)]
            + ["--duration", f"{walk_s:g}", "--log", str(log)],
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


def soak(tmp: Path, seconds: float, warm_up_s: float, config: str = CONFIG) -> dict[str, Any]:
    emu, port = emulator("--drop", "0.05", "--corrupt", "0.05")
    cfg, log = tmp / "robot.toml", tmp / "soak.jsonl"
    cfg.write_text(config)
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
    warm = [r for t, r in samples if t >= warm_up_s]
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
    a = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    a.add_argument("--repeats", type=int, help="walks per bus-fault setting (3; smoke 1)")
    a.add_argument("--walk-s", type=float, help="length of each of those walks [s] (10; smoke 1)")
    a.add_argument("--soak-s", type=float, help="length of the soak walk [s] (120; smoke 2.5)")
    a.add_argument(
        "--warm-up-s",
        type=float,
        help="the soak's warm-up before its RSS counts [s] (20; smoke 0.5)",
    )
    a.add_argument("--commands", type=int, help="random stdin lines (10^6; smoke 1000)")
    a.add_argument("--out", type=Path, default=OUT, help="output folder (results/soak)")
    a.add_argument("--smoke", action="store_true", help="the smoke's sizes (module doc)")
    args = a.parse_args(argv)
    given = {f.name: getattr(args, f.name) for f in fields(Size)}
    size = replace(
        SMOKE if args.smoke else FULL, **{k: v for k, v in given.items() if v is not None}
    )
    if size.soak_s <= size.warm_up_s + 1.0:
        a.error("--soak-s must exceed --warm-up-s by more than 1 s (one RSS sample a second)")
    if not HEXAPOD.exists():
        print(f"{HEXAPOD} missing: cargo build --release -p hexapod-cli", file=sys.stderr)
        return 2
    seeds = list(range(1, size.repeats + 1))
    config = CONFIG + (SMOKE_CONFIG if args.smoke else "")
    manifest = Manifest.start(seeds=seeds, producer="soak")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    results: dict[str, Any] = {
        "machine": f"{os.cpu_count()} cores, load average {load} at the start; medians of repeats"
    }
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        rates: dict[str, Any] = {}
        for name, faults in FAULTS.items():
            runs = [loop_rate(tmp, faults, seed, size.walk_s, config) for seed in seeds]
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
            "random_commands", {"HEXAPOD_RANDOM_COMMANDS": str(size.commands)}
        )
        print("commands", json.dumps(results["random_commands"]), flush=True)
        results["soak"] = soak(tmp, size.soak_s, size.warm_up_s, config)
        print("soak", json.dumps(results["soak"]), flush=True)
    out: Path = args.out
    manifest.publish(out, "soak", results)
    print(f"written {out / 'soak.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
