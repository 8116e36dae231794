"""Every measured figure the README and docs/ quote is found in an output they name.

A section of a document (a heading of level 1 to 3 and its text) names its sources: the
``results/<producer>`` folders it mentions. Every decimal number of the section's prose and
tables (code blocks and inline code are commands and inputs, not figures) must appear in
one of those folders' outputs: as written in a Markdown, TOML or JSON output, or as a JSON
number that rounds to it, also after a change of unit (×100 for a percentage, ×1000 or
÷1000 between s, ms, µs and ns). The numbers that are inputs, not measurements (a
parameter, a version, a figure of the paper), are listed in ``NOT_FIGURES`` with the reason,
and the list stays exact: an entry that is no longer needed fails. The explicit tests of
``tests/test_measured.py`` check the headline figures to the digit, key by key; this one
checks that no figure is left without an output that holds it.
"""

from __future__ import annotations

import bisect
import json
import re
import tomllib
from functools import cache
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PRODUCERS: dict[str, dict[str, Any]] = tomllib.loads(
    (ROOT / "results" / "producers.toml").read_text()
)["producer"]
NUMBER = re.compile(r"(?<![\w.])[−-]?\d+\.\d+(?![\w.]*\d)")

#: Decimal numbers that are not measured figures, by document: {number: why}.
NOT_FIGURES: dict[str, dict[str, str]] = {
    "README.md": {
        "3.11": "the Python version",
        "4.1": "the time of the main job's Fig. 10 gait switch, an input",
        "0.5": "the lowest frequency of the main job's transition table, an input",
    },
    "docs/architecture.md": {
        "0.111": "the AX-12A's speed unit [rpm]",
        "1.0": "the e-manual's stall torque",
    },
    "docs/baselines.md": {
        "0.25": "the foot radius R of the paper's rule [m]",
        "2.6": "the largest difference of the damage table's medians",
        "8.0": "a difference of the damage table's medians",
        "17.1": "a difference of the damage table's medians",
        "0.4": "the randomised friction and the yaw range of the commands",
        "0.05": "the slowest held command of the leg-failure episodes [m/s]",
        "0.12": "the fastest held command of the leg-failure episodes [m/s]",
    },
    "docs/cluster.md": {"2.60": "the Ray version"},
    "docs/paper.md": {
        "22.6": "the paper's figure",
        "0.1": "a parameter of the paper",
        "0.05": "a parameter of the paper",
        "2.5": "the paper's link length [cm]",
        "7.5": "the paper's link length [cm]",
        "1.5": "a parameter of the paper",
        "0.75": "a parameter of the paper",
        "2.84": "eq. (15)'s overshoot, computed from the paper's parameters",
        "10.87": "a joint angle of the kinematics unit test",
        "-71.05": "a joint angle of the kinematics unit test",
        "1.0": "the paper's simulation step [ms]",
        "0.8": "the paper's ground friction",
    },
    "docs/robot.md": {
        "0.3": "16 cycles at 50 Hz",
        "0.36": "18 cycles at 50 Hz",
        "1.5": "the e-manual's stall torque and current",
        "5.9": "a voltage an emulator option sets",
        "0.4": "the thermal guard's default min_derate",
        "1.0": "the e-manual's torque constant",
    },
    "docs/sim-to-real.md": {
        "11.1": "the hidden truth's supply voltage",
        "0.57": "the hidden truth's backlash [°]",
        "1.4": "the e-manual's rotor inertia",
        "0.98": "a goal packet's wire time at 1 Mbps",
    },
    "docs/viewer.md": {"0.41": "the Rerun version"},
}


def _leaves(x: Any) -> list[float]:
    if isinstance(x, dict):
        return [v for item in x.values() for v in _leaves(item)]
    if isinstance(x, list):
        return [v for item in x for v in _leaves(item)]
    if isinstance(x, int | float) and not isinstance(x, bool):
        return [float(x)]
    return []


SCALES = (1.0, 100.0, 1e3, 1e-3, 1e6, 1e-6)


