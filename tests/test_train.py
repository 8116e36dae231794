"""train/: the training, evaluation and export commands, parity of the Rust policy, errors."""

import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from hexapod_env.core import Policy  # noqa: E402
from train import seeds  # noqa: E402
from train.config import TINY_SETS  # noqa: E402
from train.export import export  # noqa: E402
from train.runs import RunError, load_run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TINY = ["--timesteps=512", *TINY_SETS, "--no-progress"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "PYTHONWARNINGS": "error::DeprecationWarning"},
    )


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "tiny"
    r = _run("train.train", "--algo=ppo", "--preset=quick", "--seed=3", f"--out={out}", *TINY)
    assert r.returncode == 0, r.stderr
    return out


def test_train_writes_a_complete_run_folder(tiny_run: Path):
    cfg = yaml.safe_load((tiny_run / "config.yml").read_text())
    assert cfg["algo"] == "ppo" and cfg["env_id"] == "HexapodCPG-v0" and cfg["seed"] == 3
    hp = cfg["hyperparams"]
    assert hp["total_timesteps"] == 512 and hp["env_kwargs"] == {
        "action_mode": "shared",
        "max_episode_s": 2.0,
    }
    assert hp["warm_start"]["steps"] == 64  # a dotted override reached the nested table
    for name in (
        "model.zip",
        "vecnormalize.pkl",
        "best_model.zip",
        "best_vecnormalize.pkl",
        "warm_start_model.zip",
        "warm_start_vecnormalize.pkl",
        "eval/evaluations.npz",
        "checkpoints/model_256_steps.zip",
    ):
        assert (tiny_run / name).is_file(), name
    assert any((tiny_run / "tb").rglob("events.out.tfevents.*"))
    ev = json.loads((tiny_run / "evaluation.json").read_text())
    # The starting policy (the warm start) is evaluated first, then every 256 steps.
    assert ev["timesteps"] == 512 and [e["timesteps"] for e in ev["evaluations"]] == [0, 256, 512]
    assert np.isfinite(ev["warm_start"]["action_mse"])
    # Where it came from: the commit it was trained at (this checkout's).
    assert re.fullmatch("[0-9a-f]{7,40}", ev["commit"]) and isinstance(ev["dirty"], bool)
    assert len(ev["load_average_end"]) == 3
    # Its wall time by phase (scripts/bench_train.py): every phase, none negative; this run
    # warm-starts, collects, updates and evaluates.
    ph = ev["phases_s"]
    assert set(ph) == {"setup", "warm_start", "collect", "update", "eval", "checkpoint", "final"}
    assert min(ph.values()) >= 0.0
    assert all(ph[k] > 0.0 for k in ("warm_start", "collect", "update", "eval")), ph
    assert load_run(tiny_run, "final").model.num_timesteps == 512
    # The warm start is the policy before RL: no RL step taken.
    assert load_run(tiny_run, "warm_start").model.num_timesteps == 0


def test_seed_ranges_are_disjoint_and_the_blocks_lie_in_validation():
    assert seeds.disjoint()
    for block in seeds.VALIDATION_BLOCKS:
        assert block.start in seeds.VALIDATION and block[-1] in seeds.VALIDATION
    assert seeds.take(seeds.TEST, 3) == [10_000, 10_001, 10_002]
    with pytest.raises(seeds.SeedError):
        seeds.take(seeds.ORACLE, len(seeds.ORACLE) + 1)
    with pytest.raises(seeds.SeedError, match="training seeds are 0 ..= 9999"):
        seeds.check_training_seed(9_999, n_envs=2)  # its second env would take seed 10000
    # Test blocks tile the test range; every block of the ledger exists.
    assert seeds.test_block(0) == range(10_000, 11_000)
    assert seeds.test_block(9) == range(19_000, 20_000)
    assert all(seeds.test_block(k)[-1] in seeds.TEST for k in seeds.TEST_BLOCKS)
    # The default block is the first one the ledger has not recorded; a recorded one is
    # refused without the reason of its reuse.
    free = seeds.free_test_block()
    assert free not in seeds.TEST_BLOCKS and all(k in seeds.TEST_BLOCKS for k in range(free))
    assert seeds.check_test_block(free) is None
    assert seeds.check_test_block(free, "ignored: the block is fresh") is None
    refused = rf"test block 1 is in the ledger .*--test-block {free}"
    with pytest.raises(seeds.SeedError, match=refused):
        seeds.check_test_block(1)
    with pytest.raises(seeds.SeedError, match="--reuse-test-block REASON"):
        seeds.check_test_block(1, "  ")
    assert seeds.check_test_block(1, "a reproduction") == "a reproduction"
    with pytest.raises(seeds.SeedError, match="test block = 10: expected 0 ..= 9"):
        seeds.test_block(10)
    assert seeds.ESTIMATOR.start in seeds.VALIDATION and seeds.ESTIMATOR[-1] in seeds.VALIDATION


