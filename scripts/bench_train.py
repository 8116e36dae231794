"""Training throughput: what a preset's training spends its wall time on, against what the
env alone steps, in one run on one machine.

    .venv/bin/python scripts/bench_train.py [--preset quick] [--timesteps N] [--rounds 5]
        [--steps 400] [--set KEY=VALUE ...] [--out results/bench_train]
    .venv/bin/python scripts/bench_train.py --smoke --out DIR   # every step, tiny

1. Env only, at the preset's ``n_envs`` and ``env_kwargs``: the native vector env
   (``HexapodCPGVectorEnv``) and the stack training steps (the SB3 adapter of
   ``train/vec_env.py`` under ``VecNormalize``), each under uniform random actions from a
   fixed stream, ``--rounds`` blocks of ``--steps`` vector steps, alternating, median
   env steps per second.
2. The preset's training (``python -m train.train``, seed 0, ``--timesteps`` if given, else
   the preset's budget, and ``--set`` overrides of its hyperparameters, as
   ``train.train --set`` takes them; the env-only step uses them too) in a fresh process,
   its wall time split by phase (``evaluation.json``'s ``phases_s``: set-up, warm start,
   collection, PPO updates, evaluations, checkpoints, final saves).
3. The ratios: the training's env steps per second of its whole wall time, of ``model.learn``
   alone and of collection alone, each over the env-only rate.

Writes ``OUT/bench_train.json``, ``OUT/bench_train.md`` and ``OUT/manifest.json``. A
benchmark, not a test: run it alone on the machine. ``--smoke`` runs every step at a tiny
size, to check that they still run: one env-only round of 5 vector steps, and a training of
256 env steps with the overrides of ``SMOKE`` (a warm start of 64 steps, one epoch,
evaluations of one 2 s episode); its figures mean nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
from hexapod_env.manifest import Manifest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The training's phases, in the order of the table.
PHASES = ("setup", "warm_start", "collect", "update", "eval", "checkpoint", "final")
#: A smoke run's overrides of the preset (``train.train --set``), on top of its 256 env steps.
SMOKE = [
    "--set=n_steps=64",
    "--set=batch_size=64",
    "--set=n_epochs=1",
    "--set=warm_start.steps=64",
    "--set=warm_start.epochs=1",
    "--set=eval_freq=128",
    "--set=eval_episodes=1",
    "--set=checkpoint_freq=128",
    "--set=env_kwargs.max_episode_s=2.0",
]


def preset_config(preset: str, sets: list[str] | None = None) -> dict[str, Any]:
    """The preset's resolved hyperparameters (``train.config.resolve``), with the overrides
    of ``--set KEY=YAML`` items ``sets``."""
    from train.config import cli_overrides, resolve

    overrides = cli_overrides([x.removeprefix("--set=") for x in sets or []], None)
    return resolve("ppo", "HexapodCPG-v0", preset, 0, overrides or None)["hyperparams"]


def env_only(hp: dict[str, Any], rounds: int, steps: int) -> dict[str, Any]:
    """Median env steps per second of the native vector env and of the training's stack."""
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.envs.vector_env import HexapodCPGVectorEnv
    from train.train import _vec

    n = int(hp["n_envs"])
    kwargs = dict(hp.get("env_kwargs") or {})
    native = HexapodCPGVectorEnv(num_envs=n, **kwargs)
    native.reset(seed=0)
    # The training's envs exactly: train.train's _vec (the SB3 adapter for more than one env)
    # under VecNormalize.
    stack = VecNormalize(_vec("HexapodCPG-v0", kwargs, n, 0), **dict(hp.get("normalize") or {}))
    stack.reset()
    shape = native.action_space.shape
    rng = np.random.default_rng(0)

    def block_native() -> float:
        t = time.perf_counter()
        for _ in range(steps):
            native.step(rng.uniform(-1.0, 1.0, shape))
        return steps * n / (time.perf_counter() - t)

    def block_stack() -> float:
        t = time.perf_counter()
        for _ in range(steps):
            stack.step(rng.uniform(-1.0, 1.0, (n, *stack.action_space.shape)).astype(np.float32))
        return steps * n / (time.perf_counter() - t)

    block_native(), block_stack()  # warm-up
    a, b = [], []
    for _ in range(rounds):
        a.append(block_native())
        b.append(block_stack())
    native.close()
    stack.close()
    return {
        "n_envs": n,
        "env_kwargs": kwargs,
        "native_steps_per_s": statistics.median(a),
        "stack_steps_per_s": statistics.median(b),
        "native_rounds": [round(x, 1) for x in a],
        "stack_rounds": [round(x, 1) for x in b],
    }


