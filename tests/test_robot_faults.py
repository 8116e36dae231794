"""Faults of the robot runtime on the emulated AX-12A bus: an overload and its recovery,
dropped and corrupt replies, servo faults before and during a walk, a servo that falls
silent, a vanished port, and a start refused after the torque went on."""

import re
import subprocess
from pathlib import Path

import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

from robot_harness import (
    HEXAPOD,
    SYNC_WRITE,
    TEST_LATENCY_US,
    WRITE,
    config,
    emulator,
    read_log,
    start_emulator,
    torque_on_writes,
    wait_for_cycle,
    wait_for_event,
    walk_on,
)


def test_an_overload_stops_the_gait_is_reported_and_recovered(tmp_path: Path):
    with emulator(tmp_path, "--overload", "7") as e:
        r, log = walk_on(e, tmp_path, "5", latency_us=TEST_LATENCY_US)
        assert r.returncode == 3, r.stderr
        assert "servo 7 (LR coxa): overload" in r.stderr
        lines = read_log(log)
        events = [x["what"] for x in lines if x["type"] == "event"]
        assert events.index("fault") < events.index("recovered")
        cycles = [x for x in lines if x["type"] == "cycle"]
        assert cycles[-1]["phase"] == "settle"
        assert cycles[-1]["command"]["step_size"] == [0.0] * 6
        # The recovery wrote the torque limit (address 34) back to servo 7.
        writes = [p["raw"] for p in e.packets() if p["raw"][4] == WRITE and p["raw"][2] == 7]
        assert any(w[5] == 34 and (w[6] | w[7] << 8) == 1023 for w in writes)


def test_dropped_and_corrupt_replies_do_not_stop_the_loop(tmp_path: Path):
    with emulator(tmp_path, "--drop", "0.1", "--corrupt", "0.05", "--seed", "3") as e:
        # The config's default latency, not TEST_LATENCY_US: the test is the retry of a
        # dropped or corrupt reply within the cycle, which starts only if three reply
        # timeouts fit before the cycle's budget (the attempt, the wait for a late reply,
        # the retry): up to 9.9 ms into the 50 Hz cycle at 2 ms, in its first 0.9 ms only
        # (so never) at the margin's 5 ms, where each such reply is a miss.
        r, log = walk_on(e, tmp_path, "3")
        assert r.returncode == 0, r.stderr
        lines = read_log(log)
        walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
        assert len(walk) >= 140
        assert lines[-1]["missed_replies"] > 0
        reads = [x for c in walk for x in c["reads"]]
        assert any(x.get("missed") for x in reads) and sum("position" in x for x in reads) > 400


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (("--voltage", "7.5"), "servo 1 (LF coxa): voltage 7.5 V outside 9 ..= 13.5 V"),
        # 67 °C: below the servo's own 70 °C limit, above the config's 65 °C.
        (("--hot", "8:67"), "servo 8 (LR femur): temperature 67 °C above 65 °C"),
        # 75 °C: the servo's overheating alarm has already turned its torque off.
        (("--hot", "8:75"), "servo 8 (LR femur): temperature 75 °C above 65 °C"),
    ],
)
def test_a_servo_fault_before_the_start_refuses_it_before_any_torque(
    tmp_path: Path, fault: tuple[str, str], message: str
):
    with emulator(tmp_path, *fault) as e:
        r, _ = walk_on(e, tmp_path, "3", latency_us=TEST_LATENCY_US)
        assert r.returncode == 3, r.stderr
        assert f"start refused: {message}" in r.stderr
        assert torque_on_writes(e) == []
        assert not any(p["raw"][4] == SYNC_WRITE for p in e.packets())


def test_a_servo_that_overheats_mid_walk_stops_the_gait(tmp_path: Path):
    """Servo 8 turns 75 °C hot once the bus has carried 150 SYNC_WRITEs (3 s into the walk,
    however loaded the machine is): its overheating alarm bit or its temperature reading
    stops the gait, naming it."""
    with emulator(tmp_path, "--hot", "8:75@150") as e:
        r, log = walk_on(e, tmp_path, "8", latency_us=TEST_LATENCY_US)
        assert r.returncode == 3, r.stderr
        assert re.search(
            r"stopped by a fault: servo 8 \(LR femur\): "
            r"(overheating|temperature 75 °C above 65 °C)",
            r.stderr,
        ), r.stderr
        lines = read_log(log)
        whats = [x["what"] for x in lines if x["type"] == "event"]
        assert whats.index("start") < whats.index("fault") < whats.index("stop")
        assert [x for x in lines if x["type"] == "cycle"][-1]["phase"] == "settle"
        # Not "recovered" (cooling is the only cure): every torque-on write belongs to the
        # start (a write retried on a loaded machine counts twice), none to the walk.
        packets = [p["raw"] for p in e.packets()]
        first_sync = next(i for i, p in enumerate(packets) if p[4] == SYNC_WRITE)
        on = [i for i, p in enumerate(packets) if p[4] == WRITE and p[5:7] == b"\x18\x01"]
        assert {packets[i][2] for i in on} == set(range(1, 19))
        assert all(i < first_sync for i in on), (on, first_sync)


