"""Hyperparameters from ``train/hyperparams/{algo}.yml`` and the resolved run config."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"
ALGOS = ("ppo", "sac")
#: Keys of a preset that are not keyword arguments of the algorithm.
RUN_KEYS = (
    "total_timesteps",
    "n_envs",
    "env_kwargs",
    "normalize",
    "warm_start",
    "eval_freq",
    "eval_episodes",
    "checkpoint_freq",
)
#: A tiny training's overrides of a preset (``python -m train.train --set``): one env, one
#: rollout of 256 env steps per update, one epoch, a warm start of 64 steps, and one
#: evaluation episode of 2 s and a checkpoint every 256 env steps. What the tests and the
#: kill soak train (with their own ``--timesteps``): a whole run in seconds.
TINY_SETS = (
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
)


class ConfigError(ValueError):
    """A hyperparameter file, preset or run config that cannot be used."""


def load_hyperparams(algo: str, env_id: str, preset: str) -> dict[str, Any]:
    """The preset of ``env_id`` in ``{algo}.yml``, as a fresh dict."""
    if algo not in ALGOS:
        raise ConfigError(f"algo = {algo!r}: expected one of {', '.join(ALGOS)}")
    path = HYPERPARAMS / f"{algo}.yml"
    table = yaml.safe_load(path.read_text())
    if env_id not in table:
        raise ConfigError(f"{path.name} has no entry for env id {env_id!r}: has {list(table)}")
    presets = table[env_id]
    if preset not in presets:
        raise ConfigError(
            f"{path.name}: env {env_id!r} has no preset {preset!r}: has {list(presets)}"
        )
    return copy.deepcopy(presets[preset])


def resolve(
    algo: str, env_id: str, preset: str, seed: int, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The run config written to ``config.yml``: the preset with overrides applied."""
    hp = load_hyperparams(algo, env_id, preset)
    for key, value in (overrides or {}).items():
        *parents, leaf = key.split(".")
        node = hp
        for k in parents:  # "warm_start.steps" sets hp["warm_start"]["steps"]
            if not isinstance(node.get(k), dict):
                raise ConfigError(f"override {key!r}: {k!r} is not a table of the preset")
            node = node[k]
        node[leaf] = value
    missing = [k for k in ("total_timesteps", "n_envs", "policy") if k not in hp]
    if missing:
        raise ConfigError(f"preset {preset!r} of {algo}.yml lacks {', '.join(missing)}")
    return {
        "algo": algo,
        "env_id": env_id,
        "preset": preset,
        "seed": seed,
        "hyperparams": hp,
    }


def algo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The algorithm's keyword arguments of a preset (everything but the run keys)."""
    kwargs = {k: v for k, v in hp.items() if k not in RUN_KEYS}
    pk = dict(kwargs.get("policy_kwargs") or {})
    if "activation_fn" in pk:
        import torch

        names = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
        if pk["activation_fn"] not in names:
            raise ConfigError(
                f"policy_kwargs.activation_fn = {pk['activation_fn']!r}: expected tanh or relu"
            )
        pk["activation_fn"] = names[pk["activation_fn"]]
    kwargs["policy_kwargs"] = pk
    return kwargs


def cli_overrides(items: list[str], timesteps: int | None) -> dict[str, Any]:
    """The hyperparameter overrides of a command line: ``--set KEY=YAML`` items (dotted keys
    reach nested tables) and ``--timesteps``; ``ValueError`` names an item without ``=``."""
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        overrides[key] = yaml.safe_load(value)
    if timesteps is not None:
        overrides["total_timesteps"] = timesteps
    return overrides
