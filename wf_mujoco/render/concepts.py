"""Figures of the feedback concepts (Section III): grid plans, navigation functions and
triangulation fields (Figs. 9–12).

The objects drawn are duck-typed (the protocols below): render sits below the algorithm
packages and must not import :mod:`wf_mujoco.feedback`, whose grid problems, cost-to-go
functions and triangulation fields satisfy them.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from wf_mujoco.geometry import Workspace
from wf_mujoco.render.figures import GOAL_COLOR, START_COLOR, draw_workspace

__all__ = [
    "fig_grid_plan",
    "fig_level_sets",
    "fig_navigation_function",
    "fig_triangulation_field",
]


class GridLike(Protocol):
    """A 4-connected grid problem, e.g. :class:`wf_mujoco.feedback.grid.GridProblem`.

    ``free`` and ``goal_mask`` are ``(H, W)`` bool, ``start`` a ``(row, col)`` or None,
    ``moves`` the ``(4, 2)`` (d_row, d_col) of the motions indexed by action and
    ``terminate`` the terminate action (motions are the actions 0 ≤ u < terminate).
    """

    free: np.ndarray
    start: tuple[int, int] | None

    @property
    def shape(self) -> tuple[int, int]: ...
    @property
    def goal_mask(self) -> np.ndarray: ...
    @property
    def moves(self) -> np.ndarray: ...
    @property
    def terminate(self) -> int: ...


class CostToGoLike(Protocol):
    """A cost-to-go G [m] to ``goal`` ``(2,)``, e.g. :class:`wf_mujoco.feedback.CostToGo`:
    ``G(points (N, 2)) → (N,)`` and ``integral_curves(starts (K, 2), step=, max_steps=)
    → ((T, K, 2) positions, (K,) reached)``."""

    workspace: Workspace
    goal: np.ndarray

    def __call__(self, points: np.ndarray) -> np.ndarray: ...
    def integral_curves(
        self, starts: np.ndarray, *, step: float, max_steps: int
    ) -> tuple[np.ndarray, np.ndarray]: ...


class FieldLike(Protocol):
    """A triangulation vector field, e.g. :class:`wf_mujoco.feedback.TriangulationField`:
    ``vertices`` ``(V, 2)``, ``triangles`` ``(K, 3)``, per triangle ``directions`` ``(K, 2)``,
    ``centroids`` ``(K, 2)`` and ``inradii`` ``(K,)``, and ``integral_curves(starts (N, 2),
    smooth=) → ((S + 1, N, 2) paths, (N,) status)``."""

    workspace: Workspace
    goal: np.ndarray
    vertices: np.ndarray
    triangles: np.ndarray
    directions: np.ndarray
    centroids: np.ndarray
    inradii: np.ndarray

    def integral_curves(
        self, starts: np.ndarray, *, smooth: bool
    ) -> tuple[np.ndarray, np.ndarray]: ...


def _draw_grid(ax: Axes, problem: GridLike) -> None:
    """Obstacle cells in grey, goal cells and the start as markers, no ticks."""
    h, w = problem.shape
    ax.imshow(~problem.free, cmap="Greys", vmin=0, vmax=1.4, extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    gr, gc = np.nonzero(problem.goal_mask)
    ax.scatter(gc, gr, marker="s", s=60, color=GOAL_COLOR, zorder=3, label="goal")
    if problem.start is not None:
        ax.scatter(*problem.start[::-1], marker="o", s=60, color=START_COLOR, zorder=3)
    ax.set_xticks([])
    ax.set_yticks([])


def fig_grid_plan(problem: GridLike, actions: np.ndarray, *, title: str = "") -> Figure:
    """Fig. 9: the plan's action ``actions`` ``(H, W)`` in every cell as an arrow.

    Cells whose action is not a motion (terminate, or negative for none) get no arrow.
    """
    h, w = problem.shape
    fig = Figure(figsize=(0.35 * w + 1, 0.35 * h + 0.6), layout="constrained")
    ax = fig.add_subplot()
    _draw_grid(ax, problem)
    rows, cols = np.nonzero((actions >= 0) & (actions < problem.terminate))
    mv = np.asarray(problem.moves)[actions[rows, cols]]
    ax.quiver(cols, rows, mv[:, 1], mv[:, 0], angles="xy", scale_units="xy", scale=1.6, pivot="mid")
    ax.set_title(title or "feedback plan (Fig. 9)")
    return fig


def fig_navigation_function(problem: GridLike, phi: np.ndarray, *, title: str = "") -> Figure:
    """Fig. 10: φ ``(H, W)`` as a colour map, with its value written in each cell of small
    grids (at most 1600 cells)."""
    h, w = problem.shape
    fig = Figure(figsize=(0.35 * w + 1.8, 0.35 * h + 0.6), layout="constrained")
    ax = fig.add_subplot()
    _draw_grid(ax, problem)
    shown = np.ma.masked_invalid(np.where(problem.free, phi, np.nan))
    im = ax.imshow(
        np.ma.masked_where(~np.isfinite(shown), shown),
        cmap="viridis_r",
        extent=(-0.5, w - 0.5, h - 0.5, -0.5),
        alpha=0.8,
    )
    fig.colorbar(im, ax=ax, label="φ")
    if h * w <= 1600:
        for r, c in np.argwhere(problem.free & np.isfinite(phi)):
            ax.text(c, r, f"{phi[r, c]:.0f}", ha="center", va="center", fontsize=6)
    ax.set_title(title or "navigation function (Fig. 10)")
    return fig


def fig_level_sets(
    cost_to_go: CostToGoLike,
    workspace: Workspace | None = None,
    *,
    starts: np.ndarray | None = None,
    samples: int = 80,
    levels: int = 20,
    rng: np.random.Generator | None = None,
    title: str = "",
) -> Figure:
    """Fig. 12(b): level sets of G [m], the goal, and integral curves from ``starts``.

    ``workspace`` defaults to the cost-to-go's; G is sampled on ``samples`` × ``samples``
    points. ``starts`` ``(K, 2)`` default to 8 random free points (``rng``, seed 0).
    """
    ws = workspace if workspace is not None else cost_to_go.workspace
    xmin, ymin, xmax, ymax = ws.bounds
    xs, ys = np.linspace(xmin, xmax, samples), np.linspace(ymin, ymax, samples)
    gx, gy = np.meshgrid(xs, ys)
    g = cost_to_go(np.stack([gx.ravel(), gy.ravel()], -1)).reshape(gx.shape)
    fig = Figure(figsize=(6, 6 * (ymax - ymin) / (xmax - xmin) + 0.4), layout="constrained")
    ax = fig.add_subplot()
    draw_workspace(ax, ws)
    finite = np.isfinite(g)
    if finite.any():
        cs = ax.contour(
            gx, gy, np.ma.masked_invalid(g), levels=levels, cmap="viridis", linewidths=0.8
        )
        fig.colorbar(cs, ax=ax, label="cost-to-go G [m]")
    if starts is None:
        rng = rng if rng is not None else np.random.default_rng(0)
        pts = ws.sample_free_points(64, rng)
        starts = pts[np.isfinite(cost_to_go(pts))][:8]
    if len(starts):
        step = 0.005 * max(xmax - xmin, ymax - ymin)
        curves, _ = cost_to_go.integral_curves(starts, step=step, max_steps=4000)
        for k in range(curves.shape[1]):
            ax.plot(curves[:, k, 0], curves[:, k, 1], color="tab:red", lw=1.2)
        ax.plot(*np.asarray(starts).T, "o", color="tab:red", ms=3)
    ax.plot(*cost_to_go.goal, "*", color=GOAL_COLOR, ms=14, label="goal")
    ax.set_title(title or "navigation function: level sets of G (Fig. 12)")
    return fig


def fig_triangulation_field(
    field: FieldLike,
    *,
    curves: int = 12,
    smooth: bool = False,
    seed: int = 0,
    size: tuple[float, float] = (6.0, 6.0),
) -> Figure:
    """Fig. 11: the triangles, one arrow per triangle, and ``curves`` integral curves.

    The curves start at the centroids of random triangles (``seed``); ``smooth`` follows
    the blended field instead of the piecewise-constant one; ``size`` in inches.
    """
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.add_subplot()
    draw_workspace(ax, field.workspace)
    ax.triplot(field.vertices[:, 0], field.vertices[:, 1], field.triangles, color="0.6", lw=0.4)
    d = field.directions
    c = field.centroids
    scale = 0.8 * field.inradii
    ax.quiver(
        c[:, 0], c[:, 1], scale * d[:, 0], scale * d[:, 1],
        angles="xy", scale_units="xy", scale=1.0, color="tab:blue", width=0.003,
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    starts = c[rng.choice(len(c), size=min(curves, len(c)), replace=False)]
    paths, _ = field.integral_curves(starts, smooth=smooth)
    for k in range(paths.shape[1]):
        ax.plot(paths[:, k, 0], paths[:, k, 1], color="tab:orange", lw=1.2)
        ax.plot(*starts[k], "o", color="tab:orange", ms=3)
    ax.plot(*field.goal, "*", color=GOAL_COLOR, ms=14, label="goal")
    kind = "smooth" if smooth else "piecewise-constant"
    ax.set_title(f"Triangulation feedback ({len(field.triangles)} triangles, {kind})", fontsize=10)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return fig
