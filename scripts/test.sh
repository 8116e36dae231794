#!/usr/bin/env bash
# Every test of the project: formatting, lints, the Rust workspace's tests, the Python tests,
# and every producer of a committed figure at a smoke size.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets --quiet -- -D warnings
echo "== cargo test"
cargo test --workspace --release
echo "== cargo doc, warnings as errors"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
echo "== build the hexapod binary (the SDK conformance tests run it)"
cargo build --release --quiet -p hexapod-cli
echo "== ruff"
.venv/bin/ruff check python train tests mjcf scripts
.venv/bin/ruff format --check python train tests mjcf scripts
echo "== stubtest (python/hexapod_env/_core.pyi against the built module)"
.venv/bin/python -m mypy.stubtest hexapod_env._core
echo "== pytest"
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
fi
.venv/bin/python -m pytest -W error
echo "== every producer of a committed figure, at a smoke size (scripts/reproduce.sh --smoke)"
HEXAPOD_SKIP_SETUP=1 bash scripts/reproduce.sh --smoke
