"""The action interface shared by the simulated and the real robot's environments: an action
in [-1, 1] → the CPG command (the table in ``hexapod_env.envs.cpg_env``; the Rust twin is
``hexapod_core::action``, which the robot runtime uses to replay exported policies)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from hexapod_env.core import gait_names

GAITS = gait_names()


def _lin(a: float, lo: float, hi: float) -> float:
    return lo + (a + 1.0) * 0.5 * (hi - lo)


class CpgActionInterface:
    """``decode_action``; the env sets the ranges, the mode, the hysteresis and ``_gait``."""

    action_space: Any
    action_mode: str
    step_size_range: tuple[float, float]
    step_height_range: tuple[float, float]
    frequency_range: tuple[float, float]
    gait_hysteresis: float
    _gait: str

    def _init_actions(
        self,
        action_mode: str,
        step_size_range: tuple[float, float],
        step_height_range: tuple[float, float],
        frequency_range: tuple[float, float],
        gait_hysteresis: float,
    ) -> None:
        """Checks the mode, keeps the ranges and makes the action space (the same for the
        simulated and the real robot)."""
        if action_mode not in ("per_leg", "shared"):
            raise ValueError(f"action_mode = {action_mode!r}: expected 'per_leg' or 'shared'")
        self.action_mode = action_mode
        self.step_size_range = step_size_range
        self.step_height_range = step_height_range
        self.frequency_range = frequency_range
        self.gait_hysteresis = gait_hysteresis
        n_act = 4 + (12 if action_mode == "per_leg" else 2) + 3
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._gait = "tripod"

    def decode_action(self, action: npt.ArrayLike) -> dict[str, Any]:
        """The CPG command of an action (see the action table)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}, expected {self.action_space.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"action[{int(bad[0])}] = {a[bad[0]]} is not finite")
        a = np.clip(a, -1.0, 1.0)
        scores = a[:4]
        current = GAITS.index(self._gait)
        best = int(np.argmax(scores))
        if best != current and scores[best] > scores[current] + self.gait_hysteresis:
            self._gait = GAITS[best]
        if self.action_mode == "per_leg":
            size, height, rest = a[4:10], a[10:16], a[16:]
        else:
            size, height, rest = a[4:5].repeat(6), a[5:6].repeat(6), a[6:]
        return {
            "gait": self._gait,
            "step_size": [_lin(x, *self.step_size_range) for x in size],
            "step_height": [_lin(x, *self.step_height_range) for x in height],
            "heading": float(rest[0] * math.pi),
            "turn": float(rest[1]),
            "frequency": _lin(float(rest[2]), *self.frequency_range),
        }
