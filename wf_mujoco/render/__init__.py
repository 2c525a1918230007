"""Figures of the tutorial's concepts (matplotlib); offscreen MuJoCo video comes later."""

from __future__ import annotations

from wf_mujoco.render.figures import (
    draw_footprint,
    draw_goal,
    draw_scenario,
    draw_trajectory,
    draw_workspace,
    save_figure,
    scenario_figure,
)

__all__ = [
    "draw_footprint",
    "draw_goal",
    "draw_scenario",
    "draw_trajectory",
    "draw_workspace",
    "save_figure",
    "scenario_figure",
]
