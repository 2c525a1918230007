"""A regular grid over X and its multilinear interpolation (eq. (10) in n dimensions).

The cost-to-go of value iteration is stored at the grid points only; its value at any
other state is the multilinear blend of the 2^n corners of the cell holding it, the
n-dimensional form of eq. (10) ``G(x) = α G(s_i) + (1 − α) G(s_{i+1})``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError

# Cell fractions this close to 0 or 1 are snapped, so that a successor landing on a grid
# point up to rounding (a straight Dubins step, θ unchanged) has one corner, not two.
SNAP = 1e-9


MAX_GRID_POINTS = 10_000_000
"""The most points of a value-iteration grid: its matrices take about 2 GB per million."""


@dataclass(frozen=True)
class Grid:
    """A regular grid over the box [lower, upper] of X, periodic along flagged axes.

    Along a non-periodic axis the ``shape[d]`` points run from ``lower[d]`` to
    ``upper[d]`` inclusive; along a periodic axis (θ) they are
    ``lower[d] + i (upper[d] − lower[d]) / shape[d]`` and ``upper[d]`` is ``lower[d]``
    again. Points are stored in C order (last axis fastest).

    Args:
        lower, upper: ``(n,)`` box corners (state units), finite, lower < upper.
        shape: ``(n,)`` number of points per axis, each ≥ 2.
        periodic: ``(n,)`` bool, True for an angle axis of period upper − lower.
    """

    lower: np.ndarray
    upper: np.ndarray
    shape: tuple[int, ...]
    periodic: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float).reshape(-1)
        upper = np.array(self.upper, dtype=float).reshape(-1)
        n = lower.size
        shape = tuple(int(s) for s in np.broadcast_to(np.asarray(self.shape), (n,)))
        periodic = (
            np.zeros(n, dtype=bool)
            if self.periodic is None
            else np.array(np.broadcast_to(np.asarray(self.periodic, dtype=bool), (n,)))
        )
        if upper.shape != (n,) or not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ConfigError(
                f"Grid: lower {lower} and upper {upper} must be finite arrays of one length n; "
                "pass finite bounds (e.g. workspace bounds for x, y and (-pi, pi) for theta)"
            )
        if not np.all(lower < upper) or min(shape) < 2:
            raise ConfigError(
                f"Grid: need lower < upper and shape >= 2 on every axis, got lower={lower}, "
                f"upper={upper}, shape={shape}; widen the box or add points"
            )
        if math.prod(shape) > MAX_GRID_POINTS:
            raise ConfigError(
                f"Grid: shape {shape} has {math.prod(shape):,} points, more than "
                f"{MAX_GRID_POINTS:,} (value iteration keeps a sparse row per point and "
                "action, about 2 GB per million points); use fewer points per axis"
            )
        for name, arr in (("lower", lower), ("upper", upper), ("periodic", periodic)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "shape", shape)

    # ------------------------------------------------------------------ geometry

    @classmethod
    def for_system(
        cls,
        system,
        shape: ArrayLike,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> Grid:
        """A grid over ``system``'s state bounds, or ``lower``/``upper``; angle axes periodic.

        ``None`` entries of ``lower``/``upper`` on an angle axis mean (−π, π].
        """
        lo = np.array(system.state_lower if lower is None else lower, dtype=float)
        hi = np.array(system.state_upper if upper is None else upper, dtype=float)
        periodic = np.zeros(system.state_dim, dtype=bool)
        periodic[list(system.angle_indices)] = True
        for i in system.angle_indices:
            if not np.isfinite(lo[i]):
                lo[i], hi[i] = -np.pi, np.pi
        return cls(lo, hi, tuple(np.broadcast_to(np.asarray(shape), (system.state_dim,))), periodic)

    @property
    def ndim(self) -> int:
        """n, the dimension of X."""
        return len(self.shape)

    @property
    def size(self) -> int:
        """Number of grid points, ∏ shape."""
        return int(np.prod(self.shape))

    @property
    def spacing(self) -> np.ndarray:
        """``(n,)`` distance between neighbouring points along each axis (state units)."""
        cells = np.where(self.periodic, self.shape, np.array(self.shape) - 1)
        return (self.upper - self.lower) / cells

    def axes(self) -> list[np.ndarray]:
        """The 1-D point coordinates of every axis, ``[(shape[0],), ...]``."""
        return [
            self.lower[d] + self.spacing[d] * np.arange(self.shape[d]) for d in range(self.ndim)
        ]

    def points(self) -> np.ndarray:
        """All grid points ``(size, n)`` in C order."""
        mesh = np.meshgrid(*self.axes(), indexing="ij")
        return np.stack([m.reshape(-1) for m in mesh], axis=-1)

    # ------------------------------------------------------------- interpolation

    def locate(self, states: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell of each state: lower corner index ``(N, n)``, fraction ``(N, n)``, inside ``(N,)``.

        Periodic axes are wrapped; states outside the box on another axis are clamped to
        it and flagged ``inside = False``.
        """
        cells, fracs, inside = self._locate_axes(states)
        return np.stack(cells, axis=-1), np.stack(fracs, axis=-1), inside

    def _locate_axes(self, states: ArrayLike) -> tuple[list, list, np.ndarray]:
        """:meth:`locate` axis by axis: lists of ``(N,)`` int64 cells and fractions."""
        x = np.asarray(states, dtype=float).reshape(-1, self.ndim)
        s = (x - self.lower) / self.spacing
        inside = np.ones(x.shape[0], dtype=bool)
        cells, fracs = [], []
        tol = 1e-9
        for d in range(self.ndim):
            count = self.shape[d]
            if self.periodic[d]:
                sd = np.mod(s[:, d], count)
            else:
                sd = s[:, d]
                inside &= (sd >= -tol) & (sd <= count - 1 + tol)
                sd = np.clip(sd, 0.0, count - 1)
            low = np.floor(sd)
            f = sd - low
            i = low.astype(np.int64)
            if self.periodic[d]:
                np.mod(i, count, out=i)
            else:
                # The top face of a non-periodic axis belongs to the last cell (fraction 1).
                top = i >= count - 1
                i[top] = count - 2
                f[top] = 1.0
            f[f < SNAP] = 0.0
            f[f > 1.0 - SNAP] = 1.0
            cells.append(i)
            fracs.append(f)
        return cells, fracs, inside

    @property
    def strides(self) -> np.ndarray:
        """``(n,)`` flat-index step of each axis (C order, last axis fastest)."""
        return np.array([int(np.prod(self.shape[d + 1 :])) for d in range(self.ndim)], np.int64)

    @property
    def index_dtype(self) -> type:
        """int32 while the flat indices fit in it, else int64."""
        return np.int32 if self.size < 2**31 - 1 else np.int64

    def corners(self, states: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell corners of ``states`` ``(N, n)``: flat index ``(N, C)``, weight ``(N, C)``, inside.

        ``C = 2^a`` where ``a`` counts the axes on which some state lies off the grid
        planes (an axis where every state sits on a plane, fraction 0 or 1, e.g. θ after
        a turn of a whole number of cells, contributes one corner, not two). Corners
        come upper first on every axis (axis 0 slowest), so along non-periodic axes the
        indices of a row decrease: the order scipy's sparse products left rows in
        before, kept so that sums over a row round as they did. Weights are the
        products of eq. (10)'s α and 1 − α, multiplied axis by axis in order; they may
        be 0.
        """
        cells, fracs, inside = self._locate_axes(states)
        n_states = inside.shape[0]
        itype = self.index_dtype
        index = np.zeros((n_states, 1), dtype=itype)
        weight = np.ones((n_states, 1))
        for d, (i, f) in enumerate(zip(cells, fracs, strict=True)):
            stride, count = int(self.strides[d]), self.shape[d]
            lo = i.astype(itype)
            lo *= stride
            hi = lo + stride
            if self.periodic[d]:
                hi[i == count - 1] = 0  # the cell that wraps to the first point
            upper = f == 1.0
            if np.all(upper | (f == 0.0)):
                np.copyto(lo, hi, where=upper)
                index += lo[:, None]
                continue
            grown = np.empty((n_states, index.shape[1], 2), dtype=itype)
            np.add(index, hi[:, None], out=grown[:, :, 0])
            np.add(index, lo[:, None], out=grown[:, :, 1])
            index = grown.reshape(n_states, -1)
            scaled = np.empty((n_states, weight.shape[1], 2))
            np.multiply(weight, f[:, None], out=scaled[:, :, 0])
            np.multiply(weight, (1.0 - f)[:, None], out=scaled[:, :, 1])
            weight = scaled.reshape(n_states, -1)
        return index, weight, inside

    def interpolation_matrix(self, states: ArrayLike) -> tuple[sp.csr_matrix, np.ndarray]:
        """Multilinear weights of ``states`` ``(N, n)``: csr ``(N, size)`` and inside ``(N,)``.

        Row i holds the (at most 2^n) positive weights of the cell corners of state i,
        summing to 1, so ``W @ G`` is the interpolated G (eq. (10)); zero weights are
        dropped, so an infinite G at a corner matters only where it has weight.
        """
        index, weight, inside = self.corners(states)
        keep = weight > 0.0
        itype = self.index_dtype if index.size < 2**31 - 1 else np.int64
        indptr = np.zeros(index.shape[0] + 1, dtype=itype)
        np.cumsum(np.count_nonzero(keep, axis=1), out=indptr[1:])
        matrix = sp.csr_matrix(
            (weight[keep], index[keep], indptr), shape=(index.shape[0], self.size)
        )
        return matrix, inside

    def interpolate(self, values: np.ndarray, states: ArrayLike) -> np.ndarray:
        """G at ``states`` ``(N, n)`` from grid ``values`` ``(size,)``: ``(N,)``, ∞ outside."""
        matrix, inside = self.interpolation_matrix(states)
        out = matrix @ np.asarray(values, dtype=float)
        out[~inside] = np.inf
        return out


def _aligned_axis(lo: float, hi: float, centre: float, step: float) -> tuple[float, float, int]:
    """An axis of spacing ``step`` through ``centre`` covering [lo, hi]: (lower, upper, points)."""
    below = max(0, math.ceil((centre - lo) / step - 1e-9))
    above = max(0, math.ceil((hi - centre) / step - 1e-9))
    return centre - below * step, centre + above * step, below + above + 1


def scenario_grid(
    scenario,
    *,
    spacing: Sequence[float],
    cells: Sequence[int | None] | None = None,
    speed_bound: float = 2.0,
) -> Grid:
    """A grid over a scenario's X with a point at the goal centre.

    Positions span the workspace, angles the circle (periodic), other components
    (velocities) ±``speed_bound``, capped by the system's bounds. Each axis has the
    given ``spacing`` (state units), or ``cells[d]`` points over its span when set; a
    bounded axis may gain a point so that the goal centre lies on the grid, a periodic
    axis through a goal heading gets an even number of points.

    Raises ConfigError (naming ``cells[d]`` and the value to raise it to) when the goal
    region is less than one cell across along an axis with a finite tolerance: it then
    holds a single layer of grid points there, too thin for steps to land in.
    """
    system = scenario.system
    n = system.state_dim
    xmin, ymin, xmax, ymax = scenario.workspace.bounds
    centre = np.asarray(scenario.goal.center, dtype=float)
    tol = np.asarray(scenario.goal.tolerance, dtype=float)
    ix, iy = system.config_indices[:2]
    angles = set(system.angle_indices)
    user = [None] * n if cells is None else list(cells)
    if len(user) != n or len(spacing) != n:
        raise ConfigError(
            f"cells must list {n} numbers of grid points, one per component of "
            f"{system.state_names}; got {cells!r}"
        )
    lower, upper, shape = np.zeros(n), np.zeros(n), [0] * n
    for d in range(n):
        if d in angles:
            lo, hi = centre[d] - math.pi, centre[d] + math.pi
            count = user[d] or math.ceil(2 * math.pi / float(spacing[d]) - 1e-9)
            count = int(count) + (int(count) % 2 if np.isfinite(tol[d]) else 0)
            lower[d], upper[d], shape[d] = lo, hi, max(count, 4)
            continue
        if d == ix:
            lo, hi = xmin, xmax
        elif d == iy:
            lo, hi = ymin, ymax
        else:
            lo = max(float(system.state_lower[d]), -speed_bound)
            hi = min(float(system.state_upper[d]), speed_bound)
        step = float(spacing[d]) if user[d] is None else (hi - lo) / max(int(user[d]) - 1, 1)
        lower[d], upper[d], shape[d] = _aligned_axis(lo, hi, float(centre[d]), step)
    grid = Grid(lower, upper, tuple(shape), [d in angles for d in range(n)])
    _check_goal_resolution(scenario, grid, user)
    return grid


def _check_goal_resolution(scenario, grid: Grid, cells: list) -> None:
    tol = np.asarray(scenario.goal.tolerance, dtype=float)
    names = scenario.system.state_names
    for d in range(grid.ndim):
        if not np.isfinite(tol[d]) or grid.spacing[d] <= 2.0 * tol[d] * (1 + 1e-9):
            continue
        span = grid.upper[d] - grid.lower[d]
        need = math.ceil(span / (2.0 * tol[d])) + (0 if grid.periodic[d] else 1)
        what = f"cells[{d}]" if cells[d] is not None else f"cells[{d}] (or pass cells)"
        raise ConfigError(
            f"value-iteration grid on {scenario.name}: a cell along {names[d]} is "
            f"{grid.spacing[d]:.3g} wide but the goal only ±{tol[d]:g}, less than one cell "
            f"across; raise {what} from {grid.shape[d]} to at least {need}"
        )
