"""Compare a trained policy with every fixed CPG baseline on a fixed, seeded test set.

``python -m train.evaluate --run runs/NAME [--episodes 20] [--out DIR]``

Controllers: the run's policy (``--policy FILE`` evaluates an exported policy file through the
Rust core instead), the fixed-gait baselines (wave, tetrapod, rice, tripod) and the
speed-rule baseline. Scenarios: ``flat``, ``rough``, ``slope`` and ``leg_disabled`` (leg LM
limp), each on the run's env options. Episode ``i`` of every controller and scenario is reset
with seed ``SEED0 + i``, so all controllers meet the same commands on the same ground.

Per controller and scenario: mean return with a 95 % interval (t distribution), velocity
tracking RMSE (body-frame v_x, v_y against the command, every policy step), yaw-rate RMSE,
cost of transport (total mechanical energy / (m g · total distance)), falls, gait switches
per episode and gait use against commanded speed. Written to ``DIR/report.md``,
``DIR/metrics.json``, ``DIR/tracking.png``, ``DIR/gait_use.png``, ``DIR/cot.png`` and one
GIF per controller (``DIR/videos/``, first flat episode; headless with ``MUJOCO_GL=egl``).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.core import gait_names

ENV_ID = "HexapodCPG-v0"
SEED0 = 10_000
SCENARIOS: dict[str, dict[str, Any]] = {
    "flat": {},
    "rough": {"terrain": "rough"},
    "slope": {"terrain": "slope"},
    "leg_disabled": {"disabled_legs": [1]},
}
BASELINES = [*gait_names(), "speed_rule"]
#: Commanded-speed bins [m/s] for the gait-use table.
SPEED_BINS = (0.0, 0.03, 0.06, 0.09, 0.12, 0.1500001)
#: Two-sided 95 % quantiles of Student's t for n − 1 degrees of freedom (n ≥ 2).
T95 = {
    1: 12.706,
    2: 4.303,
    3: 3.182,
    4: 2.776,
    5: 2.571,
    6: 2.447,
    7: 2.365,
    8: 2.306,
    9: 2.262,
    10: 2.228,
    15: 2.131,
    19: 2.093,
    20: 2.086,
    29: 2.045,
    30: 2.042,
    50: 2.009,
}


def t95(dof: int) -> float:
    keys = sorted(k for k in T95 if k <= dof)
    return T95[keys[-1]] if keys else float("nan")


def _controller(name: str, env: Any, source: dict[str, Any]) -> Any:
    from train.warm_start import make_baseline

    if name != "policy":
        return make_baseline(name, env)
    if source.get("policy_file"):
        from train.export import RustPolicy

        return RustPolicy(source["policy_file"])
    import torch

    from train.runs import TrainedPolicy, load_run

    torch.set_num_threads(1)
    return TrainedPolicy(load_run(source["run"], source.get("which", "best"), ENV_ID))


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """Episodes of one controller in one scenario; the per-episode records."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv(**{**job["env_kwargs"], **SCENARIOS[job["scenario"]]})
    ctl = _controller(job["controller"], env, job["source"])
    episodes = []
    for i in range(job["episodes"]):
        obs, info = env.reset(seed=SEED0 + i)
        ret, fell, energy, switches = 0.0, False, 0.0, 0
        v_err, yaw_err, speeds, gaits = [], [], [], []
        last_gait = None
        done = False
        while not done:
            action, _ = ctl.predict(obs, deterministic=True)
            obs, r, term, trunc, info = env.step(action)
            ret += float(r)
            energy += float(info["energy"])
            cmd, vel = info["command"], info["velocity"]
            v_err.append(float(np.sum((vel[:2] - cmd[:2]) ** 2)))
            yaw_err.append(float((vel[2] - cmd[2]) ** 2))
            speeds.append(float(np.hypot(cmd[0], cmd[1])))
            gaits.append(info["gait"])
            switches += int(last_gait is not None and info["gait"] != last_gait)
            last_gait = info["gait"]
            fell = fell or bool(term)
            done = term or trunc
        episodes.append(
            {
                "return": ret,
                "fell": fell,
                "energy": energy,
                "distance": float(info["distance"]),
                "switches": switches,
                "v_sq_err": v_err,
                "yaw_sq_err": yaw_err,
                "speeds": speeds,
                "gaits": gaits,
            }
        )
    env.close()
    return {
        "controller": job["controller"],
        "scenario": job["scenario"],
        "mass": env.mass,
        "episodes": episodes,
    }