def test_evaluate_refuses_a_block_of_the_ledger_without_a_reason(tiny_run: Path, tmp_path: Path):
    r = _run("train.evaluate", "--run", str(tiny_run), "--test-block=2", f"--out={tmp_path}")
    assert r.returncode != 0 and "test block 2 is in the ledger" in r.stderr, r.stderr
    assert not (tmp_path / "report.md").exists()
    # With the reason (as scripts/main.sh gives it), the report says that the block is reused.
    small = ["--episodes=2", "--no-grid", "--no-recovery", "--no-video", "--workers=1"]
    reason = "a reproduction of the block's report"
    r = _run(
        "train.evaluate",
        "--run",
        str(tiny_run),
        "--test-block",
        "1",
        "--reuse-test-block",
        reason,
        f"--out={tmp_path}",
        "--scenarios",
        "flat",
        "--controllers",
        "policy",
        *small,
    )
    assert r.returncode == 0, r.stderr
    assert (
        f"this report reuses test block 1, because: {reason}."
        in (tmp_path / "report.md").read_text()
    )
    meta = json.loads((tmp_path / "metrics.json").read_text())["meta"]
    assert (meta["test_block"], meta["test_block_reuse"], meta["seeds"]) == (
        1,
        reason,
        [11_000, 11_001],
    )


def test_every_committed_report_used_a_block_of_the_ledger():
    """A committed report's test seeds lie in one block, and the ledger records it."""
    root = Path(__file__).resolve().parents[1] / "results"
    reports = sorted(root.glob("**/metrics.json"))
    checked = 0
    for path in reports:
        meta = json.loads(path.read_text()).get("meta", {})
        if "seeds" not in meta or not meta["seeds"]:
            continue  # not a train.evaluate report
        test = [s for s in meta["seeds"] if s in seeds.TEST]
        assert test == meta["seeds"], path
        block = (test[0] - seeds.TEST.start) // seeds.TEST_BLOCK_SIZE
        assert all(s in seeds.test_block(block) for s in test), path
        assert meta.get("test_block", block) == block, path
        assert block in seeds.TEST_BLOCKS, (path, block)
        checked += 1
    assert checked >= 8


def test_the_docs_ledger_table_lists_the_ledgers_blocks():
    text = (Path(__file__).resolve().parents[1] / "docs" / "training.md").read_text()
    rows = re.findall(r"^\| (\d+) \| (\d+) 000 … \|", text, flags=re.M)
    assert {int(k) for k, _ in rows} == set(seeds.TEST_BLOCKS)
    assert all(int(k) + 10 == int(start) for k, start in rows)


def test_train_refuses_a_seed_outside_the_training_range(tmp_path: Path):
    r = _run("train.train", f"--out={tmp_path / 'r'}", "--seed=20000", *TINY)
    assert r.returncode == 2 and "training seeds are" in r.stderr, r.stderr


def test_every_evaluation_during_training_meets_the_same_episodes():
    """The evaluation env is built as train.train builds it: env i's episode after every
    restart is the one a single env reset with the validation block's i-th seed meets."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv
    from train.train import ENV_ID, _eval_vec

    kwargs = {"max_episode_s": 0.2}
    venv = _eval_vec(ENV_ID, kwargs, 3)
    firsts = []
    for _ in range(3):  # SeededEval restarts, then EvalCallback resets
        venv.restart()
        firsts.append(venv.reset().copy())
        venv.step(np.zeros((3, *venv.action_space.shape)))  # a later episode is another
    venv.close()
    for i, seed in enumerate(seeds.take(seeds.EVAL_DURING_TRAINING, 3)):
        ref = HexapodCPGEnv(**kwargs).reset(seed=seed)[0]
        for obs in firsts:
            np.testing.assert_array_equal(obs[i], ref)


def test_an_evaluation_on_the_vector_env_scores_what_one_env_after_another_scores():
    """SB3's evaluate_policy on the evaluation env (its episodes side by side) returns the
    returns and lengths of the same seeded episodes run one after another in one env, for a
    policy whose action for an env depends on that env's observation alone."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    import hexapod_env  # noqa: F401
    from train.train import ENV_ID, _eval_vec

    kwargs = {"max_episode_s": 1.0}
    n_act = gym.make(ENV_ID, **kwargs).action_space.shape[0]

    class Elementwise:
        """Each action entry a fixed function of one observation entry (the same for a batch
        of envs as for one)."""

        def predict(self, obs: Any, **_: Any) -> tuple[Any, None]:
            return np.tanh(3.0 * obs[:, :n_act]), None

    venv = _eval_vec(ENV_ID, kwargs, 4)
    venv.restart()
    together = evaluate_policy(Elementwise(), venv, 4, return_episode_rewards=True)
    venv.close()
    returns, lengths = [], []
    for seed in seeds.take(seeds.EVAL_DURING_TRAINING, 4):
        one = DummyVecEnv([lambda: Monitor(gym.make(ENV_ID, **kwargs))])
        one.seed(seed)
        r, length = evaluate_policy(Elementwise(), one, 1, return_episode_rewards=True)
        returns += r
        lengths += length
        one.close()
    assert sorted(zip(together[0], together[1], strict=True)) == sorted(
        zip(returns, lengths, strict=True)
    )
    assert len(set(returns)) == 4  # four different episodes


