"""The action interface shared by the simulated and the real robot's environments: an action
in [-1, 1] → the CPG command (the table in ``HexapodCPGEnv``'s docstring), decoded by the
core's ``hexapod_core::action::ActionDecoder``, the very code ``hexapod replay`` runs on the
robot for an exported policy."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from hexapod_env.core import ActionDecoder


class CpgActionInterface:
    """``decode_action``; the env sets the ranges, the mode and the hysteresis."""

    action_space: Any
    action_mode: str
    step_size_range: tuple[float, float]
    step_height_range: tuple[float, float]
    frequency_range: tuple[float, float]
    gait_hysteresis: float
    _gait: str
    _decoder: ActionDecoder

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
        self._reset_actions()

    def _reset_actions(self) -> None:
        """Back to tripod, as every episode starts (the hysteresis compares with it)."""
        self._decoder = ActionDecoder(
            self.action_mode,
            self.step_size_range,
            self.step_height_range,
            self.frequency_range,
            self.gait_hysteresis,
        )
        self._gait = "tripod"

    def decode_action(self, action: npt.ArrayLike) -> dict[str, Any]:
        """The CPG command of an action (see the action table). Values outside [-1, 1] are
        clipped; NaN or inf raise ``ValueError`` naming the entry, and change nothing."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}, expected {self.action_space.shape}")
        cmd = dict(self._decoder.decode(a))
        self._gait = str(cmd["gait"])
        return cmd