def training(preset: str, timesteps: int | None, sets: list[str] | None = None) -> dict[str, Any]:
    """The preset's training in a fresh process (with the ``--set`` items ``sets``); its
    evaluation.json's timings."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [
            sys.executable,
            "-m",
            "train.train",
            "--algo",
            "ppo",
            "--preset",
            preset,
            "--seed",
            "0",
            "--out",
            str(out),
            "--no-progress",
        ]
        if timesteps is not None:
            cmd += ["--timesteps", str(timesteps)]
        cmd += sets or []
        t = time.monotonic()
        subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        wall = time.monotonic() - t
        ev = json.loads((out / "evaluation.json").read_text())
    return {
        # The run folder is a temporary one: RUN.
        "command": [*cmd[1 : cmd.index("--out") + 1], "RUN", *cmd[cmd.index("--out") + 2 :]],
        "timesteps": int(ev["timesteps"]),
        "process_wall_s": round(wall, 1),
        "phases_s": ev["phases_s"],
        # What it learnt, to compare with another training of the same preset and seed.
        "warm_start": ev["warm_start"],
        "evaluations": [round(e["mean_return"], 6) for e in ev["evaluations"]],
    }


def summarise(env: dict[str, Any], train: dict[str, Any]) -> dict[str, Any]:
    ph, steps = train["phases_s"], train["timesteps"]
    total = sum(ph.values())
    learn = ph["collect"] + ph["update"] + ph["eval"] + ph["checkpoint"]
    rate = {
        "end_to_end": steps / total,
        "learn": steps / learn,
        "collect": steps / ph["collect"],
    }
    return {
        "total_s": round(total, 1),
        "steps_per_s": {k: round(v, 1) for k, v in rate.items()},
        "over_native": {k: round(v / env["native_steps_per_s"], 3) for k, v in rate.items()},
        "over_stack": {k: round(v / env["stack_steps_per_s"], 3) for k, v in rate.items()},
        "share": {k: round(v / total, 3) for k, v in ph.items()},
    }


def markdown(doc: dict[str, Any]) -> str:
    env, train, s = doc["env_only"], doc["training"], doc["summary"]
    lines = [
        f"# Training throughput: the `{doc['preset']}` preset"
        + (f" with {', '.join(doc['overrides'])}" if doc.get("overrides") else ""),
        "",
        f"`{' '.join(doc['command'])}` at commit `{doc['commit']}` on {doc['cores']} cores "
        f"(load average {doc['load_start']} at the start, {doc['load_end']} at the end). "
        f"Training: {train['timesteps']} env steps, `n_envs` {env['n_envs']}, env keywords "
        f"{env['env_kwargs'] or 'none'}.",
        "",
        "| env only | env steps/s |",
        "|---|---|",
        f"| native vector env | {env['native_steps_per_s']:.0f} |",
        f"| the training's stack (SB3 adapter, VecNormalize) | {env['stack_steps_per_s']:.0f} |",
        "",
        "| training phase | wall time [s] | share |",
        "|---|---|---|",
    ]
    for k in PHASES:
        lines.append(f"| {k} | {train['phases_s'][k]:.1f} | {100 * s['share'][k]:.1f} % |")
    lines += [
        f"| total | {s['total_s']:.1f} | 100 % |",
        "",
        "| training rate | env steps/s | over the native env | over the stack |",
        "|---|---|---|---|",
    ]
    for k, label in (
        ("end_to_end", "whole training"),
        ("learn", "model.learn (collection, updates, evaluations, checkpoints)"),
        ("collect", "collection alone"),
    ):
        lines.append(
            f"| {label} | {s['steps_per_s'][k]:.0f} | {s['over_native'][k]:.3f} | "
            f"{s['over_stack'][k]:.3f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--preset", default="quick", help="a preset of train/hyperparams/ppo.yml")
    p.add_argument("--timesteps", type=int, help="the training's budget (default: the preset's)")
    p.add_argument("--rounds", type=int, default=5, help="env-only rounds (default 5)")
    p.add_argument(
        "--steps", type=int, default=400, help="vector steps per env-only block (default 400)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results" / "bench_train",
        help="output folder: bench_train.json, bench_train.md, manifest.json "
        "(default results/bench_train)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a hyperparameter of the preset (train.train --set), e.g. n_envs=16",
    )
    p.add_argument(
        "--smoke",
        action="store_true",
        help="every step at a tiny size (module doc); sets --rounds 1 --steps 5 --timesteps 256",
    )
    a = p.parse_args()
    sets = [*(SMOKE if a.smoke else []), *(f"--set={x}" for x in a.set)]
    if a.smoke:
        a.rounds, a.steps, a.timesteps = 1, 5, 256
    if a.rounds < 1 or a.steps < 1:
        p.error(f"--rounds = {a.rounds}, --steps = {a.steps}: each must be at least 1")
    man = Manifest.start(seeds=[0], producer="bench_train")
    hp = preset_config(a.preset, sets)
    env = env_only(hp, a.rounds, a.steps)
    train = training(a.preset, a.timesteps, sets)
    doc = {
        "preset": a.preset,
        "overrides": a.set,
        "command": ["python", "scripts/bench_train.py", *sys.argv[1:]],
        "commit": man.commit,
        "cores": man.machine["cores"],
        "env_only": env,
        "training": train,
        "summary": summarise(env, train),
    }
    if a.smoke:
        doc["smoke"] = True
    man.finish(a.out)
    doc["load_start"], doc["load_end"] = man.load_start, man.load_end
    (a.out / "bench_train.json").write_text(json.dumps(doc, indent=2) + "\n")
    (a.out / "bench_train.md").write_text(markdown(doc))
    print(markdown(doc))


if __name__ == "__main__":
    main()
