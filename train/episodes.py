"""Episodes of one controller: the records ``train.evaluate`` builds its report from.

A controller is named by a label and a source: a trained policy (``policy``: a run folder and
which model; or an exported policy file run through the Rust core), the behaviour-cloned
policy before RL (``warm_start``), or a fixed baseline by name (``hexapod_env.baselines``).
Scenarios are dicts of env keyword arguments laid over the run's own, so a new env option is a
new scenario without code here.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.envs.tasks import TASK_COMMAND_LEN
from train import seeds
from train.runs import DEFAULT_MODEL

ENV_ID = "HexapodCPG-v0"
#: The leg-failure protocol: a 14 s episode, one command held throughout (so "the commanded
#: speed" is one number), a speed that is worth holding, no turning. Recovered: not fallen
#: and, over the last ``RECOVERY_WINDOW_S``, a mean speed along the command of at least
#: ``RECOVERY_SHARE`` of it.
RECOVERY_PROTOCOL: dict[str, Any] = {
    "max_episode_s": 14.0,
    "command_resample_s": 14.0,
    "command_speed_range": (0.05, 0.12),
    "command_yaw_range": (0.0, 0.0),
}
RECOVERY_WINDOW_S = 8.0
RECOVERY_SHARE = 0.5
#: Seconds of each command-grid episode, and the first seconds left out of its errors.
GRID_EPISODE_S = 6.0
GRID_SETTLE_S = 2.0


def controller(source: dict[str, Any], env: Any) -> Any:
    """The controller of a source (module doc)."""
    kind = source["kind"]
    if kind == "baseline":
        from hexapod_env.baselines import make_baseline

        return make_baseline(source["name"], env, options=source.get("options"))
    if source.get("policy_file"):
        from train.export import RustPolicy

        return RustPolicy(source["policy_file"])
    import torch

    from train.runs import TrainedPolicy, load_run

    torch.set_num_threads(1)
    which = "warm_start" if kind == "warm_start" else source.get("which", DEFAULT_MODEL)
    return TrainedPolicy(load_run(source["run"], which, ENV_ID))


def make_env(kwargs: dict[str, Any]) -> Any:
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    return HexapodCPGEnv(**kwargs)


def pin_command(env: Any, command: tuple[float, float, float], obs: Any) -> Any:
    """Holds the task command for the rest of the episode; the observation with it."""
    if hasattr(env, "pin_command"):
        return env.pin_command(command)
    # An env without pin_command: the same by its attributes.
    env._command = np.asarray(command, dtype=np.float64)
    env._next_resample = math.inf
    obs = np.array(obs)
    obs[env.command_index : env.command_index + TASK_COMMAND_LEN] = command
    return obs


def episode(
    env: Any, ctl: Any, seed: int, command: tuple[float, float, float] | None = None
) -> dict[str, Any]:
    """One episode; per step: commanded and reached velocity, energy, gait, time."""
    obs, _ = env.reset(seed=seed)
    if command is not None:
        obs = pin_command(env, command, obs)
    if hasattr(ctl, "reset"):
        ctl.reset()  # a controller with state (the closed-loop baselines) starts afresh
    ret, fell, done, t = 0.0, False, False, 0.0
    cmds, vels, energy, gaits, times = [], [], [], [], []
    info: dict[str, Any] = {"distance": 0.0}
    while not done:
        action, _ = ctl.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(action)
        t += env.policy_dt_s
        ret += float(r)
        cmds.append(np.asarray(info["command"], dtype=np.float64))
        vels.append(np.asarray(info["velocity"], dtype=np.float64))
        energy.append(float(info["energy"]))
        gaits.append(str(info["gait"]))
        times.append(t)
        fell = fell or bool(term)
        done = term or trunc
    return {
        "seed": seed,
        "return": ret,
        "fell": fell,
        "distance": float(info["distance"]),
        "command": np.array(cmds),
        "velocity": np.array(vels),
        "energy": np.array(energy),
        "gaits": np.array(gaits),
        "time": np.array(times),
    }


def scenario_record(ep: dict[str, Any]) -> dict[str, Any]:
    """What the report keeps of a scenario episode (lists, for JSON and pickling)."""
    c, v = ep["command"], ep["velocity"]
    return {
        "return": ep["return"],
        "fell": ep["fell"],
        "energy": float(ep["energy"].sum()),
        "distance": ep["distance"],
        "switches": int(np.sum(ep["gaits"][1:] != ep["gaits"][:-1])),
        "v_sq_err": np.sum((v[:, :2] - c[:, :2]) ** 2, axis=1).tolist(),
        "yaw_sq_err": ((v[:, 2] - c[:, 2]) ** 2).tolist(),
        "speeds": np.hypot(c[:, 0], c[:, 1]).tolist(),
        "reached": np.hypot(v[:, 0], v[:, 1]).tolist(),
        "step_energy": ep["energy"].tolist(),
        "gaits": ep["gaits"].tolist(),
    }


def recovered(ep: dict[str, Any], window_s: float = RECOVERY_WINDOW_S) -> tuple[bool, float]:
    """The protocol's verdict (``RECOVERY_PROTOCOL``): recovered, and the share of the
    commanded speed held along the command over the last ``window_s``."""
    t, c, v = ep["time"], ep["command"], ep["velocity"]
    if ep["fell"] or len(t) == 0:
        return False, 0.0
    last = t > t[-1] - window_s + 1e-9
    speed = np.hypot(c[last, 0], c[last, 1])
    along = np.sum(v[last, :2] * c[last, :2], axis=1) / np.maximum(speed, 1e-12)
    share = float(along.mean() / speed.mean()) if speed.mean() > 0 else 0.0
    return share >= RECOVERY_SHARE, share


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """One controller in one scenario (``kind`` "scenario"), over a command grid ("grid")
    or over leg-failure cases ("recovery")."""
    out: dict[str, Any] = {"label": job["label"], "kind": job["kind"]}
    if job["kind"] == "scenario":
        env = make_env({**job["env_kwargs"], **job["scenario_kwargs"]})
        ctl = controller(job["source"], env)
        out["scenario"] = job["scenario"]
        out["mass"] = float(env.mass)
        out["policy_dt_s"] = float(env.policy_dt_s)
        out["episodes"] = [scenario_record(episode(env, ctl, s)) for s in job["seeds"]]
    elif job["kind"] == "grid":
        env = make_env({**job["env_kwargs"], "max_episode_s": GRID_EPISODE_S})
        ctl = controller(job["source"], env)
        cells = []
        for cmd, s in zip(job["commands"], job["seeds"], strict=True):
            ep = episode(env, ctl, s, tuple(cmd))
            keep = ep["time"] > GRID_SETTLE_S
            c, v = ep["command"][keep], ep["velocity"][keep]
            cells.append(
                {
                    "command": list(cmd),
                    "fell": ep["fell"],
                    "v_sq_err": float(np.mean(np.sum((v[:, :2] - c[:, :2]) ** 2, axis=1)))
                    if len(c)
                    else float("nan"),
                    "yaw_sq_err": float(np.mean((v[:, 2] - c[:, 2]) ** 2))
                    if len(c)
                    else float("nan"),
                    "reached": v.mean(axis=0).tolist() if len(c) else [float("nan")] * 3,
                }
            )
        out["cells"] = cells
    elif job["kind"] == "recovery":
        rows = []
        for case, kwargs in job["cases"]:
            env = make_env({**job["env_kwargs"], **RECOVERY_PROTOCOL, **kwargs})
            ctl = controller(job["source"], env)
            for s in job["seeds"]:
                ok, share = recovered(episode(env, ctl, s))
                rows.append({"case": case, "seed": s, "recovered": ok, "share": share})
            env.close()
        out["rows"] = rows
        return out
    else:
        raise ValueError(f"job kind = {job['kind']!r}")
    env.close()
    return out


def video(job: dict[str, Any]) -> str:
    """A GIF of the first episode of one controller in the video scenario."""
    import imageio.v2 as imageio

    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv(
        render_mode="rgb_array",
        width=320,
        height=240,
        **{**job["env_kwargs"], "max_episode_s": job["seconds"]},
    )
    ctl = controller(job["source"], env)
    obs, _ = env.reset(seed=seeds.TEST.start)
    frames = [env.render()]
    done = False
    while not done:
        action, _ = ctl.predict(obs, deterministic=True)
        obs, _, term, trunc, _ = env.step(action)
        frames.append(env.render())
        done = term or trunc
    env.close()
    path = Path(job["out"]) / f"{job['label'].replace('@', '_')}.gif"
    imageio.mimsave(path, frames, duration=1000 * env.policy_dt_s, loop=0)
    return str(path)


def recording(job: dict[str, Any]) -> str:
    """A Rerun recording of the first test episode of one controller in one scenario."""
    from hexapod_env.view import record_episode

    env = make_env({**job["env_kwargs"], **job["scenario_kwargs"]})
    ctl = controller(job["source"], env)
    path = Path(job["out"]) / f"{job['label'].replace('@', '_')}_{job['scenario']}.rrd"
    record_episode(env, ctl, job["seed"], path, f"{job['label']} in {job['scenario']}")
    env.close()
    return str(path)
