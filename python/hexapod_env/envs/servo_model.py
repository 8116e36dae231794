"""The simulated AX-12A servo's parameters, opt-in: ``servo_params=`` of the env.

The parameters, their defaults and ranges, and the set-point filter are the core's
(``SimServoParams`` and ``SetpointFilter``, ``rust/hexapod-core/src/servo/sim.rs``); this
module writes them into a MuJoCo model and finds a robot config's file.

By default the env's servos are the model's (``mjcf/hexapod.xml``, written by
``mjcf/generate.py`` from ``SimServoParams()``: position actuators, joint damping, armature and
friction loss) following the set-points of the core's AX-12A motion
(``ax12::Ax12Motion``). A ``servo_params`` TOML file (``python -m
hexapod_env.sysid`` writes one from a robot's log) replaces those values, and adds what the
default model does not have: a lower speed limit of the set-point, backlash (a play of the
set-point: the actuator follows it only once the command has crossed the gap) and a delay of
the set-point. Every key is optional (a missing one keeps its default, the field of
``SimServoParams``), an unknown key or a value outside its range is refused naming it. The
keys (``SimServoParams().to_toml()`` writes every one with its default)::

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

import tomllib
from pathlib import Path

import mujoco

from hexapod_env._core import (
    NO_LOAD_SPEED_RAD_S,
    STALL_TORQUE_NM,
    SetpointFilter,
    SimServoParams,
)

__all__ = [
    "NO_LOAD_SPEED_RAD_S",
    "STALL_TORQUE_NM",
    "SetpointFilter",
    "SimServoParams",
    "apply_to_model",
    "servo_params_of_config",
]


def apply_to_model(params: SimServoParams, model: mujoco.MjModel) -> None:
    """Writes the actuator and joint values of ``params`` into ``model`` (its 18 servos)."""
    kp = params.kp_nm_rad
    model.actuator_gainprm[:, 0] = kp
    model.actuator_biasprm[:, 1] = -kp
    model.actuator_biasprm[:, 2] = -params.kv_nm_s_rad
    model.actuator_forcerange[:, 0] = -params.force_limit_nm
    model.actuator_forcerange[:, 1] = params.force_limit_nm
    dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    model.dof_damping[dofs] = params.damping_nm_s_rad
    model.dof_armature[dofs] = params.armature_kg_m2
    model.dof_frictionloss[dofs] = params.frictionloss_nm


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
