"""`hexapod sysid` on the emulator's ground-truth servos and the fit of its log
(`python -m hexapod_env.sysid`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexapod_env.envs.servo_model import SimServoParams
from hexapod_env.sysid import fit, main, read_sysid_log, summary
from robot_harness import HEXAPOD, config, emulator, hexapod, read_log

TRUTH = "supply_voltage_v = 11.1\ncoulomb_nm = 0.05\nstatic_nm = 0.07\nbacklash_rad = 0.01\n"


def sysid(tmp_path: Path, *faults: str, legs: str = "LF") -> tuple[int, Path, str]:
    truth = tmp_path / "truth.toml"
    truth.write_text(TRUTH)
    log = tmp_path / "sysid.jsonl"
    with emulator(tmp_path, "--truth", str(truth), *faults) as e:
        args = [
            "--port",
            e.path,
            "--config",
            str(config(tmp_path, "loop_hz = 50.0\nmax_missed_replies = 100\n")),
        ]
        r = hexapod(
            "sysid", *args, "--legs", legs, "--chirp-s", "3", "--steps", "4",
            "--max-speed", "6", "--log", str(log),
        )  # fmt: skip
    return r.returncode, log, r.stderr


def test_the_excitation_is_bounded_and_its_fit_reduces_the_error(tmp_path: Path):
    code, log, err = sysid(tmp_path)
    assert code == 0, err
    lines = read_log(log)
    cycles = [c for c in lines if c.get("type") == "cycle" and c["phase"] == "sysid"]
    goals = np.array([c["goals"] for c in cycles])
    # Only leg LF's joints move, by at most the amplitude (12°, 41 ticks) about the base pose,
    # never faster than the speed limit (6 rad/s = 516 units).
    span = goals[:, :, 0].max(axis=0) - goals[:, :, 0].min(axis=0)
    assert (span[:3] >= 60).all() and (span[3:] == 0).all(), span
    assert goals[:, :, 1].max() <= 517
    assert all(r["id"] in (1, 2, 3) and "t" in r for c in cycles for r in c["reads"])
    data = read_sysid_log(log)
    r = fit(data, max_evaluations=6)
    assert summary(r.after)["p95"] < summary(r.before)["p95"]
    out = tmp_path / "servo.toml"
    assert main([str(log), "--out", str(out), "--max-evaluations", "3"]) == 0
    assert isinstance(SimServoParams.load(out), SimServoParams)


def test_a_fault_stops_the_excitation(tmp_path: Path):
    code, log, err = sysid(tmp_path, "--overload", "2")
    assert code == 3, err
    assert "servo 2" in err and "overload" in err.lower()
    events = [x["what"] for x in read_log(log) if x.get("type") == "event"]
    assert "fault" in events


def test_bad_flags_move_nothing(tmp_path: Path):
    if not HEXAPOD.exists():
        pytest.fail(f"{HEXAPOD} missing")
    r = hexapod("sysid", "--port", "/dev/null", "--amplitude-deg", "40", "--log", "x.jsonl")
    assert r.returncode == 1
    assert "amplitude_deg = 40 is out of range: allowed 1 ..= 25" in r.stderr
    r = hexapod("sysid", "--port", "/dev/null", "--legs", "XX", "--log", "x.jsonl")
    assert '--legs: "XX" is not a leg' in r.stderr
