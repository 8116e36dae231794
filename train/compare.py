"""Compare the trained policies of two reports of ``train.evaluate`` on the same test
episodes: what the first design gains over the second (e.g. the robust preset against its
ablation with the gait locked, ``robust_tripod``: what gait selection adds).

``python -m train.compare A/metrics.json B/metrics.json [--out compare.md]``

Per scenario and over the command grid: each design's mean over its runs of the velocity
RMSE, the yaw-rate RMSE, the cost of transport and the return, and the difference A − B with
a 95 % two-sample t-interval over the runs (each run's mean is one sample; Welch's degrees of
freedom, rounded down); the leg-failure cases passed per run. The reports must share their
test seeds (the same test block), or the comparison is refused.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from train.report import t95


def welch(a: list[float], b: list[float]) -> tuple[float, float]:
    """Mean of ``a`` − mean of ``b`` and its 95 % half-interval (Welch)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = float(x.mean() - y.mean())
    if len(x) < 2 or len(y) < 2:
        return d, float("nan")
    va, vb = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    se2 = va + vb
    if se2 == 0.0:
        return d, 0.0
    dof = se2**2 / (va**2 / (len(x) - 1) + vb**2 / (len(y) - 1))
    return d, t95(int(math.floor(dof))) * math.sqrt(se2)


def policies(rep: dict[str, Any]) -> list[str]:
    return [c for c in rep["summary"] if c.startswith("policy@")]


def compare(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Per-run samples and differences of the two reports' policies (module doc)."""
    if a["meta"]["seeds"] != b["meta"]["seeds"]:
        raise ValueError("the reports' test seeds differ: compare on the same test block")
    pa, pb = policies(a), policies(b)
    if not pa or not pb:
        raise ValueError("each report needs trained policies")
    out: dict[str, Any] = {"a": a["meta"]["runs"], "b": b["meta"]["runs"], "scenarios": {}}
    for s in a["scenarios"]:
        if s not in b["scenarios"]:
            continue
        row = {}
        for key in ("velocity_rmse", "yaw_rmse", "cost_of_transport", "return_mean"):
            xa = [a["summary"][p][s][key] for p in pa]
            xb = [b["summary"][p][s][key] for p in pb]
            d, h = welch(xa, xb)
            row[key] = {"a": float(np.mean(xa)), "b": float(np.mean(xb)), "diff": d, "ci95": h}
        out["scenarios"][s] = row
    if a.get("grid") and b.get("grid"):
        grid = {}
        for key in ("v", "yaw"):
            xa = [a["grid"]["table"][p]["all"][key] for p in pa]
            xb = [b["grid"]["table"][p]["all"][key] for p in pb]
            d, h = welch(xa, xb)
            grid[key] = {"a": float(np.mean(xa)), "b": float(np.mean(xb)), "diff": d, "ci95": h}
        out["grid"] = grid
    if a.get("recovery") and b.get("recovery"):
        need = a["recovery"]["need"]

        def passed(r: dict[str, Any], p: str) -> int:
            return sum(v >= need for v in r["recovery"]["table"][p].values())

        out["recovery"] = {"a": [passed(a, p) for p in pa], "b": [passed(b, p) for p in pb]}
        sa = a["recovery"].get("retained_summary", {})
        sb = b["recovery"].get("retained_summary", {})
        if all(p in sa for p in pa) and all(p in sb for p in pb):
            for key in ("median_pair_retained_pct", "median_neighbour_retained_pct"):
                xa = [sa[p][key] for p in pa]
                xb = [sb[p][key] for p in pb]
                d, h = welch(xa, xb)
                out["recovery"][key] = {
                    "a": float(np.mean(xa)),
                    "b": float(np.mean(xb)),
                    "diff": d,
                    "ci95": h,
                }
    return out


def markdown(c: dict[str, Any]) -> str:
    def cell(x: dict[str, float], digits: int) -> str:
        h = "" if not math.isfinite(x["ci95"]) else f" ± {x['ci95']:.{digits}f}"
        return f"{x['a']:.{digits}f} | {x['b']:.{digits}f} | {x['diff']:+.{digits}f}{h}"

    lines = [
        "# A against B",
        "",
        f"A: {', '.join(c['a'])}. B: {', '.join(c['b'])}. The same test episodes; means over "
        "runs, A − B with a 95 % Welch interval over the runs.",
        "",
    ]
    if "grid" in c:
        lines += [
            "| held-command grid | A | B | A − B |",
            "|---|---|---|---|",
            f"| velocity RMSE [m/s] | {cell(c['grid']['v'], 4)} |",
            f"| yaw-rate RMSE [rad/s] | {cell(c['grid']['yaw'], 4)} |",
            "",
        ]
    lines += [
        "| scenario | metric | A | B | A − B |",
        "|---|---|---|---|---|",
    ]
    names = {
        "velocity_rmse": ("velocity RMSE [m/s]", 4),
        "yaw_rmse": ("yaw-rate RMSE [rad/s]", 4),
        "cost_of_transport": ("cost of transport", 2),
        "return_mean": ("return", 1),
    }
    for s, row in c["scenarios"].items():
        for key, (label, digits) in names.items():
            lines.append(f"| {s} | {label} | {cell(row[key], digits)} |")
    if "recovery" in c:
        r = c["recovery"]
        lines += ["", f"Leg-failure cases passed per run: A {r['a']}, B {r['b']}."]
        rows = [
            ("median_pair_retained_pct", "median speed retained, two legs lost [%]"),
            (
                "median_neighbour_retained_pct",
                "median speed retained, two neighbouring legs lost [%]",
            ),
        ]
        if all(k in r for k, _ in rows):
            lines += ["", "| leg loss | A | B | A − B |", "|---|---|---|---|"]
            lines += [f"| {label} | {cell(r[k], 1)} |" for k, label in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m train.compare", description=__doc__)
    p.add_argument("a", type=Path, help="metrics.json of design A")
    p.add_argument("b", type=Path, help="metrics.json of design B")
    p.add_argument("--out", type=Path, help="markdown to write (and .json beside it)")
    a = p.parse_args(argv)
    try:
        c = compare(json.loads(a.a.read_text()), json.loads(a.b.read_text()))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = markdown(c)
    if a.out:
        a.out.write_text(text)
        a.out.with_suffix(".json").write_text(json.dumps(c, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
