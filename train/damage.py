"""Leg loss: the speed each controller keeps, and the damage rule's tuning.

A case is a set of failed legs (``train.protocol.FAILURE_CASES``: the six single legs and
the fifteen pairs) run under the leg-failure protocol (``train.episodes.RECOVERY_PROTOCOL``:
one forward-going command held for 14 s, the legs losing torque at 4 s). Per episode the
share is the mean speed along the command over the last 8 s divided by the commanded
speed (``train.episodes.recovered``). The **speed retained** of a case is the mean share of
its episodes divided by the mean share of the same controller on the same seeds with every
leg working (the intact case), in percent.

``python -m train.damage tune [--episodes N] [--out DIR]`` tunes the damage rule
(``hexapod_env.baselines.DamageRuleBaseline``) on the validation block ``seeds.DAMAGE``:
every option in ``GRID`` over all 21 cases, the choice the largest median speed retained
over the fifteen two-leg cases (ties: more cases recovered), written with every
candidate's figures to ``DIR/tune.json`` and ``tune.md`` and its options to
``hexapod_env.baselines.DAMAGE_RULE_PATH``, each with the manifest of the run
(``DIR/manifest.json``, the producer ``damage`` of ``results/producers.toml``).

``tune --smoke`` is the same at a tiny size, for the test command: the first
``SMOKE_CANDIDATES`` options of ``GRID``, the intact case and ``SMOKE_CASES`` only, episodes
of ``SMOKE_EPISODE_S`` with the legs failing at ``SMOKE_FAILURE_S``; it writes the options
to ``DIR/damage_rule.json``, never to the package's file.
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing as mp
import os
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.baselines import DAMAGE_RULE_PATH
from hexapod_env.manifest import Manifest
from train import seeds
from train.episodes import run_job
from train.protocol import (
    FAILURE_CASES,
    FAILURE_EXTRA,
    RECOVERY_PASS,
    RECOVERY_SEEDS,
    failure_kwargs,
)

#: The damage rule's options tried by ``tune``.
GRID: dict[str, list[Any]] = {
    "gait": ["tetrapod", "rice"],
    "posture_scale": [0.0, 0.5, 1.0],
    "four_leg": [False, True],
}
#: The env the rule is tuned in: the posture action mode, otherwise the env's defaults.
TUNE_ENV = {"action_mode": "per_leg_posture"}
#: A smoke tuning (``tune --smoke``, module doc): how many candidates of ``GRID``, the
#: failure cases (one pair of legs, so that the median over pairs has one), the episodes'
#: length and the failure's time [s].
SMOKE_CANDIDATES = 2
SMOKE_CASES: list[tuple[int, ...]] = [(0, 1)]
SMOKE_EPISODE_S = 2.0
SMOKE_FAILURE_S = 0.5


def case_name(legs: tuple[int, ...]) -> str:
    return "+".join(str(x) for x in legs) if legs else "none"


def recovery_rows(
    source: dict[str, Any],
    env_kwargs: dict[str, Any],
    seed_list: list[int],
    pool: Any,
    failure_cases: list[tuple[int, ...]] = FAILURE_CASES,
    extra: dict[str, Any] = FAILURE_EXTRA,
) -> list[dict[str, Any]]:
    """Every case of ``failure_cases`` (and the intact one) of one controller: rows of case,
    seed, recovered and share (``train.episodes.run_job``); ``extra``: the env kwargs a case
    adds to its failed legs (``train.protocol.failure_kwargs``)."""
    cases: list[tuple[int, ...]] = [(), *failure_cases]
    chunks = [cases[i : i + 4] for i in range(0, len(cases), 4)]
    jobs = [
        {
            "kind": "recovery",
            "label": "damage",
            "source": source,
            "env_kwargs": env_kwargs,
            "cases": [(case_name(c), failure_kwargs(c, "failed_legs", dict(extra))) for c in ch],
            "seeds": seed_list,
        }
        for ch in chunks
    ]
    return [row for res in pool.map(run_job, jobs, chunksize=1) for row in res["rows"]]


def retained(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per case: seeds recovered, mean share and speed retained [%]; and the summary over
    the two-leg cases (median retained) and the cases passed."""
    by: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by.setdefault(r["case"], []).append(r)
    intact = float(np.mean([r["share"] for r in by["none"]]))
    cases = {}
    for name, rs in by.items():
        share = float(np.mean([r["share"] for r in rs]))
        cases[name] = {
            "recovered": int(sum(r["recovered"] for r in rs)),
            "episodes": len(rs),
            "share": share,
            "retained_pct": 100.0 * share / intact if intact > 0 else float("nan"),
        }
    pairs = [c for c in cases if c.count("+") == 1]
    need = int(np.ceil(RECOVERY_PASS / RECOVERY_SEEDS * len(by["none"])))
    return {
        "cases": cases,
        "median_pair_retained_pct": float(np.median([cases[c]["retained_pct"] for c in pairs])),
        "cases_passed": int(sum(cases[c]["recovered"] >= need for c in cases if c != "none")),
        "pass_needs": need,
    }


