#!/usr/bin/env bash
# The gait-selection tables of docs/results.md: the robust PPO preset (train/hyperparams/ppo.yml) and its
# ablation with the gait locked to the tripod (robust_tripod), each trained with three training
# seeds; then each one's multi-seed report on test block 5 (BLOCK below) against the
# calibrated open-loop baselines, the closed-loop baselines and the oracle in every named
# scenario, with the 21-case leg-failure table; then the paired comparison of the two.
#   bash scripts/robust.sh [OUT] [STAGE]   # OUT defaults to out/robust; STAGE: all (default),
#                                          # train, evaluate, train_tripod, evaluate_tripod, compare,
#                                          # smoke
# The reports land in OUT/report/ and OUT/report_tripod/, the comparison in OUT/compare.md;
# each report's manifest (hexapod_env.manifest) is for the producer robust_report of
# results/producers.toml.
# STAGE smoke runs every stage at a tiny size into OUT, for the test command: one training seed
# of each preset for a few hundred env steps (TINY), their `train.evaluate --smoke` reports (on
# validation seeds, outside the ledger of test blocks) and the comparison, with a manifest in
# OUT too. HEXAPOD_SKIP_SETUP=1 uses .venv as it is (no scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/robust}"
STAGE="${2:-all}"
# The test block (train/seeds.py; the ledger of used blocks is train/test_blocks.toml): 5,
# the block of the next report of this design (the 2.5 ms physics step; block 2 served
# the design before). Once a report on it is committed (and the block is in the ledger), a
# rerun is declared a reuse; a changed design takes a fresh block,
# `BLOCK=N bash scripts/robust.sh`, and is then no reuse.
BLOCK="${BLOCK:-5}"
REUSE=()
if [ "$BLOCK" = 5 ]; then
  REUSE=(--reuse-test-block "a reproduction of results/robust_report (scripts/robust.sh)")
fi
if [ "${HEXAPOD_SKIP_SETUP:-0}" != 1 ]; then
  bash scripts/setup.sh
fi
if ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa.so.0'; then
  export MUJOCO_GL=egl
  VIDEO=()
else
  VIDEO=(--no-video)
fi
M=(.venv/bin/python -m hexapod_env.manifest)
P=(--producer robust_report)
SEEDS=(0 1 2)
TINY=()   # extra training options (the smoke's)
SMOKE=()  # extra report options (the smoke's)
if [[ "$STAGE" == smoke ]]; then
  SEEDS=(0)
  TINY=(--timesteps 256 --set n_envs=1 --set n_steps=128 --set batch_size=64 --set n_epochs=1
    --set warm_start.steps=64 --set warm_start.epochs=1 --set warm_start.dagger_epochs=1
    --set eval_freq=256 --set eval_episodes=1 --set checkpoint_freq=256
    --set env_kwargs.max_episode_s=2.0)
  SMOKE=(--smoke)
  "${M[@]}" begin "$OUT" "${P[@]}" --command "bash scripts/robust.sh $OUT smoke" --seeds "${SEEDS[@]}"
fi
# Whether stage $1 runs; the name a manifest gives it ($1, or smoke).
runs() { [[ "$STAGE" == all || "$STAGE" == smoke || "$STAGE" == "$1" ]]; }
named() { if [[ "$STAGE" == smoke ]]; then echo smoke; else echo "$1"; fi; }
RUNS=() RUNS_TRIPOD=()
for s in "${SEEDS[@]}"; do
  RUNS+=("$OUT/ppo_robust_s$s")
  RUNS_TRIPOD+=("$OUT/ppo_robust_tripod_s$s")
done
if runs train; then
  for s in "${SEEDS[@]}"; do
    .venv/bin/python -m train.train --algo ppo --preset robust --seed "$s" --out "$OUT/ppo_robust_s$s" --no-progress --overwrite "${TINY[@]}"
  done
fi
if runs train_tripod; then
  for s in "${SEEDS[@]}"; do
    .venv/bin/python -m train.train --algo ppo --preset robust_tripod --seed "$s" --out "$OUT/ppo_robust_tripod_s$s" --no-progress --overwrite "${TINY[@]}"
  done
fi
if runs evaluate; then
  "${M[@]}" begin "$OUT/report" "${P[@]}" --command "bash scripts/robust.sh $OUT $(named evaluate)" --seeds "${SEEDS[@]}"
  .venv/bin/python -m train.evaluate --runs "${RUNS[@]}" \
    --scenarios all --episodes 20 --test-block "$BLOCK" "${REUSE[@]}" --out "$OUT/report" "${VIDEO[@]}" "${SMOKE[@]}"
  "${M[@]}" end "$OUT/report"
fi
if runs evaluate_tripod; then
  "${M[@]}" begin "$OUT/report_tripod" "${P[@]}" --command "bash scripts/robust.sh $OUT $(named evaluate_tripod)" --seeds "${SEEDS[@]}"
  .venv/bin/python -m train.evaluate --runs "${RUNS_TRIPOD[@]}" \
    --scenarios all --episodes 20 --test-block "$BLOCK" "${REUSE[@]}" --controllers policy warm_start \
    --out "$OUT/report_tripod" --no-video "${SMOKE[@]}"
  "${M[@]}" end "$OUT/report_tripod"
fi
if runs compare; then
  .venv/bin/python -m train.compare "$OUT/report/metrics.json" "$OUT/report_tripod/metrics.json" \
    --out "$OUT/compare.md"
fi
if [[ "$STAGE" == smoke ]]; then
  "${M[@]}" end "$OUT"
fi
echo "report: $OUT/report/report.md"
