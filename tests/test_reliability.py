"""Reliability of the robot runtime under a failing bus and hostile input: the loop going on
with dropped and corrupt replies, malformed configs and policy files. The rest of the suite:
random commands against a shadow controller (rust/hexapod-robot/tests/random_commands.rs),
a failing policy (rust/hexapod-robot/tests/replay_watchdog.rs), a port that vanishes,
invalid and huge stdin lines and a refused start (tests/test_robot_walk.py,
tests/test_robot_faults.py). The larger runs
are scripts/soak.py; its figures are in results/soak/soak.json."""

import json
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from robot_harness import HEXAPOD, config, emulator, policy_file, read_log, walk_on

# A servo missing this many reads in a row is a fault; at 20 % dropped and 20 % corrupt
# replies a read fails after its retry 13 % of the time, so the default 5 in a row happens
# by chance about once a minute: the bus-fault runs raise the threshold.
FAULTY_BUS = "max_missed_replies = 20\n"


@pytest.mark.parametrize("seed", ["1", "2"])
def test_the_loop_goes_on_under_dropped_and_corrupt_replies(tmp_path: Path, seed: str):
    with emulator(tmp_path, "--drop", "0.2", "--corrupt", "0.2", "--seed", seed) as e:
        r, log = walk_on(e, tmp_path, "8", cfg=FAULTY_BUS)
        assert r.returncode == 0, r.stderr
    lines = read_log(log)
    s = lines[-1]
    assert s["type"] == "summary"
    # No timing here: the rate and the overruns on a faulty bus are figures of the soak
    # benchmark (scripts/soak.py), since a loaded machine must not fail the suite. The walk
    # ends normally (exit 0 above) with its summary, and the faults were there.
    assert s["missed_replies"] > 100, s
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    reads = [x for c in walk for x in c["reads"]]
    # Telemetry goes on: every servo's position keeps coming in.
    got = {x["id"] for x in reads if "position" in x}
    assert got == set(range(1, 19)) and len(reads) > 2 * len(walk), len(reads)
    print(json.dumps({k: s[k] for k in ("cycles", "rate_hz", "overruns", "missed_replies")}))


def replay_refusal(pol: Path, tmp_path: Path) -> str:
    """`hexapod replay` of `pol` (port /dev/null, never reached): exit 1; its message."""
    r = subprocess.run(
        [str(HEXAPOD), "replay", "--policy", str(pol), "--port", "/dev/null"]
        + ["--config", str(config(tmp_path))],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 1, r.stderr
    assert "panicked" not in r.stderr
    return r.stderr


SHARED = '[action]\nmode = "shared"\n'


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("[action]\nmode = 5\n", "policy pipeline_spec: malformed TOML"),
        (
            "[action]\nmode = 'both'\n",
            "unknown variant `both`, expected one of `per_leg`, `shared`, `per_leg_posture`",
        ),
        ("[timings]\nticks_per_step = 0\n", "timings.ticks_per_step = 0 is out of range"),
        ("[timings]\nticks_per_step = 1000000000\n", "ticks_per_step = 1000000000 is out of"),
        (
            "[timings]\ncontrol_dt_s = 0.01\nsubsteps = 4\n",
            "trained at timings.control_dt_s = 0.01;",
        ),
        (
            SHARED + "step_size_range_m = [0.0, 10.0]\n",
            "action.step_size_range_m[1] = 10 is out of",
        ),
        (SHARED + "step_size_range_m = [0.05, 0.01]\n", "action.step_size_range_m[1] = 0.01"),
        (SHARED + "step_height_range_m = [0.0, 1.0]\n", "action.step_height_range_m[1] = 1 is"),
        (SHARED + "frequency_range_hz = [0.0, 2.0]\n", "action.frequency_range_hz[0] = 0 is out"),
        (SHARED + "frequency_range_hz = [1.0]\n", "expected a tuple of size 2"),
        (SHARED + "gait_hysteresis = -0.1\n", "action.gait_hysteresis = -0.1 is out of range"),
        ('use_imu = "yes"\n' + SHARED, 'invalid type: string "yes", expected a boolean'),
        ("use_imu = true\n" + SHARED, "trained with use_imu = true: the robot runtime has no IMU"),
        ("bogus = 1\n", "unknown field `bogus`"),
        ("not toml [[[", "policy pipeline_spec: malformed TOML"),
    ],
)
def test_policy_specs_the_robot_cannot_run_are_refused_naming_the_field(
    tmp_path: Path, spec: str, message: str
):
    pol = policy_file(tmp_path / "p.safetensors", spec=spec)
    assert message in replay_refusal(pol, tmp_path)


