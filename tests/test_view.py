"""Rerun recordings (`hexapod_env.view`, the viz extra): a robot log from the emulated bus, a
fault, damaged log lines, the MuJoCo replay under the same paths and `train.evaluate
--rerun`; every recording is read back with Rerun's own reader."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from robot_harness import TEST_LATENCY_US, config, emulator, hexapod, policy_file, read_log, walk_on

rr = pytest.importorskip("rerun")

from hexapod_env.core import RobotGeometry  # noqa: E402
from hexapod_env.view import JOINT_NAMES, LEGS, main, record_log  # noqa: E402


def read_recording(path: Path) -> dict[str, list[Any]]:
    """Entity path → its chunks, from the file's first recording."""
    out: dict[str, list[Any]] = {}
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def temporal(chunks: list[Any]) -> list[Any]:
    return [c for c in chunks if "t" in c.timeline_names and c.num_rows]


def rows(rec: dict[str, list[Any]], path: str) -> int:
    return sum(c.num_rows for c in temporal(rec[path]))


def times(rec: dict[str, list[Any]], path: str) -> np.ndarray:
    """The times of an entity's rows [s], in order."""
    ns = [
        np.asarray(c.to_record_batch().column("t").cast("int64").to_numpy())
        for c in temporal(rec[path])
    ]
    return np.sort(np.concatenate(ns)) / 1e9


