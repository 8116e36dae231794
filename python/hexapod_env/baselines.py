"""Fixed CPG baselines with the interface of a trained policy (``predict(obs)``).

A fixed-gait baseline turns the task command at the end of the observation (v_x, v_y in the
body frame [m/s], yaw rate [rad/s]) into the CPG command open-loop:

- direction of travel δ = atan2(v_y, v_x);
- with feet at radius R from the centre, turning at ω needs the feet to sweep at u = |ω| R;
  the step speed is s = ‖v‖ + u and the turn blend is sign(ω) · u / s;
- a foot covers one stride a during the stance part (the duty factor β) of a period 1/ν, so
  the body moves at a ν / β without slip: a = s β / ν at the baseline's frequency ν; if a
  would exceed the largest step, ν is raised instead (up to the largest frequency).

``SpeedRuleBaseline`` picks the gait from the commanded speed (slow: wave, then tetrapod,
rice, tripod) and then acts as that gait's fixed baseline.

Calibrated baselines (``CalibratedGaitBaseline``, ``CalibratedSpeedRule``; the defaults of
``train.evaluate``) keep the same open-loop structure, one gait and no feedback beyond the
command, but replace the no-slip relations by tables measured in simulation
(``python/hexapod_env/data/baseline_calibration.json``, written by ``python -m train.calibrate``;
the fit is documented in ``docs/baselines.md``): per gait, a frequency schedule ν(S) over the
no-slip foot speed S = a ν / β, the speed reached along each of four directions of travel
(forward, left, backward, right) and the yaw rate reached turning on the spot, at each S of
the schedule, slip included, and the direction error per direction. A command (v, δ, ω) asks
for the foot speed S_v that reaches v along δ (the inverse of the tables, interpolated
between the two nearest directions with weights cos² and sin²) plus the foot speed S_ω that
reaches |ω| on the spot (times a yaw gain tuned on calibration episodes); the turn blend is
sign(ω) S_ω / (S_v + S_ω), the frequency ν(S), the step size a = S β / ν with
S = S_v + S_ω kept within the schedule (a command beyond the gait's reach walks at the
largest foot speed measured), and the direction δ minus the measured direction error.

Closed-loop baselines (``ClosedLoopGaitBaseline``, named ``<gait>_closed_loop``) are the
calibrated gait with feedback: the observation's ``odometry`` block (the body's velocity and
yaw rate from leg odometry, what the policy sees too), low-pass filtered, drives a PI
correction of the velocity and yaw rate the calibrated gait is asked for. The gains are tuned
on calibration episodes by tracking error (``python -m train.closed_loop``) and stored in the
calibration file. The feed-forward is the calibrated gait's own (its tuned yaw gain), so
with zero gains a closed-loop baseline is its open-loop one.
"""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.core import gait_names, gait_table
from hexapod_env.envs.cpg_env import HexapodCPGEnv
from hexapod_env.envs.tasks import TASK_COMMAND_LEN

GAITS = gait_names()
#: The fitted tables of the calibrated baselines (``python -m train.calibrate``).
CALIBRATION_FILE = Path(__file__).resolve().parent / "data" / "baseline_calibration.json"
#: Directions of travel of the calibration tables [rad], in the order of a full turn.
DIRECTIONS = {"forward": 0.0, "left": math.pi / 2, "backward": math.pi, "right": -math.pi / 2}
#: The feet's radius from the body's centre R [m] of the no-slip turning rule (module doc).
FOOT_RADIUS_M = 0.25
#: The fixed baselines' step height [m] (the calibrated ones take theirs from the tables).
STEP_HEIGHT_M = 0.03