def test_a_servo_that_stops_answering_stops_the_gait_and_the_rest_settle(tmp_path: Path):
    """Servo 8 answers the start and then falls silent (the emulator mutes it once the bus
    has carried 150 SYNC_WRITEs): the gait stops with the servo named, the others settle in
    stance."""
    with emulator(tmp_path, "--mute", "8@150") as e:
        r, log = walk_on(e, tmp_path, "8", latency_us=TEST_LATENCY_US)
        assert r.returncode == 3, r.stderr
        assert "stopped by a fault: servo 8 (LR femur): no reply to" in r.stderr
        lines = read_log(log)
        events = [(x["what"], x["detail"]) for x in lines if x["type"] == "event"]
        whats = [w for w, _ in events]
        assert whats.index("start") < whats.index("fault") < whats.index("stop")
        assert ("stop", "holding in stance after the fault") in events
        times = [x["t"] for x in lines if x["type"] in ("event", "cycle")]
        assert times == sorted(times), "one time axis for events and cycles"
        cycles = [x for x in lines if x["type"] == "cycle"]
        assert cycles[-1]["phase"] == "settle"
        assert cycles[-1]["command"]["step_size"] == [0.0] * 6
        # Torque on for every servo at the start only (a write retried on a loaded machine
        # counts twice), none after the fault.
        packets = [p["raw"] for p in e.packets()]
        first_sync = next(i for i, p in enumerate(packets) if p[4] == SYNC_WRITE)
        on = [i for i, p in enumerate(packets) if p[4] == WRITE and p[5:7] == b"\x18\x01"]
        assert {packets[i][2] for i in on} == set(range(1, 19))
        assert all(i < first_sync for i in on), (on, first_sync)


def test_a_vanished_port_logs_a_fault_and_the_summary_and_exits_4(tmp_path: Path):
    """The emulator is killed mid-walk: the runtime logs a fault and the summary and exits
    with code 4; the servos, which nothing can reach, hold their last goal."""
    e = start_emulator(tmp_path)
    log = tmp_path / "tele.jsonl"
    cfg = str(config(tmp_path, latency_us=TEST_LATENCY_US))
    args = ["--port", e.path, "--config", cfg, "--duration", "30"]
    p = subprocess.Popen(
        [str(HEXAPOD), "walk", *args, "--log", str(log)], stderr=subprocess.PIPE, text=True
    )
    try:
        wait_for_event(log, "in stance")
        wait_for_cycle(log, lambda c: c["phase"] == "walk" and c["i"] > 10, "cycle 11")
    finally:
        e.proc.kill()
        e.proc.communicate(timeout=10)
    _, err = p.communicate(timeout=20)
    assert p.returncode == 4, err
    assert "bus lost" in err and "the servos hold their last goal" in err
    lines = read_log(log)
    assert lines[-1]["type"] == "summary" and lines[-1]["cycles"] > 10
    events = [(x["what"], x["detail"]) for x in lines if x["type"] == "event"]
    assert events[-2][0] == "fault" and "the loop cannot go on" in events[-2][1], events
    assert events[-1] == ("stop", "bus lost: the servos hold their last goal")


def test_a_start_refused_after_torque_on_switches_the_torque_off_again(tmp_path: Path):
    """Servo 10 stops confirming writes (status return level 1): the torque-on sequence fails
    there, after servos 1-9 took their torque; the start switches every torque off again."""
    with emulator(tmp_path) as e:
        port = PortHandler(e.path)
        handler = PacketHandler(1.0)
        assert port.openPort() and port.setBaudRate(1_000_000)
        try:
            handler.write1ByteTxOnly(port, 10, 16, 1)  # Status Return Level 1: READs only
        finally:
            port.closePort()
        r, log = walk_on(e, tmp_path, "3", latency_us=TEST_LATENCY_US)
        assert r.returncode == 1, r.stderr
        assert "torque off after a refused start" in r.stderr, r.stderr
        assert torque_on_writes(e), "the torque was switched on first"
        assert not any(p["raw"][4] == SYNC_WRITE for p in e.packets())
        assert port.openPort() and port.setBaudRate(1_000_000)
        try:
            torque = [handler.read1ByteTxRx(port, i, 24) for i in range(1, 19)]
        finally:
            port.closePort()
        assert [(v, comm) for v, comm, _ in torque] == [(0, COMM_SUCCESS)] * 18
        events = [x["what"] for x in read_log(log) if x["type"] == "event"]
        assert events[-1] == "torque"