def column(rec: dict[str, list[Any]], path: str, name: str) -> list[tuple[float, Any]]:
    """(t, value) of each row of an entity's component ``name``, in time order."""
    out = []
    for c in temporal(rec[path]):
        b = c.to_record_batch()
        t = np.asarray(b.column("t").cast("int64").to_numpy()) / 1e9
        out += list(zip(t, b.column(name).to_pylist(), strict=True))
    return sorted(out, key=lambda x: x[0])


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A 3 s tripod walk on the emulated bus, forward at 4 cm steps: its log."""
    tmp = tmp_path_factory.mktemp("walk")
    with emulator(tmp) as e:
        r, log = walk_on(e, tmp, "3", "--step-size", "0.04")
    assert r.returncode == 0, r.stderr
    yield log


def test_a_robot_log_becomes_a_recording_with_its_entities_rows_and_times(
    walk: Path, tmp_path: Path
):
    out = tmp_path / "walk.rrd"
    assert main([str(walk), "--save", str(out)]) == 0
    rec = read_recording(out)
    lines = read_log(walk)
    cycles = [x for x in lines if x["type"] == "cycle"]
    events = [x for x in lines if x["type"] == "event"]
    start = lines[0]
    assert start["type"] == "start" and len(start["signs"]) == 18 and "geometry" in start
    want = {
        "/robot/body",
        "/robot/body/legs",
        "/robot/body/goal",
        "/robot/body/feet",
        "/robot/gait",
        "/robot/gait/switch",
        "/robot/clamped",
        "/robot/missed",
        "/robot/events",
        "/robot/command/direction",
        "/robot/command/turn",
        "/robot/command/frequency",
        *(f"/robot/joint/{j}/{k}" for j in JOINT_NAMES for k in ("goal", "present")),
        *(f"/robot/{k}/{j}" for j in JOINT_NAMES for k in ("load", "voltage", "temperature")),
        *(f"/robot/cpg/phase/{leg}" for leg in LEGS),
        *(f"/robot/command/{k}/{leg}" for leg in LEGS for k in ("step_size", "step_height")),
    }
    assert want <= set(rec), sorted(want - set(rec))
    # A walk command has no task command, no body pose, no contacts, no rewards.
    assert not [p for p in rec if p.startswith(("/robot/velocity", "/robot/reward", "/sim"))]
    # One row per cycle line (pose, walk, settle), at the log's times.
    t = np.array([c["t"] for c in cycles])
    for j in JOINT_NAMES:
        assert rows(rec, f"/robot/joint/{j}/goal") == len(cycles)
    np.testing.assert_allclose(times(rec, "/robot/joint/LF_coxa/goal"), t, atol=1e-9)
    np.testing.assert_allclose(times(rec, "/robot/cpg/phase/LF"), t, atol=1e-9)
    # Each servo's reads at the cycles that made them (the latest of a cycle that read a
    # servo twice): present position and load from its motion reads, voltage and temperature
    # from its health reads.
    for k, sid in enumerate(start["ids"]):
        motion, health = {}, {}
        for c in cycles:
            for r in c["reads"]:
                if r["id"] == sid and "position" in r:
                    motion[c["t"]] = r
                if r["id"] == sid and "voltage" in r:
                    health[c["t"]] = r
        assert motion and health
        name = JOINT_NAMES[k]
        got = column(rec, f"/robot/joint/{name}/present", "Scalars:scalars")
        assert [v[0] for _, v in got] == [r["position"] for r in motion.values()]
        np.testing.assert_allclose([x for x, _ in got], list(motion), atol=1e-9)
        assert rows(rec, f"/robot/load/{name}") == len(motion)
        assert rows(rec, f"/robot/voltage/{name}") == len(health)
        volts = column(rec, f"/robot/voltage/{name}", "Scalars:scalars")
        assert [v[0] for _, v in volts] == [r["voltage"] for r in health.values()]
    missed = sum(bool(r.get("missed")) for c in cycles for r in c["reads"])
    assert sum(v[0] for _, v in column(rec, "/robot/missed", "Scalars:scalars")) == missed
    # The events as a text log at their times; the whole recording spans the log's times.
    got = column(rec, "/robot/events", "TextLog:text")
    assert [v[0] for _, v in got] == [f"{e['what']}: {e['detail']}" for e in events]
    np.testing.assert_allclose([x for x, _ in got], [e["t"] for e in events], atol=1e-9)
    every = np.concatenate([times(rec, p) for p in rec if temporal(rec[p])])
    first = min(x["t"] for x in [*cycles, *events])
    last = max(x["t"] for x in [*cycles, *events])
    assert abs(every.min() - first) < 1e-9 and abs(every.max() - last) < 1e-9
    # The pose through the forward kinematics: the walk ends settled in stance, so the last
    # goal pose has every foot at the geometry's neutral foot, and the last present pose
    # within a few ticks of it.
    g = RobotGeometry.paper()
    neutral = np.array([g.neutral_foot(leg) for leg in range(6)])
    _, strips = column(rec, "/robot/body/goal", "LineStrips3D:strips")[-1]
    goal_feet = np.array([s[-1] for s in strips])
    np.testing.assert_allclose(goal_feet, neutral, atol=2e-3)
    _, feet = column(rec, "/robot/body/feet", "Points3D:positions")[-1]
    np.testing.assert_allclose(np.array(feet), neutral, atol=6e-3)
    # The hips are where the geometry mounts them.
    hips = np.array([s[0] for s in strips])
    a = g.mount_angles
    np.testing.assert_allclose(hips[:, :2], g.hip_radius * np.c_[np.cos(a), np.sin(a)])


def test_a_fault_shows_in_the_text_log_at_its_time(tmp_path: Path):
    """Servo 8 falls silent mid-walk, after 150 SYNC_WRITEs (test_robot_faults.py has the
    runtime's side)."""
    with emulator(tmp_path, "--mute", "8@150") as e:
        r, log = walk_on(e, tmp_path, "8", latency_us=TEST_LATENCY_US)
    assert r.returncode == 3, r.stderr
    fault = next(x for x in read_log(log) if x["type"] == "event" and x["what"] == "fault")
    out = tmp_path / "fault.rrd"
    assert record_log(log, out) == []
    rec = read_recording(out)
    texts = column(rec, "/robot/events", "TextLog:text")
    levels = column(rec, "/robot/events", "TextLog:level")
    errors = [(t, x[0]) for (t, x), (_, lv) in zip(texts, levels, strict=True) if lv == ["ERROR"]]
    assert len(errors) == 1, texts
    t, text = errors[0]
    assert abs(t - fault["t"]) < 1e-9
    assert text.startswith("fault: servo 8 (LR femur): no reply to"), text
    after = [x[0] for s, x in texts if s > t]
    assert "stop: holding in stance after the fault" in after
    # The missed replies that led to it are in the recording before it.
    missed = column(rec, "/robot/missed", "Scalars:scalars")
    assert sum(v[0] for s, v in missed if s <= t) >= 3


def test_a_policy_s_task_command_is_logged_and_recorded_against_its_cpg_command(tmp_path: Path):
    """`hexapod replay` logs the task command the policy tracks while it walks; the
    recording plots it with the decoded CPG command and the CPG phases."""
    pol = policy_file(tmp_path / "policy.safetensors")
    log = tmp_path / "tele.jsonl"
    with emulator(tmp_path) as e:
        args = ["--port", e.path, "--config", str(config(tmp_path)), "--duration", "2"]
        r = hexapod(
            "replay", "--policy", str(pol), *args, "--vx", "0.06", "--yaw", "0.2", "--log", str(log)
        )
    assert r.returncode == 0, r.stderr
    cycles = [x for x in read_log(log) if x["type"] == "cycle"]
    walk = [c for c in cycles if c["phase"] == "walk"]
    assert walk and all(c["task"] == [0.06, 0.0, 0.2] for c in walk)
    assert all("task" not in c for c in cycles if c["phase"] != "walk")
    out = tmp_path / "replay.rrd"
    assert record_log(log, out) == []
    rec = read_recording(out)
    for axis, want in (("vx", 0.06), ("vy", 0.0), ("yaw", 0.2)):
        got = column(rec, f"/robot/velocity/{axis}/command", "Scalars:scalars")
        assert [v[0] for _, v in got] == [want] * len(walk)
        np.testing.assert_allclose([t for t, _ in got], [c["t"] for c in walk], atol=1e-9)
    freq = column(rec, "/robot/command/frequency", "Scalars:scalars")
    assert [v[0] for _, v in freq] == [c["command"]["frequency"] for c in cycles]
    assert len({v[0] for _, v in freq}) > 1  # the policy's decoded command moves
    phase = [v[0] for _, v in column(rec, "/robot/cpg/phase/LF", "Scalars:scalars")]
    want = [c["cpg_phase"][0] % (2 * np.pi) for c in cycles]
    np.testing.assert_allclose(phase, want)
    assert len(set(phase)) > len(walk) // 2  # the oscillator runs while walking


def test_damaged_lines_are_reported_by_number_and_the_rest_is_converted(
    walk: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    from hexapod_env.log_replay import read_log as strict_read_log

    lines = walk.read_text().splitlines()
    cycle_rows = [k for k, x in enumerate(lines) if json.loads(x)["type"] == "cycle"]
    bad = list(lines)
    bad[4] = "{not json"
    k = cycle_rows[20]
    broken = json.loads(bad[k])
    del broken["goals"]
    bad[k] = json.dumps(broken)
    bad[-1] = bad[-1][: len(bad[-1]) // 2]  # a last line cut short (power lost)
    damaged = tmp_path / "damaged.jsonl"
    damaged.write_text("\n".join(bad) + "\n")
    out = tmp_path / "damaged.rrd"
    assert main([str(damaged), "--save", str(out)]) == 0
    err = capsys.readouterr().err
    for n, why in ((5, "not a JSON line"), (k + 1, "goals"), (len(bad), "not a JSON line")):
        assert f"{damaged}:{n}: " in err and why in err.split(f"{damaged}:{n}: ")[1], err
    assert "3 line(s)" in err
    problems = record_log(damaged, tmp_path / "again.rrd")
    assert [p.split(":")[1] for p in problems] == ["5", str(k + 1), str(len(bad))]
    rec = read_recording(out)
    n_cycles = len(cycle_rows) - (4 in cycle_rows) - 1
    assert rows(rec, "/robot/joint/LF_coxa/goal") == n_cycles
    events = [x for x in lines if json.loads(x)["type"] == "event"]
    assert rows(rec, "/robot/events") == len(events) - (lines[4] in events)
    # The replay compares whole logs only: it refuses the damaged one, naming the line.
    with pytest.raises(ValueError, match=r"damaged.jsonl:5: not a JSON line"):
        strict_read_log(damaged)
    # Not a log at all: a clear error, no recording.
    other = tmp_path / "other.jsonl"
    other.write_text('{"type": "cycle"}\n')
    assert main([str(other), "--save", str(tmp_path / "other.rrd")]) == 2
    assert "no 'start' line" in capsys.readouterr().err


def test_the_replay_records_the_simulation_under_the_robot_s_paths(walk: Path, tmp_path: Path):
    from hexapod_env.log_replay.__main__ import main as replay_main

    out = tmp_path / "replay.rrd"
    assert replay_main([str(walk), "--rerun", str(out)]) == 0
    rec = read_recording(out)
    sub = {p: {q[len(p) :] for q in rec if q.startswith(p)} for p in ("/robot/", "/sim/")}
    shared = {"joint/LF_coxa/present", "joint/LF_coxa/goal", "body", "body/legs", "body/goal"}
    assert shared <= sub["/robot/"] and shared <= sub["/sim/"]
    joints = {p for p in sub["/robot/"] if p.startswith("joint/")}
    assert joints == {p for p in sub["/sim/"] if p.startswith("joint/")} and len(joints) == 36
    assert {f"contact/{leg}" for leg in LEGS} <= sub["/sim/"]
    cycles = [x for x in read_log(walk) if x["type"] == "cycle" and x["phase"] != "pose"]
    assert rows(rec, "/sim/body") == len(cycles) == rows(rec, "/sim/joint/RM_tibia/present")
    # The simulated body walks forward, as commanded.
    xyz = [v for _, v in column(rec, "/sim/body", "Transform3D:translation")]
    moved = np.array(xyz[-1][0]) - np.array(xyz[0][0])
    assert moved[0] > 0.1 and abs(moved[1]) < 0.03
    # Robot and simulation on one time axis: the present positions agree within a few ticks
    # (test_robot_walk.py's log-replay test) where the robot read them, pooled over the 18 joints
    # (the median of one joint's ~190 reads moves with the emulator's real-time read order).
    d = []
    for j in JOINT_NAMES:
        sim = dict(column(rec, f"/sim/joint/{j}/present", "Scalars:scalars"))
        robot = column(rec, f"/robot/joint/{j}/present", "Scalars:scalars")
        dj = [abs(v[0] - sim[t][0]) for t, v in robot if t in sim]
        assert len(dj) > 100, j
        d += dj
    assert np.median(d) < 6


def test_evaluate_rerun_writes_one_recording_per_controller_and_scenario(tmp_path: Path):
    from train.evaluate import CALIBRATED, evaluate
    from train.protocol import CLOSED_LOOP

    rep = evaluate(
        [],
        tmp_path,
        {"max_episode_s": 1.0},
        episodes=2,
        workers=1,
        videos=False,
        scenarios={"flat": {}, "slope": {"terrain": "slope"}},
        grid=False,
        recovery=False,
        oracle_episodes=2,
        rerun=True,
    )
    made = rep["meta"]["recordings"]
    assert sorted(Path(p).name for p in made) == sorted(
        f"{c}_{s}.rrd" for c in [*CALIBRATED, *CLOSED_LOOP] for s in ("flat", "slope")
    )
    rec = read_recording(tmp_path / "rerun" / "tripod_flat.rrd")
    want = {
        "/sim/body",
        "/sim/body/legs",
        "/sim/trajectory",
        "/sim/gait",
        *(f"/sim/contact/{leg}" for leg in LEGS),
        *(f"/sim/velocity/{a}/{k}" for a in ("vx", "vy", "yaw") for k in ("command", "measured")),
        *(f"/sim/reward/{r}" for r in ("velocity", "yaw", "energy", "stability", "fall", "total")),
    }
    assert want <= set(rec), sorted(want - set(rec))
    steps = 10  # 1 s of 0.1 s policy steps
    assert rows(rec, "/sim/body") == steps + 1  # and the state after the reset
    assert rows(rec, "/sim/reward/total") == rows(rec, "/sim/velocity/vx/measured") == steps
    np.testing.assert_allclose(times(rec, "/sim/reward/total"), np.arange(1, steps + 1) / 10)
    # The recorded episode is the report's first test episode: its rewards sum to its return.
    total = sum(v[0] for _, v in column(rec, "/sim/reward/total", "Scalars:scalars"))
    first = rep["summary"]["tripod"]["flat"]["returns"][0]
    assert total == pytest.approx(first, abs=1e-6)
    # Contacts are 0 or 1, and the tripod's feet take turns: each foot is off the ground
    # at some step and on it at another.
    contacts = [v[0] for _, v in column(rec, "/sim/contact/LF", "Scalars:scalars")]
    assert set(contacts) == {0.0, 1.0}
    gait = {v[0] for _, v in column(rec, "/sim/gait", "Scalars:scalars")}
    assert gait == {3.0}  # tripod throughout (gait_names() index)
