"""Calibrated fixed CPG baselines: the shipped tables, the fit's pieces, held-command tracking."""

import json
import math

import numpy as np
import pytest

import hexapod_env
from hexapod_env.baselines import (
    BASELINES,
    CALIBRATION_FILE,
    DIRECTIONS,
    GAITS,
    CalibratedGaitBaseline,
    CalibratedSpeedRule,
    ClosedLoopGaitBaseline,
    DamageRuleBaseline,
    DamageTeacher,
    FixedGaitBaseline,
    load_calibration,
    make_baseline,
)
from hexapod_env.core import ActionDecoder
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from train import seeds
from train.calibrate import schedule, speed_rule


def test_the_calibration_ships_in_the_package_and_covers_every_gait():
    from pathlib import Path

    assert CALIBRATION_FILE.is_relative_to(Path(hexapod_env.__file__).parent)
    cal = load_calibration()
    assert set(cal["gaits"]) == set(GAITS)
    for g, t in cal["gaits"].items():
        s = np.array(t["foot_speed_mps"])
        assert s[0] == 0.0 and np.all(np.diff(s) > 0), g
        assert set(t["speed_mps"]) == set(DIRECTIONS) and set(t["yaw_rate_radps"]) == {
            "left",
            "right",
        }
        lo, hi = HexapodCPGEnv().frequency_range_hz
        assert all(lo <= f <= hi for f in t["frequency_hz"]), g
    rule = cal["speed_rule"]
    assert len(rule["gaits"]) == len(rule["thresholds_mps"]) + 1
    assert rule["thresholds_mps"] == sorted(rule["thresholds_mps"])
    order = [GAITS.index(g) for g in rule["gaits"]]
    assert order == sorted(order)  # slower gaits at slower speeds
    assert set(cal["oracle"]) >= {"flat", "rough", "slope", "leg_disabled"}
    assert all(o["gait"] in GAITS for o in cal["oracle"].values())
    # Calibrated on validation seeds only.
    used = [s for pair in cal["fit"]["seeds"].values() for s in pair]
    assert all(s in seeds.VALIDATION for s in used), used
    # The closed-loop baselines' gains, fitted by the same run to these tables (without
    # them every `<gait>_closed_loop` walks open-loop).
    closed = cal["closed_loop"]
    assert set(closed) >= set(GAITS) and closed["command"] == cal["command"]
    assert all(set(closed[g]) >= {"kp_velocity", "ki_velocity", "kp_yaw", "ki_yaw"} for g in GAITS)
    assert all(s in seeds.VALIDATION for s in closed["fit"]["seeds"])
    # Nothing of the run that made it: a rerun writes the same file, so what reads it stays
    # current (its wall times are in the log and in results/calibration/manifest.json).
    assert "wall_time" not in json.dumps(cal)


def test_every_baseline_is_made_by_name_and_a_bad_name_is_refused():
    env = HexapodCPGEnv(action_mode="per_leg_posture")
    kinds = {name: type(make_baseline(name, env)) for name in BASELINES}
    assert kinds["damage_rule"] is DamageRuleBaseline
    # The damage rule's gait and posture need the posture action table.
    with pytest.raises(ValueError, match="action_mode = 'per_leg_posture', not 'per_leg'"):
        make_baseline("damage_rule", HexapodCPGEnv())
    with pytest.raises(ValueError, match="takes no options"):
        make_baseline("tripod", env, options={"posture_scale": 1.0})
    assert kinds["tripod"] is CalibratedGaitBaseline
    assert kinds["speed_rule"] is CalibratedSpeedRule
    assert kinds["tripod_uncalibrated"] is FixedGaitBaseline
    assert kinds["tripod_closed_loop"] is ClosedLoopGaitBaseline
    with pytest.raises(ValueError, match="expected one of"):
        make_baseline("tripod_calibrated", env)


