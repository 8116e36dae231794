"""Scenario options of the env: payload, pushes, observation delay, locked joints, legs that
fail mid-episode (python/hexapod_env/envs/scenarios.py)."""

import math

import mujoco
import numpy as np
import pytest

from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.vector_env import HexapodCPGVectorEnv

WALK = np.zeros(19)  # tripod, middle step size and height, forward


def run(env, seed, steps, action=WALK):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        out.append(env.step(action)[0])
    return np.array(out)


def test_a_leg_fails_at_its_time_and_not_before():
    plain, failing = HexapodCPGEnv(), HexapodCPGEnv(failed_legs=(1,), failure_time_s=4.0)
    a, b = run(plain, 3, 39), run(failing, 3, 39)
    assert a.tobytes() == b.tobytes()  # no draw, no change before 4 s
    mujoco.mj_forward(failing.model, failing.data)
    assert np.any(failing.data.actuator_force[3:6] != 0.0)
    for _ in range(3):
        failing.step(WALK)
    mujoco.mj_forward(failing.model, failing.data)
    assert np.all(failing.data.actuator_force[3:6] == 0.0)
    assert np.any(failing.data.actuator_force[:3] != 0.0)
    assert np.all(failing.model.actuator_gainprm[3:6, 0] == 0.0)
    failing.reset(seed=3)  # the next episode starts with every leg working
    assert np.all(failing.model.actuator_gainprm[3:6, 0] == plain.model.actuator_gainprm[3:6, 0])


def test_payload_adds_mass_and_the_body_sinks():
    plain, loaded = HexapodCPGEnv(), HexapodCPGEnv(payload_fraction=0.6)
    base = plain.model.body("base").id
    run(plain, 0, 10, np.full(19, -1.0))
    run(loaded, 0, 10, np.full(19, -1.0))
    extra = loaded.model.body_mass[base] - plain.model.body_mass[base]
    assert extra == pytest.approx(0.6 * plain.mass)
    assert loaded.data.qpos[2] < plain.data.qpos[2] - 1e-3


def test_a_push_changes_the_lateral_velocity_by_impulse_over_mass():
    env = HexapodCPGEnv(push_impulse=0.5, push_time_range=(1.0, 1.0))
    ref = HexapodCPGEnv()
    run(env, 4, 10)
    run(ref, 4, 10)
    # The push comes at the start of the step at t = 1 s: compare its first physics step.
    env.step(WALK)
    ref.step(WALK)
    dv = env.batch.states[0, 0, 1 + 25 : 1 + 27] - ref.batch.states[0, 0, 1 + 25 : 1 + 27]
    assert np.linalg.norm(dv) == pytest.approx(0.5 / env.mass, rel=0.2)
    assert env.batch.events[0].pushed and not np.allclose(env.data.qpos, ref.data.qpos)


def test_observation_delay_reads_an_older_state():
    env = HexapodCPGEnv(observation_delay_ticks=2)
    run(env, 1, 12)
    obs = env.step(WALK)[0]
    states = env.batch.states[0]
    half_tick = 0.5 * 300.0 / 1024.0 * math.pi / 180.0
    substeps = round(0.02 / env.batch.physics_dt_s)
    old = states[-1 - 2 * substeps, 1 + 7 : 1 + 25]  # two 20 ms ticks before the end
    new = states[-1, 1 + 7 : 1 + 25]
    assert np.max(np.abs(obs[:18] - old)) <= half_tick + 1e-9
    assert np.max(np.abs(obs[:18] - new)) > 2 * half_tick
    with pytest.raises(ValueError, match="observation_delay_ticks"):
        HexapodCPGEnv(observation_delay_ticks=5)


def test_a_locked_joint_holds_its_angle():
    env = HexapodCPGEnv(locked_joints=(1,))
    run(env, 2, 20)
    start = env.batch.lock_angles[0]
    assert abs(env.data.qpos[7 + 1] - start[1]) < 0.1
    assert np.all(env.batch.setpoints[0, :, 1] == start[1])
    assert np.max(np.abs(env.data.qpos[7:] - start)) > 0.1  # the others walk


def test_random_failures_are_seeded_and_within_their_ranges():
    env = HexapodCPGEnv(random_failure_prob=1.0, random_failure_time_range=(2.0, 6.0))
    draws = []
    for seed in (0, 0, 1, 2, 3):
        env.reset(seed=seed)
        ev = env.batch.events[0]
        assert 2.0 <= ev.fail_at_s <= 6.0 and 1 <= len(ev.fail_legs) <= 2
        draws.append((ev.fail_at_s, ev.fail_legs))
    assert draws[0] == draws[1] and len(set(draws)) >= 3


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"failed_legs": (6,)}, "failed_legs"),
        ({"locked_joints": (18,)}, "locked_joints"),
        ({"payload_fraction": -0.1}, "payload_fraction"),
        ({"push_impulse": float("nan")}, "push_impulse"),
        ({"random_failure_prob": 1.5}, "random_failure_prob"),
        ({"push_time_range": (3.0, 1.0)}, "push_time_range"),
    ],
)
def test_bad_scenario_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        HexapodCPGEnv(**kwargs)


def test_scenarios_in_the_vector_env_equal_the_single_env():
    kw = {
        "payload_fraction": (0.0, 0.6),
        "push_impulse": 0.4,
        "push_time_range": (0.5, 1.5),
        "random_failure_prob": 0.7,
        "random_failure_time_range": (0.5, 2.0),
        "max_episode_s": 2.5,
    }
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, 3, 19))
    venv = HexapodCPGVectorEnv(3, **kw)
    obs, _ = venv.reset(seed=[5, 6, 7])
    trace = [obs]
    for t in range(40):
        trace.append(venv.step(actions[t])[0])
    trace = np.array(trace)
    for i, seed in enumerate((5, 6, 7)):
        env = HexapodCPGEnv(**kw)
        o, _ = env.reset(seed=seed)
        out = [o]
        for t in range(40):
            o, _, term, trunc, _ = env.step(actions[t, i])
            if term or trunc:
                o, _ = env.reset()
            out.append(o)
        assert np.array(out).tobytes() == trace[:, i].tobytes(), f"env {i}"


def test_legs_out_reports_disabled_legs_and_failed_legs_after_their_time():
    env = HexapodCPGEnv(disabled_legs=(4,), failed_legs=(1,), failure_time_s=0.3)
    env.reset(seed=2)
    assert env.batch.legs_out(0) == (4,)
    for _ in range(3):
        env.step(WALK)
    assert env.batch.legs_out(0) == (4,)  # the failure comes at the start of the 4th step
    env.step(WALK)
    assert env.batch.legs_out(0) == (1, 4)
    env.reset(seed=2)
    assert env.batch.legs_out(0) == (4,)
    venv = HexapodCPGVectorEnv(2, failed_legs=(2,), failure_time_s=0.0)
    venv.reset(seed=[1, 2])
    assert venv.legs_out() == [(), ()]
    venv.step(np.zeros((2, 19)))
    assert venv.legs_out() == [(2,), (2,)]
