"""The pipeline spec (hexapod_core::spec): one TOML for the simulation and the robot."""

import numpy as np
import pytest

from hexapod_env.core import BatchEngine, pipeline_spec, pipeline_spec_difference
from hexapod_env.envs.cpg_env import HexapodCPGEnv

SHARED = '[action]\nmode = "shared"\nfrequency_range_hz = [0.5, 1.5]\n'


def test_the_env_takes_a_spec_and_keywords_override_it(tmp_path):
    env = HexapodCPGEnv(spec=SHARED, gait_hysteresis=0.25)
    assert env.action_space.shape == (9,)
    assert env.frequency_range_hz == (0.5, 1.5) and env.gait_hysteresis == 0.25
    path = tmp_path / "spec.toml"
    path.write_text(env.batch.spec_toml)
    again = HexapodCPGEnv(spec=str(path))
    assert pipeline_spec_difference(again.batch.spec_toml, env.batch.spec_toml) is None
    # The same env from keywords alone, bit for bit.
    kw = HexapodCPGEnv(action_mode="shared", frequency_range_hz=(0.5, 1.5), gait_hysteresis=0.25)
    a, _ = env.reset(seed=3)
    b, _ = kw.reset(seed=3)
    assert a.tobytes() == b.tobytes()
    assert env.step([0.1] * 9)[0].tobytes() == kw.step([0.1] * 9)[0].tobytes()


def test_defaults_are_the_cores_and_written_out_whole():
    text = pipeline_spec()
    for table in (
        "[cpg]",
        "[trajectory]",
        "[limits]",
        "[action]",
        "[servo]",
        "[timings]",
        "[task]",
    ):
        assert table in text
    d = BatchEngine.defaults()
    assert f"gait_hysteresis = {d['gait_hysteresis']}" in text
    assert pipeline_spec(text) == text


@pytest.mark.parametrize(
    "text, name",
    [
        ("[action]\nstep_size_range_m = [0.0, 0.5]\n", r"action.step_size_range_m\[1\]"),
        ("[cpg]\nnot_a_field = 1\n", "not_a_field"),
        ("[timings]\nsubsteps = 0\n", "substeps"),
        ('[action]\nmode = "sideways"\n', "sideways"),
    ],
)
def test_a_bad_spec_is_refused_naming_the_field(text, name):
    with pytest.raises(ValueError, match=name):
        pipeline_spec(text)
    with pytest.raises(ValueError, match=name):
        HexapodCPGEnv(spec=text)


def test_the_difference_names_the_field_and_both_values():
    d = pipeline_spec_difference(SHARED, "")
    assert d is not None and d.startswith("action.")
    assert pipeline_spec_difference("", pipeline_spec()) is None


def test_the_spec_sets_the_physics_and_policy_periods():
    spec = (
        "[timings]\nphysics_dt_s = 0.004\ncontrol_dt_s = 0.02\nsubsteps = 5\nticks_per_step = 5\n"
    )
    env = HexapodCPGEnv(spec=spec)
    assert env.model.opt.timestep == 0.004 and env.policy_dt_s == pytest.approx(0.1)
    env.reset(seed=0)
    assert env.step([0.0] * 19)[0].shape == (110,)
    assert env.batch.states.shape[1] == 25  # five ticks of five 4 ms steps
    with pytest.raises(ValueError, match="timings.substeps"):
        HexapodCPGEnv(spec="[timings]\nphysics_dt_s = 0.004\n")


def test_numpy_numbers_are_taken_as_the_python_numbers_they_equal():
    # A NumPy integer stays an integer, so an integer field takes it; a float field takes it
    # too, as it takes a Python int.
    env = HexapodCPGEnv(ticks_per_step=np.int64(4), w_velocity=np.int32(2))
    assert env.policy_dt_s == pytest.approx(0.08)
    assert "w_velocity = 2.0" in env.batch.spec_toml
    assert "ticks_per_step = 4" in env.batch.spec_toml
    env = HexapodCPGEnv(w_velocity=np.float32(1.5))
    assert "w_velocity = 1.5" in env.batch.spec_toml
    with pytest.raises(ValueError, match="ticks_per_step"):
        HexapodCPGEnv(ticks_per_step=np.float64(4.5))


