"""Does a main job reproduce the committed quick preset? Compares a run folder of
``bash scripts/main.sh`` (the quick preset's seed 0, reported on test block 4) with the
committed ``results/quick_preset``: the training's warm start and evaluations, and every
metric of the report's rows the two share (the policy's, the warm start's and the
baselines', per scenario), value for value.

    .venv/bin/python scripts/reproduction.py [--run out/runs/ppo_quick_s0]
        [--out results/reproduction]
    .venv/bin/python scripts/reproduction.py --smoke --out DIR

Writes ``OUT/reproduction.json`` (the counts of equal values, the largest difference of the
others, the two commits) and ``OUT/manifest.json``. ``--smoke`` trains nothing: it compares
a copy of the committed run's files (``OUT/smoke_run/ppo_quick_s0``) with the committed
quick preset, and exits 1 unless every value is equal.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
from hexapod_env.manifest import Manifest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "results" / "quick_preset"


def _leaves(x: Any, path: str = "") -> dict[str, Any]:
    """Every number (or list of numbers) of a nested dict, by dotted path."""
    if isinstance(x, dict):
        out: dict[str, Any] = {}
        for k, v in x.items():
            out |= _leaves(v, f"{path}.{k}" if path else str(k))
        return out
    return {path: x}


def _difference(a: Any, b: Any) -> float:
    """The largest absolute difference of two equal-shaped values (inf if not comparable)."""
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return max((_difference(x, y) for x, y in zip(a, b, strict=True)), default=0.0)
    if isinstance(a, int | float) and isinstance(b, int | float):
        return abs(float(a) - float(b))
    return 0.0 if a == b else float("inf")


def compare(run: Path) -> dict[str, Any]:
    ev = json.loads((run / "evaluation.json").read_text())
    ref = json.loads((COMMITTED / "runs" / run.name / "evaluation.json").read_text())
    mine = json.loads((run / "report" / "metrics.json").read_text())["summary"]
    theirs = json.loads((COMMITTED / "metrics.json").read_text())["summary"]
    a, b = {}, {}
    for label in sorted(set(mine) & set(theirs)):
        for scenario in sorted(set(mine[label]) & set(theirs[label])):
            for k, v in _leaves(mine[label][scenario]).items():
                other = _leaves(theirs[label][scenario]).get(k)
                if other is not None:
                    a[f"{label}/{scenario}/{k}"], b[f"{label}/{scenario}/{k}"] = v, other
    unequal = {k: _difference(a[k], b[k]) for k in a if a[k] != b[k]}
    train_keys = ("warm_start", "evaluations", "best", "timesteps")
    return {
        "run": run.name,
        "run_commit": ev.get("commit"),
        "committed_commit": ref.get("commit"),
        "training_equal": {k: ev.get(k) == ref.get(k) for k in train_keys},
        "report_labels": sorted(set(mine) & set(theirs)),
        "report_values": len(a),
        "report_values_equal": len(a) - len(unequal),
        "largest_difference": max(unequal.values(), default=0.0),
        "unequal": sorted(unequal)[:20],
    }


def committed_copy(folder: Path, name: str = "ppo_quick_s0") -> Path:
    """A run folder under ``folder`` holding the committed run ``name``'s evaluation and
    the committed report's metrics: what a perfect reproduction writes."""
    run = folder / name
    (run / "report").mkdir(parents=True, exist_ok=True)
    shutil.copy(COMMITTED / "runs" / name / "evaluation.json", run / "evaluation.json")
    shutil.copy(COMMITTED / "metrics.json", run / "report" / "metrics.json")
    return run


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--run",
        type=Path,
        default=ROOT / "out" / "runs" / "ppo_quick_s0",
        help="the main job's run folder, with its report/ (default out/runs/ppo_quick_s0)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results" / "reproduction",
        help="output folder: reproduction.json, manifest.json (default results/reproduction)",
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help="compare a copy of the committed run with the committed preset (module doc)",
    )
    a = p.parse_args()
    man = Manifest.start(
        seeds=[0], sources=["results/quick_preset/**/*.json"], producer="reproduction"
    )
    run = committed_copy(a.out / "smoke_run") if a.smoke else a.run
    for need in (run / "evaluation.json", run / "report" / "metrics.json"):
        if not need.is_file():
            p.error(f"{need} does not exist: run bash scripts/main.sh first (module doc)")
    doc = compare(run)
    if a.smoke:
        doc["smoke"] = True
    man.publish(a.out, "reproduction", doc)
    print(json.dumps(doc, indent=2))
    perfect = all(doc["training_equal"].values()) and (
        doc["report_values"] > 0 and doc["report_values_equal"] == doc["report_values"]
    )
    if a.smoke and not perfect:
        print("error: the committed run differs from itself", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
