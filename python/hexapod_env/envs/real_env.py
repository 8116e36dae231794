"""``RealHexapodEnv``: the real robot with the simulated env's Gymnasium API.

The same action space and decoding as ``HexapodCPGEnv`` (``CpgActionInterface``) and the same
proprioceptive observation (``hexapod_core::observation`` of the servo telemetry, then the
task command), so ``model.predict`` of a policy trained in simulation (without
``privileged_obs`` or ``use_imu``) runs on the robot from Python. Everything below the action
runs in the Rust robot runtime (``hexapod_env._core.RobotRuntime``, the code of
``hexapod walk``): fixed-rate SYNC_WRITEs, round-robin telemetry, limits, start and stop
sequences, fault handling.

- ``reset()``: the first call runs the start sequence (read positions and every servo's
  voltage, temperature and alarm bits, torque on, move slowly to the stance; a servo fault
  found there raises ``ServoFaultError``, a ``RuntimeError`` naming the servo and the
  reason, with the ``ServoFault`` as ``.fault``, before any torque is on); later calls
  settle in the stance. The task command comes from ``set_task_command`` (default
  ``task_command``), not from a random draw.
- ``step(action)``: the command runs for ``policy_dt`` (``policy_dt / control_dt`` cycles of
  the config's loop rate). The robot measures no reward: ``reward`` is 0.0 and ``info`` says
  so. A servo fault ends the episode (``terminated``; ``info["fault"]`` is the
  ``ServoFault``: ``kind`` (``temperature``, ``voltage``, ``status``, ``no_reply``),
  ``servo_id``, ``joint``, ``reading``, ``limit``, ``alarms``, ``message``; the robot has
  settled).
- ``close()``: settles and applies the config's stop mode (hold or torque off).
- ``spec=``: the pipeline spec a policy was trained with (its run folder's ``spec.toml``,
  or TOML text): refused with ``ValueError`` naming the field where the robot config's
  ``[controller]`` or ``[action]`` differ; its action table and policy period are used.
"""

from __future__ import annotations

import os
import tomllib
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from hexapod_env._core import (
    BatchEngine,
    RobotRuntime,
    pipeline_spec,
    robot_spec_difference,
)
from hexapod_env.envs.action import CpgActionInterface
from hexapod_env.envs.batch import OBS_BOUND, OBSERVATION_STRUCTURE
from hexapod_env.envs.options import EnvOptions, read_spec

Array = npt.NDArray[np.float64]


class RealHexapodEnv(CpgActionInterface, gym.Env):  # type: ignore[type-arg]
    """The spec is the module docstring."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        config: str | os.PathLike[str] | None = None,
        port: str | None = None,
        *,
        log: str | os.PathLike[str] | None = None,
        action_mode: str | None = None,
        policy_dt: float | None = None,
        step_size_range: tuple[float, float] | None = None,
        step_height_range: tuple[float, float] | None = None,
        frequency_range: tuple[float, float] | None = None,
        gait_hysteresis: float | None = None,
        task_command: tuple[float, float, float] = (0.05, 0.0, 0.0),
        max_episode_s: float = EnvOptions.max_episode_s,
        spec: str | os.PathLike[str] | None = None,
    ) -> None:
        if spec is not None:
            # The pipeline spec a policy was trained with (its run's spec.toml, or TOML
            # text): refused if the robot config's controller or action table differ; its
            # action table and policy period replace the keywords above.
            text = pipeline_spec(read_spec(os.fspath(spec)) or "")
            cfg = None if config is None else os.fspath(config)
            diff = robot_spec_difference(cfg, text)
            if diff is not None:
                raise ValueError(f"spec: the robot config differs: {diff} (spec against config)")
            table = tomllib.loads(text)
            act, t = table["action"], table["timings"]
            action_mode = act["mode"]
            step_size_range = tuple(act["step_size_range_m"])  # type: ignore[assignment]
            step_height_range = tuple(act["step_height_range_m"])  # type: ignore[assignment]
            frequency_range = tuple(act["frequency_range_hz"])  # type: ignore[assignment]
            gait_hysteresis = act["gait_hysteresis"]
            policy_dt = t["control_dt_s"] * t["ticks_per_step"]
        # Keywords left out take the core's defaults (BatchEngine.defaults()), as in simulation.
        d = BatchEngine.defaults()
        action_mode = d["action_mode"] if action_mode is None else action_mode
        policy_dt = d["policy_dt"] if policy_dt is None else policy_dt
        self._init_actions(
            action_mode,
            d["step_size_range"] if step_size_range is None else step_size_range,
            d["step_height_range"] if step_height_range is None else step_height_range,
            d["frequency_range"] if frequency_range is None else frequency_range,
            d["gait_hysteresis"] if gait_hysteresis is None else gait_hysteresis,
        )
        self.runtime = RobotRuntime(
            None if config is None else os.fspath(config),
            port,
            None if log is None else os.fspath(log),
        )
        self.control_dt = self.runtime.period
        ticks = policy_dt / self.control_dt
        if abs(ticks - round(ticks)) > 1e-9 or round(ticks) < 1:
            raise ValueError(
                f"policy_dt = {policy_dt} must be a multiple of the config's period "
                f"{self.control_dt} s (loop_hz)"
            )
        self.ticks = round(ticks)
        self.policy_dt = policy_dt
        self.max_episode_s = max_episode_s
        self._task = np.asarray(task_command, dtype=np.float64)
        #: The observation's slices, name → (start, stop): the core's layout without the IMU
        #: block, the task command last (the robot has no IMU and no privileged block).
        self.observation_structure: dict[str, tuple[int, int]] = dict(OBSERVATION_STRUCTURE)
        self.command_index, obs_len = OBSERVATION_STRUCTURE["task_command"]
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

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Array, dict[str, Any]]:
        super().reset(seed=seed)
        if not self._started:
            self.runtime.start()
            self._started = True
        else:
            self.runtime.settle()
        self._reset_actions()
        self._time = 0.0
        return self._observation(), {"command": self._task.copy()}

    def step(self, action: npt.ArrayLike) -> tuple[Array, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() first: it runs the start sequence")
        cmd = self.decode_action(action)
        fault = self.runtime.step(self.ticks, **cmd)
        self._time += self.policy_dt
        info: dict[str, Any] = {
            "gait": self._gait,
            "command": self._task.copy(),
            "fault": fault,
            "reward": "not measured on the robot",
        }
        truncated = self._time >= self.max_episode_s - 1e-9
        return self._observation(), 0.0, fault is not None, truncated and fault is None, info

    def _observation(self) -> Array:
        return np.asarray(self.runtime.observation(self._task.tolist()), dtype=np.float64)

    def close(self) -> None:
        self.runtime.close()