def test_files_without_end_are_refused_at_a_size_limit_not_read_until_memory_runs_out(
    tmp_path: Path,
):
    assert "cannot read /dev/zero: larger than 268435456 bytes" in replay_refusal(
        Path("/dev/zero"), tmp_path
    )
    r = subprocess.run(
        [str(HEXAPOD), "walk", "--config", "/dev/zero", "--port", "/dev/null"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 1 and "config: cannot read /dev/zero: larger than" in r.stderr


def test_damaged_and_non_finite_policy_files_are_refused(tmp_path: Path):
    good = policy_file(tmp_path / "good.safetensors").read_bytes()
    n = 8 + struct.unpack("<Q", good[:8])[0]
    rng = np.random.default_rng(0)
    # Every one of 30 flipped data bytes is caught by the checksum.
    for k in rng.choice(np.arange(n, len(good)), 30, replace=False):
        bad = bytearray(good)
        bad[k] ^= 1 << int(rng.integers(8))
        p = tmp_path / "bad.safetensors"
        p.write_bytes(bytes(bad))
        assert "the file is damaged" in replay_refusal(p, tmp_path)
    # A truncated file, garbage, and an empty file.
    for data in (good[: len(good) // 2], b"garbage", b""):
        p = tmp_path / "bad.safetensors"
        p.write_bytes(data)
        assert "not a safetensors file" in replay_refusal(p, tmp_path)
    # NaN in the statistics, written with a valid checksum.
    from safetensors.numpy import load

    from train.export import policy_bytes

    tensors = load(good)
    meta = json.loads(good[8:n])["__metadata__"]
    meta.pop("data_crc32")
    tensors["obs_mean"][3] = np.nan
    p = tmp_path / "nan.safetensors"
    p.write_bytes(policy_bytes(tensors, meta))
    assert "obs_mean holds NaN" in replay_refusal(p, tmp_path)


MALFORMED_CONFIGS = [
    "loop_hz = nan",
    "loop_hz = inf",
    "loop_hz = -50.0",
    "loop_hz = 0.0",
    "loop_hz = 'fifty'",
    "baud = -1",
    "baud = 1e99",
    "retries = 4294967296",
    "watchdog_s = 0",
    "watchdog_s = nan",
    "voltage_range_v = [9.0, 13.5, 14.0]",
    "voltage_range_v = [13.5, 9.0]",
    "voltage_range_v = 12.0",
    "stop = 'drop'",
    "unknown = 1",
    "[geometry]\nmount_angles_rad = [0, 1, 2, 3, 4, 5, 6]",
    "[geometry]\nfemur_m = -1.0",
    "[geometry]\njoint_limits_rad = [[-1.0, 1.0, 2.0], [-1.0, 1.0], [-2.0, 0.3]]",
    "[servos]\njoints = []",
    "[servos]\njoints = 5",
    "[[servos.joints]]\nid = 300",
    "sit_height_m = 1.0",
    "max_missed_replies = 0",
    "health_every = 0",
    "latency_us = -5",
    # A telemetry read must fit one cycle: 7.56 ms at the default 50 Hz.
    "latency_us = 7561",
    "loop_hz = 200.0",
    "= 5",
    "loop_hz = 50.0\nloop_hz = 60.0",
    "[geometry\n",
    "\x00\x01\x02",
    "loop_hz = 50.0 # ok\n" + "x" * 100_000,
]


@pytest.mark.parametrize("text", MALFORMED_CONFIGS)
def test_malformed_configs_are_refused_without_a_panic(tmp_path: Path, text: str):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    r = subprocess.run(
        [str(HEXAPOD), "walk", "--config", str(bad), "--port", "/dev/null"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 1, r.stderr
    assert r.stderr.startswith("hexapod: config"), r.stderr
    assert "panicked" not in r.stderr and len(r.stderr) < 2000, r.stderr
