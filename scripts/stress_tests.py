"""Run the tests that touch the wall clock many times in a row beside a CPU load, and record
every verdict.

    .venv/bin/python scripts/stress_tests.py [--runs 20] [--hogs 2] [--out results/stress_tests]
    .venv/bin/python scripts/stress_tests.py --runs 2 --whole   # bash scripts/test.sh, twice
    .venv/bin/python scripts/stress_tests.py --smoke --out DIR  # a check, in seconds

The load is ``--hogs`` processes that spin on the CPU for the whole run (what ``stress --cpu
N`` does), so every test shares the cores with them. The tests are those whose outcome could
depend on how fast the machine runs: the robot runtime on the emulated bus (faults mid-walk,
the walk, the reliability run, the viewer's fault), the SDK conformance, the GIL release,
and the Rust bus, watchdog, stall, servo-reset and thermal-guard walks. A run passes when
every one of them passes. The Python tests run on two workers, as the test command runs them
(``pytest -n 2``), and side by side with the Rust tests, one binary after another: every
test shares the cores with the hogs and, while the two groups overlap (the Python group ends
first), with the other group's tests. ``--whole`` runs the test command itself instead
(about twice its unloaded time each) and writes under ``OUT/whole``. Writes
``OUT/stress_tests.json`` (each run's verdict, duration, and for a failed command its last
lines and the lines that name what failed) and
``OUT/manifest.json``. It is a soak, not part of the test command. ``--smoke`` checks the
script itself: one run, no hogs (unless ``--runs``/``--hogs`` say otherwise), one fast
pytest node and one fast Rust test target (``SMOKE_PYTESTS``, ``SMOKE_RUST_TESTS``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
from hexapod_env.manifest import Manifest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: The pytest node ids that touch the wall clock.
PYTESTS = [
    "tests/test_robot_faults.py",
    "tests/test_robot_walk.py",
    "tests/test_reliability.py",
    "tests/test_view.py::test_a_fault_shows_in_the_text_log_at_its_time",
    "tests/test_dynamixel_sdk.py",
    "tests/test_bindings.py::test_batch_releases_the_gil",
]
#: The Rust test binaries that touch the wall clock: (package, test target).
RUST_TESTS = [
    ("hexapod-emulator", "bus_on_emulator"),
    ("hexapod-robot", "replay_watchdog"),
    ("hexapod-robot", "bus_stall"),
    ("hexapod-robot", "servo_resets"),
    ("hexapod-robot", "thermal_guard"),
]
#: The smoke's tests (module doc): fast ones among those above.
SMOKE_PYTESTS = ["tests/test_bindings.py::test_batch_releases_the_gil"]
SMOKE_RUST_TESTS = [("hexapod-robot", "replay_watchdog")]
#: A bound on one command, so that a hang ends the run as a failure (not a timing).
COMMAND_TIMEOUT_S = 3600.0


def _spin(stop: Any) -> None:
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x = (x * 1103515245 + 12345) & 0xFFFFFFFF


def _groups(
    whole: bool, pytests: list[str] = PYTESTS, rust_tests: list[tuple[str, str]] = RUST_TESTS
) -> list[list[list[str]]]:
    """A run's commands in groups: the groups run side by side, a group's commands one
    after the other."""
    if whole:
        return [[["bash", "scripts/test.sh"]]]
    python = sys.executable
    pytest = [python, "-m", "pytest", "-q", "-W", "error", "-p", "no:cacheprovider", "-n", "2"]
    rust = [
        ["cargo", "test", "--release", "-q", "-p", package, "--test", target]
        for package, target in rust_tests
    ]
    return [[[*pytest, *pytests]], rust]


#: The lines of a failed command's output that name what failed, wherever they are in it
#: (pytest's ``FAILED``/``ERROR`` summary, nextest's ``FAIL``, the smoke's ``error:``, the
#: test command's stage lines).
FAILURE_LINE = re.compile(
    r"^(?:FAILED |ERROR |\s*FAIL \[|error|== |smoke: |smoke \S+: FAILED|test result: FAILED)"
)


def _failure_lines(out: str, limit: int = 200) -> list[str]:
    return [line for line in out.splitlines() if FAILURE_LINE.match(line)][:limit]


def _run(cmd: list[str]) -> dict[str, Any]:
    t0 = time.monotonic()
    try:
        # One stream, in the order the command wrote it, so that the tail is its end.
        r = subprocess.run(
            cmd,
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=COMMAND_TIMEOUT_S,
        )
        code, out = r.returncode, r.stdout
    except subprocess.TimeoutExpired as e:
        code, out = -1, f"hung: no end after {e.timeout} s"
    return {
        "command": " ".join(Path(cmd[0]).name if i == 0 else c for i, c in enumerate(cmd)),
        "exit": code,
        "seconds": round(time.monotonic() - t0, 1),
        "tail": [] if code == 0 else out.strip().splitlines()[-30:],
        "failures": [] if code == 0 else _failure_lines(out),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, help="runs of every test (20; smoke 1)")
    p.add_argument("--hogs", type=int, help="CPU-spinning processes beside (2; smoke 0)")
    p.add_argument("--whole", action="store_true", help="run bash scripts/test.sh instead")
    p.add_argument(
        "--out", type=Path, default=ROOT / "results" / "stress_tests", help="output folder"
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help="a check of the script: one fast pytest node and one fast Rust test target",
    )
    a = p.parse_args(argv)
    if a.smoke and a.whole:
        p.error("--smoke runs two fast tests, --whole the test command: not both")
    if a.runs is None:
        a.runs = 1 if a.smoke else 20
    if a.hogs is None:
        a.hogs = 0 if a.smoke else 2
    if a.runs < 1 or a.hogs < 0:
        p.error(f"--runs = {a.runs} must be ≥ 1 and --hogs = {a.hogs} ≥ 0")
    pytests = SMOKE_PYTESTS if a.smoke else PYTESTS
    rust_tests = SMOKE_RUST_TESTS if a.smoke else RUST_TESTS
    manifest = Manifest.start(seeds=[], producer="stress_tests")
    # The Rust test binaries are built before the load starts, so that the runs time tests,
    # not compilation.
    if not a.whole:
        for package, target in rust_tests:
            subprocess.run(
                ["cargo", "test", "--release", "--no-run", "-q", "-p", package, "--test", target],
                cwd=ROOT,
                check=True,
            )
    out = a.out / "whole" if a.whole else a.out
    out.mkdir(parents=True, exist_ok=True)
    tests = ["bash scripts/test.sh"] if a.whole else pytests + [f"{p}::{t}" for p, t in rust_tests]
    runs: list[dict[str, Any]] = []

    def write(finished: bool) -> int:
        """Writes what has run so far (after every run, so that a run cut short still
        leaves its verdicts); returns the number passed."""
        passed = sum(r["passed"] for r in runs)
        result = {
            "whole": a.whole,
            "hogs": a.hogs,
            "runs_planned": a.runs,
            "runs_done": len(runs),
            "passed": passed,
            "finished": finished,
            "tests": tests,
            "run_results": runs,
        }
        (out / "stress_tests.json").write_text(json.dumps(result, indent=2) + "\n")
        return passed

    stop = mp.Event()
    hogs = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(a.hogs)]
    for h in hogs:
        h.start()
    try:
        for k in range(a.runs):
            t0 = time.monotonic()
            groups = _groups(a.whole, pytests, rust_tests)
            with ThreadPoolExecutor(max_workers=len(groups)) as pool:
                done = list(pool.map(lambda g: [_run(c) for c in g], groups))
            steps = [s for group in done for s in group]
            ok = all(s["exit"] == 0 for s in steps)
            seconds = round(time.monotonic() - t0, 1)
            runs.append(
                {
                    "run": k,
                    "passed": ok,
                    "seconds": seconds,
                    "load": list(os.getloadavg()),
                    "steps": steps,
                }
            )
            write(finished=False)
            manifest.finish(out)
            print(
                f"run {k + 1}/{a.runs}: {'pass' if ok else 'FAIL'} "
                f"({seconds:.0f} s, load {os.getloadavg()[0]:.1f})",
                *(line for s in steps for line in s["failures"]),
                sep="\n",
                flush=True,
            )
    finally:
        stop.set()
        for h in hogs:
            h.join(timeout=10)
    passed = write(finished=True)
    manifest.finish(out)
    print(f"{passed}/{a.runs} runs passed beside {a.hogs} CPU hogs: {out / 'stress_tests.json'}")
    return 0 if passed == a.runs else 1


if __name__ == "__main__":
    sys.exit(main())
