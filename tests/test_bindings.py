"""The bindings: parity with the Rust golden trace, batch = separate controllers, errors."""

import math
import struct
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hexapod_env import BatchController, Controller, CpgNetwork, RobotGeometry
from hexapod_env.core import measure_transition

GOLDEN = Path(__file__).resolve().parents[1] / "rust/hexapod-core/tests/golden"
DT = 0.02
DURATION = 12.0


def parse_script(text: str) -> list[tuple[float, dict]]:
    entries = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        t, gait, size, height, direction, turn, freq = (x.strip() for x in line.split(","))
        entries.append(
            (
                float(t),
                {
                    "gait": gait,
                    "step_size": float(size),
                    "step_height": float(height),
                    "direction": float(direction),
                    "turn": float(turn),
                    "frequency": float(freq),
                },
            )
        )
    return entries


def fnv1a(h: int, x: float) -> int:
    for b in struct.pack("<d", x):
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_python_equals_the_rust_golden_trace_bit_for_bit():
    script = parse_script((GOLDEN / "script.csv").read_text())
    want = (GOLDEN / "servo_goals.csv").read_text().splitlines()[1:]
    want_digest = (GOLDEN / "digest.txt").read_text().strip()
    ctl = Controller()
    nxt = 0
    digest = 0xCBF29CE484222325
    lines = []
    for k in range(round(DURATION / DT)):
        while nxt < len(script) and script[nxt][0] <= k * DT + 1e-9:
            ctl.set_command(**script[nxt][1])
            nxt += 1
        o = ctl.step(DT)
        goals = o["servo_goals"]
        lines.append(f"{k + 1}," + ",".join(f"{p}:{s}" for p, s in goals.tolist()))
        for leg in range(6):
            for j in range(3):
                digest = fnv1a(digest, float(o["joint_angles"][leg, j]))
                digest = fnv1a(digest, float(o["joint_velocities"][leg, j]))
            for c in range(3):
                digest = fnv1a(digest, float(o["foot_positions"][leg, c]))
    assert lines == want
    assert f"{digest:016x}" == want_digest


def test_batch_equals_separate_controllers_bit_for_bit():
    n = 5
    gaits = ["wave", "tetrapod", "rice", "tripod", "rice"]
    sizes = np.linspace(0.01, 0.07, n)
    heights = np.stack([np.linspace(0.0, 0.05, 6) for _ in range(n)])
    freqs = [0.5, 1.0, 1.5, 2.0, 3.0]
    batch = BatchController(n)
    batch.set_command(
        gait=gaits, step_size=sizes, step_height=heights, direction=0.3, turn=-0.4, frequency=freqs
    )
    singles = [Controller() for _ in range(n)]
    for k, c in enumerate(singles):
        c.set_command(
            gait=gaits[k],
            step_size=float(sizes[k]),
            step_height=heights[k].tolist(),
            direction=0.3,
            turn=-0.4,
            frequency=freqs[k],
        )
    for step in range(200):
        if step == 100:
            batch.set_command(gait="tripod")
            for c in singles:
                c.set_command(gait="tripod")
        b = batch.step(DT)
        for k, c in enumerate(singles):
            o = c.step(DT)
            for key in (
                "joint_angles",
                "joint_velocities",
                "servo_goals",
                "foot_positions",
                "swing",
            ):
                assert b[key][k].tobytes() == o[key].tobytes(), (step, k, key)
    assert b["joint_angles"].shape == (n, 6, 3)
    assert b["servo_goals"].shape == (n, 18, 2)
    assert b["servo_goals"].dtype == np.uint16
    assert batch.command(3)["gait"] == "tripod"


def test_batch_rejects_a_bad_command_for_all_and_names_the_controller():
    batch = BatchController(3)
    batch.set_command(step_size=0.03)
    with pytest.raises(ValueError, match=r"controller 2: command.step_size_m\[0\] = 0.5"):
        batch.set_command(step_size=[0.02, 0.04, 0.5])
    for k in range(3):
        assert batch.command(k)["step_size"].tolist() == [0.03] * 6
    with pytest.raises(ValueError, match="broadcast"):
        batch.set_command(step_size=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="3 names"):
        batch.set_command(gait=["wave", "rice"])
    with pytest.raises(ValueError, match="n = 0"):
        BatchController(0)
    # Numbers only: numpy would read "0.04" and True as numbers; nothing changes.
    for bad, kind in (("0.04", "str"), (b"0.04", "bytes"), (True, "bool"), ([0.04, "x"], "list")):
        with pytest.raises(ValueError, match=f"step_size = .*: expected numbers, got {kind}"):
            batch.set_command(step_size=bad)
    with pytest.raises(ValueError, match="frequency = '1': expected numbers, got str"):
        batch.set_command(frequency="1")
    for k in range(3):
        assert batch.command(k)["step_size"].tolist() == [0.03] * 6
        assert batch.command(k)["frequency"] == 1.0


