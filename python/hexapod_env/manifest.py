"""The provenance of a committed figure: ``manifest.json`` beside a producer's outputs, with
the command line, the commit (and whether the tree was dirty), the machine, its load at the
start and the end, the start and end times, the seeds and the package versions that matter.

    m = Manifest.start(seeds=[...])
    ...  # produce the figures
    m.finish(out_dir)  # writes out_dir/manifest.json

A shell producer brackets its work with the command line instead::

    python -m hexapod_env.manifest begin OUT --command "bash scripts/quick.sh" --seeds 0 1 2
    ...
    python -m hexapod_env.manifest end OUT

With ``producer=`` (``--producer``), the source paths come from that producer's entry in
``results/producers.toml``, the registry ``scripts/reproduce.sh`` runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

#: The registry of producers (module doc), in a checkout of the repository.
PRODUCERS = Path(__file__).resolve().parents[2] / "results" / "producers.toml"

#: The packages whose versions a figure may depend on.
PACKAGES = ("mujoco", "numpy", "gymnasium", "stable-baselines3", "torch", "scipy")


def _git(*args: str) -> str:
    """``git ARGS`` in the repository this module is part of (wherever the caller runs)."""
    try:
        return subprocess.run(
            ["git", *args], cwd=PRODUCERS.parents[1], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def source_state() -> tuple[str, bool]:
    """The checkout's commit (short) and whether tracked files differ from it."""
    return _git("rev-parse", "--short", "HEAD"), bool(
        _git("status", "--porcelain", "--untracked-files=no")
    )


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _load() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def _versions() -> dict[str, str]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


def producer_sources(name: str, registry: Path = PRODUCERS) -> list[str]:
    """The source globs of producer ``name`` in ``registry``, each ``@group`` expanded from
    its ``[globs]`` table. ``KeyError`` naming the allowed producers when it has none."""
    import tomllib

    table = tomllib.loads(registry.read_text())
    producers = table.get("producer", {})
    if name not in producers:
        raise KeyError(f"producer {name!r} is not in {registry.name}; allowed: {sorted(producers)}")
    return expand_sources(producers[name].get("sources", []), table.get("globs", {}))


def expand_sources(sources: list[str], groups: dict[str, list[str]]) -> list[str]:
    """``sources`` with each ``@group`` replaced by its globs in ``groups`` (a registry's
    ``[globs]`` table), in order, each glob once; ``KeyError`` for an unknown group."""
    out: list[str] = []
    for src in sources:
        for item in groups[src[1:]] if src.startswith("@") else [src]:
            if item not in out:
                out.append(item)
    return out


@dataclass
class Manifest:
    """What a producer records of its run (module doc)."""

    command: list[str]
    commit: str
    dirty: bool
    machine: dict[str, Any]
    load_start: list[float]
    started: str
    seeds: list[int]
    packages: dict[str, str]
    sources: list[str] = field(default_factory=list)
    load_end: list[float] = field(default_factory=list)
    finished: str = ""
    #: Anything the fields above cannot say (e.g. a manifest written after the run).
    note: str = ""
    #: The producer's name in ``results/producers.toml``, if it has one.
    producer: str = ""

    @classmethod
    def start(
        cls, seeds: list[int], sources: list[str] | None = None, producer: str = ""
    ) -> Manifest:
        """The manifest of a run starting now, with the `seeds` it uses and the `sources`
        (paths or globs) its figures depend on; with `producer`, its registry's sources
        follow them."""
        sources = list(sources or [])
        if producer:
            sources += [s for s in producer_sources(producer) if s not in sources]
        commit, dirty = source_state()
        return cls(
            # The interpreter's own arguments too (``-m module``), not the script's path.
            command=["python", *getattr(sys, "orig_argv", sys.argv)[1:]],
            commit=commit,
            dirty=dirty,
            machine={"cores": os.cpu_count(), "cpu": _cpu_model()},
            load_start=_load(),
            started=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            seeds=list(seeds),
            packages=_versions(),
            sources=sources,
            producer=producer,
        )

    def finish(self, out_dir: Path) -> Path:
        """Records the end and writes ``out_dir/manifest.json``; returns its path."""
        self.load_end = _load()
        self.finished = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / "manifest.json"
        path.write_text(json.dumps(asdict(self), indent=2) + "\n")
        return path

    def publish(
        self, out_dir: Path, name: str, doc: Any, text: str | None = None, indent: int = 2
    ) -> Path:
        """Writes a producer's outputs, then its manifest: ``out_dir/name.json`` (``doc``),
        ``out_dir/name.md`` (``text``, when given) and ``out_dir/manifest.json``
        (``finish``); returns the JSON file's path."""
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"{name}.json"
        path.write_text(json.dumps(doc, indent=indent) + "\n")
        if text is not None:
            (out_dir / f"{name}.md").write_text(text)
        self.finish(out_dir)
        return path


def changed_sources(manifest: dict[str, Any], extra: list[str] | None = None) -> list[str]:
    """The files under the manifest's source globs (and ``extra``) that differ between its
    commit and the checkout's working tree: empty when its figures are current.
    ``ValueError`` when the commit is not in the checkout's history."""
    commit = str(manifest.get("commit", "")).split("+")[0]
    if _git("cat-file", "-e", f"{commit}^{{commit}}") == "unknown" or not commit:
        raise ValueError(f"commit {commit!r} is not in this checkout's history")
    globs = list(dict.fromkeys([*manifest.get("sources", []), *(extra or [])]))
    if not globs:
        return []
    out = _git("diff", "--name-only", commit, "--", *(f":(glob){g}" for g in globs))
    return [line for line in out.splitlines() if line]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hexapod_env.manifest", description=__doc__)
    p.add_argument("stage", choices=["begin", "end"])
    p.add_argument("out", type=Path, help="the producer's output folder")
    p.add_argument("--command", help="the producer's command line (begin)")
    p.add_argument("--seeds", type=int, nargs="*", default=[], help="seeds it uses (begin)")
    p.add_argument("--sources", nargs="*", default=[], help="source paths or globs (begin)")
    p.add_argument("--producer", default="", help="its name in results/producers.toml (begin)")
    a = p.parse_args(argv)
    path = a.out / "manifest.json"
    if a.stage == "begin":
        try:
            m = Manifest.start(a.seeds, a.sources, a.producer)
        except KeyError as e:
            print(f"error: {e.args[0]}", file=sys.stderr)
            return 2
        if a.command:
            m.command = a.command.split()
        a.out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(m), indent=2) + "\n")
        return 0
    if not path.is_file():
        print(f"error: {path}: no manifest begun there", file=sys.stderr)
        return 2
    m = Manifest(**json.loads(path.read_text()))
    m.finish(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
