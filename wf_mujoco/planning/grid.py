"""A geometric path in the plane: Dijkstra over an occupancy grid of positions.

This is the reference path the baseline trackers follow (Fig. 1, Step 1, in its
simplest form): it ignores the heading and the differential constraints, keeping a disc
of ``clearance_radius`` around the path free, and is shortened by greedy shortcuts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from wf_mujoco.errors import InfeasibleProblemError
from wf_mujoco.geometry import CollisionChecker, DiscFootprint
from wf_mujoco.geometry.base import grid_axis_cells


@dataclass(frozen=True)
class GridPath:
    """A path through free space and how it was found.

    Attributes:
        points: ``(K, 2)`` waypoints [m], from the start position to the goal position.
        length: path length [m].
        resolution: grid cell size [m].
        cells_free: free cells of the grid.
        cells_total: cells of the grid.
    """

    points: np.ndarray
    length: float
    resolution: float
    cells_free: int
    cells_total: int


def grid_path(
    scenario,
    *,
    resolution: float | None = None,
    clearance_radius: float | None = None,
    goal: np.ndarray | None = None,
    start: np.ndarray | None = None,
) -> GridPath:
    """Shortest 8-connected grid path from the start's position to the goal's, shortcut.

    The start and the goal are joined to their nearest free cells by straight segments,
    which may come closer to obstacles than ``clearance_radius`` (the scenario already
    guarantees that the robot itself fits at both).

    Args:
        scenario: a Scenario; its workspace, start and goal are used.
        resolution: cell size [m]; default 1/120 of the workspace's larger side.
        clearance_radius: radius [m] of the disc kept free around the path; default a
            little over half the robot's width (its inscribed radius for a disc).
        goal: ``(2,)`` position to reach instead of the goal region's centre.
        start: ``(2,)`` position to start from instead of the scenario's start.

    Raises:
        InfeasibleProblemError: when no free path joins the start and the goal.
    """
    ws = scenario.workspace
    xmin, ymin, xmax, ymax = ws.bounds
    res = resolution or max(xmax - xmin, ymax - ymin) / 120.0
    radius = clearance_radius if clearance_radius is not None else half_width(scenario) * 1.05
    grid_axis_cells(ws.bounds, res)
    checker = CollisionChecker(ws, DiscFootprint(radius), (0, 1))
    xs = np.arange(xmin + res / 2, xmax, res)
    ys = np.arange(ymin + res / 2, ymax, res)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    centres = np.stack([gx.ravel(), gy.ravel()], -1)
    free = checker.is_free(centres).reshape(gx.shape)

    ix, iy = scenario.system.config_indices[:2]
    if start is None:
        start = np.array([scenario.start[ix], scenario.start[iy]])
    start = np.asarray(start, dtype=float)
    if goal is None:
        goal = np.array([scenario.goal.center[ix], scenario.goal.center[iy]])
    goal = np.asarray(goal, dtype=float)
    s_cell, g_cell = (_nearest_free(free, xs, ys, p) for p in (start, goal))
    graph = grid_graph(free, res)
    ny_ = free.shape[1]
    s_idx, g_idx = s_cell[0] * ny_ + s_cell[1], g_cell[0] * ny_ + g_cell[1]
    dist, pred = dijkstra(graph, indices=s_idx, return_predecessors=True)
    if not np.isfinite(dist[g_idx]):
        raise InfeasibleProblemError(
            f"{scenario.name}: no grid path from the start to the goal keeps "
            f"{radius:.3g} m of clearance at {res:.3g} m resolution; lower clearance_radius"
        )
    chain = [g_idx]
    while chain[-1] != s_idx:
        chain.append(pred[chain[-1]])
    cells = centres[np.array(chain[::-1])]
    points = np.vstack([start, cells, goal])
    points = _shortcut(points, checker, res / 2)
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    return GridPath(points, length, res, int(free.sum()), free.size)


def half_width(scenario) -> float:
    """Half the robot's width [m] (its radius for a disc): the least clearance it needs."""
    fp = scenario.footprint
    if isinstance(fp, DiscFootprint):
        return fp.radius
    widths = getattr(fp, "widths", None)
    if widths is not None:
        return 0.5 * float(np.max(widths))
    if scenario.system.heading_index is None:  # a body that never turns: its larger side
        return 0.5 * float(max(fp.length, fp.width))
    return 0.5 * float(fp.width)


def _nearest_free(free: np.ndarray, xs: np.ndarray, ys: np.ndarray, p: np.ndarray):
    i, j = np.nonzero(free)
    if len(i) == 0:
        raise InfeasibleProblemError("the occupancy grid has no free cell; lower clearance")
    k = np.argmin((xs[i] - p[0]) ** 2 + (ys[j] - p[1]) ** 2)
    return int(i[k]), int(j[k])


def grid_graph(free: np.ndarray, res: float) -> csr_array:
    """Sparse graph of 8-connected free cells; diagonals only where both sides are free."""
    nx_, ny_ = free.shape
    ci, cj = np.nonzero(free)
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        i2, j2 = ci + di, cj + dj
        inside = (i2 < nx_) & (j2 >= 0) & (j2 < ny_)
        i, j, i2, j2 = ci[inside], cj[inside], i2[inside], j2[inside]
        ok = free[i2, j2]
        if di and dj:  # no cutting a blocked corner
            ok &= free[i2, j] & free[i, j2]
        src, dst = i[ok] * ny_ + j[ok], i2[ok] * ny_ + j2[ok]
        rows += [src, dst]
        cols += [dst, src]
        weights.append(np.full(2 * len(src), res * np.hypot(di, dj)))
    return csr_array(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(nx_ * ny_, nx_ * ny_),
    )


def _shortcut(points: np.ndarray, checker: CollisionChecker, resolution: float) -> np.ndarray:
    """Greedy shortcutting: from each kept point, jump to the farthest visible one."""
    keep = [0]
    i = 0
    while i < len(points) - 1:
        j = len(points) - 1
        while j > i + 1 and not checker.check_trajectory(points[[i, j]], resolution).free:
            j -= 1
        keep.append(j)
        i = j
    return points[keep]
