"""The harness of the robot runtime's tests: the `hexapod` binary, the emulated AX-12A bus
over a pseudo-terminal (`hexapod emulate --record`), its recorded packets, robot configs,
telemetry logs and exported policy files. The `emu` fixture is in conftest.py."""

import json
import os
import re
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hexapod_env.core import BatchEngine, RobotGeometry

ROOT = Path(__file__).resolve().parents[1]
# HEXAPOD_BIN: another build of the binary (e.g. an older commit's, to see a test fail).
HEXAPOD = Path(os.environ.get("HEXAPOD_BIN", ROOT / "target" / "release" / "hexapod"))
SYNC_WRITE, WRITE, READ = 0x83, 0x03, 0x02
#: The adapter latency [µs] added to every reply timeout (`latency_us`) in the configs
#: written here unless told: the robot config's default.
DEFAULT_LATENCY_US = 2000
#: The latency [µs] of the tests whose verdict a late reply would change (the walk, pose
#: and fault tests on the emulated bus; the margin of the Rust runtime tests too,
#: rust/hexapod-robot/tests/common/mod.rs `TEST_LATENCY_US`). The emulator is a process on
#: a shared machine, not a servo, and a loaded 2-core machine can wake it more than 2 ms
#: late; the runtime rightly counts a late reply as a missed read (a fault after
#: `max_missed_replies` in a row, a servo a scan calls missing, an ID-collision probe that
#: fails). The 50 Hz cycle bounds the margin: a read starts only if its reply timeout and
#: the wait for a late reply fit in the cycle's budget (0.98 ms of SYNC_WRITE + 2 × (0.7 ms +
#: latency) ≤ 18 ms), so reads start in the first 5.6 ms of a cycle (about 9 a cycle on the
#: emulator, 17 at 2 ms; at 7.8 ms none would fit), and a retry within the cycle (three
#: timeouts) only in its first 0.9 ms. Tests that count reads or retries within the
#: cycle's budget (the dropped and corrupt replies, the recordings' reads per joint) keep
#: the default.
TEST_LATENCY_US = 5000
#: The latency [µs] of a test that never runs the loop (a scan, a start it refuses): the
#: scan's and the start's reads and probes are not timed by the cycle, so nothing bounds the
#: margin but the test's length; the bus driver's default (rust/dynamixel/src/bus.rs). A
#: probe needs a reply to one of its PINGs (a collision: to every one) within the reply
#: timeout, and a loaded 2-core machine delays up to about 2 % of the emulator's replies by
#: more than 5 ms, far fewer by 20 ms. The same as the Rust tests' `UNTIMED_LATENCY_US`.
UNTIMED_LATENCY_US = 20000
#: The loop rate [Hz] of those tests' configs: the config refuses a latency at which a
#: telemetry read cannot fit one cycle (`RobotConfig::max_latency_us`: 7.56 ms at 50 Hz), and
#: 20 ms fits a 10 Hz cycle. The same as the Rust tests' `untimed_config`.
UNTIMED_LOOP_HZ = 10.0


@dataclass
class Emu:
    proc: subprocess.Popen
    path: str
    record: Path

    def packets(self) -> list[dict]:
        out = []
        for line in self.record.read_text().splitlines():
            p = json.loads(line)
            if p["dir"] == "rx":
                p["raw"] = bytes.fromhex(p["bytes"].replace(" ", ""))
                out.append(p)
        return out


def start_emulator(tmp_path: Path, *faults: str) -> Emu:
    if not HEXAPOD.exists():
        pytest.fail(f"{HEXAPOD} missing: run `cargo build --release -p hexapod-cli`")
    record = tmp_path / "bus.jsonl"
    proc = subprocess.Popen(
        [str(HEXAPOD), "emulate", "--record", str(record), *faults],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    path = proc.stdout.readline().strip()
    assert path.startswith("/dev/"), path
    return Emu(proc, path, record)


@contextmanager
def emulator(tmp_path: Path, *faults: str) -> Iterator[Emu]:
    """An emulated bus for the block, stopped with SIGINT afterwards."""
    e = start_emulator(tmp_path, *faults)
    try:
        yield e
    finally:
        e.proc.send_signal(signal.SIGINT)
        e.proc.communicate(timeout=10)


def config(tmp_path: Path, extra: str = "", latency_us: int = DEFAULT_LATENCY_US) -> Path:
    """The test's robot config, tmp_path/robot.toml: `latency_us`, then the TOML lines
    `extra`."""
    p = tmp_path / "robot.toml"
    p.write_text(f"latency_us = {latency_us}\n" + extra)
    return p


def hexapod(
    *args: str, stdin: str | None = None, timeout: float = 60
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(HEXAPOD), *args], input=stdin, capture_output=True, text=True, timeout=timeout
    )


