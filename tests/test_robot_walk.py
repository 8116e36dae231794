"""`hexapod walk | pose | scan` against the emulated AX-12A bus: the recorded start, loop and
stop sequences, byte-for-byte parity of the servo goals with the simulation's core, the
watchdog, SIGINT and SIGTERM, stdin commands, the telemetry log and its replay in MuJoCo."""

import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

from hexapod_env.core import Controller
from robot_harness import (
    HEXAPOD,
    READ,
    SYNC_WRITE,
    TEST_LATENCY_US,
    UNTIMED_LATENCY_US,
    UNTIMED_LOOP_HZ,
    WRITE,
    Emu,
    config,
    emulator,
    goal_limits,
    hexapod,
    peak_rss_kib,
    read_log,
    sync_goals,
    wait_for_cycle,
    wait_for_event,
    walk_on,
    walk_stdin,
    walking_with_step_size,
)


def test_walk_records_the_start_loop_and_stop_sequences(emu: Emu, tmp_path: Path):
    r, log = walk_on(
        emu, tmp_path, "3", "--step-size", "0.05", "--gait", "wave", latency_us=TEST_LATENCY_US
    )
    assert r.returncode == 0, r.stderr
    pk = emu.packets()
    # Start: before anything is written, the present position of every servo is read
    # (a missed reply is retried); then the torque is enabled on all 18; then one slow
    # SYNC_WRITE moves to the stance.
    first_write = next(i for i, p in enumerate(pk) if p["raw"][4] in (WRITE, SYNC_WRITE))
    before = pk[:first_write]
    # Present positions (36) and the health block (42: voltage, temperature) only.
    assert all(p["raw"][4] == READ and p["raw"][5] in (36, 42) for p in before)
    assert {p["raw"][2] for p in before} == set(range(1, 19))
    first_sync = next(i for i, p in enumerate(pk) if p["raw"][4] == SYNC_WRITE)
    torque = [p for p in pk[first_write:first_sync] if p["raw"][4] == WRITE]
    assert all(p["raw"][5] == 24 and p["raw"][6] == 1 for p in torque)
    assert {p["raw"][2] for p in torque} == set(range(1, 19))
    syncs = [p for p in pk if p["raw"][4] == SYNC_WRITE]
    pose = sync_goals(syncs[0])
    pose_speed_units = 0.8 / (0.111 * 2 * np.pi / 60)
    assert max(s for _, s in pose.values()) <= np.ceil(pose_speed_units) + 1
    # The loop: one SYNC_WRITE per cycle at 50 Hz, every goal inside the joint limits.
    cycle = syncs[1:]
    times = np.array([p["t"] for p in cycle])
    rate = (len(times) - 1) / (times[-1] - times[0])
    assert 45 < rate < 52, rate  # 50 Hz; a loaded test machine may overrun a few cycles
    lim = goal_limits()
    for p in cycle:
        for sid, (pos, speed) in sync_goals(p).items():
            lo, hi = lim[sid - 1]
            assert lo - 1 <= pos <= hi + 1, (sid, pos, lo, hi)
            assert 1 <= speed <= 1023
    # Stop: the last goals are the stance of the first (slow) move, within 2 ticks.
    last = sync_goals(cycle[-1])
    diff = {i: last[i][0] - pose[i][0] for i in pose}
    assert all(abs(d) <= 2 for d in diff.values()), {i: d for i, d in diff.items() if abs(d) > 2}
    lines = read_log(log)
    kinds = [x["type"] for x in lines]
    assert kinds[0] == "start" and kinds[-1] == "summary"
    cycles = [x for x in lines if x["type"] == "cycle"]
    walk = [c for c in cycles if c["phase"] == "walk"]
    assert 140 <= len(walk) <= 152 and walk[0]["command"]["gait"] == "wave"
    assert all(len(c["goals"]) == 18 for c in cycles)
    assert sum(len(c["reads"]) for c in walk) > 3 * len(walk)  # telemetry in every cycle
    summary = lines[-1]
    assert 45 < summary["rate_hz"] < 51 and summary["jitter_max_us"] < 40_000
    events = [x["what"] for x in lines if x["type"] == "event"]
    assert events[-1] == "stop" and "start" in events


