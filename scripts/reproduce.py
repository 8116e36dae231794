"""Regenerates the committed figures by target, or smoke-tests every producer.

    bash scripts/reproduce.sh --list              # the targets, their producers and minutes
    bash scripts/reproduce.sh measure bench       # regenerate those targets' figures
    bash scripts/reproduce.sh --only stability    # regenerate those producers' figures
    bash scripts/reproduce.sh --stale [--list]    # regenerate (or name) the stale figures
    bash scripts/reproduce.sh --smoke [--keep D]  # every producer at a tiny size

The producers, their commands (run by ``bash -c`` from the repository's root), smoke
commands, output folders and sources are those of ``results/producers.toml``. A full run
writes into the committed folders (``results/…``), each with its ``manifest.json``.
``--smoke`` runs every producer's ``smoke`` command with ``OUT`` replaced by a folder of its
own under a temporary directory (or ``--keep D``), and fails unless each exits 0 and leaves
a ``manifest.json`` naming that producer; it writes nothing under ``results/``. The test
command runs ``--smoke``. ``--only NAME …`` picks producers instead of whole targets, for a
full run or a smoke; ``--stale`` picks the producers with a stale output (sources changed
after its manifest's commit, as ``tests/test_results.py`` finds them), so that a
regeneration cut short goes on where it stopped. A full run orders its producers so that
each runs after those it reads the written files of (the estimator after the calibration,
say), whatever order the targets are given in.
"""

from __future__ import annotations

import argparse
import fnmatch
import functools
import json
import shlex
import subprocess
import sys
import tempfile
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
REGISTRY = ROOT / "results" / "producers.toml"


def producers(registry: Path = REGISTRY) -> dict[str, dict[str, Any]]:
    """The registry's producers by name, in file order."""
    return dict(tomllib.loads(registry.read_text())["producer"])


def targets(table: dict[str, dict[str, Any]]) -> dict[str, list[str]]:
    """The producers of each target, in file order."""
    out: dict[str, list[str]] = {}
    for name, p in table.items():
        out.setdefault(p["target"], []).append(name)
    return out


@functools.cache
def _groups() -> dict[str, list[str]]:
    """The registry's ``[globs]`` table (the ``@group`` a source may name)."""
    return dict(tomllib.loads(REGISTRY.read_text()).get("globs", {}))


def inputs_of(table: dict[str, dict[str, Any]], name: str) -> list[str]:
    """The producers whose written files (``also``: the calibration, the damage rule) are
    among producer ``name``'s sources, in file order."""
    from hexapod_env.manifest import expand_sources

    globs = expand_sources(table[name].get("sources", []), _groups())
    return [
        other
        for other, p in table.items()
        if other != name and any(fnmatch.fnmatch(f, g) for f in p.get("also", []) for g in globs)
    ]


def run_order(table: dict[str, dict[str, Any]], names: list[str]) -> list[str]:
    """``names`` reordered so that a producer runs after those of ``names`` whose written
    files it reads (``inputs_of``), otherwise in the order given."""
    done: list[str] = []

    def visit(n: str, path: tuple[str, ...]) -> None:
        if n in done:
            return
        if n in path:
            raise ValueError(f"producers read each other's files: {' -> '.join((*path, n))}")
        for m in inputs_of(table, n):
            if m in names:
                visit(m, (*path, n))
        done.append(n)

    for n in names:
        visit(n, ())
    return done


def owner(table: dict[str, dict[str, Any]], folder: str) -> str | None:
    """The producer whose output folder holds ``folder`` (relative to the root)."""
    owners = [n for n, p in table.items() if f"{folder}/".startswith(f"{p['out']}/")]
    return owners[0] if owners else None


def stale_producers(table: dict[str, dict[str, Any]]) -> list[str]:
    """The producers with an output whose sources changed after its manifest's commit, or
    with no manifest, in file order: what a regeneration still has to run."""
    from hexapod_env.manifest import changed_sources, producer_sources

    stale = {n for n, p in table.items() if not (ROOT / p["out"] / "manifest.json").is_file()}
    for path in sorted((ROOT / "results").rglob("manifest.json")):
        name = owner(table, path.parent.relative_to(ROOT).as_posix())
        if name is None or name in stale:
            continue
        if changed_sources(json.loads(path.read_text()), producer_sources(name)):
            stale.add(name)
    return [n for n in table if n in stale]


