"""docs/performance.md and docs/robot.md quote results/measure/measure.json and claims.md
as scripts/measure.sh wrote them."""

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MEASURED = ROOT / "results" / "measure"


def test_performance_figures_are_those_of_measure_json():
    m = json.loads((MEASURED / "measure.json").read_text())
    readme = "".join((ROOT / "docs" / f).read_text() for f in ("performance.md", "robot.md"))
    tick, loop = m["tick"], m["robot_loop"]
    quoted = [
        m["commit"][:7],
        f"| {tick['controller_tick/1ms'] / 1e3:.2f} µs |",
        f"| {tick['controller_tick/5ms'] / 1e3:.2f} µs |",
        f"| {tick['controller_tick/10ms'] / 1e3:.2f} µs |",
        f"| {tick['controller_tick/20ms'] / 1e3:.2f} µs |",
        f"| {tick['controller_tick/1ms_euler'] / 1e3:.2f} µs |",
        f"| {tick['parts/cpg_rk4_5ms']:.0f} ns / {tick['parts/cpg_euler_5ms']:.0f} ns |",
        f"| {tick['parts/trajectory_ik_jacobian_servo_6_legs'] / 1e3:.2f} µs |",
        f"| {tick['parts/ik_one_leg']:.0f} ns |",
        f"{m['batch_controller']['dt=0.001 rk4']:.2f} M leg-ticks/s at 1 ms",
        f"{m['batch_controller']['dt=0.02 rk4']:.2f} M at 20 ms",
        f"{m['packets']['sync_write_18_goals_encode']:.0f} ns (target",
        f"{m['emulator_rate']['2 reads: cycles/s']:.0f} cycles/s, "
        f"{m['emulator_rate']['2 reads: reads/s']:.0f} reads/s",
        f"| {m['emulator_rate']['4 reads: cycles/s']:.0f} cycles/s |",
        f"{m['policy']['policy_act_101_64_64_19'] / 1e3:.1f} µs per action",
        f"| {loop['50 Hz']['rate_hz']:.2f} Hz | {loop['50 Hz']['jitter_mean_us']:.0f} µs",
        f"| {loop['100 Hz']['rate_hz']:.2f} Hz | {loop['100 Hz']['jitter_mean_us']:.0f} µs",
        f"moved {m['log_replay']['forward_m']:.3f} m forward",
        f"median of {m['log_replay']['median_tick_difference']:.1f} ticks",
        f"measured {m['replay_watchdog']['latency_s']:.2f} s",
    ]
    missing = [q for q in quoted if q not in readme]
    assert not missing, missing
    assert sum(m["seconds"].values()) < 20 * 60


def test_claims_md_is_the_committed_paper_json_and_sim_json():
    claims = (MEASURED / "claims.md").read_text()
    paper = json.loads((MEASURED / "paper.json").read_text())
    sim = json.loads((MEASURED / "sim.json").read_text())
    assert f"commit `{paper['commit']}`" in claims
    assert f"commit `{sim['commit']}`" in claims
    assert "## Measured in MuJoCo" in claims
    for name in ("sim_slip", "sim_omni", "sim_fig7", "sim_fig9", "sim_per_leg", "fig10"):
        assert (MEASURED / f"{name}.png").stat().st_size > 20_000, name
        assert name in claims or name.startswith("fig")


def _pm(diff: float, ci: float, digits: int) -> str:
    """``+0.0017 ± 0.0058`` as docs/results.md prints a paired difference (a real minus)."""
    sign = "+" if diff >= 0 else "−"
    return f"{sign}{abs(diff):.{digits}f} ± {ci:.{digits}f}"


def _cell(d: dict[str, float], digits: int) -> str:
    """A paired difference ``d`` (its ``diff`` and ``ci95``) as a table cell of
    docs/results.md: bold when its interval excludes 0."""
    bold = "**" if abs(d["diff"]) > d["ci95"] else ""
    return f"{bold}{_pm(d['diff'], d['ci95'], digits)}{bold}"


def test_the_robust_ablation_figures_are_those_of_its_compare_json():
    """docs/results.md's and the README's robust-against-ablation figures come from
    results/robust_report/ablation/compare.json."""
    c = json.loads((ROOT / "results/robust_report/ablation/compare.json").read_text())
    results = (ROOT / "docs" / "results.md").read_text()
    readme = (ROOT / "README.md").read_text()
    g = c["grid"]
    row = f"| held-command grid | {_pm(g['v']['diff'], g['v']['ci95'], 4)} | "
    assert row + f"{_pm(g['yaw']['diff'], g['yaw']['ci95'], 4)} |" in results
    for name, label in (("flat", "flat"), ("leg_disabled", "leg LM limp")):
        s = c["scenarios"][name]
        v, y = s["velocity_rmse"], s["yaw_rmse"]
        cot, ret = s["cost_of_transport"], s["return_mean"]
        want = f"| {label} | {_cell(v, 4)} | {_cell(y, 4)} | {_cell(cot, 1)} | {_cell(ret, 1)} |"
        assert want in results, want
    lost = c["scenarios"]["leg_disabled"]["velocity_rmse"]
    assert f"{_pm(lost['diff'], lost['ci95'], 3)} m/s with a limp leg" in readme
    assert c["recovery"]["a"] == [15, 15, 15] and c["recovery"]["b"] == [12, 11, 11]
    assert "against\n12, 11 and 11" in results and "recovered against 11–12" in readme


