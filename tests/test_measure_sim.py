"""The MuJoCo measurements of hexapod_env.measure_sim: the stance-profile option, the
command-to-action inversion, the stability margin and a short measured run."""

import math

import numpy as np
import pytest

from hexapod_env.core import ActionDecoder
from hexapod_env.measure_sim import (
    PHYSICS_DT_S,
    Command,
    action,
    make_env,
    run,
    stance_slip,
    support_margin,
)


def test_support_margin_inside_outside_and_degenerate():
    square = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    assert support_margin(square, np.array([0.0, 0.0])) == pytest.approx(0.1)
    assert support_margin(square, np.array([0.05, 0.0])) == pytest.approx(0.05)
    assert support_margin(square, np.array([0.3, 0.0])) == pytest.approx(-0.2)
    # Two feet: the negated distance to their segment; one foot: to the point; none: -inf.
    two = square[:2]
    assert support_margin(two, np.array([0.0, 0.0])) == pytest.approx(-0.1)
    assert support_margin(square[:1], np.array([-0.1, 0.0])) == pytest.approx(-0.1)
    assert support_margin(np.zeros((0, 2)), np.zeros(2)) == -math.inf


def test_action_decodes_to_the_command():
    env = make_env()
    c = Command(
        gait="rice",
        step_size=(0.02, 0.03, 0.04, 0.05, 0.06, 0.07),
        step_height=0.025,
        direction=math.radians(300.0),
        turn=0.25,
        frequency=1.5,
    )
    d = ActionDecoder().decode(action(env, c))
    assert d["gait"] == "rice"
    np.testing.assert_allclose(d["step_size"], c.step_size, atol=1e-12)
    np.testing.assert_allclose(d["step_height"], 0.025, atol=1e-12)
    assert math.remainder(d["direction"] - c.direction, 2 * math.pi) == pytest.approx(0, abs=1e-12)
    assert d["turn"] == pytest.approx(0.25)
    assert d["frequency"] == pytest.approx(1.5)
    with pytest.raises(ValueError, match="outside the env's action ranges"):
        action(env, Command(frequency=3.0))


def test_stance_profile_reaches_the_core_and_a_bad_one_is_named():
    assert 'stance_profile = "cubic"' in make_env("cubic").batch.spec_toml
    assert 'stance_profile = "linear"' in make_env("linear").batch.spec_toml
    with pytest.raises(ValueError, match="expected `cubic` or `linear`"):
        make_env("quintic")


def test_a_short_walk_is_measured_and_the_profiles_differ():
    cubic = run(lambda t: Command(gait="rice"), 2.0, "cubic").arrays()
    linear = run(lambda t: Command(gait="rice"), 2.0, "linear").arrays()
    # One recorded state per physics step; the second half from 1 s on.
    n = round(2.0 / PHYSICS_DT_S)
    assert cubic["t"].shape == (n,)
    # Rice: two legs swing at a time, four stand.
    share = linear["contact"][n // 2 :].mean()
    assert 0.5 < share < 0.85, share
    slip = stance_slip(linear, 1.0, 2.0, PHYSICS_DT_S, 1.0)
    assert 0.0 < slip["slip_speed_mm_s"] < 100.0
    assert slip["speed_m_s"] > 0.02
    # The stance feet move differently in the body frame with the two profiles.
    diff = np.abs(cubic["foot_body"][n // 2 :, :, 0] - linear["foot_body"][n // 2 :, :, 0]).max()
    assert diff > 0.002, diff
