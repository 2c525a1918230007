"""Triangulation-based feedback (Section III.A, Fig. 11): a constant direction per triangle.

The free space of a disc robot (the workspace bounds shrunk and the obstacles grown by its
radius) is cut into triangles by a constrained, quality Delaunay triangulation (Shewchuk's
Triangle). Dijkstra on the dual graph — triangles adjacent across a shared edge that is not
a boundary segment, weighted by the distance between centroids — gives every triangle of
the goal's component a successor one step closer to the goal. Each triangle then gets one
unit direction that carries the robot across the *exit edge* into its successor; in the
goal triangle the field points straight at the goal.

Exit-edge invariant. Let the exit edge be AB and C the opposite vertex. A constant
direction ``d`` leaves the closed triangle through the open segment AB from every point
(other than A and B) iff ``d = α (A − C) + β (B − C)`` with α, β > 0, i.e. ``d`` lies
strictly inside the cone at C spanned by CA and CB. (Then ``d`` has a negative component
along the outward normals of CA and CB and a positive one along that of AB, so the only
edge a ray can leave by is AB, and it cannot reach A or B from inside.) We use the
bisector of the angle at C, ``d ∝ (A − C)/|A − C| + (B − C)/|B − C|``: it maximises the
smaller angle between ``d`` and the two non-exit edges (half the angle at C), so it is the
choice most robust to perturbations. (The median from C, toward the midpoint of AB, also
satisfies the invariant; a direction toward the midpoint from an arbitrary point does not.)

The smooth field (:meth:`TriangulationField.smooth_direction`) is described there.
Collision: the grown obstacles circumscribe the true offsets (arcs are polygons whose
chords lie outside radius ``radius``) plus ``margin``, so every triangulated point keeps a
clearance > ``radius`` from every obstacle and from the bounds.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable

import numpy as np
import shapely
import triangle
from matplotlib.tri import TrapezoidMapTriFinder, Triangulation

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.geometry import Disc, Workspace

__all__ = [
    "TriangulationField",
    "TriangulationPlan",
    "integral_curves",
]

# Segments per quarter circle of the grown obstacles' rounded corners.
_QUAD_SEGS = 4
# Grow by radius / cos(π / 4q) so the chords of every arc stay outside the true offset.
_CIRCUMSCRIBE = 1.0 / np.cos(np.pi / (4 * _QUAD_SEGS))


def _smooth_step(s: np.ndarray) -> np.ndarray:
    """C^∞ step: 0 for s ≤ 0, 1 for s ≥ 1, every derivative zero at 0 and 1."""
    s = np.clip(s, 0.0, 1.0)
    f0 = np.where(s > 0.0, np.exp(-1.0 / np.maximum(s, 1e-300)), 0.0)
    f1 = np.where(s < 1.0, np.exp(-1.0 / np.maximum(1.0 - s, 1e-300)), 0.0)
    return f0 / (f0 + f1)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 1e-12, v / np.maximum(n, 1e-12), 0.0)


def _free_region(workspace: Workspace, radius: float, margin: float) -> shapely.Geometry:
    """Bounds shrunk and obstacles grown by ``radius`` (circumscribed) plus ``margin``."""
    grow = radius * _CIRCUMSCRIBE + margin
    xmin, ymin, xmax, ymax = workspace.bounds
    inner = radius + margin
    if 2 * inner >= min(xmax - xmin, ymax - ymin):
        raise ConfigError(
            f"radius {radius} m leaves no free space in bounds {workspace.bounds}; reduce it"
        )
    grown = []
    for o in workspace.obstacles:
        if isinstance(o, Disc):
            r = (o.radius + radius) * _CIRCUMSCRIBE + margin
            grown.append(shapely.Point(o.center).buffer(r, quad_segs=_QUAD_SEGS))
        else:
            grown.append(o.shapely.buffer(grow, quad_segs=_QUAD_SEGS))
    region = shapely.box(xmin + inner, ymin + inner, xmax - inner, ymax - inner)
    if grown:
        region = region.difference(shapely.union_all(grown))
    return shapely.normalize(region.simplify(0.0))


def _triangle_input(region: shapely.Geometry) -> dict[str, np.ndarray]:
    """Vertices, segments of every boundary ring, and one point inside every hole."""
    index: dict[tuple[float, float], int] = {}
    segments: list[tuple[int, int]] = []
    holes: list[tuple[float, float]] = []
    for poly in shapely.get_parts(region):
        if poly.is_empty or poly.area == 0.0:
            continue
        for ring in (poly.exterior, *poly.interiors):
            ids = [
                index.setdefault((float(x), float(y)), len(index))
                for x, y in np.asarray(ring.coords)[:-1]
            ]
            segments += [(a, b) for a, b in zip(ids, ids[1:] + ids[:1], strict=True) if a != b]
        for ring in poly.interiors:
            # A point of the hole not in any other free piece (islands may sit in holes).
            hole = shapely.Polygon(ring).difference(region)
            p = hole.representative_point()
            holes.append((p.x, p.y))
    out = {
        "vertices": np.array(list(index), dtype=float),
        "segments": np.array(segments, dtype=np.int32),
    }
    if holes:
        out["holes"] = np.array(holes, dtype=float)
    return out


class TriangulationField:
    """Fig. 11's vector field: per triangle, a unit direction into the successor triangle.

    Args:
        workspace: bounds and obstacles.
        goal_xy: goal position ``(2,)``, m; must lie in the triangulated free space.
        radius: robot disc radius, m; obstacles grow and bounds shrink by it.
        max_area: largest triangle area, m² (None: no area constraint).
        min_angle: smallest triangle angle, degrees (Triangle's ``q``; ≤ ~33).
        margin: extra clearance, m, so that triangulated points never touch obstacles.
        blend: relative width δ ∈ (0, ¼] of the blending bands of the smooth field.

    Attributes:
        region: the triangulated free space (shapely).
        vertices: ``(V, 2)``; triangles: ``(K, 3)`` vertex indices, counter-clockwise.
        neighbors: ``(K, 3)``, the triangle across the edge opposite each corner, or −1.
        cost: ``(K,)`` dual-graph cost-to-go, m (inf off the goal's component).
        successor: ``(K,)`` next triangle toward the goal (−1 for the goal triangle and
            unreachable triangles).
        exit_corner: ``(K,)`` local index of the corner opposite the exit edge (−1: none).
        directions: ``(K, 2)`` unit directions (zero in the goal and unreachable triangles).
        goal_triangle: index of the triangle containing the goal.
    """

    def __init__(
        self,
        workspace: Workspace,
        goal_xy: np.ndarray,
        *,
        radius: float = 0.0,
        max_area: float | None = None,
        min_angle: float = 30.0,
        margin: float = 1e-3,
        blend: float = 0.25,
    ):
        if not 0.0 < blend <= 0.25:
            raise ConfigError(f"blend must be in (0, 0.25] so bands stay disjoint; got {blend}")
        self.workspace = workspace
        self.goal = np.asarray(goal_xy, dtype=float).reshape(2)
        self.radius, self.margin, self.blend = float(radius), float(margin), float(blend)
        self.region = _free_region(workspace, self.radius, self.margin)
        opts = f"pq{float(min_angle):g}" + (f"a{float(max_area):g}" if max_area else "")
        tri = triangle.triangulate(_triangle_input(self.region), opts)
        self.vertices = np.asarray(tri["vertices"], dtype=float)
        self.triangles = np.asarray(tri["triangles"], dtype=np.int64)
        corners = self.vertices[self.triangles]  # (K, 3, 2)
        self.centroids = corners.mean(axis=1)
        e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
        self.areas = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        perimeter = np.linalg.norm(corners - np.roll(corners, -1, axis=1), axis=-1).sum(1)
        self.inradii = 2.0 * self.areas / perimeter
        # Affine maps to barycentric coordinates: λ = M (x, y, 1).
        mat = np.concatenate([corners.transpose(0, 2, 1), np.ones((len(corners), 1, 3))], 1)
        self._bary = np.linalg.inv(mat)
        self.neighbors = self._adjacency()
        self._finder = TrapezoidMapTriFinder(
            Triangulation(self.vertices[:, 0], self.vertices[:, 1], self.triangles)
        )
        goal_tri = int(self.locate(self.goal[None])[0])
        if goal_tri < 0:
            raise ConfigError(
                f"goal {tuple(self.goal)} is not in the free space grown by radius "
                f"{self.radius} m; move the goal away from obstacles or reduce radius"
            )
        self.goal_triangle = goal_tri
        self.cost, self.successor = self._dijkstra()
        self.exit_corner = np.full(len(self.triangles), -1, dtype=np.int64)
        has = self.successor >= 0
        match = self.neighbors[has] == self.successor[has, None]
        self.exit_corner[has] = np.argmax(match, axis=1)
        self.directions = self._exit_directions()

    def _adjacency(self) -> np.ndarray:
        owner: dict[tuple[int, int], tuple[int, int]] = {}
        nb = np.full(self.triangles.shape, -1, dtype=np.int64)
        for t, tri in enumerate(self.triangles.tolist()):
            for j in range(3):
                a, b = tri[(j + 1) % 3], tri[(j + 2) % 3]
                key = (min(a, b), max(a, b))
                if key in owner:
                    s, k = owner.pop(key)
                    nb[t, j], nb[s, k] = s, t
                else:
                    owner[key] = (t, j)
        return nb

    def _dijkstra(self) -> tuple[np.ndarray, np.ndarray]:
        """Dual-graph shortest paths from the goal triangle (centroid distances)."""
        k = len(self.triangles)
        cost = np.full(k, np.inf)
        succ = np.full(k, -1, dtype=np.int64)
        cost[self.goal_triangle] = 0.0
        heap = [(0.0, self.goal_triangle)]
        c = self.centroids
        while heap:
            d, t = heapq.heappop(heap)
            if d > cost[t]:
                continue
            for s in self.neighbors[t]:
                if s < 0:
                    continue
                nd = d + float(np.hypot(*(c[s] - c[t])))
                if nd < cost[s]:
                    cost[s], succ[s] = nd, t
                    heapq.heappush(heap, (nd, int(s)))
        return cost, succ

    def _exit_directions(self) -> np.ndarray:
        """Bisector of the angle at the corner opposite the exit edge (see module doc)."""
        d = np.zeros((len(self.triangles), 2))
        has = np.flatnonzero(self.exit_corner >= 0)
        j = self.exit_corner[has]
        corners = self.vertices[self.triangles[has]]
        rows = np.arange(len(has))
        c = corners[rows, j]
        a, b = corners[rows, (j + 1) % 3], corners[rows, (j + 2) % 3]
        d[has] = _unit(_unit(a - c) + _unit(b - c))
        return d

    def locate(self, points: np.ndarray) -> np.ndarray:
        """Triangle index ``(N,)`` of each point ``(N, 2)``, −1 outside the free space."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.asarray(self._finder(p[:, 0], p[:, 1]), dtype=np.int64)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(N, 2)`` lie in the triangulated free space → bool ``(N,)``."""
        return self.locate(points) >= 0

    def barycentric(self, points: np.ndarray, tri: np.ndarray) -> np.ndarray:
        """Barycentric coordinates ``(N, 3)`` of points ``(N, 2)`` in triangles ``tri``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        h = np.concatenate([p, np.ones((len(p), 1))], axis=1)
        return np.einsum("nij,nj->ni", self._bary[tri], h)

    def _direction_in(self, tri: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Piecewise-constant directions of triangles ``tri`` at ``points`` (goal aware)."""
        d = self.directions[tri]
        at_goal = tri == self.goal_triangle
        d[at_goal] = _unit(self.goal - points[at_goal])
        return d

    def direction(self, points: np.ndarray) -> np.ndarray:
        """Unit directions ``(N, 2)`` of the piecewise-constant field at points ``(N, 2)``.

        Zero outside the free space, off the goal's component and at the goal itself.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        tri = self.locate(p)
        out = np.zeros_like(p)
        ok = tri >= 0
        out[ok] = self._direction_in(tri[ok], p[ok])
        return out

    def recovery_direction(self, points: np.ndarray, smooth: bool = True) -> np.ndarray:
        """Unit directions ``(N, 2)`` back into the field from points ``(N, 2)`` off it.

        A real robot drifts out of the triangulated free space (which is shrunk by its
        radius): there the field is undefined. This returns the normalised sum of the unit
        vector to the nearest point ``q`` of the region and the field just inside ``q``,
        so the robot re-enters while already moving the right way. Points inside get
        their ordinary field direction.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        field = self.smooth_direction if smooth else self.direction
        out = field(p)
        off = self.locate(p) < 0
        if not off.any():
            return out
        lines = shapely.shortest_line(shapely.points(p[off]), self.region)
        q = shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 1]
        inward = _unit(q - p[off])
        # Continuing from p through q enters the region: q is p's nearest point on it.
        out[off] = _unit(inward + field(q + 1e-3 * inward))
        return out

    def integral_curves(self, starts: np.ndarray, **kwargs) -> tuple[np.ndarray, np.ndarray]:
        """:func:`integral_curves` of this field from ``starts`` ``(N, 2)`` (same keywords)."""
        return integral_curves(self, starts, **kwargs)

    def flow_neighbors(self) -> np.ndarray:
        """``(K, 3)``: across each edge, the neighbour the flow crosses to or from, or −1.

        Edge j (opposite corner j) of T is a flow edge iff it is T's exit edge or the exit
        edge of the neighbour across it; the smooth field blends only across flow edges.
        """
        nb = self.neighbors.copy()
        k = np.arange(len(nb))[:, None]
        into = (nb >= 0) & (self.successor[np.maximum(nb, 0)] == k)
        out = np.arange(3)[None, :] == self.exit_corner[:, None]
        nb[~(into | out)] = -1
        return nb

    def smooth_direction(self, points: np.ndarray) -> np.ndarray:
        """Unit directions ``(N, 2)`` of the blended (smooth) field at points ``(N, 2)``.

        In triangle T, with barycentric coordinates λ, the field is the normalised sum
        ``d_T + Σ_j w_j d_{N_j}`` over the flow edges j of T (neighbour N_j), with the
        bump weight ``w_j = 1 − σ(λ_j / (δ ρ_j))``, ``ρ_j = 4 λ_a λ_b / (λ_a + λ_b)²``
        (a, b the edge's corners) and σ the C^∞ step that is flat at 0 and 1. The band
        ``λ_j < δ ρ_j`` is a lens on edge j that pinches to nothing at its corners, so for
        δ ≤ ¼ bands never overlap and never touch a non-flow or boundary edge except at a
        vertex: blending never cuts a corner into an obstacle. On a flow edge both sides
        give ``(d_T + d_N)/2`` with all derivatives of the weights zero.

        Smoothness: C^∞ inside every triangle and across the open flow edges; across
        non-flow edges the field jumps, but there both sides point away from the edge, so
        no trajectory meets it; at vertices it is discontinuous (trajectories pass them at
        a distance, where the field is smooth but its gradient grows like 1/distance).
        Both terms of a band cross the exit edge in the same sense, so the field still
        leaves T only through its exit edge into the successor.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        tri = self.locate(p)
        out = np.zeros_like(p)
        ok = np.flatnonzero(tri >= 0)
        out[ok] = self._smooth_in(tri[ok], p[ok])
        return out

    def _smooth_in(self, tri: np.ndarray, p: np.ndarray) -> np.ndarray:
        lam = self.barycentric(p, tri)
        flow_nb = self.flow_neighbors()[tri]
        delta = np.full(len(tri), self.blend)
        g = tri == self.goal_triangle
        if g.any():
            # In the goal triangle keep the goal outside every band.
            lam_g = self.barycentric(self.goal[None], np.array([self.goal_triangle]))[0]
            delta[g] = min(self.blend, 0.5 * float(lam_g.min()))
        v = self._direction_in(tri, p)
        for j in range(3):
            nb = flow_nb[:, j]
            la, lb, lj = lam[:, (j + 1) % 3], lam[:, (j + 2) % 3], lam[:, j]
            s = la + lb
            rho = np.where(s > 1e-12, 4.0 * la * lb / np.maximum(s * s, 1e-24), 0.0)
            width = delta * np.clip(rho, 0.0, 1.0)
            ratio = np.where(width > 1e-300, np.maximum(lj, 0.0) / np.maximum(width, 1e-300), 2.0)
            w = np.where(nb >= 0, 1.0 - _smooth_step(ratio), 0.0)
            act = np.flatnonzero(w > 0.0)
            if len(act):
                v[act] += w[act, None] * self._direction_in(nb[act], p[act])
        return _unit(v)


def integral_curves(
    field: TriangulationField,
    starts: np.ndarray,
    *,
    smooth: bool = False,
    step: float = 0.05,
    goal_tolerance: float = 0.05,
    max_steps: int = 20000,
    is_free: Callable[[np.ndarray], np.ndarray] | None = None,
    record: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Euler integral curves of the field from ``starts`` ``(N, 2)``, triangle by triangle.

    Each step follows the field's direction at the current point for at most ``step``
    metres, but stops where that ray leaves the current triangle: at the exit edge the
    curve moves on into the successor (tracked by topology, not by point location), and
    before any other edge it moves only half way (the true flow never crosses those). So
    the curve never leaves the triangulated free space; for the piecewise-constant field
    it is the exact piecewise-linear motion. A curve stops at the goal (within
    ``goal_tolerance``), or when ``is_free`` (points ``(M, 2)`` → bool ``(M,)``, e.g.
    the exact collision checker) says it collided.

    Returns:
        paths ``(S + 1, N, 2)`` (stopped curves repeat their last point; only the final
        points ``(1, N, 2)`` unless ``record``) and ``status`` ``(N,)``: 1 reached the
        goal, −1 started outside the goal's component, −2 collided, 0 ran out of steps.
    """
    x = np.array(starts, dtype=float).reshape(-1, 2)
    tri = field.locate(x)
    status = np.where((tri < 0) | ~np.isfinite(field.cost[np.maximum(tri, 0)]), -1, 0)
    paths = [x.copy()]
    fn = field._smooth_in if smooth else field._direction_in
    for _ in range(max_steps):
        live = np.flatnonzero(status == 0)
        if not len(live):
            break
        to_goal = np.linalg.norm(field.goal - x[live], axis=1)
        done = to_goal <= goal_tolerance
        status[live[done]] = 1
        live, to_goal = live[~done], to_goal[~done]
        t = tri[live]
        v = fn(t, x[live])
        lam = np.maximum(field.barycentric(x[live], t), 0.0)
        rate = np.einsum("nij,nj->ni", field._bary[t][:, :, :2], v)
        hit = np.where(rate < 0.0, lam / np.maximum(-rate, 1e-300), np.inf)
        j = np.argmin(hit, axis=1)
        s_hit = hit[np.arange(len(t)), j]
        h = np.minimum(step, to_goal)
        leaves = s_hit <= h
        exits = leaves & (j == field.exit_corner[t])
        h = np.where(leaves & ~exits, 0.5 * s_hit, np.where(exits, s_hit, h))
        x[live] += h[:, None] * v
        tri[live[exits]] = field.successor[t[exits]]
        if is_free is not None:
            bad = ~np.asarray(is_free(x[live]), dtype=bool)
            status[live[bad]] = -2
        if record:
            paths.append(x.copy())
    return (np.stack(paths) if record else x[None].copy()), status


class TriangulationPlan(Plan):
    """The triangulation field as a feedback plan π(η) for points, pucks and cars.

    * no system (or a 2-D state ``(x, y)``): the velocity ``speed · d(x)`` (B, 2);
    * the double integrator ``(q, v)``: the PD acceleration ``a = k (speed · d − v)``,
      clipped to the system's bounds, which makes v track the field;
    * car-like systems (a ``heading_index``): pure pursuit of the point ``lookahead``
      metres along ``d`` (curvature κ = 2 sin α / ℓ, α the bearing of that point): cars
      return ``(speed, atan(L κ))``, the differential drive turns on the spot while
      |α| > π/4 and otherwise drives its wheels at (v ∓ b ω / 2) / r with ω = v κ.

    Speeds are scaled by ``min(1, |x − goal| / slow_radius)`` so the robot stops at the goal.
    Off the triangulated free space (a real robot drifts there) the plan steers back in
    along :meth:`TriangulationField.recovery_direction`.
    """

    name = "triangulation"

    def __init__(
        self,
        field: TriangulationField,
        system=None,
        speed: float = 1.0,
        smooth: bool = True,
        *,
        gain: float = 2.0,
        lookahead: float = 0.5,
        slow_radius: float = 0.5,
    ):
        if speed <= 0 or gain <= 0 or lookahead <= 0 or slow_radius <= 0:
            raise ConfigError("speed, gain, lookahead and slow_radius must be positive")
        self.field, self.system, self.smooth = field, system, bool(smooth)
        self.speed, self.gain = float(speed), float(gain)
        self.lookahead, self.slow_radius = float(lookahead), float(slow_radius)
        name = getattr(system, "name", None)
        tags = getattr(system, "tags", frozenset())
        if system is None:
            self.mode = "point"
        elif {"point-mass", "planar"} <= tags and "thrusters" not in tags:
            self.mode = "double-integrator"
        elif "differential" in tags:
            self.mode = "diff-drive"
        elif "steered" in tags and getattr(system, "heading_index", None) is not None:
            self.mode = "car"
        else:
            raise ConfigError(
                f"TriangulationPlan supports points, the double integrator, cars and the "
                f"differential drive; got {name!r}"
            )

    def velocity(self, xy: np.ndarray) -> np.ndarray:
        """Desired velocities ``(B, 2)`` [m/s] at positions ``(B, 2)``."""
        d = self.field.recovery_direction(xy, self.smooth)
        dist = np.linalg.norm(self.field.goal - xy, axis=1, keepdims=True)
        return self.speed * np.minimum(1.0, dist / self.slow_radius) * d

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        xy = eta[:, :2]
        vel = self.velocity(xy)
        if self.mode == "point":
            return vel
        sys_ = self.system
        if self.mode == "double-integrator":
            a = self.gain * (vel - eta[:, 2:4])
            return np.clip(a, sys_.action_lower, sys_.action_upper)
        theta = eta[:, sys_.heading_index]
        v = np.linalg.norm(vel, axis=1)
        alpha = wrap_angle(np.arctan2(vel[:, 1], vel[:, 0]) - theta)
        alpha = np.where(v > 0.0, alpha, 0.0)
        curvature = 2.0 * np.sin(alpha) / self.lookahead
        if self.mode == "car":
            u = np.stack([v, np.arctan(sys_.wheelbase * curvature)], -1)
            return np.clip(u, sys_.action_lower, sys_.action_upper)
        r, b = sys_.wheel_radius, sys_.axle_length
        spin = np.abs(alpha) > np.pi / 4
        omega = np.where(spin, np.sign(alpha) * 2.0 * self.speed / b, v * curvature)
        v = np.where(spin, 0.0, v)
        u = np.stack([(v - 0.5 * b * omega) / r, (v + 0.5 * b * omega) / r], -1)
        over = np.max(np.abs(u), axis=1, keepdims=True) / sys_.wheel_speed_max
        return u / np.maximum(over, 1.0)
