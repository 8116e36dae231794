"""Export a run's actor to a torch-free policy file the Rust core runs.

``python -m train.export --run runs/NAME [--which best|final] [--out FILE]``

The file is format ``hexapod-policy`` version 1 (safetensors; the layout is documented in
``rust/hexapod-core/src/policy.rs``): the actor's linear layers, VecNormalize's observation
mean, variance, clip and epsilon, the env id and the run's resolved pipeline spec
(``pipeline_spec``, the one record of how the policy acts and observes) as metadata, and a
CRC-32 of the data (``data_crc32``) the reader verifies. PPO's action is
its Gaussian mean clipped to [-1, 1]; SAC's is tanh of its mean, as SB3's deterministic
``predict`` computes them.
"""

from __future__ import annotations

import argparse
import struct
import sys
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from train.runs import DEFAULT_MODEL

FORMAT = "hexapod-policy"
VERSION = "1"
CHECKSUM_KEY = "data_crc32"


def policy_bytes(tensors: dict[str, npt.NDArray[Any]], metadata: dict[str, str]) -> bytes:
    """The safetensors file of ``tensors`` and ``metadata`` plus ``data_crc32``: zlib's CRC-32
    of the data section (every byte after the JSON header), which the Rust reader checks."""
    from safetensors.numpy import save

    first = save(tensors, metadata=metadata)
    crc = f"{zlib.crc32(_data_section(first)):08x}"
    out = save(tensors, metadata={**metadata, CHECKSUM_KEY: crc})
    if _data_section(out) != _data_section(first):  # the layout does not depend on metadata
        raise ValueError("safetensors wrote the data section differently the second time")
    return out


def _data_section(file: bytes) -> bytes:
    n = struct.unpack("<Q", file[:8])[0]
    return file[8 + n :]


def actor_layers(model: Any) -> tuple[list[Any], str, str]:
    """The actor's ``nn.Linear`` layers in order, its activation and its output op."""
    import torch

    policy = model.policy
    if hasattr(policy, "mlp_extractor"):  # PPO / A2C: ActorCriticPolicy
        body = policy.mlp_extractor.policy_net
        head = policy.action_net
        output = "clip"
    elif hasattr(policy, "actor"):  # SAC: the squashed Gaussian actor
        body = policy.actor.latent_pi
        head = policy.actor.mu
        output = "tanh"
    else:
        raise ValueError(f"cannot export a {type(policy).__name__}: expected PPO or SAC")
    layers = [m for m in body if isinstance(m, torch.nn.Linear)] + [head]
    acts = {type(m) for m in body if not isinstance(m, torch.nn.Linear)}
    names = {torch.nn.Tanh: "tanh", torch.nn.ReLU: "relu"}
    if len(acts) > 1 or (acts and next(iter(acts)) not in names):
        raise ValueError(f"activations {acts}: only one of tanh or relu can be exported")
    activation = names[next(iter(acts))] if acts else "tanh"
    extractor = getattr(policy, "features_extractor", None)
    if extractor is not None and type(extractor).__name__ != "FlattenExtractor":
        raise ValueError(f"features extractor {type(extractor).__name__}: only Flatten exports")
    return layers, activation, output


def export(run_dir: Path, out: Path, which: str = DEFAULT_MODEL) -> Path:
    from train.runs import load_run

    run = load_run(run_dir, which)
    layers, activation, output = actor_layers(run.model)
    vn = run.vecnormalize
    n = int(np.prod(run.model.observation_space.shape))
    if vn.norm_obs:
        mean = np.asarray(vn.obs_rms.mean, dtype=np.float64)
        var = np.asarray(vn.obs_rms.var, dtype=np.float64)
        clip = float(vn.clip_obs)
    else:  # identity: (obs − 0) / sqrt((1 − ε) + ε)
        mean, var, clip = np.zeros(n), np.full(n, 1.0 - vn.epsilon), 1e300
    tensors: dict[str, npt.NDArray[Any]] = {"obs_mean": mean, "obs_var": var}
    for i, lin in enumerate(layers):
        tensors[f"layer.{i}.weight"] = lin.weight.detach().cpu().numpy().copy()
        tensors[f"layer.{i}.bias"] = lin.bias.detach().cpu().numpy().copy()
    metadata = {
        "format": FORMAT,
        "version": VERSION,
        "activation": activation,
        "output": output,
        "obs_clip": repr(clip),
        "obs_epsilon": repr(float(vn.epsilon)),
        "algo": run.config["algo"],
        "env_id": run.env_id,
        "obs_dim": str(n),
        "action_dim": str(int(np.prod(run.model.action_space.shape))),
        "source": f"{run_dir.name}/{which}",
    }
    # The pipeline spec the run's env resolved to (hexapod_core::spec): `hexapod replay`
    # refuses the policy on a robot whose config differs from it, naming the field.
    spec = run_dir / "spec.toml"
    metadata["pipeline_spec"] = (
        spec.read_text() if spec.exists() else _resolved_spec(run.env_kwargs)
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(policy_bytes(tensors, metadata))
    return out


def _resolved_spec(env_kwargs: dict[str, Any]) -> str:
    """The spec of a run folder without ``spec.toml``: the env's, from its options."""
    from hexapod_env.envs.cpg_env import HexapodCPGEnv

    return HexapodCPGEnv(**env_kwargs).batch.spec_toml


class RustPolicy:
    """An exported policy run by the Rust core, with the baselines' ``predict(obs)``."""

    def __init__(self, path: str | Path) -> None:
        from hexapod_env.core import Policy

        self.policy = Policy(str(path))
        self.metadata = self.policy.metadata

    def predict(
        self,
        obs: npt.ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[npt.NDArray[np.float32], None]:
        a = self.policy.act(np.asarray(obs, dtype=np.float64).reshape(-1))
        return a.astype(np.float32), None


def main(argv: list[str] | None = None) -> int:
    from train.runs import RunError

    p = argparse.ArgumentParser(
        prog="python -m train.export",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--run", type=Path, required=True)
    p.add_argument("--which", default=DEFAULT_MODEL, choices=["best", "final"])
    p.add_argument("--out", type=Path, help="default RUN/policy.safetensors")
    a = p.parse_args(argv)
    out = a.out or a.run / "policy.safetensors"
    try:
        export(a.run, out, a.which)
    except (RunError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"policy written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
