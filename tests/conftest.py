"""Fixtures shared by the test modules."""

from collections.abc import Iterator
from pathlib import Path

import pytest

from robot_harness import Emu, emulator


@pytest.fixture
def emu(tmp_path: Path) -> Iterator[Emu]:
    """An emulated AX-12A bus for the test (robot_harness.emulator)."""
    with emulator(tmp_path) as e:
        yield e
