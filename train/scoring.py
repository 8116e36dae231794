"""The numbers of ``train.evaluate``'s report from its jobs' results: the summaries per
controller and scenario, the policy over runs, the best baseline and the paired differences
(``collect``), the command-grid tracking table and the leg-failure recovery table."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from train import report
from train.episodes import (
    GRID_EPISODE_S,
    GRID_SETTLE_S,
    RECOVERY_PROTOCOL,
    RECOVERY_SHARE,
    RECOVERY_WINDOW_S,
)
from train.protocol import CALIBRATED, CLOSED_LOOP, GRID_DIRECTIONS, RECOVERY_PASS


def json_default(x: Any) -> Any:
    """``json.dumps``'s ``default`` for the report: numpy scalars and tuples."""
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
        "best_closed_loop": {},
        "paired": {},
        "gait_use": {},
    }
    closed = [c for c in CLOSED_LOOP if c in summary and summary[c]]
    for s in scen:
        best = max(CALIBRATED, key=lambda c: summary[c][s]["return_mean"])
        rep["best"][s] = best
        # The closed-loop baseline that tracks best on these test episodes (a comparison
        # that can only favour the baseline).
        best_cl = min(closed, key=lambda c: summary[c][s]["velocity_rmse"]) if closed else None
        rep["best_closed_loop"][s] = best_cl
        if policies:
            rep["policy"][s] = report.across_runs([summary[p][s] for p in policies])
            runs = [summary[p][s]["returns"] for p in policies]
            rep["paired"][s] = {
                "best": report.paired(runs, summary[best][s]["returns"]),
                "oracle": report.paired(runs, summary[oracle[s]["gait"]][s]["returns"]),
            }
            if best_cl is not None:
                track = [summary[p][s]["episode_velocity_rmse"] for p in policies]
                rep["paired"][s]["closed_loop_return"] = report.paired(
                    runs, summary[best_cl][s]["returns"]
                )
                rep["paired"][s]["closed_loop_velocity_rmse"] = report.paired(
                    track, summary[best_cl][s]["episode_velocity_rmse"]
                )
            pooled = {
                "mass": by_scenario[(policies[0], s)]["mass"],
                "policy_dt_s": by_scenario[(policies[0], s)]["policy_dt_s"],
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


#: The recovery rows' name of the case with every leg working.
INTACT_CASE = "none"


def recovery_table(
    results: list[dict[str, Any]],
    cases: list[tuple[int, ...]],
    case_names: dict[tuple[int, ...], str],
    n_seeds: int,
    key: str,
    extra: dict[str, Any],
) -> dict[str, Any]:
    """Seeds recovered per case and controller (``train.episodes.recovered``), and with the
    intact case's rows (``INTACT_CASE``) the speed retained per case: the mean share of the
    command held over the case's seeds divided by that of the intact case, in percent, with
    its median over the two-leg cases and over the neighbouring two-leg cases."""
    table: dict[str, dict[str, int]] = {}
    rows: dict[str, list[dict[str, Any]]] = {}
    for res in results:
        if res["kind"] != "recovery":
            continue
        t = table.setdefault(res["label"], {case_names[c]: 0 for c in cases})
        for r in res["rows"]:
            if r["case"] in t:
                t[r["case"]] += int(r["recovered"])
        rows.setdefault(res["label"], []).extend(res["rows"])
    retained: dict[str, dict[str, float]] = {}
    summary: dict[str, dict[str, float]] = {}
    pairs = [case_names[c] for c in cases if len(c) == 2]
    neighbours = [case_names[c] for c in cases if len(c) == 2 and (c[1] - c[0]) % 6 in (1, 5)]
    for label, rs in rows.items():
        share: dict[str, list[float]] = {}
        for r in rs:
            share.setdefault(r["case"], []).append(float(r["share"]))
        intact = float(np.mean(share[INTACT_CASE])) if INTACT_CASE in share else 0.0
        if intact <= 0:  # a controller that does not walk intact keeps no share of it
            continue
        retained[label] = {
            case_names[c]: 100.0 * float(np.mean(share[case_names[c]])) / intact
            for c in cases
            if case_names[c] in share
        }
        got = retained[label]
        summary[label] = {
            "intact_share": intact,
            "median_pair_retained_pct": float(np.median([got[c] for c in pairs if c in got]))
            if pairs
            else float("nan"),
            "median_neighbour_retained_pct": float(
                np.median([got[c] for c in neighbours if c in got])
            )
            if neighbours
            else float("nan"),
        }
    return {
        "retained": retained,
        "retained_summary": summary,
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
