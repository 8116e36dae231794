#!/usr/bin/env bash
# Every test of the project: formatting, lints, the Rust workspace's tests, the Python tests,
# and every producer of a committed figure at a smoke size.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each stage prints the seconds since the start.
stage() { echo "== $* (at ${SECONDS} s)"; }
bash scripts/setup.sh
stage "cargo fmt --check"
cargo fmt --all -- --check
stage "cargo clippy -D warnings"
cargo clippy --workspace --all-targets --quiet -- -D warnings
stage "cargo test"
if cargo nextest --version >/dev/null 2>&1; then
  # cargo-nextest runs the test binaries side by side, each test in its own process;
  # it leaves out the doctests, which cargo test runs after it.
  cargo nextest run --workspace --release --no-fail-fast
  cargo test --workspace --release --doc
else
  cargo test --workspace --release
fi
stage "cargo doc, warnings as errors"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
stage "build the hexapod binary (the SDK conformance tests run it)"
cargo build --release --quiet -p hexapod-cli
stage "ruff"
.venv/bin/ruff check python train tests mjcf scripts
.venv/bin/ruff format --check python train tests mjcf scripts
stage "stubtest (python/hexapod_env/_core.pyi against the built module)"
.venv/bin/python -m mypy.stubtest hexapod_env._core
stage "pytest"
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
fi
# Two workers (pytest-xdist): the tests that touch the wall clock are soaked beside a full CPU
# load (scripts/stress_tests.py), so they can share the two cores with each other.
.venv/bin/python -m pytest -W error -n 2
stage "every producer of a committed figure, at a smoke size (scripts/reproduce.sh --smoke)"
HEXAPOD_SKIP_SETUP=1 bash scripts/reproduce.sh --smoke
stage "all passed"
