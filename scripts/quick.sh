#!/usr/bin/env bash
# The quick-preset tables of docs/results.md: the quick PPO preset (train/hyperparams/ppo.yml) and its
# ablation with the gait locked to the tripod (quick_tripod), each trained with three training
# seeds; their reports on test block 4 (BLOCK below) against the calibrated open-loop
# baselines, the closed-loop baselines and the oracle (tracking over the command grid and in
# the default scenarios, cost of transport, the leg-failure table, return); then the paired
# comparison of the two designs: what gait selection adds.
#   bash scripts/quick.sh [OUT] [STAGE]   # OUT defaults to out/quick; STAGE: all (default),
#                                         # train, evaluate, train_tripod, evaluate_tripod, compare,
#                                         # smoke
# Each stage writes a manifest (hexapod_env.manifest) beside its outputs, with its start and
# end, for the producer quick_preset of results/producers.toml (which gives the whole run's
# minutes on 2 cores).
# STAGE smoke runs every stage at a tiny size into OUT, for the test command: one training seed
# of each preset for a few hundred env steps (TINY), their `train.evaluate --smoke` reports (on
# validation seeds, outside the ledger of test blocks) and the comparison, with a manifest in
# OUT too. HEXAPOD_SKIP_SETUP=1 uses .venv as it is (no scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/quick}"
STAGE="${2:-all}"
# The test block (train/seeds.py; the ledger of used blocks is train/test_blocks.toml): 4, the block of the next report of this design (the
# 2.5 ms physics step, the quick preset on 16 envs and 300 000 env steps; block 1 served
# the design before). Once a report on it is committed (and the block is in the ledger), a
# rerun is declared a reuse; a changed design takes a fresh block,
# `BLOCK=N bash scripts/quick.sh`, and is then no reuse.
BLOCK="${BLOCK:-4}"
REUSE=()
if [ "$BLOCK" = 4 ]; then
  REUSE=(--reuse-test-block "the quick preset's report of block 4 (train/test_blocks.toml): beside the baselines reported there alone, or a reproduction of results/quick_preset")
fi
if [ "${HEXAPOD_SKIP_SETUP:-0}" != 1 ]; then
  bash scripts/setup.sh
fi
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
fi
M=(.venv/bin/python -m hexapod_env.manifest)
P=(--producer quick_preset)
SEEDS=(0 1 2)
TINY=()   # extra training options (the smoke's)
SMOKE=()  # extra report options (the smoke's)
if [[ "$STAGE" == smoke ]]; then
  SEEDS=(0)
  TINY=(--timesteps 256 --set n_envs=1 --set n_steps=128 --set batch_size=64 --set n_epochs=1
    --set warm_start.steps=64 --set warm_start.epochs=1 --set eval_freq=256 --set eval_episodes=1
    --set checkpoint_freq=256 --set env_kwargs.max_episode_s=2.0)
  SMOKE=(--smoke)
  "${M[@]}" begin "$OUT" "${P[@]}" --command "bash scripts/quick.sh $OUT smoke" --seeds "${SEEDS[@]}"
fi
# Whether stage $1 runs; the name a manifest gives it ($1, or smoke).
runs() { [[ "$STAGE" == all || "$STAGE" == smoke || "$STAGE" == "$1" ]]; }
named() { if [[ "$STAGE" == smoke ]]; then echo smoke; else echo "$1"; fi; }
RUNS=() RUNS_TRIPOD=()
for s in "${SEEDS[@]}"; do
  RUNS+=("$OUT/ppo_quick_s$s")
  RUNS_TRIPOD+=("$OUT/ppo_quick_tripod_s$s")
done
if runs train; then
  for s in "${SEEDS[@]}"; do
    .venv/bin/python -m train.train --algo ppo --preset quick --seed "$s" --out "$OUT/ppo_quick_s$s" --no-progress --overwrite "${TINY[@]}"
  done
fi
if runs evaluate; then
  "${M[@]}" begin "$OUT/report" "${P[@]}" --command "bash scripts/quick.sh $OUT $(named evaluate)" --seeds "${SEEDS[@]}"
  .venv/bin/python -m train.evaluate --runs "${RUNS[@]}" \
    --episodes 20 --test-block "$BLOCK" "${REUSE[@]}" --out "$OUT/report" --no-video "${SMOKE[@]}"
  "${M[@]}" end "$OUT/report"
fi
if runs train_tripod; then
  for s in "${SEEDS[@]}"; do
    .venv/bin/python -m train.train --algo ppo --preset quick_tripod --seed "$s" --out "$OUT/ppo_quick_tripod_s$s" --no-progress --overwrite "${TINY[@]}"
  done
fi
if runs evaluate_tripod; then
  "${M[@]}" begin "$OUT/report_tripod" "${P[@]}" --command "bash scripts/quick.sh $OUT $(named evaluate_tripod)" --seeds "${SEEDS[@]}"
  .venv/bin/python -m train.evaluate --runs "${RUNS_TRIPOD[@]}" \
    --episodes 20 --test-block "$BLOCK" "${REUSE[@]}" --controllers policy warm_start --out "$OUT/report_tripod" --no-video \
    --no-recovery "${SMOKE[@]}"  # the quick preset never trains with a failed leg: the ablation compares tracking
  "${M[@]}" end "$OUT/report_tripod"
fi
if runs compare; then
  .venv/bin/python -m train.compare "$OUT/report/metrics.json" "$OUT/report_tripod/metrics.json" \
    --out "$OUT/compare.md"
fi
if [[ "$STAGE" == smoke ]]; then
  "${M[@]}" end "$OUT"
fi
echo "reports: $OUT/report/report.md, $OUT/report_tripod/report.md, $OUT/compare.md"
