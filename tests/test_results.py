"""The committed figures' provenance: every folder under results/ belongs to a producer of
results/producers.toml and holds its manifest; every manifest's commit is an ancestor of
HEAD; a manifest whose sources changed after its commit is listed in results/stale.toml
(and only then); every results/ path the docs name exists."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from hexapod_env.manifest import changed_sources, producer_sources

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
REGISTRY = tomllib.loads((RESULTS / "producers.toml").read_text())
PRODUCERS: dict[str, dict] = REGISTRY["producer"]
STALE: dict[str, dict] = tomllib.loads((RESULTS / "stale.toml").read_text())
MANIFESTS = sorted(RESULTS.rglob("manifest.json"))


def _history() -> str:
    """Why the checkout cannot answer history questions, or "" when it can."""
    r = subprocess.run(
        ["git", "rev-parse", "--is-shallow-repository"], cwd=ROOT, capture_output=True, text=True
    )
    if r.returncode != 0:
        return "not a git checkout"
    return "a shallow clone: the manifests' commits are not in it" if "true" in r.stdout else ""


needs_history = pytest.mark.skipif(bool(_history()), reason=_history() or "has history")
FIELDS = ("command", "commit", "dirty", "machine", "sources", "seeds", "packages", "producer")


def _owner(folder: Path) -> str:
    """The producer whose output folder holds ``folder``."""
    rel = folder.relative_to(ROOT).as_posix()
    owners = [n for n, p in PRODUCERS.items() if rel == p["out"] or rel.startswith(p["out"] + "/")]
    assert owners, f"{rel} is in no producer's out folder in results/producers.toml"
    return owners[0]


def test_every_results_folder_is_a_registered_producers_with_its_manifest():
    outs = {p["out"] for p in PRODUCERS.values()}
    folders = {d.relative_to(ROOT).as_posix() for d in RESULTS.iterdir() if d.is_dir()}
    assert folders <= outs, f"unregistered output folders: {sorted(folders - outs)}"
    for name, p in PRODUCERS.items():
        assert (ROOT / p["out"]).is_dir(), f"{name}: {p['out']} does not exist"
        assert (ROOT / p["out"] / "manifest.json").is_file(), f"{name}: no manifest.json"
        assert p["target"] and p["command"] and "OUT" in p["smoke"] and p["minutes"] > 0, name
        assert producer_sources(name), name
        for extra in p.get("also", []):
            assert (ROOT / extra).is_file(), f"{name}: {extra} does not exist"
    loose = [f.name for f in RESULTS.iterdir() if f.is_file()]
    assert sorted(loose) == ["README.md", "producers.toml", "stale.toml"], loose


def test_every_group_a_producer_names_exists():
    for name, p in PRODUCERS.items():
        for src in p["sources"]:
            if src.startswith("@"):
                assert src[1:] in REGISTRY["globs"], f"{name}: no glob group {src}"


@needs_history
@pytest.mark.parametrize("path", MANIFESTS, ids=lambda p: p.parent.relative_to(ROOT).as_posix())
def test_a_manifest_names_its_producer_and_a_commit_of_this_history(path: Path):
    m = json.loads(path.read_text())
    missing = [f for f in FIELDS if f not in m]
    # A manifest written by an older version of the helper has no producer field.
    assert not [f for f in missing if f != "producer"], missing
    if m.get("producer"):
        assert m["producer"] == _owner(path.parent)
    commit = m["commit"].split("+")[0]
    r = subprocess.run(
        ["git", "merge-base", "--is-ancestor", commit, "HEAD"], cwd=ROOT, capture_output=True
    )
    assert r.returncode == 0, f"{path}: commit {commit} is not an ancestor of HEAD"
    if not m.get("machine"):
        assert "Written after the run" in m.get("note", ""), f"{path}: no machine, no note"


@needs_history
def test_results_stale_toml_lists_exactly_the_figures_whose_sources_changed():
    """A manifest is stale when a file under its sources (its own list and its producer's
    in the registry) differs between its commit and the working tree."""
    stale: dict[str, list[str]] = {}
    for path in MANIFESTS:
        m = json.loads(path.read_text())
        changed = changed_sources(m, producer_sources(_owner(path.parent)))
        if changed:
            stale[path.parent.relative_to(ROOT).as_posix()] = changed
    unlisted = {k: v[:5] for k, v in stale.items() if k not in STALE}
    assert not unlisted, f"stale figures missing from results/stale.toml: {unlisted}"
    current = sorted(set(STALE) - set(stale))
    assert not current, f"listed in results/stale.toml but current (remove them): {current}"
    for folder, entry in STALE.items():
        assert len(entry.get("reason", "")) > 20, f"{folder}: give a reason"
        m = json.loads((ROOT / folder / "manifest.json").read_text())
        assert m["commit"].startswith(entry["since"]), (folder, entry["since"], m["commit"])
        target = PRODUCERS[_owner(ROOT / folder)]["target"]
        assert entry["regenerate"] == f"bash scripts/reproduce.sh {target}", folder


def test_a_full_run_measures_anew_what_its_producer_would_read_back():
    """``train.calibrate --measurements F`` reads F when it exists (a cache for retuning): a
    regeneration that kept it would recompute the tables from an earlier code's
    measurements. Every full command that passes one removes it first."""
    for name, p in PRODUCERS.items():
        for cached in re.findall(r"--measurements (\S+)", p["command"]):
            assert f"rm -f {cached} && " in p["command"], (name, p["command"])


def test_every_results_path_the_docs_name_exists():
    docs = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    docs += sorted(RESULTS.rglob("README.md"))
    missing = []
    for doc in docs:
        for ref in re.findall(r"results/[\w./-]*[\w/]", doc.read_text()):
            ref = ref.rstrip(".")
            if "*" in ref or "<" in ref:
                continue
            if not (ROOT / ref).exists() and not (doc.parent / ref).exists():
                missing.append(f"{doc.relative_to(ROOT)}: {ref}")
    assert not missing, missing


def test_every_relative_link_of_the_docs_resolves():
    docs = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    docs += sorted(RESULTS.rglob("README.md")) + sorted((ROOT / "policies").glob("*.md"))
    broken = []
    for doc in docs:
        for target in re.findall(r"\]\(([^)#\s]+)", doc.read_text()):
            if "://" not in target and not (doc.parent / target).exists():
                broken.append(f"{doc.relative_to(ROOT)}: {target}")
    assert not broken, broken


def test_publish_writes_the_outputs_then_the_manifest(tmp_path: Path):
    from hexapod_env.manifest import Manifest

    m = Manifest.start([3], producer="bench_mujoco")
    path = m.publish(tmp_path / "out", "bench", {"rate": 1.5}, "# rate 1.5\n", indent=1)
    out = tmp_path / "out"
    assert path == out / "bench.json"
    assert json.loads(path.read_text()) == {"rate": 1.5}
    assert (out / "bench.md").read_text() == "# rate 1.5\n"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["producer"] == "bench_mujoco" and manifest["seeds"] == [3]
    assert manifest["finished"] and manifest["load_end"]
    # The manifest comes last: it is never older than the outputs it describes.
    assert (out / "manifest.json").stat().st_mtime_ns >= path.stat().st_mtime_ns
    m.publish(tmp_path / "plain", "soak", [1, 2])
    assert not (tmp_path / "plain" / "soak.md").exists()


def _script(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # a dataclass resolves its annotations through it
    spec.loader.exec_module(module)
    return module


def _reproduce():
    return _script("reproduce")


def test_stress_tests_keeps_the_lines_that_name_a_failure_in_their_order():
    stress = _script("stress_tests")
    out = "\n".join(
        [
            "== pytest (at 900 s)",
            "tests/test_a.py ....",
            "FAILED tests/test_a.py::test_b - AssertionError: late",
            "        PASS [   1.0s] hexapod-robot::x y",
            "        FAIL [   2.0s] hexapod-robot::servo_resets a_walk",
            "smoke measure: FAILED, exit -1 (600.0 s)",
            "smoke soak: ok (80.0 s)",
            "error: measure exited 1",
        ]
    )
    assert stress._failure_lines(out) == [
        "== pytest (at 900 s)",
        "FAILED tests/test_a.py::test_b - AssertionError: late",
        "        FAIL [   2.0s] hexapod-robot::servo_resets a_walk",
        "smoke measure: FAILED, exit -1 (600.0 s)",
        "error: measure exited 1",
    ]
    # One stream: what a command writes to stderr after its stdout ends the tail.
    step = stress._run(["bash", "-c", "echo FAILED first; echo late >&2; exit 3"])
    assert step["exit"] == 3 and step["tail"] == ["FAILED first", "late"]
    assert step["failures"] == ["FAILED first"]


def test_reproduce_runs_targets_then_the_producers_named_and_stops_at_a_failure(tmp_path):
    reproduce = _reproduce()
    log = tmp_path / "log"
    table = {
        "a": {"target": "t", "minutes": 1, "command": f"echo a >> {log}"},
        "b": {"target": "t", "minutes": 1, "command": f"echo b >> {log}"},
        "c": {"target": "u", "minutes": 1, "command": f"echo c >> {log}"},
        "d": {"target": "u", "minutes": 1, "command": f"echo d >> {log}; exit 7"},
    }
    assert reproduce.full(table, ["t"], ("c", "a")) == 0
    assert log.read_text().split() == ["a", "b", "c"]
    log.unlink()
    assert reproduce.full(table, [], ("d", "c")) == 7
    assert log.read_text().split() == ["d"]
    assert reproduce.full(table, ["nope"]) == 2


def test_reproduce_refuses_an_unknown_producer(capsys):
    assert _reproduce().main(["--only", "no_such_producer"]) == 2
    assert "unknown producer ['no_such_producer']" in capsys.readouterr().err


def test_reproduce_runs_a_producer_after_those_whose_written_files_it_reads():
    reproduce = _reproduce()
    table = reproduce.producers()
    assert reproduce.inputs_of(table, "estimator") == ["calibration"]
    assert reproduce.inputs_of(table, "baselines_report") == ["calibration", "damage"]
    assert reproduce.inputs_of(table, "calibration") == []
    order = reproduce.run_order(table, ["estimator", "energy", "grid_025", "damage", "calibration"])
    assert order == ["calibration", "estimator", "energy", "damage", "grid_025"]
    # A producer not asked for is not added.
    assert reproduce.run_order(table, ["estimator"]) == ["estimator"]
    loop = {
        "a": {"sources": ["b.json"], "also": ["a.json"]},
        "b": {"sources": ["a.json"], "also": ["b.json"]},
    }
    with pytest.raises(ValueError, match="a -> b -> a"):
        reproduce.run_order(loop, ["a", "b"])


@needs_history
def test_reproduce_stale_names_the_producers_of_the_stale_figures():
    reproduce = _reproduce()
    table = reproduce.producers()
    expected = {reproduce.owner(table, folder) for folder in STALE}
    assert set(reproduce.stale_producers(table)) == expected
    assert reproduce.owner(table, "results/quick_preset/ablation") == "quick_preset"
    assert reproduce.owner(table, "results/quick_preset_x") is None


def _fake_quick_output(src: Path, seeds: tuple[int, ...]) -> None:
    for report in ("report", "report_tripod"):
        (src / report / "videos").mkdir(parents=True)
        (src / report / "manifest.json").write_text('{"producer": "quick_preset"}')
        (src / report / "report.md").write_text(f"# {report}\n")
        (src / report / "videos" / "policy.gif").write_bytes(b"GIF89a")
        (src / report / "episodes.npz").write_bytes(b"not committed")
    for s in seeds:
        for run in (f"ppo_quick_s{s}", f"ppo_quick_tripod_s{s}"):
            (src / run / "checkpoints").mkdir(parents=True)
            (src / run / "checkpoints" / "model.zip").write_bytes(b"not committed")
            for name in ("config.yml", "spec.toml", "evaluation.json"):
                (src / run / name).write_text(f"{run}/{name}")
    (src / "compare.md").write_text("# compare\n")
    (src / "compare.json").write_text("{}")


def test_publishing_replaces_a_report_and_keeps_its_readme(tmp_path: Path) -> None:
    pub = _script("publish_reports")
    src, dst = tmp_path / "out", tmp_path / "results"
    _fake_quick_output(src, (0, 1, 2))
    (dst / "ablation" / "runs" / "old_run").mkdir(parents=True)
    (dst / "README.md").write_text("by hand")
    (dst / "ablation" / "README.md").write_text("by hand too")
    (dst / "old_plot.png").write_bytes(b"from an earlier report")
    (dst / "ablation" / "runs" / "old_run" / "config.yml").write_text("earlier")
    written = pub.publish(pub.LAYOUTS["quick"], src, dst)
    got = sorted(p.relative_to(dst).as_posix() for p in dst.rglob("*") if p.is_file())
    runs = [
        f"{into}runs/{run}_s{s}/{name}"
        for into, run in (("", "ppo_quick"), ("ablation/", "ppo_quick_tripod"))
        for s in (0, 1, 2)
        for name in ("config.yml", "evaluation.json", "spec.toml")
    ]
    reports = [
        f"{into}{name}"
        for into in ("", "ablation/")
        for name in ("manifest.json", "report.md", "videos/policy.gif")
    ]
    expected = ["README.md", "ablation/README.md", "ablation/compare.json", "ablation/compare.md"]
    assert got == sorted([*expected, *runs, *reports])
    assert len(written) == len(got) - 2
    assert (dst / "README.md").read_text() == "by hand"
    assert (dst / "runs/ppo_quick_s1/spec.toml").read_text() == "ppo_quick_s1/spec.toml"


def test_publishing_an_unfinished_run_names_it_and_writes_nothing(tmp_path: Path) -> None:
    pub = _script("publish_reports")
    src, dst = tmp_path / "out", tmp_path / "results"
    _fake_quick_output(src, (0, 1))
    dst.mkdir()
    (dst / "report.md").write_text("the committed report")
    with pytest.raises(FileNotFoundError, match=r"ppo_quick_s2/config\.yml: the run is missing"):
        pub.publish(pub.LAYOUTS["quick"], src, dst)
    assert (dst / "report.md").read_text() == "the committed report"
    assert pub.main(["quick", "--src", str(src), "--dst", str(dst), "--no-ship"]) == 2
    assert [p.name for p in dst.iterdir()] == ["report.md"]
    args = ["quick", "--src", str(src), "--dst", str(dst), "--seeds", "0", "1", "--no-ship"]
    assert pub.main(args) == 0
    assert not (dst / "runs" / "ppo_quick_s2").exists()
    assert (dst / "runs" / "ppo_quick_s1" / "evaluation.json").is_file()
