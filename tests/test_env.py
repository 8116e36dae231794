"""HexapodCPG-v0: the Gymnasium contract, rewards, determinism, rendering, walking."""

import dataclasses
import inspect
import math
import os
import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hexapod_env  # noqa: F401  (registers the env)
from hexapod_env.baselines import FixedGaitBaseline, SpeedRuleBaseline
from hexapod_env.core import BatchEngine
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.options import ENGINE_KEYS, RANDOMIZATION_KEYS, SCENARIO_KEYS, EnvOptions
from hexapod_env.envs.randomization import Randomization
from hexapod_env.envs.scenarios import Scenario

#: The task command's slice of the default observation (the core's layout).
TASK = slice(*BatchEngine.observation_structure(False)["task_command"])


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"action_mode": "shared"}, {"privileged_obs": True, "use_imu": True}],
)
def test_gymnasium_env_checker(kwargs):
    env = gym.make("HexapodCPG-v0", **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_reward_is_the_sum_of_the_info_terms_and_seeding_is_bitwise():
    def run(seed):
        env = HexapodCPGEnv()
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(5)
        out = [obs]
        for _ in range(15):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 19))
            terms = [v for k, v in info.items() if k.startswith("reward_")]
            assert len(terms) == 5
            assert r == pytest.approx(sum(terms), abs=1e-12)
            out.append(obs)
            if term:
                break
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    assert a.tobytes() == b.tobytes()
    assert a.shape != c.shape or a.tobytes() != c.tobytes()


def test_bad_actions_are_named_and_out_of_range_is_clipped():
    env = HexapodCPGEnv()
    env.reset(seed=0)
    bad = np.zeros(19)
    bad[7] = np.nan
    with pytest.raises(ValueError, match=r"action\[7\] = nan is not finite"):
        env.step(bad)
    for wrong in (np.zeros(5), np.zeros((1, 19)), np.array(["a"] * 19), np.zeros(19, bool)):
        with pytest.raises(ValueError, match="shape|dtype"):
            env.step(wrong)
    with pytest.raises(ValueError, match="dtype"):
        env.step(np.zeros(19, complex))
    # Nothing above changed the env: it steps as a fresh one does.
    fresh = HexapodCPGEnv()
    fresh.reset(seed=0)
    assert env.step(np.full(19, 5.0))[0].tobytes() == fresh.step(np.ones(19))[0].tobytes()


def test_gait_hysteresis_stops_chatter():
    env = HexapodCPGEnv(gait_hysteresis=0.2)
    env.reset(seed=0)
    a = np.zeros(19)
    a[:4] = [0.0, 0.0, 0.0, 0.5]
    assert env.step(a)[4]["gait"] == "tripod"
    a[:4] = [0.6, 0.0, 0.0, 0.5]  # wave better by 0.1 < 0.2: stays
    assert env.step(a)[4]["gait"] == "tripod"
    a[:4] = [0.8, 0.0, 0.0, 0.5]
    assert env.step(a)[4]["gait"] == "wave"


def test_constructor_arguments_are_checked_at_construction():
    cases = {
        "physics_dt_s": {"physics_dt_s": 0.0},
        "ticks_per_step": {"ticks_per_step": 0},
        "step_size_range_m": {"step_size_range_m": (0.0, 1.0)},
        "friction_range": {"friction_range": (-1.0, -1.0)},
        "action_mode": {"action_mode": 5},
        "command_speed_range": {"command_speed_range": (0.2, 0.1)},
        "max_episode_s": {"max_episode_s": float("nan")},
        "control_dt_s": {"control_dt_s": 0.003},
    }
    for name, kwargs in cases.items():
        with pytest.raises(ValueError, match=name):
            HexapodCPGEnv(**kwargs)
    with pytest.raises(TypeError, match="unknown env arguments"):
        HexapodCPGEnv(no_such_option=1)