class FixedGaitBaseline:
    """One gait, open-loop: the command → step size, direction, turn, frequency (module doc)."""

    def __init__(
        self,
        env: HexapodCPGEnv,
        gait: str,
        frequency: float = 1.0,
        step_height: float = STEP_HEIGHT_M,
        foot_radius: float = FOOT_RADIUS_M,
    ) -> None:
        if gait not in GAITS:
            raise ValueError(f"gait = {gait!r}: expected one of {', '.join(GAITS)}")
        self.env = env
        self.gait = gait
        self.duty = gait_table(gait)[2]
        self.frequency = frequency
        self.step_height = step_height
        self.foot_radius = foot_radius

    def task_command(self, obs: npt.ArrayLike) -> tuple[float, float, float]:
        """The task command (v_x, v_y [m/s], yaw rate [rad/s]) in ``obs``."""
        i = self.env.command_index
        vx, vy, yaw = np.asarray(obs, dtype=np.float64)[i : i + TASK_COMMAND_LEN]
        return float(vx), float(vy), float(yaw)

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        """The CPG command for the task command in ``obs``."""
        vx, vy, yaw = self.task_command(obs)
        v = math.hypot(vx, vy)
        u = abs(yaw) * self.foot_radius
        s = v + u
        turn = math.copysign(u / s, yaw) if s > 0 else 0.0
        direction = math.atan2(vy, vx) if v > 0 else 0.0
        return self._gait_command(s, self.frequency, direction, turn)

    def _gait_command(self, s: float, nu: float, direction: float, turn: float) -> dict[str, Any]:
        """The command of foot speed ``s`` [m/s] at frequency ``nu`` [Hz] (clipped to the
        env's range): step size ``s · duty / ν``, raising ν where that exceeds the largest
        step size."""
        lo_f, hi_f = self.env.frequency_range_hz
        nu = float(np.clip(nu, lo_f, hi_f))
        a = s * self.duty / nu
        a_max = self.env.step_size_range_m[1]
        if a > a_max:
            nu = float(np.clip(s * self.duty / a_max, lo_f, hi_f))
            a = min(a_max, s * self.duty / nu)
        return {
            "gait": self.gait,
            "step_size": a,
            "step_height": self.step_height if s > 0 else 0.0,
            "direction": direction,
            "turn": turn,
            "frequency": nu,
        }

    def action(self, command: dict[str, Any]) -> npt.NDArray[np.float32]:
        """The action of the env's table that decodes to ``command`` (the core's encoder)."""
        return self.env.encode_action(command)

    def predict(
        self,
        obs: npt.ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], None]:
        """Like a stable-baselines3 policy: ``(action, None)``."""
        return self.action(self.command(obs)), None


class SpeedRuleBaseline(FixedGaitBaseline):
    """Gait from the commanded speed: below each threshold [m/s] the slower gait."""

    def __init__(
        self, env: HexapodCPGEnv, thresholds: tuple[float, float, float] = (0.03, 0.06, 0.09)
    ) -> None:
        super().__init__(env, "tripod")
        self.thresholds = thresholds
        self.fixed = {g: FixedGaitBaseline(env, g) for g in GAITS}

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        vx, vy, yaw = self.task_command(obs)
        s = math.hypot(vx, vy) + abs(yaw) * self.foot_radius
        k = sum(s >= t for t in self.thresholds)
        return self.fixed[GAITS[k]].command(obs)


@cache
def _load(path: str) -> dict[str, Any]:
    return dict(json.loads(Path(path).read_text()))


def load_calibration(path: str | Path | None = None) -> dict[str, Any]:
    """The calibration tables (default: the file shipped in the package)."""
    p = Path(path) if path is not None else CALIBRATION_FILE
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no calibration tables (python -m train.calibrate)")
    return _load(str(p.resolve()))