def test_batch_releases_the_gil():
    """A Python thread runs while a batch steps: it stamps the clock in the middle half of
    the step, which it cannot do if the step holds the GIL (the step would run to its end
    first). No duration is bounded, so a loaded machine does not change the verdict."""
    batch = BatchController(40000)
    batch.set_command(step_size=0.04, step_height=0.02)
    stamps: list[float] = []
    stop = threading.Event()
    spinning = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            stamps.append(time.perf_counter())
            spinning.set()

    t = threading.Thread(target=spin)
    t.start()
    try:
        assert spinning.wait(timeout=20.0)
        t0 = time.perf_counter()
        batch.step(0.02)
        t1 = time.perf_counter()
    finally:
        stop.set()
        t.join()
    quarter = 0.25 * (t1 - t0)
    middle = [x for x in stamps if t0 + quarter <= x <= t1 - quarter]
    assert middle, (t1 - t0, len(stamps))


def test_cpg_network_interface():
    net = CpgNetwork("rice", 1.0)
    assert net.gait == "rice"
    for name in ("phase", "phase_rate", "amplitude", "offset", "output", "coupling_term", "psi"):
        assert getattr(net, name).shape == (6,)
    r = net.step(0.001)
    assert r.shape == (6,)
    assert np.allclose(net.phase_rate, 2 * math.pi)
    net.set_amplitude([1, 2, 3, 4, 5, 6])
    net.set_offset(0.5)
    net.settle()
    assert net.amplitude.tolist() == [1, 2, 3, 4, 5, 6]
    assert np.allclose(net.output, net.amplitude * np.sin(net.phase) + 0.5)
    s = net.simulate(3.0, 0.001, events=[(1.0, {"gait": "tripod", "frequency": 2.0})])
    assert s["t"].shape == (3000,) and s["output"].shape == (3000, 6)
    assert s["gait"][0] == "rice" and s["gait"][-1] == "tripod"
    assert net.gait == "tripod" and net.time == pytest.approx(3.001)
    rates = s["phase_rate"][1000:]
    assert rates.min() > math.pi * 2.0 and rates.max() < 3 * math.pi * 2.0
    assert net.max_phase_error() < 0.05
    # D_1 = 0 always; D_i nonzero during the transition.
    assert np.all(s["coupling_term"][:, 0] == 0.0)
    assert np.abs(s["coupling_term"][1000:1100, 1:]).max() > 0.1


def test_simulate_rejects_bad_events_and_keeps_the_state():
    net = CpgNetwork("wave", 1.0)
    net.step(0.01)
    phase = net.phase.copy()
    with pytest.raises(ValueError, match='unknown event key "speed"'):
        net.simulate(1.0, 0.001, events=[(0.5, {"speed": 2.0})])
    with pytest.raises(ValueError, match=r"cpg.frequency_hz\[0\] = 20"):
        net.simulate(1.0, 0.001, events=[(0.5, {"frequency": 20.0})])
    with pytest.raises(ValueError, match="dt = 0"):
        net.simulate(1.0, 0.0)
    assert net.phase.tolist() == phase.tolist()
    assert net.time == pytest.approx(0.01)


def test_traditional_and_leader_locked_variants():
    trad = CpgNetwork("rice", 1.0, variant="traditional", coupling=15.0)
    assert trad.variant == "traditional"
    m = measure_transition("rice", "tripod", 1.0, variant="traditional", perturb=1e-3)
    assert m["min_rate"] < 0 and m["invalid_turning_points"] > 0
    lead = measure_transition("tripod", "tetrapod", 3.0, variant="leader_locked")
    paper = measure_transition("tripod", "tetrapod", 3.0)
    assert lead["settle_s"] <= 1.2 * lead["bound_s"] < paper["settle_s"]
    # The consensus variant moves the leader too: half a period where leader-fixed needs one.
    cons = measure_transition("tripod", "tetrapod", 1.0, variant="consensus")
    assert cons["settle_s"] < 0.55 < 0.95 < cons["bound_s"]
    assert CpgNetwork("rice", 1.0, variant="consensus").variant == "consensus"
    with pytest.raises(ValueError, match=r"variant = \"hopf\": unknown variant .*expected one of"):
        CpgNetwork(variant="hopf")


