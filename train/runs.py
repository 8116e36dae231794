"""A run folder: its config, model and normalisation statistics, loaded with clear errors.

Layout of ``runs/NAME/``::

    config.yml            the resolved config (algo, env id, preset, seed, hyperparameters)
    spec.toml             the env's resolved pipeline spec (hexapod_core::spec)
    model.zip             the final model          vecnormalize.pkl       its statistics
    best_model.zip        the best evaluated model best_vecnormalize.pkl  its statistics
    warm_start_model.zip  the behaviour-cloned policy before RL, warm_start_vecnormalize.pkl
    checkpoints/          model_N_steps.zip and model_vecnormalize_N_steps.pkl (resume)
    eval/evaluations.npz  EvalCallback's log;  evaluation.json: the run's own evaluation
    tb/                   tensorboard logs
    .lock                 held by the training writing the folder (train/durable.py)
"""

from __future__ import annotations

import pickle
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml


class RunError(RuntimeError):
    """A run folder that cannot be loaded; the message says which file and why."""


@dataclass
class Run:
    """A loaded run: config, model and normalisation statistics."""

    path: Path
    config: dict[str, Any]
    model: Any
    vecnormalize: Any

    @property
    def env_id(self) -> str:
        return str(self.config["env_id"])

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.config["hyperparams"].get("env_kwargs") or {})


def read_config(path: Path) -> dict[str, Any]:
    cfg_path = path / "config.yml"
    if not cfg_path.is_file():
        raise RunError(f"{cfg_path}: missing; is {path} a run folder written by train.train?")
    try:
        cfg = yaml.safe_load(cfg_path.read_text())
    except yaml.YAMLError as e:
        raise RunError(f"{cfg_path}: not valid YAML ({e})") from None
    for key in ("algo", "env_id", "hyperparams"):
        if not isinstance(cfg, dict) or key not in cfg:
            raise RunError(f"{cfg_path}: has no {key!r}")
    return cfg


#: The models a run folder keeps: which → (model file, statistics file).
MODELS = {
    "best": ("best_model.zip", "best_vecnormalize.pkl"),
    "final": ("model.zip", "vecnormalize.pkl"),
    "warm_start": ("warm_start_model.zip", "warm_start_vecnormalize.pkl"),
}
#: The model a run is loaded, evaluated and exported with unless told another.
DEFAULT_MODEL = "best"


def files(path: Path, which: str) -> tuple[Path, Path]:
    """The model and statistics files of ``which`` ("best", "final" or "warm_start")."""
    if which not in MODELS:
        raise RunError(f"which = {which!r}: expected one of {', '.join(MODELS)}")
    model, stats = MODELS[which]
    return path / model, path / stats


def load_vecnormalize(stats: Path) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    if not stats.is_file():
        raise RunError(f"{stats}: normalisation statistics missing (written with the model)")
    try:
        with stats.open("rb") as f:
            vn = pickle.load(f)
    except Exception as e:  # noqa: BLE001 - any unpickling failure means a bad file
        raise RunError(f"{stats}: not readable ({type(e).__name__}: {e})") from None
    if not isinstance(vn, VecNormalize):
        raise RunError(f"{stats}: holds a {type(vn).__name__}, not VecNormalize statistics")
    return vn


#: The members every stable-baselines3 model archive holds. A torn archive can still open as
#: a zip: its tail may be the nested torch archive of ``policy.pth``, whose own directory
#: ``zipfile`` then finds.
SB3_MEMBERS = ("data", "policy.pth")


def check_model_file(model_file: Path) -> None:
    """Refuses a model file that is missing, not a zip archive, without the members of a
    stable-baselines3 model, or with a member failing its CRC, with a RunError naming it."""
    if not model_file.is_file():
        raise RunError(f"{model_file}: missing (training did not finish?)")
    try:
        with zipfile.ZipFile(model_file) as z:
            missing = [m for m in SB3_MEMBERS if m not in z.namelist()]
            bad = None if missing else z.testzip()
    except (zipfile.BadZipFile, OSError) as e:
        raise RunError(f"{model_file}: not a stable-baselines3 model ({e})") from None
    if missing:
        raise RunError(
            f"{model_file}: not a stable-baselines3 model (no {', '.join(missing)} in the "
            "archive: a torn or foreign file)"
        )
    if bad is not None:
        raise RunError(f"{model_file}: damaged (member {bad!r} fails its CRC)")


#: A checkpoint's model and statistics files, by the number of env steps it was taken at.
CHECKPOINT_MODEL = re.compile(r"model_(\d+)_steps\.zip")


def checkpoint_files(run: Path, steps: int) -> tuple[Path, Path]:
    d = run / "checkpoints"
    return d / f"model_{steps}_steps.zip", d / f"model_vecnormalize_{steps}_steps.pkl"


def newest_checkpoint(run: Path) -> tuple[int, Path, Path, list[str]] | None:
    """The newest checkpoint whose model and statistics both load: (steps, model, statistics,
    why each newer one was skipped), or None when there is none."""
    found = sorted(
        (
            int(m.group(1))
            for f in (run / "checkpoints").glob("model_*_steps.zip")
            if (m := CHECKPOINT_MODEL.fullmatch(f.name))
        ),
        reverse=True,
    )
    skipped: list[str] = []
    for steps in found:
        model, stats = checkpoint_files(run, steps)
        try:
            check_model_file(model)
            load_vecnormalize(stats)
        except RunError as e:
            skipped.append(str(e))
            continue
        return steps, model, stats, skipped
    return None


def load_run(path: str | Path, which: str = DEFAULT_MODEL, env_id: str | None = None) -> Run:
    """Loads a run; ``env_id``, when given, must be the env the run was trained on."""
    path = Path(path)
    cfg = read_config(path)
    if env_id is not None and cfg["env_id"] != env_id:
        raise RunError(f"{path} was trained on {cfg['env_id']!r}, not {env_id!r}")
    model_file, stats = files(path, which)
    if which == "best" and not model_file.is_file():
        model_file, stats = files(path, "final")
    check_model_file(model_file)
    vn = load_vecnormalize(stats)
    from stable_baselines3 import PPO, SAC

    algo = {"ppo": PPO, "sac": SAC}.get(cfg["algo"])
    if algo is None:
        raise RunError(f"{path / 'config.yml'}: algo = {cfg['algo']!r}: expected ppo or sac")
    try:
        model = algo.load(model_file, device="cpu")
    except Exception as e:  # noqa: BLE001 - torch and zip errors alike mean a corrupt file
        raise RunError(f"{model_file}: cannot be loaded ({type(e).__name__}: {e})") from None
    if model.observation_space.shape != vn.observation_space.shape:
        raise RunError(
            f"{model_file} takes observations of shape {model.observation_space.shape} but "
            f"{stats} normalises {vn.observation_space.shape}"
        )
    return Run(path, cfg, model, vn)


class TrainedPolicy:
    """A run's policy with the interface of the baselines: ``predict(raw_obs)``."""

    def __init__(self, run: Run) -> None:
        self.run = run
        self.model = run.model
        self.vn = run.vecnormalize

    def predict(
        self,
        obs: npt.ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], None]:
        o = self.vn.normalize_obs(np.asarray(obs, dtype=np.float64))
        action, _ = self.model.predict(o, deterministic=deterministic)
        return np.clip(action, -1.0, 1.0).astype(np.float32), None
