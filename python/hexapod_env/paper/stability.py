"""The static stability margin of the support polygon along a walk (``hexapod_core::analysis``):
intact in the gaits of Table 2, and with two legs lost in the wave gait, the tetrapod gait, the
four-leg gait, and the four-leg gait with the core's damage posture (body shift and foot
placement found by ``Controller.damage_posture``).

The margin is the distance from the body centre (taken as the centre of mass) to the nearest
edge of the convex hull of the feet in stance, negative outside, over one second after four
seconds of settling; lost legs carry nothing. Walk: 40 mm steps, 30 mm high, 1 Hz, forward.

``python -m hexapod_env.paper.stability --out DIR`` writes ``stability.json``, ``stability.md``
and the run's manifest to DIR (``python -m hexapod_env.paper`` writes the first two beside its
figures). ``--smoke`` measures the intact gaits and one pair of lost legs only (a check of the
command, in about a second).
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hexapod_env.core import LEG_NAMES, Controller
from hexapod_env.manifest import Manifest

STEP_M, HEIGHT_M, FREQUENCY_HZ = 0.04, 0.03, 1.0
SETTLE_S, DURATION_S, DT_S = 4.0, 1.0, 0.01


def _margin(gait: str, lost: tuple[int, ...], posture: dict[str, Any] | None = None) -> dict:
    c = Controller()
    step = [0.0 if i in lost else STEP_M for i in range(6)]
    height = [0.0 if i in lost else HEIGHT_M for i in range(6)]
    c.set_command(gait=gait, step_size=step, step_height=height, frequency=FREQUENCY_HZ)
    if posture is not None:
        c.set_command(**posture)
    return dict(c.stability_margin(list(lost), SETTLE_S, DURATION_S, DT_S))


def _damage(gait: str, lost: tuple[int, ...]) -> tuple[dict[str, Any], dict[str, Any]]:
    c = Controller()
    step = [0.0 if i in lost else STEP_M for i in range(6)]
    height = [0.0 if i in lost else HEIGHT_M for i in range(6)]
    c.set_command(gait=gait, step_size=step, step_height=height, frequency=FREQUENCY_HZ)
    d = dict(c.damage_posture(list(lost)))
    posture = {k: d[k] for k in ("body_height", "body_shift", "foot_radial", "foot_tangential")}
    return posture, _margin(gait, lost, posture)


def measure(smoke: bool = False) -> dict[str, Any]:
    """The margins of the module doc; with `smoke`, of the first pair of lost legs only."""
    intact = {g: _margin(g, ()) for g in ("wave", "tetrapod", "rice", "tripod")}
    pairs = {}
    lost_pairs = list(itertools.combinations(range(6), 2))
    for lost in lost_pairs[:1] if smoke else lost_pairs:
        name = "+".join(LEG_NAMES[i] for i in lost)
        four = f"four_leg:{lost[0]}+{lost[1]}"
        posture, with_posture = _damage(four, lost)
        pairs[name] = {
            "neighbours": (lost[1] - lost[0]) % 6 in (1, 5),
            "wave": _margin("wave", lost),
            "tetrapod": _margin("tetrapod", lost),
            "four_leg": _margin(four, lost),
            "four_leg_posture": with_posture,
            "posture": posture,
        }
    return {
        "walk": {"step_m": STEP_M, "height_m": HEIGHT_M, "frequency_hz": FREQUENCY_HZ},
        "intact": intact,
        "two_lost": pairs,
    }


def _cell(m: dict[str, float]) -> str:
    low = "< 3 feet" if m["min_m"] == float("-inf") else f"{1000 * m['min_m']:.0f}"
    return f"{low} / {100 * m['unstable_fraction']:.0f} %"


def markdown(r: dict[str, Any]) -> str:
    lines = [
        "# Static stability margin along the walk",
        "",
        "Written by `python -m hexapod_env.paper.stability` (its docstring defines the measure).",
        'Cells: smallest margin [mm] ("< 3 feet": at times fewer than three feet carry the',
        "body) / share of the time statically unstable (margin < 0 or fewer than three feet).",
        "",
        "| intact | " + " | ".join(r["intact"]) + " |",
        "|---|" + "---|" * len(r["intact"]),
        "| six legs | " + " | ".join(_cell(m) for m in r["intact"].values()) + " |",
        "",
        "| two legs lost | wave | tetrapod | four-leg | four-leg with damage posture |",
        "|---|---|---|---|---|",
    ]
    for name, p in r["two_lost"].items():
        mark = " (neighbours)" if p["neighbours"] else ""
        cells = [_cell(p[k]) for k in ("wave", "tetrapod", "four_leg", "four_leg_posture")]
        lines.append(f"| {name}{mark} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write(out: Path, smoke: bool = False, manifest: bool = True) -> dict[str, Any]:
    """Measures (``smoke``: see `measure`) and writes stability.json, stability.md and, with
    `manifest`, the manifest to ``out`` (a caller writing its own manifest there passes
    ``manifest=False``)."""
    m = Manifest.start([], producer="stability") if manifest else None
    r = measure(smoke)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stability.json").write_text(json.dumps(r, indent=1) + "\n")
    (out / "stability.md").write_text(markdown(r))
    if m is not None:
        m.finish(out)
    return r


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m hexapod_env.paper.stability", description=__doc__.split("\n\n")[0]
    )
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--smoke", action="store_true", help="the intact gaits and one lost pair only (a check)"
    )
    a = p.parse_args(argv)
    write(a.out, smoke=a.smoke)
    print(f"wrote {a.out}/stability.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
