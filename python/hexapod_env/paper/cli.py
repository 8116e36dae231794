"""The command ``python -m hexapod_env.paper`` (the package's docstring)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import hexapod_env.paper as paper
from hexapod_env.paper.claims import claims
from hexapod_env.paper.figures import fig06, fig08, fig09, figs10_12, foot_slip


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hexapod_env.paper", description=paper.__doc__)
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--sim", action="store_true", help="also run the MuJoCo measurements (a few minutes)"
    )
    parser.add_argument(
        "--smoke",
        action="store_true",
        help="a check of the command in seconds: the figures and a smaller stability.md, "
        "without claims.md and paper.json (their transitions take longer)",
    )
    args = parser.parse_args(argv)
    if args.smoke and args.sim:
        parser.error("--smoke runs no MuJoCo measurements: leave out --sim")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.sim:
        from hexapod_env.measure_sim import measure_all

        measure_all(out)
    fig06(out)
    fig08(out)
    fig09(out)
    figs10_12(out)
    slip = foot_slip(out)
    if not args.smoke:
        sim_path = out / "sim.json"
        sim = json.loads(sim_path.read_text()) if sim_path.exists() else None
        claims(out, slip, sim)
    from hexapod_env.paper.stability import write as stability

    # The folder's manifest is its producer's (scripts/measure.py), not the stability's.
    stability(out, smoke=args.smoke, manifest=False)
    written = "" if args.smoke else " paper.json, claims.md,"
    print(f"wrote {out}/fig06.png … fig12.png, foot_slip.png,{written} stability.md")
    return 0
