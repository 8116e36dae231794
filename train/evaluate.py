"""Compare trained policies (one or several training seeds) with the calibrated fixed CPG
baselines on test seeds.

``python -m train.evaluate --runs runs/ppo_quick_s0 runs/ppo_quick_s1 runs/ppo_quick_s2``
(or a glob, ``--runs 'runs/ppo_quick_s*'``; or ``--run DIR`` for one; ``--out DIR``,
default ``RUN/report`` or, for several runs, ``report/`` next to the first). Without runs,
``--baselines-only --env-kwargs YAML --out DIR`` reports the baselines alone (e.g. over
another command range).

Controllers: each run's policy (``--policy FILE`` evaluates an exported policy file of a
single run through the Rust core instead) and, where the run folder keeps it, its
warm-started policy before RL; the calibrated fixed gaits (wave, tetrapod, rice, tripod) and
the calibrated speed rule (``python/hexapod_env/baselines.py``); the uncalibrated ones by name
(``--controllers tripod_uncalibrated …``); and the oracle, per scenario the calibrated gait
with the best mean return on the validation block ``seeds.ORACLE`` (from the calibration
file when it holds that scenario, else measured here, before any test episode).

Scenarios are dicts of env keyword arguments laid over the run's env options (without those
that draw its training distribution, ``TRAINING_ONLY``: a run trained on random terrain and
failures is tested on each scenario as defined): ``flat``,
``rough``, ``slope``, ``leg_disabled`` (leg LM limp from the start) and ``leg_failure`` (leg
LM loses torque at 4 s) by default; payload, pushes, command and observation delays, low
friction and a locked joint by name (``SCENARIOS``; ``--scenarios all``); and any other with
``--scenario NAME=YAML`` (e.g. ``--scenario 'heavy={mass_scale_range: [1.3, 1.3]}'``).
Episode ``i`` of every controller and scenario is reset with the ``i``-th test seed
(``train/seeds.py``), so all controllers meet the same commands on the same ground.

The report (``DIR/report.md``, ``DIR/metrics.json``; ``train/report.py`` says how each
interval is taken): per scenario the mean return ± 95 % interval (for the policy over the
per-run means), paired differences against the best calibrated baseline and the oracle,
velocity and yaw-rate RMSE, cost of transport, falls, gait switches; velocity and yaw-rate
RMSE over a grid of held commands (speed × direction × yaw rate, ``tracking.png``); cost of
transport against commanded speed (``cot.png``); the policy's gait use against commanded
speed per scenario (``gait_use.png``, a heatmap); the leg-failure recovery table (every
single leg and pair of legs failing at 4 s, ``train.episodes.RECOVERY_PROTOCOL``; the
failure is given as env kwargs, ``--failure-key`` and ``--failure-extra``, so
``--failure-key disabled_legs --failure-extra {}`` makes the legs limp from the start); one
GIF per controller
(``DIR/videos/``, the first episode of ``--video-scenario``; headless with ``MUJOCO_GL=egl``).
With ``--rerun`` (the viz extra), a Rerun recording of the first test episode of every
controller in every scenario (``DIR/rerun/LABEL_SCENARIO.rrd``, ``hexapod_env.view``): body
trajectory, foot contacts, commanded against measured velocity, gait, reward terms; view
one with ``rerun FILE.rrd``.
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import itertools
import json
import math
import multiprocessing as mp
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hexapod_env.baselines import BASELINES, GAITS
from train import report, seeds
from train.episodes import (
    ENV_ID,
    GRID_EPISODE_S,
    GRID_SETTLE_S,
    RECOVERY_PROTOCOL,
    RECOVERY_SHARE,
    RECOVERY_WINDOW_S,
    controller,
    make_env,
    run_job,
)

#: Every named scenario (env kwargs over the run's; ``python/hexapod_env/envs/scenarios.py`` and the
#: env's docstring define the options). Delays in 20 ms control ticks.
SCENARIOS: dict[str, dict[str, Any]] = {
    "flat": {},
    "rough": {"terrain": "rough"},
    "slope": {"terrain": "slope"},
    "leg_disabled": {"disabled_legs": [1]},
    "leg_failure": {"failed_legs": [1], "failure_time_s": 4.0},
    "payload_30": {"payload_fraction": 0.3},
    "payload_60": {"payload_fraction": 0.6},
    "push": {"push_impulse": 0.3},
    "command_delay_40ms": {"latency_ticks_range": [2, 2]},
    "command_delay_80ms": {"latency_ticks_range": [4, 4]},
    "observation_delay_40ms": {"observation_delay_ticks": 2},
    "observation_delay_80ms": {"observation_delay_ticks": 4},
    "low_friction": {"friction_range": [0.4, 0.4]},
    "locked_joint": {"locked_joints": [4]},
}
#: Env options that draw the training distribution (terrain, randomisation, scenarios): a
#: run's values are not carried into the evaluation, where each scenario sets its own.
TRAINING_ONLY = (
    "terrain",
    "rough_height",
    "slope_deg",
    "friction_range",
    "mass_scale_range",
    "servo_gain_range",
    "latency_ticks_range",
    "disabled_legs",
    "payload_fraction",
    "push_impulse",
    "push_time_range",
    "observation_delay_ticks",
    "locked_joints",
    "failed_legs",
    "failure_time_s",
    "random_failure_prob",
    "random_failure_max_legs",
    "random_failure_time_range",
)
#: The scenarios of a report unless ``--scenarios`` names others (``all``: every one).
DEFAULT_SCENARIOS = ("flat", "rough", "slope", "leg_disabled", "leg_failure")
#: The calibrated baselines every report runs (the oracle picks among the gaits).
CALIBRATED = [*GAITS, "speed_rule"]
#: The command grid: fractions of the env's largest commanded speed and yaw rate, and the
#: directions of travel [rad].
GRID_SPEED_SHARES = (0.2, 0.4, 0.6, 0.8, 1.0)
GRID_YAW_SHARES = (-0.75, 0.0, 0.75)
GRID_DIRECTIONS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
#: Leg-failure cases: every single leg and every pair of legs (0–5 = LF LM LR RR RM RF).
FAILURE_CASES = [(leg,) for leg in range(6)] + list(itertools.combinations(range(6), 2))
#: Seeds of a recovery case, and how many must recover for the case to pass.
RECOVERY_SEEDS = 10
RECOVERY_PASS = 7


def evaluation_kwargs(run_kwargs: dict[str, Any]) -> dict[str, Any]:
    """A run's env options without those of its training distribution (``TRAINING_ONLY``):
    the policy's interface (action mode, observation blocks, ranges, timings, rewards)."""
    return {k: v for k, v in run_kwargs.items() if k not in TRAINING_ONLY}


