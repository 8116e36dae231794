#!/usr/bin/env bash
# The main job on the embedded default (simulation only, no robot):
#   1. the core demo: the paper's Fig. 10 through the whole controller, the CPG transition table;
#   2. train the quick PPO preset (train/hyperparams/ppo.yml) in MuJoCo, seed 0;
#   3. evaluate it against every fixed CPG baseline (flat, rough, slope, a disabled leg):
#      OUT/runs/ppo_quick_s0/report/report.md with plots and one GIF per controller;
#   4. export the policy for the robot: OUT/runs/ppo_quick_s0/policy.safetensors.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out}"
bash scripts/setup.sh
cargo run --release --quiet -p hexapod-core --example demo -- "$OUT"
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
  VIDEO=()
else
  VIDEO=(--no-video)  # no headless OpenGL: the report without videos
fi
RUN="$OUT/runs/ppo_quick_s0"
rm -rf "$RUN"
.venv/bin/python -m train.train --algo ppo --preset quick --seed 0 --out "$RUN" --overwrite
# Test block 4, the quick preset's (scripts/quick.sh): the main job reproduces that report's
# seed 0 (a new design takes a fresh block: train/seeds.py), so it declares the reuse of a
# block of the ledger (train/test_blocks.toml).
.venv/bin/python -m train.evaluate --run "$RUN" --episodes 20 "${VIDEO[@]}" --test-block 4 \
  --reuse-test-block "the main job reproduces the quick preset's report of block 4 for its seed 0"
.venv/bin/python -m train.export --run "$RUN"
echo "report: $RUN/report/report.md; policy: $RUN/policy.safetensors"
