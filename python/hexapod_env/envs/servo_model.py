"""The simulated AX-12A servo's parameters, opt-in: ``servo_params=`` of the env.

By default the env's servos are the model's (``mjcf/hexapod.xml``, written by
``mjcf/generate.py`` from ``ServoParams()``: position actuators, joint damping, armature and
friction loss) following the set-points of the core's AX-12A motion
(``ax12::Ax12Motion``). A ``servo_params`` TOML file (``python -m
hexapod_env.sysid`` writes one from a robot's log) replaces those values, and adds what the
default model does not have: a lower speed limit of the set-point, backlash (a play of the
set-point: the actuator follows it only once the command has crossed the gap) and a delay of
the set-point. Every key is optional (a missing one keeps its default, the field of
``ServoParams``), an unknown key or a value outside its range is refused naming it. The
keys (``ServoParams().to_toml()`` writes every one with its default)::

    kp_nm_rad          # position gain [N·m/rad]
    damping_nm_s_rad   # joint damping [N·m·s/rad]
    armature_kg_m2     # reflected rotor inertia [kg·m²]
    frictionloss_nm    # dry friction [N·m]
    max_speed_rad_s    # set-point speed limit [rad/s] (default: the no-load speed)
    delay_s            # set-point delay [s]
    backlash_rad       # set-point play [rad]
    force_limit_nm     # actuator force range [N·m] (default: the stall torque)
    kv_nm_s_rad        # actuator velocity gain [N·m·s/rad]

``kv_nm_s_rad`` moves (some of) the motor's back-EMF line from the joint's passive damping
into the actuator: the dynamics stay the same when ``damping + kv`` does, but the
actuator's torque is then the motor's net output rather than its gross drive
(``simreal/servo_params_back_emf.toml``). The env's energy term, the servos' electrical power,
takes the drive either way (the actuator's torque less its own velocity term).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from hexapod_env.ax12 import NO_LOAD_SPEED_RAD_S, STALL_TORQUE_NM

__all__ = [
    "NO_LOAD_SPEED_RAD_S",
    "RANGES",
    "STALL_TORQUE_NM",
    "ServoParams",
    "SetpointFilter",
    "servo_params_of_config",
]
Array = npt.NDArray[np.float64]

#: Allowed range of every parameter.
RANGES: dict[str, tuple[float, float]] = {
    "kp_nm_rad": (0.1, 200.0),
    "damping_nm_s_rad": (0.0, 5.0),
    "armature_kg_m2": (0.0, 0.1),
    "frictionloss_nm": (0.0, 1.0),
    "max_speed_rad_s": (0.1, 20.0),
    "delay_s": (0.0, 0.2),
    "backlash_rad": (0.0, 0.1),
    "force_limit_nm": (0.01, 10.0),
    "kv_nm_s_rad": (0.0, 5.0),
}


@dataclass(frozen=True)
class ServoParams:
    """The simulated servo; the defaults are the model's own values (``mjcf/generate.py``
    writes the model from them): ``ServoParams()`` changes nothing."""

    kp_nm_rad: float = 9.55
    damping_nm_s_rad: float = 0.243
    armature_kg_m2: float = 0.0065
    frictionloss_nm: float = 0.02
    max_speed_rad_s: float = NO_LOAD_SPEED_RAD_S
    delay_s: float = 0.0
    backlash_rad: float = 0.0
    force_limit_nm: float = STALL_TORQUE_NM
    kv_nm_s_rad: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            lo, hi = RANGES[f.name]
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"servo_params: {f.name} = {v!r} is not a finite number")
            if not lo <= v <= hi:
                raise ValueError(
                    f"servo_params: {f.name} = {v} is out of range: allowed {lo} ..= {hi}"
                )

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ServoParams:
        """From a table; an unknown key is refused, naming it."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"servo_params: unknown key {unknown[0]!r}: allowed {sorted(names)}")
        return cls(**{k: float(v) if isinstance(v, int) else v for k, v in d.items()})

    @classmethod
    def load(cls, spec: ServoParams | str | Path | dict[str, Any]) -> ServoParams:
        """From a ``ServoParams``, a dict, TOML text or the path of a ``.toml`` file."""
        if isinstance(spec, ServoParams):
            return spec
        if isinstance(spec, dict):
            return cls.from_dict(spec)
        if isinstance(spec, Path) or (isinstance(spec, str) and spec.endswith(".toml")):
            text = Path(spec).read_text()
        elif isinstance(spec, str):
            text = spec
        else:
            raise ValueError(
                f"servo_params = {spec!r}: expected a ServoParams, a dict, TOML text "
                "or a .toml path"
            )
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"servo_params: not TOML ({e})") from None
        return cls.from_dict(d)

    def to_toml(self) -> str:
        """The parameters as TOML (every key)."""
        return "".join(f"{k} = {v!r}\n" for k, v in asdict(self).items())

    def apply(self, model: mujoco.MjModel) -> None:
        """Writes the actuator and joint values into ``model`` (its 18 servos)."""
        kp = self.kp_nm_rad
        model.actuator_gainprm[:, 0] = kp
        model.actuator_biasprm[:, 1] = -kp
        model.actuator_biasprm[:, 2] = -self.kv_nm_s_rad
        model.actuator_forcerange[:, 0] = -self.force_limit_nm
        model.actuator_forcerange[:, 1] = self.force_limit_nm
        dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
        model.dof_damping[dofs] = self.damping_nm_s_rad
        model.dof_armature[dofs] = self.armature_kg_m2
        model.dof_frictionloss[dofs] = self.frictionloss_nm

    @property
    def filters_setpoints(self) -> bool:
        """Whether the set-points need the filter (speed limit, backlash or delay)."""
        return (
            self.max_speed_rad_s < NO_LOAD_SPEED_RAD_S - 1e-12
            or self.backlash_rad > 0.0
            or self.delay_s > 0.0
        )


