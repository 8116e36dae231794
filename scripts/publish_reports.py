"""Publish a training script's reports into their committed folder under ``results/``.

    .venv/bin/python -m scripts.publish_reports quick     # out/quick → results/quick_preset
    .venv/bin/python -m scripts.publish_reports robust    # out/robust → results/robust_report
    .venv/bin/python -m scripts.publish_reports posture   # out/posture → results/posture_report
    .venv/bin/python -m scripts.publish_reports quick --src DIR --dst DIR --seeds 0 --no-ship

``scripts/quick.sh``, ``scripts/robust.sh`` and ``scripts/posture.sh`` write their runs and
reports under ``out/``, which is not committed. This copies what the committed folder holds
(``LAYOUTS``): each report's Markdown, JSON, PNG and GIF files with its ``manifest.json``,
each run's resolved ``config.yml``, ``spec.toml`` and ``evaluation.json`` (not its models or
checkpoints), and the paired comparison (``compare.md``, ``compare.json``). The files of
the folder that a report writes are replaced as a whole, so nothing of an earlier report
stays beside the new one; a folder's hand-written ``README.md`` stays. Unless
``--no-ship``, the runs a layout ships are exported into ``policies/`` by
``scripts.ship_policies``. A missing source file is an error naming it, before anything
is written.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SEEDS = (0, 1, 2)
#: The files of a report folder that are committed, by suffix (videos/ holds the GIFs).
REPORT_SUFFIXES = {".md", ".json", ".png", ".gif"}
#: The files of a run folder that are committed.
RUN_FILES = ("config.yml", "spec.toml", "evaluation.json")
#: A folder's hand-written description, which publishing keeps.
KEEP = "README.md"


@dataclass(frozen=True)
class Part:
    """One report of a script's output: its folder under ``src`` and the runs it
    evaluated, published into ``dst/into``."""

    report: str
    runs: str
    into: str = ""


@dataclass(frozen=True)
class Layout:
    src: str
    dst: str
    parts: tuple[Part, ...]
    #: The folder (relative to ``dst``) the paired comparison goes to.
    compare_into: str
    #: The run pattern whose runs are exported into ``policies/`` ("" for none).
    ship: str = ""


def _with_ablation(preset: str, dst: str) -> Layout:
    """The layout of a preset reported beside its tripod-locked ablation (quick.sh and
    robust.sh): the report, the ablation's report and the comparison in ``ablation/``, the
    preset's own runs shipped."""
    return Layout(
        f"out/{preset}",
        dst,
        (
            Part("report", f"ppo_{preset}_s{{s}}"),
            Part("report_tripod", f"ppo_{preset}_tripod_s{{s}}", "ablation"),
        ),
        compare_into="ablation",
        ship=f"ppo_{preset}_s{{s}}",
    )


LAYOUTS = {
    "quick": _with_ablation("quick", "results/quick_preset"),
    "robust": _with_ablation("robust", "results/robust_report"),
    "posture": Layout(
        "out/posture",
        "results/posture_report",
        (Part("report", "ppo_robust_posture_s{s}"), Part("report_robust", "", "robust")),
        compare_into="",
    ),
}


def plan(
    layout: Layout, src: Path, dst: Path, seeds: tuple[int, ...] = SEEDS
) -> list[tuple[Path, Path]]:
    """Every (source, destination) file to copy; ``FileNotFoundError`` naming the first
    source that is missing."""
    pairs: list[tuple[Path, Path]] = []
    for part in layout.parts:
        report = src / part.report
        if not (report / "manifest.json").is_file():
            raise FileNotFoundError(f"{report / 'manifest.json'}: no report to publish")
        for f in sorted(report.rglob("*")):
            if f.is_file() and f.suffix in REPORT_SUFFIXES:
                pairs.append((f, dst / part.into / f.relative_to(report)))
        if part.runs:
            for s in seeds:
                run = src / part.runs.format(s=s)
                for name in RUN_FILES:
                    if not (run / name).is_file():
                        raise FileNotFoundError(f"{run / name}: the run is missing or unfinished")
                    pairs.append((run / name, dst / part.into / "runs" / run.name / name))
    for name in ("compare.md", "compare.json"):
        if not (src / name).is_file():
            raise FileNotFoundError(f"{src / name}: no paired comparison to publish")
        pairs.append((src / name, dst / layout.compare_into / name))
    return pairs


def clear(layout: Layout, dst: Path) -> None:
    """Removes what the parts published before (all but each folder's ``README.md``)."""
    # The other parts' folders inside dst (the ablation's) are cleared as their own part.
    nested = {part.into for part in layout.parts if part.into}
    for part in layout.parts:
        folder = dst / part.into
        if not folder.is_dir():
            continue
        for f in folder.iterdir():
            if f.name == KEEP or (not part.into and f.name in nested):
                continue
            if f.is_dir():
                shutil.rmtree(f)
            else:
                f.unlink()


def publish(layout: Layout, src: Path, dst: Path, seeds: tuple[int, ...] = SEEDS) -> list[Path]:
    """Replaces ``dst``'s published files with those of ``src``; the files written."""
    pairs = plan(layout, src, dst, seeds)
    clear(layout, dst)
    for a, b in pairs:
        b.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(a, b)
    return [b for _, b in pairs]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("layout", choices=sorted(LAYOUTS))
    p.add_argument("--src", type=Path, help="the script's output folder (default: the layout's)")
    p.add_argument("--dst", type=Path, help="the committed folder (default: the layout's)")
    p.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS), help="training seeds")
    p.add_argument("--no-ship", action="store_true", help="do not export into policies/")
    a = p.parse_args(argv)
    layout = LAYOUTS[a.layout]
    src = a.src or ROOT / layout.src
    dst = a.dst or ROOT / layout.dst
    try:
        written = publish(layout, src, dst, tuple(a.seeds))
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{a.layout}: {len(written)} files into {dst}")
    if layout.ship and not a.no_ship:
        from scripts import ship_policies

        return ship_policies.main([str(src / layout.ship.format(s=s)) for s in a.seeds])
    return 0


if __name__ == "__main__":
    sys.exit(main())