def failure_kwargs(legs: tuple[int, ...], key: str, extra: dict[str, Any]) -> dict[str, Any]:
    """The env kwargs of a leg-failure case: ``{key: legs, **extra}``."""
    return {key: list(legs), **extra}


def _baseline_env_key(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env options that change what a baseline does (not the action layout)."""
    return {k: v for k, v in env_kwargs.items() if k != "action_mode"}


def oracle_choice(
    scenario: str, kwargs: dict[str, Any], env_kwargs: dict[str, Any], episodes: int, pool: Any
) -> dict[str, Any]:
    """The calibrated gait with the best mean return on the oracle block, from the
    calibration file when it was measured for the same options, else measured now."""
    from hexapod_env.baselines import load_calibration

    cal = load_calibration()
    stored = cal.get("oracle", {}).get(scenario)
    if stored and stored["env_kwargs"] == kwargs and not _baseline_env_key(env_kwargs):
        return {"gait": stored["gait"], "validation": stored["returns"], "source": "calibration"}
    from train.calibrate import episode_job

    jobs = [
        {
            "name": g,
            "calibration": cal,
            "env_kwargs": {**env_kwargs, **kwargs},
            "seeds": seeds.take(seeds.ORACLE, episodes),
        }
        for g in GAITS
    ]
    res = {r["name"]: round(r["return_mean"], 2) for r in pool.map(episode_job, jobs)}
    return {"gait": max(res, key=lambda g: res[g]), "validation": res, "source": "measured"}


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
    imageio.mimsave(path, frames, duration=1000 * env.policy_dt, loop=0)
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


def _sources(
    runs: list[Path], names: list[str], which: str, policy_file: str | None
) -> dict[str, dict[str, Any]]:
    """Label → source of every controller."""
    src: dict[str, dict[str, Any]] = {}
    tags = [r.name for r in runs]
    if len(set(tags)) < len(tags):
        tags = [str(r) for r in runs]
    for run, tag in zip(runs, tags, strict=True):
        if "policy" in names:
            src[f"policy@{tag}"] = {
                "kind": "policy",
                "run": str(run),
                "which": which,
                "policy_file": policy_file,
            }
        if "warm_start" in names and (run / "warm_start_model.zip").is_file():
            src[f"warm_start@{tag}"] = {"kind": "warm_start", "run": str(run)}
    for b in [*CALIBRATED, *(n for n in names if n in BASELINES and n not in CALIBRATED)]:
        src[b] = {"kind": "baseline", "name": b}
    return src


def evaluate(
    runs: list[Path],
    out: Path,
    env_kwargs: dict[str, Any],
    episodes: int = 20,
    workers: int | None = None,
    videos: bool = True,
    video_seconds: float = 8.0,
    video_scenario: str = "leg_failure",
    controllers: list[str] | None = None,
    scenarios: dict[str, dict[str, Any]] | None = None,
    which: str = "best",
    policy_file: str | None = None,
    grid: bool = True,
    recovery: bool = True,
    recovery_seeds: int = RECOVERY_SEEDS,
    recovery_cases: list[tuple[int, ...]] | None = None,
    failure_key: str = "failed_legs",
    failure_extra: dict[str, Any] | None = None,
    oracle_episodes: int = 8,
    rerun: bool = False,
) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    names = controllers or ["policy", "warm_start", *CALIBRATED]
    scen = dict(
        scenarios if scenarios is not None else {s: SCENARIOS[s] for s in DEFAULT_SCENARIOS}
    )
    src = _sources(runs, names, which, policy_file)
    test_seeds = seeds.take(seeds.TEST, episodes)
    jobs: list[dict[str, Any]] = [
        {
            "kind": "scenario",
            "label": label,
            "source": source,
            "scenario": s,
            "scenario_kwargs": kw,
            "env_kwargs": env_kwargs,
            "seeds": test_seeds,
        }
        for label, source in src.items()
        for s, kw in scen.items()
    ]
    speed_hi = float(env_kwargs.get("command_speed_range", (0.0, 0.15))[1])
    yaw_hi = float(np.max(np.abs(env_kwargs.get("command_yaw_range", (-0.4, 0.4)))))
    grid_speeds = [round(f * speed_hi, 4) for f in GRID_SPEED_SHARES]
    grid_yaws = [round(f * yaw_hi, 4) for f in GRID_YAW_SHARES]
    commands = [
        (v * math.cos(d), v * math.sin(d), w)
        for v, d, w in itertools.product(grid_speeds, GRID_DIRECTIONS, grid_yaws)
    ]
    if grid:
        jobs += [
            {
                "kind": "grid",
                "label": label,
                "source": source,
                "env_kwargs": env_kwargs,
                "commands": commands,
                "seeds": seeds.take(seeds.TEST, len(commands)),
            }
            for label, source in src.items()
        ]
    cases = recovery_cases if recovery_cases is not None else FAILURE_CASES
    extra = dict(failure_extra or {})
    case_names = {c: "+".join(str(x) for x in c) for c in cases}
    if recovery:
        chunks = [cases[i : i + 7] for i in range(0, len(cases), 7)]
        jobs += [
            {
                "kind": "recovery",
                "label": label,
                "source": source,
                "env_kwargs": env_kwargs,
                "cases": [(case_names[c], failure_kwargs(c, failure_key, extra)) for c in chunk],
                "seeds": seeds.take(seeds.TEST, recovery_seeds),
            }
            for label, source in src.items()
            if not label.startswith("warm_start")
            for chunk in chunks
        ]
    ctx = mp.get_context("forkserver")
    with ctx.Pool(workers or os.cpu_count() or 1) as pool:
        # The oracle is chosen on validation episodes before any test episode runs.
        oracle = {
            s: oracle_choice(s, kw, env_kwargs, oracle_episodes, pool) for s, kw in scen.items()
        }
        results = pool.map(run_job, jobs, chunksize=1)
        made: list[str] = []
        if videos:
            (out / "videos").mkdir(exist_ok=True)
            vkw = {**env_kwargs, **{**SCENARIOS, **scen}[video_scenario]}
            vjobs = [
                {
                    "label": label,
                    "source": source,
                    "env_kwargs": vkw,
                    "seconds": video_seconds,
                    "out": str(out / "videos"),
                }
                for label, source in src.items()
            ]
            made = pool.map(video, vjobs, chunksize=1)
        recordings: list[str] = []
        if rerun:
            (out / "rerun").mkdir(exist_ok=True)
            rjobs = [
                {
                    "label": label,
                    "source": source,
                    "scenario": s,
                    "scenario_kwargs": kw,
                    "env_kwargs": env_kwargs,
                    "seed": test_seeds[0],
                    "out": str(out / "rerun"),
                }
                for label, source in src.items()
                for s, kw in scen.items()
            ]
            recordings = pool.map(recording, rjobs, chunksize=1)
    rep = collect(results, src, scen, oracle, test_seeds)
    if grid:
        rep["grid"] = grid_table(results, grid_speeds, grid_yaws)
    if recovery:
        rep["recovery"] = recovery_table(
            results, cases, case_names, recovery_seeds, failure_key, extra
        )
    rep["meta"] = {
        "runs": [str(r) for r in runs],
        "env_id": ENV_ID,
        "env_kwargs": env_kwargs,
        "episodes": episodes,
        "seeds": test_seeds,
        "videos": made,
        "which": which,
        "policy_file": policy_file,
    }
    if rerun:
        rep["meta"]["recordings"] = recordings
    report.plots(out, rep)
    (out / "report.md").write_text(report.markdown(rep))
    (out / "metrics.json").write_text(json.dumps(rep, indent=1, default=_json))
    return rep


def _json(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(type(x).__name__)


def collect(
    results: list[dict[str, Any]],
    src: dict[str, dict[str, Any]],
    scen: dict[str, dict[str, Any]],
    oracle: dict[str, dict[str, Any]],
    test_seeds: list[int],
) -> dict[str, Any]:
    """Summaries, the policy over runs, the best baseline, paired differences, gait use."""
    summary: dict[str, dict[str, Any]] = {label: {} for label in src}
    by_scenario: dict[tuple[str, str], dict[str, Any]] = {}
    for res in results:
        if res["kind"] == "scenario":
            summary[res["label"]][res["scenario"]] = report.summarise(res)
            by_scenario[(res["label"], res["scenario"])] = res
    policies = [lab for lab in src if src[lab]["kind"] == "policy"]
    warm = [lab for lab in src if src[lab]["kind"] == "warm_start"]
    rep: dict[str, Any] = {
        "scenarios": list(scen),
        "scenario_kwargs": scen,
        "summary": summary,
        "oracle": oracle,
        "policy": {},
        "warm_start": {},
        "best": {},
        "paired": {},
        "gait_use": {},
    }
    for s in scen:
        best = max(CALIBRATED, key=lambda c: summary[c][s]["return_mean"])
        rep["best"][s] = best
        if policies:
            rep["policy"][s] = report.across_runs([summary[p][s] for p in policies])
            runs = [summary[p][s]["returns"] for p in policies]
            rep["paired"][s] = {
                "best": report.paired(runs, summary[best][s]["returns"]),
                "oracle": report.paired(runs, summary[oracle[s]["gait"]][s]["returns"]),
            }
            pooled = {
                "mass": by_scenario[(policies[0], s)]["mass"],
                "policy_dt": by_scenario[(policies[0], s)]["policy_dt"],
                "episodes": [e for p in policies for e in by_scenario[(p, s)]["episodes"]],
            }
            rep["gait_use"][s] = report.summarise(pooled)["gait_use"]
        else:
            rep["paired"][s] = None
        if warm:
            rep["warm_start"][s] = report.across_runs([summary[w][s] for w in warm])
    return rep


def grid_table(
    results: list[dict[str, Any]], speeds: list[float], yaws: list[float]
) -> dict[str, Any]:
    """Velocity / yaw-rate RMSE per commanded speed and over the grid, per controller."""
    table = {}
    for res in results:
        if res["kind"] != "grid":
            continue
        cells = res["cells"]
        by_speed = []
        for v in speeds:
            mine = [c for c in cells if abs(math.hypot(*c["command"][:2]) - v) < 1e-9]
            by_speed.append(
                {
                    "v": float(np.sqrt(np.nanmean([c["v_sq_err"] for c in mine]))),
                    "yaw": float(np.sqrt(np.nanmean([c["yaw_sq_err"] for c in mine]))),
                }
            )
        table[res["label"]] = {
            "by_speed": by_speed,
            "all": {
                "v": float(np.sqrt(np.nanmean([c["v_sq_err"] for c in cells]))),
                "yaw": float(np.sqrt(np.nanmean([c["yaw_sq_err"] for c in cells]))),
            },
            "falls": int(sum(c["fell"] for c in cells)),
            "cells": cells,
        }
    return {
        "speeds": speeds,
        "yaws": yaws,
        "directions": list(GRID_DIRECTIONS),
        "episode_s": GRID_EPISODE_S,
        "settle_s": GRID_SETTLE_S,
        "table": table,
    }


def recovery_table(
    results: list[dict[str, Any]],
    cases: list[tuple[int, ...]],
    case_names: dict[tuple[int, ...], str],
    n_seeds: int,
    key: str,
    extra: dict[str, Any],
) -> dict[str, Any]:
    """Seeds recovered per case and controller (``train.episodes.recovered``)."""
    table: dict[str, dict[str, int]] = {}
    rows: dict[str, list[dict[str, Any]]] = {}
    for res in results:
        if res["kind"] != "recovery":
            continue
        t = table.setdefault(res["label"], {case_names[c]: 0 for c in cases})
        for r in res["rows"]:
            t[r["case"]] += int(r["recovered"])
        rows.setdefault(res["label"], []).extend(res["rows"])
    return {
        "cases": [case_names[c] for c in cases],
        "table": table,
        "rows": rows,
        "seeds": n_seeds,
        "need": min(RECOVERY_PASS, n_seeds),
        "share": RECOVERY_SHARE,
        "window_s": RECOVERY_WINDOW_S,
        "template": f"{{{key!r}: legs{', ' if extra else ''}{str(extra)[1:-1]}}}",
        "protocol": RECOVERY_PROTOCOL,
    }


def _scenario_arg(text: str) -> tuple[str, dict[str, Any]]:
    name, sep, value = text.partition("=")
    kwargs = yaml.safe_load(value) if sep else None
    if not name or not isinstance(kwargs, dict):
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=YAML mapping of env kwargs")
    return name, kwargs


def main(argv: list[str] | None = None) -> int:
    from train.runs import RunError, load_run, read_config

    p = argparse.ArgumentParser(
        prog="python -m train.evaluate",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--run", type=Path, action="append", default=[], help="a run folder")
    p.add_argument("--runs", type=Path, nargs="+", default=[], help="run folders (seeds)")
    p.add_argument("--which", default="best", choices=["best", "final"])
    p.add_argument("--policy", type=Path, help="evaluate this exported policy file (one run)")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--out", type=Path, help="report folder (default RUN/report)")
    p.add_argument("--workers", type=int, help="processes (default: the machine's cores)")
    p.add_argument("--no-video", action="store_true")
    p.add_argument("--video-scenario", default="leg_failure")
    p.add_argument(
        "--scenarios",
        nargs="+",
        help=f"names of the scenarios to run (default {' '.join(DEFAULT_SCENARIOS)}; all: "
        f"{' '.join(SCENARIOS)})",
    )
    p.add_argument(
        "--scenario",
        type=_scenario_arg,
        action="append",
        default=[],
        metavar="NAME=YAML",
        help="add a scenario: env kwargs over the run's, e.g. 'icy={friction_range: [0.4, 0.4]}'",
    )
    p.add_argument("--controllers", nargs="+", choices=["policy", "warm_start", *BASELINES])
    p.add_argument("--no-grid", action="store_true", help="no command-grid tracking")
    p.add_argument("--no-recovery", action="store_true", help="no leg-failure table")
    p.add_argument("--recovery-seeds", type=int, default=RECOVERY_SEEDS)
    p.add_argument("--recovery-cases", type=int, help="only the first N failure cases")
    p.add_argument("--failure-key", default="failed_legs", help="env kwarg taking the legs")
    p.add_argument(
        "--failure-extra",
        type=yaml.safe_load,
        default={"failure_time_s": 4.0},
        help="YAML mapping of further env kwargs of a failure case",
    )
    p.add_argument("--oracle-episodes", type=int, default=8)
    p.add_argument(
        "--rerun",
        action="store_true",
        help="a Rerun recording per controller and scenario in OUT/rerun/ (the viz extra)",
    )
    p.add_argument("--baselines-only", action="store_true", help="no runs: the baselines alone")
    p.add_argument(
        "--env-kwargs", type=yaml.safe_load, default={}, help="env options (--baselines-only)"
    )
    a = p.parse_args(argv)
    runs = []
    for r in [*a.run, *a.runs]:  # a quoted glob ("runs/ppo_quick_s*") is expanded here
        found = sorted(glob.glob(str(r))) if not r.exists() and glob.has_magic(str(r)) else []
        if glob.has_magic(str(r)) and not r.exists() and not found:
            p.error(f"--runs {r}: matches no folder")
        runs += [Path(f) for f in found] or [r]
    if a.baselines_only:
        if runs or not a.out:
            p.error("--baselines-only takes no runs and needs --out")
        names = [c for c in (a.controllers or []) if c not in ("policy", "warm_start")]
        a.controllers = names or list(CALIBRATED)
    elif not runs:
        p.error("give --run DIR or --runs DIR [DIR ...] (or --baselines-only)")
    elif a.env_kwargs:
        p.error("--env-kwargs is for --baselines-only: a run brings its own env options")
    if a.episodes < 2:
        p.error(f"--episodes = {a.episodes}: at least 2 (the interval needs a spread)")
    if a.policy and len(runs) > 1:
        p.error("--policy evaluates one exported policy: give one run")
    if a.rerun and importlib.util.find_spec("rerun") is None:
        p.error("--rerun needs the viz extra (rerun-sdk): pip install '.[viz]'")
    known = {**SCENARIOS, **dict(a.scenario)}
    names = a.scenarios or [*DEFAULT_SCENARIOS, *(n for n, _ in a.scenario)]
    if names == ["all"]:
        names = list(known)
    unknown = [s for s in names if s not in known]
    if unknown:
        p.error(f"--scenarios {unknown}: known are {', '.join(known)}")
    scen = {s: known[s] for s in dict.fromkeys(names)}
    if a.video_scenario not in known:
        p.error(f"--video-scenario {a.video_scenario!r}: known are {', '.join(known)}")
    try:
        kwargs = [dict(a.env_kwargs or {})] if a.baselines_only else []
        for run in runs:
            cfg = read_config(run)
            load_run(run, a.which, ENV_ID)  # fail here, with a clear message, not in a worker
            kwargs.append(evaluation_kwargs(cfg["hyperparams"].get("env_kwargs") or {}))
        if any(k != kwargs[0] for k in kwargs):
            raise RunError(f"the runs differ in env_kwargs ({kwargs}): compare like with like")
    except RunError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = a.out or (runs[0] / "report" if len(runs) == 1 else runs[0].parent / "report")
    cases = FAILURE_CASES[: a.recovery_cases] if a.recovery_cases else None
    evaluate(
        runs,
        out,
        kwargs[0],
        a.episodes,
        a.workers,
        not a.no_video,
        video_scenario=a.video_scenario,
        controllers=a.controllers,
        scenarios=scen,
        which=a.which,
        policy_file=str(a.policy) if a.policy else None,
        grid=not a.no_grid,
        recovery=not a.no_recovery,
        recovery_seeds=a.recovery_seeds,
        recovery_cases=cases,
        failure_key=a.failure_key,
        failure_extra=a.failure_extra,
        oracle_episodes=a.oracle_episodes,
        rerun=a.rerun,
    )
    print((out / "report.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
