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
the calibrated speed rule (``python/hexapod_env/baselines.py``); the closed-loop ones, each
calibrated gait with a PI correction from the leg odometry the policy sees
(``<gait>_closed_loop``); the uncalibrated ones by name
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

``--baselines-only --out DIR`` also writes ``DIR/manifest.json`` (``hexapod_env.manifest``)
for the producer ``baselines_report`` of ``results/producers.toml``, or the one
``--producer NAME`` names (which writes it for a report of runs too; the scripts/*.sh
reports bracket theirs with ``python -m hexapod_env.manifest begin/end`` instead).

``--smoke`` shrinks the report to the smallest one that still runs every table, for the
test command (a moved example or a renamed flag fails there in seconds): the first
``SMOKE_SCENARIOS`` of its scenarios, ``SMOKE_EPISODES`` episodes of ``SMOKE_EPISODE_S`` per
controller and scenario, the one-command grid ``SMOKE_GRID``, the recovery table over the
intact case and ``SMOKE_RECOVERY_CASES`` with one seed and ``SMOKE_RECOVERY_S`` episodes (the
legs failing at ``SMOKE_FAILURE_S``), one oracle episode, and of the videos (unless
``--no-video``) the first controller's, ``SMOKE_VIDEO_S`` long; every other option
(controllers, the failure key, the Rerun recordings) as given. Its episodes are reset with
the seeds of ``SMOKE_SEEDS``, validation seeds that no block of ``train/seeds.py`` claims,
never test seeds: a smoke report is no report, so the ledger of test blocks is neither
checked nor named (``--test-block`` and ``--reuse-test-block`` are ignored) and no committed
report can be one (their test seeds are checked against the ledger).
"""

# The command and its jobs are here; what it runs (scenarios, baselines, grid, failure cases)
# is train/protocol.py, one controller's episodes and media train/episodes.py, the numbers
# of the report train/scoring.py, its statistics, tables and plots train/report.py.

from __future__ import annotations

import argparse
import glob
import importlib.util
import inspect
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
from hexapod_env.envs.options import EnvOptions
from hexapod_env.manifest import Manifest
from train import report, seeds
from train.episodes import ENV_ID, recording, run_job, video
from train.protocol import (
    CALIBRATED,
    CLOSED_LOOP,
    DEFAULT_SCENARIOS,
    FAILURE_CASES,
    FAILURE_EXTRA,
    GRID_DIRECTIONS,
    GRID_SPEED_SHARES,
    GRID_YAW_SHARES,
    ORACLE_EPISODES,
    RECOVERY_SEEDS,
    SCENARIOS,
    evaluation_kwargs,
    failure_kwargs,
)
from train.runs import DEFAULT_MODEL
from train.scoring import INTACT_CASE, collect, grid_table, json_default, recovery_table

__all__ = [
    "CALIBRATED",
    "SCENARIOS",
    "evaluate",
    "evaluation_kwargs",
    "failure_kwargs",
    "main",
    "oracle_choice",
]

#: Episodes per controller and scenario of a smoke report (``--smoke``, module doc), their
#: length [s], and how many of the report's scenarios it runs (the first ones).
SMOKE_EPISODES = 2
SMOKE_EPISODE_S = 1.0
SMOKE_SCENARIOS = 2
#: The smoke report's command grid: speed shares, directions [rad], yaw-rate shares (the
#: full grid's ``GRID_SPEED_SHARES``, ``GRID_DIRECTIONS``, ``GRID_YAW_SHARES``).
SMOKE_GRID: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] = (
    (0.6,),
    (0.0,),
    (0.0,),
)
#: The smoke report's recovery cases (one pair of neighbouring legs, so that every median
#: of the table has a case), its episodes' length and when the legs fail [s].
SMOKE_RECOVERY_CASES: list[tuple[int, ...]] = [(0, 1)]
SMOKE_RECOVERY_S = 2.0
SMOKE_FAILURE_S = 0.5
#: Seconds of the video of a smoke report (one: the first controller's).
SMOKE_VIDEO_S = 0.5
#: The seeds of a smoke report: ``train/seeds.py``'s validation block for it (module doc);
#: outside the test range, so outside its ledger.
SMOKE_SEEDS = seeds.SMOKE


#: Options of the policy's action decoding only: the baselines and the oracle run without them
#: (a fixed gait picks its gait by its gait scores, which an ablation's lock would overrule).
POLICY_ONLY_KEYS = ("gait_hysteresis",)


def env_kwargs_for(source: dict[str, Any], env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env options a controller runs with: the runs' own, less the policy-only ones for a
    fixed baseline."""
    if source["kind"] != "baseline":
        return env_kwargs
    return {k: v for k, v in env_kwargs.items() if k not in POLICY_ONLY_KEYS}


def _baseline_env_key(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env options that change what a baseline does (not the action layout)."""
    return {k: v for k, v in env_kwargs.items() if k not in ("action_mode", *POLICY_ONLY_KEYS)}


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
    fixed = [*CALIBRATED, *(n for n in names if n in BASELINES and n not in CALIBRATED)]
    for b in dict.fromkeys(fixed):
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
    which: str = DEFAULT_MODEL,
    policy_file: str | None = None,
    grid: bool = True,
    recovery: bool = True,
    recovery_seeds: int = RECOVERY_SEEDS,
    recovery_cases: list[tuple[int, ...]] | None = None,
    failure_key: str = "failed_legs",
    failure_extra: dict[str, Any] | None = None,
    oracle_episodes: int = ORACLE_EPISODES,
    rerun: bool = False,
    test_block: int | None = None,
    reuse_test_block: str | None = None,
    smoke: bool = False,
    producer: str | None = None,
) -> dict[str, Any]:
    """Runs every job and writes the report to ``out`` (the module docstring); the arguments
    are the command's options. ``failure_extra=None``: ``FAILURE_EXTRA``. ``test_block=None``:
    the first block not in the ledger; a block of the ledger needs ``reuse_test_block``, the
    reason this report may reuse it (``seeds.check_test_block``). ``smoke``: the seeds of
    ``SMOKE_SEEDS``, the grid ``SMOKE_GRID`` and the first controller's video only, the
    ledger untouched and ``test_block`` ignored (the other sizes are the caller's: ``main``'s
    ``--smoke`` sets them).
    ``producer``: also ``out/manifest.json`` for that producer of ``results/producers.toml``."""
    if smoke:
        block, test_block, reuse = SMOKE_SEEDS, None, None
    else:
        if test_block is None:
            test_block = seeds.free_test_block()
        reuse = seeds.check_test_block(test_block, reuse_test_block)
        block = seeds.test_block(test_block)
    out.mkdir(parents=True, exist_ok=True)
    names = controllers or ["policy", "warm_start", *CALIBRATED, *CLOSED_LOOP]
    scen = dict(
        scenarios if scenarios is not None else {s: SCENARIOS[s] for s in DEFAULT_SCENARIOS}
    )
    src = _sources(runs, names, which, policy_file)
    # The baselines and the oracle run without the runs' policy-only options.
    baseline_kwargs = env_kwargs_for({"kind": "baseline"}, env_kwargs)

    def kwargs_of(source: dict[str, Any]) -> dict[str, Any]:
        return env_kwargs_for(source, env_kwargs)

    test_seeds = seeds.take(block, episodes)
    jobs: list[dict[str, Any]] = [
        {
            "kind": "scenario",
            "label": label,
            "source": source,
            "scenario": s,
            "scenario_kwargs": kw,
            "env_kwargs": kwargs_of(source),
            "seeds": test_seeds,
        }
        for label, source in src.items()
        for s, kw in scen.items()
    ]
    speed_hi = float(env_kwargs.get("command_speed_range", EnvOptions.command_speed_range)[1])
    yaw_range = env_kwargs.get("command_yaw_range", EnvOptions.command_yaw_range)
    yaw_hi = float(np.max(np.abs(yaw_range)))
    speed_shares, directions, yaw_shares = (
        SMOKE_GRID if smoke else (GRID_SPEED_SHARES, GRID_DIRECTIONS, GRID_YAW_SHARES)
    )
    grid_speeds = [round(f * speed_hi, 4) for f in speed_shares]
    grid_yaws = [round(f * yaw_hi, 4) for f in yaw_shares]
    commands = [
        (v * math.cos(d), v * math.sin(d), w)
        for v, d, w in itertools.product(grid_speeds, directions, grid_yaws)
    ]
    if grid:
        jobs += [
            {
                "kind": "grid",
                "label": label,
                "source": source,
                "env_kwargs": kwargs_of(source),
                "commands": commands,
                "seeds": seeds.take(block, len(commands)),
            }
            for label, source in src.items()
        ]
    cases = recovery_cases if recovery_cases is not None else FAILURE_CASES
    extra = dict(FAILURE_EXTRA if failure_extra is None else failure_extra)
    case_names = {c: "+".join(str(x) for x in c) for c in cases}
    # The intact case too: the speed each controller keeps is measured against it.
    case_names[()] = INTACT_CASE
    if recovery:
        run_cases = [(), *cases]
        chunks = [run_cases[i : i + 7] for i in range(0, len(run_cases), 7)]
        jobs += [
            {
                "kind": "recovery",
                "label": label,
                "source": source,
                "env_kwargs": kwargs_of(source),
                "cases": [(case_names[c], failure_kwargs(c, failure_key, extra)) for c in chunk],
                "seeds": seeds.take(block, recovery_seeds),
            }
            for label, source in src.items()
            if not label.startswith("warm_start")
            for chunk in chunks
        ]
    # Every seed of the block the episodes are reset with (scenarios, grid, recovery).
    used = max(episodes, len(commands) if grid else 0, recovery_seeds if recovery else 0)
    manifest = Manifest.start(seeds.take(block, used), producer=producer) if producer else None
    ctx = mp.get_context("forkserver")
    with ctx.Pool(workers or os.cpu_count() or 1) as pool:
        # The oracle is chosen on validation episodes before any test episode runs.
        oracle = {
            s: oracle_choice(s, kw, baseline_kwargs, oracle_episodes, pool)
            for s, kw in scen.items()
        }
        results = pool.map(run_job, jobs, chunksize=1)
        made: list[str] = []
        if videos:
            (out / "videos").mkdir(exist_ok=True)
            vkw = {**SCENARIOS, **scen}[video_scenario]
            vjobs = [
                {
                    "label": label,
                    "source": source,
                    "env_kwargs": {**kwargs_of(source), **vkw},
                    "seconds": video_seconds,
                    "out": str(out / "videos"),
                }
                # A smoke report renders the first controller's video only.
                for label, source in list(src.items())[: 1 if smoke else None]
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
                    "env_kwargs": kwargs_of(source),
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
        rep["grid"]["directions"] = list(directions)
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
        "test_block": test_block,
        "test_block_use": (
            f"none, a smoke report (train.evaluate --smoke) on the validation seeds of "
            f"SMOKE_SEEDS ({SMOKE_SEEDS.start} …), not a report: never commit it"
        )
        if smoke
        else seeds.TEST_BLOCKS.get(
            test_block, "not yet in the ledger: record this report there when it is committed"
        ),
        "test_block_reuse": reuse,
        "videos": made,
        "which": which,
        "policy_file": policy_file,
    }
    if rerun:
        rep["meta"]["recordings"] = recordings
    report.plots(out, rep)
    (out / "report.md").write_text(report.markdown(rep))
    (out / "metrics.json").write_text(json.dumps(rep, indent=1, default=json_default))
    if manifest is not None:
        manifest.finish(out)
    return rep


def _scenario_arg(text: str) -> tuple[str, dict[str, Any]]:
    name, sep, value = text.partition("=")
    kwargs = yaml.safe_load(value) if sep else None
    if not name or not isinstance(kwargs, dict):
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=YAML mapping of env kwargs")
    return name, kwargs


def main(argv: list[str] | None = None) -> int:
    from train.runs import RunError, load_run, read_config

    # The options' defaults are evaluate()'s.
    default = {k: v.default for k, v in inspect.signature(evaluate).parameters.items()}
    p = argparse.ArgumentParser(
        prog="python -m train.evaluate",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--run", type=Path, action="append", default=[], help="a run folder")
    p.add_argument("--runs", type=Path, nargs="+", default=[], help="run folders (seeds)")
    p.add_argument("--which", default=default["which"], choices=["best", "final"])
    p.add_argument("--policy", type=Path, help="evaluate this exported policy file (one run)")
    p.add_argument("--episodes", type=int, default=default["episodes"])
    p.add_argument("--out", type=Path, help="report folder (default RUN/report)")
    p.add_argument("--workers", type=int, help="processes (default: the machine's cores)")
    p.add_argument("--no-video", action="store_true")
    p.add_argument("--video-scenario", default=default["video_scenario"])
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
    p.add_argument("--recovery-seeds", type=int, default=default["recovery_seeds"])
    p.add_argument("--recovery-cases", type=int, help="only the first N failure cases")
    p.add_argument(
        "--failure-key", default=default["failure_key"], help="env kwarg taking the legs"
    )
    p.add_argument(
        "--failure-extra",
        type=yaml.safe_load,
        default=default["failure_extra"],
        help=f"YAML mapping of further env kwargs of a failure case (default {FAILURE_EXTRA})",
    )
    p.add_argument("--oracle-episodes", type=int, default=default["oracle_episodes"])
    p.add_argument(
        "--test-block",
        type=int,
        default=default["test_block"],
        help="test block of train/seeds.py (its ledger, train/test_blocks.toml, says which "
        "is whose; default: the first block not in it)",
    )
    p.add_argument(
        "--reuse-test-block",
        metavar="REASON",
        default=None,
        help="report on a block of the ledger, saying why (a reproduction of its report); "
        "the report's header says the block is reused",
    )
    p.add_argument(
        "--rerun",
        action="store_true",
        help="a Rerun recording per controller and scenario in OUT/rerun/ (the viz extra)",
    )
    p.add_argument("--baselines-only", action="store_true", help="no runs: the baselines alone")
    p.add_argument(
        "--env-kwargs", type=yaml.safe_load, default={}, help="env options (--baselines-only)"
    )
    p.add_argument(
        "--producer",
        metavar="NAME",
        help="write OUT/manifest.json for this producer of results/producers.toml (default "
        "with --baselines-only: baselines_report; else none)",
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help=f"the smallest report that runs every table (module doc): the first "
        f"{SMOKE_SCENARIOS} scenarios, {SMOKE_EPISODES} episodes of {SMOKE_EPISODE_S:g} s, a "
        "one-command grid, one recovery case and seed, one oracle episode, one short video "
        "(the first controller's, unless --no-video), on the validation "
        f"seeds {SMOKE_SEEDS.start} … (no test block: --test-block and --reuse-test-block "
        "are ignored); overrides --episodes, --recovery-seeds, --recovery-cases and "
        "--oracle-episodes",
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
        a.controllers = names or [*CALIBRATED, *CLOSED_LOOP]
        a.producer = a.producer or "baselines_report"
    elif not runs:
        p.error("give --run DIR or --runs DIR [DIR ...] (or --baselines-only)")
    elif a.env_kwargs:
        p.error("--env-kwargs is for --baselines-only: a run brings its own env options")
    if a.producer:
        from hexapod_env.manifest import producer_sources

        try:
            producer_sources(a.producer)
        except KeyError as e:
            p.error(f"--producer: {e.args[0]}")
    if a.smoke:
        a.episodes, a.recovery_seeds, a.oracle_episodes = SMOKE_EPISODES, 1, 1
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
    if a.smoke:
        scen = dict(list(scen.items())[:SMOKE_SCENARIOS])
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
    env_kwargs, extra, video_s = kwargs[0], a.failure_extra, default["video_seconds"]
    if a.smoke:
        env_kwargs = {**env_kwargs, "max_episode_s": SMOKE_EPISODE_S}
        cases = SMOKE_RECOVERY_CASES
        # A failure case's kwargs are laid over the recovery protocol's: shorter episodes.
        extra = dict(FAILURE_EXTRA if extra is None else extra, max_episode_s=SMOKE_RECOVERY_S)
        if "failure_time_s" in extra:
            extra["failure_time_s"] = SMOKE_FAILURE_S
        video_s = SMOKE_VIDEO_S
    evaluate(
        runs,
        out,
        env_kwargs,
        a.episodes,
        a.workers,
        not a.no_video,
        video_seconds=video_s,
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
        failure_extra=extra,
        oracle_episodes=a.oracle_episodes,
        rerun=a.rerun,
        test_block=a.test_block,
        reuse_test_block=a.reuse_test_block,
        smoke=a.smoke,
        producer=a.producer,
    )
    print((out / "report.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