@cache
def _outputs(folder: str) -> tuple[str, tuple[float, ...]]:
    """The text of a producer folder's outputs (and of its ``also`` files), and every JSON
    number in them, in units of each of ``SCALES``, sorted."""
    files = [f for f in sorted((ROOT / folder).rglob("*")) if f.is_file()]
    for p in PRODUCERS.values():
        if p["out"] == folder:
            files += [ROOT / f for f in p.get("also", [])]
    texts, numbers = [], []
    for f in files:
        if f.suffix not in (".md", ".json", ".toml", ".txt"):
            continue
        text = f.read_text()
        texts.append(text)
        if f.suffix == ".json":
            try:
                numbers += _leaves(json.loads(text))
            except json.JSONDecodeError:
                continue
    return "\n".join(texts), tuple(sorted(abs(x) * k for x in numbers for k in SCALES))


def _sections(text: str) -> list[str]:
    out, cur, fenced = [], [], False
    for line in text.splitlines():
        fenced ^= line.startswith("```")
        if not fenced and re.match(r"#{1,3} ", line) and cur:
            out.append("\n".join(cur))
            cur = []
        cur.append(line)
    out.append("\n".join(cur))
    return out


def _sources(section: str) -> list[str]:
    """The producer folders a section names: ``results/<producer>`` or a producer's
    ``also`` file."""
    folders = []
    for ref in re.findall(r"results/[\w.-]+", section):
        if (ROOT / ref).is_dir() and ref not in folders:
            folders.append(ref)
    for p in PRODUCERS.values():
        if any(f in section for f in p.get("also", [])) and p["out"] not in folders:
            folders.append(p["out"])
    return folders


def _found(quoted: str, text: str, numbers: tuple[float, ...]) -> bool:
    plain = quoted.replace("−", "-").lstrip("-")
    if re.search(rf"(?<![\d.]){re.escape(plain)}(?![\d])", text):
        return True
    # Rounded to the quoted digits: within half a unit of its last digit (and a hair more,
    # for a binary float on the boundary).
    value, tol = float(plain), 0.5001 * 10.0 ** -len(plain.split(".")[1])
    i = bisect.bisect_left(numbers, value - tol)
    return i < len(numbers) and numbers[i] <= value + tol


@cache
def _corpus(folders: tuple[str, ...]) -> tuple[str, tuple[float, ...]]:
    text = "\n".join(_outputs(f)[0] for f in folders)
    return text, tuple(sorted(x for f in folders for x in _outputs(f)[1]))


def _unfound(doc: Path) -> dict[str, list[str]]:
    """The decimal numbers of ``doc`` that no output of their section holds, each with the
    headings of the sections it is in."""
    missing: dict[str, list[str]] = {}
    for section in _sections(doc.read_text()):
        heading = section.splitlines()[0] if section.startswith("#") else "(top)"
        prose = re.sub(r"```.*?```", "", section, flags=re.S)
        prose = re.sub(r"`[^`]*`", "", prose)
        text, numbers = _corpus(tuple(_sources(section)))
        for m in NUMBER.finditer(prose):
            q = m.group(0).replace("−", "-")
            if not _found(q, text, numbers):
                missing.setdefault(q, []).append(heading)
    return missing


def test_every_decimal_figure_of_the_docs_is_in_an_output_its_section_names():
    problems = {}
    for doc in DOCS:
        name = doc.relative_to(ROOT).as_posix()
        allowed = NOT_FIGURES.get(name, {})
        unfound = _unfound(doc)
        left = {q: n for q, n in unfound.items() if q not in allowed}
        stale = sorted(set(allowed) - set(unfound))
        if left or stale:
            problems[name] = {"not in a named output": left, "listed but found": stale}
    assert not problems, json.dumps(problems, indent=1, ensure_ascii=False)


def test_the_check_finds_a_figure_that_no_output_holds():
    """A changed digit is caught: the check is not vacuous."""
    text, numbers = _outputs("results/bench_env")
    rate = re.search(r"\| native vector env, N = 16 \| (\d+) \|", text)
    assert rate is not None
    bench = _outputs("results/bench_train")
    doc = json.loads((ROOT / "results/bench_train/bench_train.json").read_text())
    ratio = doc["summary"]["over_native"]
    shown = f"{ratio['end_to_end']:.3f}"
    assert _found(shown, *bench)
    assert not _found(shown + "12345", *bench)
    assert not _found("987654.321", text, numbers)
