"""Every measured figure the README and docs/ quote is found in an output they name.

A section of a document (a heading of level 1 to 3 and its text) names its sources: the
``results/<producer>`` folders it mentions. Every decimal number and every whole number of
two digits or more (``323 584`` with its digit groups) of the section's prose and tables
must appear in one of those folders' outputs: as written in a Markdown, TOML or JSON output,
or as a JSON number that rounds to it, also after a change of unit (×100 for a percentage,
×1000 or ÷1000 between s, ms, µs and ns; a whole number only as it is or as a percentage,
since at the other scales a two-digit number would match by chance). Not figures, so not
checked: code blocks and inline code (commands and inputs), link targets, the paper's
equation, figure, table, section and reference numbers (``eq. (15)``, ``Fig. 10``,
``[31]``), version numbers, part names (``AX-12A``) and single digits (counts such as 3
seeds or 6 legs). The other numbers that are inputs, not measurements (a parameter, a seed,
a figure of the paper), are listed in ``NOT_FIGURES`` with the reason, and the list stays
exact: an entry that is no longer needed fails. The explicit tests of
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
#: A decimal number, or a whole number of two digits or more with its digit groups
#: (separated by a space, a no-break space or a narrow no-break space).
NUMBER = re.compile(
    r"(?<![\w.])[−-]?(?:\d+\.\d+|[1-9]\d{0,2}(?:[ \u00a0\u202f]\d{3})+(?!\.?\d)|\d{2,})"
    r"(?![\w.]*\d)"
)
#: References, not figures: the paper's equations, figures, tables, sections and references,
#: its citation, version numbers and part names (AX-12A, HC-05).
REFERENCE = re.compile(
    r"(?:\b(?:[Ee]qs?|Figs?|ref)\.|\bTable|\bSection)\s*\(?\d+\)?(?:\s*[–-]\s*\(?\d+\)?)?"
    r"|\[\d+\]|\b\d+\.\d+\.\d+\b|\b[A-Z]+-\d+[A-Z]?\b|Heliyon 10 \(2024\)"
)
GROUP = re.compile(r"[ \u00a0\u202f]")

#: Decimal numbers that are not measured figures, by document: {number: why}.
NOT_FIGURES: dict[str, dict[str, str]] = {
    "README.md": {
        "3.11": "the Python version",
        "4.1": "the time of the main job's Fig. 10 gait switch, an input",
        "0.5": "the lowest frequency of the main job's transition table, an input",
        "18": "the robot's servo count",
        "21": "the leg-failure table's cases: 6 single legs and 15 pairs",
    },
    "docs/architecture.md": {
        "0.111": "the AX-12A's speed unit [rpm]",
        "1.0": "the e-manual's stall torque",
        "18": "the robot's servo count",
        "35": "the per_leg_posture action table's length, an input",
        "30": "the posture limits' height range and the minimum foot gap [mm], inputs",
        "60": "the posture limits' shift ranges [mm], inputs",
    },
    "docs/baselines.md": {
        "20": "the policy steps of zero contact after which a leg is taken for lost, an input",
        "0.25": "the foot radius R of the paper's rule [m]",
        "0.4": "the randomised friction and the yaw range of the commands",
        "0.05": "the slowest held command of the leg-failure episodes [m/s]",
        "0.12": "the fastest held command of the leg-failure episodes [m/s]",
        "9 999": "the last training seed (train/seeds.py)",
        "10 000": "the first test seed (train/seeds.py)",
        "19 999": "the last test seed (train/seeds.py)",
        "20 000": "the first validation seed (train/seeds.py)",
        "21 000": "a validation block's first seed (train/seeds.py)",
        "22 000": "a validation block's first seed (train/seeds.py)",
        "29 999": "the last validation seed (train/seeds.py)",
        "95": "the confidence level of the report's intervals [%]",
        "30": "a scenario's payload [%], an input",
        "60": "a scenario's payload [%], an input",
        "40": "a scenario's delay [ms] and a step size [mm], inputs",
        "80": "a scenario's delay [ms], an input",
        "21": "the leg-failure table's cases: 6 single legs and 15 pairs",
        "14": "the leg-failure episode's length [s], an input",
        "50": "the leg-failure table's recovery criterion [%]",
        "10": "the leg-failure table's test seeds per case",
    },
    "docs/cluster.md": {
        "3.11": "the Python version",
        "2.60": "Ray's version (2.60.0)",
        "300": "the env actors' start and step timeouts [s], inputs",
        "25 600": "100 nodes × 16 cores × 16 envs, the estimate's inputs",
        "256": "the robust preset's n_steps, an input",
    },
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
        "100": "the paper's link length L0 [mm]",
        "53": "the paper's link length L1 [mm]",
        "68": "the paper's link length L2 [mm]",
        "107": "the paper's link length L3 [mm]",
        "10": "the CPG network's highest frequency [Hz], an input",
        "15": "the coupling λ of the paper's Fig. 11",
        "179": "a heading of the example [°]",
        "-179": "a heading of the example [°]",
        "358": "the example's turn without the wrap [°]",
        "120": "a reach of the kinematics unit test [mm]",
        "80": "a height of the kinematics unit test [mm], and a parameter κ of the paper",
        "18": "the robot's servo count",
        "1023": "the AX-12A's largest position value",
        "300": "the AX-12A's range [°]",
        "512": "the AX-12A's centre position",
        "59": "the e-manual's no-load speed [rpm]",
        "12": "the e-manual's supply voltage [V]",
        "35": "the paper's control period [ms]",
    },
    "docs/performance.md": {
        "980": "a goal packet's wire time, computed from its 98 bytes at 1 Mbps",
        "98": "a goal packet's length [bytes], computed",
        "1000": "the random observations of the export's equality check, an input",
    },
    "docs/robot.md": {
        "0.3": "16 cycles at 50 Hz",
        "0.36": "18 cycles at 50 Hz",
        "1.5": "the e-manual's stall torque and current",
        "5.9": "a voltage an emulator option sets",
        "0.4": "the thermal guard's default min_derate",
        "1.0": "the e-manual's torque constant",
        "7560": "RobotConfig::max_latency_us at the defaults, computed (its unit test checks it)",
        "16": "an adapter's latency timer [ms]; cycles between health reads; lines per cycle",
        "25": "the loop rate at which a 16 ms adapter fits [Hz], computed",
        "18": "the servo count; the cycles in which a reset is found",
        "70": "the AX-12A's temperature limit [°C]",
        "55": "the thermal guard's default derate_from_c [°C]",
        "12": "the e-manual's supply voltage [V]",
        "4096": "the stdin line limit [bytes], an input",
    },
    "docs/sim-to-real.md": {
        "-75": "the system identification's base pose (tibia angle), an input",
        "254": "the AX-12A's gear ratio",
        "59": "the e-manual's no-load speed [rpm]",
        "32": "the AX-12A's compliance slope and punch, defaults",
        "30": "a joint angle of the check pose [°]",
    },
    "docs/training.md": {
        "9 999": "the last training seed (train/seeds.py)",
        "19 999": "the last test seed (train/seeds.py)",
        "29 999": "the last validation seed (train/seeds.py)",
        "12 000": "test block 2's first seed (train/seeds.py)",
        "13 000": "test block 3's first seed (train/seeds.py)",
        "10 000": "the first test seed, test block 0's (train/seeds.py)",
        "11 000": "test block 1's first seed (train/seeds.py)",
        "15 000": "test block 5's first seed (train/seeds.py)",
        "16 000": "test block 6's first seed (train/seeds.py)",
        "20 000": "the first validation seed (train/seeds.py); the evaluation interval, an input",
    },
    "docs/viewer.md": {
        "0.41": "the Rerun version",
    },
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
#: The scales at which a whole number may be a rounded JSON number: as it is, or as a
#: percentage. At the unit changes, a whole number of two digits would match too much by
#: chance (any value within 0.0005 of 0.036 gives 36).
WHOLE_SCALES = (1.0, 100.0)
Numbers = tuple[tuple[float, float], ...]


@cache
def _outputs(folder: str) -> tuple[str, Numbers]:
    """The text of a producer folder's outputs (and of its ``also`` files), and every JSON
    number in them, in units of each of ``SCALES``, sorted, each with its scale."""
    # Not the manifests: their times, loads and versions are not the figures.
    files = [
        f for f in sorted((ROOT / folder).rglob("*")) if f.is_file() and f.name != "manifest.json"
    ]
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
    return "\n".join(texts), tuple(sorted((abs(x) * k, k) for x in numbers for k in SCALES))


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


def _found(quoted: str, text: str, numbers: Numbers) -> bool:
    written = quoted.replace("−", "-").lstrip("-")
    plain = GROUP.sub("", written)
    for form in {written, plain}:
        if re.search(rf"(?<![\d.]){re.escape(form)}(?!\.?\d)", text):
            return True
    # Rounded to the quoted digits: within half a unit of its last digit (and a hair more,
    # for a binary float on the boundary).
    # A whole number only as it is or as a percentage (``WHOLE_SCALES``).
    digits = len(plain.split(".")[1]) if "." in plain else 0
    scales = SCALES if digits else WHOLE_SCALES
    value, tol = float(plain), 0.5001 * 10.0**-digits
    i = bisect.bisect_left(numbers, (value - tol, -1.0))
    while i < len(numbers) and numbers[i][0] <= value + tol:
        if numbers[i][1] in scales:
            return True
        i += 1
    return False


@cache
def _corpus(folders: tuple[str, ...]) -> tuple[str, Numbers]:
    text = "\n".join(_outputs(f)[0] for f in folders)
    return text, tuple(sorted(x for f in folders for x in _outputs(f)[1]))


def _unfound(doc: Path) -> dict[str, list[str]]:
    """The numbers of ``doc`` (``NUMBER``, outside references) that no output of their
    section holds, each with the headings of the sections it is in."""
    missing: dict[str, list[str]] = {}
    for section in _sections(doc.read_text()):
        heading = section.splitlines()[0] if section.startswith("#") else "(top)"
        prose = re.sub(r"```.*?```", "", section, flags=re.S)
        prose = re.sub(r"`[^`]*`", "", prose)
        prose = re.sub(r"\]\([^)]*\)", "]", prose)  # a link's target
        prose = REFERENCE.sub("", prose)
        text, numbers = _corpus(tuple(_sources(section)))
        for m in NUMBER.finditer(prose):
            q = m.group(0).replace("−", "-")
            if not _found(q, text, numbers):
                missing.setdefault(q, []).append(heading)
    return missing


def test_every_figure_of_the_docs_is_in_an_output_its_section_names():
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
    # A whole number matches a rounded JSON number as it is or as a percentage, not after
    # a unit change; a decimal matches at every scale.
    assert _found("36", "", ((36.2, 1.0),)) and _found("36", "", ((36.0, 100.0),))
    assert not _found("36", "", ((36.0, 1e3),)) and not _found("36", "", ((36.0, 1e-3),))
    assert _found("3.6", "", ((3.6, 1e3),))


def test_the_check_reads_whole_numbers_with_their_groups_and_leaves_references_out():
    prose = (
        "PPO trains 323 584 env steps at 1094 env steps/s on 18 AX-12A servos (eq. (15)–(19), "
        "Fig. 10, ref. [31], version 0.4.0) in 3 seeds, 0.56 of the env, −132 mm."
    )
    found = [m.group(0) for m in NUMBER.finditer(REFERENCE.sub("", prose))]
    assert found == ["323 584", "1094", "18", "0.56", "−132"]
    text, numbers = _outputs("results/bench_env")
    rate = re.search(r"\| native vector env, N = 16 \| (\d+) \|", text)
    assert rate is not None and _found(rate.group(1), text, numbers)
    assert not _found("987654", text, numbers)
    assert _found("1 094", "| 1094 |", ())
