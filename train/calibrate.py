"""Calibrate the fixed CPG baselines open-loop on validation seeds.

``python -m train.calibrate --out python/hexapod_env/data/baseline_calibration.json``

Per gait (``docs/baselines.md`` describes the fit and its figures):

1. **Measurements.** Every frequency of ``FREQUENCIES_HZ`` and step size of
   ``STEP_SIZES_M`` is held walking forward, left, backward and right and turning on the
   spot both ways (``train.envelope.hold``, flat ground).
2. **Frequency schedule.** For each target speed of ``SPEEDS_MPS`` and each frequency, the
   step size that reaches it forward is interpolated, and so is the reward a step earns when
   the command is met on average (velocity and yaw terms from the per-step spread about the
   mean, energy, stability; the env's weights). The schedule is the frequency per target
   speed that maximises the summed reward with frequencies non-decreasing in speed and at
   least ν_min (a dynamic programme); unreachable speeds end the schedule. Along it (foot
   speed S = a ν / β), the measurements interpolated in the step size give the tables: the
   speed reached along each direction, its direction error, and the yaw rate on the spot.
3. **Tuning by tracking.** The steady state ignores how fast a gait answers a new command
   (the CPG needs periods, and the task's command changes every few seconds), and the
   tables measure translation and turning apart. So on the tuning episodes, whose random
   commands ask for a speed, a direction and a yaw rate together, ν_min of
   ``MIN_FREQUENCIES_HZ`` is chosen by the tracking cost (``tracking_cost``: the velocity and
   yaw-rate RMSE, each as a fraction of the largest command of the env's command ranges);
   then the gain on the command's turning foot speed (``YAW_GAINS``) the same way.
4. **Speed rule.** On the same episodes, the per-step tracking score of every calibrated
   gait (the negative squared errors in the same units) is binned by commanded speed; the
   thresholds are the bin edges of the monotone assignment wave → tetrapod → rice → tripod
   (any gait may be skipped) with the best score.
5. **Check.** On other calibration episodes, every gait before (the paper's open-loop
   rule) and after calibration: return, velocity and yaw-rate RMSE; and the steady speed
   error of held commands (``HELD_SPEEDS_MPS`` along the four directions, no turning, after
   ``train.episodes.GRID_SETTLE_S``): the error of the mean velocity (the calibration's
   target) and the RMS of the per-step error (which adds the oscillation within a stride).
6. **Oracle.** On the oracle block, every calibrated gait in every scenario of
   ``train.evaluate``; the best mean return names the oracle's gait per scenario.
7. **Closed-loop gains.** ``train.closed_loop.tune`` on the tuning episodes, with the tables
   just fitted: the PI gains of the closed-loop baselines (the file's ``closed_loop``
   block; without it they would walk open-loop).

Every episode is reset with a seed of the validation range (``train/seeds.py``), never a
test seed.

With ``--measurements FILE`` (``results/calibration/measurements.json`` for the committed
calibration), ``manifest.json`` (``hexapod_env.manifest``, the producer ``calibration`` of
``results/producers.toml``) is written beside it; without, none. ``--smoke`` is a tiny
calibration through every stage, for the test command (``SMOKE``: one frequency, two step
sizes and short holds, one lowest frequency, two yaw gains, one held speed, the first two
scenarios, 1 episode per tuning, check and oracle, each of ``SMOKE_EPISODE_S``); give it
``--out`` and ``--measurements`` in a temporary folder (it refuses the package's file).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import multiprocessing as mp
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.baselines import CALIBRATION_FILE
from hexapod_env.core import BatchEngine, gait_names, gait_table
from hexapod_env.envs.options import EnvOptions
from hexapod_env.manifest import Manifest
from train import seeds
from train.envelope import STEP_HEIGHT_M, hold
from train.protocol import ORACLE_EPISODES

FREQUENCIES_HZ = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)
#: Candidate lowest frequencies of the schedule [Hz] (stage 3).
MIN_FREQUENCIES_HZ = (0.5, 0.75, 1.0, 1.25)
STEP_SIZES_M = (0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08)
#: Target forward speeds of the schedule [m/s].
SPEEDS_MPS = tuple(round(0.01 * k, 2) for k in range(1, 41))
#: Candidate yaw gains (stage 3).
YAW_GAINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
#: Held commands of the check (stage 5): speeds [m/s] along the four table directions.
HELD_SPEEDS_MPS = (0.03, 0.06, 0.09, 0.12)
#: Directions of the tables: name → (direction of travel [rad], turn).
TABLE_MOTIONS = {
    "forward": (0.0, 0.0),
    "left": (math.pi / 2, 0.0),
    "backward": (math.pi, 0.0),
    "right": (-math.pi / 2, 0.0),
    "turn_left": (0.0, 1.0),
    "turn_right": (0.0, -1.0),
}
#: The env's default reward weights and kernel widths (the core's, ``BatchEngine.defaults()``).
_D = BatchEngine.defaults()
_TERMS = ("velocity", "yaw", "energy", "stability", "fall")
REWARD_WEIGHTS = {k: float(_D[f"w_{k}"]) for k in _TERMS}
KERNEL_WIDTHS = {"velocity": float(_D["velocity_width"]), "yaw": float(_D["yaw_width"])}
#: The largest command of the env's default command ranges: v [m/s], yaw rate [rad/s]
#: (``EnvOptions``), the units of the tracking cost.
COMMAND_SCALE = (
    max(abs(x) for x in EnvOptions().command_speed_range),
    max(abs(x) for x in EnvOptions().command_yaw_range),
)
#: A fall in a tuning episode adds this to the tracking cost.
FALL_COST = 1.0
#: A direction error larger than this [rad] is not corrected (a gait that does not walk that
#: way at that speed; correcting it would steer by noise).
MAX_HEADING_ERROR_RAD = 0.5


@dataclasses.dataclass(frozen=True)
class Sizes:
    """What ``calibrate`` sweeps and how long its episodes are: the module's constants
    (``FULL``), or the smoke's (``SMOKE``)."""

    frequencies_hz: tuple[float, ...] = FREQUENCIES_HZ
    step_sizes_m: tuple[float, ...] = STEP_SIZES_M
    #: Settle and measure times of a hold [s] (None: ``train.envelope.hold``'s).
    hold_settle_s: float | None = None
    hold_measure_s: float | None = None
    min_frequencies_hz: tuple[float, ...] = MIN_FREQUENCIES_HZ
    yaw_gains: tuple[float, ...] = YAW_GAINS
    held_speeds_mps: tuple[float, ...] = HELD_SPEEDS_MPS
    #: Length of a held-command episode [s] (None: ``train.episodes.GRID_EPISODE_S``).
    held_episode_s: float | None = None
    #: How many of ``train.protocol.SCENARIOS`` the oracle runs (None: all).
    scenarios: int | None = None
    #: Env kwargs of every tuning, check and oracle episode (their length).
    env_kwargs: tuple[tuple[str, Any], ...] = ()