def test_the_closed_loop_baseline_corrects_by_the_odometry_and_forgets_on_reset():
    env = HexapodCPGEnv()
    obs, _ = env.reset(seed=seeds.CALIBRATION.start)
    gains = {"kp_velocity": 0.5, "ki_velocity": 1.0, "kp_yaw": 1.0, "ki_yaw": 0.0}
    b = ClosedLoopGaitBaseline(env, "tripod", gains={**gains, "filter_s": 0.0})
    st = env.observation_structure
    odo, task = slice(*st["odometry"]), slice(*st["task_command"])
    o = np.array(obs)
    o[task] = [0.1, 0.0, 0.2]
    o[odo] = [0.06, 0.0, 0.3]  # too slow, turning too fast
    vx, vy, w = b.update(o)
    # P: 0.1 + 0.5 · 0.04 + I: 1.0 · 0.04 · 0.1 s; the yaw rate: 0.2 + 1.0 · (−0.1).
    assert vx == pytest.approx(0.1 + 0.02 + 0.004) and vy == pytest.approx(0.0)
    assert w == pytest.approx(0.1)
    assert b.update(o)[0] == pytest.approx(0.1 + 0.02 + 0.008)  # the integral grows
    # A new command clears the integral; a standing command stays standing.
    o[task] = [0.05, 0.0, 0.0]
    assert b.update(o)[0] == pytest.approx(0.05 - 0.5 * 0.01 - 0.001)
    o[task] = [0.0, 0.0, 0.0]
    assert b.update(o) == (0.0, 0.0, 0.0)
    b.reset()
    assert b.integral.tolist() == [0.0, 0.0, 0.0] and b.last_command is None
    # The corrected command is what the calibrated gait is asked for: the open-loop gait
    # given the corrected command acts the same.
    o[task] = [0.1, 0.0, 0.1]
    o[odo] = [0.07, 0.0, 0.2]
    action, _ = b.predict(o)
    asked = np.array(o)
    asked[task] = b.corrected
    assert b.corrected[0] > 0.1 and b.corrected[2] < 0.1
    open_loop = CalibratedGaitBaseline(env, "tripod")
    assert np.array_equal(action, open_loop.predict(asked)[0])
    assert not np.array_equal(action, open_loop.predict(o)[0])
    # With zero gains it is the open-loop baseline.
    zero = dict.fromkeys(gains, 0.0) | {"filter_s": 0.2}
    assert np.array_equal(
        ClosedLoopGaitBaseline(env, "tripod", gains=zero).predict(o)[0], open_loop.predict(o)[0]
    )
    with pytest.raises(ValueError, match="gains\\['ki_yaw'\\] = -1.0"):
        ClosedLoopGaitBaseline(env, "tripod", gains={**gains, "ki_yaw": -1.0, "filter_s": 0.2})
    with pytest.raises(ValueError, match="missing filter_s"):
        ClosedLoopGaitBaseline(env, "tripod", gains=gains)


def test_directions_between_the_tables_blend_with_weights_summing_to_one():
    b = CalibratedGaitBaseline(HexapodCPGEnv(), "tripod")
    assert b._neighbours(0.0) == [("forward", 1.0), ("left", 0.0)]
    for delta in np.linspace(-math.pi, math.pi, 17):
        (d1, w1), (d2, w2) = b._neighbours(float(delta))
        assert w1 + w2 == pytest.approx(1.0)
        assert {d1, d2} <= set(DIRECTIONS)
    (d1, w1), (d2, w2) = b._neighbours(-math.pi / 4)  # between right and forward
    assert {d1, d2} == {"right", "forward"} and w1 == pytest.approx(0.5)


def test_a_standstill_command_stands_still():
    env = HexapodCPGEnv()
    obs = np.zeros(env.observation_space.shape)
    cmd = make_baseline("rice", env).command(obs)
    assert cmd["step_size"] == 0.0 and cmd["step_height"] == 0.0 and cmd["turn"] == 0.0


def _held_speed(base, env, vx: float, seconds: float = 8.0) -> float:
    """Mean forward speed over the second half of a held forward command."""
    obs, _ = env.reset(seed=seeds.CALIBRATION.start)
    i = env.command_index
    vel = []
    for k in range(round(seconds / env.policy_dt_s)):
        obs = np.array(obs)
        obs[i : i + 3] = [vx, 0.0, 0.0]
        obs, _, term, _, info = env.step(base.predict(obs)[0])
        assert not term
        if k * env.policy_dt_s >= seconds / 2:
            vel.append(info["velocity"][0])
    return float(np.mean(vel))


@pytest.mark.parametrize("gait", ["wave", "tetrapod", "tripod"])
def test_calibration_brings_a_held_speed_closer_to_the_command(gait: str):
    """Measured at 0.08 m/s (uncalibrated → calibrated): wave 0.0755 → 0.0800, tetrapod
    0.0688 → 0.0809, tripod 0.0727 → 0.0801 m/s (rice was already at 0.0802: 0.0792)."""
    env = HexapodCPGEnv()
    before = _held_speed(make_baseline(f"{gait}_uncalibrated", env), env, 0.08)
    after = _held_speed(make_baseline(gait, env), env, 0.08)
    assert abs(after - 0.08) < 0.004, after
    assert abs(after - 0.08) < 0.5 * abs(before - 0.08), (before, after)


