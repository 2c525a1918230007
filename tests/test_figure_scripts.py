"""The figure scripts of Sections II–IV run headless and write their figures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.mark.slow
@pytest.mark.parametrize(
    "script",
    [
        "fig05_reachability_tree",
        "fig06_lattice",
        "fig07_cell_search",
        "fig08_rrt",
        "fig14_grid_exploration",
        "fig16_gap_navigation_tree",
    ],
)
def test_figure_script_writes_pngs(script, tmp_path):
    subprocess.run(
        [sys.executable, str(SCRIPTS / f"{script}.py"), "--out", str(tmp_path)],
        check=True,
        capture_output=True,
        env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"},
        timeout=300,
    )
    pngs = list(tmp_path.glob("*.png"))
    assert pngs and all(p.stat().st_size > 10_000 for p in pngs)


@pytest.mark.slow
def test_five_step_design_script_goes_through_every_step():
    out = subprocess.run(
        [sys.executable, str(SCRIPTS / "five_step_design.py"), "--seeds", "1", "--horizon", "25"],
        check=True,
        capture_output=True,
        text=True,
        env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"},
        timeout=600,
    ).stdout
    for step in range(1, 6):
        assert f"Step {step} - " in out
    assert "localize   particle      1.00" in out