def _inverse(speed: float, foot_speed: npt.NDArray[np.float64], reached: Any) -> float:
    """The foot speed S that reaches ``speed`` by a table reached(S): the table made
    monotone and interpolated; beyond its reach, the table's last foot speed."""
    r = np.maximum.accumulate(np.asarray(reached, dtype=np.float64))
    if float(r[-1]) <= 0.0:
        return 0.0
    return float(np.interp(speed, r, foot_speed))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class CalibratedGaitBaseline(FixedGaitBaseline):
    """One gait, open-loop, through the calibration tables (module doc)."""

    def __init__(
        self,
        env: HexapodCPGEnv,
        gait: str,
        calibration: dict[str, Any] | None = None,
        yaw_gain: float | None = None,
    ) -> None:
        cal = calibration if calibration is not None else load_calibration()
        super().__init__(env, gait, step_height=float(cal["step_height_m"]))
        if gait not in cal["gaits"]:
            raise ValueError(f"gait = {gait!r}: the calibration has {', '.join(cal['gaits'])}")
        t = cal["gaits"][gait]
        self.foot_speed = np.asarray(t["foot_speed_mps"], dtype=np.float64)
        self.schedule = np.asarray(t["frequency_hz"], dtype=np.float64)
        self.reached = {d: np.asarray(t["speed_mps"][d]) for d in DIRECTIONS}
        self.direction_error = {d: np.asarray(t["direction_error_rad"][d]) for d in DIRECTIONS}
        self.yaw_reached = {k: np.asarray(t["yaw_rate_radps"][k]) for k in ("left", "right")}
        self.yaw_gain = float(t.get("yaw_gain", 1.0) if yaw_gain is None else yaw_gain)

    def _neighbours(self, delta: float) -> list[tuple[str, float]]:
        """The two calibrated directions around ``delta`` with weights cos², sin²."""
        names = list(DIRECTIONS)  # forward, left, backward, right: a quarter turn apart
        k = math.floor(_wrap(delta) / (math.pi / 2)) % 4
        lo, hi = names[k], names[(k + 1) % 4]
        frac = _wrap(delta - DIRECTIONS[lo]) / (math.pi / 2)
        return [(lo, math.cos(frac * math.pi / 2) ** 2), (hi, math.sin(frac * math.pi / 2) ** 2)]

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        vx, vy, yaw = self.task_command(obs)
        v = math.hypot(vx, vy)
        delta = math.atan2(vy, vx) if v > 0 else 0.0
        near = self._neighbours(delta)
        s_v = sum(w * _inverse(v, self.foot_speed, self.reached[d]) for d, w in near) if v else 0.0
        err = sum(
            w * float(np.interp(s_v, self.foot_speed, self.direction_error[d])) for d, w in near
        )
        side = "left" if yaw >= 0 else "right"
        s_w = self.yaw_gain * _inverse(abs(yaw), self.foot_speed, self.yaw_reached[side])
        s = s_v + s_w
        turn = math.copysign(s_w / s, yaw) if s > 0 else 0.0
        # Beyond the measured schedule the gait was never seen to walk: keep to its end.
        s = min(s, float(self.foot_speed[-1]))
        nu = float(np.interp(s, self.foot_speed, self.schedule))
        return self._gait_command(s, nu, _wrap(delta - err) if v > 0 else 0.0, turn)


class CalibratedSpeedRule(CalibratedGaitBaseline):
    """The speed rule through calibrated gaits, with thresholds tuned on calibration episodes:
    commanded speed ‖v‖ below ``thresholds[k]`` [m/s] and at or above the one before walks
    ``gaits[k]``, the rest ``gaits[-1]``."""

    def __init__(self, env: HexapodCPGEnv, calibration: dict[str, Any] | None = None) -> None:
        cal = calibration if calibration is not None else load_calibration()
        rule = cal["speed_rule"]
        self.thresholds = tuple(float(t) for t in rule["thresholds_mps"])
        self.order = tuple(str(g) for g in rule["gaits"])
        if len(self.order) != len(self.thresholds) + 1:
            raise ValueError("speed_rule: one gait more than thresholds expected")
        super().__init__(env, self.order[-1], cal)
        self.fixed = {g: CalibratedGaitBaseline(env, g, cal) for g in set(self.order)}

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        vx, vy, _ = self.task_command(obs)
        v = math.hypot(vx, vy)
        k = sum(v >= t for t in self.thresholds)
        return self.fixed[self.order[k]].command(obs)


#: Gains of the closed-loop baselines where the calibration file has none (no correction).
OPEN_LOOP_GAINS = {
    "kp_velocity": 0.0,
    "ki_velocity": 0.0,
    "kp_yaw": 0.0,
    "ki_yaw": 0.0,
    "filter_s": 0.2,
}
#: The closed-loop baselines' corrected command stays within these [m/s], [rad/s]: a
#: little beyond the env's default command ranges.
MAX_CORRECTED = (0.2, 0.6)