def _row(f: float, a: float, vx: float, spread: float = 0.01) -> dict:
    return {
        "frequency_hz": f,
        "step_size_m": a,
        "vx_mps": vx,
        "v_spread_mps": spread,
        "yaw_spread_radps": 0.0,
        "power_w": 10.0 * f * a,
        "stability": 0.0,
        "fell": False,
    }


def test_the_schedule_reaches_each_speed_with_non_decreasing_frequency():
    # Two frequencies; the slow one reaches 0.04 m/s at most, the fast one more.
    rows = [_row(0.5, a, 0.5 * a) for a in (0.02, 0.04, 0.06, 0.08)]
    rows += [_row(1.0, a, 1.0 * a, spread=0.02) for a in (0.02, 0.04, 0.06, 0.08)]
    w = {"velocity": 1.0, "yaw": 0.5, "energy": 0.05}
    sched = schedule(rows, w, 0.1)
    speeds = [v for v, _, _ in sched]
    freqs = [f for _, f, _ in sched]
    assert speeds[-1] == pytest.approx(0.08)  # the fast frequency's reach ends it
    assert freqs == sorted(freqs) and freqs[0] == 0.5 and freqs[-1] == 1.0
    for v, f, a in sched:
        assert a * f == pytest.approx(v)  # on these rows v = a ν


def test_the_speed_rule_takes_the_gait_with_the_most_reward_per_bin_in_order():
    # wave earns most below 0.03 m/s, rice from 0.03 on, tripod never: thresholds at 0.03.
    speeds = list(np.linspace(0.0005, 0.0995, 100))  # bin centres of 1 mm/s
    res = {
        "wave": {"speeds": speeds, "rewards": [1.0 if v < 0.03 else 0.0 for v in speeds]},
        "tetrapod": {"speeds": speeds, "rewards": [0.1] * len(speeds)},
        "rice": {"speeds": speeds, "rewards": [0.0 if v < 0.03 else 1.0 for v in speeds]},
        "tripod": {"speeds": speeds, "rewards": [0.5] * len(speeds)},
    }
    rule = speed_rule(res, ["wave", "tetrapod", "rice", "tripod"])
    assert rule["gaits"] == ["wave", "rice"] and rule["thresholds_mps"] == [0.03]


def test_a_held_command_is_measured_along_its_direction():
    """Measured: tripod at 1 Hz, 4 cm: 0.073 m/s forward (slip ratio 0.91); backward the
    same speed the other way; turning on the spot 0.25 rad/s and no translation."""
    from train.envelope import hold

    env = HexapodCPGEnv()
    fwd = hold(env, "tripod", 0.04, 1.0)
    back = hold(env, "tripod", 0.04, 1.0, direction_rad=math.pi)
    turn = hold(env, "tripod", 0.04, 1.0, turn=1.0)
    assert 0.8 < fwd.slip_ratio < 1.0 and abs(fwd.vy_mps) < 0.005, fwd
    assert back.vx_mps < -0.06 and 0.8 < back.slip_ratio < 1.0, back
    assert turn.yaw_rate_radps > 0.15 and math.hypot(turn.vx_mps, turn.vy_mps) < 0.01, turn


def test_the_envelope_keeps_the_fastest_measurement_without_a_fall():
    from train.envelope import envelope

    def row(f: float, vx: float, fell: bool = False) -> dict:
        return {
            "gait": "rice",
            "motion": "forward",
            "direction_rad": 0.0,
            "turn": 0.0,
            "frequency_hz": f,
            "step_size_m": 0.08,
            "vx_mps": vx,
            "vy_mps": 0.0,
            "yaw_rate_radps": 0.0,
            "fell": fell,
        }

    env = envelope([row(1.0, 0.10), row(2.0, 0.18), row(1.5, 0.30, fell=True)])
    assert env["rice"]["forward"] == {"speed": 0.18, "frequency_hz": 2.0, "step_size_m": 0.08}


def test_evaluate_refuses_unusable_arguments():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "train.evaluate", *args],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=120,
        )

    r = run("--baselines-only")
    assert r.returncode == 2 and "needs --out" in r.stderr, r.stderr
    r = run("--runs", str(root / "no_such_runs_*"))
    assert r.returncode == 2 and "matches no folder" in r.stderr, r.stderr
    r = run("--baselines-only", "--out", "x", "--scenarios", "moon")
    assert r.returncode == 2 and "known are flat" in r.stderr, r.stderr


