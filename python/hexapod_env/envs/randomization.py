"""Per-episode changes of one env's model: domain randomisation and broken legs. Each env of
a batch has its own model, so every env is randomised on its own."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from hexapod_env.core import JOINT_NAMES
from hexapod_env.envs.terrain import rough_field

Array = npt.NDArray[np.float64]
Range = tuple[float, float] | None
#: Servos per leg (the actuators of leg ``l`` are ``3 l … 3 l + 2``).
JOINTS_PER_LEG = len(JOINT_NAMES)


@dataclass(frozen=True)
class Randomization:
    """The ranges sampled at every reset; ``None`` leaves a quantity nominal."""

    friction: Range = None
    mass_scale: Range = None
    servo_gain: Range = None
    latency_ticks: tuple[int, int] | None = None

    def check(self, ticks_per_step: int) -> None:
        """``ValueError`` naming the argument for an empty, negative or non-finite range."""
        for name, r, lo in (
            ("friction_range", self.friction, 0.0),
            ("mass_scale_range", self.mass_scale, 0.0),
            ("servo_gain_range", self.servo_gain, 0.0),
        ):
            if r is None:
                continue
            if len(r) != 2 or not all(np.isfinite(r)) or not (lo < r[0] <= r[1]):
                raise ValueError(
                    f"{name} = {r}: expected (low, high) with {lo} < low <= high, finite"
                )
        lat = self.latency_ticks
        if lat is not None and not (
            len(lat) == 2
            and all(isinstance(x, int | np.integer) for x in lat)
            and 0 <= lat[0] <= lat[1] < ticks_per_step
        ):
            raise ValueError(
                f"latency_ticks_range = {lat}: allowed whole ticks 0 ..= {ticks_per_step - 1}"
            )


class ModelVariation:
    """One env's model: its nominal parameters, broken legs, and the per-episode draws."""

    def __init__(self, model: mujoco.MjModel, disabled_legs: tuple[int, ...]) -> None:
        self.model = model
        for leg in disabled_legs:
            for j in range(JOINTS_PER_LEG):
                a = JOINTS_PER_LEG * leg + j
                model.actuator_gainprm[a, 0] = 0.0
                model.actuator_biasprm[a, 1] = 0.0
        self.nominal = {
            "friction": model.geom_friction.copy(),
            "mass": model.body_mass.copy(),
            "inertia": model.body_inertia.copy(),
            "gain": model.actuator_gainprm.copy(),
            "bias": model.actuator_biasprm.copy(),
        }

    def randomize(self, rng: np.random.Generator, r: Randomization, rough: bool) -> int:
        """Nominal parameters, then the draws of ``r`` (in this order: friction, masses,
        servo gains, the rough ground, the latency); returns the latency [ticks]."""
        m, nom = self.model, self.nominal
        m.geom_friction[:] = nom["friction"]
        m.body_mass[:] = nom["mass"]
        m.body_inertia[:] = nom["inertia"]
        m.actuator_gainprm[:] = nom["gain"]
        m.actuator_biasprm[:] = nom["bias"]
        if r.friction is not None:
            m.geom_friction[:, 0] = rng.uniform(*r.friction)
        if r.mass_scale is not None:
            k = rng.uniform(*r.mass_scale, size=m.nbody)
            m.body_mass[:] = nom["mass"] * k
            m.body_inertia[:] = nom["inertia"] * k[:, None]
        if r.servo_gain is not None:
            k = rng.uniform(*r.servo_gain, size=m.nu)
            m.actuator_gainprm[:, 0] = nom["gain"][:, 0] * k
            m.actuator_biasprm[:, 1] = nom["bias"][:, 1] * k
        if rough:
            # A new seeded heightfield per episode: the same seed, the same ground.
            m.hfield_data[:] = rough_field(rng, int(m.hfield_nrow[0])).ravel()
        lat = r.latency_ticks
        return int(rng.integers(lat[0], lat[1] + 1)) if lat is not None else 0

    def actuators(self) -> Array:
        """The actuators as the engine takes them, (6, 18): gain, bias b0, b1, b2 and the
        force range (MuJoCo's position actuator, gear 1)."""
        m = self.model
        return np.ascontiguousarray(
            np.stack(
                [
                    m.actuator_gainprm[:, 0],
                    m.actuator_biasprm[:, 0],
                    m.actuator_biasprm[:, 1],
                    m.actuator_biasprm[:, 2],
                    m.actuator_forcerange[:, 0],
                    m.actuator_forcerange[:, 1],
                ]
            )
        )
