"""Figures of the tutorial's concepts (matplotlib) and offscreen MuJoCo video."""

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
    "iter_frames",
    "render_frames",
    "render_rollout",
    "save_figure",
    "scenario_figure",
    "write_video",
]
