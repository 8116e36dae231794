"""The heat soak of the robot runtime's thermal guard against the emulated bus with the
ground truth's thermal model (``hexapod emulate --truth FILE --thermal``), in real time:
two walks of the default command (tripod, 4 cm steps, 3 cm high, 1 Hz), one with
``thermal_guard = false`` and one with the guard (the default config), each at most
``--walk-s`` seconds (default 600). Passes when the unguarded walk stops at
``max_temperature_c`` (a temperature fault, exit code 3) and the guarded one walks the whole
time with 0 thermal shutdowns (overheating alarms in the emulator) and every temperature read
below the limit. Writes OUT/soak_heat.json and its manifest (OUT: ``--out``, default
results/soak_heat).

``.venv/bin/python scripts/soak_heat.py [--walk-s 600] [--heat-scale 20] [--out DIR]``
(after ``cargo build --release -p hexapod-cli``); about twice ``--walk-s`` in all. A quick
check of the script itself: ``--walk-s 25 --time-scale 30 --hexapod target/debug/hexapod``
(the model 30 times faster; it writes the same file), or ``--smoke``: ``--walk-s 3
--time-scale 100`` (about 12 s; flags given still win).

The servos on the emulator's stand carry no body weight: ``--heat-scale 20`` (the copper
loss of the stand's walk × 20, about 3.8 W for a femur, a standing robot's load) makes the
femurs settle near 120 °C without the guard, past the 65 °C limit after about 3 minutes with
the model's 300 s time constant (rust/hexapod-emulator/src/truth/thermal.rs). The test
command runs a sped-up version (rust/hexapod-robot/tests/thermal_guard.rs).
"""

from __future__ import annotations

import argparse
import json
import re
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "target" / "release" / "hexapod"
OUT = Path(__file__).resolve().parent.parent / "results" / "soak_heat"
MAX_TEMPERATURE_C = 65.0
#: The smoke's walk length [s] and thermal time scale (module doc).
SMOKE_WALK_S, SMOKE_TIME_SCALE = 3.0, 100.0
THERMAL = re.compile(r"thermal: (\d+) overheating alarms, hottest servo (\d+) at ([-\d.]+) °C")


def walk(tmp: Path, name: str, guard: bool, a: argparse.Namespace) -> dict[str, Any]:
    truth = tmp / "truth.toml"
    truth.write_text("")
    hexapod, walk_s = str(a.hexapod), a.walk_s
    emu = subprocess.Popen(
        [hexapod, "emulate", "--truth", str(truth), "--thermal"]
        + ["--heat-scale", str(a.heat_scale), "--thermal-time-scale", str(a.time_scale)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert emu.stdout is not None
    port = emu.stdout.readline().strip()
    cfg, log = tmp / f"{name}.toml", tmp / f"{name}.jsonl"
    cfg.write_text(f"thermal_guard = {'true' if guard else 'false'}\n")
    t0 = time.monotonic()
    try:
        r = subprocess.run(
            [hexapod, "walk", "--port", port, "--config", str(cfg)]
            + ["--duration", str(walk_s), "--log", str(log)],
            capture_output=True,
            text=True,
            timeout=walk_s + 120,
        )
    finally:
        emu.send_signal(signal.SIGINT)
        _, emu_err = emu.communicate(timeout=30)
    wall_s = time.monotonic() - t0
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    events = [x for x in lines if x["type"] == "event"]
    temps = [
        rd["temperature"]
        for x in lines
        if x["type"] == "cycle"
        for rd in x.get("reads", [])
        if "temperature" in rd
    ]
    walk_t = [x["t"] for x in lines if x["type"] == "cycle" and x["phase"] == "walk"]
    m = THERMAL.search(emu_err)
    return {
        "thermal_guard": guard,
        "exit_code": r.returncode,
        "wall_s": round(wall_s, 1),
        "walked_s": round(walk_t[-1] - walk_t[0], 1) if walk_t else 0.0,
        "faults": [e["detail"] for e in events if e["what"] == "fault"],
        "derate_events": sum(e["what"] == "derate" for e in events),
        "restore_events": sum(e["what"] == "restore" for e in events),
        "max_temperature_read_c": max(temps, default=None),
        "thermal_shutdowns": int(m.group(1)) if m else None,
        "hottest_servo": int(m.group(2)) if m else None,
        "hottest_truth_c": float(m.group(3)) if m else None,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--walk-s", type=float, help="longest length of each walk [s] (600; smoke 3)")
    ap.add_argument(
        "--heat-scale", type=float, default=20.0, help="the emulator's copper loss × this"
    )
    ap.add_argument(
        "--time-scale",
        type=float,
        help="the thermal model this many times faster, only for a quick check (1; smoke 100)",
    )
    ap.add_argument("--hexapod", type=Path, default=HEXAPOD, help="the hexapod binary")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder")
    ap.add_argument(
        "--smoke",
        action="store_true",
        help="a check of the script in about 12 s: --walk-s 3 --time-scale 100 unless given",
    )
    a = ap.parse_args(argv)
    if a.walk_s is None:
        a.walk_s = SMOKE_WALK_S if a.smoke else 600.0
    if a.time_scale is None:
        a.time_scale = SMOKE_TIME_SCALE if a.smoke else 1.0
    from hexapod_env.manifest import Manifest

    m = Manifest.start(seeds=[], producer="soak_heat")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        off = walk(tmp, "unguarded", False, a)
        on = walk(tmp, "guarded", True, a)
    unguarded_stops = off["exit_code"] == 3 and any("temperature" in f for f in off["faults"])
    guarded_walks = (
        on["exit_code"] == 0
        and not on["faults"]
        and on["thermal_shutdowns"] == 0
        and on["max_temperature_read_c"] is not None
        and on["max_temperature_read_c"] <= MAX_TEMPERATURE_C
    )
    result = {
        "walk_s": a.walk_s,
        "heat_scale": a.heat_scale,
        "time_scale": a.time_scale,
        "unguarded": off,
        "guarded": on,
        "unguarded_stops_at_the_limit": unguarded_stops,
        "guarded_keeps_walking": guarded_walks,
        "passed": unguarded_stops and guarded_walks,
    }
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "soak_heat.json").write_text(json.dumps(result, indent=2) + "\n")
    m.finish(a.out)
    print(json.dumps(result, indent=2))
    # A smoke checks that the producer runs; its verdict at that size depends on the load.
    raise SystemExit(0 if result["passed"] or a.smoke else 1)


if __name__ == "__main__":
    main()
