"""Discrete feedback plans on a grid: navigation functions and their plans (Figs. 9–10).

The state space X is the set of free cells of an occupancy grid, the actions are up,
down, left, right (move one cell if the cell entered is free) and terminate. A potential
φ : X → [0, ∞] defines the plan u* = argmin_u φ(f(x, u)) (eq. (5)); φ is a *navigation
function* when (Section III-A) 1) φ = 0 exactly on X_G, 2) φ = ∞ exactly where X_G is
unreachable, 3) from every other reachable cell u* strictly decreases φ. Wavefront
propagation (breadth-first, Fig. 10) and Dijkstra's algorithm with a cost of entering each
cell (the optimal cost-to-go G* of eq. (8)) both produce one.

Cells are ``(row, col)``; row 0 is the top of the map (largest y for a rasterised
scenario), so "up" decreases the row.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import CollisionChecker, DiscFootprint

__all__ = [
    "ACTION_NAMES",
    "DOWN",
    "LEFT",
    "MOVES",
    "NO_ACTION",
    "RIGHT",
    "TERMINATE",
    "UP",
    "GridProblem",
    "check_navigation_function",
    "dijkstra_navigation",
    "execute",
    "policy",
    "progress_actions",
    "successor_values",
    "wavefront",
]

UP, DOWN, LEFT, RIGHT, TERMINATE = 0, 1, 2, 3, 4
NO_ACTION = -1  # obstacle cells and cells from which the goal is unreachable
ACTION_NAMES = ("up", "down", "left", "right", "terminate")
# (d_row, d_col) of the four motions, indexed by action.
MOVES = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)])


@dataclass(frozen=True, eq=False)
class GridProblem:
    """A discrete planning problem on a 4-connected grid (Fig. 9).

    Args:
        free: ``(H, W)`` bool, True for free cells.
        goal: goal cells ``(row, col)`` (a set, or a ``(K, 2)`` array); all free.
        start: an optional start cell ``(row, col)``.
        bounds: ``(xmin, ymin, xmax, ymax)`` [m] the grid covers, when rasterised from a
            workspace (for drawing and for mapping cells to points); None for text maps.
    """

    free: np.ndarray
    goal: frozenset[tuple[int, int]]
    start: tuple[int, int] | None = None
    bounds: tuple[float, float, float, float] | None = field(default=None)

    def __post_init__(self) -> None:
        free = np.asarray(self.free)
        if free.ndim != 2 or free.dtype != bool or 0 in free.shape:
            raise ConfigError(
                f"GridProblem.free must be a non-empty (H, W) bool array; got dtype "
                f"{free.dtype} shape {free.shape}"
            )
        free = free.copy()
        free.flags.writeable = False
        object.__setattr__(self, "free", free)
        cells = np.asarray(list(self.goal) if isinstance(self.goal, Iterable) else self.goal)
        cells = cells.reshape(-1, 2).astype(int) if cells.size else np.empty((0, 2), int)
        goal = frozenset((int(r), int(c)) for r, c in cells)
        if not goal:
            raise ConfigError("GridProblem.goal is empty; mark at least one goal cell ('G')")
        for cell in sorted(goal) + ([self.start] if self.start is not None else []):
            r, c = cell
            if not (0 <= r < free.shape[0] and 0 <= c < free.shape[1]) or not free[r, c]:
                raise ConfigError(
                    f"cell {cell} is outside the {free.shape} grid or an obstacle; goal and "
                    "start cells must be free"
                )
        object.__setattr__(self, "goal", goal)
        if self.start is not None:
            object.__setattr__(self, "start", (int(self.start[0]), int(self.start[1])))

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return self.free.shape  # type: ignore[return-value]

    @property
    def moves(self) -> np.ndarray:
        """``(4, 2)`` (d_row, d_col) of the four motions, indexed by action (:data:`MOVES`)."""
        return MOVES

    @property
    def terminate(self) -> int:
        """The terminate action (:data:`TERMINATE`); the motions are the actions below it."""
        return TERMINATE

    @property
    def goal_mask(self) -> np.ndarray:
        """``(H, W)`` bool, True on the goal cells X_G."""
        mask = np.zeros(self.shape, dtype=bool)
        rows, cols = zip(*self.goal, strict=True)
        mask[list(rows), list(cols)] = True
        return mask

    def cell_centres(self) -> np.ndarray:
        """Centres ``(H, W, 2)`` [m] of the cells in the workspace (needs ``bounds``)."""
        if self.bounds is None:
            raise ConfigError("this GridProblem has no bounds; build it with from_scenario")
        xmin, ymin, xmax, ymax = self.bounds
        h, w = self.shape
        xs = xmin + (np.arange(w) + 0.5) * (xmax - xmin) / w
        ys = ymax - (np.arange(h) + 0.5) * (ymax - ymin) / h
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], -1)

    @classmethod
    def from_text(cls, text: str) -> GridProblem:
        """A problem from a map: ``#`` obstacle, ``.`` free, ``G`` goal, ``S`` start.

        Leading/trailing blank lines and indentation common to all lines are ignored;
        every row must have the same width.
        """
        lines = [ln.strip() for ln in text.strip("\n").splitlines() if ln.strip()]
        if not lines or len({len(ln) for ln in lines}) != 1:
            raise ConfigError("the map must be non-empty rows of equal width ('#', '.', 'G', 'S')")
        grid = np.array([list(ln) for ln in lines])
        bad = set(np.unique(grid)) - set("#.GS")
        if bad:
            raise ConfigError(f"unknown map characters {sorted(bad)}; use '#', '.', 'G', 'S'")
        starts = np.argwhere(grid == "S")
        if len(starts) > 1:
            raise ConfigError(f"the map has {len(starts)} start cells 'S'; mark at most one")
        start = tuple(int(v) for v in starts[0]) if len(starts) else None
        return cls(grid != "#", frozenset(map(tuple, np.argwhere(grid == "G"))), start)

    @classmethod
    def from_scenario(
        cls, scenario, resolution: float, *, radius: float | None = None
    ) -> GridProblem:
        """Rasterise a scenario's workspace into cells of side ``resolution`` [m].

        A cell is free iff its centre is free for a point robot (``radius`` None) or for a
        disc of ``radius`` [m]. Goal cells: free cells whose centres lie in the goal
        region's position tolerance box, else the free cell nearest its centre. The start
        is the free cell nearest the start position.
        """
        if not resolution > 0:
            raise ConfigError(f"resolution must be > 0 metres; got {resolution}")
        ws = scenario.workspace
        xmin, ymin, xmax, ymax = ws.bounds
        w = max(1, round((xmax - xmin) / resolution))
        h = max(1, round((ymax - ymin) / resolution))
        probe = cls(np.ones((h, w), bool), frozenset({(0, 0)}), None, ws.bounds)
        centres = probe.cell_centres()
        if radius is None:
            free = ws.point_is_free(centres)
        else:
            checker = CollisionChecker(ws, DiscFootprint(radius), (0, 1))
            free = np.asarray(checker.is_free(centres.reshape(-1, 2))).reshape(h, w)
        if not free.any():
            raise ConfigError("no free cell at this resolution; refine it or lower radius")
        ix, iy = scenario.system.config_indices[:2]
        g = np.array([scenario.goal.center[ix], scenario.goal.center[iy]])
        tol = np.array([scenario.goal.tolerance[ix], scenario.goal.tolerance[iy]])
        inside = free & (np.abs(centres - g) <= tol).all(-1)
        goal = np.argwhere(inside) if inside.any() else [_nearest(free, centres, g)]
        s = np.array([scenario.start[ix], scenario.start[iy]])
        return cls(free, frozenset(map(tuple, goal)), _nearest(free, centres, s), ws.bounds)


def _nearest(free: np.ndarray, centres: np.ndarray, p: np.ndarray) -> tuple[int, int]:
    d2 = np.where(free, ((centres - p) ** 2).sum(-1), np.inf)
    r, c = np.unravel_index(np.argmin(d2), d2.shape)
    return int(r), int(c)


def _shift(a: np.ndarray, move: np.ndarray, fill) -> np.ndarray:
    """``out[x] = a[x + move]`` (the value at the cell reached by ``move``), ``fill`` off-grid."""
    dr, dc = int(move[0]), int(move[1])
    out = np.full_like(a, fill)
    h, w = a.shape
    out[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)] = a[
        max(0, dr) : h - max(0, -dr), max(0, dc) : w - max(0, -dc)
    ]
    return out


def successor_values(problem: GridProblem, phi: np.ndarray) -> np.ndarray:
    """``φ(f(x, u))`` ``(4, H, W)`` for the four motions; ∞ where the cell entered is blocked."""
    phi_free = np.where(problem.free, phi, np.inf)
    return np.stack([_shift(phi_free, m, np.inf) for m in MOVES])


def wavefront(problem: GridProblem) -> np.ndarray:
    """Wavefront propagation (Fig. 10): φ ``(H, W)`` = fewest steps to X_G, ∞ if unreachable.

    Breadth-first from the goal, one wave (all cells at the same distance) per iteration.
    Motions are reversible (free to free), so steps *from* x equal steps *to* x.
    """
    phi = np.full(problem.shape, np.inf)
    wave = problem.goal_mask
    k = 0
    while wave.any():
        phi[wave] = k
        grown = wave.copy()
        for m in MOVES:
            grown |= _shift(wave, m, False)
        wave = grown & problem.free & np.isinf(phi)
        k += 1
    return phi


def dijkstra_navigation(problem: GridProblem, weights: np.ndarray | None = None) -> np.ndarray:
    """Optimal cost-to-go G* ``(H, W)`` (eq. (8)) by Dijkstra's algorithm from X_G.

    Args:
        weights: ``(H, W)`` cost l(x, u) of entering each cell, > 0 and finite on free
            cells; None for unit costs (then G* equals :func:`wavefront`).
    """
    h, w = problem.shape
    wts = np.ones((h, w)) if weights is None else np.asarray(weights, dtype=float)
    if wts.shape != (h, w):
        raise ConfigError(f"weights must have the grid's shape {(h, w)}; got {wts.shape}")
    if not (np.isfinite(wts[problem.free]).all() and (wts[problem.free] > 0).all()):
        raise ConfigError("weights must be finite and > 0 on every free cell")
    phi = np.full((h, w), np.inf)
    heap = [(0.0, r, c) for r, c in problem.goal]
    for _, r, c in heap:
        phi[r, c] = 0.0
    free = problem.free
    while heap:
        cost, r, c = heapq.heappop(heap)
        if cost > phi[r, c]:
            continue
        # A predecessor x of (r, c) pays the cost of entering (r, c).
        step = cost + wts[r, c]
        for dr, dc in MOVES:
            r2, c2 = r + dr, c + dc
            if 0 <= r2 < h and 0 <= c2 < w and free[r2, c2] and step < phi[r2, c2]:
                phi[r2, c2] = step
                heapq.heappush(heap, (step, r2, c2))
    return phi


def policy(problem: GridProblem, phi: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The plan u*(x) ``(H, W)`` int of a potential φ: actions UP..TERMINATE or NO_ACTION.

    u* = argmin_u φ(f(x, u)) (eq. (5)), or argmin_u l(x, u) + φ(f(x, u)) (eq. (8)) with
    ``weights`` the cost of entering each cell; ties go to the first of up, down, left,
    right. TERMINATE on X_G; NO_ACTION on obstacles and where every successor is ∞.
    """
    phi = np.asarray(phi, dtype=float)
    nxt = successor_values(problem, phi)
    if weights is not None:
        wfree = np.where(problem.free, np.asarray(weights, dtype=float), np.inf)
        nxt = nxt + np.stack([_shift(wfree, m, np.inf) for m in MOVES])
    u = np.argmin(nxt, axis=0)
    u = np.where(np.isfinite(nxt.min(axis=0)) & np.isfinite(phi) & problem.free, u, NO_ACTION)
    return np.where(problem.goal_mask, TERMINATE, u)


