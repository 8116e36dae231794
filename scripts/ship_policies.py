"""Ship trained policies: export run folders into ``policies/`` with an index a user can read.

    .venv/bin/python -m scripts.ship_policies out/quick/ppo_quick_s0 out/quick/ppo_quick_s1 ...

Each run's model (``best``, the one its report evaluates) becomes
``policies/<run name>.safetensors`` (``train.export``: the actor, the observation
statistics, the env options and the pipeline spec it was trained with), and
``policies/index.json`` lists per file its run, preset and seed, the commit it was trained at
(the run's ``evaluation.json``), its best validation return, its observation and action
sizes, and the file's SHA-256. Run one with ``hexapod replay --policy policies/FILE`` (on the
emulator: ``hexapod emulate`` first), or in Python through ``train.export.RustPolicy``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import yaml

from hexapod_env.core import Policy
from train.export import export

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", type=Path, nargs="+", help="run folders")
    p.add_argument("--out", type=Path, default=ROOT / "policies")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    index_path = a.out / "index.json"
    index = json.loads(index_path.read_text()) if index_path.is_file() else {}
    for run in a.runs:
        target = a.out / f"{run.name}.safetensors"
        export(run, target, "best")
        cfg = yaml.safe_load((run / "config.yml").read_text())
        ev = json.loads((run / "evaluation.json").read_text())
        pol = Policy(str(target))
        index[target.name] = {
            "run": run.name,
            "preset": cfg["preset"],
            "seed": cfg["seed"],
            "trained_at_commit": ev.get("commit", "not recorded"),
            "best_validation_return": round(float(ev["best"]["mean_return"]), 2),
            "timesteps": ev["timesteps"],
            "obs_dim": pol.obs_dim,
            "action_dim": pol.action_dim,
            "sha256": hashlib.sha256(target.read_bytes()).hexdigest(),
        }
        print(f"{target}: {index[target.name]}")
    index_path.write_text(json.dumps(dict(sorted(index.items())), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
