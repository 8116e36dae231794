"""The README stays a README: short, its links resolve, and every command it names runs."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from robot_harness import HEXAPOD

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_LINES = 250


def _shell_lines(text: str) -> list[str]:
    """The commands of the ```sh blocks, continuation lines joined, comments dropped."""
    lines: list[str] = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        joined = block.replace("\\\n", " ")
        for line in joined.splitlines():
            line = line.split(" #", 1)[0].strip()
            if line and not line.startswith("#"):
                lines.append(line)
    return lines


def _inline_commands(text: str) -> list[str]:
    """The commands named in the README's text (`` `hexapod scan` ``, `` `python -m …` ``,
    `` `bash scripts/…` ``, `` `cargo …` ``), spelt as the ```sh blocks spell them."""
    out = []
    for span in re.findall(r"`((?:bash scripts/|python -m |hexapod |cargo )[^`]*)`", text):
        if span.startswith("python -m "):
            span = ".venv/bin/" + span
        elif span.startswith("hexapod "):
            span = "target/release/" + span
        out.append(span)
    return sorted(set(out))


def test_readme_is_short():
    n = len(README.read_text().splitlines())
    assert n <= MAX_LINES, f"README.md has {n} lines, at most {MAX_LINES}: move detail to docs/"


@pytest.mark.parametrize(
    "page", [README, *sorted((ROOT / "docs").glob("*.md"))], ids=lambda p: p.name
)
def test_relative_links_resolve(page: Path):
    broken = []
    for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        if not (page.parent / target.split("#", 1)[0]).exists():
            broken.append(target)
    assert not broken, f"{page.name}: {broken}"


def test_the_readme_names_commands_of_every_kind():
    kinds = {shlex.split(c)[0] for c in _shell_lines(README.read_text())}
    assert {"bash", ".venv/bin/python", "target/release/hexapod", "cargo"} <= kinds, kinds


@pytest.mark.parametrize("command", _shell_lines(README.read_text()))
def test_each_readme_command_exists_and_answers_help(command: str):
    _check_command(command)


@pytest.mark.parametrize("command", _inline_commands(README.read_text()))
def test_each_command_the_readme_text_names_exists_and_answers_help(command: str):
    _check_command(command)


def _check_command(command: str) -> None:
    argv = shlex.split(command)
    if argv[0] == "bash":
        script = ROOT / argv[1]
        assert script.is_file(), script
        subprocess.run(["bash", "-n", str(script)], check=True)
    elif argv[:2] == [".venv/bin/python", "-m"]:
        r = subprocess.run(
            [sys.executable, "-m", argv[2], "--help"], cwd=ROOT, capture_output=True, text=True
        )
        assert r.returncode == 0, r.stderr
        # every flag the README passes is one the command knows
        flags = {a.split("=", 1)[0] for a in argv[3:] if a.startswith("--")}
        unknown = [f for f in flags if f not in r.stdout]
        assert not unknown, (command, unknown)
    elif argv[0] == "target/release/hexapod":
        if not HEXAPOD.exists():
            pytest.fail(f"{HEXAPOD} missing: run `cargo build --release -p hexapod-cli`")
        r = subprocess.run([str(HEXAPOD), argv[1], "--help"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        flags = {a.split("=", 1)[0] for a in argv[2:] if a.startswith("--")}
        unknown = [f for f in flags if f not in r.stdout]
        assert not unknown, (command, unknown)
    elif argv[0] == ".venv/bin/rerun":
        rerun = Path(sys.executable).with_name("rerun")
        r = subprocess.run([str(rerun), "--help"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    elif argv[0] == "cargo":
        assert argv[1] in {"build", "test", "bench", "run", "doc"}, command
        if "-p" in argv:
            crate = argv[argv.index("-p") + 1]
            assert (ROOT / "rust" / crate / "Cargo.toml").is_file(), crate
    else:
        pytest.fail(f"a README command of no known kind: {command}")


def test_the_readme_python_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    for code in blocks:
        namespace: dict[str, object] = {}
        exec(compile(code, "README.md", "exec"), namespace)
