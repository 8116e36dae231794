"""The robot runtime (`hexapod walk | replay | pose | scan`) against the emulated AX-12A bus
over a pseudo-terminal: the recorded packets, the telemetry log, the watchdog, faults,
SIGINT, and byte-for-byte parity of the servo goals with the simulation's core."""

import json
import os
import re
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

from hexapod_env.core import Controller, RobotGeometry

ROOT = Path(__file__).resolve().parents[1]
# HEXAPOD_BIN: another build of the binary (e.g. an older commit's, to see a test fail).
HEXAPOD = Path(os.environ.get("HEXAPOD_BIN", ROOT / "target" / "release" / "hexapod"))
SYNC_WRITE, WRITE, READ = 0x83, 0x03, 0x02
FAST = "latency_us = 2000\n"  # the default; a loaded machine can delay a pty reply by 1 ms


@dataclass
class Emu:
    proc: subprocess.Popen
    path: str
    record: Path

    def packets(self) -> list[dict]:
        out = []
        for line in self.record.read_text().splitlines():
            p = json.loads(line)
            if p["dir"] == "rx":
                p["raw"] = bytes.fromhex(p["bytes"].replace(" ", ""))
                out.append(p)
        return out


def start_emulator(tmp_path: Path, *faults: str) -> Emu:
    if not HEXAPOD.exists():
        pytest.fail(f"{HEXAPOD} missing: run `cargo build --release -p hexapod-cli`")
    record = tmp_path / "bus.jsonl"
    proc = subprocess.Popen(
        [str(HEXAPOD), "emulate", "--record", str(record), *faults],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    path = proc.stdout.readline().strip()
    assert path.startswith("/dev/"), path
    return Emu(proc, path, record)


@contextmanager
def emulator(tmp_path: Path, *faults: str) -> Iterator[Emu]:
    """An emulated bus for the block, stopped with SIGINT afterwards."""
    e = start_emulator(tmp_path, *faults)
    try:
        yield e
    finally:
        e.proc.send_signal(signal.SIGINT)
        e.proc.communicate(timeout=10)


@pytest.fixture
def emu(tmp_path: Path) -> Iterator[Emu]:
    with emulator(tmp_path) as e:
        yield e


def config(tmp_path: Path, extra: str = "") -> Path:
    p = tmp_path / "robot.toml"
    p.write_text(FAST + extra)
    return p


def hexapod(
    *args: str, stdin: str | None = None, timeout: float = 60
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(HEXAPOD), *args], input=stdin, capture_output=True, text=True, timeout=timeout
    )


def walk_on(
    e: Emu, tmp_path: Path, seconds: str, *extra: str, cfg: str = ""
) -> tuple[subprocess.CompletedProcess, Path]:
    """`hexapod walk` on the emulated bus for `seconds` with the test config (plus the TOML
    lines `cfg`), logging to tmp_path/tele.jsonl; returns the finished process and the
    log's path."""
    log = tmp_path / "tele.jsonl"
    args = ["--port", e.path, "--config", str(config(tmp_path, cfg)), "--duration", seconds]
    return hexapod("walk", *args, "--log", str(log), *extra), log


def read_log(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()]


def sync_goals(p: dict) -> dict[int, tuple[int, int]]:
    """Goal position and moving speed per id of a SYNC_WRITE at address 30."""
    raw = p["raw"]
    assert raw[5] == 30 and raw[6] == 4
    out = {}
    body = raw[7:-1]
    for i in range(0, len(body), 5):
        sid, pl, ph, sl, sh = body[i : i + 5]
        out[sid] = (pl | ph << 8, sl | sh << 8)
    return out


def goal_limits() -> list[tuple[int, int]]:
    """Tick range of every joint: the geometry's limits through the default servo map."""
    g = RobotGeometry.paper()
    limits = g.joint_limits
    rad_per_tick = 300 / 1024 * np.pi / 180
    out = []
    for _leg in range(6):
        for lo, hi in limits:
            out.append((round(512 + lo / rad_per_tick), round(512 + hi / rad_per_tick)))
    return out