def summarise(res: dict[str, Any]) -> dict[str, Any]:
    eps = res["episodes"]
    returns = np.array([e["return"] for e in eps])
    n = len(returns)
    half = t95(n - 1) * returns.std(ddof=1) / math.sqrt(n) if n > 1 else float("nan")
    v = np.concatenate([e["v_sq_err"] for e in eps])
    y = np.concatenate([e["yaw_sq_err"] for e in eps])
    dist = sum(e["distance"] for e in eps)
    energy = sum(e["energy"] for e in eps)
    speeds = np.concatenate([e["speeds"] for e in eps])
    gaits = np.concatenate([e["gaits"] for e in eps])
    use = []
    for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True):
        sel = (speeds >= lo) & (speeds < hi)
        k = int(sel.sum())
        # None: no policy step was commanded at these speeds.
        use.append({g: float((gaits[sel] == g).sum() / k) if k else None for g in gait_names()})
    return {
        "episodes": n,
        "return_mean": float(returns.mean()),
        "return_ci95": float(half),
        "velocity_rmse": float(np.sqrt(v.mean())),
        "yaw_rmse": float(np.sqrt(y.mean())),
        "cost_of_transport": energy / (res["mass"] * 9.81 * dist) if dist > 0 else float("inf"),
        "falls": int(sum(e["fell"] for e in eps)),
        "switches_per_episode": float(np.mean([e["switches"] for e in eps])),
        "gait_use": use,
        "returns": returns.tolist(),
    }


def paired(summary: dict[str, Any], scenario: str) -> tuple[str, float, float] | None:
    """The policy's return minus the best baseline's, paired over the same seeds: the best
    baseline's name, the mean difference and its 95 % half-interval."""
    if "policy" not in summary:
        return None
    others = [c for c in summary if c != "policy"]
    if not others:
        return None
    best = max(others, key=lambda c: summary[c][scenario]["return_mean"])
    d = np.array(summary["policy"][scenario]["returns"]) - np.array(
        summary[best][scenario]["returns"]
    )
    half = t95(len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d)) if len(d) > 1 else float("nan")
    return best, float(d.mean()), float(half)


def _plots(
    out: Path, results: list[dict[str, Any]], summary: dict[str, Any], scenarios: list[str]
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    controllers = list(summary)
    # Tracking: achieved against commanded speed on flat ground (policy-step averages).
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for res in results:
        if res["scenario"] != scenarios[0]:
            continue
        vs = np.concatenate([e["speeds"] for e in res["episodes"]])
        err = np.sqrt(np.concatenate([e["v_sq_err"] for e in res["episodes"]]))
        bins = np.digitize(vs, SPEED_BINS[1:-1])
        centres = [(SPEED_BINS[k] + SPEED_BINS[k + 1]) / 2 for k in range(len(SPEED_BINS) - 1)]
        rms = [
            float(np.sqrt(np.mean(err[bins == k] ** 2))) if (bins == k).any() else np.nan
            for k in range(len(centres))
        ]
        ax.plot(centres, rms, marker="o", label=res["controller"])
    ax.set_xlabel("commanded speed [m/s]")
    ax.set_ylabel("velocity tracking RMSE [m/s]")
    ax.set_title(f"Tracking error against commanded speed ({scenarios[0]})")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "tracking.png", dpi=120)
    plt.close(fig)
    # Gait use against commanded speed, flat ground, policy and speed rule.
    shown = [c for c in ("policy", "speed_rule") if c in controllers]
    fig, axes = plt.subplots(1, len(shown), figsize=(5 * len(shown), 4), squeeze=False)
    labels = [
        f"{lo:.2f}–{min(hi, 0.15):.2f}"
        for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True)
    ]
    for ax, c in zip(axes[0], shown, strict=True):
        use = summary[c][scenarios[0]]["gait_use"]
        bottom = np.zeros(len(use))
        for g in gait_names():
            share = np.array([u[g] or 0.0 for u in use])
            ax.bar(labels, share, bottom=bottom, label=g)
            bottom += share
        ax.set_title(f"{c}: gait use ({scenarios[0]})")
        ax.set_xlabel("commanded speed [m/s]")
        ax.set_ylabel("share of policy steps")
        ax.tick_params(axis="x", labelsize=7)
    axes[0][-1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "gait_use.png", dpi=120)
    plt.close(fig)
    # Cost of transport per scenario.
    fig, ax = plt.subplots(figsize=(7, 4))
    width = 0.8 / len(controllers)
    for k, c in enumerate(controllers):
        vals = [summary[c][s]["cost_of_transport"] for s in scenarios]
        ax.bar(np.arange(len(scenarios)) + k * width, vals, width, label=c)
    ax.set_xticks(np.arange(len(scenarios)) + 0.4 - width / 2, scenarios)
    ax.set_ylabel("cost of transport")
    ax.set_title("Mechanical cost of transport")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "cot.png", dpi=120)
    plt.close(fig)


