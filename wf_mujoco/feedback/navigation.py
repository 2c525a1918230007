"""Continuous navigation functions in polygonal workspaces (Section III-A, Fig. 12).

The optimal navigation function of a point (or disc) robot with ẋ = u, ‖u‖ = 1 is the
Euclidean cost-to-go G* (eq. (8) in continuous time): the length of the shortest
collision-free path to the goal. :class:`ExactCostToGo` computes it through the
visibility graph, :class:`FastMarchingCostToGo` approximates it on a grid (the eikonal
equation ‖∇G‖ = 1 solved by fast marching). :class:`NavigationFunctionPlan` turns either
into feedback: move down the gradient, ẋ = −speed ∇G/‖∇G‖.

A disc robot of radius r is a point among obstacles grown by r (shapely ``buffer``). The
round corners are polygons whose edges are tangent *outside* the true circle (the buffer
distance is r / cos(π / 4q) for q segments per quarter circle), so free paths of the
polygonal model keep at least r of clearance.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import shapely
import skfmm
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.geometry import Workspace
from wf_mujoco.geometry.base import grid_axis_cells

__all__ = [
    "CostToGo",
    "ExactCostToGo",
    "FastMarchingCostToGo",
    "NavigationFunctionPlan",
    "free_region",
    "integral_curves",
]

_QUAD_SEGS = 4
# Relative slack (of the workspace size) that keeps segments lying along the boundary,
# and points rounded off it, inside the closed free region.
_EPS = 1e-9


def free_region(workspace: Workspace, radius: float = 0.0) -> shapely.Geometry:
    """The free configurations of a disc robot of ``radius`` [m]: bounds shrunk by the
    radius, minus the obstacles grown by it (tangent polygons, see the module docstring)."""
    if radius < 0:
        raise ConfigError(f"radius must be >= 0 metres; got {radius}")
    xmin, ymin, xmax, ymax = workspace.bounds
    if 2 * radius >= min(xmax - xmin, ymax - ymin):
        raise ConfigError(f"a disc of radius {radius} m does not fit in the workspace")
    region = shapely.box(xmin + radius, ymin + radius, xmax - radius, ymax - radius)
    if workspace.obstacles:
        obstacles = shapely.union_all([o.shapely for o in workspace.obstacles])
        if radius > 0:
            grow = radius / np.cos(np.pi / (4 * _QUAD_SEGS))
            obstacles = obstacles.buffer(grow, quad_segs=_QUAD_SEGS)
        region = region.difference(obstacles)
    return shapely.normalize(region)


class CostToGo(ABC):
    """A cost-to-go G : R² → [0, ∞] [m] to a goal point, and its gradient.

    Attributes:
        workspace: the original workspace.
        goal: ``(2,)`` goal position [m].
        radius: robot radius [m]; the free region is :func:`free_region`.
        free: the closed free region (shapely).
    """

    def __init__(self, workspace: Workspace, goal_xy, radius: float = 0.0) -> None:
        self.workspace = workspace
        self.radius = float(radius)
        self.goal = np.asarray(goal_xy, dtype=float).reshape(2)
        self.free = free_region(workspace, self.radius)
        xmin, ymin, xmax, ymax = workspace.bounds
        self._eps = _EPS * max(xmax - xmin, ymax - ymin)
        self._free_closed = self.free.buffer(self._eps, join_style="mitre")
        shapely.prepare(self.free)
        shapely.prepare(self._free_closed)
        if not self.in_domain(self.goal[None])[0]:
            raise ConfigError(
                f"goal {tuple(self.goal)} is not free for a disc of radius {radius} m; "
                "move the goal or lower the radius"
            )

    def is_free(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 2)`` lie in the open free region (touching collides)."""
        p = np.asarray(points, dtype=float)
        return shapely.contains_xy(self.free, p[..., 0], p[..., 1])

    def in_domain(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 2)`` lie in the closed free region (up to rounding)."""
        p = np.asarray(points, dtype=float)
        return shapely.intersects_xy(self._free_closed, p[..., 0], p[..., 1])

    def integral_curves(self, starts: np.ndarray, **kwargs) -> tuple[np.ndarray, np.ndarray]:
        """:func:`integral_curves` of this G from ``starts`` ``(N, 2)`` (same keywords)."""
        return integral_curves(self, starts, **kwargs)

    @abstractmethod
    def __call__(self, points: np.ndarray) -> np.ndarray:
        """G at points ``(N, 2)`` → ``(N,)`` [m]; ∞ outside the free region or unreachable."""

    @abstractmethod
    def gradient(self, points: np.ndarray) -> np.ndarray:
        """∇G at points ``(N, 2)`` → ``(N, 2)``; 0 at the goal, NaN where G is ∞."""


class ExactCostToGo(CostToGo):
    """Euclidean shortest-path cost-to-go through the visibility graph (Fig. 12(b)).

    G(x) = min over nodes v visible from x of |x − v| + d(v), with the goal itself a node
    (d = 0) and the other nodes the reflex vertices of the free region (the only places a
    shortest path bends); d(v) is Dijkstra's distance from v to the goal over the
    visibility graph. Visibility: the segment is covered by the closed free region.

    Args:
        workspace: bounds and obstacles.
        goal_xy: ``(2,)`` goal [m], free.
        radius: disc robot radius [m]; 0 for a point robot.
    """

    def __init__(self, workspace: Workspace, goal_xy, radius: float = 0.0) -> None:
        super().__init__(workspace, goal_xy, radius)
        self.nodes = np.vstack([self.goal[None], _reflex_vertices(self.free)])  # (V, 2)
        v = len(self.nodes)
        i, j = np.triu_indices(v, 1)
        seen = self.visible(self.nodes[i], self.nodes[j])
        n = np.linalg.norm(self.nodes[i] - self.nodes[j], axis=1)
        i, j, n = i[seen], j[seen], n[seen]
        graph = csr_array((np.r_[n, n], (np.r_[i, j], np.r_[j, i])), shape=(v, v))
        self.node_cost = dijkstra(graph, indices=0)  # d(v), (V,)

    def visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether segments ``a → b`` (both ``(N, 2)``) stay in the closed free region."""
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return shapely.covered_by(lines, self._free_closed)

    def _best_node(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """G ``(N,)`` and the index ``(N,)`` of the node the shortest path heads to (−1: none).

        Candidates |x − v| + d(v) are tried in increasing order, each point stopping at
        its first visible one, so most points test a few segments instead of V.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        dist = np.linalg.norm(p[:, None, :] - self.nodes[None], axis=-1)  # (N, V)
        cand = dist + self.node_cost[None]
        # A point on a node heads to the next node along (the goal's own G is 0 anyway).
        cand[dist <= self._eps] = np.inf
        cand[:, 0] = dist[:, 0]
        order = np.argsort(cand, axis=1)
        g = np.full(len(p), np.inf)
        best = np.full(len(p), -1)
        todo = np.flatnonzero(self.in_domain(p))
        for k in range(self.nodes.shape[0]):
            if not len(todo):
                break
            node = order[todo, k]
            c = cand[todo, node]
            finite = np.isfinite(c)
            todo, node, c = todo[finite], node[finite], c[finite]
            ok = self.visible(p[todo], self.nodes[node])
            g[todo[ok]], best[todo[ok]] = c[ok], node[ok]
            todo = todo[~ok]
        return g, best

    def __call__(self, points: np.ndarray) -> np.ndarray:
        return self._best_node(points)[0]

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """The unit vector from the node the shortest path heads to, ``(N, 2)`` (exact)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        g, best = self._best_node(p)
        d = p - self.nodes[np.maximum(best, 0)]
        n = np.linalg.norm(d, axis=1, keepdims=True)
        grad = np.divide(d, n, out=np.zeros_like(d), where=n > 0)
        grad[~np.isfinite(g)] = np.nan
        return grad


def _reflex_vertices(region: shapely.Geometry) -> np.ndarray:
    """Vertices ``(K, 2)`` where the free region's interior angle exceeds π."""
    out = []
    for poly in shapely.get_parts(region):
        poly = shapely.geometry.polygon.orient(poly, 1.0)  # free side on the left
        for ring in (poly.exterior, *poly.interiors):
            v = np.asarray(ring.coords)[:-1]
            e_in = v - np.roll(v, 1, axis=0)
            e_out = np.roll(v, -1, axis=0) - v
            cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
            out.append(v[cross < 0])
    return np.concatenate(out) if out else np.empty((0, 2))


class FastMarchingCostToGo(CostToGo):
    """Cost-to-go by fast marching (``skfmm.distance``) on a grid with obstacles masked.

    Cells (side ``resolution`` [m]) are free when their centre is in the free region; the
    zero level set is a circle of one cell around the goal, whose radius is added back.
    Evaluation: bilinear interpolation between cell centres over the finite corners;
    gradient: central differences of that interpolant (one-sided next to obstacles).

    Args:
        workspace: bounds and obstacles.
        goal_xy: ``(2,)`` goal [m], free.
        resolution: cell side [m], > 0.
        radius: disc robot radius [m].
    """

    def __init__(
        self, workspace: Workspace, goal_xy, resolution: float, radius: float = 0.0
    ) -> None:
        super().__init__(workspace, goal_xy, radius)
        grid_axis_cells(workspace.bounds, float(resolution))
        self.resolution = h = float(resolution)
        xmin, ymin, xmax, ymax = workspace.bounds
        self.xs = np.arange(xmin + h / 2, xmax, h)
        self.ys = np.arange(ymin + h / 2, ymax, h)
        gx, gy = np.meshgrid(self.xs, self.ys, indexing="ij")  # (nx, ny)
        blocked = ~shapely.contains_xy(self.free, gx, gy)
        r0 = h
        phi0 = np.hypot(gx - self.goal[0], gy - self.goal[1]) - r0
        blocked &= phi0 > 0  # keep the goal's own cells
        d = skfmm.distance(np.ma.MaskedArray(phi0, blocked), dx=h)
        self.grid = np.ma.filled(d, np.inf) + r0  # (nx, ny); ∞ on obstacles and unreachable

    def __call__(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        g = self._interpolate(p)
        g[~self.in_domain(p)] = np.inf
        return g

    def _interpolate(self, p: np.ndarray) -> np.ndarray:
        h = self.resolution
        fx = np.clip((p[:, 0] - self.xs[0]) / h, 0.0, len(self.xs) - 1.0)
        fy = np.clip((p[:, 1] - self.ys[0]) / h, 0.0, len(self.ys) - 1.0)
        i = np.minimum(fx.astype(int), len(self.xs) - 2).clip(0)
        j = np.minimum(fy.astype(int), len(self.ys) - 2).clip(0)
        tx, ty = fx - i, fy - j
        num, den = np.zeros(len(p)), np.zeros(len(p))
        for di, dj, w in ((0, 0, (1 - tx) * (1 - ty)), (1, 0, tx * (1 - ty)),
                          (0, 1, (1 - tx) * ty), (1, 1, tx * ty)):  # fmt: skip
            v = self.grid[
                np.minimum(i + di, len(self.xs) - 1), np.minimum(j + dj, len(self.ys) - 1)
            ]
            ok = np.isfinite(v)
            num += np.where(ok, w * np.where(ok, v, 0.0), 0.0)
            den += np.where(ok, w, 0.0)
        out = np.full(len(p), np.inf)
        has = den > 1e-12
        out[has] = num[has] / den[has]
        return out

    def gradient(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        g0 = self(p)
        s = 0.5 * self.resolution
        grad = np.empty_like(p)
        for k in (0, 1):
            e = np.zeros(2)
            e[k] = s
            gp, gm = self(p + e), self(p - e)
            fin_p, fin_m = np.isfinite(gp), np.isfinite(gm)
            both = fin_p & fin_m
            gp0, gm0, g00 = (np.where(np.isfinite(a), a, 0.0) for a in (gp, gm, g0))
            one_sided = np.where(fin_p, gp0 - g00, g00 - gm0) / s
            central = (gp0 - gm0) / (2 * s)
            grad[:, k] = np.where(both, central, np.where(fin_p | fin_m, one_sided, np.nan))
        grad[~np.isfinite(g0)] = np.nan
        return grad


def _field(cost_to_go: CostToGo, p: np.ndarray) -> np.ndarray:
    """Unit descent directions −∇G/‖∇G‖ ``(N, 2)``; 0 where ∇G is 0 or undefined."""
    grad = cost_to_go.gradient(p)
    n = np.linalg.norm(grad, axis=1, keepdims=True)
    ok = np.isfinite(n) & (n > 1e-12)
    return np.where(ok, -grad / np.where(ok, n, 1.0), 0.0)


def _is_planar_point_mass(system) -> bool:
    """A mass pushed freely in the plane, x = (q1, q2, v1, v2) (not the thruster lander)."""
    return {"point-mass", "planar"} <= system.tags and "thrusters" not in system.tags


class NavigationFunctionPlan(Plan):
    """Feedback down a navigation function: ẋ = −speed ∇G/‖∇G‖ (Fig. 12).

    The desired velocity v* = −speed ∇G/‖∇G‖ at the state's position becomes:

    - no system, or a state of 2 components: the action v* itself ``(B, 2)``;
    - the double integrator (state (q, v)): a = gain (v* − v), clipped to its bounds;
    - a car-like system (``wheelbase``, heading θ): pure pursuit of the point
      ``lookahead`` ahead along v*: κ = 2 sin α / ℓ with α the heading error, actions
      (speed, atan(L κ)) clipped to its bounds.

    Speed falls linearly to 0 within ``slow_radius`` of the goal (cost-to-go below it).
    When the heading error exceeds π/2, cars steer fully toward v* (pure pursuit's
    curvature 2 sin α / ℓ would vanish as α → π and drive them away).

    A goal pose with a heading (cars): give ``goal_heading`` and ``approach`` > 0, and
    build G toward the pre-goal point ``p_pre = goal − approach (cos, sin)(heading)``.
    Inside the approach corridor (within ℓ of the segment p_pre → goal, not behind
    p_pre by more than ℓ) the car pursues the point ℓ ahead on the goal line instead,
    so it arrives facing the goal heading; elsewhere it descends G at full speed.

    Args:
        cost_to_go: G, e.g. :class:`ExactCostToGo`.
        system: the simplified model, or None for a 2-D point ẋ = u.
        speed: cruise speed [m/s].
        gain: velocity-tracking gain of the double integrator [1/s].
        lookahead: ℓ [m] for cars.
        slow_radius: [m]; 0 keeps full speed up to the goal.
        goal_heading: the goal's heading [rad] for cars, or None.
        approach: length [m] of the straight final approach along ``goal_heading``.
    """

    name = "navigation-function"

    def __init__(
        self,
        cost_to_go: CostToGo,
        system=None,
        speed: float = 1.0,
        *,
        gain: float = 2.0,
        lookahead: float = 1.0,
        slow_radius: float = 0.0,
        goal_heading: float | None = None,
        approach: float = 0.0,
    ) -> None:
        if not (speed > 0 and gain > 0 and lookahead > 0 and slow_radius >= 0 and approach >= 0):
            raise ConfigError(
                "speed, gain and lookahead must be > 0, slow_radius and approach >= 0"
            )
        self.cost_to_go = cost_to_go
        self.approach = float(approach) if goal_heading is not None else 0.0
        if self.approach > 0:
            self.goal_direction = np.array([np.cos(goal_heading), np.sin(goal_heading)])
            self.pre_goal = np.asarray(cost_to_go.goal, dtype=float)
            self.goal = self.pre_goal + self.approach * self.goal_direction
        self.system = system
        self.speed, self.gain = float(speed), float(gain)
        self.lookahead, self.slow_radius = float(lookahead), float(slow_radius)
        self.reference = None
        if system is None:
            self._kind = "point"
        elif _is_planar_point_mass(system):
            self._kind = "double-integrator"
        elif hasattr(system, "wheelbase") and system.heading_index is not None:
            self._kind = "car"
        elif system.state_dim == 2 and system.action_dim == 2:
            self._kind = "point"
        else:
            raise ConfigError(
                f"NavigationFunctionPlan has no law for system {system.name!r}; use a 2-D "
                "point, the 2-D double integrator or a car-like system"
            )

    def desired_velocity(self, positions: np.ndarray) -> np.ndarray:
        """v* ``(B, 2)`` [m/s] at positions ``(B, 2)``."""
        v = self.speed * _field(self.cost_to_go, positions)
        if self.slow_radius > 0 and self.approach == 0:  # else slow on the goal line
            g = self.cost_to_go(positions)
            v *= np.clip(np.nan_to_num(g, posinf=0.0) / self.slow_radius, 0.0, 1.0)[:, None]
        return v

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        idx = [0, 1] if self.system is None else list(self.system.config_indices[:2])
        v_star = self.desired_velocity(eta[:, idx])
        if self._kind == "point":
            return v_star if self.system is None else self.system.clip_action(v_star)
        if self._kind == "double-integrator":
            return self.system.clip_action(self.gain * (v_star - eta[:, 2:4]))
        if self.approach > 0:
            v_star = self._approach_velocity(eta[:, idx], v_star)
        sys_ = self.system
        theta = eta[:, sys_.heading_index]
        alpha = wrap_angle(np.arctan2(v_star[:, 1], v_star[:, 0]) - theta)
        kappa = 2.0 * np.sin(alpha) / self.lookahead
        kappa_max = np.tan(sys_.phi_max) / sys_.wheelbase
        kappa = np.where(np.abs(alpha) > np.pi / 2, np.sign(alpha) * kappa_max, kappa)
        speed = np.linalg.norm(v_star, axis=1)
        u = np.stack([speed, np.arctan(sys_.wheelbase * kappa)], -1)
        return np.clip(u, sys_.action_lower, sys_.action_upper)

    def _approach_velocity(self, p: np.ndarray, v_star: np.ndarray) -> np.ndarray:
        """Inside the approach corridor, pursue the goal line instead of descending G."""
        rel = p - self.pre_goal
        along = rel @ self.goal_direction
        lateral = np.abs(rel[:, 0] * self.goal_direction[1] - rel[:, 1] * self.goal_direction[0])
        inside = (along >= -self.lookahead) & (along <= self.approach) & (lateral <= self.lookahead)
        target = self.pre_goal + (along + self.lookahead)[:, None] * self.goal_direction
        to_target = target - p
        direction = to_target / np.linalg.norm(to_target, axis=1, keepdims=True)
        dist = np.linalg.norm(self.goal - p, axis=1)
        slow = np.clip(dist / self.slow_radius, 0.0, 1.0) if self.slow_radius > 0 else 1.0
        line = self.speed * np.reshape(slow, (-1, 1)) * direction
        return np.where(inside[:, None], line, v_star)


def integral_curves(
    cost_to_go: CostToGo,
    starts: np.ndarray,
    *,
    step: float = 0.02,
    max_steps: int = 5000,
    goal_tolerance: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Euler integral curves of ẋ = −∇G/‖∇G‖ from ``starts`` ``(N, 2)``, batched.

    Returns:
        ``(T, N, 2)`` positions [m] (a curve stays put once within ``goal_tolerance``,
        default ``step``, of the goal, or where the field vanishes) and ``(N,)`` bool,
        whether each curve reached the goal.
    """
    tol = step if goal_tolerance is None else float(goal_tolerance)
    p = np.asarray(starts, dtype=float).reshape(-1, 2).copy()
    out = [p.copy()]
    done = np.linalg.norm(p - cost_to_go.goal, axis=1) <= tol
    for _ in range(max_steps):
        if done.all():
            break
        live = ~done
        p[live] += step * _field(cost_to_go, p[live])
        done |= np.linalg.norm(p - cost_to_go.goal, axis=1) <= tol
        out.append(p.copy())
    return np.stack(out), done
