"""train/: the training, evaluation and export commands, parity of the Rust policy, errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from hexapod_env.core import Policy  # noqa: E402
from train.export import export  # noqa: E402
from train.runs import RunError, load_run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TINY = [
    "--timesteps=512",
    "--set=n_envs=1",
    "--set=n_steps=256",
    "--set=batch_size=64",
    "--set=n_epochs=1",
    "--set=warm_start.steps=64",
    "--set=warm_start.epochs=1",
    "--set=eval_freq=256",
    "--set=eval_episodes=1",
    "--set=checkpoint_freq=256",
    "--set=env_kwargs.max_episode_s=2.0",
    "--no-progress",
]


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
        "eval/evaluations.npz",
        "checkpoints/model_256_steps.zip",
    ):
        assert (tiny_run / name).is_file(), name
    assert any((tiny_run / "tb").rglob("events.out.tfevents.*"))
    ev = json.loads((tiny_run / "evaluation.json").read_text())
    # The starting policy (the warm start) is evaluated first, then every 256 steps.
    assert ev["timesteps"] == 512 and [e["timesteps"] for e in ev["evaluations"]] == [0, 256, 512]
    assert np.isfinite(ev["warm_start"]["action_mse"])
    assert load_run(tiny_run, "final").model.num_timesteps == 512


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


def test_evaluate_writes_the_report(tiny_run: Path, tmp_path: Path):
    out = tmp_path / "report"
    args = ["train.evaluate", f"--run={tiny_run}", "--episodes=2", f"--out={out}", "--workers=2"]
    if not os.environ.get("MUJOCO_GL"):
        args.append("--no-video")
    r = _run(*args)
    assert r.returncode == 0, r.stderr
    text = (out / "report.md").read_text()
    for scenario in ("flat", "rough", "slope", "leg_disabled"):
        assert f"## {scenario}" in text
    for name in ("tracking.png", "gait_use.png", "cot.png"):
        assert (out / name).stat().st_size > 10_000, name
    metrics = json.loads((out / "metrics.json").read_text())["summary"]
    assert set(metrics) == {"policy", "wave", "tetrapod", "rice", "tripod", "speed_rule"}
    flat = metrics["tripod"]["flat"]
    assert flat["episodes"] == 2 and flat["velocity_rmse"] > 0 and flat["return_ci95"] >= 0
    shares = [u for u in metrics["speed_rule"]["flat"]["gait_use"] if None not in u.values()]
    assert shares and all(abs(sum(u.values()) - 1.0) < 1e-9 for u in shares)
    if os.environ.get("MUJOCO_GL"):
        gifs = sorted(p.name for p in (out / "videos").glob("*.gif"))
        assert len(gifs) == 6 and all((out / "videos" / g).stat().st_size > 10_000 for g in gifs)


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
    assert (p.obs_dim, p.action_dim) == (101, 9)  # the quick preset's shared actions
    assert p.metadata["env_id"] == "HexapodCPG-v0" and p.metadata["output"] == "clip"
    assert json.loads(p.metadata["env_kwargs"]) == {"action_mode": "shared", "max_episode_s": 2.0}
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
