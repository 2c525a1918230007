"""Fig. 1, Steps 1–2: a geometric path τ, then a smooth path σ the robot can follow.

Step 1, :func:`geometric_path`: positions from the visibility graph (exact Euclidean
shortest path of a disc, :class:`~wf_mujoco.feedback.navigation.ExactCostToGo`) in
polygonal worlds, from the occupancy grid (:func:`~wf_mujoco.planning.grid_path`)
otherwise, or from a sampling planner of the registry (``"rrt"``).

Step 2, :func:`smooth_path`: one nonlinear program (CasADi, ipopt) over N points
P_0..P_{N−1}, warm-started from τ resampled at equal arc length:

- cost: bending, Σ |P_{i+1} − 2P_i + P_{i−1}|² / ℓ0³ (≈ ∫ κ² ds), plus a small length
  term Σ |P_{i+1} − P_i|² / ℓ0 (ℓ0 the warm start's segment length);
- ends fixed at τ's ends; for the cars, the first and last segments along the start
  and goal headings (when the goal constrains the heading);
- equal-ish segments: (1 − δ) ℓ ≤ |P_{i+1} − P_i| ≤ (1 + δ) ℓ, ℓ a variable;
- curvature (cars, car with trailers): the turning angle ψ_i between consecutive
  segments satisfies ψ_i ≤ κ_max (|d_{i−1}| + |d_i|) / 2, i.e. the discrete curvature of
  :func:`~wf_mujoco.trajectory.time_scaling.turning_curvature` is at most κ_max = 1/r_min
  (written cos ψ_i ≥ cos(κ_max · mean length), smooth for ipopt);
- collision avoidance through convex corridors: the robot is covered by discs
  (:func:`body_discs`: its own disc, or discs along a car's body placed at offsets along
  the path's tangent). For every point i and disc j, an axis-aligned box B_ij is grown
  around the warm start's segment of that disc centre (c_ij → c_{i+1,j}) until it meets
  the obstacles grown by the disc radius + ``margin`` (or the shrunk workspace bounds),
  and the optimised centre c_ij must lie in B_{i−1,j} ∩ B_ij. Both ends of every
  centre's segment then lie in one box, which is convex and free, so the segment is
  free. Between samples the body turns by ψ_i, which moves a centre off its chord by
  at most o ψ²/8 (o its offset): ``margin`` absorbs that and the polygonal rounding of
  grown discs. Interior warm-start points whose discs are not free (τ hugging an
  obstacle, as a sampling planner's path does) are first translated just out of the
  grown obstacles; fixed end points that are not free end the attempt with the status
  "warm-start-in-collision" (the cover is conservative: a goal pressed against an
  obstacle, as in parallel parking, may fit the real footprint but not the discs).

A body that never turns (the lander's rectangle) gets exact corridors: the obstacles
are grown by the Minkowski sum with its rectangle instead of a covering disc. The car
with trailers is covered by its tractor only: the trailers off-track inside the
tractor's turns and are not part of the corridor constraints; the result's
``collision_free`` checks the whole chain, the trailers placed by driving the path
(:func:`path_states`), so a trailer cutting a corner is reported. The smoothed path is
driven forward: scenarios that need reversing (parallel parking, backing a trailer)
are outside Step 2 here.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import shapely
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError, InfeasibleProblemError, InvalidStateError
from wf_mujoco.geometry import DiscFootprint, RectangleChainFootprint, RectangleFootprint
from wf_mujoco.trajectory.time_scaling import turning_curvature

__all__ = [
    "METHODS",
    "BodyDiscs",
    "FreeSpace",
    "SmoothResult",
    "body_discs",
    "corridor_boxes",
    "curvature_bound",
    "geometric_path",
    "path_states",
    "resample_path",
    "smooth_path",
]

#: Step 1 methods of :func:`geometric_path`.
METHODS = ("auto", "visibility", "grid", "rrt")
# Quarter-circle segments of shapely's buffer; the buffer distance is divided by
# cos(π / (4q)) so the polygonal rounding lies outside the true grown region.
_QUAD_SEGS = 8


# ------------------------------------------------------------------ robot cover


@dataclass(frozen=True)
class BodyDiscs:
    """Discs covering the robot's footprint, for corridor and distance constraints.

    Attributes:
        offsets: ``(J,)`` disc centres along the heading from the reference point [m].
        radius: common disc radius [m].
        turns: whether the discs turn with the path's heading (cars); otherwise they
            sit at ``(offset, 0)`` from the reference point (bodies that never turn).
        half_extents: for a body that never turns and is an axis-aligned rectangle
            (the lander), its half length and half width [m]: corridors then use the
            exact Minkowski sum of the obstacles and the rectangle instead of the disc.
    """

    offsets: np.ndarray
    radius: float
    turns: bool
    half_extents: tuple[float, float] | None = None


def _rectangle_cover(length: float, width: float, offset: float) -> tuple[np.ndarray, float]:
    k = max(1, math.ceil(length / width - 1e-9))
    radius = math.hypot(0.5 * width, 0.5 * length / k)
    offsets = offset - 0.5 * length + (np.arange(k) + 0.5) * length / k
    return offsets, radius


def body_discs(scenario) -> BodyDiscs:
    """The discs covering the scenario's robot (the tractor only for a car with trailers).

    A disc robot is its own disc. A rectangle of length L and width W is covered by
    k = ⌈L / W⌉ discs of radius √((W/2)² + (L/2k)²) centred on its axis; a body that
    never turns (the lander) by one disc around its centre, and its rectangle is kept
    in ``half_extents`` for exact corridors.
    """
    fp = scenario.footprint
    turns = scenario.system.heading_index is not None
    if isinstance(fp, DiscFootprint):
        return BodyDiscs(np.zeros(1), fp.radius, False)
    if isinstance(fp, RectangleFootprint):
        if not turns:
            radius = math.hypot(0.5 * fp.length, 0.5 * fp.width)
            half = (0.5 * fp.length, 0.5 * fp.width)
            return BodyDiscs(np.array([fp.offset]), radius, False, half)
        offsets, radius = _rectangle_cover(fp.length, fp.width, fp.offset)
        return BodyDiscs(offsets, radius, True)
    if isinstance(fp, RectangleChainFootprint):
        offsets, radius = _rectangle_cover(fp.lengths[0], fp.widths[0], fp.offsets[0])
        return BodyDiscs(offsets, radius, True)
    raise ConfigError(f"no disc cover for footprint {type(fp).__name__}; use a disc or rectangle")


def curvature_bound(system) -> float | None:
    """κ_max = tan φ_max / L [1/m] of a system tagged "steered" (the cars and the car with
    trailers); None otherwise."""
    if "steered" in system.tags:
        return math.tan(system.phi_max) / system.wheelbase
    return None


# ---------------------------------------------------------------------- Step 1


def geometric_path(
    scenario,
    method: str = "auto",
    rng: np.random.Generator | None = None,
    *,
    clearance: float | None = None,
    budget: float = 10.0,
    iterations: int | None = None,
) -> np.ndarray:
    """Step 1: a collision-free polyline τ ``(K, 2)`` [m] from the start's position to the goal's.

    Args:
        scenario: a Scenario.
        method: ``"visibility"`` (shortest path of a disc of radius ``clearance``
            through the visibility graph; polygonal obstacles), ``"grid"`` (Dijkstra on an
            occupancy grid, shortcut), ``"rrt"`` (the registry's kinodynamic RRT on the
            full model; its states' positions), or ``"auto"``: visibility when no
            obstacle is a disc (falling back to the grid), grid otherwise.
        rng: the Generator of the sampling planner (default seed 0).
        clearance: the clearance [m] kept around τ; default the radius of the robot's
            cover discs (:func:`body_discs`) plus 0.05 m. The visibility and grid methods
            try 1.5×, 1.25×, 1.1× and 1× of it, keeping the first that connects.
        budget: wall-clock seconds of the sampling planner.
        iterations: most iterations of the sampling planner; with ``budget=math.inf``
            the path does not depend on the machine's speed.

    Raises:
        ConfigError: unknown method, or the sampling planner is not available.
        InfeasibleProblemError: no path found.
    """
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    system = scenario.system
    ix, iy = system.config_indices[:2]
    start = np.asarray(scenario.start, dtype=float)[[ix, iy]]
    goal = np.asarray(scenario.goal.center, dtype=float)[[ix, iy]]
    if method == "rrt":
        return _sampled_path(scenario, rng, budget, iterations)
    methods = ["visibility", "grid"] if method == "auto" else [method]
    if method == "auto" and any(o.circles for o in scenario.workspace.obstacles):
        methods = ["grid"]  # grown discs give the visibility graph hundreds of nodes
    base = clearance if clearance is not None else body_discs(scenario).radius + 0.05
    error = ""
    for name in methods:
        for factor in (1.5, 1.25, 1.1, 1.0):
            radius = base * factor
            try:
                if name == "visibility":
                    return _visibility_path(scenario.workspace, start, goal, radius)
                from wf_mujoco.planning.grid import grid_path

                return grid_path(scenario, clearance_radius=radius).points
            except (ConfigError, InfeasibleProblemError) as exc:
                error = str(exc)
    raise InfeasibleProblemError(
        f"{scenario.name}: no {method} path keeps {base:.3g} m of clearance ({error})"
    )


def _visibility_path(workspace, start: np.ndarray, goal: np.ndarray, radius: float) -> np.ndarray:
    from wf_mujoco.feedback.navigation import ExactCostToGo

    cost = ExactCostToGo(workspace, goal, radius)
    points = [start]
    p = start
    for _ in range(len(cost.nodes) + 1):
        g, best = cost._best_node(p[None])
        if best[0] < 0 or not np.isfinite(g[0]):
            raise InfeasibleProblemError(
                f"the start {tuple(start)} sees no node of the visibility graph at {radius:.3g} m"
            )
        p = cost.nodes[best[0]]
        points.append(p)
        if best[0] == 0:
            return np.array(points)
    raise InfeasibleProblemError("the visibility graph path does not reach the goal")


def _sampled_path(scenario, rng, budget: float, iterations: int | None) -> np.ndarray:
    from wf_mujoco.planning import Budget, PlanningProblem, make_planner

    planner = make_planner("rrt")
    problem = PlanningProblem.from_scenario(scenario)
    rng = rng if rng is not None else np.random.default_rng(0)
    solution = planner.solve(problem, Budget(time=float(budget), iterations=iterations), rng)
    if not solution.solved:
        raise InfeasibleProblemError(solution.message or f"{scenario.name}: rrt found no path")
    ix, iy = scenario.system.config_indices[:2]
    return np.asarray(solution.states, dtype=float)[:, [ix, iy]]


def resample_path(path: ArrayLike, samples: int) -> np.ndarray:
    """``samples`` points ``(N, 2)`` at equal arc length along the polyline ``(K, 2)``."""
    p = np.asarray(path, dtype=float)[:, :2]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    target = np.linspace(0.0, s[-1], samples)
    return np.stack([np.interp(target, s, p[:, k]) for k in (0, 1)], -1)


# ------------------------------------------------------------------- corridors


class FreeSpace:
    """Where the centre of a cover disc may be: outside the obstacles grown by ``radius``
    (and first by the rectangle of ``half_extents``, exact Minkowski sums of the convex
    pieces, for a body that never turns) and inside the workspace bounds shrunk by as
    much. Grown discs and corners are outer polygons (the buffer distance is divided by
    cos(π/4q)), so the polygonal region lies inside the true free region.
    """

    def __init__(self, workspace, radius: float, half_extents: tuple[float, float] | None = None):
        self.radius = float(radius)
        xmin, ymin, xmax, ymax = workspace.bounds
        hx, hy = (0.0, 0.0) if half_extents is None else half_extents
        sx, sy = self.radius + hx, self.radius + hy
        self.inner = np.array([xmin + sx, ymin + sy, xmax - sx, ymax - sy])
        self.grown = None
        if workspace.obstacles:
            grow = self.radius / math.cos(math.pi / (4 * _QUAD_SEGS))
            if half_extents is None:
                union = shapely.union_all([o.shapely for o in workspace.obstacles])
                grown = union.buffer(grow, quad_segs=_QUAD_SEGS)
            else:
                corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
                parts = []
                for o in workspace.obstacles:
                    for piece in o.convex_pieces:
                        summed = (piece[:, None, :] + corners[None]).reshape(-1, 2)
                        parts.append(shapely.MultiPoint(summed).convex_hull)
                    for cx, cy, r in o.circles:
                        rect = shapely.box(cx - hx, cy - hy, cx + hx, cy + hy)
                        r_out = r / math.cos(math.pi / (4 * _QUAD_SEGS))
                        parts.append(rect.buffer(r_out, quad_segs=_QUAD_SEGS))
                union = shapely.union_all(parts)
                grown = union.buffer(grow, quad_segs=_QUAD_SEGS, join_style="mitre")
            shapely.prepare(grown)
            self.grown = grown
            self._boundary = grown.boundary

    def boxes_free(self, b: np.ndarray) -> np.ndarray:
        """Whether boxes ``(M, 4)`` (xmin, ymin, xmax, ymax) lie in the free region ``(M,)``."""
        inner = self.inner
        ok = (b[:, 0] > inner[0]) & (b[:, 1] > inner[1]) & (b[:, 2] < inner[2])
        ok &= b[:, 3] < inner[3]
        if self.grown is not None and len(b):
            ok &= ~shapely.intersects(shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3]), self.grown)
        return ok

    def points_free(self, p: np.ndarray) -> np.ndarray:
        """Whether points ``(M, 2)`` lie in the free region ``(M,)``."""
        return self.boxes_free(np.concatenate([p, p], axis=-1))

    def exit_step(self, p: np.ndarray, push: float = 0.02) -> np.ndarray:
        """Displacements ``(M, 2)`` that move points ``(M, 2)`` just out of the grown
        obstacles and into the shrunk bounds (``push`` [m] beyond); zero where free."""
        out = np.zeros_like(p)
        lo, hi = self.inner[:2] + push, self.inner[2:] - push
        out += np.where(p < lo, lo - p, 0.0) + np.where(p > hi, hi - p, 0.0)
        if self.grown is not None:
            q = p + out
            inside = shapely.intersects_xy(self.grown, q[:, 0], q[:, 1])
            if inside.any():
                pts = shapely.points(q[inside])
                lines = shapely.shortest_line(pts, self._boundary)
                ends = shapely.get_coordinates(lines).reshape(-1, 2, 2)
                d = ends[:, 1] - ends[:, 0]
                n = np.linalg.norm(d, axis=1, keepdims=True)
                unit = np.divide(d, n, out=np.zeros_like(d), where=n > 0)
                out[inside] += d + push * unit
        return out


def corridor_boxes(space: FreeSpace, seeds: ArrayLike, growth: float = 3.0) -> np.ndarray:
    """Grow axis-aligned boxes from free ``seeds`` ``(M, 4)`` (xmin, ymin, xmax, ymax) [m].

    Each side moves out in steps (growth/12, then growth/96) round-robin while the box
    stays in ``space``'s free region, by at most ``growth`` [m] per side. Seeds that are
    not free are returned unchanged.
    """
    boxes = np.array(seeds, dtype=float).reshape(-1, 4)
    seeded = space.boxes_free(boxes)
    limit = boxes + np.array([-growth, -growth, growth, growth])
    sign = np.array([-1.0, -1.0, 1.0, 1.0])
    for step in (growth / 12.0, growth / 96.0):
        active = np.tile(seeded[:, None], (1, 4))
        while active.any():
            for side in range(4):
                rows = np.flatnonzero(active[:, side])
                if not len(rows):
                    continue
                trial = boxes[rows].copy()
                moved = trial[:, side] + sign[side] * step
                beyond = sign[side] * (moved - limit[rows, side]) > 0
                trial[:, side] = np.where(beyond, limit[rows, side], moved)
                ok = space.boxes_free(trial) & ~(trial[:, side] == boxes[rows, side])
                boxes[rows[ok]] = trial[ok]
                active[rows[~ok | beyond], side] = False
    return boxes


# ---------------------------------------------------------------------- Step 2


@dataclass(frozen=True, eq=False)
class SmoothResult:
    """The outcome of :func:`smooth_path`.

    Attributes:
        success: ipopt converged and every constraint holds to 1e-6 (relative units).
        status: ipopt's return status ("Solve_Succeeded", "Infeasible_Problem_Detected",
            ...), or why no program was solved ("warm-start-in-collision: ...",
            "corridor-empty: ...", "solver-error: ...").
        path: ``(N, 2)`` smoothed points [m] (the warm start if nothing was solved).
        headings: ``(N,)`` tangent directions [rad] (first/last segment at the ends,
            the chord P_{i+1} − P_{i−1} inside).
        curvature: ``(N,)`` discrete curvature [1/m] (:func:`turning_curvature`).
        length: path length [m].
        curvature_max: the bound used [1/m], or None.
        solve_time: seconds in ipopt; ``build_time`` seconds building corridors and NLP.
        iterations: ipopt iterations.
        violation: largest constraint violation (scaled units), inf if not solved.
        collision_free: the scenario's checker along the poses at ``check_resolution``
            of the whole robot, trailers included (None when nothing was solved).
        warm_start: ``(N, 2)`` the resampled τ (after the repair of points too close
            to obstacles).
        corridors: ``(N, J, 4)`` the box B_{i−1,j} ∩ B_ij each disc centre must lie in.
    """

    success: bool
    status: str
    path: np.ndarray
    headings: np.ndarray
    curvature: np.ndarray
    length: float
    curvature_max: float | None
    solve_time: float
    build_time: float
    iterations: int
    violation: float
    collision_free: bool | None
    warm_start: np.ndarray
    corridors: np.ndarray

    @property
    def poses(self) -> np.ndarray:
        """``(N, 3)`` points with their headings (x, y, θ)."""
        return np.column_stack([self.path, self.headings])


def _tangents(p: np.ndarray) -> np.ndarray:
    """Unit tangents ``(N, 2)``: end segments at the ends, chords P_{i+1} − P_{i−1} inside."""
    t = np.empty_like(p)
    t[0], t[-1] = p[1] - p[0], p[-1] - p[-2]
    t[1:-1] = p[2:] - p[:-2]
    n = np.linalg.norm(t, axis=1, keepdims=True)
    return np.divide(t, n, out=np.tile([1.0, 0.0], (len(p), 1)), where=n > 0)


def _heading(value, scenario, which: str, bounded: bool) -> float | None:
    if value != "auto":
        return None if value is None else float(value)
    system = scenario.system
    h = system.heading_index
    if h is None or not bounded:
        return None
    if which == "start":
        return float(scenario.start[h])
    if np.isfinite(scenario.goal.tolerance[h]) and scenario.goal.tolerance[h] < math.pi:
        return float(scenario.goal.center[h])
    return None


def smooth_path(
    scenario,
    path: ArrayLike,
    *,
    curvature_max: float | str | None = "auto",
    samples: int = 100,
    start_heading: float | str | None = "auto",
    end_heading: float | str | None = "auto",
    smoothness: float = 1.0,
    length_weight: float = 0.1,
    segment_tolerance: float = 0.2,
    margin: float = 0.05,
    corridor_growth: float = 3.0,
    check_resolution: float = 0.05,
    max_iter: int = 500,
    tolerance: float = 1e-6,
    ipopt_options: dict | None = None,
) -> SmoothResult:
    """Step 2: smooth τ into N points under curvature and corridor constraints.

    See the module docstring for the program. Never raises for an infeasible problem:
    the result's ``success`` is False and ``status`` names why.

    Args:
        scenario: the Scenario (system, footprint, workspace, start and goal).
        path: τ, ``(K, 2)`` positions [m] (e.g. from :func:`geometric_path`).
        curvature_max: κ_max [1/m]; "auto" is :func:`curvature_bound` of the system
            (the cars and the car with trailers), None for no bound.
        samples: N ≥ 4 points.
        start_heading, end_heading: headings [rad] the first/last segment must follow;
            "auto": the scenario's start heading, and the goal's when its tolerance
            constrains it, for curvature-bounded systems; None: free.
        smoothness, length_weight: weights of the bending and length terms.
        segment_tolerance: δ, the relative spread of segment lengths, in (0, 1).
        margin: extra clearance [m] added to the cover discs' radius.
        corridor_growth: how far [m] each corridor box side may grow.
        check_resolution: resolution [m] of the final collision check.
        max_iter, tolerance: ipopt's ``max_iter`` and ``tol``.
        ipopt_options: more ``ipopt.*`` options (without the prefix).
    """
    t_build = time.perf_counter()
    tau = np.asarray(path, dtype=float)
    if tau.ndim != 2 or tau.shape[1] < 2 or len(tau) < 2 or not np.isfinite(tau).all():
        raise InvalidStateError(f"path must be a finite (K, 2) array, K >= 2; got {tau.shape}")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 4:
        raise ConfigError(f"samples={samples!r} is invalid; choose an integer N >= 4")
    if not 0.0 < segment_tolerance < 1.0:
        raise ConfigError(f"segment_tolerance={segment_tolerance!r}; choose 0 < δ < 1")
    system = scenario.system
    if isinstance(curvature_max, str) and curvature_max != "auto":
        raise ConfigError(f"curvature_max={curvature_max!r}; give a bound [1/m], 'auto' or None")
    kappa = curvature_bound(system) if curvature_max == "auto" else curvature_max
    if kappa is not None:
        kappa = float(kappa)
        if not kappa > 0:
            raise ConfigError(f"curvature_max={curvature_max!r}; choose a bound > 0 or None")
        if not math.isfinite(kappa):
            kappa = None
    h0 = _heading(start_heading, scenario, "start", kappa is not None)
    h1 = _heading(end_heading, scenario, "end", kappa is not None)
    n_pts, delta = samples, float(segment_tolerance)
    warm = resample_path(tau, n_pts)
    length0 = float(np.linalg.norm(np.diff(warm, axis=0), axis=1).sum())
    if length0 <= 0:
        raise InvalidStateError("path has zero length; give two distinct end points")
    ell0 = length0 / (n_pts - 1)

    discs = body_discs(scenario)
    offsets, n_discs = discs.offsets, len(discs.offsets)
    exact = discs.half_extents
    space = FreeSpace(scenario.workspace, (discs.radius if exact is None else 0.0) + margin, exact)

    def disc_centres(p: np.ndarray) -> np.ndarray:  # (N, J, 2)
        direction = _tangents(p) if discs.turns else np.tile([1.0, 0.0], (len(p), 1))
        return p[:, None, :] + offsets[None, :, None] * direction[:, None, :]

    # Repair: translate interior warm-start points whose discs are not free just out of
    # the grown obstacles (τ may hug them, e.g. a sampling planner's path).
    for _ in range(10):
        centres = disc_centres(warm)
        flat = centres.reshape(-1, 2)
        bad = ~space.points_free(flat)
        if not bad.any():
            break
        step = space.exit_step(flat).reshape(n_pts, n_discs, 2)
        norms = np.linalg.norm(step, axis=-1)
        pick = step[np.arange(n_pts), np.argmax(norms, axis=1)]
        pick[[0, -1]] = 0.0
        if not np.abs(pick).max() > 0:
            break
        warm = warm + pick
    centres = disc_centres(warm)
    free = space.points_free(centres.reshape(-1, 2)).reshape(n_pts, n_discs)
    if not free.all():
        i = int(np.argwhere(~free)[0, 0])
        return _unsolved(
            f"warm-start-in-collision: point {i} at {np.round(warm[i], 3).tolist()} is closer "
            f"than {space.radius:.3g} m to an obstacle (robot cover discs + margin); give a "
            "path with more clearance",
            warm,
            kappa,
            np.zeros((n_pts, n_discs, 4)),
            time.perf_counter() - t_build,
        )
    nxt = np.concatenate([centres[1:], centres[-1:]], axis=0)
    seeds = np.concatenate([np.minimum(centres, nxt), np.maximum(centres, nxt)], axis=-1)
    seeds = seeds.reshape(-1, 4)
    # Seed segments that touch an obstacle fall back to their first centre alone.
    alone = ~space.boxes_free(seeds)
    seeds[alone] = np.concatenate([centres.reshape(-1, 2)[alone]] * 2, axis=-1)
    boxes = corridor_boxes(space, seeds, corridor_growth).reshape(n_pts, n_discs, 4)
    prev = np.concatenate([boxes[:1], boxes[:-1]], axis=0)
    lo = np.maximum(prev[..., :2], boxes[..., :2])
    hi = np.minimum(prev[..., 2:], boxes[..., 2:])
    corridors = np.concatenate([lo, hi], axis=-1)
    if (lo > hi).any():
        i = int(np.argwhere(lo > hi)[0, 0])
        return _unsolved(
            f"corridor-empty: the boxes around point {i} do not overlap; give a path with "
            "more clearance or more samples",
            warm,
            kappa,
            corridors,
            time.perf_counter() - t_build,
        )

    pts = ca.SX.sym("P", 2, n_pts)
    ell = ca.SX.sym("ell")
    w = ca.vertcat(ca.vec(pts), ell)
    d = pts[:, 1:] - pts[:, :-1]
    seg2 = ca.sum1(d**2)
    seg = ca.sqrt(seg2 + 1e-12 * ell0**2)
    g, lbg, ubg = [], [], []

    def add(expr, lower, upper) -> None:
        expr = ca.vec(expr)
        g.append(expr)
        lbg.append(np.broadcast_to(lower, (expr.numel(),)).ravel())
        ubg.append(np.broadcast_to(upper, (expr.numel(),)).ravel())

    add((seg2 - ((1 - delta) * ell) ** 2) / ell0**2, 0.0, np.inf)
    add((((1 + delta) * ell) ** 2 - seg2) / ell0**2, 0.0, np.inf)
    if kappa is not None and n_pts > 2:
        dot = ca.sum1(d[:, :-1] * d[:, 1:])
        bound = ca.cos(kappa * 0.5 * (seg[:-1] + seg[1:]))
        add((dot - seg[:-1] * seg[1:] * bound) / ell0**2, 0.0, np.inf)
    for heading, k in ((h0, 0), (h1, n_pts - 2)):
        if heading is None:
            continue
        c, s_ = math.cos(heading), math.sin(heading)
        add((d[0, k] * s_ - d[1, k] * c) / ell0, 0.0, 0.0)
        add((d[0, k] * c + d[1, k] * s_) / ell0, 0.0, np.inf)

    lbx = np.full(2 * n_pts + 1, -np.inf)
    ubx = np.full(2 * n_pts + 1, np.inf)
    if discs.turns:
        chord = ca.horzcat(d[:, 0], pts[:, 2:] - pts[:, :-2], d[:, -1])
        norm = ca.sqrt(ca.sum1(chord**2) + 1e-12 * ell0**2)
        tangent = chord / ca.repmat(norm, 2, 1)
        for j in range(n_discs):
            add(
                pts + offsets[j] * tangent, corridors[:, j, :2].ravel(), corridors[:, j, 2:].ravel()
            )
    else:
        shift = np.array([offsets, np.zeros(n_discs)]).T  # (J, 2)
        lo_p = (corridors[..., :2] - shift[None]).max(axis=1)
        hi_p = (corridors[..., 2:] - shift[None]).min(axis=1)
        lbx[: 2 * n_pts], ubx[: 2 * n_pts] = lo_p.ravel(), hi_p.ravel()
    for i in (0, n_pts - 1):
        lbx[2 * i : 2 * i + 2] = ubx[2 * i : 2 * i + 2] = warm[i]
    ell_max = 10.0 * ell0
    if kappa is not None:
        ell_max = min(ell_max, 0.9 * math.pi / (kappa * (1 + delta)))
    lbx[-1], ubx[-1] = 1e-3 * ell0, ell_max

    second = pts[:, 2:] - 2 * pts[:, 1:-1] + pts[:, :-2]
    cost = smoothness * ca.sum2(ca.sum1(second**2)) / ell0**3
    cost += length_weight * ca.sum2(seg2) / ell0
    nlp = {"x": w, "f": cost, "g": ca.vertcat(*g)}
    opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "error_on_fail": False,
        "ipopt.tol": float(tolerance),
        "ipopt.max_iter": int(max_iter),
    }
    for key, value in (ipopt_options or {}).items():
        opts[f"ipopt.{key}"] = value
    solver = ca.nlpsol("smooth", "ipopt", nlp, opts)
    lbg_a, ubg_a = np.concatenate(lbg), np.concatenate(ubg)
    w0 = np.r_[warm.ravel(), min(ell0, ell_max)]
    w0 = np.clip(w0, lbx, ubx)
    build_time = time.perf_counter() - t_build
    t0 = time.perf_counter()
    try:
        sol = solver(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg_a, ubg=ubg_a)
    except RuntimeError as exc:
        return _unsolved(
            f"solver-error: {str(exc).splitlines()[0]}", warm, kappa, corridors, build_time
        )
    solve_time = time.perf_counter() - t0
    stats = solver.stats()
    wopt = np.asarray(sol["x"]).ravel()
    gval = np.asarray(sol["g"]).ravel()
    viol = max(
        float(np.max(np.maximum(lbg_a - gval, gval - ubg_a), initial=0.0)),
        float(np.max(np.maximum(lbx - wopt, wopt - ubx), initial=0.0)),
    )
    finite = bool(np.isfinite(wopt).all())
    success = bool(stats.get("success", False)) and finite and viol <= 1e-6
    result_path = wopt[: 2 * n_pts].reshape(n_pts, 2) if finite else warm
    headings = np.arctan2(*_tangents(result_path)[:, ::-1].T)
    free = None
    if success:
        free = _check(scenario, result_path, headings, check_resolution)
    return SmoothResult(
        success=success,
        status=str(stats.get("return_status", "unknown")),
        path=result_path,
        headings=headings,
        curvature=turning_curvature(result_path),
        length=float(np.linalg.norm(np.diff(result_path, axis=0), axis=1).sum()),
        curvature_max=kappa,
        solve_time=solve_time,
        build_time=build_time,
        iterations=int(stats.get("iter_count", 0)),
        violation=viol,
        collision_free=free,
        warm_start=warm,
        corridors=corridors,
    )


def path_states(scenario, path: ArrayLike, headings: ArrayLike | None = None) -> np.ndarray | None:
    """States ``(N, n)`` of the scenario's system placed on the path, for collision checks:
    positions and the heading (other components 0). For a car with trailers the trailer
    headings (a system tagged "trailers") follow from driving the tractor forward along the
    path (each segment an arc of constant steering, from the scenario's start hitch
    angles)."""
    system = scenario.system
    p = np.asarray(path, dtype=float)
    n = system.state_dim
    h = system.heading_index
    x = np.zeros((len(p), n))
    ix, iy = system.config_indices[:2]
    x[:, ix], x[:, iy] = p[:, 0], p[:, 1]
    if h is not None:
        x[:, h] = np.arctan2(*_tangents(p)[:, ::-1].T) if headings is None else headings
    if h is not None and "trailers" in system.tags:
        x[0, 3:] = scenario.start[3:]
        for i in range(len(p) - 1):
            ds = float(np.hypot(*(p[i + 1] - p[i])))
            turn = math.remainder(x[i + 1, h] - x[i, h], 2 * math.pi)
            steer = math.atan(system.wheelbase * turn / ds) if ds > 0 else 0.0
            nxt = system.step(x[i], np.array([ds, steer]), 1.0)  # 1 s at ds m/s
            x[i + 1, 3:] = nxt[3:]
    return x


def _check(scenario, path, headings, resolution: float) -> bool | None:
    states = path_states(scenario, path, headings)
    if states is None:
        return None
    return bool(scenario.checker.check_trajectory(states, resolution).free)


def _unsolved(status, warm, kappa, corridors, build_time) -> SmoothResult:
    return SmoothResult(
        success=False,
        status=status,
        path=warm,
        headings=np.arctan2(*_tangents(warm)[:, ::-1].T),
        curvature=turning_curvature(warm),
        length=float(np.linalg.norm(np.diff(warm, axis=0), axis=1).sum()),
        curvature_max=kappa,
        solve_time=0.0,
        build_time=build_time,
        iterations=0,
        violation=math.inf,
        collision_free=None,
        warm_start=warm,
        corridors=corridors,
    )