class ClosedLoopGaitBaseline(CalibratedGaitBaseline):
    """A calibrated gait with a PI correction from the observation's leg odometry (module
    doc). ``gains``: ``kp_velocity``, ``ki_velocity`` [1/s], ``kp_yaw``, ``ki_yaw`` [1/s] and the
    estimate's low-pass time constant ``filter_s`` [s]; default: the calibration file's
    ``closed_loop`` block for the gait. Keeps state: call ``reset()`` at each episode's start
    (``train.episodes.episode`` does); a new task command also clears the integrators."""

    def __init__(
        self,
        env: HexapodCPGEnv,
        gait: str,
        calibration: dict[str, Any] | None = None,
        gains: dict[str, float] | None = None,
    ) -> None:
        cal = calibration if calibration is not None else load_calibration()
        super().__init__(env, gait, cal)
        g = gains if gains is not None else cal.get("closed_loop", {}).get(gait, OPEN_LOOP_GAINS)
        missing = set(OPEN_LOOP_GAINS) - set(g)
        if missing:
            raise ValueError(f"gains: missing {', '.join(sorted(missing))}")
        self.gains = {k: float(g[k]) for k in OPEN_LOOP_GAINS}
        for k, v in self.gains.items():
            if not math.isfinite(v) or v < 0.0:
                raise ValueError(f"gains[{k!r}] = {v}: expected a finite number >= 0")
        st = env.observation_structure
        self._odometry = slice(*st["odometry"])
        self.dt = float(env.policy_dt_s)
        self.reset()

    def reset(self) -> None:
        """Forgets the filtered estimate, the integrators and the last command."""
        self.estimate = np.zeros(3)
        self.integral = np.zeros(3)
        self.last_command: tuple[float, float, float] | None = None
        self.corrected = (0.0, 0.0, 0.0)

    def update(self, obs: npt.ArrayLike) -> tuple[float, float, float]:
        """One policy step of the feedback: the corrected task command for ``obs``."""
        o = np.asarray(obs, dtype=np.float64)
        cmd = super().task_command(o)
        if cmd != self.last_command:
            self.integral[:] = 0.0
            self.last_command = cmd
        g = self.gains
        alpha = self.dt / (g["filter_s"] + self.dt)
        self.estimate += alpha * (o[self._odometry] - self.estimate)
        err = np.asarray(cmd) - self.estimate
        kp = np.array([g["kp_velocity"], g["kp_velocity"], g["kp_yaw"]])
        ki = np.array([g["ki_velocity"], g["ki_velocity"], g["ki_yaw"]])
        lim = np.array([MAX_CORRECTED[0], MAX_CORRECTED[0], MAX_CORRECTED[1]])
        self.integral = np.clip(self.integral + ki * err * self.dt, -lim, lim)
        out = np.asarray(cmd) + kp * err + self.integral
        v = math.hypot(out[0], out[1])
        if v > MAX_CORRECTED[0]:
            out[:2] *= MAX_CORRECTED[0] / v
        out[2] = float(np.clip(out[2], -MAX_CORRECTED[1], MAX_CORRECTED[1]))
        # A standing command stays standing: feedback only corrects a motion asked for.
        if cmd == (0.0, 0.0, 0.0):
            out[:] = 0.0
        self.corrected = (float(out[0]), float(out[1]), float(out[2]))
        return self.corrected

    def task_command(self, obs: npt.ArrayLike) -> tuple[float, float, float]:
        """The corrected task command of the last ``update``."""
        return self.corrected

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        """One step of the feedback, then the calibrated gait's command for the corrected
        task command (``predict`` is the baselines' own)."""
        self.update(obs)
        return super().command(obs)


#: Policy steps in a row without ground contact after which the damage rule takes a leg
#: for lost (2 s at the default 0.1 s policy step; a working leg in stance touches the
#: ground within a cycle at every frequency of the action table).
LOST_AFTER_STEPS = 20
#: The command the damage rule's postures are computed for: walking forward, the working
#: legs at this step size [m] and height [m], at this frequency [Hz].
DAMAGE_REFERENCE = {"step_size": 0.04, "step_height": 0.03, "frequency": 1.0}


