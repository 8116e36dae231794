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
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from hexapod_env.core import gait_names, gait_table
from hexapod_env.envs.cpg_env import HexapodCPGEnv

GAITS = gait_names()


def _inv(x: float, lo: float, hi: float) -> float:
    return float(np.clip(2.0 * (x - lo) / (hi - lo) - 1.0, -1.0, 1.0)) if hi > lo else -1.0


class FixedGaitBaseline:
    """One gait, open-loop: the command → step size, heading, turn, frequency (module doc)."""

    def __init__(
        self,
        env: HexapodCPGEnv,
        gait: str,
        frequency: float = 1.0,
        step_height: float = 0.03,
        foot_radius: float = 0.25,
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
        vx, vy, yaw = np.asarray(obs, dtype=np.float64)[i : i + 3]
        return float(vx), float(vy), float(yaw)

    def command(self, obs: npt.ArrayLike) -> dict[str, Any]:
        """The CPG command for the task command in ``obs``."""
        vx, vy, yaw = self.task_command(obs)
        v = math.hypot(vx, vy)
        u = abs(yaw) * self.foot_radius
        s = v + u
        turn = math.copysign(u / s, yaw) if s > 0 else 0.0
        lo_f, hi_f = self.env.frequency_range
        nu = float(np.clip(self.frequency, lo_f, hi_f))
        a = s * self.duty / nu
        a_max = self.env.step_size_range[1]
        if a > a_max:
            nu = float(np.clip(s * self.duty / a_max, lo_f, hi_f))
            a = min(a_max, s * self.duty / nu)
        return {
            "gait": self.gait,
            "step_size": a,
            "step_height": self.step_height if s > 0 else 0.0,
            "heading": math.atan2(vy, vx) if v > 0 else 0.0,
            "turn": turn,
            "frequency": nu,
        }

    def action(self, command: dict[str, Any]) -> npt.NDArray[np.float32]:
        """The action that decodes to ``command``."""
        env = self.env
        scores = [1.0 if g == command["gait"] else -1.0 for g in GAITS]
        size = _inv(command["step_size"], *env.step_size_range)
        height = _inv(command["step_height"], *env.step_height_range)
        n = 6 if env.action_mode == "per_leg" else 1
        rest = [
            command["heading"] / math.pi,
            command["turn"],
            _inv(command["frequency"], *env.frequency_range),
        ]
        return np.array(scores + [size] * n + [height] * n + rest, dtype=np.float32)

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
