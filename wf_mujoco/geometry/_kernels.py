"""Vectorised narrow-phase kernels over ``Q`` candidate pairs (private).

Layout: structure of arrays with the vertex axis first, ``X, Y`` of shape ``(V, Q)``;
numpy reduces over a leading axis an order of magnitude faster than over a short
trailing one, and this is the hot loop of every planner.

Conventions: polygons are convex and counter-clockwise; closed sets, so touching pairs
collide. A *signed distance* is the Euclidean distance when apart and minus the
penetration depth (minimal translation distance) when overlapping; 0 means touching.
Padded polygon vertices repeat the last vertex: their edges have zero length, an inverse
squared length of 0 and a copied normal, which leaves every result unchanged.
"""

from __future__ import annotations

import numpy as np


def project(x: np.ndarray, y: np.ndarray, ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """Projections ``(V, A, Q)`` of vertices ``x, y`` ``(V, Q)`` on axes ``ax, ay`` ``(A, Q)``."""
    return x[:, None, :] * ax[None, :, :] + y[:, None, :] * ay[None, :, :]


def edges_of(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edge vectors ``ex, ey`` ``(V, Q)`` of rings ``x, y`` and their inverse squared
    lengths (0 for a degenerate edge)."""
    ex, ey = np.roll(x, -1, axis=0) - x, np.roll(y, -1, axis=0) - y
    l2 = ex * ex + ey * ey
    inv2 = np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > 0.0)
    return ex, ey, inv2


def sat_overlaps(a: tuple, b: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Interval overlaps on the separating axes of convex polygons A and B.

    Args:
        a: ``(x, y, ax, ay)``: vertices ``(Va, Q)`` and axes ``(Aa, Q)`` of A (unit
            axes for depths), covering every edge-normal direction of A.
        b: ``(x, y, nx, ny, lo, hi)``: vertices, edge normals and B's projection interval
            on its own normals, all ``(Vb, Q)``.

    Returns:
        Per axis, the shorter translation that separates the intervals (≥ 0 while they
        overlap, even when one contains the other) or minus their gap: ``(Aa, Q)`` on
        A's axes and ``(Vb, Q)`` on B's.
    """
    x, y, ax, ay = a
    bx, by, nx, ny, lo, hi = b
    pa_b = project(x, y, nx, ny)  # (Va, Vb, Q)
    ov_b = np.minimum(pa_b.max(axis=0) - lo, hi - pa_b.min(axis=0))
    pa_a = project(x, y, ax, ay)
    pb_a = project(bx, by, ax, ay)
    ov_a = np.minimum(pa_a.max(axis=0) - pb_a.min(axis=0), pb_a.max(axis=0) - pa_a.min(axis=0))
    return ov_a, ov_b


def sat_collide(a: tuple, b: tuple) -> np.ndarray:
    """Whether convex polygons A and B intersect (touching included) → bool ``(Q,)``."""
    ov_a, ov_b = sat_overlaps(a, b)
    return (ov_a >= 0.0).all(axis=0) & (ov_b >= 0.0).all(axis=0)


def point_segments_d2(
    px: np.ndarray, py: np.ndarray, sx: np.ndarray, sy: np.ndarray, edges: tuple
) -> np.ndarray:
    """Least squared distance ``(Q,)`` from points ``(Vp, Q)`` to segments ``s + t e``.

    ``sx, sy`` ``(Ve, Q)`` segment starts; ``edges = (ex, ey, inv2)`` from :func:`edges_of`.
    """
    ex, ey, inv2 = edges
    wx = px[:, None, :] - sx[None, :, :]
    wy = py[:, None, :] - sy[None, :, :]
    t = np.clip((wx * ex + wy * ey) * inv2, 0.0, 1.0)
    dx, dy = wx - t * ex, wy - t * ey
    return (dx * dx + dy * dy).min(axis=(0, 1))


def sat_signed_distance(a: tuple, b: tuple, b_edges: tuple) -> np.ndarray:
    """Signed distance ``(Q,)`` between convex polygons A and B (axes must be unit).

    Overlapping: minus the least overlap over all edge normals (the exact depth). Apart:
    the least vertex–edge distance, never below the largest SAT gap so that its sign
    always matches :func:`sat_collide`. ``b_edges`` is :func:`edges_of` of B.
    """
    ov_a, ov_b = sat_overlaps(a, b)
    least = np.minimum(ov_a.min(axis=0), ov_b.min(axis=0))
    sd = -least
    apart = least < 0.0
    if apart.any():
        x, y = a[0][:, apart], a[1][:, apart]
        bx, by = b[0][:, apart], b[1][:, apart]
        d2 = np.minimum(
            point_segments_d2(x, y, bx, by, tuple(e[:, apart] for e in b_edges)),
            point_segments_d2(bx, by, x, y, edges_of(x, y)),
        )
        sd[apart] = np.maximum(np.sqrt(d2), -least[apart])
    return sd


def _circle_polygon_terms(
    cx: np.ndarray, cy: np.ndarray, x: np.ndarray, y: np.ndarray, edges: tuple
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ex, ey, inv2 = edges
    wx, wy = cx[None, :] - x, cy[None, :] - y
    cross = ex * wy - ey * wx  # ≥ 0 on the inner side of a CCW edge
    t = np.clip((wx * ex + wy * ey) * inv2, 0.0, 1.0)
    dx, dy = wx - t * ex, wy - t * ey
    d2 = (dx * dx + dy * dy).min(axis=0)
    inside = (cross >= 0.0).all(axis=0)
    return inside, d2, cross


def circle_polygon_collide(
    cx: np.ndarray, cy: np.ndarray, r: np.ndarray, x: np.ndarray, y: np.ndarray, edges: tuple
) -> np.ndarray:
    """Whether discs (centres ``cx, cy``, radii ``r``, all ``(Q,)``) meet convex polygons
    ``x, y`` ``(V, Q)`` with ``edges = edges_of(x, y)`` → bool ``(Q,)``."""
    inside, d2, _ = _circle_polygon_terms(cx, cy, x, y, edges)
    return inside | (d2 <= r * r)


def circle_polygon_signed_distance(
    cx: np.ndarray, cy: np.ndarray, r: np.ndarray, x: np.ndarray, y: np.ndarray, edges: tuple
) -> np.ndarray:
    """Signed distance ``(Q,)`` between discs and convex polygons (same arguments).

    A centre inside the polygon gives depth ``r`` + its distance to the boundary.
    """
    inside, d2, cross = _circle_polygon_terms(cx, cy, x, y, edges)
    sd = np.sqrt(d2) - r
    if inside.any():
        inv = np.sqrt(edges[2][:, inside])
        to_edge = np.where(inv > 0.0, cross[:, inside] * inv, np.inf).min(axis=0)
        sd[inside] = -(r[inside] + to_edge)
    return sd


def circle_circle_signed_distance(
    c1: np.ndarray, r1: np.ndarray, c2: np.ndarray, r2: np.ndarray
) -> np.ndarray:
    """Signed distance ``(Q,)`` between discs ``(Q, 2)``, ``(Q,)``; exact depth if overlapping."""
    return np.hypot(c1[:, 0] - c2[:, 0], c1[:, 1] - c2[:, 1]) - (r1 + r2)


def circle_circle_collide(
    c1: np.ndarray, r1: np.ndarray, c2: np.ndarray, r2: np.ndarray
) -> np.ndarray:
    """Whether discs meet (touching included) → bool ``(Q,)``."""
    dx, dy = c1[:, 0] - c2[:, 0], c1[:, 1] - c2[:, 1]
    return dx * dx + dy * dy <= (r1 + r2) ** 2