def test_errors_name_the_field_value_and_range(tmp_path):
    with pytest.raises(ValueError, match='unknown gait "gallop"'):
        CpgNetwork("gallop")
    with pytest.raises(ValueError, match="cpg.frequency_hz = -1 is out of range"):
        CpgNetwork("wave", -1.0)
    net = CpgNetwork()
    with pytest.raises(ValueError, match="six floats, got 5 values"):
        net.set_amplitude([1, 2, 3, 4, 5])
    with pytest.raises(ValueError, match=r"cpg.amplitude\[0\] = NaN"):
        net.set_amplitude(float("nan"))
    ctl = Controller()
    with pytest.raises(ValueError, match="command.turn = 2 is out of range: allowed -1 ..= 1"):
        ctl.set_command(turn=2.0)
    with pytest.raises(ValueError, match="direction must be a float"):
        ctl.set_command(direction="north")
    assert ctl.command["turn"] == 0.0
    # One keyword vocabulary for the command, its encoders included: a misspelt keyword is
    # refused naming the allowed ones, a number given as a string is refused, and neither
    # changes the command.
    before = repr(ctl.command)
    step_size = ctl.command["step_size"].tolist()
    with pytest.raises(TypeError, match=r'"step_sise".*allowed gait, step_size, step_height'):
        ctl.set_command(step_size=0.04, step_sise=0.04)
    with pytest.raises(ValueError, match="step_size must be a float or six floats, got '0.04'"):
        ctl.set_command(step_size="0.04")
    with pytest.raises(ValueError, match="gait must be a gait name, got 3"):
        ctl.set_command(gait=3)
    assert repr(ctl.command) == before
    # None keeps a field, as an absent keyword does.
    ctl.set_command(gait="wave", step_size=None)
    assert ctl.command["gait"] == "wave"
    assert ctl.command["step_size"].tolist() == step_size
    # The batch's keywords are the same, with the same refusals.
    batch = BatchController(2)
    before = repr(batch.command(1))
    with pytest.raises(TypeError, match=r'BatchController.set_command.*"stepsize".*allowed gait'):
        batch.set_command(turn=0.5, stepsize=0.04)
    with pytest.raises(ValueError, match="step_size = '0.04': expected numbers, got str"):
        batch.set_command(step_size="0.04")
    with pytest.raises(ValueError, match="gait must be a name or 2 names, got 3"):
        batch.set_command(gait=3)
    assert repr(batch.command(1)) == before
    batch.set_command(gait=["wave", "rice"], turn=None)
    assert [batch.command(k)["gait"] for k in range(2)] == ["wave", "rice"]
    with pytest.raises(OSError, match="cannot read"):
        RobotGeometry.from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("femur_m = [1, 2")
    with pytest.raises(ValueError, match="malformed TOML"):
        RobotGeometry.from_toml(bad)
    with pytest.raises(ValueError, match="leg = 6"):
        RobotGeometry.paper().neutral_foot(6)


def test_geometry_round_trip_and_kinematics(tmp_path):
    g = RobotGeometry.paper()
    assert (g.hip_radius, g.coxa, g.femur, g.tibia) == (0.1, 0.053, 0.068, 0.107)
    path = tmp_path / "robot.toml"
    path.write_text(g.to_toml().replace("tibia_m = 0.107", "tibia_m = 0.11"))
    g2 = RobotGeometry.from_toml(path)
    assert g2.tibia == 0.11
    p = g.neutral_foot(1) + np.array([0.01, -0.02, 0.015])
    q, clamped = g.inverse(1, p.tolist())
    assert not clamped
    assert np.abs(g.forward(1, q.tolist()) - p).max() < 1e-12
    j = g.jacobian(1, q.tolist())
    h = 1e-6
    for c in range(3):
        dq = np.zeros(3)
        dq[c] = h
        fd = (g.forward(1, (q + dq).tolist()) - g.forward(1, (q - dq).tolist())) / (2 * h)
        assert np.abs(j[:, c] - fd).max() < 1e-8
    ctl = Controller(g2)
    assert ctl.geometry.tibia == 0.11


