"""The MuJoCo model: compiles, matches the core's kinematics, stands in its home keyframe."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hexapod_env import RobotGeometry
from hexapod_env.core import LEG_NAMES, BatchEngine

ROOT = Path(__file__).resolve().parents[1]
LEGS = LEG_NAMES


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(ROOT / "mjcf" / "scene.xml"))


def test_structure(model):
    assert model.nu == 18
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == 18
    assert all(model.jnt_limited[j] for j in hinges)
    assert np.all(np.abs(model.jnt_range[hinges]) <= np.radians(150) + 1e-12)
    assert np.allclose(model.actuator_forcerange, [[-1.5, 1.5]] * 18)
    assert 1.5 <= model.body_subtreemass[model.body("base").id] <= 2.0
    for leg in LEGS:
        foot = model.geom(f"{leg}_foot")
        assert foot.friction[0] == pytest.approx(0.8)
        assert model.sensor(f"{leg}_foot_touch").type == mujoco.mjtSensor.mjSENS_TOUCH
    for name in ("imu_gyro", "imu_accel", "imu_quat"):
        model.sensor(name)
    # The model's own step is the core's default physics step (the env sets it anyway).
    assert model.opt.timestep == BatchEngine.defaults()["physics_dt_s"]


def test_forward_kinematics_equals_the_core(model):
    """MuJoCo's foot sites, in the base frame, equal eq. (5) of the core for random angles."""
    g = RobotGeometry.paper()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    limits = g.joint_limits
    for _ in range(50):
        q = rng.uniform(limits[:, 0], limits[:, 1], size=(6, 3))
        data.qpos[:] = 0
        data.qpos[3] = 1.0
        data.qpos[7:] = q.ravel()
        mujoco.mj_kinematics(model, data)
        for leg, name in enumerate(LEGS):
            site = data.site(f"{name}_foot_site").xpos
            assert np.abs(site - g.forward(leg, q[leg].tolist())).max() < 1e-9


def test_stands_in_the_home_keyframe(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    g = RobotGeometry.paper()
    for leg, name in enumerate(LEGS):
        foot = data.site(f"{name}_foot_site").xpos - data.qpos[:3]
        assert np.abs(foot - g.neutral_foot(leg)).max() < 1e-6
    nominal = data.qpos[2]
    for _ in range(1000):  # 2 s
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert abs(data.qpos[2] - nominal) < 0.005
    assert np.abs(data.qpos[:2]).max() < 0.005
    assert data.qpos[3] > 0.9999  # upright
    assert np.all(data.sensor("LF_foot_touch").data > 0)


def test_random_controls_for_one_second_give_no_warnings(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(1)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for k in range(500):
        if k % 25 == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_committed_model_is_what_the_generator_writes():
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate", ROOT / "mjcf" / "generate.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert (ROOT / "mjcf" / "hexapod.xml").read_text() == gen.build(RobotGeometry.paper())