def progress_actions(problem: GridProblem, phi: np.ndarray) -> np.ndarray:
    """The motions that make progress (Section III-C): ``(4, H, W)`` bool.

    ``mask[u, x]`` holds when motion u from free cell x enters a free cell of smaller φ.
    For a navigation function every reachable cell off X_G has at least one, and any
    choice among them reaches X_G: φ falls at each step, and it takes finitely many values.
    """
    phi = np.asarray(phi, dtype=float)
    nxt = successor_values(problem, phi)
    live = problem.free & np.isfinite(phi) & ~problem.goal_mask
    return (nxt < phi[None]) & live[None]


def check_navigation_function(problem: GridProblem, phi: np.ndarray) -> list[str]:
    """The navigation-function properties (Section III-A) that φ ``(H, W)`` violates.

    Checked on free cells (obstacle cells are not states): 1) φ = 0 exactly on X_G;
    2) φ = ∞ exactly where X_G is unreachable; 3) from every other reachable cell,
    u* = argmin φ(f(x, u)) reaches a cell of smaller φ. An empty list means valid.
    """
    phi = np.asarray(phi, dtype=float)
    if phi.shape != problem.shape:
        return [f"phi has shape {phi.shape}, the grid {problem.shape}"]
    free, goal = problem.free, problem.goal_mask
    reachable = np.isfinite(wavefront(problem))
    out = []

    def report(mask: np.ndarray, what: str) -> None:
        if mask.any():
            cells = [tuple(int(v) for v in c) for c in np.argwhere(mask)[:5]]
            out.append(f"{what}: {int(mask.sum())} cell(s), e.g. {cells}")

    report(free & (np.isnan(phi) | (phi < 0)), "phi is negative or NaN")
    report(goal & (phi != 0), "property 1: phi != 0 on the goal")
    report(free & ~goal & (phi == 0), "property 1: phi == 0 off the goal")
    report(
        free & reachable & ~np.isfinite(phi), "property 2: phi = inf where the goal is reachable"
    )
    report(free & ~reachable & np.isfinite(phi), "property 2: phi finite where it is unreachable")
    best = successor_values(problem, phi).min(axis=0)
    report(
        free & reachable & ~goal & np.isfinite(phi) & ~(best < phi),
        "property 3: no action decreases phi (a local minimum or plateau)",
    )
    return out


def execute(
    problem: GridProblem, actions: np.ndarray, start: tuple[int, int], max_steps: int = 100_000
) -> list[tuple[int, int]]:
    """Cells visited by following ``actions`` ``(H, W)`` from ``start`` until TERMINATE.

    Stops early (the last cell not on X_G) at NO_ACTION, a blocked move or ``max_steps``.
    """
    r, c = int(start[0]), int(start[1])
    path = [(r, c)]
    h, w = problem.shape
    for _ in range(max_steps):
        u = int(actions[r, c])
        if u in (TERMINATE, NO_ACTION):
            break
        r2, c2 = r + int(MOVES[u, 0]), c + int(MOVES[u, 1])
        if not (0 <= r2 < h and 0 <= c2 < w and problem.free[r2, c2]):
            break
        r, c = r2, c2
        path.append((r, c))
    return path
