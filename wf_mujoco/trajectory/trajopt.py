"""Steps 1–3 in one shot: trajectory optimisation by direct multiple shooting (ipopt).

"Planning under differential constraints ... performs Steps 1, 2, and 3 in one shot"
(Section I). :class:`TrajectoryOptimizer` builds one nonlinear program per system and
obstacle layout, with the start x0, the target x1 and every obstacle's data as CasADi
parameters, and solves it many times (warm-started from a planner's solution, a
trajectory, or its own previous result):

- N equal intervals h = T/N, action u_k constant on each, within the action bounds;
  node states x_k within the state bounds (angles excepted), linked by
  x_{k+1} = RK4(x_k, u_k, h) with ``substeps`` substeps (multiple shooting);
- x_0 = x0; |x_N − x1| ≤ tolerance componentwise (given per solve; 0 by default),
  angles by sin(x_N,i − x1_i) ∈ [−sin tol, sin tol] and cos(x_N,i − x1_i) ≥ 0;
- objective "time": T + w_u Σ h |u_k / s|² (s the action scales); "effort":
  Σ h |u_k / s|² over a fixed (or bounded) T; both + w_Δ Σ |(u_{k+1} − u_k) / s|²;
- obstacles, at the nodes 1..N, for every disc of the robot's cover
  (:func:`~wf_mujoco.trajectory.smoothing.body_discs`, centres c = p + o (cos θ, sin θ)),
  with ρ = disc radius + ``margin``:

  * a disc obstacle (c_o, r) exactly: |c − c_o|² ≥ (r + ρ)²;
  * a convex polygon piece {q : n_e · q ≤ b_e, e = 1..V} (boxes, and the convex pieces
    of polygons) through a smooth, conservative max: with z_e = n_e · c − b_e (the
    signed distances to the edge lines, max_e z_e ≤ the true distance outside),
    LSE_β(z) − log(V)/β ≥ ρ where LSE_β(z) = (1/β) log Σ_e exp(β z_e) ≥ max_e z_e,
    so the constraint implies max_e z_e ≥ ρ: the polygon grown with mitred corners
    (it contains the true grown region); it costs up to log(V)/β of extra clearance.
    β = ``sharpness`` [1/m];
  * the workspace bounds shrunk by ρ.

  :func:`obstacle_constraints` builds these rows (shared with the nonlinear MPC of
  :mod:`wf_mujoco.trajectory.mpc`, which softens them). Between nodes nothing is
  checked: ``margin`` must cover how far a disc centre's chord between nodes can come
  closer than its end points (about (v h)² / 8R for an obstacle of radius R), or use
  more intervals.

Infeasible problems (a target inside an obstacle, too short a T) end with ipopt's
status in the result, never an exception.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import Obstacle
from wf_mujoco.planning._shooting import state_vector, unpack
from wf_mujoco.trajectory.base import Trajectory
from wf_mujoco.trajectory.smoothing import BodyDiscs, body_discs

__all__ = [
    "OBJECTIVES",
    "TrajectoryOptimizer",
    "TrajoptResult",
    "obstacle_constraints",
    "obstacle_data",
]

#: Objectives of :class:`TrajectoryOptimizer`.
OBJECTIVES = ("time", "effort")


@dataclass(frozen=True, eq=False)
class TrajoptResult:
    """One solve of a :class:`TrajectoryOptimizer`.

    Attributes:
        success: ipopt converged and every constraint holds to ``max(1e-6, 100 tol)``.
        status: ipopt's return status, or "solver-error: ..." if CasADi raised.
        states: ``(N + 1, n)`` node states, angles wrapped.
        actions: ``(N, m)`` actions, each held over its interval.
        durations: ``(N,)`` interval lengths [s], all T / N.
        cost: the objective's value (inf when not successful).
        solve_time: wall-clock seconds in ipopt.
        iterations: ipopt iterations.
        violation: largest constraint violation of the returned point.
        warm: whether the solve was warm-started (primal, and duals when from a result).
    """

    success: bool
    status: str
    states: np.ndarray
    actions: np.ndarray
    durations: np.ndarray
    cost: float
    solve_time: float
    iterations: int
    violation: float
    warm: bool = False
    raw: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, repr=False, compare=False
    )

    @property
    def duration(self) -> float:
        """T [s]."""
        return float(np.sum(self.durations))

    def trajectory(self, system) -> Trajectory:
        """The result as a system :class:`Trajectory` (for TVLQR)."""
        times = np.r_[0.0, np.cumsum(self.durations)]
        return Trajectory(
            times, self.states, self.actions, tuple(system.angle_indices), system=system.name
        )


BEVEL_TURN = 4.0 * math.pi / 9.0
"""rad (80°): :func:`obstacle_data` bevels the corners of convex pieces that turn more
(right angles and sharper)."""


def _piece_rows(v: np.ndarray, bevel: bool) -> np.ndarray:
    """``(V, 3)`` rows (n_x, n_y, b) of a convex CCW polygon ``v`` ``(V, 2)``, plus the
    bevels of its sharp corners."""
    edge = np.roll(v, -1, axis=0) - v
    normal = np.stack([edge[:, 1], -edge[:, 0]], -1)  # outward for CCW
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    rows = np.column_stack([normal, (normal * v).sum(axis=1)])
    if bevel:
        before = np.roll(normal, 1, axis=0)  # edge i − 1 ends at vertex i
        sharp = (before * normal).sum(axis=1) < math.cos(BEVEL_TURN)
        mid = before[sharp] + normal[sharp]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        rows = np.vstack([rows, np.column_stack([mid, (mid * v[sharp]).sum(axis=1)])])
    return rows


def obstacle_data(
    obstacles, *, bevel: bool = False, rectangle: tuple[float, float, float] | None = None
) -> tuple[list[tuple[float, float, float]], list[np.ndarray]]:
    """Discs ``(cx, cy, r)`` and convex pieces ``(V, 3)`` rows (n_x, n_y, b), n outward unit.

    Args:
        obstacles: Box, Polygon and Disc obstacles or ``(cx, cy, r)`` discs.
        bevel: every corner of a piece that turns by more than :data:`BEVEL_TURN` also
            gets its supporting line normal to the corner's bisector (rows after the
            edges'). The piece is the same set, but the region the distance constraint
            keeps out, max_e z_e < ρ, loses its mitre: at a corner of interior angle α
            the mitre reaches ρ / sin(α/2) from the vertex (2.6 ρ at the 45° corners
            where the convex pieces of a non-convex polygon meet), the bevel ρ. It
            stays conservative (each z_e is at most the distance to the piece).
        rectangle: ``(h_x, h_y, offset)`` of a body that never turns, the axis-aligned
            rectangle [offset − h_x, offset + h_x] × [−h_y, h_y] about the reference
            point (:attr:`BodyDiscs.half_extents`): the obstacles come back as the sets
            the reference point must avoid, exact Minkowski sums for the pieces and,
            for a disc, the box of half sides (h_x + r, h_y + r) (it holds the rounded
            sum); use them with a cover of one point.
    """
    circles: list[tuple[float, float, float]] = []
    polygons: list[np.ndarray] = []
    for ob in obstacles:
        if isinstance(ob, Obstacle):
            circles += [tuple(float(v) for v in c) for c in ob.circles]
            polygons += [np.asarray(v, dtype=float) for v in ob.convex_pieces]
            continue
        try:
            cx, cy, r = (float(x) for x in ob)
        except (TypeError, ValueError):
            cx = cy = r = math.nan
        if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(r) and r >= 0):
            raise ConfigError(
                f"obstacle {ob!r} is invalid; give Box, Polygon, Disc or (cx, cy, r) with r >= 0"
            )
        circles.append((cx, cy, r))
    if rectangle is not None:
        from scipy.spatial import ConvexHull

        hx, hy, off = (float(v) for v in rectangle)
        corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        body = corners * [hx, hy] - [off, 0.0]  # the corners of −R
        summed = []
        for v in polygons:
            pts = (v[:, None, :] + body[None]).reshape(-1, 2)
            summed.append(pts[ConvexHull(pts).vertices])  # counter-clockwise in 2-D
        for cx, cy, r in circles:
            summed.append(np.array([cx - off, cy]) + corners * [hx + r, hy + r])
        polygons, circles = summed, []
    return circles, [_piece_rows(v, bevel) for v in polygons]


def obstacle_constraints(
    system,
    xs,
    cover: BodyDiscs,
    discs: Sequence,
    pieces: Sequence,
    *,
    margin: float,
    sharpness: float,
    bounds: tuple[float, float, float, float] | None,
) -> list[tuple[ca.SX, float, float]]:
    """The distance constraints of the module's docstring at K nodes, ``lo ≤ expr ≤ hi``.

    Args:
        system: the model (its position, heading indices).
        xs: ``(n, K)`` CasADi node states (one column per node).
        cover: the robot's discs.
        discs: ``(cx, cy, r)`` per disc obstacle, numbers or CasADi scalars.
        pieces: ``(V, 3)`` rows (n_x, n_y, b) per convex piece, numpy or CasADi.
        margin: added to the cover radius [m].
        sharpness: β [1/m] of the conservative smooth max.
        bounds: workspace ``(xmin, ymin, xmax, ymax)`` or None.

    Returns:
        ``[(expr (1, K), lo, hi), ...]``: for every disc obstacle, then every piece, then
        the workspace's x and y, one group per cover disc; |c − c_o|² − (r + ρ)² ≥ 0 for
        discs, LSE_β(z) − log(V)/β ≥ ρ for pieces, c ∈ [min + ρ, max − ρ] for bounds.
    """
    k = xs.shape[1]
    ix, iy = system.config_indices[:2]
    pos = xs[[ix, iy], :]
    if cover.turns and system.heading_index is not None:
        th = xs[system.heading_index, :]
        direction = ca.vertcat(ca.cos(th), ca.sin(th))
    else:
        direction = ca.repmat(ca.DM([1.0, 0.0]), 1, k)
    rho = cover.radius + float(margin)
    beta = float(sharpness)
    centres = [pos + float(o) * direction for o in cover.offsets]
    rows: list[tuple[ca.SX, float, float]] = []
    for cx, cy, r in discs:
        for c in centres:
            gap = (c[0, :] - cx) ** 2 + (c[1, :] - cy) ** 2 - (r + rho) ** 2
            rows.append((gap, 0.0, math.inf))
    for piece in pieces:
        piece = piece if isinstance(piece, ca.SX | ca.MX) else ca.DM(np.asarray(piece, float))
        v = piece.shape[0]
        for c in centres:
            z = ca.mtimes(piece[:, :2], c) - ca.repmat(piece[:, 2], 1, k)  # (V, K)
            top = z[0, :]
            for e in range(1, v):
                top = ca.fmax(top, z[e, :])
            soft = top + ca.log(ca.sum1(ca.exp(beta * (z - ca.repmat(top, v, 1))))) / beta
            rows.append((soft - math.log(v) / beta, rho, math.inf))
    if bounds is not None:
        xmin, ymin, xmax, ymax = bounds
        for c in centres:
            rows.append((c[0, :], xmin + rho, xmax - rho))
            rows.append((c[1, :], ymin + rho, ymax - rho))
    return rows


class TrajectoryOptimizer:
    """Minimum-time or minimum-effort trajectories x0 → x1 among obstacles, built once.

    Args:
        system: the simplified model.
        intervals: N ≥ 1.
        objective: "time" (T free within ``duration``) or "effort".
        duration: T [s] fixed, ``(T_min, T_max)``, or None for (0.1, 200) s.
        obstacles: Box, Polygon and Disc obstacles or ``(cx, cy, r)`` discs; their data
            are parameters (:meth:`solve` may move them, keeping the layout).
        cover: the robot's discs (:class:`BodyDiscs`); default one point (radius 0).
        margin: added to the cover radius [m].
        bounds: workspace ``(xmin, ymin, xmax, ymax)`` the discs must stay inside, or None.
        substeps: RK4 substeps per interval.
        regularization: w_u, the effort weight added to minimum time.
        smoothness: w_Δ, the weight of action differences.
        sharpness: β [1/m] of the smooth max for polygons.
        tolerance, max_iter: ipopt's ``tol`` and ``max_iter``.
        ipopt_options: more ``ipopt.*`` options for both solvers.

    Attributes:
        build_time: seconds spent building the program and its two ipopt instances
            (cold: default barrier start; warm: ``warm_start_init_point`` with small
            μ and bound pushes).
        solves: number of solves so far.
    """

    def __init__(
        self,
        system,
        intervals: int = 100,
        *,
        objective: str = "time",
        duration: float | tuple[float, float] | None = None,
        obstacles: Sequence = (),
        cover: BodyDiscs | None = None,
        margin: float = 0.05,
        bounds: tuple[float, float, float, float] | None = None,
        substeps: int = 2,
        regularization: float = 1e-2,
        smoothness: float = 1e-2,
        sharpness: float = 20.0,
        tolerance: float = 1e-6,
        max_iter: int = 1000,
        ipopt_options: dict | None = None,
    ):
        t0 = time.perf_counter()
        if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 1:
            raise ConfigError(f"intervals={intervals!r} is invalid; choose an integer N >= 1")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ConfigError(f"substeps={substeps!r} is invalid; choose an integer >= 1")
        if objective not in OBJECTIVES:
            raise ConfigError(f"objective={objective!r} is unknown; choose one of {OBJECTIVES}")
        for name, value in (("regularization", regularization), ("smoothness", smoothness)):
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name}={value!r} is invalid; choose a weight >= 0")
        if not (math.isfinite(sharpness) and sharpness > 0):
            raise ConfigError(f"sharpness={sharpness!r} is invalid; choose β > 0 [1/m]")
        self.system = system
        self.n, self.m = system.state_dim, system.action_dim
        self.intervals, self.substeps, self.objective = intervals, substeps, objective
        self.time_bounds = _time_bounds(duration)
        self.cover = cover if cover is not None else BodyDiscs(np.zeros(1), 0.0, False)
        self.margin = float(margin)
        self.bounds = None if bounds is None else tuple(float(b) for b in bounds)
        self.sharpness = float(sharpness)
        self.tolerance = float(tolerance)
        self.accept = max(1e-6, 100.0 * self.tolerance)
        self._discs, self._pieces = obstacle_data(obstacles)
        self._angle_mask = np.zeros(self.n, dtype=bool)
        self._angle_mask[list(system.angle_indices)] = True
        lo_u, hi_u = system.action_lower, system.action_upper
        scale = np.maximum(np.abs(lo_u), np.abs(hi_u))
        self._u_scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        self._u_mid = np.where(np.isfinite(lo_u) & np.isfinite(hi_u), 0.5 * (lo_u + hi_u), 0.0)
        self._build(float(regularization), float(smoothness))
        base = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "error_on_fail": False,
            "ipopt.tol": self.tolerance,
            "ipopt.max_iter": int(max_iter),
        }
        base |= {f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()}
        warm = base | {
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-4,
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_slack_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
        }
        self._cold = ca.nlpsol("trajopt_cold", "ipopt", self._nlp, base)
        self._warm = ca.nlpsol("trajopt_warm", "ipopt", self._nlp, warm)
        self.solves = 0
        self.build_time = time.perf_counter() - t0

    @classmethod
    def from_scenario(cls, scenario, intervals: int = 100, **params) -> TrajectoryOptimizer:
        """An optimiser with the scenario's obstacles, robot cover and workspace bounds."""
        params.setdefault("obstacles", scenario.workspace.obstacles)
        params.setdefault("cover", body_discs(scenario))
        params.setdefault("bounds", scenario.workspace.bounds)
        return cls(scenario.system, intervals, **params)

    # ------------------------------------------------------------------ building

    def _build(self, w_u: float, w_d: float) -> None:
        sys_, n, m, big_n = self.system, self.n, self.m, self.intervals
        step = sys_.rk4_casadi(self.substeps)

        xs = ca.SX.sym("X", n, big_n + 1)
        us = ca.SX.sym("U", m, big_n)
        t_total = ca.SX.sym("T")
        n_par = 2 * n + 3 * len(self._discs) + sum(3 * len(p) for p in self._pieces)
        par = ca.SX.sym("p", n_par)
        x0, x1 = par[:n], par[n : 2 * n]
        hk = t_total / big_n
        nxt = step.map(big_n)(xs[:, :-1], us, ca.repmat(hk, 1, big_n))
        g = [ca.vec(xs[:, 1:] - nxt), xs[:, 0] - x0]
        lbg = [np.zeros(n * big_n), np.zeros(n)]
        ubg = [np.zeros(n * big_n), np.zeros(n)]
        diff = xs[:, -1] - x1
        self._end_rows = len(np.concatenate(lbg))
        for i in range(n):
            if self._angle_mask[i]:
                g += [ca.sin(diff[i]), ca.cos(diff[i])]
                lbg += [np.zeros(1), np.zeros(1)]
                ubg += [np.zeros(1), np.full(1, np.inf)]
            else:
                g.append(diff[i])
                lbg.append(np.zeros(1))
                ubg.append(np.zeros(1))
        self._obstacle_rows = len(np.concatenate(lbg))
        self._add_obstacles(xs, par, g, lbg, ubg)

        scaled = us / ca.repmat(ca.DM(self._u_scale), 1, big_n)
        effort = hk * ca.sumsqr(scaled)
        cost = (t_total + w_u * effort) if self.objective == "time" else effort
        if big_n > 1 and w_d > 0:
            cost += w_d * ca.sumsqr(scaled[:, 1:] - scaled[:, :-1])
        w = ca.vertcat(ca.vec(xs), ca.vec(us), t_total)
        self._nlp = {"x": w, "p": par, "f": cost, "g": ca.vertcat(*g)}
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        self._cost = ca.Function("cost", [w, par], [cost])

        lo_x = np.where(self._angle_mask, -np.inf, sys_.state_lower)
        hi_x = np.where(self._angle_mask, np.inf, sys_.state_upper)
        self._lo_x, self._hi_x = lo_x, hi_x
        self._lbx = np.concatenate(
            [np.tile(lo_x, big_n + 1), np.tile(sys_.action_lower, big_n), [self.time_bounds[0]]]
        )
        self._ubx = np.concatenate(
            [np.tile(hi_x, big_n + 1), np.tile(sys_.action_upper, big_n), [self.time_bounds[1]]]
        )

    def _add_obstacles(self, xs, par, g, lbg, ubg) -> None:
        off = 2 * self.n
        discs = []
        for _ in self._discs:
            discs.append((par[off], par[off + 1], par[off + 2]))
            off += 3
        pieces = []
        for piece in self._pieces:
            v = len(piece)
            pieces.append(ca.reshape(par[off : off + 3 * v], 3, v).T)  # (V, 3): n_x, n_y, b
            off += 3 * v
        rows = obstacle_constraints(
            self.system,
            xs[:, 1:],  # nodes 1..N
            self.cover,
            discs,
            pieces,
            margin=self.margin,
            sharpness=self.sharpness,
            bounds=self.bounds,
        )
        for expr, lo, hi in rows:
            g.append(ca.vec(expr))
            lbg.append(np.full(self.intervals, lo))
            ubg.append(np.full(self.intervals, hi))

    def _parameters(self, x0: np.ndarray, x1: np.ndarray, obstacles) -> np.ndarray:
        discs, pieces = (
            (self._discs, self._pieces) if obstacles is None else obstacle_data(obstacles)
        )
        if len(discs) != len(self._discs) or [len(p) for p in pieces] != [
            len(p) for p in self._pieces
        ]:
            raise ConfigError(
                "obstacles must keep the layout the optimiser was built with (same number of "
                "discs and polygon pieces with the same vertex counts); build a new optimiser"
            )
        parts = [x0, x1, np.asarray(discs, dtype=float).ravel()]
        parts += [p.ravel() for p in pieces]  # (V, 3) row-major = the column-major (3, V)
        return np.concatenate(parts)

    # ------------------------------------------------------------------- solving

    def solve(
        self,
        x0: ArrayLike,
        x1: ArrayLike,
        warm_start=None,
        *,
        tolerance: ArrayLike | None = None,
        obstacles: Sequence | None = None,
        duration: float | tuple[float, float] | None = None,
    ) -> TrajoptResult:
        """Optimise a trajectory from ``x0`` ``(n,)`` to ``x1`` ``(n,)``; never raises for a
        failed solve (the status says why).

        Args:
            warm_start: a previous :class:`TrajoptResult` of this optimiser (primal and
                dual, bent to the new ends), anything with ``states``, ``actions`` and
                ``durations`` (a planner's Solution; resampled to N intervals and bent),
                a :class:`Trajectory`, or None (a cold start: the straight line, the
                heading along it, T = 1.5 × the distance, and the actions that best fit
                that line under f).
            tolerance: ``(n,)`` or scalar goal tolerance on |x_N − x1| (angles < π/2;
                ≥ π/2 or inf frees the component); default 0 (exact).
            obstacles: new obstacle data with the built layout.
            duration: T or (T_min, T_max) for this solve.
        """
        x0, x1 = self._state(x0, "x0"), self._state(x1, "x1")
        p = self._parameters(x0, x1, obstacles)
        lbx, ubx = self._lbx.copy(), self._ubx.copy()
        lo_t, hi_t = self.time_bounds if duration is None else _time_bounds(duration)
        lbx[-1], ubx[-1] = lo_t, hi_t
        lbg, ubg = self._lbg.copy(), self._ubg.copy()
        self._goal_rows(lbg, ubg, tolerance)
        w0, lam_x, lam_g, warm = self._guess(x0, x1, warm_start, lo_t, hi_t)
        solver = self._warm if warm else self._cold
        t0 = time.perf_counter()
        try:
            sol = solver(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, lam_x0=lam_x, lam_g0=lam_g)
        except RuntimeError as exc:
            return self._failure(x0, f"solver-error: {str(exc).splitlines()[0]}", warm)
        elapsed = time.perf_counter() - t0
        self.solves += 1
        stats = solver.stats()
        w = np.asarray(sol["x"]).ravel()
        gv = np.asarray(sol["g"]).ravel()
        viol = max(
            float(np.max(np.maximum(lbg - gv, gv - ubg), initial=0.0)),
            float(np.max(np.maximum(lbx - w, w - ubx), initial=0.0)),
        )
        finite = bool(np.isfinite(w).all())
        ok = bool(stats.get("success", False)) and finite and viol <= self.accept
        states, actions, t = self._unpack(w)
        return TrajoptResult(
            success=ok,
            status=str(stats.get("return_status", "unknown")),
            states=self.system.wrap(states) if finite else states,
            actions=actions,
            durations=np.full(self.intervals, t / self.intervals),
            cost=float(sol["f"]) if ok else math.inf,
            solve_time=elapsed,
            iterations=int(stats.get("iter_count", 0)),
            violation=viol,
            warm=warm,
            raw=(w, np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()),
        )

    def _goal_rows(self, lbg: np.ndarray, ubg: np.ndarray, tolerance) -> None:
        tol = np.zeros(self.n) if tolerance is None else np.asarray(tolerance, dtype=float)
        tol = np.broadcast_to(tol, (self.n,))
        if np.isnan(tol).any() or (tol < 0).any():
            raise ConfigError(f"tolerance={tolerance!r} is invalid; give values >= 0")
        row = self._end_rows
        for i in range(self.n):
            if self._angle_mask[i]:
                s = 1.0 if tol[i] >= math.pi / 2 else math.sin(tol[i])
                lbg[row], ubg[row] = -s, s
                lbg[row + 1] = -1.0 if tol[i] >= math.pi / 2 else 0.0
                row += 2
            else:
                lbg[row], ubg[row] = -tol[i], tol[i]
                row += 1

    def _state(self, x: ArrayLike, what: str) -> np.ndarray:
        return state_vector(self.system, x, what)

    def _unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        return unpack(w, self.n, self.m, self.intervals)

    def _guess(self, x0, x1, warm_start, lo_t, hi_t):
        big_n = self.intervals
        s = np.linspace(0.0, 1.0, big_n + 1)[:, None]
        lam_x, lam_g = np.zeros(len(self._lbx)), np.zeros(len(self._lbg))
        raw = getattr(warm_start, "raw", None)
        warm = warm_start is not None
        if (
            isinstance(warm_start, TrajoptResult)
            and raw is not None
            and len(raw[0]) == len(self._lbx)
        ):
            w, lam_x, lam_g = (a.copy() for a in raw)
            states, actions, t = self._unpack(w)
            states = np.array(states)
        elif warm_start is not None:
            states, actions, t = self._resample(warm_start)
        else:
            states = (1 - s) * x0 + s * x1
            h = self.system.heading_index
            i, j = self.system.config_indices[:2]
            dist = float(np.hypot(*(x1[[i, j]] - x0[[i, j]])))
            if h is not None and dist > 0:
                states[:, h] = math.atan2(x1[j] - x0[j], x1[i] - x0[i])
            t = max(1.5 * dist, 1.0)
            actions = self._inverse_actions(states, t / big_n)
        ang = self._angle_mask
        states[:, ang] = np.unwrap(states[:, ang], axis=0)
        d0, d1 = x0 - states[0], x1 - states[-1]
        d0[ang], d1[ang] = wrap_angle(d0[ang]), wrap_angle(d1[ang])
        states = states + (1.0 - s) * d0 + s * d1
        states = np.clip(states, self._lo_x, self._hi_x)
        actions = np.clip(actions, self.system.action_lower, self.system.action_upper)
        t = float(np.clip(t, lo_t, hi_t))
        return np.concatenate([states.ravel(), actions.ravel(), [t]]), lam_x, lam_g, warm

    def _inverse_actions(self, states: np.ndarray, h: float) -> np.ndarray:
        """Actions ``(N, m)`` that best reproduce the finite differences of ``states``
        under f (Gauss–Newton on ‖f(x_k, u) − Δx_k / h‖², within the bounds): a cold
        guess whose dynamics are not degenerate (a car at zero speed cannot turn)."""
        sys_ = self.system
        x = states[:-1]
        target = np.diff(states, axis=0)
        ang = self._angle_mask
        target[:, ang] = wrap_angle(target[:, ang])
        target /= h
        u = np.tile(self._u_mid, (len(x), 1))
        for _ in range(5):
            r = sys_.f(x, u) - target
            _, b = sys_.jacobians(x, u)
            step = (np.linalg.pinv(b) @ r[..., None])[..., 0]
            u = np.clip(u - step, sys_.action_lower, sys_.action_upper)
        return u

    def _resample(self, warm) -> tuple[np.ndarray, np.ndarray, float]:
        """A trajectory-like object's states and actions at N equal intervals."""
        if isinstance(warm, Trajectory):
            times, states, actions = warm.times, warm.states, warm.actions
        else:
            try:
                states = np.asarray(warm.states, dtype=float)
                actions = np.asarray(warm.actions, dtype=float)
                durations = np.asarray(warm.durations, dtype=float)
            except AttributeError:
                raise ConfigError(
                    "warm_start must be a TrajoptResult, a Trajectory or have states, actions "
                    "and durations (a planner's Solution)"
                ) from None
            times = np.r_[0.0, np.cumsum(durations)]
        if states.ndim != 2 or states.shape[1] != self.n or len(states) < 2:
            raise ConfigError(f"warm_start states must be (K+1, {self.n}) with K >= 1")
        traj = Trajectory(
            times - times[0], states, actions.reshape(len(states) - 1, self.m),
            tuple(self.system.angle_indices),
        )  # fmt: skip
        total = max(traj.duration, 1e-3)
        node_t = np.linspace(0.0, total, self.intervals + 1)
        unwrapped = traj._unwrapped
        out = np.stack([np.interp(node_t, traj.times, unwrapped[:, c]) for c in range(self.n)], -1)
        mid = 0.5 * (node_t[1:] + node_t[:-1])
        return out, traj.action_at(mid), total

    def _failure(self, x0: np.ndarray, status: str, warm: bool) -> TrajoptResult:
        big_n = self.intervals
        return TrajoptResult(
            success=False,
            status=status,
            states=np.tile(x0, (big_n + 1, 1)),
            actions=np.zeros((big_n, self.m)),
            durations=np.zeros(big_n),
            cost=math.inf,
            solve_time=0.0,
            iterations=0,
            violation=math.inf,
            warm=warm,
        )


def _time_bounds(duration) -> tuple[float, float]:
    if duration is None:
        return 0.1, 200.0
    if isinstance(duration, int | float) and not isinstance(duration, bool):
        lo = hi = float(duration)
    else:
        try:
            lo, hi = (float(v) for v in duration)
        except (TypeError, ValueError):
            lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
        raise ConfigError(
            f"duration={duration!r} is invalid; give T > 0 [s], (T_min, T_max) with "
            "0 < T_min <= T_max, or None"
        )
    return lo, hi