@cache
def damage_posture(lost: tuple[int, ...], gait: str) -> dict[str, Any]:
    """The core's posture for walking ``gait`` with the ``lost`` legs parked
    (``Controller.damage_posture`` at ``DAMAGE_REFERENCE``), cached per process."""
    from hexapod_env.core import Controller

    step = [0.0 if i in lost else DAMAGE_REFERENCE["step_size"] for i in range(6)]
    height = [0.0 if i in lost else DAMAGE_REFERENCE["step_height"] for i in range(6)]
    c = Controller()
    c.set_command(
        gait=gait, step_size=step, step_height=height, frequency=DAMAGE_REFERENCE["frequency"]
    )
    return dict(c.damage_posture(list(lost)))


def damage_command(
    c: dict[str, Any], lost: tuple[int, ...], four_leg: bool, posture_scale: float
) -> dict[str, Any]:
    """``c`` (a baseline's command) adapted to the ``lost`` legs, as the damage rule does:
    zero step size and height for them; with exactly two lost and ``four_leg``, the
    four-leg wave parking them; with at most two lost, the core's damage posture
    (``damage_posture``) scaled by ``posture_scale``."""
    if not lost:
        return c
    step = [0.0 if i in lost else float(np.mean(c["step_size"])) for i in range(6)]
    height = [0.0 if i in lost else float(np.mean(c["step_height"])) for i in range(6)]
    c = {**c, "step_size": step, "step_height": height}
    if four_leg and len(lost) == 2:
        c["gait"] = f"four_leg:{lost[0]}+{lost[1]}"
    if posture_scale > 0 and len(lost) <= 2:
        p = damage_posture(lost, c["gait"])
        k = posture_scale
        c["body_height"] = k * p["body_height"]
        c["body_shift"] = [k * x for x in p["body_shift"]]
        c["foot_radial"] = [k * x for x in p["foot_radial"]]
        c["foot_tangential"] = [k * x for x in p["foot_tangential"]]
    return c


def _check_damage_options(env: HexapodCPGEnv, posture_scale: float, four_leg: bool) -> None:
    if not (math.isfinite(posture_scale) and 0.0 <= posture_scale <= 1.0):
        raise ValueError(f"posture_scale = {posture_scale}: allowed 0 ..= 1")
    if (four_leg or posture_scale > 0) and env.action_mode != "per_leg_posture":
        raise ValueError(
            "the damage rule's four-leg gait and posture need action_mode = "
            f"'per_leg_posture', not {env.action_mode!r}"
        )


#: Where ``train.damage`` writes the damage rule's tuned options.
DAMAGE_RULE_PATH = Path(__file__).parent / "data" / "damage_rule.json"


def _damage_rule() -> dict[str, Any]:
    if not DAMAGE_RULE_PATH.is_file():
        return {"gait": "tetrapod", "posture_scale": 1.0, "four_leg": True}
    return dict(json.loads(DAMAGE_RULE_PATH.read_text())["options"])


#: The damage rule's options as tuned on the validation block ``seeds.DAMAGE``
#: (``DAMAGE_RULE_PATH``, written by ``train.damage``): base gait, posture scale, four-leg gait.
DAMAGE_RULE: dict[str, Any] = _damage_rule()


