"""The region of inevitable collision X_ric (II.D) of planar point masses.

X_ric is "the set of all states from which, no matter what action history is applied,
entry into X_obs is unavoidable"; X_obs ⊆ X_ric. Pruning its states early helps a
search (II.D), but only if a state marked in X_ric is truly doomed: a false mark would
cut solutions. Both constructions here are therefore *under*-approximations: every
marked state is doomed, some doomed states are missed.

They apply to systems whose state is (q1, q2, v1, v2) with q̇ = v and q̈ = a(u)
independent of the state: the double integrator (dim 2) and the lander.

* :meth:`InevitableCollision.from_braking` holds for any control in U, for all time. Per
  axis, whatever the controls, q_i(t) ≥ q_i + v_i t + a_i,min t²/2, so a moving mass
  that cannot stop within its braking distance v_i² / (2 |a_i,min|) must cross every
  level in between; if some crossing line, over the range the other coordinate can
  reach meanwhile, lies wholly inside obstacles, the state is doomed.
* :meth:`InevitableCollision.from_grid` is backward reachability on a grid of X for a
  discrete-time model (U_d, Δt): a cell is doomed when, for every state in it and every
  action of U_d, the motion certainly collides or ends in doomed cells; iterated to a
  fixed point. It is exact for the model's actions only (another action set may escape).

"Certainly collides" rests on a raster of the workspace whose cells lie wholly in
collision: a cell is solid when the signed clearance at its centre is at most minus its
half-diagonal (a penetration depth at least that large survives every translation
within the cell; the checker's depths are lower bounds, so this errs on the safe side).
Outside the workspace counts as collision. States are doomed with respect to continuous
motion; a model that samples collisions along a motion more coarsely than the obstacles'
thickness may still let a search through a thin wall (not an issue at the default
resolutions and the library's obstacles).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from wf_mujoco.errors import ConfigError, InvalidStateError

__all__ = [
    "InevitableCollision",
    "RicStats",
    "point_mass_accelerations",
    "region_of_inevitable_collision",
]

_EPS = 1e-9  # cell-index rounding, as a fraction of a cell
_CHUNK = 1 << 20  # most (state, column) pairs per vectorised braking test


def point_mass_accelerations(system) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis acceleration bounds (a_min (2,), a_max (2,)) [m/s²] of a planar point mass.

    Raises ConfigError unless the state is (q1, q2, v1, v2), q̇ = v, and v̇ = a(u) is
    affine in u and independent of the state (the double integrator, the lander).
    """
    n = system.state_dim
    if n != 4 or tuple(system.config_indices) != (0, 1):
        raise ConfigError(
            f"system {system.name!r} is not a planar point mass (q1, q2, v1, v2); X_ric is "
            "available for systems tagged 'point-mass' and 'planar' with that state (the "
            "double integrator (dim=2), the lander)"
        )
    lo, hi = system.action_lower, system.action_upper
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ConfigError(f"system {system.name!r} has unbounded actions; X_ric needs bounds")
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
    rng = np.random.default_rng(0)
    x = rng.uniform(-5.0, 5.0, size=(len(corners), n))
    f = system.f(x, corners)
    f_other = system.f(x[::-1], corners)
    mid = system.f(x[:1], 0.5 * (lo + hi))[0, 2:]
    if not (
        np.allclose(f[:, :2], x[:, 2:])
        and np.allclose(f[:, 2:], f_other[:, 2:])
        and np.allclose(f[:, 2:].mean(axis=0), mid)
    ):
        raise ConfigError(
            f"system {system.name!r} is not q̈ = a(u) with a affine in u; X_ric is available "
            "for systems tagged 'point-mass' and 'linear' (the double integrator (dim=2), "
            "the lander)"
        )
    return f[:, 2:].min(axis=0), f[:, 2:].max(axis=0)


def _summed(table: np.ndarray) -> np.ndarray:
    """Summed-area table with a zero row in front on every axis."""
    out = np.zeros(tuple(s + 1 for s in table.shape), dtype=np.int64)
    acc = table.astype(np.int64)
    for axis in range(table.ndim):
        acc = np.cumsum(acc, axis=axis)
    out[tuple(slice(1, None) for _ in range(table.ndim))] = acc
    return out


