"""Obstacles (polygons, rotated boxes, discs) and the workspace that holds them.

Obstacles are closed sets: a robot that touches one is in collision. Coordinates in
metres, angles in radians. A :class:`Polygon` is decomposed once into convex pieces
(constrained Delaunay triangulation, then Hertel–Mehlhorn merging) for the fast
collision checker; discs stay exact circles there.

Sizes are bounded so that set-up costs stay linear: a workspace holds at most
:data:`MAX_VERTICES` obstacle vertices, and the merging of a non-convex polygon stops at
pieces of :data:`MAX_PIECE_VERTICES` vertices (:func:`split_convex` cuts larger convex
pieces to that size for the collision checker).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry.base import Obstacle, as_point, as_positive, check_coordinates

__all__ = ["MAX_PIECE_VERTICES", "MAX_VERTICES", "Box", "Disc", "Polygon", "Workspace"]

# Segments per quarter circle when a disc is drawn as a polygon (128 in all).
_DRAW_QUAD_SEGS = 32

MAX_VERTICES = 200_000
"""Most obstacle vertices (polygon and box corners, one per disc) a workspace may hold."""

MAX_PIECE_VERTICES = 16
"""Most vertices of a convex piece the collision checker compiles (larger ones are cut)."""


def _too_many(count: int, what: str) -> str:
    return (
        f"{what} {count:,} vertices, more than the limit of {MAX_VERTICES:,}; simplify "
        "the polygons (e.g. shapely's simplify) or use fewer obstacles"
    )


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _turns(v: np.ndarray) -> np.ndarray:
    """Cross products of consecutive edges of a closed ring ``(V, 2)``; ≥ 0 at left turns."""
    e = np.roll(v, -1, axis=0) - v
    en = np.roll(e, -1, axis=0)
    return e[:, 0] * en[:, 1] - e[:, 1] * en[:, 0]


def _is_convex_ccw(v: np.ndarray) -> bool:
    return bool((_turns(v) >= 0.0).all())


def split_convex(v: np.ndarray, max_vertices: int = MAX_PIECE_VERTICES) -> tuple[np.ndarray, ...]:
    """Convex CCW pieces of at most ``max_vertices`` (≥ 4) vertices tiling a convex CCW ring.

    Chords between every ``(max_vertices − 1)``-th vertex cut off caps of ``max_vertices``
    consecutive vertices; the ring of the chords' ends (the core) is cut the same way,
    until it is small enough. Time and output are linear in ``V``.
    """
    out = []
    step = max_vertices - 1
    while len(v) > max_vertices:
        ends = np.arange(0, len(v), step)
        for s in ends:
            cap = v[s : s + step + 1] if s + step < len(v) else np.concatenate([v[s:], v[:1]])
            if len(cap) >= 3:
                out.append(cap)
        v = v[ends]
    if len(v) >= 3:
        out.append(v)
    return tuple(out)


def _ring_is_convex(ring: list[tuple[float, float]]) -> bool:
    """:func:`_is_convex_ccw` of a short ring in plain floats (numpy costs more per call)."""
    rings = (ring[-2:] + ring[:-2], ring[-1:] + ring[:-1], ring)
    for (ax, ay), (bx, by), (cx, cy) in zip(*rings, strict=True):
        if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) < 0.0:
            return False
    return True


def _convex_decomposition(
    v: np.ndarray, max_vertices: int = MAX_PIECE_VERTICES
) -> tuple[np.ndarray, ...]:
    """Convex pieces (CCW) of a simple CCW polygon ``(V, 2)``.

    Triangulates (constrained Delaunay, no new vertices), then deletes every diagonal
    whose removal keeps the merged piece convex (Hertel–Mehlhorn: at most 4× the
    minimal number of pieces) and no larger than ``max_vertices``. That cap keeps each
    merge O(1), so the whole is O(V log V); it binds only for polygons of more vertices.
    """
    if _is_convex_ccw(v):
        return (v.copy(),)
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(shapely.Polygon(v)))
    corners = shapely.get_coordinates(shapely.get_exterior_ring(tris)).reshape(-1, 4, 2)[:, :3]
    x, y = corners[..., 0], corners[..., 1]
    area = (x * np.roll(y, -1, axis=1)).sum(axis=1) - (np.roll(x, -1, axis=1) * y).sum(axis=1)
    corners = np.where((area < 0.0)[:, None, None], corners[:, ::-1], corners)[area != 0.0]
    pieces: dict[int, list[tuple[float, float]]] = dict(
        enumerate([list(map(tuple, c)) for c in corners.tolist()])
    )
    owner: dict[tuple[tuple[float, float], tuple[float, float]], int] = {}
    for pid, ring in pieces.items():
        for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
            owner[(a, b)] = pid
    # Longest diagonals first: removing them tends to leave fewer, rounder pieces.
    diagonals = sorted(
        (e for e in owner if (e[1], e[0]) in owner and e < (e[1], e[0])),
        key=lambda e: -((e[0][0] - e[1][0]) ** 2 + (e[0][1] - e[1][1]) ** 2),
    )
    for a, b in diagonals:
        pid, qid = owner.get((a, b)), owner.get((b, a))
        if pid is None or qid is None or pid == qid:
            continue
        p, q = pieces[pid], pieces[qid]
        if len(p) + len(q) - 2 > max_vertices:
            continue
        i, j = p.index(a), q.index(b)
        p_rot = p[i + 1 :] + p[: i + 1]  # b ... a
        q_rot = q[j + 1 :] + q[: j + 1]  # a ... b
        merged = p_rot + q_rot[1:-1]
        if not _ring_is_convex(merged):
            continue
        del owner[(a, b)], owner[(b, a)]
        for e in zip(q, q[1:] + q[:1], strict=True):
            if e in owner:
                owner[e] = pid
        pieces[pid] = merged
        del pieces[qid]
    return tuple(np.asarray(ring, dtype=float) for ring in pieces.values())


@dataclass(frozen=True)
class Polygon(Obstacle):
    """A simple polygon obstacle, convex or not.

    Args:
        vertices: ``(V, 2)`` vertices in order around the boundary (either sense), m;
            V ≥ 3, no self-intersections, non-zero area. Stored counter-clockwise.
    """

    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        try:
            v = np.asarray(self.vertices, dtype=float)
        except (TypeError, ValueError):
            v = np.empty((0,))
        if v.ndim != 2 or v.shape[1] != 2 or not np.isfinite(v).all():
            raise ConfigError(
                f"Polygon.vertices must be a (V, 2) list of finite (x, y) pairs; got "
                f"{self.vertices!r:.80}"
            )
        check_coordinates(v, "Polygon.vertices")
        if len(v) > MAX_VERTICES:
            raise ConfigError(_too_many(len(v), "Polygon.vertices holds"))
        if len(v) > 1 and (v[0] == v[-1]).all():
            v = v[:-1]  # a closed ring repeats its first vertex
        keep = np.any(v != np.roll(v, 1, axis=0), axis=1)
        v = v[keep] if keep.any() else v[:1]
        if len(v) < 3:
            raise ConfigError(f"Polygon.vertices needs at least 3 distinct vertices; got {len(v)}")
        poly = shapely.Polygon(v)
        if not shapely.is_valid(poly):
            raise ConfigError(
                f"Polygon.vertices do not form a simple polygon ({shapely.is_valid_reason(poly)});"
                " list the vertices in order around the boundary without crossings"
            )
        area = _signed_area(v)
        if area == 0.0 or poly.area == 0.0:
            raise ConfigError("Polygon.vertices enclose zero area; give a non-degenerate polygon")
        if area < 0.0:
            v = v[::-1]
        object.__setattr__(self, "vertices", tuple((float(x), float(y)) for x, y in v))

    @property
    def vertex_array(self) -> np.ndarray:
        """Vertices ``(V, 2)``, counter-clockwise, m."""
        return np.asarray(self.vertices, dtype=float)

    @cached_property
    def shapely(self) -> shapely.Polygon:  # type: ignore[override]
        return shapely.Polygon(self.vertices)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        v = self.vertex_array
        lo, hi = v.min(axis=0), v.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @cached_property
    def convex_pieces(self) -> tuple[np.ndarray, ...]:  # type: ignore[override]
        return _convex_decomposition(self.vertex_array)

    @property
    def circles(self) -> tuple[tuple[float, float, float], ...]:
        return ()

    @property
    def vertex_count(self) -> int:
        return len(self.vertices)


@dataclass(frozen=True)
class Box(Obstacle):
    """A rotated rectangle obstacle.

    Args:
        center: ``(x, y)`` of the centre, m.
        size: ``(length, width)`` along the box's own x and y axes, m, both > 0.
        angle: rotation of the box's x axis from the world x axis, rad.
    """

    center: tuple[float, float]
    size: tuple[float, float]
    angle: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", as_point(self.center, "Box.center"))
        try:
            length, width = self.size
        except (TypeError, ValueError):
            raise ConfigError(
                f"Box.size must be (length, width) in metres; got {self.size!r}"
            ) from None
        object.__setattr__(
            self,
            "size",
            (
                as_positive(length, "Box.size[0] (length)"),
                as_positive(width, "Box.size[1] (width)"),
            ),
        )
        angle = float(self.angle)
        if not np.isfinite(angle):
            raise ConfigError(f"Box.angle must be a finite angle in radians; got {self.angle!r}")
        object.__setattr__(self, "angle", angle)

    @cached_property
    def vertex_array(self) -> np.ndarray:
        """Corners ``(4, 2)``, counter-clockwise, m."""
        hl, hw = 0.5 * self.size[0], 0.5 * self.size[1]
        local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
        c, s = np.cos(self.angle), np.sin(self.angle)
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(self.center)

    @cached_property
    def shapely(self) -> shapely.Polygon:  # type: ignore[override]
        return shapely.Polygon(self.vertex_array)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        v = self.vertex_array
        lo, hi = v.min(axis=0), v.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @property
    def convex_pieces(self) -> tuple[np.ndarray, ...]:
        return (self.vertex_array.copy(),)

    @property
    def circles(self) -> tuple[tuple[float, float, float], ...]:
        return ()

    @property
    def vertex_count(self) -> int:
        return 4


@dataclass(frozen=True)
class Disc(Obstacle):
    """A disc obstacle, treated exactly as a circle by the collision checker.

    Args:
        center: ``(x, y)`` of the centre, m.
        radius: radius, m, > 0.
    """

    center: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", as_point(self.center, "Disc.center"))
        object.__setattr__(self, "radius", as_positive(self.radius, "Disc.radius"))

    @cached_property
    def shapely(self) -> shapely.Polygon:  # type: ignore[override]
        """A 128-gon inscribed in the disc, for drawing and plotting only."""
        return shapely.Point(self.center).buffer(self.radius, quad_segs=_DRAW_QUAD_SEGS)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        (x, y), r = self.center, self.radius
        return x - r, y - r, x + r, y + r

    @property
    def convex_pieces(self) -> tuple[np.ndarray, ...]:
        return ()

    @property
    def circles(self) -> tuple[tuple[float, float, float], ...]:
        return ((self.center[0], self.center[1], self.radius),)

    @property
    def vertex_count(self) -> int:
        return 1


@dataclass(frozen=True)
class Workspace:
    """The rectangle the robot must stay strictly inside, and the obstacles in it.

    Args:
        bounds: ``(xmin, ymin, xmax, ymax)``, m, with xmin < xmax and ymin < ymax.
        obstacles: obstacles lying inside the bounds or overlapping them.
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = field(default=())

    def __post_init__(self) -> None:
        try:
            b = np.asarray(self.bounds, dtype=float)
        except (TypeError, ValueError):
            b = np.empty(0)
        if b.shape != (4,) or not np.isfinite(b).all() or not (b[0] < b[2] and b[1] < b[3]):
            raise ConfigError(
                "Workspace.bounds must be four finite numbers (xmin, ymin, xmax, ymax) with "
                f"xmin < xmax and ymin < ymax, in metres; got {self.bounds!r}"
            )
        check_coordinates(b, "Workspace.bounds")
        object.__setattr__(self, "bounds", tuple(float(x) for x in b))
        obstacles = tuple(self.obstacles)
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle):
                raise ConfigError(
                    f"Workspace.obstacles[{i}] must be a Polygon, Box or Disc; got "
                    f"{type(ob).__name__}"
                )
            lo_x, lo_y, hi_x, hi_y = ob.bounds
            if hi_x < b[0] or lo_x > b[2] or hi_y < b[1] or lo_y > b[3]:
                raise ConfigError(
                    f"Workspace.obstacles[{i}] lies wholly outside the bounds {tuple(b)}; "
                    "move it inside or drop it"
                )
        total = sum(ob.vertex_count for ob in obstacles)
        if total > MAX_VERTICES:
            what = f"Workspace.obstacles ({len(obstacles)}, a disc counting 1) hold"
            raise ConfigError(_too_many(total, what))
        object.__setattr__(self, "obstacles", obstacles)

    @cached_property
    def bounds_polygon(self) -> shapely.Polygon:
        """The bounds as a shapely rectangle."""
        return shapely.box(*self.bounds)

    @cached_property
    def free_space(self) -> shapely.Geometry:
        """Bounds minus obstacles (discs drawn as 128-gons), for plotting and sampling aids."""
        if not self.obstacles:
            return self.bounds_polygon
        return self.bounds_polygon.difference(
            shapely.union_all([o.shapely for o in self.obstacles])
        )

    @cached_property
    def _polygon_union(self) -> shapely.Geometry | None:
        polys = [o.shapely for o in self.obstacles if not o.circles]
        if not polys:
            return None
        union = shapely.union_all(polys)
        shapely.prepare(union)
        return union

    def point_is_free(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 2)`` lie strictly inside the bounds and outside every
        obstacle (exact for discs) → bool ``(...)``."""
        p = np.asarray(points, dtype=float)
        x, y = p[..., 0], p[..., 1]
        xmin, ymin, xmax, ymax = self.bounds
        free = (x > xmin) & (x < xmax) & (y > ymin) & (y < ymax)
        if self._polygon_union is not None:
            free &= ~shapely.intersects_xy(self._polygon_union, x, y)
        for o in self.obstacles:
            for cx, cy, r in o.circles:
                free &= (x - cx) ** 2 + (y - cy) ** 2 > r * r
        return free

    def sample_free_points(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` points ``(n, 2)`` uniform over the free space (rejection sampling), m."""
        if not isinstance(rng, np.random.Generator):
            raise ConfigError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")
        n = int(n)
        if n < 0:
            raise ConfigError(f"n must be >= 0 points; got {n}")
        xmin, ymin, xmax, ymax = self.bounds
        fraction = self.free_space.area / ((xmax - xmin) * (ymax - ymin))
        if n and fraction <= 1e-9:
            raise ConfigError("the workspace has no free space; remove or shrink obstacles")
        out = np.empty((0, 2))
        while len(out) < n:
            m = int(1.2 * (n - len(out)) / fraction) + 16
            cand = rng.uniform((xmin, ymin), (xmax, ymax), size=(m, 2))
            out = np.concatenate([out, cand[self.point_is_free(cand)]])
        return out[:n]