def test_the_posture_figures_are_those_of_their_report_and_compare_json():
    """docs/results.md's and the README's leg-loss figures come from
    results/posture_report/ (its compare.json and metrics.json)."""
    c = json.loads((ROOT / "results/posture_report/compare.json").read_text())
    m = json.loads((ROOT / "results/posture_report/metrics.json").read_text())
    results = (ROOT / "docs" / "results.md").read_text()
    readme = (ROOT / "README.md").read_text()
    r = c["recovery"]
    near, pairs = r["median_neighbour_retained_pct"], r["median_pair_retained_pct"]
    assert f"| {_cell(near, 1)} |" in results
    assert f"| {_cell(pairs, 1)} |" in results
    assert r["a"] == [19, 21, 21] and r["b"] == [15, 15, 15]
    assert f"{near['b']:.1f} %" in results and f"against {near['b']:.0f} %" in readme
    flat, fail = c["scenarios"]["flat"], c["scenarios"]["leg_failure"]
    fv = flat["velocity_rmse"]
    assert f"| flat: velocity RMSE [m/s] | {_pm(fv['diff'], fv['ci95'], 4)} |" in results
    cot = flat["cost_of_transport"]
    assert f"| flat: cost of transport | {_pm(cot['diff'], cot['ci95'], 2)} |" in results
    for key, digits in (("velocity_rmse", 4), ("return_mean", 1)):
        assert f"| {_cell(fail[key], digits)} |" in results, key
    # The per-run medians and the baselines' of the report.
    s = m["recovery"]["retained_summary"]
    runs = [s[f"policy@ppo_robust_posture_s{k}"] for k in range(3)]
    got = ", ".join(f"{x['median_neighbour_retained_pct']:.0f}" for x in runs)
    assert f"({got})" in results
    assert f"{s['damage_rule']['median_neighbour_retained_pct']:.1f} %" in results
    assert f"{s['damage_rule']['median_pair_retained_pct']:.1f} %" in results


def test_the_reproduction_docs_quote_results_reproduction():
    """docs/training.md's reproduction figures are those of results/reproduction."""
    r = json.loads((ROOT / "results" / "reproduction" / "reproduction.json").read_text())
    text = " ".join((ROOT / "docs" / "training.md").read_text().split())
    assert all(r["training_equal"].values()), r
    assert r["report_values_equal"] == r["report_values"], r
    assert f"all {r['report_values']} values its report shares" in text
    assert f"clone at {r['run_commit']}" in text
    assert f"the committed quick preset ({r['committed_commit']})" in text


def test_the_training_throughput_table_is_results_bench_train():
    """docs/training.md's table of where a training's wall time goes holds the figures of
    results/bench_train (2 envs) and results/bench_train/n_envs_16, in that order."""
    docs = [
        json.loads((ROOT / "results" / "bench_train" / sub / "bench_train.json").read_text())
        for sub in ("", "n_envs_16")
    ]
    assert [d["env_only"]["n_envs"] for d in docs] == [2, 16]
    text = " ".join((ROOT / "docs" / "training.md").read_text().split())

    def row(label: str, cell: Callable[[dict[str, Any]], str]) -> str:
        return f"| {label} | " + " | ".join(cell(d) for d in docs) + " |"

    phases = ("warm_start", "collect", "update", "eval")
    for quoted in (
        row(
            "native vector env alone [env steps/s]",
            lambda d: f"{d['env_only']['native_steps_per_s']:.0f}",
        ),
        row(
            "training, end to end [env steps/s]",
            lambda d: f"{d['summary']['steps_per_s']['end_to_end']:.0f}",
        ),
        row(
            "end to end over the env alone",
            lambda d: f"{d['summary']['over_native']['end_to_end']:.3f}",
        ),
        row(
            "collection alone over the env alone",
            lambda d: f"{d['summary']['over_native']['collect']:.3f}",
        ),
        row(
            "warm start / collection / updates / evaluations [s]",
            lambda d: " / ".join(f"{d['training']['phases_s'][k]:.1f}" for k in phases),
        ),
        f"from {min(docs[1]['env_only']['native_rounds']):.0f} to "
        f"{max(docs[1]['env_only']['native_rounds']):.0f} env steps/s at 16 envs",
    ):
        assert quoted in text, quoted
