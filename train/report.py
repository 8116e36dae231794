"""Statistics, tables and plots of ``train.evaluate``'s report, across several runs.

Intervals: a controller's mean return in one scenario carries a 95 % t-interval over its
episodes; a trained policy over several training seeds (run folders) carries the
t-interval over the per-run means (the seed is the unit, not the episode). A paired
difference (policy − a baseline) is taken per run over the same test episodes, and the
interval is again over the runs; with a single run it falls back to the interval over the
paired episodes and says so.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hexapod_env.core import gait_names

#: Commanded-speed bins [m/s] for gait use and cost of transport (the last is open).
SPEED_BINS = (0.0, 0.03, 0.06, 0.09, 0.12, 0.15, 0.2, math.inf)
#: Two-sided 95 % quantiles of Student's t for the degrees of freedom (n − 1).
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
    100: 1.984,
}


def t95(dof: int) -> float:
    """The 95 % quantile for ``dof`` (the nearest tabulated dof at or below: conservative)."""
    keys = sorted(k for k in T95 if k <= dof)
    return T95[keys[-1]] if keys else float("nan")


def interval(x: Any) -> tuple[float, float]:
    """Mean and 95 % t half-interval of a sample (nan half-width for fewer than 2)."""
    a = np.asarray(x, dtype=np.float64)
    if len(a) < 2:
        return (float(a.mean()) if len(a) else float("nan")), float("nan")
    return float(a.mean()), t95(len(a) - 1) * float(a.std(ddof=1)) / math.sqrt(len(a))


def bin_labels() -> list[str]:
    return [
        f"{lo:.2f}–{hi:.2f}" if math.isfinite(hi) else f"≥ {lo:.2f}"
        for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True)
    ]


def summarise(res: dict[str, Any]) -> dict[str, Any]:
    """One controller in one scenario, over its episodes."""
    eps = res["episodes"]
    returns = np.array([e["return"] for e in eps])
    mean, half = interval(returns)
    v = np.concatenate([e["v_sq_err"] for e in eps])
    y = np.concatenate([e["yaw_sq_err"] for e in eps])
    dist = sum(e["distance"] for e in eps)
    energy = sum(e["energy"] for e in eps)
    speeds = np.concatenate([e["speeds"] for e in eps])
    reached = np.concatenate([e["reached"] for e in eps])
    step_energy = np.concatenate([e["step_energy"] for e in eps])
    gaits = np.concatenate([e["gaits"] for e in eps])
    use, cot = [], []
    weight = res["mass"] * 9.81
    for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True):
        sel = (speeds >= lo) & (speeds < hi)
        k = int(sel.sum())
        # None: no policy step was commanded at these speeds.
        use.append({g: float((gaits[sel] == g).sum() / k) if k else None for g in gait_names()})
        path = float(reached[sel].sum()) * res["policy_dt_s"]
        cot.append(float(step_energy[sel].sum()) / (weight * path) if k and path > 0 else None)
    return {
        "episodes": len(returns),
        "return_mean": mean,
        "return_ci95": half,
        "velocity_rmse": float(np.sqrt(v.mean())),
        "yaw_rmse": float(np.sqrt(y.mean())),
        "velocity_rmse_pct": 100.0 * float(np.sqrt(v.mean() / max((speeds**2).mean(), 1e-12))),
        "episode_velocity_rmse": [float(np.sqrt(np.mean(e["v_sq_err"]))) for e in eps],
        "cost_of_transport": energy / (weight * dist) if dist > 0 else float("inf"),
        "cot_by_speed": cot,
        "falls": int(sum(e["fell"] for e in eps)),
        "switches_per_episode": float(np.mean([e["switches"] for e in eps])),
        "gait_use": use,
        "returns": returns.tolist(),
    }


def across_runs(per_run: list[dict[str, Any]]) -> dict[str, Any]:
    """A trained controller over its runs: mean ± interval of the per-run means of return,
    velocity and yaw RMSE, CoT, fall rate."""
    out: dict[str, Any] = {"runs": len(per_run)}
    for key in ("return_mean", "velocity_rmse", "yaw_rmse", "cost_of_transport"):
        out[key], out[key + "_ci95"] = interval([m[key] for m in per_run])
    out["fall_rate"] = float(sum(m["falls"] for m in per_run) / sum(m["episodes"] for m in per_run))
    return out


def paired(policy_runs: list[list[float]], baseline: list[float]) -> dict[str, Any]:
    """Policy − baseline over the same episodes: per run the mean difference, then the
    interval over the runs (over the episodes with one run)."""
    b = np.asarray(baseline)
    diffs = [np.asarray(p) - b for p in policy_runs]
    if len(diffs) >= 2:
        mean, half = interval([d.mean() for d in diffs])
        unit = "runs"
    else:
        mean, half = interval(diffs[0])
        unit = "episodes (one run)"
    return {"mean": mean, "ci95": half, "over": unit, "per_run": [float(d.mean()) for d in diffs]}


def fmt(mean: float, half: float, digits: int = 1) -> str:
    if not math.isfinite(half):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {half:.{digits}f}"


def _cell(x: float | None, digits: int = 2) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _pct(rmse: float, rms_command: float) -> str:
    return f"{100.0 * rmse / rms_command:.0f} %" if rms_command > 0 else "–"


def tracking(rep: dict[str, Any]) -> list[str]:
    """The report's first section: velocity and yaw-rate tracking over the command grid and
    in each scenario, absolute and as a % of the command, falls; then the policy against the
    closed-loop baseline."""
    summ, scen = rep["summary"], rep["scenarios"]
    lines = ["## Tracking", ""]
    policies = [c for c in summ if c.startswith("policy@")]
    if rep.get("grid"):
        g = rep["grid"]
        cells = next(iter(g["table"].values()))["cells"]
        rms_v = math.sqrt(float(np.mean([math.hypot(*c["command"][:2]) ** 2 for c in cells])))
        rms_w = math.sqrt(float(np.mean([c["command"][2] ** 2 for c in cells])))
        lines += [
            f"Held commands (the grid below: {len(cells)} commands, RMS speed {rms_v:.3f} m/s, "
            f"RMS yaw rate {rms_w:.3f} rad/s). RMSE over every policy step after "
            f"{g['settle_s']:g} s; % of the RMS command.",
            "",
            "| controller | velocity RMSE [m/s] | % of command | yaw-rate RMSE [rad/s] "
            "| % of command | falls |",
            "|---|---|---|---|---|---|",
        ]
        rows = dict(g["table"])
        if len(policies) > 1:
            pv = interval([rows[p]["all"]["v"] for p in policies if p in rows])
            pw = interval([rows[p]["all"]["yaw"] for p in policies if p in rows])
            lines.append(
                f"| policy ({len(policies)} runs) | {fmt(*pv, digits=3)} | "
                f"{_pct(pv[0], rms_v)} | {fmt(*pw, digits=3)} | {_pct(pw[0], rms_w)} | "
                f"{sum(rows[p]['falls'] for p in policies if p in rows)} |"
            )
        for c, row in rows.items():
            lines.append(
                f"| {c} | {row['all']['v']:.3f} | {_pct(row['all']['v'], rms_v)} "
                f"| {row['all']['yaw']:.3f} | {_pct(row['all']['yaw'], rms_w)} | {row['falls']} |"
            )
        lines.append("")
    lines += [
        "Random commands, per scenario (the test episodes): velocity RMSE [m/s] (% of the "
        "RMS commanded speed) / yaw-rate RMSE [rad/s]; for the policy, the mean over runs.",
        "",
        "| controller | " + " | ".join(scen) + " |",
        "|---|" + "---|" * len(scen),
    ]
    if policies:
        cells = []
        for s in scen:
            p = rep["policy"].get(s)
            mine = [summ[x][s] for x in policies if s in summ[x]]
            pct = float(np.mean([m["velocity_rmse_pct"] for m in mine])) if mine else float("nan")
            cells.append(
                f"{fmt(p['velocity_rmse'], p['velocity_rmse_ci95'], 3)} ({pct:.0f} %) / "
                f"{fmt(p['yaw_rmse'], p['yaw_rmse_ci95'], 3)}"
                if p
                else "–"
            )
        lines.append(f"| policy ({len(policies)} runs) | " + " | ".join(cells) + " |")
    for c in summ:
        if c.startswith("policy@") or not all(s in summ[c] for s in scen):
            continue
        cells = [
            f"{summ[c][s]['velocity_rmse']:.3f} ({summ[c][s]['velocity_rmse_pct']:.0f} %) / "
            f"{summ[c][s]['yaw_rmse']:.3f}"
            for s in scen
        ]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    if policies and any(rep.get("best_closed_loop", {}).values()):
        lines += [
            "",
            "The policy against the closed-loop baseline that tracks best in each scenario "
            "(the same gait's PI correction from the same leg odometry): paired difference "
            "of the per-episode velocity RMSE [m/s] (negative: the policy tracks better) and "
            "of the return, interval over runs.",
            "",
            "| scenario | best closed-loop baseline | its velocity RMSE | policy − it, "
            "velocity RMSE | policy − it, return |",
            "|---|---|---|---|---|",
        ]
        for s in scen:
            cl, d = rep["best_closed_loop"].get(s), rep["paired"].get(s)
            if not cl or not d or "closed_loop_velocity_rmse" not in d:
                continue
            dv, dr = d["closed_loop_velocity_rmse"], d["closed_loop_return"]
            lines.append(
                f"| {s} | {cl} | {summ[cl][s]['velocity_rmse']:.3f} "
                f"| {fmt(dv['mean'], dv['ci95'], 4)} | {fmt(dr['mean'], dr['ci95'])} |"
            )
    return [*lines, ""]


def markdown(rep: dict[str, Any]) -> str:
    """The report (``rep``: what ``train.evaluate`` collected)."""
    meta, summ, scen = rep["meta"], rep["summary"], rep["scenarios"]
    lines = [
        "# Evaluation report",
        "",
        (
            f"Runs ({len(meta['runs'])} training seeds): "
            + ", ".join(f"`{r}`" for r in meta["runs"])
            if meta["runs"]
            else "Baselines only"
        )
        + f"; env `{meta['env_id']}` with {meta['env_kwargs'] or 'defaults'}. "
        f"{meta['episodes']} test episodes per controller and scenario, seeds "
        f"{meta['seeds'][0]} … {meta['seeds'][-1]} (test block {meta.get('test_block', 0)} of "
        f"`train/seeds.py`: {meta.get('test_block_use', '')}; the same episodes for every "
        "controller)."
        + (
            f" **A reused block**: this report reuses test block {meta['test_block']}, "
            f"because: {meta['test_block_reuse']}."
            if meta.get("test_block_reuse")
            else ""
        ),
        "",
        "Baselines: the calibrated fixed gaits and speed rule (`python/hexapod_env/baselines.py`, "
        "tables fitted on validation seeds by `train.calibrate`); `*_uncalibrated`: the "
        "paper's open-loop rule; `*_closed_loop`: the calibrated gait with a PI correction "
        "from the leg odometry the policy sees (gains tuned on validation seeds by "
        "`train.closed_loop`). Oracle: per scenario, the calibrated gait with the best "
        "mean return on the validation block `seeds.ORACLE` (chosen before the test episodes "
        "are run). Best calibrated baseline: the calibrated baseline with the highest test "
        "mean (a comparison, not a selection of the policy: it can only favour the "
        "baseline).",
        "",
        "Return: mean ± 95 % interval; for the policy and its warm start the interval is over "
        "the per-run means (t, runs − 1 dof), for a baseline over its episodes. Paired "
        "differences: per run over the same episodes, interval over the runs. RMSE over "
        "every policy step; CoT: total electrical energy of the servos / (m g · distance); "
        "falls: episodes ending in a fall.",
        "",
        *tracking(rep),
        "## Return",
        "",
        "| scenario | policy | warm start | best calibrated baseline | oracle (validation) "
        "| policy − best | policy − oracle | policy fall rate |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in scen:
        p, w = rep["policy"].get(s), rep["warm_start"].get(s)
        best, orc = rep["best"][s], rep["oracle"][s]
        bm, om = summ[best][s], summ[orc["gait"]][s]
        dp = rep["paired"][s]
        lines.append(
            f"| {s} | {fmt(p['return_mean'], p['return_mean_ci95']) if p else '–'} "
            f"| {fmt(w['return_mean'], w['return_mean_ci95']) if w else '–'} "
            f"| {best} {fmt(bm['return_mean'], bm['return_ci95'])} "
            f"| {orc['gait']} {fmt(om['return_mean'], om['return_ci95'])} "
            f"| {fmt(dp['best']['mean'], dp['best']['ci95']) if dp else '–'} "
            f"| {fmt(dp['oracle']['mean'], dp['oracle']['ci95']) if dp else '–'} "
            f"| {_cell(p['fall_rate'] if p else None)} |"
        )
    if any(rep["paired"].values()):
        unit = next(d for d in rep["paired"].values() if d)["best"]["over"]
        lines += ["", f"Paired intervals over {unit}."]
    for s in scen:
        lines += [
            "",
            f"## {s} (env kwargs {rep['scenario_kwargs'][s] or '{}'})",
            "",
            "| controller | return | velocity RMSE [m/s] | yaw-rate RMSE [rad/s] | CoT | falls "
            "| switches |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in summ:
            if s not in summ[c]:
                continue
            m = summ[c][s]
            lines.append(
                f"| {c} | {fmt(m['return_mean'], m['return_ci95'])} "
                f"| {m['velocity_rmse']:.4f} | {m['yaw_rmse']:.3f} "
                f"| {m['cost_of_transport']:.2f} | {m['falls']}/{m['episodes']} "
                f"| {m['switches_per_episode']:.1f} |"
            )
    if rep.get("grid"):
        g = rep["grid"]
        speeds = g["speeds"]
        lines += [
            "",
            "## Velocity tracking over the command grid",
            "",
            f"Each command held for one {g['episode_s']:g} s episode, errors after "
            f"{g['settle_s']:g} s; speeds {speeds} m/s × directions "
            f"{[round(math.degrees(d)) for d in g['directions']]}° × yaw rates {g['yaws']} "
            "rad/s. Velocity RMSE / yaw-rate RMSE per commanded speed (over directions and "
            "yaw rates), then over the whole grid; falls over the grid.",
            "",
            "| controller | " + " | ".join(f"{v:g} m/s" for v in speeds) + " | all | falls |",
            "|---|" + "---|" * (len(speeds) + 2),
        ]
        for c, row in g["table"].items():
            cells = [f"{x['v']:.3f} / {x['yaw']:.3f}" for x in row["by_speed"]]
            lines.append(
                f"| {c} | "
                + " | ".join(cells)
                + f" | {row['all']['v']:.3f} / {row['all']['yaw']:.3f} | {row['falls']} |"
            )
    first = scen[0]
    lines += [
        "",
        f"## Cost of transport against commanded speed ({first})",
        "",
        "Per speed bin: the servos' electrical energy / (m g · path length), over the steps "
        "commanded at those speeds.",
        "",
        "| controller | " + " | ".join(bin_labels()) + " |",
        "|---|" + "---|" * len(bin_labels()),
    ]
    for c in summ:
        if first in summ[c]:
            lines.append(
                f"| {c} | " + " | ".join(_cell(x) for x in summ[c][first]["cot_by_speed"]) + " |"
            )
    lines += [
        "",
        "## Gait use of the policy against commanded speed (all runs)",
        "",
        "| scenario | speed [m/s] | " + " | ".join(gait_names()) + " |",
        "|---|---|" + "---|" * len(gait_names()),
    ]
    for s in scen:
        for label, use in zip(bin_labels(), rep["gait_use"].get(s, []), strict=False):
            cells = ["–" if use[g] is None else f"{use[g]:.2f}" for g in gait_names()]
            lines.append(f"| {s} | {label} | " + " | ".join(cells) + " |")
    if rep.get("recovery"):
        r = rep["recovery"]
        ctrls = list(r["table"])
        lines += [
            "",
            "## Leg-failure recovery",
            "",
            f"Scenario per case: {r['template']}, with {r['protocol']}. Recovered: not fallen "
            f"and a mean speed along the command of at least {r['share']:.0%} of it over the "
            f"last {r['window_s']:g} s. A case passes when at least {r['need']} of "
            f"{r['seeds']} test seeds recover. Cells: seeds recovered (✓ = passes).",
            "",
            "| legs | " + " | ".join(ctrls) + " |",
            "|---|" + "---|" * len(ctrls),
        ]
        for case in r["cases"]:
            cells = []
            for c in ctrls:
                k = r["table"][c][case]
                cells.append(f"{k}{' ✓' if k >= r['need'] else ''}")
            lines.append(f"| {case} | " + " | ".join(cells) + " |")
        lines.append(
            "| **cases passed** | "
            + " | ".join(
                f"**{sum(r['table'][c][k] >= r['need'] for k in r['cases'])}/{len(r['cases'])}**"
                for c in ctrls
            )
            + " |"
        )
        if r.get("retained"):
            held = [c for c in ctrls if c in r["retained"]]
            summ = r["retained_summary"]
            lines += [
                "",
                "Speed retained: the mean share of the command held over the last "
                f"{r['window_s']:g} s, over that of the same controller on the same seeds with "
                "every leg working, in percent.",
                "",
                "| legs | " + " | ".join(held) + " |",
                "|---|" + "---|" * len(held),
            ]
            for case in r["cases"]:
                cells = [f"{r['retained'][c].get(case, float('nan')):.0f}" for c in held]
                lines.append(f"| {case} | " + " | ".join(cells) + " |")
            for key, name in (
                ("median_pair_retained_pct", "median, two legs lost"),
                ("median_neighbour_retained_pct", "median, two neighbouring legs lost"),
            ):
                lines.append(
                    f"| **{name}** | " + " | ".join(f"**{summ[c][key]:.0f}**" for c in held) + " |"
                )
    lines += [
        "",
        "![tracking](tracking.png)",
        "![commanded against reached](commanded.png)",
        "![CoT](cot.png)",
        "![gait use](gait_use.png)",
        "",
    ]
    if meta.get("videos"):
        lines += [
            "Videos (first episode of the video scenario): "
            + ", ".join(f"[{Path(v).stem}](videos/{Path(v).name})" for v in meta["videos"]),
            "",
        ]
    return "\n".join(lines)


def commanded_plot(path: Path, grid: dict[str, Any], plt: Any) -> None:
    """commanded.png: over the command grid, the speed reached along the command against the
    commanded speed, and the yaw rate reached against the commanded one (means per commanded
    value, per controller; the diagonal is perfect tracking)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.3))
    for c, row in grid["table"].items():
        by_v: dict[float, list[float]] = {}
        by_w: dict[float, list[float]] = {}
        for cell in row["cells"]:
            cx, cy, cw = cell["command"]
            rx, ry, rw = cell.get("reached", [float("nan")] * 3)
            v = math.hypot(cx, cy)
            by_v.setdefault(round(v, 4), []).append((rx * cx + ry * cy) / v if v else 0.0)
            by_w.setdefault(round(cw, 4), []).append(rw)
        vs = sorted(by_v)
        ws = sorted(by_w)
        a1.plot(vs, [np.nanmean(by_v[v]) for v in vs], marker="o", label=c)
        a2.plot(ws, [np.nanmean(by_w[w]) for w in ws], marker="o", label=c)
    for ax, name, unit in ((a1, "speed", "m/s"), (a2, "yaw rate", "rad/s")):
        lo, hi = ax.get_xlim()
        ax.plot([lo, hi], [lo, hi], color="k", lw=0.8, ls="--")
        ax.set_xlabel(f"commanded {name} [{unit}]")
        ax.set_ylabel(f"reached {name} [{unit}]")
        ax.grid(alpha=0.3)
    a1.set_title("Speed along the command (grid)")
    a2.set_title("Yaw rate (grid)")
    a2.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plots(out: Path, rep: dict[str, Any]) -> None:
    """tracking.png (grid RMSE against speed), cot.png (CoT against commanded speed),
    gait_use.png (a heatmap per scenario of the policy's gait use against speed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summ, scen = rep["summary"], rep["scenarios"]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    if rep.get("grid"):
        g = rep["grid"]
        for c, row in g["table"].items():
            ax.plot(g["speeds"], [x["v"] for x in row["by_speed"]], marker="o", label=c)
        ax.set_xlabel("commanded speed [m/s]")
        ax.set_title("Velocity RMSE over the command grid")
        ax.legend(fontsize=7)  # without the grid (--no-grid) there is nothing to name
    ax.set_ylabel("velocity RMSE [m/s]")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "tracking.png", dpi=120)
    plt.close(fig)

    if rep.get("grid"):
        commanded_plot(out / "commanded.png", rep["grid"], plt)

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    centres = [
        (lo + (hi if math.isfinite(hi) else lo + 0.05)) / 2
        for lo, hi in zip(SPEED_BINS[:-1], SPEED_BINS[1:], strict=True)
    ]
    for c in summ:
        if scen[0] in summ[c]:
            cot = [np.nan if x is None else x for x in summ[c][scen[0]]["cot_by_speed"]]
            ax.plot(centres, cot, marker="o", label=c)
    ax.set_xlabel("commanded speed [m/s] (bin centre)")
    ax.set_ylabel("cost of transport")
    ax.set_title(f"Cost of transport against speed ({scen[0]})")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "cot.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(scen), figsize=(3.2 * len(scen) + 1, 3.2), squeeze=False)
    for ax, s in zip(axes[0], scen, strict=True):
        use = rep["gait_use"].get(s) or [dict.fromkeys(gait_names())] * len(bin_labels())
        grid = np.array([[np.nan if u[g] is None else u[g] for u in use] for g in gait_names()])
        im = ax.imshow(grid, vmin=0, vmax=1, cmap="viridis", aspect="auto")
        ax.set_title(s, fontsize=9)
        ax.set_yticks(range(len(gait_names())), gait_names(), fontsize=7)
        ax.set_xticks(range(len(bin_labels())), bin_labels(), rotation=60, fontsize=6)
    axes[0][0].set_ylabel("gait")
    fig.colorbar(im, ax=axes[0].tolist(), label="share of policy steps")
    fig.suptitle("Policy gait use against commanded speed [m/s]", fontsize=10)
    fig.savefig(out / "gait_use.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