FULL = Sizes()
#: Length of a smoke calibration's tuning, check and oracle episodes [s].
SMOKE_EPISODE_S = 2.0
SMOKE = Sizes(
    frequencies_hz=(1.0,),
    step_sizes_m=(0.04, 0.08),
    hold_settle_s=1.0,
    hold_measure_s=1.0,
    min_frequencies_hz=(1.0,),
    yaw_gains=(0.0, 1.0),
    held_speeds_mps=(0.06,),
    held_episode_s=3.0,
    scenarios=2,
    env_kwargs=(("max_episode_s", SMOKE_EPISODE_S),),
)


def _hold(
    args: tuple[str, float, float, float, float, float | None, float | None],
) -> dict[str, Any]:
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    gait, step, freq, direction, turn, settle_s, measure_s = args
    env = HexapodCPGEnv()
    m = hold(env, gait, step, freq, direction, turn, settle_s=settle_s, measure_s=measure_s)
    env.close()
    return {k: getattr(m, k) for k in m.__dataclass_fields__}


def step_reward(m: dict[str, Any], weights: dict[str, float], policy_dt_s: float) -> float:
    """The reward a policy step earns holding ``m`` when the command equals its mean."""
    return (
        weights["velocity"] * math.exp(-(m["v_spread_mps"] ** 2) / KERNEL_WIDTHS["velocity"])
        + weights["yaw"] * math.exp(-(m["yaw_spread_radps"] ** 2) / KERNEL_WIDTHS["yaw"])
        - weights["energy"] * m["power_w"] * policy_dt_s
        + m["stability"]
    )