def script_goals(script: str, seconds: float, dt: float) -> list[list[int]]:
    """The simulation's servo goals for a script: the Python Controller, the env's path."""
    c = Controller()
    entries = [row.split(",") for row in script.strip().splitlines() if not row.startswith("#")]
    out, nxt = [], 0
    for k in range(round(seconds / dt)):
        while nxt < len(entries) and float(entries[nxt][0]) <= k * dt + 1e-9:
            e = [x.strip() for x in entries[nxt]]
            posture = {}
            if len(e) == 12:  # the posture fields, each shared by all legs
                h, sx, sy, r, t = (float(x) for x in e[7:])
                posture = dict(body_height=h, body_shift=(sx, sy), foot_radial=r, foot_tangential=t)
            c.set_command(
                gait=e[1],
                step_size=float(e[2]),
                step_height=float(e[3]),
                direction=float(e[4]),
                turn=float(e[5]),
                frequency=float(e[6]),
                **posture,
            )
            nxt += 1
        out.append(c.step(dt)["servo_goals"].tolist())
    return out


def test_the_same_script_gives_the_same_goal_bytes_on_robot_and_in_simulation(
    emu: Emu, tmp_path: Path
):
    script = """# t, gait, step, height, direction, turn, frequency
0.0, tripod, 0.04, 0.03, 0.0, 0.0, 1.0
0.9, rice, 0.05, 0.02, 0.5, 0.2, 1.5
1.7, wave, 0.03, 0.03, -1.0, -0.3, 0.8
"""
    path = tmp_path / "script.csv"
    path.write_text(script)
    r = hexapod(
        "walk",
        "--port",
        emu.path,
        "--config",
        str(config(tmp_path, latency_us=TEST_LATENCY_US)),
        "--script",
        str(path),
        "--duration",
        "2.5",
    )
    assert r.returncode == 0, r.stderr
    syncs = [p for p in emu.packets() if p["raw"][4] == SYNC_WRITE][1:]  # after the pose
    sim = script_goals(script, 2.5, 0.02)
    assert len(syncs) >= len(sim)
    for k, want in enumerate(sim):
        got = sync_goals(syncs[k])
        assert [list(got[i + 1]) for i in range(18)] == want, f"cycle {k}"


