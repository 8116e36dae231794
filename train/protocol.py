"""What ``train.evaluate`` runs: the named scenarios, the env options of a run it keeps, the
calibrated baselines, the command grid and the leg-failure cases."""

from __future__ import annotations

import itertools
import math
from typing import Any

from hexapod_env.baselines import GAITS

#: When a leg fails in the leg-failure scenario and in the recovery cases [s].
FAILURE_TIME_S = 4.0
#: The env kwargs a recovery case adds to its legs (``failure_kwargs``) unless told others.
FAILURE_EXTRA: dict[str, Any] = {"failure_time_s": FAILURE_TIME_S}
#: Episodes of the oracle's validation block (``seeds.ORACLE``), here and in train.calibrate.
ORACLE_EPISODES = 8
#: Every named scenario (env kwargs over the run's; ``python/hexapod_env/envs/scenarios.py`` and the
#: env's docstring define the options). Delays in 20 ms control ticks.
SCENARIOS: dict[str, dict[str, Any]] = {
    "flat": {},
    "rough": {"terrain": "rough"},
    "slope": {"terrain": "slope"},
    "leg_disabled": {"disabled_legs": [1]},
    "leg_failure": {"failed_legs": [1], "failure_time_s": FAILURE_TIME_S},
    "payload_30": {"payload_fraction": 0.3},
    "payload_60": {"payload_fraction": 0.6},
    "push": {"push_impulse": 0.3},
    "command_delay_40ms": {"latency_ticks_range": [2, 2]},
    "command_delay_80ms": {"latency_ticks_range": [4, 4]},
    "observation_delay_40ms": {"observation_delay_ticks": 2},
    "observation_delay_80ms": {"observation_delay_ticks": 4},
    "low_friction": {"friction_range": [0.4, 0.4]},
    "locked_joint": {"locked_joints": [4]},
}
#: Env options that draw the training distribution (terrain, randomisation, scenarios): a
#: run's values are not carried into the evaluation, where each scenario sets its own.
TRAINING_ONLY = (
    "terrain",
    "rough_height",
    "slope_deg",
    "friction_range",
    "mass_scale_range",
    "servo_gain_range",
    "latency_ticks_range",
    "disabled_legs",
    "payload_fraction",
    "push_impulse",
    "push_time_range",
    "observation_delay_ticks",
    "locked_joints",
    "failed_legs",
    "failure_time_s",
    "random_failure_prob",
    "random_failure_max_legs",
    "random_failure_time_range",
)
#: The scenarios of a report unless ``--scenarios`` names others (``all``: every one).
DEFAULT_SCENARIOS = ("flat", "rough", "slope", "leg_disabled", "leg_failure")
#: The calibrated baselines every report runs (the oracle picks among the gaits).
CALIBRATED = [*GAITS, "speed_rule"]
#: The closed-loop baselines every report runs: each calibrated gait with the PI correction
#: from the leg odometry the policy sees (``hexapod_env.baselines.ClosedLoopGaitBaseline``).
CLOSED_LOOP = [f"{g}_closed_loop" for g in GAITS]
#: The command grid: fractions of the env's largest commanded speed and yaw rate, and the
#: directions of travel [rad].
GRID_SPEED_SHARES = (0.2, 0.4, 0.6, 0.8, 1.0)
GRID_YAW_SHARES = (-0.75, 0.0, 0.75)
GRID_DIRECTIONS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
#: Leg-failure cases: every single leg and every pair of legs (0–5 = LF LM LR RR RM RF).
FAILURE_CASES = [(leg,) for leg in range(6)] + list(itertools.combinations(range(6), 2))
#: Seeds of a recovery case, and how many must recover for the case to pass.
RECOVERY_SEEDS = 10
RECOVERY_PASS = 7


def evaluation_kwargs(run_kwargs: dict[str, Any]) -> dict[str, Any]:
    """A run's env options without those of its training distribution (``TRAINING_ONLY``):
    the policy's interface (action mode, observation blocks, ranges, timings, rewards)."""
    return {k: v for k, v in run_kwargs.items() if k not in TRAINING_ONLY}


def failure_kwargs(legs: tuple[int, ...], key: str, extra: dict[str, Any]) -> dict[str, Any]:
    """The env kwargs of a leg-failure case: ``{key: legs, **extra}``."""
    return {key: list(legs), **extra}
