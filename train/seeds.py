"""The three disjoint seed ranges of the project, in one place.

- ``TRAINING``, 0 … 9 999: a run's ``--seed`` and its training envs (``seed`` …
  ``seed + n_envs − 1``);
- ``VALIDATION``, 20 000 … 29 999: everything that selects or tunes: the evaluations during
  training (the "best" model), the calibration of the fixed baselines, the speed rule's
  thresholds, the oracle's gait per scenario, hyperparameter tuning;
- ``TEST``, 10 000 … 19 999: the report (``train.evaluate``) only; nothing is tuned or
  selected on them.

An episode reset with seed ``s`` samples its commands, terrain and randomisation from ``s``
alone, so two controllers reset with the same seed meet the same episode. The validation
range is split into blocks, one per purpose, so that a selection never reuses the episodes
another selection was made on (``EVAL_DURING_TRAINING``, ``CALIBRATION``, ``ORACLE``).

The test range is split into blocks of ``TEST_BLOCK_SIZE`` seeds (``test_block``). A block
serves one report of one design: once anything changes after a report has been seen, the
next report takes a fresh block. ``TEST_BLOCKS`` is the ledger of the blocks committed
reports used and for what. ``train.evaluate --test-block K`` picks one (default: the first
block not in the ledger, ``free_test_block()``), and refuses a block of the ledger unless
told why the report may reuse it (``--reuse-test-block REASON``: a reproduction of that
block's report, say); the report's header then says that the block is reused, and why.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

TRAINING = range(0, 10_000)
TEST = range(10_000, 20_000)
VALIDATION = range(20_000, 30_000)

#: Validation block: the episodes of the evaluations during training (model selection).
EVAL_DURING_TRAINING = range(20_000, 21_000)
#: Validation block: the episodes that check and tune the baselines' calibration.
CALIBRATION = range(21_000, 22_000)
#: Validation block: the episodes on which the oracle picks its gait per scenario.
ORACLE = range(22_000, 23_000)
#: Validation block: the episodes that report the proprioceptive estimate's accuracy
#: (``scripts/estimator_accuracy.py``).
ESTIMATOR = range(23_000, 24_000)
#: Validation block: the leg-loss episodes that tune the damage rule
#: (``hexapod_env.baselines.DamageRuleBaseline``, ``train.damage``).
DAMAGE = range(24_000, 25_000)
#: Validation block: the episodes of a smoke report (``train.evaluate --smoke``), which is
#: no report and claims no test block.
SMOKE = range(29_000, 30_000)


def _ledger() -> dict[int, str]:
    """``train/test_blocks.toml``'s blocks, by number."""
    with (Path(__file__).with_name("test_blocks.toml")).open("rb") as f:
        return {int(k): str(v) for k, v in tomllib.load(f)["blocks"].items()}


#: Seeds of a test block.
TEST_BLOCK_SIZE = 1000
#: The ledger: every test block a committed report used, and for which design
#: (``train/test_blocks.toml``, a record kept apart from the code).
TEST_BLOCKS = _ledger()


class SeedError(ValueError):
    """A seed outside the range its purpose allows."""


def take(block: range, n: int) -> list[int]:
    """The first ``n`` seeds of ``block``; refuses more than the block holds."""
    if not 0 <= n <= len(block):
        raise SeedError(f"{n} seeds asked of a block of {len(block)} ({block.start} …)")
    return list(block[:n])


def test_block(k: int) -> range:
    """Test block ``k`` (``TEST_BLOCK_SIZE`` seeds from ``TEST.start + k · size``)."""
    n = len(TEST) // TEST_BLOCK_SIZE
    if not 0 <= k < n:
        raise SeedError(f"test block = {k}: expected 0 ..= {n - 1}")
    start = TEST.start + k * TEST_BLOCK_SIZE
    return range(start, start + TEST_BLOCK_SIZE)


def free_test_block() -> int:
    """The first test block no committed report used (not in ``TEST_BLOCKS``)."""
    n = len(TEST) // TEST_BLOCK_SIZE
    for k in range(n):
        if k not in TEST_BLOCKS:
            return k
    raise SeedError(f"every one of the {n} test blocks is in the ledger (train/test_blocks.toml)")


def check_test_block(k: int, reuse: str | None = None) -> str | None:
    """Test block ``k`` for a new report: refused (``SeedError``) if a committed report used
    it, unless ``reuse`` says why this report may reuse it. Returns the reason of a reuse
    (None for a fresh block)."""
    test_block(k)
    if k not in TEST_BLOCKS:
        return None
    if not reuse or not reuse.strip():
        raise SeedError(
            f"test block {k} is in the ledger of train/test_blocks.toml ({TEST_BLOCKS[k]}). "
            f"A block serves one report of one design: take a fresh one (--test-block "
            f"{free_test_block()}), or say why this report may reuse it "
            "(--reuse-test-block REASON, e.g. a reproduction of that report)"
        )
    return reuse.strip()


def check_training_seed(seed: int, n_envs: int = 1) -> None:
    """A run's seed: its training envs ``seed`` … ``seed + n_envs − 1`` lie in ``TRAINING``."""
    if seed not in TRAINING or seed + n_envs - 1 not in TRAINING:
        raise SeedError(
            f"seed = {seed} with {n_envs} envs: training seeds are "
            f"{TRAINING.start} ..= {TRAINING.stop - 1} (train/seeds.py)"
        )


#: The validation range's blocks, each for one use.
VALIDATION_BLOCKS = (EVAL_DURING_TRAINING, CALIBRATION, ORACLE, ESTIMATOR, DAMAGE, SMOKE)


def disjoint() -> bool:
    """True when the three ranges share no seed, and neither do the validation blocks, each
    inside the validation range (tested)."""
    sets = [set(TRAINING), set(VALIDATION), set(TEST)]
    blocks = [set(b) for b in VALIDATION_BLOCKS]
    return (
        all(not (a & b) for i, a in enumerate(sets) for b in sets[i + 1 :])
        and all(not (a & b) for i, a in enumerate(blocks) for b in blocks[i + 1 :])
        and all(b <= sets[1] for b in blocks)
    )