class DamageRuleBaseline(ClosedLoopGaitBaseline):
    """A fixed rule for leg loss on top of a closed-loop calibrated gait: a leg whose contact
    estimate (the observation's ``contact`` block) stays 0 for ``lost_after_steps`` policy
    steps is taken for lost, for the rest of the episode, and the command is adapted to the
    lost legs (``damage_command``: zero steps for them, the four-leg wave with two lost,
    and the core's damage posture). Needs the ``per_leg_posture`` action mode when
    ``four_leg`` or a posture is used. Its options are tuned on the validation block
    ``seeds.DAMAGE`` (``train.damage``)."""

    def __init__(
        self,
        env: HexapodCPGEnv,
        gait: str = "tetrapod",
        calibration: dict[str, Any] | None = None,
        posture_scale: float = 1.0,
        four_leg: bool = True,
        lost_after_steps: int = LOST_AFTER_STEPS,
    ) -> None:
        _check_damage_options(env, posture_scale, four_leg)
        if lost_after_steps < 1:
            raise ValueError(f"lost_after_steps = {lost_after_steps}: allowed >= 1")
        self.posture_scale = float(posture_scale)
        self.four_leg = bool(four_leg)
        self.lost_after_steps = int(lost_after_steps)
        self._contact = slice(*env.observation_structure["contact"])
        super().__init__(env, gait, calibration)

    def reset(self) -> None:
        """Forgets the feedback's state and the lost legs."""
        super().reset()
        self.silent = np.zeros(6, dtype=np.int64)
        self.lost: tuple[int, ...] = ()

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        o = np.asarray(obs, dtype=np.float64)
        touching = o[self._contact] > 0.5
        self.silent = np.where(touching, 0, self.silent + 1)
        found = np.flatnonzero(self.silent >= self.lost_after_steps)
        self.lost = tuple(sorted({*self.lost, *(int(i) for i in found)}))
        return damage_command(super().command(obs), self.lost, self.four_leg, self.posture_scale)


class DamageTeacher(CalibratedGaitBaseline):
    """The damage rule as a teacher for behaviour cloning (``train.warm_start``): open-loop
    and without state, told which legs are lost (``predict_for``) instead of detecting
    them, so one instance labels every training env."""

    def __init__(
        self,
        env: HexapodCPGEnv,
        gait: str = "tetrapod",
        calibration: dict[str, Any] | None = None,
        posture_scale: float = 1.0,
        four_leg: bool = True,
    ) -> None:
        _check_damage_options(env, posture_scale, four_leg)
        self.posture_scale = float(posture_scale)
        self.four_leg = bool(four_leg)
        super().__init__(env, gait, calibration)

    def predict_for(
        self, obs: npt.ArrayLike, lost: tuple[int, ...]
    ) -> tuple[npt.NDArray[np.float32], None]:
        """The action for ``obs`` with the ``lost`` legs out."""
        c = damage_command(
            self.command(obs), tuple(sorted(lost)), self.four_leg, self.posture_scale
        )
        return self.action(c), None


#: Every baseline by name: the calibrated ones under the gait's name and ``speed_rule``,
#: the closed-loop ones with the suffix ``_closed_loop``, the paper's uncalibrated ones with
#: the suffix ``_uncalibrated``.
BASELINES = (
    *GAITS,
    "speed_rule",
    *(f"{g}_closed_loop" for g in GAITS),
    *(f"{g}_uncalibrated" for g in GAITS),
    "speed_rule_uncalibrated",
    "damage_rule",
)


def make_baseline(
    name: str,
    env: HexapodCPGEnv,
    calibration: dict[str, Any] | None = None,
    options: dict[str, Any] | None = None,
) -> FixedGaitBaseline:
    """A baseline by name (``BASELINES``); ``options`` are the damage rule's (default: its
    tuned ones, ``DAMAGE_RULE``)."""
    if name == "damage_rule":
        return DamageRuleBaseline(env, calibration=calibration, **(options or DAMAGE_RULE))
    if options:
        raise ValueError(f"baseline {name!r} takes no options")
    if name == "speed_rule":
        return CalibratedSpeedRule(env, calibration)
    if name in GAITS:
        return CalibratedGaitBaseline(env, name, calibration)
    if name.endswith("_closed_loop") and name.removesuffix("_closed_loop") in GAITS:
        return ClosedLoopGaitBaseline(env, name.removesuffix("_closed_loop"), calibration)
    if name == "speed_rule_uncalibrated":
        return SpeedRuleBaseline(env)
    base = name.removesuffix("_uncalibrated")
    if name.endswith("_uncalibrated") and base in GAITS:
        return FixedGaitBaseline(env, base)
    raise ValueError(f"baseline = {name!r}: expected one of {', '.join(BASELINES)}")