def _table_decode(a, mode, gait, size_r, height_r, freq_r, hysteresis):
    """The action table of the env's docstring, written out independently of the core."""

    def lin(x, lo, hi):
        return lo + (x + 1.0) * 0.5 * (hi - lo)

    a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
    names = ["wave", "tetrapod", "rice", "tripod"]
    cur, best = names.index(gait), int(np.argmax(a[:4]))
    if best != cur and a[best] > a[cur] + hysteresis:
        gait = names[best]
    if mode == "per_leg":
        size, height, rest = a[4:10], a[10:16], a[16:]
    else:
        size, height, rest = a[4:5].repeat(6), a[5:6].repeat(6), a[6:]
    return {
        "gait": gait,
        "step_size": [lin(x, *size_r) for x in size],
        "step_height": [lin(x, *height_r) for x in height],
        "direction": float(rest[0] * math.pi),
        "turn": float(rest[1]),
        "frequency": lin(float(rest[2]), *freq_r),
    }


@pytest.mark.parametrize("mode", ["per_leg", "shared"])
def test_the_env_and_the_robot_runtime_decode_actions_by_the_table(mode):
    """The env decodes with hexapod_core::action (which `hexapod replay` runs on the robot):
    the commands of the documented action table, hysteresis included, on 2000 actions."""
    from hexapod_env.core import ActionDecoder
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    ranges = ((0.01, 0.07), (0.0, 0.05), (0.6, 1.8))
    env = HexapodCPGEnv(action_mode=mode, step_size_range_m=ranges[0], frequency_range_hz=ranges[2])
    env.reset(seed=0)
    rust = ActionDecoder(
        action_mode=mode,
        step_size_range_m=ranges[0],
        step_height_range_m=ranges[1],
        frequency_range_hz=ranges[2],
        gait_hysteresis=0.1,
    )
    rng = np.random.default_rng(5)
    gaits, gait = set(), "tripod"
    for _ in range(2000):
        a = rng.uniform(-1.3, 1.3, env.action_space.shape).astype(np.float32)
        want = _table_decode(a, mode, gait, *ranges, 0.1)
        env.step(a)
        # The command the env's controller is given, as plain values.
        got = {
            k: getattr(v, "tolist", lambda v=v: v)() for k, v in env.batch.engine.command(0).items()
        }
        # These tables have no posture: the command's stays the paper's stance.
        posture = [
            got.pop(k) for k in ("body_height", "body_shift", "foot_radial", "foot_tangential")
        ]
        assert posture == [0.0, [0.0] * 2, [0.0] * 6, [0.0] * 6]
        assert got == want
        assert rust.decode(a.astype(np.float64)) == got
        gait = want["gait"]
        gaits.add(gait)
    assert gaits == {"wave", "tetrapod", "rice", "tripod"}
    with pytest.raises(ValueError, match=r"action\[2\] = NaN is not finite"):
        rust.decode([0.0, 0.0, float("nan")] + [0.0] * (env.action_space.shape[0] - 3))


def test_drive_equals_a_follow_per_controller_tick():
    """SimServos.drive (one call per policy step) = Controller.step + SimServos.follow per tick."""
    from hexapod_env.core import SimServos

    a, b = Controller(), Controller()
    for c in (a, b):
        c.set_command(gait="rice", step_size=0.05, step_height=0.03, frequency=1.5)
    q0 = np.zeros(18)
    sa, sb = SimServos(q0), SimServos(q0)
    for _ in range(4):
        fused = sa.drive(a, 5, 0.02, 0.002, 10)
        ref = np.concatenate([sb.follow(b.step(0.02)["servo_goals"], 0.002, 10) for _ in range(5)])
        assert fused.shape == (50, 18)
        assert np.array_equal(fused, ref)
    with pytest.raises(ValueError, match="substeps = 0"):
        sa.drive(a, 5, 0.02, 0.002, 0)
    with pytest.raises(ValueError, match=r"ticks · substeps \(100000000\) at most 1000000"):
        sa.drive(a, 10_000, 0.02, 0.002, 10_000)