def video(job: dict[str, Any]) -> str:
    """A GIF of the first flat episode of one controller."""
    import imageio.v2 as imageio

    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv(
        render_mode="rgb_array",
        width=320,
        height=240,
        **{**job["env_kwargs"], "max_episode_s": job["seconds"]},
    )
    ctl = _controller(job["controller"], env, job["source"])
    obs, _ = env.reset(seed=SEED0)
    frames = [env.render()]
    done = False
    while not done:
        action, _ = ctl.predict(obs, deterministic=True)
        obs, _, term, trunc, _ = env.step(action)
        frames.append(env.render())
        done = term or trunc
    env.close()
    path = Path(job["out"]) / f"{job['controller']}.gif"
    imageio.mimsave(path, frames, duration=1000 * env.policy_dt, loop=0)
    return str(path)


def report(out: Path, summary: dict[str, Any], meta: dict[str, Any], scenarios: list[str]) -> str:
    lines = [
        "# Evaluation report",
        "",
        f"Policy: `{meta['policy']}`; env `{ENV_ID}` with {meta['env_kwargs'] or 'defaults'}; "
        f"{meta['episodes']} episodes per controller and scenario, seeds {SEED0} … "
        f"{SEED0 + meta['episodes'] - 1} (the same commands for every controller).",
        "",
        "Return: mean ± 95 % interval (t distribution). RMSE over every policy step. CoT: total "
        "mechanical energy / (m g · total distance). Switches: gait changes per episode.",
        "",
    ]
    for s in scenarios:
        best = max(summary, key=lambda c: summary[c][s]["return_mean"])
        lines += [
            f"## {s}",
            "",
            "| controller | return | velocity RMSE [m/s] | yaw-rate RMSE [rad/s] | CoT | falls "
            "| switches |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in summary:
            m = summary[c][s]
            name = f"**{c}**" if c == best else c
            lines.append(
                f"| {name} | {m['return_mean']:.1f} ± {m['return_ci95']:.1f} "
                f"| {m['velocity_rmse']:.4f} | {m['yaw_rmse']:.3f} "
                f"| {m['cost_of_transport']:.2f} | {m['falls']}/{m['episodes']} "
                f"| {m['switches_per_episode']:.1f} |"
            )
        diff = paired(summary, s)
        if diff is not None:
            lines += [
                "",
                f"Policy − best baseline ({diff[0]}), paired over the same seeds: "
                f"{diff[1]:+.1f} ± {diff[2]:.1f}.",
            ]
        lines.append("")
    lines += [f"## Gait use against commanded speed ({scenarios[0]})", ""]
    labels = [
        f"{lo:.2f}–{min(hi, 0.15):.2f}"
        for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True)
    ]
    lines += [
        "| controller | speed [m/s] | " + " | ".join(gait_names()) + " |",
        "|---|---|" + "---|" * len(gait_names()),
    ]
    for c in ("policy", "speed_rule"):
        if c not in summary:
            continue
        for label, use in zip(labels, summary[c][scenarios[0]]["gait_use"], strict=True):
            cells = ["–" if use[g] is None else f"{use[g]:.2f}" for g in gait_names()]
            lines.append(f"| {c} | {label} | " + " | ".join(cells) + " |")
    lines += ["", "![tracking](tracking.png)", "![gait use](gait_use.png)", "![CoT](cot.png)", ""]
    if meta.get("videos"):
        lines += [
            "Videos (first flat episode): "
            + ", ".join(f"[{Path(v).stem}](videos/{Path(v).name})" for v in meta["videos"]),
            "",
        ]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    return text