def _box_count(sat: np.ndarray, lo: list[np.ndarray], hi: list[np.ndarray]) -> np.ndarray:
    """Count of true cells in the inclusive index boxes ``lo..hi`` (one array per axis)."""
    flat = sat.reshape(-1)
    strides = [s // sat.itemsize for s in sat.strides]
    base_lo = [lo[k] * strides[k] for k in range(len(lo))]
    base_hi = [(hi[k] + 1) * strides[k] for k in range(len(hi))]
    total = 0
    for bits in itertools.product((0, 1), repeat=len(lo)):
        idx = sum(base_hi[k] if b else base_lo[k] for k, b in enumerate(bits))
        sign = 1 if (len(lo) - sum(bits)) % 2 == 0 else -1
        total = total + sign * flat[idx]
    return total


def _cells(lo: np.ndarray, hi: np.ndarray, origin: float, size: float, count: int):
    """Padded inclusive cell indices covering [lo, hi] on an axis of ``count`` cells of
    ``size`` from ``origin``; index 0 and count + 1 stand for everything beyond."""
    a = np.floor((lo - origin) / size + _EPS)
    b = np.ceil((hi - origin) / size - _EPS) - 1
    b = np.maximum(a, b)
    return (
        np.clip(a + 1, 0, count + 1).astype(np.intp),
        np.clip(b + 1, 0, count + 1).astype(np.intp),
    )


def _extent(v: np.ndarray, a, t: np.ndarray, lowest: bool) -> np.ndarray:
    """min (``lowest``) or max over s in [0, t] of v s + a s² / 2 (``a`` scalar or array)."""
    a = np.broadcast_to(np.asarray(a, dtype=float), np.shape(v))
    end = v * t + 0.5 * a * t * t
    ends = np.minimum(0.0, end) if lowest else np.maximum(0.0, end)
    vertex = (a > 0) if lowest else (a < 0)  # an interior extremum may exist
    if not vertex.any():
        return ends
    s = np.clip(np.divide(-v, a, out=np.zeros_like(end), where=vertex), 0.0, t)
    inner = np.where(vertex, v * s + 0.5 * a * s * s, ends)
    return np.minimum(ends, inner) if lowest else np.maximum(ends, inner)


class _Raster:
    """Workspace cells [m] wholly in collision, with box queries (outside = solid)."""

    def __init__(self, checker, system, cell: float):
        x0, y0, x1, y1 = checker.workspace.bounds
        self.origin = np.array([x0, y0])
        self.cell = float(cell)
        self.shape = (math.ceil((x1 - x0) / cell - _EPS), math.ceil((y1 - y0) / cell - _EPS))
        nx, ny = self.shape
        cx = x0 + (np.arange(nx) + 0.5) * cell
        cy = y0 + (np.arange(ny) + 0.5) * cell
        gx, gy = np.meshgrid(cx, cy, indexing="ij")
        states = np.zeros((nx * ny, system.state_dim))
        states[:, 0], states[:, 1] = gx.ravel(), gy.ravel()
        depth = -np.asarray(checker.clearance(states)).reshape(nx, ny)
        self.solid = depth >= 0.5 * math.sqrt(2.0) * cell
        padded = np.ones((nx + 2, ny + 2), dtype=bool)
        padded[1:-1, 1:-1] = self.solid
        self.sat = _summed(padded)
        # Distance [m] from each cell to the nearest solid point, less a cell diagonal
        # (a lower bound for every point of the cell).
        gap = distance_transform_edt(~padded) * cell - math.sqrt(2.0) * cell
        self._gap = np.maximum(gap, 0.0)

    def distance(self, p: np.ndarray) -> np.ndarray:
        """A lower bound [m] on the distance from positions ``(N, 2)`` to solid points."""
        i = np.clip(np.floor((p[:, 0] - self.origin[0]) / self.cell) + 1, 0, self.shape[0] + 1)
        j = np.clip(np.floor((p[:, 1] - self.origin[1]) / self.cell) + 1, 0, self.shape[1] + 1)
        return self._gap[i.astype(np.intp), j.astype(np.intp)]

    def index(self, lo: np.ndarray, hi: np.ndarray, axis: int):
        """Padded inclusive cell indices covering [lo, hi] along ``axis`` (0 = x, 1 = y)."""
        return _cells(lo, hi, self.origin[axis], self.cell, self.shape[axis])

    def index_any(self, lo: np.ndarray, hi: np.ndarray, axis: np.ndarray):
        """As :meth:`index`, with one axis per entry."""
        a = np.floor((lo - self.origin[axis]) / self.cell + _EPS)
        b = np.maximum(a, np.ceil((hi - self.origin[axis]) / self.cell - _EPS) - 1)
        top = np.array(self.shape)[axis] + 1
        return (
            np.clip(a + 1, 0, top).astype(np.intp),
            np.clip(b + 1, 0, top).astype(np.intp),
        )

    def solid_boxes(self, ix, iy) -> np.ndarray:
        """Whether every cell of the padded index boxes ``ix = (lo, hi)``, ``iy`` is solid."""
        count = _box_count(self.sat, [ix[0], iy[0]], [ix[1], iy[1]])
        return count == (ix[1] - ix[0] + 1) * (iy[1] - iy[0] + 1)

    def all_solid(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Whether the position boxes ``lo..hi`` ``(N, 2)`` lie wholly in collision."""
        return self.solid_boxes(
            self.index(lo[:, 0], hi[:, 0], 0), self.index(lo[:, 1], hi[:, 1], 1)
        )


def _goal_box(goal) -> tuple[np.ndarray, np.ndarray] | None:
    if goal is None:
        return None
    c, tol = np.asarray(goal.center, dtype=float), np.asarray(goal.tolerance, dtype=float)
    if c.shape != (4,):
        raise ConfigError(f"goal must be a GoalRegion over (q1, q2, v1, v2); got {c.shape}")
    return c - tol, c + tol


@dataclass(frozen=True)
class RicStats:
    """How an X_ric estimate was built.

    Attributes:
        method: "braking" or "grid".
        build_time: seconds.
        cells: grid cells (grid) or lattice states probed for ``fraction`` (braking).
        iterations: fixed-point sweeps (grid; 0 for braking).
    """

    method: str
    build_time: float
    cells: int
    iterations: int


class InevitableCollision:
    """A predicate of the region of inevitable collision: states ``(N, n)`` → ``(N,)`` bool.

    Use as ``DiscreteTimeModel(..., inevitable=ric)``. Build with :meth:`from_braking`
    or :meth:`from_grid`; marked states are doomed (see the module notes), unmarked ones
    may be doomed too. States in ``goal`` (when given) are never marked, nor are states
    that might reach the goal before the certain collision, so pruning never cuts a
    trajectory that ends in the goal.

    Attributes:
        method: "braking" or "grid".
        fraction: the share of the sampled or gridded free states (positions not in a
            solid cell, velocities within ``speed_limit``) marked as doomed.
        stats: a :class:`RicStats`.
        calls, marked: states queried so far and how many were marked.
    """

    def __init__(self, method: str, system, raster: _Raster, speed_limit: float, goal):
        self.method = method
        self.system = system
        self.raster = raster
        self.speed_limit = float(speed_limit)
        self.accel_min, self.accel_max = point_mass_accelerations(system)
        self._goal = _goal_box(goal)
        self.horizon = 30.0
        self.calls = 0
        self.marked = 0
        self.fraction = math.nan
        self.stats = RicStats(method, 0.0, 0, 0)

    # ----------------------------------------------------------------- builders

    @classmethod
    def from_braking(
        cls,
        system,
        checker,
        *,
        resolution: float = 0.1,
        horizon: float = 30.0,
        speed_limit: float | None = None,
        goal=None,
    ) -> InevitableCollision:
        """X_ric from the braking bounds, per axis, for every control in U.

        Args:
            system: a planar point mass (double integrator, lander).
            checker: the footprint's collision checker.
            resolution: raster cell [m] of the solid workspace.
            horizon: longest forced motion considered [s] (matters for axes that can
                never brake, e.g. a lander without enough upward thrust).
            speed_limit: |v_i| bound of the lattice on which ``fraction`` is measured;
                default the system's finite speed bound, else 4 m/s.
            goal: the goal region, exempt from pruning.
        """
        t0 = time.perf_counter()
        _check_positive(resolution=resolution, horizon=horizon)
        raster = _Raster(checker, system, resolution)
        ric = cls("braking", system, raster, _speed_limit(system, speed_limit), goal)
        ric.horizon = float(horizon)
        probe = _lattice(raster, ric.speed_limit, 9)
        marked = ric._braking(probe)
        ric.fraction = float(marked.mean()) if len(probe) else 0.0
        ric.stats = RicStats("braking", time.perf_counter() - t0, len(probe), 0)
        return ric

    @classmethod
    def from_grid(
        cls,
        model,
        *,
        position_cell: float = 0.5,
        velocity_cell: float = 0.5,
        speed_limit: float | None = None,
        resolution: float | None = None,
        motion_checks: int = 8,
        max_iterations: int = 200,
        goal=None,
    ) -> InevitableCollision:
        """X_ric of the discrete-time model (U_d held for Δt) by backward reachability.

        The grid covers the workspace × [−V, V]² with V = ``speed_limit`` (default the
        system's finite speed bound, else 4 m/s). Velocities beyond it are invalid states
        when V is the system's own bound, otherwise unknown (never doomed). Each sweep
        marks a cell when every action of U_d either ends (bounding box of the exact
        image of the cell) in doomed cells, solid positions or invalid velocities, or
        passes at one of ``motion_checks`` intermediate instants through positions that
        are all solid. Sound but weak on coarse grids: image boxes grow by a velocity
        cell times Δt each step (the wrapping effect), so at the defaults only states a
        step or two from a collision are certified; the braking estimate is sharper.

        Args:
            model: a DiscreteTimeModel of a planar point mass.
            position_cell, velocity_cell: grid cell sizes [m], [m/s].
            speed_limit: V [m/s].
            resolution: raster cell [m] of the solid workspace; must divide
                ``position_cell``; default the largest divisor up to 0.1 m.
            motion_checks: instants checked along each motion, ≥ 0.
            max_iterations: most sweeps; the fixed point is usually reached first.
            goal: the goal region, exempt from pruning.
        """
        t0 = time.perf_counter()
        _check_positive(position_cell=position_cell, velocity_cell=velocity_cell)
        if resolution is None:
            resolution = position_cell / math.ceil(position_cell / 0.1 - _EPS)
        ratio = position_cell / resolution
        if not (resolution > 0 and abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1):
            raise ConfigError(
                f"resolution={resolution!r} must divide position_cell={position_cell!r}; "
                "choose e.g. resolution = position_cell / 5"
            )
        system = model.system
        raster = _Raster(model.checker, system, resolution)
        vmax = _speed_limit(system, speed_limit)
        ric = cls("grid", system, raster, vmax, goal)
        ric._build_grid(
            model, float(position_cell), float(velocity_cell), motion_checks, max_iterations
        )
        ric.stats = RicStats("grid", time.perf_counter() - t0, ric.doomed.size, ric._sweeps)
        return ric

    # --------------------------------------------------------------- predicate

    def __call__(self, states: np.ndarray) -> np.ndarray:
        """Whether each state ``(..., 4)`` is marked as doomed → bool ``(...)``."""
        x = np.asarray(states, dtype=float)
        if x.ndim == 0 or x.shape[-1] != 4 or not np.isfinite(x).all():
            raise InvalidStateError(
                f"X_ric takes finite states of shape (..., 4); got shape {np.shape(states)}"
            )
        flat = x.reshape(-1, 4)
        out = self._braking(flat) if self.method == "braking" else self._lookup(flat)
        if self._goal is not None:
            out &= ~np.all((flat >= self._goal[0]) & (flat <= self._goal[1]), axis=1)
        self.calls += len(flat)
        self.marked += int(out.sum())
        return out.reshape(x.shape[:-1])

    def __repr__(self) -> str:
        return (
            f"<InevitableCollision {self.method} fraction={self.fraction:.3f} "
            f"build={self.stats.build_time:.2f}s>"
        )

    # ------------------------------------------------------------------ braking

    def _braking(self, x: np.ndarray) -> np.ndarray:
        r = self.raster
        # The four (axis, σ) directions; b: the lowest σ-acceleration along the axis.
        axis = np.array([0, 0, 1, 1])
        sigma = np.array([1.0, -1.0, 1.0, -1.0])
        b = np.where(sigma > 0, self.accel_min[axis], -self.accel_max[axis])
        w = sigma[:, None] * x[:, 2 + axis].T  # (4, N)
        # The forced advance: the least that σ·q_axis gains, whatever the controls.
        with np.errstate(divide="ignore", invalid="ignore"):
            t_peak = np.where(
                b[:, None] < 0, np.clip(w / -b[:, None], 0.0, self.horizon), self.horizon
            )
        gain = w * t_peak + 0.5 * b[:, None] * t_peak**2
        # A barrier is a solid point within the forced advance: states farther than that
        # from every solid cell cannot be doomed, and are skipped.
        far = r.distance(x[:, :2]) > gain.max(axis=0)
        combo, rows = np.nonzero((gain > 0) & ~far[None, :])
        doomed = np.zeros(len(x), dtype=bool)
        if len(rows) == 0:
            return doomed
        steps = int(np.ceil(gain[combo, rows].max() / r.cell)) + 2
        chunk = max(1, _CHUNK // steps)  # every column ahead at once, in chunks
        for s in range(0, len(rows), chunk):
            c_, r_ = combo[s : s + chunk], rows[s : s + chunk]
            hit = self._crossings(x[r_], gain[c_, r_], axis[c_], sigma[c_], b[c_], steps)
            doomed[r_[hit]] = True
        return doomed

    def _crossings(self, x, gain, axis, sigma, b, steps: int) -> np.ndarray:
        """Whether, for each entry (a state ``(E, 4)`` and a direction σ·axis), some
        column ahead within ``gain`` [m] is crossed for sure on a line that is solid over
        the reach of the other coordinate, with no chance to meet the goal first."""
        r = self.raster
        other = 1 - axis
        e = np.arange(len(x))
        q = x[e, axis]
        origin, count = r.origin[axis], np.array(r.shape)[axis]
        col = np.floor((q - origin) / r.cell).astype(np.intp)
        k = np.arange(steps)[None, :]
        fwd = (sigma > 0)[:, None]
        c = col[:, None] + np.where(fwd, k, -k)
        near = origin[:, None] + np.where(fwd, c, c + 1) * r.cell
        delta = np.maximum(sigma[:, None] * (near - q[:, None]), 0.0)
        i, j = np.nonzero(delta <= gain[:, None])  # columns crossed for sure
        c, delta = c[i, j], delta[i, j]
        w = sigma[i] * x[i, 2 + axis[i]]
        bi = b[i]
        denom = w + np.sqrt(np.maximum(w * w + 2.0 * bi * delta, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(delta > 0, 2.0 * delta / denom, 0.0)
        tau = np.where(np.isfinite(tau), np.minimum(tau, self.horizon), self.horizon)
        oi = other[i]
        qo, vo = x[i, oi], x[i, 2 + oi]
        lat_lo, lat_hi = r.index_any(
            qo + _extent(vo, self.accel_min[oi], tau, lowest=True),
            qo + _extent(vo, self.accel_max[oi], tau, lowest=False),
            oi,
        )
        ic = np.clip(c + 1, 0, count[i] + 1)
        along_x = axis[i] == 0
        ix = (np.where(along_x, ic, lat_lo), np.where(along_x, ic, lat_hi))
        iy = (np.where(along_x, lat_lo, ic), np.where(along_x, lat_hi, ic))
        hit = r.solid_boxes(ix, iy)
        if self._goal is not None and hit.any():
            hit[hit] = ~self._may_reach_goal(x[i[hit]], tau[hit])
        out = np.zeros(len(x), dtype=bool)
        out[i[hit]] = True
        return out

    def _may_reach_goal(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Whether the states reachable within ``tau`` may meet the goal box: the box of
        reachable positions × the box of reachable velocities (a superset) meets it."""
        glo, ghi = self._goal
        meet = np.ones(len(x), dtype=bool)
        for i in (0, 1):
            q, v = x[:, i], x[:, 2 + i]
            reach_lo = q + _extent(v, self.accel_min[i], tau, lowest=True)
            reach_hi = q + _extent(v, self.accel_max[i], tau, lowest=False)
            meet &= (reach_lo <= ghi[i]) & (reach_hi >= glo[i])
            v_lo = v + np.minimum(0.0, self.accel_min[i] * tau)
            v_hi = v + np.maximum(0.0, self.accel_max[i] * tau)
            meet &= (v_lo <= ghi[2 + i]) & (v_hi >= glo[2 + i])
        return meet

    # --------------------------------------------------------------------- grid

    def _build_grid(self, model, hq, hv, motion_checks, max_iterations) -> None:
        r, sys_ = self.raster, self.system
        x0, y0, x1, y1 = model.checker.workspace.bounds
        origin = np.array([x0, y0])
        nq = (math.ceil((x1 - x0) / hq - _EPS), math.ceil((y1 - y0) / hq - _EPS))
        vmax = self.speed_limit
        nv = math.ceil(2 * vmax / hv - _EPS)
        v0 = -vmax
        self._grid = (origin, hq, nq, v0, hv, nv)
        bound = sys_.state_upper[2:4]
        # Velocities beyond the grid are invalid states when the grid is the system's bound.
        self._velocity_invalid = bool(np.all(np.isfinite(bound)) and np.all(bound <= vmax + 1e-12))
        shape = (nq[0], nq[1], nv, nv)
        # Cells whose positions are all solid collide whatever the velocity.
        ratio = round(hq / r.cell)
        sub = np.ones((nq[0] * ratio, nq[1] * ratio), dtype=bool)
        w, h = min(sub.shape[0], r.shape[0]), min(sub.shape[1], r.shape[1])
        sub[:w, :h] = r.solid[:w, :h]
        solid = sub.reshape(nq[0], ratio, nq[1], ratio).all(axis=(1, 3))
        doomed = np.broadcast_to(solid[:, :, None, None], shape).copy()
        flat = doomed.reshape(-1)
        exempt = np.zeros(flat.shape, dtype=bool)
        if self._goal is not None:
            exempt = self._touches_goal(shape).reshape(-1)
        live = np.nonzero(~flat & ~exempt)[0]
        ci, cj, ck, cm = np.unravel_index(live, shape)
        accel = sys_.f(np.zeros((len(model.actions), 4)), model.actions)[:, 2:]
        dt = model.dt
        v_lo = v0 + np.arange(nv) * hv

        def position_box(axis, a, t, cell, origin_, count):
            # The exact image box on one axis depends on (position cell, velocity cell) only.
            q_lo = origin[axis] + np.arange(nq[axis]) * hq
            lo = q_lo[:, None] + v_lo[None, :] * t + 0.5 * a * t * t
            hi = lo + hq + hv * t
            return _cells(lo, hi, origin_, cell, count)

        # Certain collisions along each motion do not change between sweeps.
        fatal_motion = np.zeros((len(accel), len(live)), dtype=bool)
        ends = []
        for j, a in enumerate(accel):
            for m in range(1, motion_checks + 1):
                t = dt * m / (motion_checks + 1)
                bx = position_box(0, a[0], t, r.cell, r.origin[0], r.shape[0])
                by = position_box(1, a[1], t, r.cell, r.origin[1], r.shape[1])
                fatal_motion[j] |= r.solid_boxes(
                    (bx[0][ci, ck], bx[1][ci, ck]), (by[0][cj, cm], by[1][cj, cm])
                )
            ex = position_box(0, a[0], dt, hq, origin[0], nq[0])
            ey = position_box(1, a[1], dt, hq, origin[1], nq[1])
            vx = _cells(v_lo + a[0] * dt, v_lo + hv + a[0] * dt, v0, hv, nv)
            vy = _cells(v_lo + a[1] * dt, v_lo + hv + a[1] * dt, v0, hv, nv)
            ends.append((ex, ey, vx, vy))
        sweeps = 0
        todo = np.arange(len(live))
        while sweeps < max_iterations and len(todo):
            sweeps += 1
            sat = _summed(self._padded(doomed))
            fatal = np.ones(len(todo), dtype=bool)
            for j, (ex, ey, vx, vy) in enumerate(ends):
                sel = todo[fatal]
                if len(sel) == 0:
                    break
                i_, j_, k_, m_ = ci[sel], cj[sel], ck[sel], cm[sel]
                lo = [ex[0][i_, k_], ey[0][j_, m_], vx[0][k_], vy[0][m_]]
                hi = [ex[1][i_, k_], ey[1][j_, m_], vx[1][k_], vy[1][m_]]
                size = np.prod([h_ - l_ + 1 for l_, h_ in zip(lo, hi, strict=True)], axis=0)
                all_doomed = _box_count(sat, lo, hi) == size
                fatal[fatal] = fatal_motion[j, sel] | all_doomed
            if not fatal.any():
                break
            flat[live[todo[fatal]]] = True
            todo = todo[~fatal]
        self.doomed = doomed
        self._sweeps = sweeps
        free = ~np.broadcast_to(solid[:, :, None, None], shape)
        self.fraction = float((doomed & free).sum() / max(1, free.sum()))

    def _touches_goal(self, shape) -> np.ndarray:
        """Cells ``shape`` meeting the goal box (never doomed: the goal may come first)."""
        origin, hq, nq, v0, hv, nv = self._grid
        glo, ghi = self._goal
        axes = []
        for d in range(4):
            lo = (origin[d] + np.arange(nq[d]) * hq) if d < 2 else (v0 + np.arange(nv) * hv)
            size = hq if d < 2 else hv
            axes.append((lo <= ghi[d]) & (lo + size >= glo[d]))
        return (
            axes[0][:, None, None, None]
            & axes[1][None, :, None, None]
            & axes[2][None, None, :, None]
            & axes[3][None, None, None, :]
        )

    def _padded(self, doomed: np.ndarray) -> np.ndarray:
        """The doomed cells with a ring standing for outside: positions outside the
        workspace collide; velocities outside are doomed only if they are invalid."""
        nx, ny, nv, _ = doomed.shape
        out = np.full((nx + 2, ny + 2, nv + 2, nv + 2), self._velocity_invalid)
        out[0], out[-1], out[:, 0], out[:, -1] = True, True, True, True
        out[1:-1, 1:-1, 1:-1, 1:-1] = doomed
        return out

    def _lookup(self, x: np.ndarray) -> np.ndarray:
        origin, hq, nq, v0, hv, nv = self._grid
        starts = (origin[0], origin[1], v0, v0)
        sizes = (hq, hq, hv, hv)
        counts = (nq[0], nq[1], nv, nv)
        idx, inside = [], np.ones(len(x), dtype=bool)
        for d in range(4):
            f = (x[:, d] - starts[d]) / sizes[d]
            i = np.floor(f).astype(np.intp)
            # The far edge of the last cell belongs to it (cells are closed).
            i = np.where((i == counts[d]) & (f <= counts[d] + _EPS), counts[d] - 1, i)
            inside &= (i >= 0) & (i < counts[d])
            idx.append(i)
        out = np.zeros(len(x), dtype=bool)
        out[inside] = self.doomed[tuple(i[inside] for i in idx)]
        return out


def region_of_inevitable_collision(
    scenario, method: str = "braking", **options
) -> InevitableCollision:
    """X_ric of a scenario's point mass with its goal exempt: ``method`` "braking" (any
    control) or "grid" (the scenario's discrete-time model, see
    :meth:`DiscreteTimeModel.from_scenario`); ``options`` go to the builder."""
    if method == "braking":
        return InevitableCollision.from_braking(
            scenario.system, scenario.checker, goal=scenario.goal, **options
        )
    if method == "grid":
        from wf_mujoco.planning.model import DiscreteTimeModel

        model = DiscreteTimeModel.from_scenario(scenario)
        return InevitableCollision.from_grid(model, goal=scenario.goal, **options)
    raise ConfigError(f"method={method!r} is unknown; choose 'braking' or 'grid'")


def _check_positive(**values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{name}={v!r} is invalid; choose a finite number > 0")


def _speed_limit(system, speed_limit: float | None) -> float:
    if speed_limit is None:
        bound = float(np.max(system.state_upper[2:4]))
        return bound if math.isfinite(bound) else 4.0
    _check_positive(speed_limit=speed_limit)
    return float(speed_limit)


def _lattice(raster: _Raster, vmax: float, count: int) -> np.ndarray:
    """States at raster cell centres not solid (at most 40 per axis) × a velocity lattice."""
    nx, ny = raster.shape
    si, sj = max(1, nx // 40), max(1, ny // 40)
    i, j = np.nonzero(~raster.solid[::si, ::sj])
    px = raster.origin[0] + (i * si + 0.5) * raster.cell
    py = raster.origin[1] + (j * sj + 0.5) * raster.cell
    v = np.linspace(-vmax, vmax, count)
    vx, vy = np.meshgrid(v, v, indexing="ij")
    pos = np.stack([px, py], -1)
    vel = np.stack([vx.ravel(), vy.ravel()], -1)
    return np.concatenate([np.repeat(pos, len(vel), axis=0), np.tile(vel, (len(pos), 1))], axis=1)