def test_sac_trains_and_exports(tmp_path: Path):
    run = tmp_path / "sac"
    r = _run(
        "train.train",
        "--algo=sac",
        f"--out={run}",
        "--timesteps=300",
        "--set=n_envs=1",
        "--set=learning_starts=100",
        "--set=buffer_size=1000",
        "--set=warm_start.steps=64",
        "--set=warm_start.epochs=1",
        "--set=eval_freq=300",
        "--set=eval_episodes=1",
        "--set=checkpoint_freq=300",
        "--set=env_kwargs.max_episode_s=2.0",
        "--no-progress",
    )
    assert r.returncode == 0, r.stderr
    assert load_run(run, "final").model.num_timesteps == 300
    assert _parity(run) <= 1e-5


def test_resume_continues_from_the_latest_checkpoint(tmp_path: Path):
    run = tmp_path / "resumed"
    r = _run("train.train", f"--out={run}", *TINY, "--timesteps=256")
    assert r.returncode == 0, r.stderr
    cfg = yaml.safe_load((run / "config.yml").read_text())
    cfg["hyperparams"]["total_timesteps"] = 768
    (run / "config.yml").write_text(yaml.safe_dump(cfg))
    r = _run("train.train", f"--out={run}", "--resume", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert load_run(run, "final").model.num_timesteps == 768
    # The evaluation log continues: the evaluations before the resume are kept.
    ev = json.loads((run / "evaluation.json").read_text())
    assert [e["timesteps"] for e in ev["evaluations"]] == [0, 256, 512, 768]


def test_a_training_killed_at_random_moments_resumes_to_a_whole_run(tmp_path: Path):
    """SIGKILL within a second after a checkpoint appears, and before any checkpoint (at the
    config's appearance), each followed by --resume to the end: every file whole, no partial
    file left, the evaluation log strictly increasing, the final model at its full step
    count (train/soak_kill.py; its 20-kill soak is committed in results/soak_kill/)."""
    from train.soak_kill import kill_and_resume

    after_checkpoint = kill_and_resume(tmp_path / "a", k=2, delay_s=0.3)
    assert after_checkpoint["killed"], after_checkpoint
    assert after_checkpoint["resume_exit"] == 0, after_checkpoint
    assert after_checkpoint["problems"] == [], after_checkpoint["problems"]
    assert any("resuming from" in line for line in after_checkpoint["resume_said"])
    before_any = kill_and_resume(tmp_path / "b", k=0, delay_s=0.0)
    assert before_any["killed"] and before_any["resume_exit"] == 0, before_any
    assert before_any["problems"] == [], before_any["problems"]


def test_a_second_writer_is_refused_with_the_holders_pid_and_changes_nothing(tmp_path: Path):
    run = tmp_path / "locked"
    holder = subprocess.Popen(
        [sys.executable, "-m", "train.train", f"--out={run}", *TINY, "--timesteps=100000"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        while not (run / "config.yml").exists():  # the lock is taken before the config
            assert holder.poll() is None, "the holder ended before writing its config"
            time.sleep(0.01)
        before = (run / "config.yml").read_bytes()
        for args in (["--resume"], ["--overwrite", *TINY]):
            r = _run("train.train", f"--out={run}", *args)
            assert r.returncode == 2, r.stderr
            assert f"another training is writing this run folder (pid {holder.pid}" in r.stderr
        assert (run / "config.yml").read_bytes() == before
        assert holder.poll() is None  # still training
    finally:
        holder.kill()
        holder.wait()


def test_a_fresh_training_refuses_a_folder_holding_a_run(tiny_run: Path):
    model = tiny_run / "model.zip"
    stamp = model.stat().st_mtime_ns
    r = _run("train.train", f"--out={tiny_run}", *TINY)
    assert r.returncode == 2
    assert "holds a finished run already; --resume continues it, --overwrite replaces it" in (
        r.stderr
    )
    assert model.stat().st_mtime_ns == stamp


def test_a_damaged_newest_checkpoint_is_skipped_and_named(tmp_path: Path):
    run = tmp_path / "damaged"
    r = _run("train.train", f"--out={run}", *TINY)
    assert r.returncode == 0, r.stderr
    newest = run / "checkpoints" / "model_512_steps.zip"
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])  # a torn file
    cfg = yaml.safe_load((run / "config.yml").read_text())
    cfg["hyperparams"]["total_timesteps"] = 768
    (run / "config.yml").write_text(yaml.safe_dump(cfg))
    r = _run("train.train", f"--out={run}", "--resume", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert f"skipped a damaged checkpoint: {newest}: not a stable-baselines3 model" in r.stdout
    assert "model_256_steps.zip (256 env steps)" in r.stdout
    assert load_run(run, "final").model.num_timesteps == 768
    ev = json.loads((run / "evaluation.json").read_text())
    assert [e["timesteps"] for e in ev["evaluations"]] == [0, 256, 512, 768]


def test_an_interrupted_atomic_write_leaves_the_previous_file(tmp_path: Path):
    from train.durable import atomic_save, atomic_write_text

    f = tmp_path / "evaluation.json"
    atomic_write_text(f, "old")

    def torn(tmp: Path) -> None:
        tmp.write_text("ne")  # half the new content, then the writer dies
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_save(f, torn)
    assert f.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["evaluation.json"]
    atomic_write_text(f, "new")
    assert f.read_text() == "new"


def test_a_full_disk_gives_a_clear_error_and_keeps_the_last_checkpoint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    """The device fills while the 512-step checkpoint is written (its statistics' flush
    fails with ENOSPC): the training stops with an error naming the file and the newest
    complete checkpoint, which loads; after space is freed, --resume finishes the run."""
    import errno

    from train import durable
    from train.config import cli_overrides
    from train.train import train

    real = durable._fsync_path

    def full(path: Path, flags: int = os.O_RDONLY) -> None:
        if "model_vecnormalize_512_steps" in path.name:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, flags)

    monkeypatch.setattr(durable, "_fsync_path", full)
    run = tmp_path / "full"
    over = cli_overrides([a.removeprefix("--set=") for a in TINY if a.startswith("--set")], 1024)
    with pytest.raises(RunError) as e:
        train("ppo", "quick", 3, run, overrides=over, progress=False)
    msg = str(e.value)
    assert "model_vecnormalize_512_steps.pkl: no space left on the device" in msg
    assert f"the newest complete checkpoint: {run / 'checkpoints' / 'model_256_steps.zip'}" in msg
    assert not list(run.rglob("*.partial*"))
    assert not (run / "checkpoints" / "model_512_steps.zip").exists()
    monkeypatch.setattr(durable, "_fsync_path", real)
    train("ppo", "quick", 3, run, resume=True, progress=False)
    assert load_run(run, "final").model.num_timesteps == 1024


def test_evaluate_writes_the_report_across_runs(tiny_run: Path, tmp_path: Path):
    # A second "training seed": a copy of the run (the report's machinery, not its numbers).
    twin = tiny_run.parent / "tiny_twin"
    if not twin.exists():
        shutil.copytree(tiny_run, twin, ignore=shutil.ignore_patterns("report*"))
    out = tmp_path / "report"
    args = [
        "train.evaluate",
        "--runs",
        str(tiny_run.parent / "tiny*"),  # a glob, expanded by train.evaluate
        "--episodes=2",
        f"--out={out}",
        "--workers=2",
        "--no-grid",
        "--recovery-cases=2",
        "--recovery-seeds=2",
        "--oracle-episodes=2",
        "--scenario=heavy={mass_scale_range: [1.3, 1.3]}",
        "--scenarios",
        "flat",
        "leg_disabled",
        "heavy",
    ]
    if not os.environ.get("MUJOCO_GL"):
        args.append("--no-video")
    r = _run(*args)
    assert r.returncode == 0, r.stderr
    text = (out / "report.md").read_text()
    for heading in (
        "## Tracking",
        "## Return",
        "## flat",
        "## leg_disabled",
        "## heavy",
        "## Leg-failure recovery",
    ):
        assert heading in text, heading
    # Tracking leads the report.
    assert text.index("## Tracking") < text.index("## Return")
    for name in ("tracking.png", "gait_use.png", "cot.png"):
        assert (out / name).stat().st_size > 10_000, name
    rep = json.loads((out / "metrics.json").read_text())
    labels = {"policy@tiny", "policy@tiny_twin", "warm_start@tiny", "warm_start@tiny_twin"}
    gaits = {"wave", "tetrapod", "rice", "tripod"}
    fixed = gaits | {"speed_rule"} | {f"{g}_closed_loop" for g in gaits}
    assert set(rep["summary"]) == labels | fixed
    assert rep["scenario_kwargs"]["heavy"] == {"mass_scale_range": [1.3, 1.3]}
    # The default test block: the first one train/seeds.py's ledger has not recorded.
    free = seeds.free_test_block()
    start = seeds.test_block(free).start
    assert rep["meta"]["seeds"] == [start, start + 1] and rep["meta"]["test_block"] == free
    assert rep["meta"]["test_block_reuse"] is None and "A reused block" not in text
    cl = rep["best_closed_loop"]["flat"]
    assert cl in {f"{g}_closed_loop" for g in gaits}
    dv = rep["paired"]["flat"]["closed_loop_velocity_rmse"]
    own_v = np.mean(rep["summary"]["policy@tiny"]["flat"]["episode_velocity_rmse"])
    base_v = np.mean(rep["summary"][cl]["flat"]["episode_velocity_rmse"])
    assert dv["mean"] == pytest.approx(own_v - base_v)
    flat = rep["policy"]["flat"]
    assert flat["runs"] == 2 and flat["return_mean_ci95"] == 0.0  # identical twins
    d = rep["paired"]["flat"]["best"]
    assert d["over"] == "runs" and len(d["per_run"]) == 2
    best = rep["best"]["flat"]
    own = np.mean(rep["summary"]["policy@tiny"]["flat"]["returns"])
    assert d["mean"] == pytest.approx(own - rep["summary"][best]["flat"]["return_mean"])
    assert rep["oracle"]["heavy"]["source"] == "measured"
    assert rep["oracle"]["flat"]["gait"] in ("wave", "tetrapod", "rice", "tripod")
    rec = rep["recovery"]
    assert rec["cases"] == ["0", "1"] and rec["seeds"] == 2
    # The intact case runs too, out of the table: every share is measured against it.
    assert all("none" not in t for t in rec["table"].values())
    assert any(r["case"] == "none" for rows in rec["rows"].values() for r in rows)
    for label, got in rec["retained"].items():
        intact = np.mean([r["share"] for r in rec["rows"][label] if r["case"] == "none"])
        one = np.mean([r["share"] for r in rec["rows"][label] if r["case"] == "0"])
        assert got["0"] == pytest.approx(100 * one / intact)
    assert rec["retained"], "no controller walked intact"
    assert set(rec["table"]) == labels - {"warm_start@tiny", "warm_start@tiny_twin"} | fixed
    shares = [u for u in rep["gait_use"]["flat"] if None not in u.values()]
    assert shares and all(abs(sum(u.values()) - 1.0) < 1e-9 for u in shares)
    if os.environ.get("MUJOCO_GL"):
        gifs = sorted(p.name for p in (out / "videos").glob("*.gif"))
        assert len(gifs) == 13 and all((out / "videos" / g).stat().st_size > 10_000 for g in gifs)


def _parity(run: Path) -> float:
    out = export(run, run / "policy.safetensors")
    loaded = load_run(run)
    rust = Policy(str(out))
    vn = loaded.vecnormalize
    rng = np.random.default_rng(7)
    n = vn.observation_space.shape[0]
    obs = vn.obs_rms.mean + np.sqrt(vn.obs_rms.var) * 3.0 * rng.standard_normal((1000, n))
    sb3, _ = loaded.model.predict(vn.normalize_obs(obs), deterministic=True)
    batch = rust.act_batch(obs)
    assert np.array_equal(rust.act(obs[0]), batch[0])  # one observation, as the robot calls it
    return float(np.abs(batch - sb3).max())


def test_export_cli_and_parity_of_the_trained_policy(tiny_run: Path):
    r = _run("train.export", f"--run={tiny_run}", f"--out={tiny_run / 'cli.safetensors'}")
    assert r.returncode == 0, r.stderr
    p = Policy(str(tiny_run / "cli.safetensors"))
    assert (p.obs_dim, p.action_dim) == (110, 9)  # the quick preset's shared actions
    assert p.metadata["env_id"] == "HexapodCPG-v0" and p.metadata["output"] == "clip"
    # The run's resolved pipeline spec travels with the policy, as its one record of how it
    # acts and observes (hexapod replay checks it; the simulated env is built from it).
    assert "env_kwargs" not in p.metadata
    assert p.metadata["pipeline_spec"] == (tiny_run / "spec.toml").read_text()
    assert 'mode = "shared"' in p.metadata["pipeline_spec"]
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    env = HexapodCPGEnv(spec=p.metadata["pipeline_spec"])
    assert env.action_space.shape == (p.action_dim,)
    assert env.observation_space.shape == (p.obs_dim,)
    assert _parity(tiny_run) <= 1e-5


def _synthetic_run(tmp_path: Path, algo: str) -> Path:
    """A run folder holding a freshly initialised model and random statistics."""
    import gymnasium as gym
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import hexapod_env  # noqa: F401

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("HexapodCPG-v0", max_episode_s=1.0)]))
    rng = np.random.default_rng(1)
    n = venv.observation_space.shape[0]
    venv.obs_rms.mean = rng.standard_normal(n)
    venv.obs_rms.var = rng.uniform(0.01, 4.0, n)
    kwargs = {"policy_kwargs": {"net_arch": [32, 16]}, "device": "cpu", "seed": 0}
    model = (PPO if algo == "ppo" else SAC)("MlpPolicy", venv, **kwargs)
    run = tmp_path / algo
    run.mkdir()
    cfg = {"algo": algo, "env_id": "HexapodCPG-v0", "seed": 0, "hyperparams": {}}
    (run / "config.yml").write_text(yaml.safe_dump(cfg))
    model.save(run / "best_model.zip")
    venv.save(str(run / "best_vecnormalize.pkl"))
    venv.close()
    return run


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_rust_policy_matches_sb3_on_1000_random_observations(tmp_path: Path, algo: str):
    run = _synthetic_run(tmp_path, algo)
    assert _parity(run) <= 1e-5
    meta = Policy(str(run / "policy.safetensors")).metadata
    assert meta["activation"] == ("tanh" if algo == "ppo" else "relu")


