"""The opt-in servo parameters (``servo_params=``) and the servo fit (``hexapod_env.sysid``)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env  # noqa: F401
from hexapod_env.envs.servo_model import (
    NO_LOAD_SPEED_RAD_S,
    SetpointFilter,
    SimServoParams,
    servo_params_of_config,
)
from hexapod_env.sysid import read_sysid_log


def test_defaults_are_the_model_and_leave_the_env_unchanged():
    a = gym.make("HexapodCPG-v0")
    b = gym.make("HexapodCPG-v0", servo_params=SimServoParams())
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    assert np.array_equal(oa, ob)
    act = a.action_space.sample()
    for _ in range(3):
        ra = a.step(act)
        rb = b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
    assert b.unwrapped.batch.servo_filter is None


def test_a_params_file_reaches_the_model_and_bad_files_name_the_field(tmp_path: Path):
    f = tmp_path / "servo.toml"
    f.write_text(
        "kp_nm_rad = 12.5\narmature_kg_m2 = 0.009\nbacklash_rad = 0.01\nkv_nm_s_rad = 0.1\n"
    )
    env = gym.make("HexapodCPG-v0", servo_params=str(f))
    m = env.unwrapped.batch.models[0]
    assert np.allclose(m.actuator_gainprm[:, 0], 12.5)
    assert np.allclose(m.actuator_biasprm[:, 1], -12.5)
    assert np.allclose(m.actuator_biasprm[:, 2], -0.1)
    dofs = m.jnt_dofadr[m.actuator_trnid[:, 0]]
    assert np.allclose(m.dof_armature[dofs], 0.009)
    assert env.unwrapped.batch.servo_filter is not None
    env.reset(seed=0)
    obs, *_ = env.step(env.action_space.sample())
    assert np.isfinite(obs).all()
    with pytest.raises(
        ValueError, match=r"servo_params.kp_nm_rad = 500 is out of range: allowed 0.1 ..= 200"
    ):
        SimServoParams.load("kp_nm_rad = 500.0")
    with pytest.raises(ValueError, match="servo_params.kp: unknown key: allowed kp_nm_rad, "):
        SimServoParams.load({"kp": 3.0})
    with pytest.raises(ValueError, match="servo_params.delay_s = True: expected a number"):
        SimServoParams(delay_s=True)
    with pytest.raises(ValueError, match=r"servo_params.backlash_rad = NaN is out of range"):
        SimServoParams().replace(backlash_rad=float("nan"))
    with pytest.raises(OSError, match="servo_params: cannot read"):
        SimServoParams.load(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="delay_s"):
        gym.make("HexapodCPG-v0", servo_params="delay_s = -1.0")


def test_the_filter_limits_speed_plays_the_backlash_and_delays():
    dt = 0.002
    p = SimServoParams(max_speed_rad_s=1.0, backlash_rad=0.02, delay_s=0.005)
    f = SetpointFilter(p, 1, 1, dt)
    f.reset(0, [0.0])
    sp = np.full((1, 100, 1), 0.5)
    f.apply(sp)
    # 1 rad/s for 0.2 s is 0.2 rad, less the half gap 0.01, 2.5 steps late.
    want = 1.0 * dt * (100 - 2.5) - 0.01
    assert sp[0, -1, 0] == pytest.approx(want, abs=1e-9)
    assert np.all(np.diff(sp[0, :, 0]) <= 1.0 * dt + 1e-12)
    # Inside the gap a reversal does not move the set-point.
    back = np.full((1, 5, 1), sp[0, -1, 0] + 0.01 - 0.015)
    before = f.played(0).copy()
    f.apply(back)
    assert np.array_equal(f.played(0), before)
    assert SimServoParams().max_speed_rad_s == NO_LOAD_SPEED_RAD_S


def reference_filter(
    p: SimServoParams, q0: np.ndarray, setpoints: np.ndarray, dt: float
) -> np.ndarray:
    """The set-point path in NumPy, written from its definition (speed limit, then the
    backlash's play, then the delay, linear between physics steps): the oracle of the
    core's filter. ``setpoints`` (n, steps, nu); returns the filtered copy."""
    n, steps, nu = setpoints.shape
    delay = p.delay_s / dt
    whole = int(np.floor(delay))
    frac = delay - whole
    size = whole + 2
    lim, play = np.array(q0, dtype=float), np.array(q0, dtype=float)
    hist = np.repeat(np.asarray(q0, dtype=float)[:, None, :], size, axis=1)
    out = setpoints.copy()
    head = 0
    for s in range(steps):
        lim += np.clip(setpoints[:, s] - lim, -p.max_speed_rad_s * dt, p.max_speed_rad_s * dt)
        np.clip(play, lim - 0.5 * p.backlash_rad, lim + 0.5 * p.backlash_rad, out=play)
        head = (head + 1) % size
        hist[:, head] = play
        a, b = hist[:, (head - whole) % size], hist[:, (head - whole - 1) % size]
        out[:, s] = (1.0 - frac) * a + frac * b
    return out


@pytest.mark.parametrize("delay_s", [0.0, 0.003, 0.0071])
def test_the_core_filter_equals_its_definition_bit_for_bit(delay_s: float):
    """Three envs of 18 servos over two calls (the history carries across them), then one
    env alone (a replay): every value equal to the NumPy definition's."""
    dt = 0.002
    p = SimServoParams(max_speed_rad_s=2.5, backlash_rad=0.013, delay_s=delay_s)
    rng = np.random.default_rng(7)
    q0 = rng.uniform(-0.5, 0.5, (3, 18))
    sp = np.cumsum(rng.normal(0.0, 0.01, (3, 120, 18)), axis=1) + q0[:, None, :]
    want = reference_filter(p, q0, sp, dt)
    with pytest.raises(ValueError, match="setpoints must be a C-contiguous array"):
        SetpointFilter(p, 3, 18, dt).apply(sp.copy()[:, :50])
    first = np.ascontiguousarray(sp[:, :50])
    second = np.ascontiguousarray(sp[:, 50:])
    f2 = SetpointFilter(p, 3, 18, dt)
    for i in range(3):
        f2.reset(i, q0[i])
    f2.apply(first)
    f2.apply(second)
    assert np.array_equal(np.concatenate([first, second], axis=1), want)
    alone = np.ascontiguousarray(sp[1:2])
    f3 = SetpointFilter(p, 3, 18, dt)
    f3.reset(1, q0[1])
    f3.apply(alone, 1)
    assert np.array_equal(alone, want[1:2])
    with pytest.raises(ValueError, match=r"expected \(k, steps, 18\) with env \+ k <= 3"):
        f3.apply(alone, 3)


def sysid_log(tmp_path: Path, seconds: float, span: int) -> Path:
    lines = [
        {"type": "start", "t": 0.0, "loop_hz": 100.0, "baud": 1000000, "ids": list(range(1, 19))},
        {"type": "sysid", "signs": [1.0] * 18, "offsets_rad": [0.0] * 18, "legs": [0]},
    ]
    n = int(seconds * 100)
    for i in range(n):
        goals = [[512, 100] for _ in range(18)]
        goals[1][0] = 512 + int(span * np.sin(i / 20))
        reads = [{"id": k + 1, "t": i / 100 + 0.001, "position": goals[k][0]} for k in range(3)]
        lines.append(
            {"type": "cycle", "phase": "sysid", "t": i / 100, "goals": goals, "reads": reads}
        )
    f = tmp_path / "sysid.jsonl"
    f.write_text("\n".join(json.dumps(x) for x in lines))
    return f


def test_short_unexcited_and_foreign_logs_are_refused_with_the_reason(tmp_path: Path):
    with pytest.raises(ValueError, match=r"too short: 2.99 s of excitation, at least 5.0 s"):
        read_sysid_log(sysid_log(tmp_path, 3.0, 40))
    with pytest.raises(ValueError, match="joint LF coxa has no excitation: its goals span 0 ticks"):
        read_sysid_log(sysid_log(tmp_path, 6.0, 40))
    bad = tmp_path / "walk.jsonl"
    bad.write_text('{"type": "start", "ids": []}\n')
    with pytest.raises(ValueError, match="not a log of hexapod sysid"):
        read_sysid_log(bad)
    bad.write_text("nonsense\n")
    with pytest.raises(ValueError, match="not a JSON line"):
        read_sysid_log(bad)


def test_a_robot_config_points_to_its_servo_params(tmp_path: Path):
    (tmp_path / "robot").mkdir()
    cfg = tmp_path / "robot" / "robot.toml"
    cfg.write_text('loop_hz = 100.0\nsim_servo_params = "servo.toml"\n')
    (tmp_path / "robot" / "servo.toml").write_text("kp_nm_rad = 8.0\n")
    path = servo_params_of_config(cfg)
    assert path == (tmp_path / "robot" / "servo.toml").resolve()
    assert SimServoParams.load(path).kp_nm_rad == 8.0
    cfg.write_text("loop_hz = 100.0\n")
    assert servo_params_of_config(cfg) is None
    cfg.write_text("sim_servo_params = 3\n")
    with pytest.raises(ValueError, match="sim_servo_params = 3"):
        servo_params_of_config(cfg)


def test_the_python_tick_conversions_are_the_cores_servo_map():
    """``hexapod_env.ax12``'s ticks ↔ angles (unrounded, for logs and views) round to what
    the core's servo map reports, with signs and offsets that are not the default."""
    from hexapod_env.ax12 import angles_to_ticks, ticks_to_angles
    from hexapod_env.core import SimServos

    rng = np.random.default_rng(2)
    signs = rng.choice([-1.0, 1.0], 18)
    # Calibration-sized offsets, of the sign that keeps each joint's limits (the tibia's
    # reaches the end of the servo's travel) inside the servo's travel.
    offsets = rng.uniform(0.0, 0.03, 18)
    offsets[2::3] *= signs[2::3]
    angles = rng.uniform(-0.8, 0.8, 18)
    servos = SimServos(angles, signs=signs, offsets_rad=offsets)
    zero = np.zeros(18)
    reported = servos.readings(angles, zero, zero)["position"].astype(np.float64)
    ticks = angles_to_ticks(angles, signs, offsets)
    np.testing.assert_array_equal(np.rint(ticks), reported)
    np.testing.assert_allclose(ticks_to_angles(ticks, signs, offsets), angles, atol=1e-12)
