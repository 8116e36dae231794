"""Kill a training at random moments, resume it, and check that nothing of the run is lost.

    .venv/bin/python -m train.soak_kill [--kills 20] [--seed 0] [--out results/soak_kill] [--smoke]

Each cycle trains a small PPO run (the quick preset at a tiny size, with a checkpoint every
256 env steps) in a subprocess and sends it SIGKILL at a random moment: within a second after
its k-th checkpoint appears (k drawn from 0 … 6, where 0 is the config file's appearance, so
that some kills land before any checkpoint, during the warm start or the first evaluation).
It then runs ``train.train --resume`` to the end and checks the folder
(:func:`run_problems`): every zip archive whole, every statistics file loadable, no partial
file left, the evaluation log strictly increasing, ``evaluation.json`` readable and the final
model loadable at the run's full number of env steps. Writes ``OUT/soak_kill.json`` and its
manifest (the producer ``soak_kill`` of ``results/producers.toml``). ``tests/test_train.py``
runs two cycles of it in the test command. ``--smoke`` (``--kills 1 --smoke``, the test
command's) trains ``SMOKE_STEPS`` env steps instead, k drawn from 0 … ``SMOKE_MAX_CHECKPOINT``.
"""

from __future__ import annotations

import argparse
import json
import pickle
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from train.config import TINY_SETS
from train.durable import PARTIAL_SUFFIX

ROOT = Path(__file__).resolve().parent.parent
#: The run each cycle trains and kills: 2048 env steps, a checkpoint and an evaluation every
#: 256 (about 10 s of training on one core).
TOTAL_STEPS = 2048
#: Its options but its length (``train_args``).
TINY_ARGS = [*TINY_SETS, "--no-progress"]


def train_args(total_steps: int) -> list[str]:
    """The options of the run each cycle trains, ``total_steps`` env steps long."""
    return ["--algo=ppo", "--preset=quick", "--seed=5", f"--timesteps={total_steps}", *TINY_ARGS]


#: The largest k of "the k-th checkpoint": the run writes TOTAL_STEPS / 256 = 8.
MAX_CHECKPOINT = 6
#: The smoke's run (``--smoke``): 512 env steps, two checkpoints, k at most 1 (the kill
#: lands before the run ends).
SMOKE_STEPS = 512
SMOKE_MAX_CHECKPOINT = 1
#: How long a cycle may take before it counts as hung (a generous bound, not a timing).
CYCLE_TIMEOUT_S = 900.0


