"""The pipeline spec (hexapod_core::spec): one TOML for the simulation and the robot."""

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
