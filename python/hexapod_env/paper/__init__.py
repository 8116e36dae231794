"""Reproduce the paper's figures and check its claims.

``python -m hexapod_env.paper --out DIR`` writes ``fig06.png``, ``fig08.png``, ``fig09.png``,
``fig10.png``, ``fig11.png``, ``fig12.png``, ``foot_slip.png``, ``paper.json`` (every number,
with the commit it ran at) and ``claims.md`` to DIR, from the Rust core with the paper's
parameters (α = 15, μa = μc = 3, ν in Hz: docs/paper.md, "Units and frames"). With ``--sim``
it first runs the MuJoCo measurements of ``hexapod_env.measure_sim`` into DIR; claims.md
includes them whenever DIR holds their ``sim.json``.
"""

# The modules: figures (the figures), measures (the transitions, bounds and rates the
# figures and claims.md measure), claims (claims.md and paper.json) with sim_claims (its
# MuJoCo section), cli (the command, whose description is the docstring above).

from hexapod_env.paper.claims import claims, commit_id
from hexapod_env.paper.cli import main
from hexapod_env.paper.figures import (
    fig06,
    fig08,
    fig09,
    figs10_12,
    foot_slip,
    stance_speed_spread,
)
from hexapod_env.paper.measures import (
    FREQUENCIES,
    GAITS,
    SETTLE_RAD,
    VARIANTS,
    FrequencyChange,
    Row,
    Variant,
    bounds,
    euler_35ms,
    frequency_change,
    frequency_changes,
    largest_rate_jump,
    measure,
    needed_shifts,
    peak_joint_speed,
    peak_phase_acceleration,
)

__all__ = [
    "FREQUENCIES",
    "GAITS",
    "SETTLE_RAD",
    "VARIANTS",
    "FrequencyChange",
    "Row",
    "Variant",
    "bounds",
    "claims",
    "commit_id",
    "euler_35ms",
    "fig06",
    "fig08",
    "fig09",
    "figs10_12",
    "foot_slip",
    "frequency_change",
    "frequency_changes",
    "largest_rate_jump",
    "main",
    "measure",
    "needed_shifts",
    "peak_joint_speed",
    "peak_phase_acceleration",
    "stance_speed_spread",
]