def test_an_ablations_gait_lock_holds_its_policy_not_the_baselines_it_is_compared_with():
    """A run locked to the tripod (gait_hysteresis 2) is evaluated beside the baselines in
    the baselines' own env: the lock would make every fixed gait walk the tripod."""
    from train.evaluate import env_kwargs_for

    run_kwargs = {"action_mode": "shared", "gait_hysteresis": 2.0}
    assert env_kwargs_for({"kind": "policy"}, run_kwargs) == run_kwargs
    own = env_kwargs_for({"kind": "baseline", "name": "rice"}, run_kwargs)
    assert own == {"action_mode": "shared"}
    gaits = {}
    for label, kwargs in (("locked", run_kwargs), ("own", own)):
        env = HexapodCPGEnv(**kwargs)
        obs, _ = env.reset(seed=seeds.VALIDATION[0])
        rice = make_baseline("rice", env)
        for _ in range(3):
            obs, _, _, _, info = env.step(rice.predict(obs)[0])
        gaits[label] = info["gait"]
    assert gaits == {"locked": "tripod", "own": "rice"}


@pytest.mark.parametrize("mode", ["per_leg", "shared", "per_leg_posture"])
def test_a_baselines_action_decodes_to_its_command(mode: str):
    """The core's encoder speaks each action table: the action decodes to the command."""
    env = HexapodCPGEnv(action_mode=mode)
    dec = ActionDecoder(action_mode=mode)
    cmd = {
        "gait": "rice", "step_size": 0.03, "step_height": 0.02, "direction": 0.4,
        "turn": -0.2, "frequency": 1.25,
    }  # fmt: skip
    if mode == "per_leg_posture":
        cmd |= {
            "gait": "four_leg:LF+LM", "step_size": [0, 0, 0.03, 0.03, 0.03, 0.03],
            "body_height": -0.01, "body_shift": [0.02, -0.03],
            "foot_radial": [0.0, 0.01, -0.02, 0.0, 0.0, 0.03], "foot_tangential": -0.02,
        }  # fmt: skip
    a = env.batch.engine.encode_action(**cmd)
    assert a.shape == env.action_space.shape
    got = dec.decode(a.tolist())
    for k, v in cmd.items():
        if k == "gait":
            want = "four_leg:LR+RF+RM+RR" if mode == "per_leg_posture" else v
            assert got[k] == want
        else:
            shape = np.shape(got[k])
            np.testing.assert_allclose(got[k], np.broadcast_to(v, shape), atol=1e-12)


def test_the_damage_rule_finds_the_lost_legs_and_walks_the_four_leg_gait():
    env = HexapodCPGEnv(action_mode="per_leg_posture", failed_legs=(0, 1), failure_time_s=1.0)
    rule = DamageRuleBaseline(env)
    obs, _ = env.reset(seed=seeds.DAMAGE.start)
    rule.reset()
    gaits = []
    for _ in range(60):
        obs, _, term, _, info = env.step(rule.predict(obs)[0])
        gaits.append(str(info["gait"]))
        assert not term
    # Found from the contact estimate alone, within the detection window after the failure.
    assert rule.lost == (0, 1)
    assert gaits[0] == "tripod" or gaits[0] in GAITS
    assert gaits[-1] == "four_leg"
    cmd = rule.command(obs)
    assert cmd["gait"] == "four_leg:0+1"
    assert cmd["step_size"][0] == cmd["step_size"][1] == 0.0
    assert cmd["body_shift"] != [0.0, 0.0]
    # A new episode forgets the legs.
    rule.reset()
    assert rule.lost == ()


def test_the_damage_teacher_is_told_the_lost_legs():
    env = HexapodCPGEnv(action_mode="per_leg_posture")
    obs, _ = env.reset(seed=seeds.DAMAGE.start)
    t = DamageTeacher(env)
    dec = ActionDecoder(action_mode="per_leg_posture")
    intact = dec.decode(t.predict(obs)[0].tolist())
    lost = ActionDecoder(action_mode="per_leg_posture").decode(
        t.predict_for(obs, (4, 3))[0].tolist()
    )
    assert intact["gait"] == "tetrapod" and intact["body_shift"] == [0.0, 0.0]
    assert lost["gait"].startswith("four_leg:") and lost["step_size"][3] == 0.0
    with pytest.raises(ValueError, match="posture_scale = 2"):
        DamageTeacher(env, posture_scale=2.0)