def schedule(
    rows: list[dict[str, Any]], weights: dict[str, float], policy_dt_s: float
) -> list[tuple[float, float, float]]:
    """(target speed, frequency, step size) of one gait's forward sweep (module doc, 1)."""
    freqs = sorted({r["frequency_hz"] for r in rows})
    # Per frequency: step size and reward against the speed reached, from the sweep.
    options: list[list[tuple[float, float] | None]] = []
    for f in freqs:
        pts = sorted(
            (r["step_size_m"], r["vx_mps"], step_reward(r, weights, policy_dt_s))
            for r in rows
            if r["frequency_hz"] == f and not r["fell"]
        )
        col: list[tuple[float, float] | None] = []
        for v in SPEEDS_MPS if pts else ():
            found = None
            for (a0, v0, r0), (a1, v1, r1) in itertools.pairwise([(0.0, 0.0, pts[0][2]), *pts]):
                if v0 <= v <= v1 and v1 > v0:
                    t = (v - v0) / (v1 - v0)
                    found = (a0 + t * (a1 - a0), r0 + t * (r1 - r0))
                    break
            col.append(found)
        options.append(col or [None] * len(SPEEDS_MPS))
    # Dynamic programme over speeds: best summed reward ending at frequency j, with
    # frequencies non-decreasing in speed.
    n_v, n_f = len(SPEEDS_MPS), len(freqs)
    best = np.full((n_v, n_f), -np.inf)
    back = np.zeros((n_v, n_f), dtype=int)
    for i in range(n_v):
        for j in range(n_f):
            o = options[j][i]
            if o is None:
                continue
            if i == 0:
                best[i, j] = o[1]
                continue
            k = int(np.argmax(best[i - 1, : j + 1]))
            if np.isfinite(best[i - 1, k]):
                best[i, j] = best[i - 1, k] + o[1]
                back[i, j] = k
    reach = [i for i in range(n_v) if np.isfinite(best[i]).any()]
    if not reach:
        return []
    last = max(i for i in range(n_v) if all(np.isfinite(best[k]).any() for k in range(i + 1)))
    j = int(np.argmax(best[last]))
    out = []
    for i in range(last, -1, -1):
        o = options[j][i]
        assert o is not None
        out.append((SPEEDS_MPS[i], freqs[j], o[0]))
        j = int(back[i, j])
    return out[::-1]


def _at(rows: list[dict[str, Any]], motion: str, freq: float, step: float) -> dict[str, float]:
    """The measurements of ``motion`` at ``freq``, interpolated in the step size (from a
    standstill at a = 0); a fall counts as no motion."""
    pts = sorted(
        (r["step_size_m"], r) for r in rows if r["motion"] == motion and r["frequency_hz"] == freq
    )
    a = [0.0] + [p[0] for p in pts]
    out = {}
    for key in ("vx_mps", "vy_mps", "yaw_rate_radps"):
        out[key] = float(np.interp(step, a, [0.0] + [0.0 if r["fell"] else r[key] for _, r in pts]))
    return out