def walk_on(
    e: Emu,
    tmp_path: Path,
    seconds: str,
    *extra: str,
    cfg: str = "",
    latency_us: int = DEFAULT_LATENCY_US,
) -> tuple[subprocess.CompletedProcess, Path]:
    """`hexapod walk` on the emulated bus for `seconds` with the test config (plus the TOML
    lines `cfg`; `latency_us` as in `config`), logging to tmp_path/tele.jsonl; returns the
    finished process and the log's path."""
    log = tmp_path / "tele.jsonl"
    conf = str(config(tmp_path, cfg, latency_us))
    args = ["--port", e.path, "--config", conf, "--duration", seconds]
    return hexapod("walk", *args, "--log", str(log), *extra), log


def read_log(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()]


def sync_goals(p: dict) -> dict[int, tuple[int, int]]:
    """Goal position and moving speed per id of a SYNC_WRITE at address 30."""
    raw = p["raw"]
    assert raw[5] == 30 and raw[6] == 4
    out = {}
    body = raw[7:-1]
    for i in range(0, len(body), 5):
        sid, pl, ph, sl, sh = body[i : i + 5]
        out[sid] = (pl | ph << 8, sl | sh << 8)
    return out


def goal_limits() -> list[tuple[int, int]]:
    """Tick range of every joint: the geometry's limits through the default servo map."""
    g = RobotGeometry.paper()
    limits = g.joint_limits
    rad_per_tick = 300 / 1024 * np.pi / 180
    out = []
    for _leg in range(6):
        for lo, hi in limits:
            out.append((round(512 + lo / rad_per_tick), round(512 + hi / rad_per_tick)))
    return out


#: Entries of the observation (the core's layout, then the task command).
OBS_DIM = BatchEngine.observation_structure(False)["task_command"][1]


def policy_file(
    path: Path,
    obs_dim: int = OBS_DIM,
    act_dim: int = 9,
    seed: int = 0,
    spec: str | None = "shared",
) -> Path:
    """A small random policy in the exported format (no torch needed); `spec`: the pipeline
    spec it says it was trained with (TOML; "shared": the defaults with shared actions, as
    `train.export` writes them; None: none, as no export writes)."""
    from hexapod_env.core import pipeline_spec
    from train.export import policy_bytes

    if spec == "shared":
        spec = pipeline_spec('[action]\nmode = "shared"\n')

    rng = np.random.default_rng(seed)
    sizes = [obs_dim, 16, act_dim]
    tensors = {"obs_mean": np.zeros(obs_dim), "obs_var": np.ones(obs_dim)}
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        tensors[f"layer.{i}.weight"] = rng.normal(0, 0.3, (n_out, n_in)).astype(np.float32)
        tensors[f"layer.{i}.bias"] = rng.normal(0, 0.1, n_out).astype(np.float32)
    meta = {
        "format": "hexapod-policy",
        "version": "1",
        "activation": "tanh",
        "output": "clip",
        "obs_clip": "10.0",
        "obs_epsilon": "1e-8",
        "env_id": "HexapodCPG-v0",
    }
    if spec is not None:
        meta["pipeline_spec"] = spec
    path.write_bytes(policy_bytes(tensors, meta))
    return path


def torque_on_writes(e: Emu) -> list[bytes]:
    """WRITEs of 1 to Torque Enable (address 24)."""
    return [p["raw"] for p in e.packets() if p["raw"][4] == WRITE and p["raw"][5:7] == b"\x18\x01"]


def wait_for_event(log: Path, detail: str, timeout: float = 20.0) -> None:
    """Waits until the log has an event whose detail contains `detail`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and detail in log.read_text():
            return
        time.sleep(0.05)
    pytest.fail(f"no event {detail!r} in {log} after {timeout} s")


def wait_for_cycle(
    log: Path, want: Callable[[dict], bool], what: str, timeout: float = 20.0
) -> dict:
    """Waits until the log has a cycle line for which ``want`` is true; returns it. The
    timeout bounds a hang, it times nothing."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists():
            for text in log.read_text().splitlines():
                try:
                    x = json.loads(text)
                except json.JSONDecodeError:  # the line being written
                    continue
                if x.get("type") == "cycle" and want(x):
                    return x
        time.sleep(0.05)
    pytest.fail(f"no cycle with {what} in {log} after {timeout} s")


def walking_with_step_size(step_size: float) -> Callable[[dict], bool]:
    """A cycle of the walk whose first leg's commanded step size is ``step_size``."""
    return lambda c: c["phase"] == "walk" and c["command"]["step_size"][0] == step_size


def walk_stdin(
    e: Emu, tmp_path: Path, latency_us: int = DEFAULT_LATENCY_US
) -> tuple[subprocess.Popen, Path]:
    """`hexapod walk --stdin` on the emulated bus (binary pipes), logging to tele.jsonl;
    `latency_us` as in `config`."""
    log = tmp_path / "tele.jsonl"
    conf = str(config(tmp_path, latency_us=latency_us))
    args = ["--port", e.path, "--config", conf, "--stdin", "--log", str(log)]
    p = subprocess.Popen(
        [str(HEXAPOD), "walk", *args], stdin=subprocess.PIPE, stderr=subprocess.PIPE
    )
    return p, log


def peak_rss_kib(pid: int) -> int:
    """The process's peak resident set (VmHWM) [KiB]."""
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmHWM:\s+(\d+) kB", status).group(1))  # type: ignore[union-attr]
