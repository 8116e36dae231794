"""How many envs should the quick preset step? Learning per wall-clock second of the quick
preset on 2 envs (2048 steps each per update) against the same preset on 16 envs (256 steps
each: the same 4096 samples per update), 180 000 env steps, three training seeds each, one
training at a time on the machine.

    .venv/bin/python scripts/n_envs_study.py [--seeds 0 1 2] [--out results/n_envs_study]
    .venv/bin/python scripts/n_envs_study.py --smoke --out DIR

Each training is ``python -m train.train --preset quick --seed S`` with the configuration's
``--set`` overrides, in a temporary folder. Its ``evaluation.json`` gives the evaluations
during training (the mean return of the same ten episodes on the validation block
``seeds.EVAL_DURING_TRAINING``, every 20 000 env steps, the warm start first), its wall time
and its phases. Per configuration the study reports, over the seeds: the wall time, the
env steps per second, the best and the last evaluation, and the evaluations at equal env
steps, so that learning per sample and per second can be read apart. No test seed is used.

Writes ``OUT/n_envs_study.json``, ``OUT/n_envs_study.md`` and ``OUT/manifest.json``.
``--smoke`` trains one rollout per configuration (4096 env steps: the configurations set
``n_steps``) with seed 0 only, and a tiny warm start and evaluation; its figures mean nothing.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from bench_train import SMOKE as BENCH_TRAIN_SMOKE  # noqa: E402  (scripts/bench_train.py)

from hexapod_env.manifest import Manifest  # noqa: E402

#: The configurations: a name and its overrides of the quick preset (each names all three,
#: so the study does not move with the preset; 180 000 env steps, the preset's budget when
#: it ran on 2 envs).
CONFIGS = {
    "2 envs × 2048 steps": ["n_envs=2", "n_steps=2048", "total_timesteps=180000"],
    "16 envs × 256 steps": ["n_envs=16", "n_steps=256", "total_timesteps=180000"],
}
#: The smoke's overrides: bench_train's (a tiny warm start and evaluation).
SMOKE = [x.removeprefix("--set=") for x in BENCH_TRAIN_SMOKE]


def train_once(sets: list[str], seed: int, timesteps: int | None) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable,
            "-m",
            "train.train",
            "--preset",
            "quick",
            "--seed",
            str(seed),
            "--out",
            str(Path(tmp) / "run"),
            "--no-progress",
            *(f"--set={x}" for x in sets),
        ]
        if timesteps is not None:
            cmd += ["--timesteps", str(timesteps)]
        subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        ev = json.loads((Path(tmp) / "run" / "evaluation.json").read_text())
    evals = [(int(e["timesteps"]), float(e["mean_return"])) for e in ev["evaluations"]]
    return {
        "seed": seed,
        "timesteps": int(ev["timesteps"]),
        "wall_time_s": float(ev["wall_time_s"]),
        "phases_s": ev["phases_s"],
        "evaluations": evals,
        "best_return": max(r for _, r in evals),
        "last_return": evals[-1][1],
    }


def spread(xs: list[float]) -> dict[str, float]:
    return {"mean": float(np.mean(xs)), "min": float(np.min(xs)), "max": float(np.max(xs))}


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "wall_time_s": spread([r["wall_time_s"] for r in runs]),
        "steps_per_s": spread([r["timesteps"] / r["wall_time_s"] for r in runs]),
        "best_return": spread([r["best_return"] for r in runs]),
        "last_return": spread([r["last_return"] for r in runs]),
    }


def markdown(doc: dict[str, Any]) -> str:
    lines = [
        "# The quick preset on 2 and on 16 envs",
        "",
        f"`{doc['command']}`: each configuration trained with seeds {doc['seeds']}, one "
        "training at a time (module doc of `scripts/n_envs_study.py`). Returns are the mean "
        "return of the evaluation during training (ten validation episodes); mean [min, max] "
        "over the seeds.",
        "",
        "| configuration | wall time [s] | env steps/s | best evaluation | last evaluation |",
        "|---|---|---|---|---|",
    ]

    def f(s: dict[str, float], fmt: str) -> str:
        return f"{s['mean']:{fmt}} [{s['min']:{fmt}}, {s['max']:{fmt}}]"

    for name, c in doc["configs"].items():
        s = c["summary"]
        lines.append(
            f"| {name} | {f(s['wall_time_s'], '.0f')} | {f(s['steps_per_s'], '.0f')} | "
            f"{f(s['best_return'], '.1f')} | {f(s['last_return'], '.1f')} |"
        )
    lines += ["", "Evaluations at equal env steps (mean over the seeds):", ""]
    names = list(doc["configs"])
    lines += ["| env steps | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    steps = sorted(
        {t for c in doc["configs"].values() for r in c["runs"] for t, _ in r["evaluations"]}
    )
    for t in steps:
        cells = []
        for name in names:
            xs = [
                r for run in doc["configs"][name]["runs"] for s, r in run["evaluations"] if s == t
            ]
            cells.append(f"{np.mean(xs):.1f}" if len(xs) == len(doc["seeds"]) else "")
        if all(cells):
            lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--out", type=Path, default=ROOT / "results" / "n_envs_study")
    p.add_argument("--smoke", action="store_true", help="one rollout per configuration, seed 0")
    a = p.parse_args(argv)
    seeds = [0] if a.smoke else a.seeds
    manifest = Manifest.start(seeds, producer="n_envs_study")
    configs: dict[str, Any] = {}
    for name, sets in CONFIGS.items():
        full = [*(SMOKE if a.smoke else []), *sets]
        runs = [train_once(full, s, 256 if a.smoke else None) for s in seeds]
        configs[name] = {"overrides": sets, "runs": runs, "summary": summarise(runs)}
    command = " ".join([".venv/bin/python", "scripts/n_envs_study.py", *sys.argv[1:]])
    doc = {"command": command, "seeds": seeds, "configs": configs}
    text = markdown(doc)
    manifest.publish(a.out, "n_envs_study", doc, text, indent=1)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