def _typed_dict_keys(name: str) -> set[str]:
    """The keys of a TypedDict of ``_core.pyi``, its bases' included."""
    import ast
    from pathlib import Path

    import hexapod_env

    tree = ast.parse((Path(hexapod_env.__file__).parent / "_core.pyi").read_text())
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    node = classes[name]
    keys = {
        s.target.id
        for s in node.body
        if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)
    }
    for base in node.bases:
        if isinstance(base, ast.Name) and base.id in classes:
            keys |= _typed_dict_keys(base.id)
    return keys


def test_the_stubs_keywords_are_the_specs_fields():
    """The keyword TypedDicts of the stubs list exactly the fields the core takes."""
    import tomllib

    from hexapod_env.core import BatchController, Controller, CpgNetwork, spec_keywords

    spec = tomllib.loads(pipeline_spec())
    fields = {
        sec: {k for k, v in spec[sec].items() if not isinstance(v, dict)}
        for sec in ("action", "cpg", "trajectory")
    }
    assert _typed_dict_keys("_SpecKeywords") == set(spec_keywords())
    action = {"action_mode" if k == "mode" else k for k in fields["action"]}
    assert _typed_dict_keys("_ActionKeywords") == action
    assert _typed_dict_keys("_CpgKeywords") == fields["cpg"]
    assert _typed_dict_keys("_ControllerKeywords") == fields["cpg"] | fields["trajectory"]
    # Each is taken, and a field of another section is refused, naming the allowed ones.
    Controller(alpha=12.0, max_substep_s=0.002, max_step_height_m=0.05, yaw_damping=2.0)
    CpgNetwork("rice", 1.0, damping=2.0, integrator="heun")
    with pytest.raises(TypeError, match=r'"max_substep".*allowed .*max_substep_s'):
        Controller(max_substep=0.002)
    with pytest.raises(TypeError, match=r'"stance_profile": allowed alpha, .*variant$'):
        CpgNetwork(stance_profile="cubic")
    with pytest.raises(ValueError, match=r'integrator = "rk5"'):
        Controller(integrator="rk5")
    # A value out of range is named by its keyword, as the engine's are.
    with pytest.raises(ValueError, match=r"^alpha = -1 is out of range"):
        Controller(alpha=-1.0)
    with pytest.raises(ValueError, match=r"^max_step_height_m = 5 is out of range"):
        BatchController(2, max_step_height_m=5.0)
    # With a period given, substeps follows it, and ticks_per_step keeps its own name.
    with pytest.raises(ValueError, match=r"^ticks_per_step = 0 is out of range"):
        HexapodCPGEnv(control_dt_s=0.01, ticks_per_step=0)
    # A controller built from a spec takes its controller part.
    cubic = Controller(spec='[trajectory]\nstance_profile = "cubic"\n', mu_yaw=4.0)
    linear = Controller(mu_yaw=4.0)
    for c in (cubic, linear):
        c.set_command(gait="tripod", step_size=0.05, frequency=1.0)
    a = [cubic.step(0.01)["foot_positions"] for _ in range(60)]
    b = [linear.step(0.01)["foot_positions"] for _ in range(60)]
    assert any((x != y).any() for x, y in zip(a, b, strict=True))  # the spec's profile took


def test_a_spec_can_be_a_dict_of_its_tables():
    as_dict = HexapodCPGEnv(spec={"action": {"mode": "shared", "frequency_range_hz": [0.5, 1.5]}})
    as_text = HexapodCPGEnv(spec=SHARED)
    assert pipeline_spec_difference(as_dict.batch.spec_toml, as_text.batch.spec_toml) is None
    with pytest.raises(ValueError, match="action.mode = 5: expected a string"):
        pipeline_spec({"action": {"mode": 5}})
    with pytest.raises(ValueError, match="alfa"):
        pipeline_spec({"cpg": {"alfa": 1.0}})
    with pytest.raises(ValueError, match="expected TOML text, the path of a .toml file or a dict"):
        HexapodCPGEnv(spec=5)
