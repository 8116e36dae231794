"""The simulated env's keywords: those handed to the core's engine, the env's own options
(``EnvOptions``: task commands, episode length, terrain, broken legs, and the
randomisation and scenario keywords), their checks, and the pipeline spec."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hexapod_env.core import pipeline_spec, spec_keywords
from hexapod_env.envs.randomization import Randomization
from hexapod_env.envs.scenarios import Scenario
from hexapod_env.envs.terrain import TERRAINS

#: Keywords handed to the core's engine unchanged: ``spec`` and the pipeline spec's keywords,
#: each the name of a spec field (``spec_keywords()``; defaults: ``BatchEngine.defaults()``),
#: but ``slope_tan``, which the env sets from ``terrain`` and ``slope_deg``.
ENGINE_KEYS = ("spec", *(k for k in spec_keywords() if k != "slope_tan"))
#: The randomisation keywords and the ``Randomization`` field each sets.
RANDOMIZATION_KEYS = {
    "friction_range": "friction",
    "mass_scale_range": "mass_scale",
    "servo_gain_range": "servo_gain",
    "latency_ticks_range": "latency_ticks",
}
#: The IMU's noise model (``use_imu``), a MEMS IMU of the MPU-6050 class read through its
#: 44 Hz low-pass filter (datasheet, typical): white noise per reading of the gyro
#: (0.005 °/s/√Hz · √44 Hz = 0.0006 rad/s) and of the accelerometer (400 µg/√Hz · √44 Hz
#: = 0.026 m/s²), and a constant gyro bias per axis and episode (σ 0.005 rad/s, about
#: 0.3 °/s: what remains after a start-up calibration). The orientation quaternion is the
#: true one: a robot's attitude filter adds errors this model leaves out.
IMU_GYRO_NOISE_RAD_S = 0.0006
IMU_ACCEL_NOISE_M_S2 = 0.026
IMU_GYRO_BIAS_RAD_S = 0.005
#: The scenario keywords (``hexapod_env.envs.scenarios``).
SCENARIO_KEYS = tuple(k for k in Scenario.__dataclass_fields__ if k != "payload")


@dataclass(frozen=True)
class EnvOptions:
    """Every option of the simulated env but the engine's (``ENGINE_KEYS``)."""

    privileged_obs: bool = False
    command_speed_range: tuple[float, float] = (0.0, 0.15)
    command_yaw_range: tuple[float, float] = (-0.4, 0.4)
    command_resample_s: float = 5.0
    max_episode_s: float = 20.0
    terrain: str = "flat"
    slope_deg: float = 8.0
    rough_height: float = 0.015
    disabled_legs: tuple[int, ...] = ()
    imu_gyro_noise: float = IMU_GYRO_NOISE_RAD_S
    imu_accel_noise: float = IMU_ACCEL_NOISE_M_S2
    imu_gyro_bias: float = IMU_GYRO_BIAS_RAD_S
    randomization: Randomization = field(default_factory=Randomization)
    scenario: Scenario = field(default_factory=Scenario)

    def check(self, ticks_per_step: int) -> None:
        """``ValueError`` naming the argument, its value and what is allowed."""

        def finite_range(name: str, r: Any, lo: float, hi: float) -> None:
            ok = (
                isinstance(r, tuple | list)
                and len(r) == 2
                and all(isinstance(x, int | float) and math.isfinite(x) for x in r)
                and lo <= r[0] <= r[1] <= hi
            )
            if not ok:
                raise ValueError(
                    f"{name} = {r!r}: expected (low, high) with {lo} <= low <= high <= {hi}"
                )

        finite_range("command_speed_range", self.command_speed_range, 0.0, 1.0)
        finite_range("command_yaw_range", self.command_yaw_range, -5.0, 5.0)
        for name, v, lo, hi in (
            ("command_resample_s", self.command_resample_s, 1e-3, math.inf),
            ("max_episode_s", self.max_episode_s, 1e-3, math.inf),
            ("slope_deg", self.slope_deg, -45.0, 45.0),
            ("rough_height", self.rough_height, 1e-4, 0.2),
            ("imu_gyro_noise", self.imu_gyro_noise, 0.0, 10.0),
            ("imu_accel_noise", self.imu_accel_noise, 0.0, 100.0),
            ("imu_gyro_bias", self.imu_gyro_bias, 0.0, 10.0),
        ):
            if not (isinstance(v, int | float) and lo <= v <= hi):
                raise ValueError(f"{name} = {v!r} is out of range: allowed {lo} ..= {hi}")
        if self.terrain not in TERRAINS:
            raise ValueError(f"terrain = {self.terrain!r}: expected 'flat', 'rough' or 'slope'")
        if not isinstance(self.privileged_obs, bool):
            raise ValueError(f"privileged_obs = {self.privileged_obs!r}: expected a bool")
        bad = [leg for leg in self.disabled_legs if leg not in range(6)]
        if bad:
            raise ValueError(f"disabled_legs = {list(self.disabled_legs)}: legs are 0 ..= 5")
        self.randomization.check(ticks_per_step)


def split_options(
    kwargs: dict[str, Any],
) -> tuple[dict[str, Any], EnvOptions]:
    """The engine's keywords (left out: the core's defaults) and the env's options."""
    engine = {k: kwargs.pop(k) for k in ENGINE_KEYS if k in kwargs}
    if "spec" in engine:
        engine["spec"] = read_spec(engine["spec"])
    randomization = Randomization(
        **{field: kwargs.pop(key) for key, field in RANDOMIZATION_KEYS.items() if key in kwargs}
    )
    legs = kwargs.pop("disabled_legs", ())
    scenario = Scenario(**{k: kwargs.pop(k) for k in SCENARIO_KEYS if k in kwargs})
    options = EnvOptions(
        disabled_legs=tuple(sorted(set(legs))),
        randomization=randomization,
        scenario=scenario,
        **kwargs,
    )
    return engine, options


def read_spec(spec: Any) -> str | None:
    """A pipeline spec (``hexapod_core::spec``) given as TOML text, as the path of a TOML
    file (``.toml``) or as a dict of its tables (``{"cpg": {"alpha": 12.0}}``, laid over the
    core's defaults); ``None`` for the core's defaults."""
    if spec is None:
        return None
    if isinstance(spec, Path) or (isinstance(spec, str) and spec.endswith(".toml")):
        return Path(spec).read_text()
    if isinstance(spec, str):
        return spec
    if isinstance(spec, Mapping):
        return pipeline_spec(dict(spec))
    raise ValueError(
        f"spec = {spec!r}: expected TOML text, the path of a .toml file or a dict of its tables"
    )


def check_keywords(kwargs: dict[str, Any]) -> None:
    """``TypeError`` naming every keyword the env does not know."""
    known = (
        set(ENGINE_KEYS)
        | set(SCENARIO_KEYS)
        | set(RANDOMIZATION_KEYS)
        | (set(EnvOptions.__dataclass_fields__) - {"randomization", "scenario"})
    )
    unknown = set(kwargs) - known
    if unknown:
        raise TypeError(f"unknown env arguments: {sorted(unknown)}")
