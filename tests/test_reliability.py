"""Reliability of the robot runtime under a failing bus and hostile input: the loop rate with
dropped and corrupt replies, random commands against a shadow controller, malformed
configs, stdin lines and policy files. (A port that vanishes, a failing policy, invalid and
huge stdin lines: tests/test_robot.py and rust/hexapod-cli/tests.) The larger runs are
scripts/soak.py; its figures are in scripts/soak_results.json."""

import json
from pathlib import Path

import pytest
from test_robot import emulator, read_log, walk_on

# A servo missing this many reads in a row is a fault; at 20 % dropped and 20 % corrupt
# replies a read fails after its retry 13 % of the time, so the default 5 in a row happens
# by chance about once a minute: the bus-fault runs raise the threshold.
FAULTY_BUS = "max_missed_replies = 20\n"


@pytest.mark.parametrize("seed", ["1", "2"])
def test_the_loop_holds_50_hz_under_dropped_and_corrupt_replies(tmp_path: Path, seed: str):
    with emulator(tmp_path, "--drop", "0.2", "--corrupt", "0.2", "--seed", seed) as e:
        r, log = walk_on(e, tmp_path, "8", cfg=FAULTY_BUS)
        assert r.returncode == 0, r.stderr
    lines = read_log(log)
    s = lines[-1]
    assert s["type"] == "summary"
    assert s["rate_hz"] >= 49.5, s
    assert s["overruns"] <= 0.01 * s["cycles"], s
    assert s["missed_replies"] > 100, s  # the faults were there
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    reads = [x for c in walk for x in c["reads"]]
    # Telemetry goes on: every servo's position keeps coming in.
    got = {x["id"] for x in reads if "position" in x}
    assert got == set(range(1, 19)) and len(reads) > 2 * len(walk), len(reads)
    print(json.dumps({k: s[k] for k in ("cycles", "rate_hz", "overruns", "missed_replies")}))
