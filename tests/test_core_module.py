"""The extension module is importable and speaks for the Rust core."""

import math
import tomllib
from pathlib import Path

import pytest

import hexapod_env
from hexapod_env import _core

ROOT = Path(__file__).resolve().parents[1]


def test_version_matches_the_package() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert hexapod_env.__version__ == meta["project"]["version"]


def test_gaits_of_table_2() -> None:
    assert _core.gait_names() == ["wave", "tetrapod", "rice", "tripod"]
    phases, psi, duty = _core.gait_table("rice")
    assert [round(p / (2 * math.pi / 3)) for p in phases] == [0, -2, -1, 0, -2, -1]
    assert psi == pytest.approx(math.pi / 6)
    assert duty == pytest.approx(2 / 3)
    _, psi, duty = _core.gait_table("tripod")
    assert (psi, duty) == (0.0, 0.5)


def test_unknown_gait_is_a_value_error() -> None:
    with pytest.raises(ValueError, match='unknown gait "gallop"'):
        _core.gait_table("gallop")


def test_stubs_and_marker_ship_with_the_package() -> None:
    pkg = Path(hexapod_env.__file__).parent
    assert (pkg / "py.typed").exists()
    stub = (pkg / "_core.pyi").read_text()
    for name in ("__version__", "gait_names", "gait_table"):
        assert name in stub
        assert hasattr(_core, name)
