"""`python -m hexapod_env.paper` writes every figure and claims.md with the measured claims."""

import subprocess
import sys

from hexapod_env.paper import stance_speed_spread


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
    for section in ("## Definitions", "## Verdicts", "## Foot slip", "traditional, λ = 5"):
        assert section in claims
    # 4 variants × 48 transitions in the tables.
    assert claims.count(" → ") >= 4 * 48
    assert "0 invalid turning points in all 48 transitions" in claims


def test_cubic_stance_slips_and_linear_does_not():
    _, cubic = stance_speed_spread("cubic", "wave", seconds=1.0)
    _, linear = stance_speed_spread("linear", "wave", seconds=1.0)
    assert cubic.max() > 0.1  # m/s
    assert linear.max() < 1e-3  # only the last of the amplitude transient
