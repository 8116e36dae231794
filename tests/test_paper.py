"""`python -m hexapod_env.paper` writes every figure and claims.md with the measured claims."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hexapod_env.core import measure_transition
from hexapod_env.paper import (
    GAITS,
    bounds,
    frequency_change,
    largest_rate_jump,
    stance_speed_spread,
)

ROOT = Path(__file__).resolve().parent.parent


def test_paper_command_writes_figures_and_claims(tmp_path):
    out = tmp_path / "paper"
    proc = subprocess.run(
        [sys.executable, "-m", "hexapod_env.paper", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("fig06", "fig08", "fig09", "fig10", "fig11", "fig12", "foot_slip"):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert png.stat().st_size > 20_000, name
    claims = (out / "claims.md").read_text()
    for section in ("## Definitions", "## Verdicts", "*Fig. 9:", "traditional, λ = 5"):
        assert section in claims
    numbers = json.loads((out / "paper.json").read_text())
    assert numbers["commit"] in claims
    assert len(numbers["frequency_change"]) == 12 * 3
    assert len(numbers["transitions"]) == 5
    # Without sim.json in the folder there is no MuJoCo section.
    assert "## Measured in MuJoCo" not in claims
    # 4 variants × 48 transitions in the tables.
    assert claims.count(" → ") >= 4 * 48
    assert "0 invalid turning points in all 48 transitions" in claims


def test_cubic_stance_slips_and_linear_does_not():
    _, cubic = stance_speed_spread("cubic", "wave", seconds=1.0)
    _, linear = stance_speed_spread("linear", "wave", seconds=1.0)
    assert cubic.max() > 0.1  # m/s
    assert linear.max() < 1e-3  # only the last of the amplitude transient


def test_a_frequency_change_mid_transition_keeps_the_transition_in_cycles():
    kept = frequency_change(1.0, "rice", "tripod")
    faster = frequency_change(2.0, "rice", "tripod")
    slower = frequency_change(0.5, "rice", "tripod")
    # Faster in seconds at 2 Hz, slower at 0.5 Hz, about the same in the leader's cycles.
    assert faster.settle_s < kept.settle_s < slower.settle_s
    for x in (faster, slower):
        assert abs(x.settle_cycles - kept.settle_cycles) < 0.1, (x, kept)
        assert 1.0 < x.min_rate and x.max_rate < 3.0


def test_phase_rates_jump_during_transitions_and_not_in_steady_walking():
    jump, steady = largest_rate_jump()
    assert jump > 1.0  # rad/s between two 1 ms samples: eq. (17)'s jump at ±π
    assert steady < 1e-9


def test_three_bounds_leader_fixed_is_the_cores_and_a_free_leader_halves_tetrapod_tripod():
    for a in GAITS:
        for b in GAITS:
            if a != b:
                lead, thresh, free = bounds(a, b, 2.0)
                assert abs(lead - measure_transition(a, b, 2.0)["bound_s"]) < 1e-9
                assert free <= thresh < lead
    # One follower must shift by π with the leader fixed (one period); with the leader free
    # to move too, every leg shifts by at most π/2: half a period.
    lead, thresh, free = bounds("tetrapod", "tripod", 1.0)
    assert abs(lead - 1.0) < 1e-9 and abs(free - 0.5) < 1e-3
    assert abs(thresh - (1.0 - 0.05 / 3.141592653589793)) < 1e-9


def test_every_verdict_can_be_given():
    from hexapod_env.paper.measures import verdict

    assert verdict(6, 6) == "holds"
    assert verdict(3, 6) == "partly holds"
    assert verdict(5, 6) == "partly holds"
    assert verdict(2, 6) == "does not hold"
    assert verdict(0, 0) == "does not hold"
    with pytest.raises(ValueError, match="met = 7"):
        verdict(7, 6)


def test_the_sim_verdicts_follow_the_data():
    """The committed sim.json's per-leg lift (most legs outside 10 %) gives "does not hold",
    and a lift within 10 % on every leg would give "holds"."""
    import copy

    from hexapod_env.paper.sim_claims import sim_section

    sim = json.loads((ROOT / "results" / "measure" / "sim.json").read_text())
    legs = sim["per_leg"]["legs"]
    met = sum(abs(r["lift_m"] / r["step_height_m"] - 1) <= 0.1 for r in legs)
    text = sim_section(sim)
    want = (
        "holds"
        if met == len(legs)
        else "partly holds"
        if 2 * met >= len(legs)
        else ("does not hold")
    )
    assert f"{want} for the lift** (criterion: within 10 % on every leg; {met} of" in text
    ideal = copy.deepcopy(sim)
    for r in ideal["per_leg"]["legs"]:
        r["lift_m"] = r["step_height_m"]
    assert "holds for the lift** (criterion" in sim_section(ideal)
    assert "partly holds for the lift" not in sim_section(ideal)


def test_each_sim_verdict_can_be_any_verdict():
    """Omnidirectional walking, Fig. 7 and Fig. 9 follow ``verdict``: all cases meeting the
    criterion hold, half partly, fewer do not."""
    import copy

    from hexapod_env.paper.measures import GAITS
    from hexapod_env.paper.sim_claims import sim_section

    base = json.loads((ROOT / "results" / "measure" / "sim.json").read_text())

    def calm(sim: dict) -> dict:
        sim = copy.deepcopy(sim)
        for r in sim["omni"].values():
            r.update(fell=False, direction_error_deg=1.0, speed_m_s=0.1)
        for fig in ("fig7", "fig9"):
            for r in sim[fig].values():
                r["fell"] = False
                r["during"].update(roll_max_deg=0.5, pitch_max_deg=0.5)
        return sim

    ideal = calm(base)
    text = sim_section(ideal)
    assert "(δ ≠ 0, eq. 25): **holds**" in text
    assert f"{len(GAITS)} of {len(GAITS)} gaits meet it" in text
    assert "stable during the transition*:\n  **holds in simulation**" in text
    assert "**holds in simulation for the one transition measured**" in text
    # Half the gaits fall once; one of the two Fig. 7 transitions tilts; Fig. 9's run falls.
    half = calm(base)
    for g in GAITS[: len(GAITS) // 2]:
        next(r for k, r in half["omni"].items() if k.startswith(f"{g}/"))["fell"] = True
    first = next(iter(half["fig7"].values()))
    first["during"]["roll_max_deg"] = 3.0
    half["fig9"]["1 -> 1.5 Hz mid-transition"]["fell"] = True
    text = sim_section(half)
    assert "(δ ≠ 0, eq. 25): **partly holds**" in text
    assert "**partly holds in simulation** (criterion, per transition" in text
    assert "**does not hold in simulation for the one transition measured**" in text
    # Every gait off course; every Fig. 7 transition falls.
    none = calm(base)
    for r in none["omni"].values():
        r["direction_error_deg"] = 9.0
    for r in none["fig7"].values():
        r["fell"] = True
    text = sim_section(none)
    assert "(δ ≠ 0, eq. 25): **does not hold**" in text and "0 of" in text
    assert "**does not hold in simulation** (criterion, per transition" in text
    # The reference run at a constant frequency is not a case of the claim.
    ref = calm(base)
    ref["fig9"]["constant 1 Hz"]["fell"] = True
    assert "**holds in simulation for the one transition measured**" in sim_section(ref)
