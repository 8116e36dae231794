"""Conformance with ROBOTIS's dynamixel-sdk: the SDK drives `hexapod emulate` over a
pseudo-terminal and gets correct answers, and the bytes it sends equal this project's driver's
(`rust/dynamixel/tests/sdk_packets.txt`, checked from the Rust side by `tests/sdk_bytes.rs`)."""

import json
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from dynamixel_sdk import COMM_SUCCESS, GroupSyncWrite, PacketHandler, PortHandler

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "target" / "release" / "hexapod"
PACKETS = ROOT / "rust" / "dynamixel" / "tests" / "sdk_packets.txt"


@dataclass
class Emulator:
    proc: subprocess.Popen
    path: str
    record: Path

    def packets(self, direction: str = "rx") -> list[str]:
        lines = self.record.read_text().splitlines()
        return [json.loads(x)["bytes"] for x in lines if json.loads(x)["dir"] == direction]


@pytest.fixture
def emulator(tmp_path: Path) -> Iterator[Emulator]:
    if not HEXAPOD.exists():
        pytest.fail(f"{HEXAPOD} missing: run `cargo build --release -p hexapod-cli`")
    record = tmp_path / "record.jsonl"
    link = tmp_path / "ttyDXL"
    proc = subprocess.Popen(
        [str(HEXAPOD), "emulate", "--ids", "1-18", "--record", str(record), "--link", str(link)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    path = proc.stdout.readline().strip()
    assert path.startswith("/dev/"), path
    assert os.path.realpath(link) == path
    yield Emulator(proc, path, record)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert not link.exists(), "the link is removed on exit"


def wait_until(done: Callable[[], bool], what: str, timeout: float = 20.0) -> None:
    """Polls ``done`` until it holds; the timeout bounds a hang, it times nothing."""
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            pytest.fail(f"{what} after {timeout} s")
        time.sleep(0.01)


def open_sdk(path: str) -> tuple[PortHandler, PacketHandler]:
    port = PortHandler(path)
    assert port.openPort()
    assert port.setBaudRate(1_000_000)
    return port, PacketHandler(1.0)


def test_sdk_pings_reads_writes_and_sync_writes_the_emulator(emulator: Emulator) -> None:
    port, ph = open_sdk(emulator.path)
    try:
        for dxl_id in range(1, 19):
            model, result, error = ph.ping(port, dxl_id)
            assert (model, result, error) == (12, COMM_SUCCESS, 0), dxl_id
        _, result, _ = ph.ping(port, 30)
        assert result != COMM_SUCCESS
        value, result, error = ph.read1ByteTxRx(port, 7, 3)
        assert (value, result, error) == (7, COMM_SUCCESS, 0)
        assert ph.write1ByteTxRx(port, 3, 24, 1) == (COMM_SUCCESS, 0)
        assert ph.write2ByteTxRx(port, 3, 32, 300) == (COMM_SUCCESS, 0)
        assert ph.write2ByteTxRx(port, 3, 30, 800) == (COMM_SUCCESS, 0)
        # Out of range: the servo answers with the range error bit and keeps its goal.
        result, error = ph.write2ByteTxRx(port, 3, 30, 1500)
        assert (result, error) == (COMM_SUCCESS, 0x08)
        # The servo moves 288 ticks at 300 units (682 ticks/s) to its goal and
        # stops there: Moving (address 46) is 0.
        wait_until(lambda: ph.read2ByteTxRx(port, 3, 36)[:2] == (800, COMM_SUCCESS), "not at 800")
        assert ph.read1ByteTxRx(port, 3, 46)[:2] == (0, COMM_SUCCESS)
        sync = GroupSyncWrite(port, ph, 30, 4)
        for dxl_id in range(1, 19):
            goal, speed = 300 + 10 * dxl_id, 100 + dxl_id
            assert sync.addParam(dxl_id, [goal & 0xFF, goal >> 8, speed & 0xFF, speed >> 8])
        assert sync.txPacket() == COMM_SUCCESS
        for dxl_id in (1, 9, 18):
            goal, _, _ = ph.read2ByteTxRx(port, dxl_id, 30)
            speed, _, _ = ph.read2ByteTxRx(port, dxl_id, 32)
            assert (goal, speed) == (300 + 10 * dxl_id, 100 + dxl_id)
        assert ph.regWriteTxRx(port, 5, 30, 2, [0x00, 0x01]) == (COMM_SUCCESS, 0)
        assert ph.read2ByteTxRx(port, 5, 30)[0] == 300 + 50
        assert ph.action(port, 254) == COMM_SUCCESS
        assert ph.read2ByteTxRx(port, 5, 30)[0] == 256
    finally:
        port.closePort()
    # Every packet the SDK sent was recorded, and every reply.
    assert len(emulator.packets("rx")) > 40 and len(emulator.packets("tx")) > 40


def sdk_operations(port: PortHandler, ph: PacketHandler) -> None:
    """The operations whose bytes sdk_packets.txt holds, in its order."""
    ph.ping(port, 1)  # Protocol 1.0: PING, then READ of the model number
    ph.read2ByteTxRx(port, 1, 36)
    ph.write1ByteTxRx(port, 3, 24, 1)
    ph.write2ByteTxRx(port, 3, 30, 512)
    ph.write2ByteTxRx(port, 1, 30, 512)
    sync = GroupSyncWrite(port, ph, 30, 4)
    for dxl_id in range(1, 19):
        goal, speed = 300 + 10 * dxl_id, 100 + dxl_id
        sync.addParam(dxl_id, [goal & 0xFF, goal >> 8, speed & 0xFF, speed >> 8])
    sync.txPacket()
    ph.regWriteTxRx(port, 2, 30, 2, [0x00, 0x02])
    ph.action(port, 254)
    ph.factoryReset(port, 18)


def test_sdk_bytes_equal_the_drivers(emulator: Emulator) -> None:
    port, ph = open_sdk(emulator.path)
    try:
        sdk_operations(port, ph)
    finally:
        port.closePort()
    expected = [
        line.split("|")[1].strip()
        for line in PACKETS.read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    # The record is written after each packet: wait for all of them, then compare.
    wait_until(lambda: len(emulator.packets("rx")) >= len(expected), "too few packets recorded")
    assert emulator.packets("rx") == expected