def test_broken_runs_give_clear_errors(tmp_path: Path):
    run = _synthetic_run(tmp_path, "ppo")
    with pytest.raises(RunError, match="was trained on 'HexapodCPG-v0', not 'Ant-v5'"):
        load_run(run, env_id="Ant-v5")
    (run / "best_vecnormalize.pkl").rename(run / "stats.bak")
    with pytest.raises(RunError, match="best_vecnormalize.pkl: normalisation statistics missing"):
        load_run(run)
    (run / "stats.bak").rename(run / "best_vecnormalize.pkl")
    good = (run / "best_model.zip").read_bytes()
    (run / "best_model.zip").write_bytes(b"not a model")
    with pytest.raises(RunError, match="best_model.zip: not a stable-baselines3 model"):
        load_run(run)
    (run / "best_model.zip").write_bytes(good[: len(good) // 2])
    with pytest.raises(RunError, match="best_model.zip"):
        load_run(run)
    (run / "best_vecnormalize.pkl").write_bytes(b"\x80\x04garbage")
    (run / "best_model.zip").write_bytes(good)
    with pytest.raises(RunError, match="best_vecnormalize.pkl: not readable"):
        load_run(run)
    (run / "config.yml").unlink()
    with pytest.raises(RunError, match="config.yml: missing"):
        load_run(run)


def test_cli_reports_a_broken_run_without_a_traceback(tmp_path: Path):
    run = _synthetic_run(tmp_path, "ppo")
    (run / "best_model.zip").write_bytes(b"junk")
    for cmd in ("train.evaluate", "train.export"):
        r = _run(cmd, f"--run={run}")
        assert r.returncode == 2
        assert "error:" in r.stderr and "Traceback" not in r.stderr, r.stderr


def _synthetic_episode(share: float, fell: bool = False, stop_at: float = 99.0) -> dict:
    t = np.arange(1, 141) * 0.1
    cmd = np.tile([0.06, 0.08, 0.0], (140, 1))  # 0.1 m/s
    vel = cmd * share
    vel[t > stop_at] = 0.0
    return {"time": t, "command": cmd, "velocity": vel, "fell": fell}


def test_the_recovery_verdict_follows_the_protocol():
    from train.episodes import recovered

    assert recovered(_synthetic_episode(0.6)) == (True, pytest.approx(0.6))
    assert recovered(_synthetic_episode(0.4))[0] is False
    assert recovered(_synthetic_episode(0.9, fell=True)) == (False, 0.0)
    # Walking well until 9 s and standing after: 3 of the last 8 s held, 37.5 %.
    ok, share = recovered(_synthetic_episode(1.0, stop_at=9.0))
    assert not ok and share == pytest.approx(3.0 / 8.0)


def test_recovery_and_grid_jobs_on_a_real_failure():
    """A healthy tripod recovers; with the three left legs limp it cannot hold half the
    speed. Over a held forward command of 0.1 m/s the calibrated tripod's per-step velocity
    RMSE (the stride's oscillation included) is 0.030 m/s, measured."""
    from train.episodes import run_job
    from train.evaluate import failure_kwargs

    job = {
        "kind": "recovery",
        "label": "tripod",
        "source": {"kind": "baseline", "name": "tripod"},
        "env_kwargs": {},
        "cases": [
            ("none", failure_kwargs((), "disabled_legs", {})),
            ("0+1+2", failure_kwargs((0, 1, 2), "disabled_legs", {})),
            ("0+1+2 at 4 s", failure_kwargs((0, 1, 2), "failed_legs", {"failure_time_s": 4.0})),
        ],
        "seeds": [10_000],
    }
    rows = {r["case"]: r for r in run_job(job)["rows"]}
    assert rows["none"]["recovered"] and rows["none"]["share"] > 0.8, rows
    assert not rows["0+1+2"]["recovered"] and not rows["0+1+2 at 4 s"]["recovered"], rows
    grid = run_job(
        {
            "kind": "grid",
            "label": "tripod",
            "source": {"kind": "baseline", "name": "tripod"},
            "env_kwargs": {},
            "commands": [(0.1, 0.0, 0.0)],
            "seeds": [10_000],
        }
    )
    cell = grid["cells"][0]
    assert not cell["fell"] and 0 < math.sqrt(cell["v_sq_err"]) < 0.04, cell


def test_a_runs_training_distribution_is_not_carried_into_the_scenarios():
    from train.evaluate import SCENARIOS, evaluation_kwargs

    robust = {
        "action_mode": "per_leg",
        "max_episode_s": 20.0,
        "terrain": "rough",
        "friction_range": [0.4, 1.0],
        "payload_fraction": [0.0, 0.6],
        "push_impulse": 0.3,
        "random_failure_prob": 0.5,
        "latency_ticks_range": [0, 2],
    }
    assert evaluation_kwargs(robust) == {"action_mode": "per_leg", "max_episode_s": 20.0}
    # Every option a scenario sets is one the run's own value must not override.
    for kwargs in SCENARIOS.values():
        for key in kwargs:
            assert evaluation_kwargs({key: 1}) == {}, key


def _teacher_envs():
    """Two envs whose leg LM fails at 0.5 s, and the teacher: tripod, rice after it."""
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.baselines import make_baseline
    from hexapod_env.envs.cpg_env import HexapodCPGEnv
    from train.vec_env import NativeVecEnv

    kwargs = {"failed_legs": (1,), "failure_time_s": 0.5, "max_episode_s": 2.0}
    venv = VecNormalize(NativeVecEnv("HexapodCPG-v0", 2, kwargs))
    ref = HexapodCPGEnv(**kwargs)
    return venv, make_baseline("tripod", ref), make_baseline("rice", ref)


def test_the_failure_aware_teacher_switches_gait_once_a_leg_has_failed():
    from hexapod_env.baselines import GAITS
    from train.warm_start import collect

    venv, expert, fallback = _teacher_envs()
    raw, targets, _, _ = collect(venv, expert, fallback, 16, 0.0, np.random.default_rng(0))
    gaits = [[GAITS[int(np.argmax(a[:4]))] for a in step] for step in targets]
    # The legs fail at the start of the step from t = 0.5 s (the 6th): the observations
    # before it are labelled by the expert, those after it by the fallback.
    assert gaits[:6] == [["tripod", "tripod"]] * 6
    assert gaits[6:] == [["rice", "rice"]] * 2
    # The labels are the baselines' actions on the observations seen.
    assert np.array_equal(targets[6][0], fallback.predict(raw[6][0])[0])
    assert np.array_equal(targets[2][1], expert.predict(raw[2][1])[0])


def test_the_damage_teacher_labels_with_the_lost_legs_it_is_told():
    from stable_baselines3.common.vec_env import VecNormalize

    from hexapod_env.baselines import DamageTeacher, make_baseline
    from hexapod_env.envs.cpg_env import HexapodCPGEnv
    from train.vec_env import NativeVecEnv
    from train.warm_start import collect

    kwargs = {
        "action_mode": "per_leg_posture", "failed_legs": (3, 4), "failure_time_s": 0.5,
        "max_episode_s": 2.0,
    }  # fmt: skip
    venv = VecNormalize(NativeVecEnv("HexapodCPG-v0", 2, kwargs))
    ref = HexapodCPGEnv(**kwargs)
    teacher = DamageTeacher(ref)
    raw, targets, _, _ = collect(
        venv, make_baseline("tripod", ref), teacher, 16, 0.0, np.random.default_rng(0)
    )
    # Before the failure the expert's tripod, after it the four-leg gait (score 4) parking
    # the failed legs, with their step sizes at the bottom of the range.
    assert all(int(np.argmax(a[:5])) == 3 for a in targets[2])
    assert all(int(np.argmax(a[:5])) == 4 for a in targets[7])
    assert np.array_equal(targets[7][0], teacher.predict_for(raw[7][0], (3, 4))[0])
    assert targets[7][0][5 + 3] == targets[7][0][5 + 4] == -1.0


def test_the_failure_aware_teacher_refuses_envs_that_hide_the_failed_legs():
    from train.warm_start import _legs_out

    class Opaque:
        num_envs = 2

    with pytest.raises(ValueError, match="after_failure.*Opaque"):
        _legs_out(Opaque())


def test_a_dagger_round_walks_the_student_and_labels_it_with_the_teacher():
    from train.warm_start import collect

    venv, expert, fallback = _teacher_envs()
    taught, _, _, _ = collect(venv, expert, fallback, 16, 0.0, np.random.default_rng(0))
    # A student with one constant action: the wave gait, every other entry mid-range.
    still = np.zeros(venv.action_space.shape)
    still[:4] = [1.0, -1.0, -1.0, -1.0]
    seen = []

    def student(obs):
        seen.append(obs.copy())
        return np.stack([still] * len(obs))

    raw, targets, _, _ = collect(
        venv, expert, fallback, 16, 0.0, np.random.default_rng(0), actor=student
    )
    # The student acted on the raw observations that were recorded ...
    assert len(seen) == len(raw) == 8
    assert all(np.array_equal(s, r) for s, r in zip(seen, raw, strict=True))
    # ... so the states are the student's, not the teacher's ...
    assert not np.allclose(raw[-1], taught[-1])
    # ... and the labels are still the teacher's actions on them (rice once the leg is out).
    assert np.array_equal(targets[2][0], expert.predict(raw[2][0])[0])
    assert np.array_equal(targets[7][1], fallback.predict(raw[7][1])[0])


def test_dagger_rounds_add_data_and_bad_rounds_are_refused():
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from train.vec_env import NativeVecEnv
    from train.warm_start import warm_start

    kwargs = {"max_episode_s": 2.0}
    venv = VecNormalize(NativeVecEnv("HexapodCPG-v0", 2, kwargs))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu", seed=0)
    common = {"baseline": "tripod", "steps": 32, "noise": 0.1, "learning_rate": 1e-3}
    before = [p.detach().clone() for p in model.policy.parameters()]
    with pytest.raises(ValueError, match=r"warm_start\.dagger_rounds: -1 \(allowed: 0 or more\)"):
        warm_start(model, venv, kwargs, epochs=1, dagger_rounds=-1, **common)
    with pytest.raises(ValueError, match=r"warm_start\.dagger_epochs: 0 \(allowed: 1 or more\)"):
        warm_start(model, venv, kwargs, epochs=1, dagger_rounds=1, dagger_epochs=0, **common)
    with pytest.raises(ValueError, match=r"warm_start\.after_failure = 'rice_closed_loop'"):
        warm_start(model, venv, kwargs, epochs=1, after_failure="rice_closed_loop", **common)
    # The refused call changed nothing.
    assert all(torch.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True))
    out = warm_start(model, venv, kwargs, epochs=1, dagger_rounds=2, dagger_epochs=1, **common)
    assert out["samples"] == 3 * 32  # three collections of 16 steps in 2 envs
    assert np.isfinite(out["action_mse"]) and np.isfinite(out["value_mse"])
    assert any(
        not torch.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=True)
    )