def test_walk_records_the_start_loop_and_stop_sequences(emu: Emu, tmp_path: Path):
    r, log = walk_on(emu, tmp_path, "3", "--step", "0.05", "--gait", "wave")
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
            c.set_command(
                gait=e[1],
                step_size=float(e[2]),
                step_height=float(e[3]),
                heading=float(e[4]),
                turn=float(e[5]),
                frequency=float(e[6]),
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
        str(config(tmp_path)),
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


def test_a_stalled_stdin_trips_the_watchdog_and_a_new_line_resumes(emu: Emu, tmp_path: Path):
    log = tmp_path / "tele.jsonl"
    p = subprocess.Popen(
        [
            str(HEXAPOD),
            "walk",
            "--port",
            emu.path,
            "--config",
            str(config(tmp_path, "watchdog_s = 0.4\n")),
            "--stdin",
            "--log",
            str(log),
        ],
        stdin=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stdin is not None
    p.stdin.write("gait=tripod step=0.05 height=0.03\n")
    p.stdin.flush()
    time.sleep(3.5)  # start (~2 s), then silence beyond the watchdog
    p.stdin.write("step=0.03\n")
    p.stdin.flush()
    time.sleep(0.2)  # within the watchdog
    p.stdin.write("step=0.9\n")  # refused: out of range, nothing changes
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


def test_an_overload_stops_the_gait_is_reported_and_recovered(tmp_path: Path):
    with emulator(tmp_path, "--overload", "7") as e:
        r, log = walk_on(e, tmp_path, "5")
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
        r, log = walk_on(e, tmp_path, "3")
        assert r.returncode == 0, r.stderr
        lines = read_log(log)
        walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
        assert len(walk) >= 140
        assert lines[-1]["missed_replies"] > 0
        reads = [x for c in walk for x in c["reads"]]
        assert any(x.get("missed") for x in reads) and sum("position" in x for x in reads) > 400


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
            str(config(tmp_path, f'stop = "{stop}"\n')),
            "--log",
            str(log),
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3.5)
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


def test_pose_and_scan(emu: Emu, tmp_path: Path):
    cfg = str(config(tmp_path))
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
    with emulator(tmp_path, "--ids", "1-5,7-18") as e:
        r = hexapod("scan", "--port", e.path, "--config", str(config(tmp_path)), "--max-id", "20")
        assert r.returncode == 1
        assert "missing ids: [6]" in r.stdout
        # The emulated servo 1 still has the factory registers a brownout leaves behind.
        assert "id 1 has factory-default registers" in r.stdout
        # A start is refused when a servo does not answer, before anything moves.
        r = hexapod("walk", "--port", e.path, "--config", str(config(tmp_path)), "--duration", "1")
        assert r.returncode == 1 and "start refused" in r.stderr and "servo 6" in r.stderr
        assert not [p for p in e.packets() if p["raw"][4] in (WRITE, SYNC_WRITE)]
        # Once servo 1 is set up (return delay lowered), it is not taken for a reset servo.
        port = PortHandler(e.path)
        assert port.openPort() and port.setBaudRate(1_000_000)
        try:
            assert PacketHandler(1.0).write1ByteTxRx(port, 1, 5, 0) == (COMM_SUCCESS, 0)
        finally:
            port.closePort()
        r = hexapod("scan", "--port", e.path, "--config", str(config(tmp_path)), "--max-id", "20")
        assert "missing ids: [6]" in r.stdout and "factory-default" not in r.stdout


def test_bad_config_and_flags_are_refused_with_the_field(tmp_path: Path):
    bad = tmp_path / "bad.toml"
    bad.write_text("loop_hz = 500.0\n")
    r = hexapod("walk", "--config", str(bad), "--port", "/dev/null")
    assert r.returncode == 1
    assert "loop_hz = 500 is out of range: allowed 1 ..= 200" in r.stderr
    r = hexapod("walk", "--step", "0.2", "--port", "/dev/null", "--config", str(config(tmp_path)))
    assert r.returncode == 1
    assert "flags: command.step_size_m[0] = 0.2 is out of range: allowed 0 ..= 0.08" in r.stderr


def policy_file(
    path: Path,
    obs_dim: int = 101,
    act_dim: int = 9,
    seed: int = 0,
    env_kwargs: dict | None = None,
    spec: str | None = None,
) -> Path:
    """A small random policy in the exported format (no torch needed); `spec`: the pipeline
    spec it says it was trained with."""
    from train.export import policy_bytes

    rng = np.random.default_rng(seed)
    sizes = [obs_dim, 16, act_dim]
    tensors = {"obs_mean": np.zeros(obs_dim), "obs_var": np.ones(obs_dim)}
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        tensors[f"layer.{i}.weight"] = rng.normal(0, 0.3, (n_out, n_in)).astype(np.float32)
        tensors[f"layer.{i}.bias"] = rng.normal(0, 0.1, n_out).astype(np.float32)
    meta = {
        "format": "hexapod-policy",
        "version": "1",
        "activation": "tanh",
        "output": "clip",
        "obs_clip": "10.0",
        "obs_epsilon": "1e-8",
        "env_id": "HexapodCPG-v0",
        "env_kwargs": json.dumps({"action_mode": "shared"} if env_kwargs is None else env_kwargs),
    }
    if spec is not None:
        meta["pipeline_spec"] = spec
    path.write_bytes(policy_bytes(tensors, meta))
    return path


def test_replay_runs_an_exported_policy_on_the_robot(emu: Emu, tmp_path: Path):
    pol = policy_file(tmp_path / "policy.safetensors")
    log = tmp_path / "tele.jsonl"
    r = hexapod(
        "replay",
        "--policy",
        str(pol),
        "--port",
        emu.path,
        "--config",
        str(config(tmp_path)),
        "--duration",
        "2",
        "--vx",
        "0.08",
        "--log",
        str(log),
    )
    assert r.returncode == 0, r.stderr
    assert "policy: 20 actions" in r.stderr or "policy: 21 actions" in r.stderr, r.stderr
    walk = [c for c in read_log(log) if c["type"] == "cycle" and c["phase"] == "walk"]
    # A new command every 5 cycles (policy_dt 0.1 s at 50 Hz), decoded from the action.
    changes = [k for k in range(1, len(walk)) if walk[k]["command"] != walk[k - 1]["command"]]
    assert changes and all(k % 5 == 0 for k in changes), changes
    # Decoded with the env's ranges: step sizes in [0, 0.08] m, frequency in [0.5, 2] Hz.
    for c in walk:
        assert all(0.0 <= s <= 0.08 for s in c["command"]["step_size"])
        assert 0.5 <= c["command"]["frequency"] <= 2.0
    assert len({c["command"]["frequency"] for c in walk}) > 1  # the policy's output moves


def test_replay_refuses_a_policy_the_robot_cannot_feed(tmp_path: Path):
    pol = policy_file(tmp_path / "p.safetensors", obs_dim=117)
    r = hexapod(
        "replay", "--policy", str(pol), "--port", "/dev/null", "--config", str(config(tmp_path))
    )
    assert r.returncode == 1
    # Refused before the port is opened (here /dev/null, which would not open).
    assert "the policy takes 117 observations; the robot provides 101" in r.stderr, r.stderr


def test_replay_refuses_a_policy_of_another_pipeline_naming_the_field(tmp_path: Path):
    from hexapod_env.core import pipeline_spec

    shared = '[action]\nmode = "shared"\n'
    trained = pipeline_spec(shared + "[cpg]\nalpha = 10.0\n")
    pol = policy_file(tmp_path / "p.safetensors", spec=trained)

    def replay(extra: str) -> subprocess.CompletedProcess:
        cfg = config(tmp_path, extra)
        return hexapod("replay", "--policy", str(pol), "--port", "/dev/null", "--config", str(cfg))

    r = replay("")
    assert r.returncode == 1
    assert "another pipeline than the config's: cpg.alpha: 10.0 against 15.0" in r.stderr, r.stderr
    # With the controller the policy was trained with, the spec check passes (and the run
    # fails later, at the port /dev/null).
    r = replay("\n[controller.cpg]\nalpha = 10.0\n")
    assert "another pipeline" not in r.stderr, r.stderr
    r = replay('\n[controller.cpg]\nalpha = 10.0\n[action]\nmode = "per_leg"\n')
    assert 'action.mode: "shared" against "per_leg"' in r.stderr, r.stderr
    r = replay("\n[controller.cpg]\nalpha = -1.0\n")
    assert r.returncode != 0 and "alpha" in r.stderr, r.stderr


def test_real_env_has_the_simulated_env_interface(emu: Emu, tmp_path: Path):
    from hexapod_env import RealHexapodEnv
    from hexapod_env.baselines import FixedGaitBaseline
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    log = tmp_path / "tele.jsonl"
    env = RealHexapodEnv(config=config(tmp_path), port=emu.path, log=log, action_mode="shared")
    sim = HexapodCPGEnv(action_mode="shared")
    assert env.action_space == sim.action_space
    assert env.observation_space.shape == sim.observation_space.shape == (101,)
    obs, info = env.reset()
    assert obs.shape == (101,) and np.isfinite(obs).all()
    env.set_task_command(0.06, 0.0, 0.0)
    base = FixedGaitBaseline(env, "tripod")  # type: ignore[arg-type]
    for _ in range(15):
        obs, reward, term, trunc, info = env.step(base.predict(obs)[0])
        assert not term and not trunc and reward == 0.0 and info["fault"] is None
    assert obs[98:101].tolist() == [0.06, 0.0, 0.0]
    amplitudes = obs[54 + 12 : 54 + 18]
    assert amplitudes.min() > 0.005  # the CPG is walking
    # Joint positions come from the servo telemetry, inside the joint limits.
    lim = np.tile(RobotGeometry.paper().joint_limits, (6, 1))
    assert ((obs[:18] >= lim[:, 0] - 0.02) & (obs[:18] <= lim[:, 1] + 0.02)).all()
    env.close()
    lines = read_log(log)
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    assert len(walk) == 15 * 5
    assert lines[-1]["type"] == "summary"
    assert [x["detail"] for x in lines if x["type"] == "event"][-1] == "settled in stance"


def test_real_env_reset_refuses_a_start_with_a_servo_fault(tmp_path: Path):
    from hexapod_env import RealHexapodEnv

    with emulator(tmp_path, "--hot", "8:67") as e:
        env = RealHexapodEnv(config=config(tmp_path), port=e.path, action_mode="shared")
        with pytest.raises(RuntimeError, match=r"start refused: servo 8 \(LR femur\): temp"):
            env.reset()
        with pytest.raises(RuntimeError, match="call reset"):
            env.step(np.zeros(env.action_space.shape))
        env.close()
        assert torque_on_writes(e) == []


def test_a_robot_log_replays_in_mujoco(emu: Emu, tmp_path: Path):
    from hexapod_env.log_replay import main, replay_log

    r, log = walk_on(emu, tmp_path, "3", "--step", "0.04")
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


def torque_on_writes(e: Emu) -> list[bytes]:
    """WRITEs of 1 to Torque Enable (address 24)."""
    return [p["raw"] for p in e.packets() if p["raw"][4] == WRITE and p["raw"][5:7] == b"\x18\x01"]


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
        r, _ = walk_on(e, tmp_path, "3")
        assert r.returncode == 3, r.stderr
        assert f"start refused: {message}" in r.stderr
        assert torque_on_writes(e) == []
        assert not any(p["raw"][4] == SYNC_WRITE for p in e.packets())


def test_a_servo_that_overheats_mid_walk_stops_the_gait(tmp_path: Path):
    """Servo 8 turns 75 °C hot 5 s after the emulator started (the start takes ~2 s): its
    overheating alarm bit or its temperature reading stops the gait, naming it."""
    with emulator(tmp_path, "--hot", "8:75@5") as e:
        r, log = walk_on(e, tmp_path, "8")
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
    """Servo 8 answers the start and then falls silent (the emulator mutes it 5 s after
    it started): the gait stops with the servo named, the others settle in stance."""
    with emulator(tmp_path, "--mute", "8@5") as e:
        r, log = walk_on(e, tmp_path, "8")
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
        assert len(torque_on_writes(e)) == 18


def wait_for_event(log: Path, detail: str, timeout: float = 20.0) -> None:
    """Waits until the log has an event whose detail contains `detail`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and detail in log.read_text():
            return
        time.sleep(0.05)
    pytest.fail(f"no event {detail!r} in {log} after {timeout} s")


def test_a_vanished_port_logs_a_fault_and_the_summary_and_exits_4(tmp_path: Path):
    """The emulator is killed mid-walk: the runtime logs a fault and the summary and exits
    with code 4; the servos, which nothing can reach, hold their last goal."""
    e = start_emulator(tmp_path)
    log = tmp_path / "tele.jsonl"
    args = ["--port", e.path, "--config", str(config(tmp_path)), "--duration", "30"]
    p = subprocess.Popen(
        [str(HEXAPOD), "walk", *args, "--log", str(log)], stderr=subprocess.PIPE, text=True
    )
    try:
        wait_for_event(log, "in stance")
        time.sleep(0.5)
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
        r, log = walk_on(e, tmp_path, "3")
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


def walk_stdin(e: Emu, tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    """`hexapod walk --stdin` on the emulated bus (binary pipes), logging to tele.jsonl."""
    log = tmp_path / "tele.jsonl"
    args = ["--port", e.path, "--config", str(config(tmp_path)), "--stdin", "--log", str(log)]
    p = subprocess.Popen(
        [str(HEXAPOD), "walk", *args], stdin=subprocess.PIPE, stderr=subprocess.PIPE
    )
    return p, log


def peak_rss_kib(pid: int) -> int:
    """The process's peak resident set (VmHWM) [KiB]."""
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmHWM:\s+(\d+) kB", status).group(1))  # type: ignore[union-attr]


def test_an_invalid_utf8_line_is_refused_and_the_walk_goes_on(emu: Emu, tmp_path: Path):
    p, log = walk_stdin(emu, tmp_path)
    assert p.stdin is not None
    p.stdin.write(b"gait=tripod step=0.05 height=0.03\n")
    p.stdin.flush()
    wait_for_event(log, "in stance")
    p.stdin.write(b"\xff\xfe step=0.01\n")
    p.stdin.write(b"step=0.03\n")
    p.stdin.flush()
    time.sleep(0.3)
    p.stdin.write(b"stop\n")
    p.stdin.flush()
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    assert 'rejected: stdin line 2 is not UTF-8: "\ufffd\ufffd step=0.01"' in err.decode()
    walk = [c for c in read_log(log) if c["type"] == "cycle" and c["phase"] == "walk"]
    sizes = [c["command"]["step_size"][0] for c in walk]
    assert sizes[-1] == 0.03 and 0.01 not in sizes


def test_a_huge_stdin_line_is_refused_unbuffered_with_a_bounded_echo(emu: Emu, tmp_path: Path):
    """A 32 MiB line (over the 4 KiB limit) neither grows the process nor stalls the loop;
    its echo is one short line; the next line is taken."""
    p, log = walk_stdin(emu, tmp_path)
    assert p.stdin is not None
    p.stdin.write(b"gait=tripod step=0.05 height=0.03\n")
    p.stdin.flush()
    wait_for_event(log, "in stance")
    rss_before = peak_rss_kib(p.pid)
    p.stdin.write(b"step=0.02 " + b"x" * (32 << 20) + b"\n")
    p.stdin.write(b"step=0.03\n")
    p.stdin.flush()
    time.sleep(0.5)
    rss_after = peak_rss_kib(p.pid)
    p.stdin.write(b"stop\n")
    p.stdin.flush()
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    assert rss_after - rss_before < 2048, (rss_before, rss_after)  # KiB: nothing held whole
    rejected = [x for x in err.decode().splitlines() if x.startswith("rejected:")]
    assert rejected == [
        f'rejected: stdin line 2 is longer than 4096 bytes: "step=0.02 {"x" * 50}"…'
    ], rejected
    lines = read_log(log)
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    assert walk[-1]["command"]["step_size"][0] == 0.03
    assert lines[-1]["jitter_max_us"] < 40_000


def test_real_env_refuses_a_spec_the_config_does_not_run(tmp_path: Path):
    from hexapod_env import RealHexapodEnv
    from hexapod_env.core import pipeline_spec, robot_spec_difference

    trained = pipeline_spec('[action]\nmode = "shared"\n[cpg]\nalpha = 12.0\n')
    assert robot_spec_difference(None, trained) == "cpg.alpha: 12.0 against 15.0"
    with pytest.raises(ValueError, match=r"spec: the robot config differs: cpg.alpha"):
        RealHexapodEnv(config=config(tmp_path), port="/dev/null", spec=trained)
    fitting = config(tmp_path, "\n[controller.cpg]\nalpha = 12.0\n")
    assert robot_spec_difference(str(fitting), trained) is None