def test_a_posture_changing_script_gives_the_same_goal_bytes_and_stays_in_the_limits(
    emu: Emu, tmp_path: Path
):
    """Posture changes and the four-leg gait reach the servos exactly as the simulation
    computes them, every goal inside its joint's tick range."""
    script = """# t, gait, step, height, direction, turn, frequency, body h, x, y, radial, tang.
0.0, tripod, 0.04, 0.03, 0.0, 0.0, 1.0
0.5, tripod, 0.04, 0.03, 0.0, 0.0, 1.0, -0.01, 0.02, -0.02, -0.02, 0.0
1.2, four_leg:LF+LM, 0.03, 0.03, 0.0, 0.0, 1.0, 0.0, -0.03, -0.03, -0.03, 0.01
1.9, wave, 0.03, 0.02, 0.5, 0.2, 0.8, 0.02, 0.0, 0.0, 0.0, 0.0
"""
    path = tmp_path / "script.csv"
    path.write_text(script)
    cfg = str(config(tmp_path, latency_us=TEST_LATENCY_US))
    r = hexapod(
        "walk", "--port", emu.path, "--config", cfg, "--script", str(path), "--duration", "2.6",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    syncs = [p for p in emu.packets() if p["raw"][4] == SYNC_WRITE][1:]  # after the pose
    sim = script_goals(script, 2.6, 0.02)
    assert len(syncs) >= len(sim)
    limits = goal_limits()
    moved = 0
    for k, want in enumerate(sim):
        got = sync_goals(syncs[k])
        assert [list(got[i + 1]) for i in range(18)] == want, f"cycle {k}"
        for j in range(18):
            lo, hi = limits[j]
            assert lo <= got[j + 1][0] <= hi, (k, j, got[j + 1])
        moved += k > 0 and want != sim[k - 1]
    assert moved > 100


def test_a_stalled_stdin_trips_the_watchdog_and_a_new_line_resumes(emu: Emu, tmp_path: Path):
    log = tmp_path / "tele.jsonl"
    p = subprocess.Popen(
        [
            str(HEXAPOD),
            "walk",
            "--port",
            emu.path,
            "--config",
            str(config(tmp_path, "watchdog_s = 0.4\n", TEST_LATENCY_US)),
            "--stdin",
            "--log",
            str(log),
        ],
        stdin=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stdin is not None
    p.stdin.write("gait=tripod step_size=0.05 step_height=0.03\n")
    p.stdin.flush()
    wait_for_event(log, "gait stopped")  # silence beyond the watchdog
    p.stdin.write("step_size=0.03\n")
    p.stdin.flush()
    wait_for_cycle(log, walking_with_step_size(0.03), "step size 0.03")
    p.stdin.write("step_size=0.9\n")  # refused: out of range, nothing changes
    p.stdin.write("stop\n")
    p.stdin.flush()
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    assert "rejected: command.step_size_m[0] = 0.9 is out of range" in err
    lines = read_log(log)
    events = [(x["what"], x["detail"]) for x in lines if x["type"] == "event"]
    whats = [w for w, _ in events]
    assert "watchdog" in whats, events
    stall = next(d for w, d in events if w == "watchdog")
    assert "gait stopped" in stall
    assert any("alive again" in d for _, d in events)
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    sizes = [c["command"]["step_size"][0] for c in walk]
    assert 0.05 in sizes and 0.0 in sizes and sizes[-1] == 0.03 and 0.9 not in sizes


@pytest.mark.parametrize(("stop", "sig"), [("hold", signal.SIGINT), ("torque_off", signal.SIGTERM)])
def test_a_signal_settles_and_ends_in_the_configured_state(
    emu: Emu, tmp_path: Path, stop: str, sig: signal.Signals
):
    log = tmp_path / "tele.jsonl"
    p = subprocess.Popen(
        [
            str(HEXAPOD),
            "walk",
            "--port",
            emu.path,
            "--config",
            str(config(tmp_path, f'stop = "{stop}"\n', TEST_LATENCY_US)),
            "--log",
            str(log),
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_cycle(log, lambda c: c["phase"] == "walk", "the walk")
    p.send_signal(sig)
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    lines = read_log(log)
    events = [(x["what"], x["detail"]) for x in lines if x["type"] == "event"]
    assert ("stop", "stop requested: settling in stance") in events
    assert events[-1] == ("stop", "settled in stance")
    settle = [c for c in lines if c["type"] == "cycle" and c["phase"] == "settle"]
    assert settle and settle[-1]["command"]["step_size"] == [0.0] * 6
    tail = [p["raw"] for p in emu.packets()][-18:]
    off = [w for w in tail if w[4] == WRITE and w[5] == 24 and w[6] == 0]
    assert len(off) == (18 if stop == "torque_off" else 0)


def test_an_invalid_utf8_line_is_refused_and_the_walk_goes_on(emu: Emu, tmp_path: Path):
    p, log = walk_stdin(emu, tmp_path, TEST_LATENCY_US)
    assert p.stdin is not None
    p.stdin.write(b"gait=tripod step_size=0.05 step_height=0.03\n")
    p.stdin.flush()
    wait_for_event(log, "in stance")
    p.stdin.write(b"\xff\xfe step_size=0.01\n")
    p.stdin.write(b"step_size=0.03\n")
    p.stdin.flush()
    wait_for_cycle(log, walking_with_step_size(0.03), "step size 0.03")
    p.stdin.write(b"stop\n")
    p.stdin.flush()
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    assert 'rejected: stdin line 2 is not UTF-8: "\ufffd\ufffd step_size=0.01"' in err.decode()
    walk = [c for c in read_log(log) if c["type"] == "cycle" and c["phase"] == "walk"]
    sizes = [c["command"]["step_size"][0] for c in walk]
    assert sizes[-1] == 0.03 and 0.01 not in sizes


def test_a_huge_stdin_line_is_refused_unbuffered_with_a_bounded_echo(emu: Emu, tmp_path: Path):
    """A 32 MiB line (over the 4 KiB limit) neither grows the process nor stalls the loop;
    its echo is one short line; the next line is taken."""
    p, log = walk_stdin(emu, tmp_path, TEST_LATENCY_US)
    assert p.stdin is not None
    p.stdin.write(b"gait=tripod step_size=0.05 step_height=0.03\n")
    p.stdin.flush()
    wait_for_event(log, "in stance")
    rss_before = peak_rss_kib(p.pid)
    p.stdin.write(b"step_size=0.02 " + b"x" * (32 << 20) + b"\n")
    p.stdin.write(b"step_size=0.03\n")
    p.stdin.flush()
    wait_for_cycle(log, walking_with_step_size(0.03), "step size 0.03")
    rss_after = peak_rss_kib(p.pid)
    p.stdin.write(b"stop\n")
    p.stdin.flush()
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    assert rss_after - rss_before < 2048, (rss_before, rss_after)  # KiB: nothing held whole
    rejected = [x for x in err.decode().splitlines() if x.startswith("rejected:")]
    assert rejected == [
        f'rejected: stdin line 2 is longer than 4096 bytes: "step_size=0.02 {"x" * 45}"…'
    ], rejected
    lines = read_log(log)
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    assert walk[-1]["command"]["step_size"][0] == 0.03
    assert lines[-1]["jitter_max_us"] < 40_000


def test_pose_and_scan(emu: Emu, tmp_path: Path):
    cfg = str(config(tmp_path, latency_us=TEST_LATENCY_US))
    r = hexapod("scan", "--port", emu.path, "--config", cfg, "--max-id", "25")
    assert r.returncode == 0, r.stderr
    rows = [x for x in r.stdout.splitlines() if "AX-12A" in x]
    assert len(rows) == 18 and "12.0 V" in rows[0] and "LF coxa" in rows[0]
    assert "found 18 servo(s); expected 18" in r.stdout
    r = hexapod("pose", "sit", "--port", emu.path, "--config", cfg)
    assert r.returncode == 0, r.stderr
    sit = sync_goals([p for p in emu.packets() if p["raw"][4] == SYNC_WRITE][-1])
    r = hexapod("pose", "stand", "--port", emu.path, "--config", cfg)
    assert r.returncode == 0, r.stderr
    stand = sync_goals([p for p in emu.packets() if p["raw"][4] == SYNC_WRITE][-1])
    # Sitting lowers the body: the femurs (ids 2, 5, …) take other goals than standing.
    assert all(sit[i][0] != stand[i][0] for i in range(2, 19, 3))
    slow = np.ceil(0.8 / (0.111 * 2 * np.pi / 60)) + 1  # pose_speed_rad_s in speed units
    assert max(s for _, s in sit.values()) <= slow
    r = hexapod("pose", "relax", "--port", emu.path, "--config", cfg)
    assert r.returncode == 0, r.stderr
    tail = [p["raw"] for p in emu.packets()][-18:]
    assert all(w[4] == WRITE and w[5] == 24 and w[6] == 0 for w in tail)  # torque off


def test_scan_flags_missing_ids(tmp_path: Path):
    # A scan and a refused start: nothing here runs the loop (robot_harness.UNTIMED_LATENCY_US).
    untimed = f"loop_hz = {UNTIMED_LOOP_HZ}\n"
    cfg = str(config(tmp_path, untimed, latency_us=UNTIMED_LATENCY_US))
    with emulator(tmp_path, "--ids", "1-5,7-18") as e:
        r = hexapod("scan", "--port", e.path, "--config", cfg, "--max-id", "20")
        assert r.returncode == 1
        assert "missing ids: [6]" in r.stdout
        # The emulated servo 1 still has the factory registers a brownout leaves behind.
        assert "id 1 has factory-default registers" in r.stdout
        # A start is refused when a servo does not answer, before anything moves.
        r = hexapod("walk", "--port", e.path, "--config", cfg, "--duration", "1")
        assert r.returncode == 1 and "start refused" in r.stderr and "servo 6" in r.stderr
        assert not [p for p in e.packets() if p["raw"][4] in (WRITE, SYNC_WRITE)]
        # Once servo 1 is set up (return delay lowered), it is not taken for a reset servo.
        port = PortHandler(e.path)
        assert port.openPort() and port.setBaudRate(1_000_000)
        try:
            assert PacketHandler(1.0).write1ByteTxRx(port, 1, 5, 0) == (COMM_SUCCESS, 0)
        finally:
            port.closePort()
        r = hexapod("scan", "--port", e.path, "--config", cfg, "--max-id", "20")
        assert "missing ids: [6]" in r.stdout and "factory-default" not in r.stdout


def test_bad_config_and_flags_are_refused_with_the_field(tmp_path: Path):
    bad = tmp_path / "bad.toml"
    bad.write_text("loop_hz = 500.0\n")
    r = hexapod("walk", "--config", str(bad), "--port", "/dev/null")
    assert r.returncode == 1
    assert "loop_hz = 500 is out of range: allowed 1 ..= 200" in r.stderr
    r = hexapod(
        "walk", "--step-size", "0.2", "--port", "/dev/null", "--config", str(config(tmp_path))
    )
    assert r.returncode == 1
    assert "flags: command.step_size_m[0] = 0.2 is out of range: allowed 0 ..= 0.08" in r.stderr
    cfg = str(config(tmp_path))
    r = hexapod("walk", "--body-shift", "0.5,0", "--port", "/dev/null", "--config", cfg)
    assert r.returncode == 1
    assert "command.posture.body_shift_m[0] = 0.5 is out of range: allowed -0.06 ..= 0.06" in (
        r.stderr
    )
    r = hexapod("walk", "--foot-radial", "0.01,0.02", "--port", "/dev/null", "--config", cfg)
    assert r.returncode != 0 and "expected one or six comma-separated numbers" in r.stderr
    r = hexapod(
        "walk", "--body-height", "-0.03", "--foot-radial", "0.05", "--step-size", "0.08",
        "--step-height", "0.06", "--port", "/dev/null", "--config", cfg,
    )  # fmt: skip
    assert r.returncode == 1 and "stride out of reach" in r.stderr, r.stderr


def test_a_robot_log_replays_in_mujoco(emu: Emu, tmp_path: Path):
    from hexapod_env.log_replay import replay_log
    from hexapod_env.log_replay.__main__ import main

    r, log = walk_on(emu, tmp_path, "3", "--step-size", "0.04", latency_us=TEST_LATENCY_US)
    assert r.returncode == 0, r.stderr
    out = replay_log(log)
    n = len(out["t"])
    assert out["sim_q"].shape == (n, 18) and n > 150
    moved = out["base_xyz"][-1] - out["base_xyz"][0]
    assert moved[0] > 0.1 and abs(moved[1]) < 0.03  # forward, as commanded
    # The emulated servos and the simulated ones follow the same goals with the same motion
    # model; MuJoCo's joints lag their set-points by a few ticks under load.
    d = np.abs(out["sim_ticks"] - out["robot_ticks"])
    assert np.isfinite(d).sum() > 500 and np.nanmedian(d) < 6
    assert main([str(log)]) == 0
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type": "cycle"}\n')
    with pytest.raises(ValueError, match="no 'start' line"):
        replay_log(bad)


def _mirrored_servos_toml() -> str:
    """A servo map unlike the default: the right legs' coxa and femur servos turned round
    (sign −1) and every coxa and femur servo mounted off centre by ±0.05 rad."""
    from hexapod_env.ax12 import NO_LOAD_SPEED_RAD_S
    from hexapod_env.core import RobotGeometry

    limits = RobotGeometry.paper().joint_limits
    lines = ["[servos]"]
    for k in range(18):
        leg, joint = divmod(k, 3)
        sign = -1.0 if leg >= 3 and joint < 2 else 1.0
        offset = (0.05 if k % 2 else -0.05) if joint < 2 else 0.0
        lo, hi = (float(x) for x in limits[joint])
        lines += [
            "[[servos.joints]]",
            f"id = {k + 1}",
            f"sign = {sign}",
            f"offset_rad = {offset}",
            f"limits_rad = [{lo!r}, {hi!r}]",
            f"max_speed_rad_s = {NO_LOAD_SPEED_RAD_S!r}",
        ]
    return "\n".join(lines) + "\n"


def test_a_log_of_a_robot_with_its_own_signs_and_offsets_replays_like_the_default(
    emu: Emu, tmp_path: Path
):
    """The goals of a robot log are in that robot's ticks: the replay turns them into joint
    angles through the log's servo map, so a robot with turned-round and off-centre servos
    replays as the default robot does, walking the same command."""
    from hexapod_env.log_replay import read_log, replay_log

    runs = {}
    for name, cfg in (("default", ""), ("mirrored", _mirrored_servos_toml())):
        folder = tmp_path / name
        folder.mkdir()
        r, log = walk_on(
            emu, folder, "3", "--step-size", "0.04", cfg=cfg, latency_us=TEST_LATENCY_US
        )
        assert r.returncode == 0, r.stderr
        start, _ = read_log(log)
        runs[name] = (start, replay_log(log))
    start, mirrored = runs["mirrored"]
    assert sorted(set(start["signs"])) == [-1.0, 1.0] and max(start["offsets_rad"]) == 0.05
    _, default = runs["default"]
    n = min(len(default["t"]), len(mirrored["t"]))
    # Same joint angles to within the goals' quantisation (a tick is 5.1 mrad) ...
    walk = slice(n // 3, n)
    assert np.abs(mirrored["sim_q"][walk] - default["sim_q"][walk]).max() < 0.03
    moved = {k: runs[k][1]["base_xyz"][n - 1] - runs[k][1]["base_xyz"][0] for k in runs}
    assert moved["mirrored"][0] > 0.1 and abs(moved["mirrored"][0] - moved["default"][0]) < 0.02
    # ... and the simulated present positions in the robot's own ticks.
    d = np.abs(mirrored["sim_ticks"] - mirrored["robot_ticks"])
    assert np.isfinite(d).sum() > 500 and np.nanmedian(d) < 6


def test_the_logged_state_estimate_is_the_cores_of_the_logged_readings(emu: Emu, tmp_path: Path):
    """Replaying a robot log through the core gives the runtime's state estimate: each walk
    cycle's `estimate` equals the `contact` and `odometry` slices of the core's observation
    of the readings that the log's reads add up to, number for number."""
    from hexapod_env.core import BatchEngine, RobotGeometry

    r, log = walk_on(
        emu, tmp_path, "3", "--step-size", "0.05", "--direction", "30", latency_us=TEST_LATENCY_US
    )
    assert r.returncode == 0, r.stderr
    lines = read_log(log)
    start = lines[0]
    joint = {sid: k for k, sid in enumerate(start["ids"])}
    core = Controller(RobotGeometry.from_toml_str(start["geometry"]))
    st = BatchEngine.observation_structure(False)
    contact, odometry = slice(*st["contact"]), slice(*st["odometry"])
    position = np.zeros(18, dtype=np.uint16)
    speed = np.zeros(18, dtype=np.uint16)
    load = np.zeros(18, dtype=np.uint16)
    read: set[int] = set()
    compared, moving = 0, 0
    for c in lines:
        if c["type"] != "cycle":
            continue
        for x in c["reads"]:
            if "position" in x:
                k = joint[x["id"]]
                position[k], speed[k], load[k] = x["position"], x["speed"], x["load"]
                read.add(k)
        # The pose phase reads positions it does not log: compare once every servo's
        # motion has been read in the log.
        if len(read) < 18 or c["phase"] != "walk":
            continue
        obs = core.observation(position, speed, load)
        assert obs[contact].tolist() == c["estimate"]["contact"], c["i"]
        assert obs[odometry].tolist() == c["estimate"]["odometry"], c["i"]
        compared += 1
        moving += any(v != 0.0 for v in c["estimate"]["odometry"])
    assert compared > 100, compared
    assert moving > 0, "the estimate never moved"