def tune(
    episodes: int, out: Path, workers: int | None = None, smoke: bool = False
) -> dict[str, Any]:
    """The tuning of the module doc into ``out``; ``smoke``: at the smoke size (module doc)."""
    seed_list = seeds.take(seeds.DAMAGE, episodes)
    manifest = Manifest.start(seed_list, producer="damage")
    keys = list(GRID)
    candidates = [dict(zip(keys, v, strict=True)) for v in itertools.product(*GRID.values())]
    cases, extra, rule_path = FAILURE_CASES, FAILURE_EXTRA, DAMAGE_RULE_PATH
    if smoke:
        candidates = candidates[:SMOKE_CANDIDATES]
        cases, rule_path = SMOKE_CASES, out / DAMAGE_RULE_PATH.name
        # A case's kwargs are laid over the recovery protocol's: shorter episodes.
        extra = {**extra, "failure_time_s": SMOKE_FAILURE_S, "max_episode_s": SMOKE_EPISODE_S}
    results = []
    ctx = mp.get_context("forkserver")
    with ctx.Pool(workers or os.cpu_count() or 1) as pool:
        for opts in candidates:
            source = {"kind": "baseline", "name": "damage_rule", "options": opts}
            rows = recovery_rows(source, TUNE_ENV, seed_list, pool, cases, extra)
            summary = retained(rows)
            results.append({"options": opts, **summary})
            print(
                f"{opts}: median retained {summary['median_pair_retained_pct']:.1f} %, "
                f"{summary['cases_passed']}/{len(cases)} passed",
                flush=True,
            )
    best = max(results, key=lambda r: (r["median_pair_retained_pct"], r["cases_passed"]))
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "seeds": seed_list,
        "env_kwargs": TUNE_ENV,
        "chosen": best["options"],
        "candidates": results,
    }
    (out / "tune.json").write_text(json.dumps(doc, indent=1) + "\n")
    lines = [
        "# Damage rule tuning",
        "",
        f"Validation block `seeds.DAMAGE`, seeds {seed_list[0]} … {seed_list[-1]}; env "
        f"{TUNE_ENV}; the leg-failure protocol of `train.episodes`. Speed retained: mean "
        "share of the command held over the last 8 s, over the intact case's. A case passes "
        f"with at least {best['pass_needs']} of {episodes} seeds recovered.",
        "",
        "| gait | posture scale | four-leg gait | median retained, two legs lost | cases passed |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        o = r["options"]
        mark = " **(chosen)**" if r is best else ""
        lines.append(
            f"| {o['gait']} | {o['posture_scale']} | {o['four_leg']} | "
            f"{r['median_pair_retained_pct']:.1f} %{mark} | {r['cases_passed']}/{len(cases)} |"
        )
    (out / "tune.md").write_text("\n".join(lines) + "\n")
    manifest.finish(out)
    rule_path.write_text(
        json.dumps(
            {
                "options": best["options"],
                "tuned_by": "train.damage tune",
                "manifest": str(out / "manifest.json"),
            },
            indent=1,
        )
        + "\n"
    )
    return doc


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m train.damage", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("tune", help="tune the damage rule on the validation block seeds.DAMAGE")
    t.add_argument("--episodes", type=int, default=5, help="seeds per case (default 5)")
    t.add_argument(
        "--out", type=Path, default=Path("results/damage"), help="default results/damage"
    )
    t.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    t.add_argument(
        "--smoke",
        action="store_true",
        help=f"a tiny tuning (module doc): {SMOKE_CANDIDATES} candidates, one two-leg case, "
        f"{SMOKE_EPISODE_S:g} s episodes; the options go to OUT/{DAMAGE_RULE_PATH.name}, not "
        "to the package",
    )
    a = p.parse_args(argv)
    if a.cmd == "tune":
        tune(a.episodes, a.out, a.workers, a.smoke)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
