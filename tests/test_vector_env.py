"""The native vector env: Gymnasium's conventions, bit-identity with the single env, bad
input, divergence in one env, and the stable-baselines3 adapter."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import hexapod_env  # noqa: F401  (registers the env)
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.tasks import REWARD_NAMES
from hexapod_env.envs.vector_env import HexapodCPGVectorEnv

#: Options that make every env differ: its own rough ground, friction and latency.
RANDOM = {
    "terrain": "rough",
    "friction_range": (0.5, 1.0),
    "mass_scale_range": (0.9, 1.1),
    "latency_ticks_range": (0, 3),
    "max_episode_s": 2.0,
}


def single_trace(kwargs, seed, actions):
    """The single env with `seed`, reset on its own at each episode end (as the vector env
    autoresets): observations, rewards, ends."""
    env = HexapodCPGEnv(**kwargs)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards, ends = [], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        if term or trunc:
            obs, _ = env.reset()
        out.append(obs)
        rewards.append(r)
        ends.append(term or trunc)
    return np.array(out), np.array(rewards), np.array(ends)


def test_make_vec_returns_the_native_vector_env():
    venv = gym.make_vec("HexapodCPG-v0", num_envs=3, action_mode="shared")
    assert isinstance(venv, HexapodCPGVectorEnv)
    assert isinstance(venv, gym.vector.VectorEnv)
    assert venv.num_envs == 3
    assert venv.action_space.shape == (3, 9)
    assert venv.observation_space.shape == (3, 110)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, 110) and info["command"].shape == (3, 3)
    venv.close()


@pytest.mark.parametrize("kwargs", [{"max_episode_s": 2.0}, RANDOM])
def test_env_i_equals_the_single_env_with_its_seed_bit_for_bit(kwargs):
    n, steps = 3, 45  # 2 s episodes: every env ends and autoresets twice
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (steps, n, 19))
    venv = gym.make_vec("HexapodCPG-v0", num_envs=n, **kwargs)
    obs, _ = venv.reset(seed=[40, 7, 123])
    trace, rewards, ends = [obs], [], []
    for t in range(steps):
        obs, r, term, trunc, info = venv.step(actions[t])
        trace.append(obs)
        rewards.append(r)
        ends.append(term | trunc)
        for i in np.flatnonzero(term | trunc):
            assert info["_final_obs"][i] and info["final_obs"][i].shape == (110,)
    trace, rewards, ends = np.array(trace), np.array(rewards), np.array(ends)
    assert ends.sum() >= n  # the comparison crosses resets
    for i, seed in enumerate([40, 7, 123]):
        o, r, e = single_trace(kwargs, seed, actions[:, i])
        assert o.tobytes() == trace[:, i].tobytes(), f"env {i}"
        assert r.tobytes() == rewards[:, i].tobytes()
        assert np.array_equal(e, ends[:, i])
    # An integer seed seeds env i with seed + i, as Gymnasium's vector envs do.
    venv.reset(seed=7)
    a, _ = venv.reset(seed=7)
    b = HexapodCPGEnv(**kwargs).reset(seed=8)[0]
    assert a[1].tobytes() == b.tobytes()


def test_bad_actions_name_the_env_and_change_no_state():
    venv = HexapodCPGVectorEnv(3)
    ref = HexapodCPGVectorEnv(3)
    venv.reset(seed=5)
    ref.reset(seed=5)
    good = np.zeros((3, 19))
    bad = good.copy()
    bad[2, 5] = np.inf
    with pytest.raises(ValueError, match=r"env 2: action\[5\] = inf is not finite"):
        venv.step(bad)
    bad[2, 5] = np.nan
    with pytest.raises(ValueError, match=r"env 2: action\[5\]"):
        venv.step(bad)
    for wrong in (np.zeros((2, 19)), np.zeros(19), np.zeros((3, 9)), np.zeros((3, 19), bool)):
        with pytest.raises(ValueError, match="shape|dtype"):
            venv.step(wrong)
    assert venv.step(good)[0].tobytes() == ref.step(good)[0].tobytes()
    for n in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="num_envs"):
            HexapodCPGVectorEnv(n)


def test_a_diverging_env_is_reset_alone_and_flagged(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
    venv = HexapodCPGVectorEnv(3)
    venv.reset(seed=0)
    # Env 1's servos become violently unstable (a gain with the wrong sign, far too large).
    m = venv.batch.models[1]
    m.actuator_gainprm[:, 0] = -1e7
    m.actuator_biasprm[:, 1] = 1e7
    m.actuator_forcerange[:] = [-1e9, 1e9]
    m.actuator_ctrlrange[:] = [-1e9, 1e9]
    rng = np.random.default_rng(0)
    for _ in range(10):
        obs, r, term, trunc, info = venv.step(rng.uniform(-1, 1, (3, 19)))
        if info["sim_diverged"][1]:
            break
    assert info["sim_diverged"].tolist() == [False, True, False]
    assert term.tolist() == [False, True, False]
    assert np.isfinite(obs).all()  # env 1 already holds its new episode's observation
    assert info["_final_obs"].tolist() == [False, True, False]
    assert np.array_equal(info["final_obs"][1], np.zeros(110))  # the diverged step's zeros
    assert r[1] == -10.0


def test_render_draws_env_zero():
    venv = HexapodCPGVectorEnv(2, render_mode="rgb_array", width=64, height=48)
    venv.reset(seed=0)
    import os

    if os.environ.get("MUJOCO_GL") != "egl":
        pytest.skip("needs MUJOCO_GL=egl")
    img = venv.render()
    assert img.shape == (48, 64, 3) and img.std() > 10
    venv.close()


def test_sb3_adapter_equals_dummy_vec_env_of_single_envs():
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from train.vec_env import NativeVecEnv

    kwargs = {"max_episode_s": 1.0}
    native = NativeVecEnv("HexapodCPG-v0", 2, kwargs)
    dummy = DummyVecEnv([lambda: Monitor(HexapodCPGEnv(**kwargs)) for _ in range(2)])
    native.seed(3)
    dummy.seed(3)
    a, b = native.reset(), dummy.reset()
    assert a.tobytes() == b.tobytes()
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(25):
        act = rng.uniform(-1, 1, (2, 19)).astype(np.float32)
        oa, ra, da, ia = native.step(act)
        ob, rb, db, ib = dummy.step(act)
        assert oa.tobytes() == ob.tobytes()
        assert np.array_equal(ra, rb) and np.array_equal(da, db)
        for i in np.flatnonzero(da):
            ended += 1
            assert (
                ia[i]["terminal_observation"].tobytes() == ib[i]["terminal_observation"].tobytes()
            )
            assert ia[i]["TimeLimit.truncated"] == ib[i]["TimeLimit.truncated"]
            assert ia[i]["episode"]["r"] == pytest.approx(ib[i]["episode"]["r"], rel=1e-6)
            assert ia[i]["episode"]["l"] == ib[i]["episode"]["l"]
    assert ended >= 2
    from stable_baselines3.common.env_checker import check_env  # noqa: F401

    assert native.env_is_wrapped(Monitor) == [True, True]


def test_physics_advance_replays_set_points_without_the_controller():
    env = HexapodCPGEnv()
    env.reset(seed=0)
    q0 = env.data.qpos[7:].copy()
    states = env.advance(np.tile(q0 + 0.05, (20, 1)))
    assert states.shape[0] == 20
    assert np.all(np.abs(env.data.qpos[7:] - q0) > 0.01)
    mujoco.mj_forward(env.model, env.data)
    with pytest.raises(ValueError, match="setpoints"):
        env.advance(np.zeros((3, 5)))


def test_observation_structure_comes_from_the_core():
    env = HexapodCPGEnv(use_imu=True, privileged_obs=True)
    st = env.observation_structure
    assert st["joint_position"] == (0, 18) and st["imu"] == (63, 73)
    assert st["contact"] == (54, 60) and st["odometry"] == (60, 63)
    assert st["task_command"] == (env.command_index, env.command_index + 3)
    assert st["foot_contact"][1] == env.observation_space.shape[0]
    plain = HexapodCPGEnv()
    assert plain.observation_structure["task_command"] == (107, 110)


def test_hostile_actions_are_clipped_or_refused_and_never_diverge():
    """A bounded version of scripts/soak_env.py: huge, tiny and malformed actions with every
    scenario on; refused batches leave the env equal to a twin that never saw them."""
    kw = {
        "terrain": "rough",
        "friction_range": (0.4, 1.0),
        "payload_fraction": (0.0, 0.6),
        "push_impulse": 0.3,
        "push_time_range": (0.2, 1.0),
        "random_failure_prob": 1.0,
        "random_failure_time_range": (0.2, 1.0),
        "max_episode_s": 1.5,
    }
    venv, twin = HexapodCPGVectorEnv(4, **kw), HexapodCPGVectorEnv(4, **kw)
    venv.reset(seed=9)
    twin.reset(seed=9)
    rng = np.random.default_rng(0)
    extremes = np.array([1e300, -1e300, 1e3, -1.0, 0.0, 1e-300])
    for k in range(40):
        bad = rng.uniform(-1, 1, (4, 19))
        bad[k % 4, k % 19] = [np.nan, np.inf, -np.inf][k % 3]
        for wrong in (bad, bad[:, :5], bad.astype(complex)):
            with pytest.raises(ValueError):
                venv.step(wrong)
        act = rng.choice(extremes, (4, 19))
        obs, r, *_, info = venv.step(act)
        o2, r2, *_ = twin.step(act)
        assert obs.tobytes() == o2.tobytes() and r.tobytes() == r2.tobytes()
        assert np.isfinite(obs).all() and np.isfinite(r).all()
        assert not info["sim_diverged"].any()


def test_reset_info_has_the_step_info_keys_with_nothing_done_yet():
    env = gym.make("HexapodCPG-v0")
    _, reset_info = env.reset(seed=3)
    _, _, _, _, step_info = env.step(env.action_space.sample())
    assert reset_info.keys() == step_info.keys()
    for key, value in step_info.items():
        assert type(reset_info[key]) is type(value), key
    for name in REWARD_NAMES:
        assert reset_info[name] == 0.0, name
    assert reset_info["gait"] == "tripod" and not reset_info["sim_diverged"]
    assert np.array_equal(reset_info["velocity"], np.zeros(3))
    env.close()

    venv = gym.make_vec("HexapodCPG-v0", num_envs=2)
    _, reset_infos = venv.reset(seed=3)
    _, _, _, _, step_infos = venv.step(venv.action_space.sample())
    assert reset_infos.keys() == step_infos.keys()
    assert np.array_equal(reset_infos["command"][0], reset_info["command"])
    assert all(reset_infos[f"_{k}"].all() for k in REWARD_NAMES)
    assert reset_infos["reward_velocity"].tolist() == [0.0, 0.0]
    _, partial = venv.reset(options={"reset_mask": np.array([False, True])})
    assert partial["_reward_velocity"].tolist() == [False, True]
    venv.close()
