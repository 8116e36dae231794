"""Trained policies on the robot: `hexapod replay` of an exported policy on the emulated bus
and the policies it refuses, and `RealHexapodEnv`, the simulated env's interface on the
robot runtime."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from hexapod_env.core import RobotGeometry
from robot_harness import (
    Emu,
    config,
    emulator,
    hexapod,
    policy_file,
    read_log,
    torque_on_writes,
)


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
    # A new command every 5 cycles (policy_dt_s 0.1 s at 50 Hz), decoded from the action.
    changes = [k for k in range(1, len(walk)) if walk[k]["command"] != walk[k - 1]["command"]]
    assert changes and all(k % 5 == 0 for k in changes), changes
    # Decoded with the env's ranges: step sizes in [0, 0.08] m, frequency in [0.5, 2] Hz.
    for c in walk:
        assert all(0.0 <= s <= 0.08 for s in c["command"]["step_size"])
        assert 0.5 <= c["command"]["frequency"] <= 2.0
    assert len({c["command"]["frequency"] for c in walk}) > 1  # the policy's output moves


def test_replay_refuses_a_policy_the_robot_cannot_feed(tmp_path: Path):
    from hexapod_env.core import BatchEngine

    n = BatchEngine.observation_structure(False)["task_command"][1]
    # A policy of 0.1.0 (101 inputs: no state estimate) and one with the IMU block.
    for dim in (101, n + 10):
        pol = policy_file(tmp_path / "p.safetensors", obs_dim=dim)
        r = hexapod(
            "replay",
            "--policy",
            str(pol),
            "--port",
            "/dev/null",
            "--config",
            str(config(tmp_path)),
        )
        assert r.returncode == 1
        # Refused before the port is opened (here /dev/null, which would not open).
        want = f"the policy takes {dim} observations; the robot provides {n}"
        assert want in r.stderr, r.stderr


def test_replay_refuses_a_policy_file_without_its_pipeline_spec(tmp_path: Path):
    pol = policy_file(tmp_path / "p.safetensors", spec=None)
    r = hexapod("replay", "--policy", str(pol), "--port", "/dev/null")
    assert r.returncode == 1
    assert "(format hexapod-policy version 1) carries no pipeline_spec" in r.stderr, r.stderr
    assert "export it again" in r.stderr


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
    st = sim.observation_structure
    n = st["task_command"][1]
    assert env.action_space == sim.action_space
    assert env.observation_space.shape == sim.observation_space.shape == (n,)
    assert env.observation_structure == st
    obs, info = env.reset()
    assert obs.shape == (n,) and np.isfinite(obs).all()
    env.set_task_command(0.06, 0.0, 0.0)
    base = FixedGaitBaseline(env, "tripod")  # type: ignore[arg-type]
    seen = []
    for _ in range(15):
        obs, reward, term, trunc, info = env.step(base.predict(obs)[0])
        assert not term and not trunc and reward == 0.0 and info["fault"] is None
        seen.append(obs.copy())
    assert obs[slice(*st["task_command"])].tolist() == [0.06, 0.0, 0.0]
    amplitudes = obs[slice(*st["amplitude"])]
    assert amplitudes.min() > 0.005  # the CPG is walking
    # Joint positions come from the servo telemetry, inside the joint limits.
    lim = np.tile(RobotGeometry.paper().joint_limits, (6, 1))
    assert ((obs[:18] >= lim[:, 0] - 0.02) & (obs[:18] <= lim[:, 1] + 0.02)).all()
    env.close()
    lines = read_log(log)
    walk = [c for c in lines if c["type"] == "cycle" and c["phase"] == "walk"]
    assert len(walk) == 15 * 5
    # The observation's state estimate is the one the runtime logged at the end of the
    # step's last cycle: the same core function of the same readings.
    for k, o in enumerate(seen):
        est = walk[5 * k + 4]["estimate"]
        assert o[slice(*st["contact"])].tolist() == est["contact"], k
        assert o[slice(*st["odometry"])].tolist() == est["odometry"], k
    assert lines[-1]["type"] == "summary"
    assert [x["detail"] for x in lines if x["type"] == "event"][-1] == "settled in stance"


def test_the_robot_and_the_simulation_decode_an_action_sequence_to_the_same_commands(
    emu: Emu, tmp_path: Path
):
    """One policy step for every driver: the same actions, through RealHexapodEnv on the
    emulated robot and through the simulation engine, give the same commands, number for
    number; a refused action changes neither."""
    from hexapod_env import RealHexapodEnv
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    rng = np.random.default_rng(5)
    actions = rng.uniform(-1.0, 1.0, (12, 9))
    log = tmp_path / "tele.jsonl"
    env = RealHexapodEnv(config=config(tmp_path), port=emu.path, log=log, action_mode="shared")
    sim = HexapodCPGEnv(action_mode="shared")
    env.reset()
    sim.reset(seed=0)
    sim_commands, gaits = [], []
    for k, a in enumerate(actions):
        if k == 6:
            bad = a.copy()
            bad[4] = np.nan
            with pytest.raises(ValueError, match="action"):
                env.step(bad)
            with pytest.raises(ValueError, match="action"):
                sim.step(bad)
        env.step(a)
        sim.step(a)
        c = sim.batch.engine.command(0)
        sim_commands.append({key: np.asarray(v).tolist() for key, v in c.items()})
        gaits.append((env.runtime.gait, c["gait"]))
    env.close()
    walk = [c for c in read_log(log) if c["type"] == "cycle" and c["phase"] == "walk"]
    assert len(walk) == 12 * env.ticks
    for k, want in enumerate(sim_commands):
        for cycle in walk[k * env.ticks : (k + 1) * env.ticks]:
            assert cycle["command"] == want, (k, cycle["command"], want)
    assert all(robot == simulated for robot, simulated in gaits)
    assert len({g for g, _ in gaits}) > 1  # the sequence switches gaits
    # The goal bytes the robot sent are the core controller's for those commands, tick for
    # tick (the simulation's servos are driven by the same controller).
    from hexapod_env.core import Controller

    ctl = Controller()
    dt = sim.batch.engine.resolved["control_dt_s"]
    for k, want in enumerate(sim_commands):
        ctl.set_command(**want)
        for j, cycle in enumerate(walk[k * env.ticks : (k + 1) * env.ticks]):
            goals = ctl.step(dt)["servo_goals"].tolist()
            assert cycle["goals"] == goals, (k, j)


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


def test_real_env_refuses_a_spec_the_config_does_not_run(tmp_path: Path):
    from hexapod_env import RealHexapodEnv
    from hexapod_env.core import pipeline_spec, robot_spec_difference

    trained = pipeline_spec('[action]\nmode = "shared"\n[cpg]\nalpha = 12.0\n')
    assert robot_spec_difference(None, trained) == "cpg.alpha: 12.0 against 15.0"
    with pytest.raises(ValueError, match=r"another pipeline than the config.s: cpg.alpha: 12.0"):
        RealHexapodEnv(config=config(tmp_path), port="/dev/null", spec=trained)
    fitting = config(tmp_path, "\n[controller.cpg]\nalpha = 12.0\n")
    assert robot_spec_difference(str(fitting), trained) is None


def test_real_env_faults_arrive_as_values_with_the_servo_the_reading_and_the_limit(
    tmp_path: Path,
):
    """A refused start raises ServoFaultError carrying the ServoFault; a fault mid-walk ends
    the episode with the ServoFault in info["fault"]."""
    from hexapod_env import RealHexapodEnv, ServoFault, ServoFaultError

    with emulator(tmp_path, "--hot", "8:67") as e:
        env = RealHexapodEnv(config=config(tmp_path), port=e.path, action_mode="shared")
        with pytest.raises(ServoFaultError) as refused:
            env.reset()
        env.close()
    f = refused.value.fault
    assert isinstance(f, ServoFault) and isinstance(refused.value, RuntimeError)
    assert (f.servo_id, f.joint) == (8, 7)
    if f.kind == "temperature":
        assert f.reading == 67.0 and f.limit[1] < 67.0
    else:  # the overheating alarm bit came first
        assert f.kind == "status" and f.alarms == ["overheating"]
    assert str(f) == f.message and f.message in str(refused.value)

    with emulator(tmp_path, "--mute", "8@100") as e:
        env = RealHexapodEnv(config=config(tmp_path), port=e.path, action_mode="shared")
        obs, _ = env.reset()
        env.set_task_command(0.06, 0.0, 0.0)
        for _ in range(200):
            obs, _, term, _, info = env.step(np.zeros(env.action_space.shape))
            if term:
                break
        env.close()
    f = info["fault"]
    assert term and isinstance(f, ServoFault)
    assert (f.kind, f.servo_id, f.joint) == ("no_reply", 8, 7)
    assert f.reading >= f.limit[1] + 1 and f.alarms == []
    assert f.message.startswith("servo 8 (LR femur): no reply to")


POLICIES = sorted((Path(__file__).resolve().parents[1] / "policies").glob("*.safetensors"))


@pytest.mark.parametrize("path", POLICIES, ids=[p.stem for p in POLICIES])
def test_a_shipped_policy_walks_in_simulation_and_replays_on_the_emulated_robot(
    path: Path, emu: Emu, tmp_path: Path
):
    """The trained policies in policies/ run without training: through the Rust core in
    the simulated env built from the pipeline spec the file carries (the one record of how
    the policy acts and observes), and with `hexapod replay` on the emulated bus."""
    from hexapod_env.core import Policy
    from hexapod_env.envs.cpg_env import HexapodCPGEnv
    from train.export import RustPolicy

    env = HexapodCPGEnv(spec=Policy(str(path)).metadata["pipeline_spec"])
    policy = RustPolicy(path)
    obs, _ = env.reset(seed=0)
    obs = env.pin_command([0.08, 0.0, 0.0])
    for _ in range(30):
        obs, _, term, _, info = env.step(policy.predict(obs)[0])
        assert not term
    assert info["distance"] > 0.1, info["distance"]  # it walks
    log = tmp_path / "tele.jsonl"
    r = hexapod(
        "replay",
        "--policy",
        str(path),
        "--port",
        emu.path,
        "--config",
        str(config(tmp_path)),
        "--duration",
        "1",
        "--vx",
        "0.08",
        "--log",
        str(log),
    )
    assert r.returncode == 0, r.stderr
    walk = [c for c in read_log(log) if c["type"] == "cycle" and c["phase"] == "walk"]
    assert len(walk) > 30 and all(c["task"] == [0.08, 0.0, 0.0] for c in walk)