def evaluate(
    source: dict[str, Any],
    out: Path,
    episodes: int = 20,
    workers: int | None = None,
    videos: bool = True,
    video_seconds: float = 8.0,
    controllers: list[str] | None = None,
    scenarios: list[str] | None = None,
) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = dict(source.get("env_kwargs") or {})
    names = controllers or ["policy", *BASELINES]
    scen = scenarios or list(SCENARIOS)
    jobs = [
        {
            "controller": c,
            "scenario": s,
            "episodes": episodes,
            "env_kwargs": env_kwargs,
            "source": source,
        }
        for c in names
        for s in scen
    ]
    ctx = mp.get_context("forkserver")
    with ctx.Pool(workers or os.cpu_count() or 1) as pool:
        results = pool.map(run_job, jobs, chunksize=1)
        made: list[str] = []
        if videos:
            (out / "videos").mkdir(exist_ok=True)
            vjobs = [
                {
                    "controller": c,
                    "env_kwargs": env_kwargs,
                    "source": source,
                    "seconds": video_seconds,
                    "out": str(out / "videos"),
                }
                for c in names
            ]
            made = pool.map(video, vjobs, chunksize=1)
    summary: dict[str, Any] = {c: {} for c in names}
    for res in results:
        summary[res["controller"]][res["scenario"]] = summarise(res)
    meta = {
        "policy": source.get("policy_file") or source.get("run"),
        "env_kwargs": env_kwargs,
        "episodes": episodes,
        "videos": made,
    }
    _plots(out, results, summary, scen)
    report(out, summary, meta, scen)
    (out / "metrics.json").write_text(json.dumps({"meta": meta, "summary": summary}, indent=2))
    return summary


def main(argv: list[str] | None = None) -> int:
    from train.runs import RunError, load_run, read_config

    p = argparse.ArgumentParser(
        prog="python -m train.evaluate",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--run", type=Path, required=True, help="run folder written by train.train")
    p.add_argument("--which", default="best", choices=["best", "final"])
    p.add_argument("--policy", type=Path, help="evaluate this exported policy file instead")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--out", type=Path, help="report folder (default RUN/report)")
    p.add_argument("--workers", type=int, help="processes (default: the machine's cores)")
    p.add_argument("--no-video", action="store_true")
    p.add_argument("--scenarios", nargs="+", choices=list(SCENARIOS))
    p.add_argument("--controllers", nargs="+", choices=["policy", *BASELINES])
    a = p.parse_args(argv)
    if a.episodes < 2:
        p.error(f"--episodes = {a.episodes}: at least 2 (the interval needs a spread)")
    try:
        cfg = read_config(a.run)
        load_run(a.run, a.which, ENV_ID)  # fail here, with a clear message, not in a worker
    except RunError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    source = {
        "run": str(a.run),
        "which": a.which,
        "policy_file": str(a.policy) if a.policy else None,
        "env_kwargs": cfg["hyperparams"].get("env_kwargs") or {},
    }
    out = a.out or a.run / "report"
    evaluate(
        source,
        out,
        a.episodes,
        a.workers,
        not a.no_video,
        controllers=a.controllers,
        scenarios=a.scenarios,
    )
    print((out / "report.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