@pytest.mark.skipif(os.environ.get("MUJOCO_GL") != "egl", reason="needs MUJOCO_GL=egl")
def test_rgb_array_rendering_is_not_blank():
    env = HexapodCPGEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (120, 160, 3)
    assert img.std() > 10
    env.close()


def walk(env, policy, seconds):
    obs, _ = env.reset(seed=1)
    d = env.data
    start = d.qpos[:2].copy()
    for _ in range(round(seconds / env.policy_dt_s)):
        action, _ = policy.predict(obs)
        obs, _, term, _, _ = env.step(action)
        assert not term, "fell"
    w, x, y, z = d.qpos[3:7]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return d.qpos[:2] - start, yaw


class Forward:
    """A task command pinned to walk forward (or turn) for the walking tests."""

    def __init__(self, base, vx=0.1, yaw=0.0):
        self.base, self.vx, self.yaw = base, vx, yaw

    def predict(self, obs):
        obs = np.array(obs)
        obs[TASK] = [self.vx, 0.0, self.yaw]
        return self.base.predict(obs)


def test_tripod_baseline_walks_at_70_percent_of_the_no_slip_speed():
    """Measured: 86 % (0.069 m/s of 0.08), direction −0.05°."""
    env = HexapodCPGEnv(command_resample_s=1e9)
    base = FixedGaitBaseline(env, "tripod", frequency=1.0)
    moved, _ = walk(env, Forward(base, vx=0.08), 10.0)
    # Step size a = v β / ν = 0.04 m; no-slip speed a ν / β = 0.08 m/s.
    speed = np.linalg.norm(moved) / 10.0
    assert speed >= 0.7 * 0.08, speed
    assert abs(math.degrees(math.atan2(moved[1], moved[0]))) < 10


@pytest.mark.parametrize("gait", ["wave", "tetrapod", "rice", "tripod"])
def test_every_gait_walks_forward(gait):
    """Measured at 0.05 m/s commanded: wave 98 %, tetrapod 91 %, rice 86 %, tripod 79 %."""
    env = HexapodCPGEnv(command_resample_s=1e9)
    moved, _ = walk(env, Forward(FixedGaitBaseline(env, gait), vx=0.05), 5.0)
    assert moved[0] > 0.5 * 0.05 * 5.0, moved


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_turn_command_turns_the_body_the_commanded_way(sign):
    """Measured: ±0.79 rad in 4 s for ±0.3 rad/s commanded (1.2 rad)."""
    env = HexapodCPGEnv(command_resample_s=1e9)
    _, yaw = walk(env, Forward(FixedGaitBaseline(env, "tripod"), vx=0.0, yaw=0.3 * sign), 4.0)
    assert yaw * sign > 0.3, yaw


def test_speed_rule_picks_slower_gaits_for_slower_commands():
    env = HexapodCPGEnv()
    rule = SpeedRuleBaseline(env)
    obs = np.zeros(env.observation_space.shape)
    picks = []
    for v in (0.01, 0.04, 0.07, 0.12):
        obs[TASK] = [v, 0, 0]
        picks.append(rule.command(obs)["gait"])
    assert picks == ["wave", "tetrapod", "rice", "tripod"]


OPTION_SETS = [
    {"terrain": "rough"},
    {"terrain": "slope"},
    {"disabled_legs": [2]},
    {
        "friction_range": (0.5, 1.0),
        "mass_scale_range": (0.9, 1.1),
        "servo_gain_range": (0.8, 1.2),
        "latency_ticks_range": (0, 3),
    },
]