def tables(
    gait: str, sched: list[tuple[float, float, float]], rows: list[dict[str, Any]]
) -> dict[str, Any]:
    """The calibration tables of one gait along its schedule, from its measurements. Where
    the frequency steps up, the slip can change so that a faster target needs a smaller foot
    speed; such points are dropped, so the foot speed increases along the table."""
    duty = gait_table(gait)[2]
    kept: list[tuple[float, float, float]] = []
    for v, f, a in sched:
        if not kept or a * f / duty > kept[-1][2] * kept[-1][1] / duty + 1e-9:
            kept.append((v, f, a))
    sched = kept
    foot = [0.0] + [a * f / duty for _, f, a in sched]
    freq = [sched[0][1]] + [f for _, f, _ in sched]
    speed: dict[str, list[float]] = {}
    error: dict[str, list[float]] = {}
    yaw: dict[str, list[float]] = {}
    for name, (direction, turn) in TABLE_MOTIONS.items():
        ms = [_at(rows, name, f, a) for _, f, a in sched]
        if turn:
            yaw[name.removeprefix("turn_")] = [0.0] + [
                max(0.0, math.copysign(1.0, turn) * m["yaw_rate_radps"]) for m in ms
            ]
            continue
        along, err = [0.0], [0.0]
        for m in ms:
            vx, vy = m["vx_mps"], m["vy_mps"]
            along.append(vx * math.cos(direction) + vy * math.sin(direction))
            e = (math.atan2(vy, vx) - direction + math.pi) % (2 * math.pi) - math.pi
            err.append(e if abs(e) <= MAX_HEADING_ERROR_RAD else 0.0)
        err[0] = err[1] if len(err) > 1 else 0.0
        speed[name] = along
        error[name] = err
    return {
        "foot_speed_mps": foot,
        "frequency_hz": freq,
        "step_size_m": [0.0] + [a for _, _, a in sched],
        "speed_mps": speed,
        "direction_error_rad": error,
        "yaw_rate_radps": yaw,
        "yaw_gain": 1.0,
    }


def episode_job(job: dict[str, Any]) -> dict[str, Any]:
    """Episodes of one baseline: per episode the return, falls and squared errors, and per
    step the commanded speed and tracking score (for the speed rule's thresholds)."""
    from hexapod_env.baselines import make_baseline
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv(**job["env_kwargs"])
    ctl = make_baseline(job["name"], env, job["calibration"])
    returns, falls, v_sq, y_sq, speeds, rewards = [], 0, [], [], [], []
    for s in job["seeds"]:
        obs, _ = env.reset(seed=s)
        if hasattr(ctl, "reset"):
            ctl.reset()
        ret, done = 0.0, False
        while not done:
            action, _ = ctl.predict(obs)
            obs, r, term, trunc, info = env.step(action)
            cmd, vel = info["command"], info["velocity"]
            ret += float(r)
            v_sq.append(float(np.sum((vel[:2] - cmd[:2]) ** 2)))
            y_sq.append(float((vel[2] - cmd[2]) ** 2))
            speeds.append(float(np.hypot(cmd[0], cmd[1])))
            rewards.append(-(v_sq[-1] / COMMAND_SCALE[0] ** 2 + y_sq[-1] / COMMAND_SCALE[1] ** 2))
            falls += int(term)
            done = term or trunc
        returns.append(ret)
    env.close()
    return {
        "name": job["name"],
        "tuning": job.get("tuning"),
        "scenario": job.get("scenario"),
        "returns": returns,
        "return_mean": float(np.mean(returns)),
        "falls": falls,
        "velocity_rmse": float(np.sqrt(np.mean(v_sq))),
        "yaw_rmse": float(np.sqrt(np.mean(y_sq))),
        "speeds": speeds,
        "rewards": rewards,
    }


def tracking_cost(run: dict[str, Any]) -> float:
    """An episode job's tracking cost: velocity and yaw-rate RMSE as fractions of the largest
    command (``COMMAND_SCALE``), plus ``FALL_COST`` per fall."""
    v, w = COMMAND_SCALE
    return run["velocity_rmse"] / v + run["yaw_rmse"] / w + FALL_COST * run["falls"]


def held_job(job: dict[str, Any]) -> dict[str, Any]:
    """Held commands of one baseline (module doc, 5): per speed (``job["speeds"]``, default
    ``HELD_SPEEDS_MPS``), the RMS over the four directions of the mean velocity's error, and
    the per-step velocity RMSE; episodes of ``job["episode_s"]`` (default
    ``train.episodes.GRID_EPISODE_S``)."""
    from hexapod_env.baselines import make_baseline
    from hexapod_env.envs.cpg_env import HexapodCPGEnv
    from train.episodes import GRID_EPISODE_S, GRID_SETTLE_S, episode

    env = HexapodCPGEnv(max_episode_s=job.get("episode_s") or GRID_EPISODE_S)
    ctl = make_baseline(job["name"], env, job["calibration"])
    bias, rmse = {}, {}
    for v in job.get("speeds", HELD_SPEEDS_MPS):
        err, mean_err = [], []
        for direction, _ in list(TABLE_MOTIONS.values())[:4]:
            ep = episode(
                env, ctl, job["seed"], (v * math.cos(direction), v * math.sin(direction), 0.0)
            )
            keep = ep["time"] > GRID_SETTLE_S
            e = ep["velocity"][keep, :2] - ep["command"][keep, :2]
            err.append(np.mean(np.sum(e**2, axis=1)))
            mean_err.append(np.sum(e.mean(axis=0) ** 2))
        rmse[str(v)] = round(float(np.sqrt(np.mean(err))), 4)
        bias[str(v)] = round(float(np.sqrt(np.mean(mean_err))), 4)
    env.close()
    return {"name": job["name"], "held_mean_error_mps": bias, "held_rmse_mps": rmse}


