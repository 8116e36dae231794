"""Ray for this project: connecting to a cluster, shipping ``train/`` to its nodes, and
checking that every node runs the same versions (``pip install ".[cluster]"``).

Only the cluster modules import Ray (this one, ``train/sweep.py``, ``train/ray_vec_env.py``
and ``train/env_actor.py``); the rest of the project runs without it.

``python -m train.cluster --address auto`` prints every node's versions (Python, the
``hexapod_env`` build, Ray, MuJoCo, Gymnasium, NumPy, stable-baselines3, torch) next to this
machine's and exits 1, naming the node and the package, when one differs or is missing.
``train.sweep`` and ``train.train --env-workers`` make the same check before they start.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

#: Where a driver finds the cluster: "local" starts a Ray instance on this machine, "auto"
#: joins the one ``ray start`` runs here, HOST:PORT joins that head.
ADDRESS_HELP = "local (start Ray here), auto (the cluster `ray start` joined) or HOST:PORT"
#: Distributions an env actor needs on its node (train/env_actor.py).
ENV_PACKAGES = ("hexapod-env", "ray", "numpy", "mujoco", "gymnasium")
#: Distributions a sweep's trial needs on its node (a whole train.train run).
TRAIN_PACKAGES = (*ENV_PACKAGES, "stable-baselines3", "torch", "pyyaml", "safetensors")
#: Seconds to wait for a version probe on every node.
PROBE_TIMEOUT_S = 120.0
TRAIN_DIR = Path(__file__).resolve().parent
#: With this environment variable at 0, Ray binds and connects on the loopback only (its
#: single-machine mode; ``ray start --address`` then refuses to add a node).
LOOPBACK_ONLY = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


class ClusterError(RuntimeError):
    """Ray missing, a cluster that cannot be reached, or nodes that differ."""


def require_ray() -> Any:
    """The ``ray`` module, or a clear error naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ClusterError(
            "Ray is not installed: pip install '.[cluster]' (the same wheel and extras on "
            "every node; docs/cluster.md)"
        ) from None
    return ray


def _core_build() -> str | None:
    """The first 12 hex digits of the SHA-256 of the built ``hexapod_env._core`` extension:
    the same wheel on two nodes gives the same digest."""
    try:
        import hexapod_env._core as core
    except ImportError:
        return None
    f = core.__file__
    if f is None:
        return None
    return hashlib.sha256(Path(f).read_bytes()).hexdigest()[:12]


def versions(packages: tuple[str, ...] = TRAIN_PACKAGES) -> dict[str, str | None]:
    """This process's versions: Python, each distribution (None when missing) and the
    ``hexapod_env`` extension's build digest."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    out["hexapod_env build"] = _core_build() if "hexapod-env" in packages else None
    return out


def differences(reference: dict[str, str | None], nodes: list[dict[str, Any]]) -> list[str]:
    """One line per node and package whose version differs from ``reference`` (this
    machine's) or is missing; empty when every node matches."""
    problems = []
    for node in nodes:
        where = f"node {node['ip']} ({node['node_id'][:8]})"
        for key, want in reference.items():
            have = node["versions"].get(key)
            if have == want:
                continue
            if have is None:
                problems.append(f"{where}: {key} is missing (this machine has {want})")
            else:
                problems.append(f"{where}: {key} {have} (this machine has {want})")
    return problems


def _probe(packages: tuple[str, ...]) -> dict[str, Any]:
    ray = require_ray()
    return {
        "node_id": ray.get_runtime_context().get_node_id(),
        "ip": ray.util.get_node_ip_address(),
        "cpus": os.cpu_count(),
        "versions": versions(packages),
    }


def node_versions(packages: tuple[str, ...] = TRAIN_PACKAGES) -> list[dict[str, Any]]:
    """Every alive node's versions, from a zero-CPU task pinned to it."""
    ray = require_ray()
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    probe = ray.remote(num_cpus=0, max_retries=0)(_probe)
    nodes = [n for n in ray.nodes() if n["Alive"]]
    refs = [
        probe.options(
            scheduling_strategy=NodeAffinitySchedulingStrategy(node_id=n["NodeID"], soft=False)
        ).remote(packages)
        for n in nodes
    ]
    try:
        return list(ray.get(refs, timeout=PROBE_TIMEOUT_S))
    except ray.exceptions.GetTimeoutError:
        raise ClusterError(
            f"the version probe did not answer within {PROBE_TIMEOUT_S:.0f} s on every node"
        ) from None
    except ray.exceptions.RayTaskError as e:
        raise ClusterError(f"the version probe failed on a node: {e}") from None


def check_nodes(packages: tuple[str, ...] = TRAIN_PACKAGES) -> list[dict[str, Any]]:
    """Every node's versions; a ``ClusterError`` naming each node and package that differ
    from this machine's."""
    nodes = node_versions(packages)
    problems = differences(versions(packages), nodes)
    if problems:
        raise ClusterError(
            "the cluster's nodes differ from this machine (install the same wheel and "
            "extras on every node; docs/cluster.md):\n  " + "\n  ".join(problems)
        )
    return nodes


def connect(address: str | None = None) -> Any:
    """Joins (or, for ``"local"``, starts) a Ray cluster, unless this process already has
    one, with ``train/`` shipped to every node (a runtime env's ``py_modules``). ``None``
    takes ``RAY_ADDRESS``, else a cluster started here with ``ray start``, else starts one."""
    if address is not None and address not in ("local", "auto") and ":" not in address:
        raise ClusterError(f"address = {address!r}: expected {ADDRESS_HELP}")
    if address == "local" and "ray" not in sys.modules:
        # Ray's switch for single-machine instances (read when Ray is imported): every
        # address is the loopback.
        os.environ.setdefault(LOOPBACK_ONLY, "0")
    ray = require_ray()
    if ray.is_initialized():
        return ray
    # A Ray this process starts sends no usage report off the machine; "local" has no
    # dashboard either.
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    kwargs: dict[str, Any] = {"include_dashboard": False} if address == "local" else {}
    try:
        ray.init(
            address=address,
            runtime_env={"py_modules": [str(TRAIN_DIR)]},
            logging_level="warning",
            log_to_driver=True,
            **kwargs,
        )
    except ConnectionError as e:
        raise ClusterError(f"cannot reach the Ray cluster at {address!r}: {e}") from None
    return ray


def _format(nodes: list[dict[str, Any]], reference: dict[str, str | None]) -> str:
    keys = list(reference)
    rows = [["package", "this machine", *(f"{n['ip']} ({n['node_id'][:8]})" for n in nodes)]]
    for k in keys:
        rows.append([k, str(reference[k]), *(str(n["versions"].get(k)) for n in nodes)])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m train.cluster", description=__doc__)
    p.add_argument("--address", default="auto", help=ADDRESS_HELP)
    a = p.parse_args(argv)
    try:
        ray = connect(a.address)
        reference = versions()
        nodes = node_versions()
    except ClusterError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(_format(nodes, reference))
    problems = differences(reference, nodes)
    for line in problems:
        print(f"differs: {line}", file=sys.stderr)
    ray.shutdown()
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
