"""Figures of the tutorial's scenarios and concepts (matplotlib) and offscreen MuJoCo video."""

from __future__ import annotations

from wf_mujoco.render.concepts import (
    fig_grid_plan,
    fig_level_sets,
    fig_navigation_function,
    fig_triangulation_field,
)
from wf_mujoco.render.figures import (
    draw_footprint,
    draw_goal,
    draw_scenario,
    draw_trajectory,
    draw_workspace,
    save_figure,
    scenario_figure,
)
from wf_mujoco.render.video import (
    VIDEO_SUFFIXES,
    iter_frames,
    render_frames,
    render_rollout,
    write_video,
)

__all__ = [
    "VIDEO_SUFFIXES",
    "draw_footprint",
    "draw_goal",
    "draw_scenario",
    "draw_trajectory",
    "draw_workspace",
    "fig_grid_plan",
    "fig_level_sets",
    "fig_navigation_function",
    "fig_triangulation_field",
    "iter_frames",
    "render_frames",
    "render_rollout",
    "save_figure",
    "scenario_figure",
    "write_video",
]