#: Width of the commanded-speed bins of the speed rule's tuning [m/s].
RULE_BIN_MPS = 0.01


def speed_rule(results: dict[str, dict[str, Any]], order: list[str]) -> dict[str, Any]:
    """The monotone assignment of gaits to speed bins with the best summed per-step score
    (``rewards``: the tracking score, module doc, 4)."""
    top = max(max(r["speeds"]) for r in results.values())
    n_bins = int(math.ceil(top / RULE_BIN_MPS)) + 1
    total = np.zeros((len(order), n_bins))
    for k, g in enumerate(order):
        b = np.minimum((np.array(results[g]["speeds"]) / RULE_BIN_MPS).astype(int), n_bins - 1)
        np.add.at(total[k], b, np.array(results[g]["rewards"]))
    # best[k, i]: the most reward for bins 0..i with bin i walking order[k], non-decreasing.
    best = np.zeros_like(total)
    choice = np.zeros((len(order), n_bins), dtype=int)
    for i in range(n_bins):
        for k in range(len(order)):
            prev = 0.0
            if i:
                j = int(np.argmax(best[: k + 1, i - 1]))
                prev, choice[k, i] = best[j, i - 1], j
            best[k, i] = prev + total[k, i]
    k = int(np.argmax(best[:, -1]))
    walk = [k]
    for i in range(n_bins - 1, 0, -1):
        k = int(choice[k, i])
        walk.append(k)
    walk = walk[::-1]
    used = sorted(set(walk))
    gaits = [order[k] for k in used]
    thresholds = [
        round(RULE_BIN_MPS * walk.index(k), 4) for k in used[1:]
    ]  # first bin walking each later gait
    return {"gaits": gaits, "thresholds_mps": thresholds, "bin_mps": RULE_BIN_MPS}


def _round(x: Any) -> Any:
    """Measurements as stored: floats to 1e-6 (µm/s, µrad/s, µW)."""
    return round(x, 6) if isinstance(x, float) else x


def _pool(workers: int) -> Any:
    return mp.get_context("forkserver").Pool(workers)


