#!/usr/bin/env bash
# Set-up shared by main.sh and test.sh: a virtual environment in .venv with the Python
# tools from PyPI, and the Rust extension built into it. Idempotent; safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
# Headless MuJoCo rendering (MUJOCO_GL=egl) needs Mesa's EGL; install it where it is missing.
if ! ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 >/dev/null
  else
    echo "setup: Mesa EGL is missing and cannot be installed here: rendering tests will be skipped" >&2
  fi
fi
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip
.venv/bin/python -m pip install -q --disable-pip-version-check -r requirements-dev.txt
# The package's source is python/hexapod_env (pyproject.toml, python-source): the editable
# install points .venv at python/ and the extension lands in python/hexapod_env/. A root-level
# hexapod_env/ holding only an extension built for the root layout is removed, so that nothing
# named hexapod_env remains at the root.
if [ -d hexapod_env ] && [ ! -e hexapod_env/__init__.py ]; then
  rm -f hexapod_env/_core*.so
  rm -rf hexapod_env/__pycache__ hexapod_env/*/__pycache__
  rmdir hexapod_env/* hexapod_env 2>/dev/null || true
fi
VIRTUAL_ENV="$PWD/.venv" .venv/bin/maturin develop --release --quiet
