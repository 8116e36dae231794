"""``RealHexapodEnv``: the real robot with the simulated env's Gymnasium API.

The same policy step as ``HexapodCPGEnv``: one call into the Rust robot runtime
(``hexapod_env._core.RobotRuntime``, the code of ``hexapod walk`` and ``hexapod replay``)
decodes the action with the core's action table and checks it against the controller's
limits, runs its command, and builds the observation of the servo telemetry (the core's
observation, then the task command) with the very code the simulation uses
(``hexapod_core::engine::PolicyIo``). So ``model.predict`` of a policy trained in simulation
(without ``privileged_obs`` or ``use_imu``) runs on the robot from Python. Everything below the
action runs in the runtime: fixed-rate SYNC_WRITEs, round-robin telemetry, limits, start and
stop sequences, fault handling.

- ``reset()``: the first call runs the start sequence (read positions and every servo's
  voltage, temperature and alarm bits, torque on, move slowly to the stance; a servo fault
  found there raises ``ServoFaultError``, a ``RuntimeError`` naming the servo and the
  reason, with the ``ServoFault`` as ``.fault``, before any torque is on); later calls
  settle in the stance. The task command comes from ``set_task_command`` (default
  ``task_command``), not from a random draw.
- ``step(action)``: the command runs for ``policy_dt_s`` (the spec's ``ticks_per_step`` cycles
  of the config's loop rate). An action with NaN or infinite entries, or of the wrong
  length, raises ``ValueError`` naming the entry and changes nothing. The robot measures no
  reward: ``reward`` is 0.0 and ``info`` says so. A servo fault ends the episode
  (``terminated``; ``info["fault"]`` is the ``ServoFault``: ``kind`` (``temperature``,
  ``voltage``, ``status``, ``no_reply``), ``servo_id``, ``joint``, ``reading``, ``limit``,
  ``alarms``, ``message``; the robot has settled).
- ``close()``: settles and applies the config's stop mode (hold or torque off).
- ``spec=``: the pipeline spec a policy was trained with (its run folder's ``spec.toml``, or
  TOML text; fields left out keep their defaults); ``action_mode=`` alone is short for a spec
  of that mode. Without either, the config's own. A spec the config does not run (another
  controller or action table, an IMU, another control period) is refused with
  ``ValueError`` naming the first field that differs.
"""

from __future__ import annotations

import json
import os
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from hexapod_env._core import DEFAULT_TASK_COMMAND, RobotRuntime
from hexapod_env.envs.batch import OBS_BOUND, OBSERVATION_STRUCTURE
from hexapod_env.envs.options import EnvOptions, read_spec

#: The task command a replay starts with unless told another (the core's, as `hexapod replay`).
_TASK_COMMAND: tuple[float, float, float] = (
    DEFAULT_TASK_COMMAND[0],
    DEFAULT_TASK_COMMAND[1],
    DEFAULT_TASK_COMMAND[2],
)

Array = npt.NDArray[np.float64]


class RealHexapodEnv(gym.Env):  # type: ignore[type-arg]
    """The spec is the module docstring."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        config: str | os.PathLike[str] | None = None,
        port: str | None = None,
        *,
        log: str | os.PathLike[str] | None = None,
        spec: str | os.PathLike[str] | None = None,
        action_mode: str | None = None,
        task_command: tuple[float, float, float] = _TASK_COMMAND,
        max_episode_s: float = EnvOptions.max_episode_s,
    ) -> None:
        if spec is not None and action_mode is not None:
            raise ValueError("spec and action_mode: give one (the spec's [action] has the mode)")
        text = read_spec(spec)
        if action_mode is not None:
            text = f"[action]\nmode = {json.dumps(action_mode)}\n"
        self.runtime = RobotRuntime(
            None if config is None else os.fspath(config),
            port,
            None if log is None else os.fspath(log),
            text,
        )
        self.control_dt_s: float = self.runtime.period
        self.ticks: int = self.runtime.ticks_per_step
        self.policy_dt_s = self.control_dt_s * self.ticks
        self.max_episode_s = max_episode_s
        # The action table, under the simulated env's attribute names (the baselines read them).
        table = self.runtime.action_table
        self.action_mode: str = table["action_mode"]
        self.step_size_range_m: tuple[float, float] = tuple(table["step_size_range_m"])
        self.step_height_range_m: tuple[float, float] = tuple(table["step_height_range_m"])
        self.frequency_range_hz: tuple[float, float] = tuple(table["frequency_range_hz"])
        self.gait_hysteresis: float = table["gait_hysteresis"]
        self.action_space = gym.spaces.Box(
            -1.0, 1.0, shape=(self.runtime.action_len,), dtype=np.float32
        )
        self._task = np.asarray(task_command, dtype=np.float64)
        #: The observation's slices, name → (start, stop): the core's layout without the IMU
        #: block, the task command last (the robot has no IMU and no privileged block).
        self.observation_structure: dict[str, tuple[int, int]] = dict(OBSERVATION_STRUCTURE)
        self.command_index, obs_len = OBSERVATION_STRUCTURE["task_command"]
        if obs_len != self.runtime.observation_len:
            raise RuntimeError(
                f"the observation layout ends at {obs_len}, the runtime's observation has "
                f"{self.runtime.observation_len} entries: the extension and the package differ"
            )
        self.observation_space = gym.spaces.Box(
            -OBS_BOUND, OBS_BOUND, shape=(obs_len,), dtype=np.float64
        )
        self._started = False
        self._time = 0.0

    def set_task_command(self, vx: float, vy: float, yaw_rate: float) -> None:
        """The task command (body-frame velocity [m/s], yaw rate [rad/s]) the policy sees."""
        cmd = np.array([vx, vy, yaw_rate], dtype=np.float64)
        if not np.isfinite(cmd).all():
            raise ValueError(f"task command {cmd.tolist()} is not finite")
        self._task = cmd

    def encode_action(self, command: dict[str, Any]) -> npt.NDArray[np.float32]:
        """The action of this env's table that decodes to ``command`` (the core's encoder,
        as the simulated env's)."""
        return self.runtime.encode_action(**command).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Array, dict[str, Any]]:
        super().reset(seed=seed)
        if not self._started:
            self.runtime.start()
            self._started = True
        else:
            self.runtime.settle()
        self.runtime.reset_policy()
        self._time = 0.0
        obs = np.asarray(self.runtime.observation(self._task.tolist()), dtype=np.float64)
        return obs, self._info(None)

    def step(self, action: npt.ArrayLike) -> tuple[Array, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() first: it runs the start sequence")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        obs, fault = self.runtime.step(a, self._task.tolist())
        self._time += self.policy_dt_s
        truncated = self._time >= self.max_episode_s - 1e-9
        return obs, 0.0, fault is not None, truncated and fault is None, self._info(fault)

    def _info(self, fault: Any) -> dict[str, Any]:
        return {
            "gait": self.runtime.gait,
            "command": self._task.copy(),
            "fault": fault,
            "reward": "not measured on the robot",
        }

    def close(self) -> None:
        self.runtime.close()
