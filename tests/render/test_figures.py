"""Scenario figures: every scenario draws, with labelled axes and every obstacle."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.render import save_figure, scenario_figure


@pytest.mark.parametrize("name", scenarios.names())
def test_scenario_figure(name, tmp_path):
    sc = scenarios.load(name)
    path_states = np.linspace(sc.start, sc.goal.center, 20)
    fig = scenario_figure(sc, [path_states], collided=[True])
    (ax,) = fig.axes
    assert ax.get_xlabel().endswith("[m]") and ax.get_ylabel().endswith("[m]")
    assert name in ax.get_title()
    # bounds + obstacles + goal region + goal footprint + start footprint + trajectory ones
    assert len(ax.patches) >= 1 + len(sc.workspace.obstacles) + 3
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    assert ax.get_xlim()[0] <= xmin and ax.get_xlim()[1] >= xmax
    assert ax.get_ylim()[0] <= ymin and ax.get_ylim()[1] >= ymax
    out = save_figure(fig, tmp_path / "sub" / f"{name}.png")
    assert out.stat().st_size > 5_000