def _train(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "train.train", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _event_file(run: Path, k: int) -> Path:
    if k == 0:
        return run / "config.yml"
    return run / "checkpoints" / f"model_{256 * k}_steps.zip"


def run_problems(run: Path, total_steps: int = TOTAL_STEPS) -> list[str]:
    """What is wrong with a finished run folder; empty when it is whole."""
    from train.runs import RunError, check_model_file, load_run, load_vecnormalize

    problems: list[str] = []
    for f in sorted(run.rglob("*")):
        if not f.is_file():
            continue
        if PARTIAL_SUFFIX in f.name:
            problems.append(f"{f}: a partial file left behind")
        elif f.suffix == ".zip":
            try:
                check_model_file(f)
            except RunError as e:
                problems.append(str(e))
        elif f.suffix == ".pkl":
            try:
                load_vecnormalize(f)
            except RunError as e:
                problems.append(str(e))
    try:
        ev = json.loads((run / "evaluation.json").read_text())
        steps = [e["timesteps"] for e in ev["evaluations"]]
        if steps != sorted(set(steps)) or not steps:
            problems.append(f"evaluation.json: evaluation steps {steps} not strictly increasing")
        d = np.load(run / "eval" / "evaluations.npz")
        if [int(t) for t in d["timesteps"]] != steps:
            problems.append("eval/evaluations.npz differs from evaluation.json")
    except (OSError, ValueError, KeyError) as e:
        problems.append(f"evaluation log not readable: {type(e).__name__}: {e}")
    try:
        n = int(load_run(run, "final").model.num_timesteps)
        if n != total_steps:
            problems.append(f"model.zip: {n} env steps, not {total_steps}")
        load_run(run, "best")
    except (RunError, pickle.UnpicklingError) as e:
        problems.append(str(e))
    return problems


def kill_and_resume(
    run: Path, k: int, delay_s: float, total_steps: int = TOTAL_STEPS
) -> dict[str, Any]:
    """Trains into ``run`` (a folder that does not exist yet) for ``total_steps``, SIGKILLs it
    ``delay_s`` after its k-th checkpoint (0: its config) appears, resumes it to the end and
    checks it. Returns the cycle's record."""
    deadline = time.monotonic() + CYCLE_TIMEOUT_S
    first = _train(f"--out={run}", "--overwrite", *train_args(total_steps))
    event = _event_file(run, k)
    killed = False
    while first.poll() is None and time.monotonic() < deadline:
        if event.exists():
            time.sleep(delay_s)  # the random moment of the kill, not a wait for an event
            first.send_signal(signal.SIGKILL)
            killed = True
            break
        time.sleep(0.01)
    first.communicate(timeout=max(deadline - time.monotonic(), 1.0))
    killed = killed and first.returncode == -signal.SIGKILL
    resumed = _train(f"--out={run}", "--resume", "--no-progress")
    out, _ = resumed.communicate(timeout=max(deadline - time.monotonic(), 1.0))
    problems = run_problems(run, total_steps) if resumed.returncode == 0 else [out[-2000:]]
    return {
        "k": k,
        "delay_s": round(delay_s, 3),
        "killed": killed,
        "resume_exit": resumed.returncode,
        "resume_said": [
            line for line in out.splitlines() if line.startswith(("resuming", "skipped", "removed"))
        ]
        + [line for line in out.splitlines() if "starting the run afresh" in line],
        "problems": problems,
    }


def soak(
    out_dir: Path,
    kills: int,
    seed: int,
    total_steps: int = TOTAL_STEPS,
    max_checkpoint: int = MAX_CHECKPOINT,
) -> dict[str, Any]:
    """``kills`` cycles of ``kill_and_resume`` in ``out_dir``, k and the delay drawn from
    ``seed``; their records and counts."""
    rng = random.Random(seed)
    cycles = []
    for i in range(kills):
        k, delay = rng.randint(0, max_checkpoint), rng.random()
        run = out_dir / f"run_{i}"  # a new folder: no file of an earlier cycle can stand in
        rec = kill_and_resume(run, k, delay, total_steps)
        shutil.rmtree(run, ignore_errors=True)
        cycles.append(rec)
        print(json.dumps({"cycle": i, **rec}), flush=True)
    return {
        "kills": kills,
        "seed": seed,
        "killed": sum(c["killed"] for c in cycles),
        "resumed_and_whole": sum(c["resume_exit"] == 0 and not c["problems"] for c in cycles),
        "cycles": cycles,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m train.soak_kill", description=__doc__)
    p.add_argument("--kills", type=int, default=20, help="kill-and-resume cycles (default 20)")
    p.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    p.add_argument(
        "--out", type=Path, default=ROOT / "results" / "soak_kill", help="default results/soak_kill"
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help=f"runs of {SMOKE_STEPS} env steps, killed after checkpoint k <= "
        f"{SMOKE_MAX_CHECKPOINT} (module doc)",
    )
    a = p.parse_args(argv)
    from hexapod_env.manifest import Manifest

    m = Manifest.start(seeds=[a.seed], producer="soak_kill")
    size = (SMOKE_STEPS, SMOKE_MAX_CHECKPOINT) if a.smoke else (TOTAL_STEPS, MAX_CHECKPOINT)
    with tempfile.TemporaryDirectory(prefix="hexapod-soak-kill-") as work:
        result = soak(Path(work), a.kills, a.seed, *size)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "soak_kill.json").write_text(json.dumps(result, indent=2) + "\n")
    m.finish(a.out)
    print(f"{result['resumed_and_whole']} of {a.kills} killed runs resumed whole")
    return 0 if result["resumed_and_whole"] == a.kills else 1


if __name__ == "__main__":
    sys.exit(main())