def calibrate(
    workers: int,
    tune_episodes: int,
    check_episodes: int,
    oracle_episodes: int,
    measurements: Path | None = None,
    sizes: Sizes = FULL,
) -> dict[str, Any]:
    """Every stage of the module doc; ``measurements``: stage 1's rows are read from this
    JSON file when it exists (a previous run's), else measured and written there; ``sizes``:
    what is swept (``FULL``: the module's constants; ``SMOKE``)."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv
    from train.protocol import SCENARIOS

    scenarios = dict(list(SCENARIOS.items())[: sizes.scenarios])
    episode_kwargs = dict(sizes.env_kwargs)
    ref = HexapodCPGEnv()
    weights, policy_dt_s = getattr(ref, "weights", REWARD_WEIGHTS), ref.policy_dt_s
    ref.close()
    gaits = gait_names()
    t0 = time.monotonic()
    with _pool(workers) as pool:
        # 1. Measurements.
        if measurements is not None and measurements.is_file():
            rows = json.loads(measurements.read_text())["measurements"]
        else:
            grid = list(
                itertools.product(gaits, TABLE_MOTIONS, sizes.frequencies_hz, sizes.step_sizes_m)
            )
            timing = (sizes.hold_settle_s, sizes.hold_measure_s)
            jobs1 = [(g, a, f, *TABLE_MOTIONS[m], *timing) for g, m, f, a in grid]
            rows = pool.map(_hold, jobs1, chunksize=8)
            for r, (g, m, _, _) in zip(rows, grid, strict=True):
                r["gait"], r["motion"] = g, m
            # Rounded before use, so a rerun from the written file gives the same tables.
            rows = [{k: _round(v) for k, v in r.items()} for r in rows]
            if measurements is not None:
                measurements.parent.mkdir(parents=True, exist_ok=True)
                measurements.write_text(json.dumps({"measurements": rows}) + "\n")
        print(f"measurements ({time.monotonic() - t0:.0f} s)", flush=True)
        # 2. Schedules and tables for every lowest frequency.
        mine = {g: [r for r in rows if r["gait"] == g] for g in gaits}
        candidates: dict[str, dict[float, dict[str, Any]]] = {g: {} for g in gaits}
        for g in gaits:
            fwd = [r for r in mine[g] if r["motion"] == "forward"]
            for nu_min in sizes.min_frequencies_hz:
                sched = schedule(
                    [r for r in fwd if r["frequency_hz"] >= nu_min], weights, policy_dt_s
                )
                if sched:
                    candidates[g][nu_min] = tables(g, sched, mine[g])
        # 3. Tuning: the lowest frequency, then the yaw gain, by the tracking cost.
        tune_seeds = seeds.take(seeds.CALIBRATION, tune_episodes)

        def tune(options: dict[str, dict[Any, dict[str, Any]]]) -> dict[str, Any]:
            jobs = [
                {
                    "name": g,
                    "tuning": [g, key],
                    "calibration": {"step_height_m": STEP_HEIGHT_M, "gaits": {g: t}},
                    "env_kwargs": dict(episode_kwargs),
                    "seeds": tune_seeds,
                }
                for g, per in options.items()
                for key, t in per.items()
            ]
            return {tuple(r["tuning"]): r for r in pool.map(episode_job, jobs, chunksize=1)}

        by_nu = tune(candidates)
        chosen: dict[str, dict[str, Any]] = {}
        tuning: dict[str, Any] = {}
        for g in gaits:
            nu = min(candidates[g], key=lambda k: tracking_cost(by_nu[(g, k)]))
            chosen[g] = dict(candidates[g][nu], min_frequency_hz=nu)
            tuning[g] = {
                "min_frequency_hz": {
                    str(k): round(tracking_cost(by_nu[(g, k)]), 4) for k in candidates[g]
                }
            }
        gains = sizes.yaw_gains
        by_gain = tune({g: {k: dict(chosen[g], yaw_gain=k) for k in gains} for g in gaits})
        best_runs = {}
        for g in gaits:
            k = min(gains, key=lambda k: tracking_cost(by_gain[(g, k)]))
            chosen[g]["yaw_gain"] = k
            best_runs[g] = by_gain[(g, k)]
            tuning[g]["yaw_gain"] = {
                str(k): round(tracking_cost(by_gain[(g, k)]), 4) for k in gains
            }
        cal: dict[str, Any] = {"version": 1, "step_height_m": STEP_HEIGHT_M, "gaits": chosen}
        print(f"tuning ({time.monotonic() - t0:.0f} s)", flush=True)
        # 4. Speed rule from the tuned gaits on the same episodes.
        cal["speed_rule"] = speed_rule(best_runs, gaits)
        # 5. Check on other calibration episodes: before and after.
        check_seeds = seeds.take(seeds.CALIBRATION, tune_episodes + check_episodes)[tune_episodes:]
        names = [*gaits, "speed_rule"]
        jobs5 = [
            {
                "name": n,
                "calibration": cal,
                "env_kwargs": dict(episode_kwargs),
                "seeds": check_seeds,
            }
            for n in [*names, *(f"{n}_uncalibrated" for n in names)]
        ]
        checked = pool.map(episode_job, jobs5, chunksize=1)
        held_seed = check_seeds[0]
        jobs_held = [
            {
                "name": j["name"],
                "calibration": cal,
                "seed": held_seed,
                "speeds": sizes.held_speeds_mps,
                "episode_s": sizes.held_episode_s,
            }
            for j in jobs5
        ]
        held = {h["name"]: h for h in pool.map(held_job, jobs_held, chunksize=1)}
        check = {
            c["name"]: {
                "return_mean": round(c["return_mean"], 2),
                "velocity_rmse_mps": round(c["velocity_rmse"], 4),
                "yaw_rmse_radps": round(c["yaw_rmse"], 4),
                "falls": c["falls"],
                "held_mean_error_mps": held[c["name"]]["held_mean_error_mps"],
                "held_rmse_mps": held[c["name"]]["held_rmse_mps"],
            }
            for c in checked
        }
        print(f"check ({time.monotonic() - t0:.0f} s)", flush=True)
        # 6. Oracle per scenario.
        oracle_seeds = seeds.take(seeds.ORACLE, oracle_episodes)
        jobs6 = [
            {
                "name": g,
                "scenario": s,
                "calibration": cal,
                "env_kwargs": {**episode_kwargs, **kw},
                "seeds": oracle_seeds,
            }
            for s, kw in scenarios.items()
            for g in gaits
        ]
        orc = pool.map(episode_job, jobs6, chunksize=1)
    oracle = {}
    for s, kw in scenarios.items():
        mine = {o["name"]: round(o["return_mean"], 2) for o in orc if o["scenario"] == s}
        oracle[s] = {"env_kwargs": kw, "gait": max(mine, key=lambda g: mine[g]), "returns": mine}
    cal["oracle"] = oracle
    cal["fit"] = {
        "seeds": {
            "tables": [seeds.CALIBRATION.start],
            "tuning": [tune_seeds[0], tune_seeds[-1]],
            "check": [check_seeds[0], check_seeds[-1]],
            "oracle": [oracle_seeds[0], oracle_seeds[-1]],
        },
        "tuning_costs": tuning,
        "check": check,
    }
    # The time goes to the log, not into the package's data: a rerun writes the same file.
    print(f"calibrated ({time.monotonic() - t0:.0f} s)", flush=True)
    return cal


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m train.calibrate",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, required=True, help="calibration JSON to write")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--tune-episodes", type=int, default=8, help="stages 3 and 4 (default 8)")
    p.add_argument("--check-episodes", type=int, default=10, help="stage 5 (default 10)")
    p.add_argument(
        "--oracle-episodes",
        type=int,
        default=ORACLE_EPISODES,
        help=f"stage 6 (default {ORACLE_EPISODES})",
    )
    p.add_argument(
        "--measurements",
        type=Path,
        help="JSON of stage 1's measurements: read when it exists, else written; the run's "
        "manifest.json is written beside it",
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help="a tiny calibration through every stage (module doc); sets the episodes of "
        "stages 3 to 6 to 1",
    )
    a = p.parse_args(argv)
    if a.smoke:
        if a.out.resolve() == CALIBRATION_FILE:
            p.error(f"--smoke would replace the package's calibration {CALIBRATION_FILE}")
        a.tune_episodes = a.check_episodes = a.oracle_episodes = 1
    used = seeds.take(seeds.CALIBRATION, a.tune_episodes + a.check_episodes)
    manifest = Manifest.start(
        used + seeds.take(seeds.ORACLE, a.oracle_episodes), producer="calibration"
    )
    sizes = SMOKE if a.smoke else FULL
    cal = calibrate(
        a.workers, a.tune_episodes, a.check_episodes, a.oracle_episodes, a.measurements, sizes
    )
    cal["command"] = "python -m train.calibrate " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    # 7. Closed-loop gains, fitted to these tables (module doc).
    from train import closed_loop

    t0 = time.monotonic()
    block = closed_loop.tune(cal, a.tune_episodes, a.workers, dict(sizes.env_kwargs))
    cal["closed_loop"] = {**block, "command": cal["command"]}
    print(f"closed loop ({time.monotonic() - t0:.0f} s)", flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(cal, indent=1) + "\n")
    if a.measurements is not None:
        manifest.finish(a.measurements.parent)
    print(
        json.dumps(
            {"speed_rule": cal["speed_rule"], "oracle": cal["oracle"], **cal["fit"]}, indent=1
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