def servo_params_of_config(config: str | Path) -> Path | None:
    """The ``sim_servo_params`` file a robot config (TOML) points to, relative to the
    config's folder; ``None`` when it names none."""
    path = Path(config)
    try:
        d = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not TOML ({e})") from None
    name = d.get("sim_servo_params")
    if name is None:
        return None
    if not isinstance(name, str):
        raise ValueError(f"{path}: sim_servo_params = {name!r}: expected a file name")
    return (path.parent / name).resolve()


class SetpointFilter:
    """The set-point path of ``ServoParams`` for ``n`` envs of ``nu`` servos: a speed limit,
    then the play of the backlash, then a delay (linear between physics steps, so that a
    fit sees a smooth change)."""

    def __init__(self, params: ServoParams, n: int, nu: int, physics_dt: float) -> None:
        self.p = params
        self.dt = physics_dt
        steps = params.delay_s / physics_dt
        self.whole = int(math.floor(steps))
        self.frac = steps - self.whole
        self.limited = np.zeros((n, nu))
        self.played = np.zeros((n, nu))
        self.size = self.whole + 2
        self.history = np.zeros((n, self.size, nu))
        self.head = 0

    def reset(self, i: int, q: npt.ArrayLike) -> None:
        """Env ``i`` at rest at the set-points ``q``."""
        self.limited[i] = q
        self.played[i] = q
        self.history[i] = np.asarray(q)[None, :]

    def apply(self, setpoints: Array, envs: slice | None = None) -> None:
        """Filters ``setpoints`` (n, steps, nu) in place (the rows of ``envs`` if given).
        Every env's history advances together: a batch steps all its envs, a replay one."""
        sl = envs if envs is not None else slice(None)
        lim, play, hist = self.limited[sl], self.played[sl], self.history[sl]
        step = self.p.max_speed_rad_s * self.dt
        half = 0.5 * self.p.backlash_rad
        head, size, whole, frac = self.head, self.size, self.whole, self.frac
        for s in range(setpoints.shape[1]):
            lim += np.clip(setpoints[:, s] - lim, -step, step)
            np.clip(play, lim - half, lim + half, out=play)
            head = (head + 1) % size
            hist[:, head] = play
            a = hist[:, (head - whole) % size]
            b = hist[:, (head - whole - 1) % size]
            setpoints[:, s] = (1.0 - frac) * a + frac * b
        self.limited[sl], self.played[sl], self.history[sl] = lim, play, hist
        self.head = head