def _run(name: str, command: str, timeout_s: float) -> tuple[int, float, str]:
    t0 = time.monotonic()
    try:
        r = subprocess.run(
            ["bash", "-c", command],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
        code, tail = r.returncode, (r.stdout + r.stderr)[-1500:]
    except subprocess.TimeoutExpired:
        code, tail = -1, f"{name}: no end after {timeout_s:.0f} s"
    return code, time.monotonic() - t0, tail


def _smoke_one(name: str, p: dict[str, Any], base: Path) -> tuple[str, float, str]:
    """One producer's smoke: its problem ("" when none), seconds and output's tail."""
    out = base / name
    out.mkdir(parents=True, exist_ok=True)
    command = p["smoke"].replace("OUT", shlex.quote(str(out)))
    code, seconds, tail = _run(name, command, 600.0)
    manifest = out / "manifest.json"
    problem = ""
    if code != 0:
        problem = f"exit {code}"
    elif not manifest.is_file():
        problem = f"no manifest.json in {out}"
    elif json.loads(manifest.read_text()).get("producer") != name:
        problem = f"{manifest} does not name producer {name!r}"
    return problem, seconds, tail


def smoke(table: dict[str, dict[str, Any]], base: Path, only: list[str], jobs: int) -> int:
    """Runs every producer's smoke command (or those in ``only``) under ``base``, ``jobs``
    at a time."""
    names = [n for n in table if not only or n in only]
    t0 = time.monotonic()
    failed: list[str] = []
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {n: pool.submit(_smoke_one, n, table[n], base) for n in names}
        for name in names:
            problem, seconds, tail = futures[name].result()
            verdict = "ok" if not problem else "FAILED, " + problem
            print(f"smoke {name}: {verdict} ({seconds:.1f} s)", flush=True)
            if problem:
                failed.append(name)
                print(tail, file=sys.stderr)
    wall = time.monotonic() - t0
    print(f"smoke: {len(names) - len(failed)} of {len(names)} producers ok in {wall:.0f} s")
    return 1 if failed else 0


def full(table: dict[str, dict[str, Any]], names: list[str], only: tuple[str, ...] = ()) -> int:
    """Runs the full command of every producer of the targets ``names``, then of the
    producers ``only``; a producer after those of them whose written files it reads
    (``run_order``)."""
    by_target = targets(table)
    unknown = [n for n in names if n not in by_target]
    if unknown:
        print(f"error: unknown target {unknown}; allowed: {sorted(by_target)}", file=sys.stderr)
        return 2
    asked = [n for t in names for n in by_target[t]]
    asked += [n for n in only if n not in asked]
    for name in run_order(table, asked):
        p = table[name]
        print(f"{p['target']}/{name}: {p['command']} (about {p['minutes']} min)", flush=True)
        code = subprocess.run(["bash", "-c", p["command"]], cwd=ROOT).returncode
        if code != 0:
            print(f"error: {name} exited {code}", file=sys.stderr)
            return code
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("targets", nargs="*", help="targets to regenerate (see --list)")
    p.add_argument("--list", action="store_true", help="print the targets and producers")
    p.add_argument("--smoke", action="store_true", help="every producer at a tiny size")
    p.add_argument("--only", nargs="+", default=[], help="these producers (see --list)")
    p.add_argument("--keep", type=Path, help="with --smoke: write under this folder")
    p.add_argument("--jobs", type=int, default=2, help="with --smoke: producers at a time")
    p.add_argument(
        "--stale",
        action="store_true",
        help="the producers whose figures are stale (with --list: name them, in run order)",
    )
    a = p.parse_args(argv)
    table = producers()
    if a.stale:
        names = run_order(table, stale_producers(table))
        if a.list or not (names or a.only or a.targets):
            minutes = sum(table[n]["minutes"] for n in names)
            print(f"stale (about {minutes} min, in run order): {', '.join(names) or 'none'}")
            return 0
        a.only = [*a.only, *(n for n in names if n not in a.only)]
    if a.list or (not a.smoke and not a.targets and not a.only):
        for target, names in targets(table).items():
            minutes = sum(table[n]["minutes"] for n in names)
            print(f"{target} (about {minutes} min): {', '.join(names)}")
        return 0
    unknown = [n for n in a.only if n not in table]
    if unknown:
        print(f"error: unknown producer {unknown}; allowed: {list(table)}", file=sys.stderr)
        return 2
    if a.smoke:
        if a.keep is not None:
            return smoke(table, a.keep.resolve(), a.only, a.jobs)
        with tempfile.TemporaryDirectory(prefix="hexapod_smoke_") as tmp:
            return smoke(table, Path(tmp), a.only, a.jobs)
    return full(table, a.targets, tuple(a.only))


if __name__ == "__main__":
    sys.exit(main())
