"""Matplotlib figures of workspaces, obstacles, footprints, goal regions and trajectories.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot state), so
they work headless and in worker processes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch, Rectangle
from matplotlib.path import Path as MplPath

from wf_mujoco.geometry import Workspace

OBSTACLE_STYLE = {"facecolor": "0.55", "edgecolor": "0.25", "linewidth": 0.8}
GOAL_COLOR = "tab:green"
START_COLOR = "tab:blue"


def _patch(geom, **style) -> PathPatch:
    """A matplotlib patch of a shapely (multi)polygon, holes included."""
    polygons = getattr(geom, "geoms", [geom])
    vertices, codes = [], []
    for poly in polygons:
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords)
            vertices.append(xy)
            codes.append([MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY])
    return PathPatch(MplPath(np.concatenate(vertices), np.concatenate(codes)), **style)


def draw_workspace(ax: Axes, workspace: Workspace) -> None:
    """Draw the workspace bounds and its obstacles, and fit the axes to the bounds."""
    xmin, ymin, xmax, ymax = workspace.bounds
    ax.add_patch(
        Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, edgecolor="k", lw=1.2)
    )
    for obstacle in workspace.obstacles:
        ax.add_patch(_patch(obstacle.shapely, **OBSTACLE_STYLE))
    pad = 0.02 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")


def draw_footprint(ax: Axes, footprint, q: np.ndarray, **style) -> None:
    """Draw the robot's footprint at configuration ``q`` (shape (c,))."""
    style = {"facecolor": "none", "edgecolor": START_COLOR, "linewidth": 1.0} | style
    ax.add_patch(_patch(footprint.shapely_at(np.asarray(q, dtype=float)), **style))


def draw_goal(ax: Axes, scenario) -> None:
    """Draw the goal region's projection on the plane, and its heading if constrained."""
    system, goal = scenario.system, scenario.goal
    ix, iy = system.config_indices[:2]
    cx, cy = goal.center[ix], goal.center[iy]
    tx, ty = goal.tolerance[ix], goal.tolerance[iy]
    ax.add_patch(
        Rectangle(
            (cx - tx, cy - ty),
            2 * tx,
            2 * ty,
            facecolor=GOAL_COLOR,
            alpha=0.25,
            edgecolor=GOAL_COLOR,
            label="goal region",
        )
    )
    scale = 0.04 * max(np.ptp(np.reshape(scenario.workspace.bounds, (2, 2)), axis=0))
    h = system.heading_index
    if h is not None and np.isfinite(goal.tolerance[h]):
        th = goal.center[h]
        ax.arrow(cx, cy, scale * np.cos(th), scale * np.sin(th), color=GOAL_COLOR, width=scale / 8)
    draw_footprint(
        ax,
        scenario.footprint,
        goal.center[list(system.config_indices)],
        edgecolor=GOAL_COLOR,
        linestyle="--",
    )


def draw_trajectory(
    ax: Axes,
    scenario,
    states: np.ndarray,
    *,
    color: str = "tab:orange",
    footprints: int = 6,
    label: str | None = None,
    collided: bool = False,
) -> None:
    """Draw a trajectory's path, a few footprints along it, and a cross where it collided.

    Args:
        states: (T, n) states.
        footprints: how many footprints to draw, evenly spaced in time.
        collided: mark the last state as a collision.
    """
    states = np.atleast_2d(states)
    system = scenario.system
    ix, iy = system.config_indices[:2]
    ax.plot(states[:, ix], states[:, iy], color=color, lw=1.2, label=label)
    q = states[:, list(system.config_indices)]
    for k in np.unique(np.linspace(0, len(states) - 1, max(footprints, 2)).round().astype(int)):
        draw_footprint(ax, scenario.footprint, q[k], edgecolor=color, linewidth=0.7, alpha=0.8)
    if collided:
        ax.plot(states[-1, ix], states[-1, iy], "x", color="tab:red", ms=8, mew=2)


def draw_scenario(ax: Axes, scenario, *, title: bool = True) -> None:
    """Draw a scenario: workspace, obstacles, the start footprint and the goal region."""
    system = scenario.system
    draw_workspace(ax, scenario.workspace)
    draw_goal(ax, scenario)
    start_q = scenario.start[list(system.config_indices)]
    draw_footprint(ax, scenario.footprint, start_q, facecolor=START_COLOR, alpha=0.5)
    ix, iy = system.config_indices[:2]
    ax.set_xlabel(f"{system.state_names[ix]} [m]")
    ax.set_ylabel(f"{system.state_names[iy]} [m]")
    if title:
        ax.set_title(f"{scenario.name} ({system.name})", fontsize=10)


def scenario_figure(
    scenario,
    trajectories: Sequence[np.ndarray] = (),
    *,
    collided: Sequence[bool] | None = None,
    size: tuple[float, float] = (6.0, 5.0),
) -> Figure:
    """A figure of one scenario with optional (T, n) trajectories drawn over it."""
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.add_subplot()
    draw_scenario(ax, scenario)
    flags = collided if collided is not None else [False] * len(trajectories)
    for states, hit in zip(trajectories, flags, strict=True):
        draw_trajectory(ax, scenario, states, collided=hit)
    return fig


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save ``fig`` to ``path`` (format from the suffix), creating parent directories."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