def test_compare_takes_welch_intervals_over_runs_and_refuses_other_seeds(tmp_path: Path):
    from train.compare import compare, main, welch

    def rep(returns: list[float], vel: list[float], seeds_: list[int]) -> dict:
        summary = {
            f"policy@r{k}": {
                "flat": {
                    "velocity_rmse": v,
                    "yaw_rmse": 0.1,
                    "cost_of_transport": 5.0,
                    "return_mean": r,
                }
            }
            for k, (r, v) in enumerate(zip(returns, vel, strict=True))
        }
        grid = {
            "table": {
                p: {"all": {"v": s["flat"]["velocity_rmse"], "yaw": 0.2}}
                for p, s in summary.items()
            }
        }
        return {
            "meta": {"seeds": seeds_, "runs": list(summary)},
            "scenarios": ["flat"],
            "summary": summary,
            "grid": grid,
        }

    a = rep([10.0, 12.0, 14.0], [0.02, 0.03, 0.04], [1, 2])
    b = rep([9.0, 9.0, 9.0], [0.05, 0.05, 0.05], [1, 2])
    c = compare(a, b)
    r = c["scenarios"]["flat"]["return_mean"]
    # B has no spread: the interval is A's alone, t(2) · s / sqrt(3).
    assert r["diff"] == pytest.approx(3.0)
    assert r["ci95"] == pytest.approx(4.303 * 2.0 / np.sqrt(3.0))
    assert c["grid"]["v"]["diff"] == pytest.approx(-0.02)
    assert welch([1.0, 1.0], [1.0, 1.0]) == (0.0, 0.0)
    with pytest.raises(ValueError, match="test seeds differ"):
        compare(a, rep([9.0] * 3, [0.05] * 3, [3, 4]))
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    assert main([str(pa), str(pb), "--out", str(tmp_path / "c.md")]) == 0
    assert "| flat | return | 12.0 | 9.0 | +3.0 ± 5.0 |" in (tmp_path / "c.md").read_text()