@pytest.mark.parametrize("kwargs", OPTION_SETS)
def test_options_pass_the_checker_and_are_seeded(kwargs):
    env = HexapodCPGEnv(**kwargs)
    check_env(env, skip_render_check=True)

    def run(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(5):
            out.append(env.step(np.full(19, 0.2))[0])
        return np.array(out).tobytes()

    assert run(7) == run(7)


def test_rough_ground_is_new_per_seed_and_slope_tilts_the_floor():
    env = HexapodCPGEnv(terrain="rough")
    env.reset(seed=1)
    a = env.model.hfield_data.copy()
    env.reset(seed=2)
    assert not np.array_equal(a, env.model.hfield_data)
    env.reset(seed=1)
    assert np.array_equal(a, env.model.hfield_data)
    assert 0.0 <= a.min() and a.max() <= 1.0
    slope = HexapodCPGEnv(terrain="slope", slope_deg=10.0)
    quat = slope.model.geom_quat[slope.model.geom("floor").id]
    assert math.degrees(2 * math.acos(quat[0])) == pytest.approx(10.0)
    with pytest.raises(ValueError, match="terrain = 'ice'"):
        HexapodCPGEnv(terrain="ice")


def test_disabled_leg_is_limp_and_randomisation_is_off_by_default():
    env = HexapodCPGEnv(disabled_legs=[4])
    env.reset(seed=0)
    env.step(np.zeros(19))
    mujoco.mj_forward(env.model, env.data)  # the forces of the state reached
    assert np.all(env.data.actuator_force[12:15] == 0.0)
    assert np.any(env.data.actuator_force[:12] != 0.0)
    plain = HexapodCPGEnv()
    nominal = plain.model.body_mass.copy()
    plain.reset(seed=3)
    assert np.array_equal(plain.model.body_mass, nominal)
    rnd = HexapodCPGEnv(mass_scale_range=(0.8, 1.2))
    rnd.reset(seed=3)
    assert not np.array_equal(rnd.model.body_mass, nominal)
    with pytest.raises(ValueError, match="disabled_legs"):
        HexapodCPGEnv(disabled_legs=[6])
    with pytest.raises(ValueError, match="latency_ticks_range"):
        HexapodCPGEnv(latency_ticks_range=(0, 9))


def test_random_actions_for_one_second_give_no_warnings_and_no_divergence():
    env = HexapodCPGEnv()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        _, _, term, _, info = env.step(rng.uniform(-1, 1, 19))
        assert not info["sim_diverged"]
        if term:
            break
    # The physics ran in the rollout's workspace: no warning there either.
    assert env.batch._scratch[0].warning.number.sum() == 0
    assert np.isfinite(env.data.qpos).all()


@pytest.mark.parametrize("kwargs", [{}, {"action_mode": "shared"}, *OPTION_SETS])
def test_stable_baselines3_env_checker(kwargs):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = HexapodCPGEnv(**kwargs)
    sb3_check_env(env, warn=True, skip_render_check=True)


@pytest.mark.parametrize("kwargs", [{}, {"terrain": "rough", "disabled_legs": [1]}])
def test_rollout_stepper_equals_the_loop_bit_for_bit(kwargs):
    fast = HexapodCPGEnv(stepper="rollout", **kwargs)
    ref = HexapodCPGEnv(stepper="loop", **kwargs)
    a, _ = fast.reset(seed=11)
    b, _ = ref.reset(seed=11)
    assert a.tobytes() == b.tobytes()
    rng = np.random.default_rng(2)
    for _ in range(20):
        act = rng.uniform(-1, 1, 19)
        oa, ra, ta, _, ia = fast.step(act)
        ob, rb, tb, _, ib = ref.step(act)
        assert oa.tobytes() == ob.tobytes()
        # The rollout leaves `data` where the loop does: the next step starts from it.
        for field in ("qpos", "qvel", "ctrl"):
            assert getattr(fast.data, field).tobytes() == getattr(ref.data, field).tobytes()
        assert ia["reward_energy"] == pytest.approx(ib["reward_energy"], rel=1e-12)
        assert (ra, ta) == pytest.approx((rb, tb), rel=1e-12)
        if ta:
            break


@pytest.mark.parametrize("direction", [0.0, math.pi])
def test_slope_height_is_measured_above_the_ground(direction: float):
    """Walking down (or up) the 8° slope is neither a fall nor a stability error: the
    height above the ground stays near the stance while the world z changes by cm."""
    env = HexapodCPGEnv(terrain="slope", command_speed_range=(0.1, 0.1), command_yaw_range=(0, 0))
    base = FixedGaitBaseline(env, "tripod")
    env.reset(seed=1)
    obs = env.pin_command([0.1 * math.cos(direction), 0.1 * math.sin(direction), 0.0])
    z0 = float(env.data.qpos[2])
    heights = []
    for _ in range(80):
        obs, _, term, _, info = env.step(base.predict(obs)[0])
        assert not term
        heights.append(env.body_height())
    assert abs(float(env.data.qpos[2]) - z0) > 0.05  # it went 0.4 m or more along the slope
    assert max(heights) - min(heights) < 0.01
    assert info["reward_stability"] > -0.5


def test_loads_come_from_the_torques_mujoco_computes():
    """The observation's loads come from the core's actuator torques instead of a final
    mj_forward: the same register values as MuJoCo's actuator forces for the state reached,
    with randomised gains and a limp leg."""
    env = HexapodCPGEnv(disabled_legs=[2], servo_gain_range=(0.7, 1.3))
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    load = slice(36, 54)
    for _ in range(20):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        mujoco.mj_forward(env.model, env.data)
        tau = env.data.actuator_force
        # The present-load register: |τ| / stall torque in 1023 steps, signed like τ.
        want = np.sign(tau) * np.minimum(np.round(np.abs(tau) / 1.5 * 1023), 1023) / 1023
        np.testing.assert_array_equal(obs[load], want)
    assert np.all(obs[load][6:9] == 0.0) and np.any(obs[load] != 0.0)


def test_the_class_docstring_is_the_spec_of_the_observation_and_of_every_default():
    """HexapodCPGEnv's docstring: its observation table covers the core's layout index by
    index, and its argument tables give every keyword the env takes with its default."""
    doc = HexapodCPGEnv.__doc__
    assert doc is not None
    covered: dict[str, set[int]] = {}
    for first, last, name in re.findall(r"^ *\| (\d+)(?:–(\d+))? \| ``(\w+)`` \|", doc, re.M):
        covered.setdefault(name, set()).update(range(int(first), int(last or first) + 1))
    layout = BatchEngine.observation_structure(False)
    assert covered == {name: set(range(*span)) for name, span in layout.items()}
    documented = {
        k: eval(v, {"math": math})
        for k, v in re.findall(r"^ *\| ``(\w+)`` \| ``(.+?)`` \|", doc, re.M)
    }
    signature = inspect.signature(HexapodCPGEnv.__init__).parameters
    want = {k: signature[k].default for k in ("render_mode", "width", "height", "stepper")}
    core = BatchEngine.defaults()
    want |= {k: core.get(k) for k in ENGINE_KEYS}  # spec: None, not a core default
    options = EnvOptions()
    want |= {
        f.name: getattr(options, f.name)
        for f in dataclasses.fields(EnvOptions)
        if f.name not in ("randomization", "scenario")
    }
    want |= {k: getattr(Randomization(), f) for k, f in RANDOMIZATION_KEYS.items()}
    want |= {k: getattr(Scenario(), k) for k in SCENARIO_KEYS}
    want["servo_params"] = None
    assert documented == want


def test_the_imu_block_carries_the_documented_noise_and_changes_no_other_draw():
    from hexapod_env.envs.options import IMU_ACCEL_NOISE_M_S2, IMU_GYRO_NOISE_RAD_S

    def run(**kw: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        env = HexapodCPGEnv(use_imu=True, **kw)
        st = env.observation_structure
        imu = slice(*st["imu"])
        env.reset(seed=5)
        seen, true, cmds = [], [], []
        zero = np.zeros(env.action_space.shape)
        for _ in range(60):
            obs, *_, info = env.step(zero)
            d = env.data
            true.append(np.concatenate([d.sensor("imu_gyro").data, d.sensor("imu_accel").data]))
            seen.append(obs[imu][:6])
            cmds.append(info["command"])
        return np.array(seen), np.array(true), np.array(cmds)

    seen, true, cmds = run()
    err = seen - true
    bias = err[:, :3].mean(axis=0)
    # White noise about a constant gyro bias; accelerometer noise about zero.
    assert np.allclose(err[:, :3].std(axis=0), IMU_GYRO_NOISE_RAD_S, rtol=0.4)
    assert np.allclose(err[:, 3:].std(axis=0), IMU_ACCEL_NOISE_M_S2, rtol=0.4)
    assert np.abs(err[:, 3:].mean(axis=0)).max() < 4 * IMU_ACCEL_NOISE_M_S2 / np.sqrt(60)
    assert np.abs(bias).max() > 3 * IMU_GYRO_NOISE_RAD_S / np.sqrt(60)  # a bias, not noise
    # Without noise the reading is the simulator's; the noise draws leave the commands alone,
    # with the IMU or without it.
    quiet, true_q, cmds_q = run(imu_gyro_noise=0.0, imu_accel_noise=0.0, imu_gyro_bias=0.0)
    assert np.array_equal(quiet, true_q)
    assert np.array_equal(cmds, cmds_q)
    plain = HexapodCPGEnv()
    plain.reset(seed=5)
    zero = np.zeros(plain.action_space.shape)
    no_imu = np.array([plain.step(zero)[4]["command"] for _ in range(60)])
    assert np.array_equal(cmds, no_imu) and len({tuple(c) for c in cmds}) > 1
    with pytest.raises(ValueError, match="imu_gyro_noise = -1.0 is out of range"):
        HexapodCPGEnv(use_imu=True, imu_gyro_noise=-1.0)


@pytest.mark.parametrize("seed", [-1, "7", 1.5])
def test_a_refused_reset_leaves_the_env_as_it_was(seed):
    """reset(seed=...) with a seed Gymnasium refuses raises, and the episode in progress
    goes on exactly as it would have: the next step equals a twin's that was never asked."""
    env, twin = gym.make("HexapodCPG-v0"), gym.make("HexapodCPG-v0")
    action = np.full(env.action_space.shape, 0.3, dtype=np.float32)
    for e in (env, twin):
        e.reset(seed=4)
        e.step(action)
    with pytest.raises(gym.error.Error, match="Seed must be"):
        env.reset(seed=seed)
    got, want = env.step(action), twin.step(action)
    assert np.array_equal(got[0], want[0]) and got[1] == want[1]
    env.close()
    twin.close()


def test_the_docstrings_posture_ranges_are_the_specs():
    """The posture entries' ranges the docstring names are the pipeline spec's
    ``[action.posture]``, in millimetres."""
    import re
    import tomllib

    from hexapod_env.core import pipeline_spec

    p = tomllib.loads(pipeline_spec())["action"]["posture"]
    doc = " ".join((HexapodCPGEnv.__doc__ or "").split())
    named = {
        m.group(1): float(m.group(2))
        for m in re.finditer(
            r"(body height|body shift x, y|radial foot placement|tangential "
            r"foot placement) \((?:linear onto ±|× )(\d+) mm\)",
            doc,
        )
    }
    lo, hi = p["body_height_range_m"]
    assert -lo == hi and named["body height"] == 1e3 * hi
    assert named["body shift x, y"] == 1e3 * p["max_body_shift_m"]
    lo, hi = p["foot_radial_range_m"]
    assert -lo == hi and named["radial foot placement"] == 1e3 * hi
    assert named["tangential foot placement"] == 1e3 * p["max_foot_tangential_m"]