def test_a_manifest_records_the_command_commit_machine_load_and_seeds(tmp_path: Path):
    from hexapod_env.manifest import Manifest

    m = Manifest.start([23_000, 23_001], sources=["rust/hexapod-core/src/estimate.rs"])
    path = m.finish(tmp_path / "out")
    d = json.loads(path.read_text())
    assert d["seeds"] == [23_000, 23_001] and d["machine"]["cores"] >= 1
    assert re.fullmatch("[0-9a-f]{7,40}", d["commit"]) and isinstance(d["dirty"], bool)
    assert d["started"] <= d["finished"] and d["packages"]["numpy"] == np.__version__
    assert d["sources"] == ["rust/hexapod-core/src/estimate.rs"] and d["command"]
    # The command-line form a shell producer brackets its work with.
    from hexapod_env.manifest import main

    out = tmp_path / "shell"
    assert main(["end", str(out)]) == 2  # nothing begun
    assert main(["begin", str(out), "--command", "bash scripts/quick.sh", "--seeds", "0", "1"]) == 0
    begun = json.loads((out / "manifest.json").read_text())
    assert begun["command"] == ["bash", "scripts/quick.sh"] and begun["finished"] == ""
    assert main(["end", str(out)]) == 0
    ended = json.loads((out / "manifest.json").read_text())
    assert ended["seeds"] == [0, 1] and ended["finished"] >= ended["started"]
