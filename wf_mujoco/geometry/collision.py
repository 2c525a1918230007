"""Batched collision checking of a robot footprint among workspace obstacles, lifted into X.

Obstacles live in the configuration space C; a state ``x`` of the system collides when
its configuration ``q = x[config_indices]`` does, whatever its other components
(velocities) are: the obstacle region is lifted into the state space X (Fig. 4).

Convention: obstacles are closed and the free region is the *open* workspace rectangle
minus them, so a footprint that touches an obstacle or the workspace boundary is in
collision, and ``clearance > 0`` exactly when ``is_free``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import _kernels as K
from wf_mujoco.geometry.base import Footprint, as_states
from wf_mujoco.geometry.shapes import MAX_PIECE_VERTICES, Workspace, split_convex

__all__ = ["CollisionChecker", "TrajectoryCheck"]

# Broad-phase entries (state × footprint part × obstacle piece) per vectorised batch.
_PAIR_BUDGET = 2**21

# Pieces are grouped by vertex count and padded only to their group's largest, so that
# boxes and triangles do not pay for the 16-gons that cut up a fine circle; grouping
# costs numpy calls per batch, so it is used only when padding would more than double
# the vertices.
_GROUP_VERTICES = (4, MAX_PIECE_VERTICES)
_PAD_WASTE = 2.0


@dataclass(frozen=True)
class TrajectoryCheck:
    """Outcome of :meth:`CollisionChecker.check_trajectory`.

    Attributes:
        free: True iff every checked state is collision-free.
        first_collision: index ``i`` of the first segment ``states[i] → states[i+1]`` that
            holds a colliding checked state (0 if ``states[0]`` collides), else None.
        time_fraction: where in that segment the first colliding state lies, in [0, 1].
        state: that colliding interpolated state ``(n,)``, else None.
        checks: number of states checked.
    """

    free: bool
    first_collision: int | None
    time_fraction: float | None
    state: np.ndarray | None = field(compare=False)
    checks: int


class _Pieces:
    """Convex pieces ``[start, stop)`` of the scene, padded to ``Vm`` vertices (the
    group's largest), as vertex-first ``(Vm, M)`` arrays."""

    def __init__(self, pieces: list[np.ndarray], start: int) -> None:
        self.start, self.stop = start, start + len(pieces)
        vmax = max(len(p) for p in pieces)
        pv = np.empty((vmax, len(pieces), 2))
        for i, p in enumerate(pieces):
            pv[: len(p), i] = p
            pv[len(p) :, i] = p[-1]
        self.x, self.y = pv[..., 0].copy(), pv[..., 1].copy()
        # Edges of a padded ring: the real edges, zero-length ones, then the closing edge.
        self.edges = K.edges_of(self.x, self.y)
        ex, ey, inv2 = self.edges
        inv = np.sqrt(inv2)
        nx, ny = ey * inv, -ex * inv
        pad = inv2 == 0.0
        nx[pad] = np.broadcast_to(nx[:1], nx.shape)[pad]
        ny[pad] = np.broadcast_to(ny[:1], ny.shape)[pad]
        self.nx, self.ny = nx, ny
        # Self-projections one vertex at a time: a (Vm, M) temporary, never (Vm, Vm, M).
        self.plo, self.phi = np.full_like(nx, np.inf), np.full_like(nx, -np.inf)
        for j in range(vmax):
            proj = self.x[j] * nx + self.y[j] * ny
            np.minimum(self.plo, proj, out=self.plo)
            np.maximum(self.phi, proj, out=self.phi)
        self.lo, self.hi = pv.min(axis=0), pv.max(axis=0)

    def piece(self, o: np.ndarray) -> tuple:
        """Vertices, normals and self-projections of pieces ``o`` ``(Q,)`` (indices into
        the group), each ``(Vm, Q)``."""
        # np.take keeps the result C-ordered; fancy indexing x[:, o] would not.
        return tuple(
            np.take(a, o, axis=1) for a in (self.x, self.y, self.nx, self.ny, self.plo, self.phi)
        )

    def piece_edges(self, o: np.ndarray) -> tuple:
        return tuple(np.take(e, o, axis=1) for e in self.edges)


class _Scene:
    """Obstacles compiled for the fast path: convex pieces of at most
    ``MAX_PIECE_VERTICES`` vertices in groups by size (:class:`_Pieces`), and exact discs
    ``(K,)``. Memory and time are linear in the obstacles' vertices."""

    def __init__(self, workspace: Workspace) -> None:
        b = workspace.bounds
        self.bmin = np.array(b[:2])
        self.bmax = np.array(b[2:])
        pieces = [
            q
            for o in workspace.obstacles
            for p in o.convex_pieces
            for q in (split_convex(p) if len(p) > MAX_PIECE_VERTICES else (p,))
        ]
        circles = [c for o in workspace.obstacles for c in o.circles]
        self.m, self.k = len(pieces), len(circles)
        self.groups: list[_Pieces] = []
        sizes = [len(p) for p in pieces]
        single = max(sizes, default=0) * len(sizes) <= _PAD_WASTE * sum(sizes)
        lower, start = 0, 0
        for upper in _GROUP_VERTICES[-1:] if single else _GROUP_VERTICES:
            group = [p for p in pieces if lower < len(p) <= upper]
            if group:
                self.groups.append(_Pieces(group, start))
                start += len(group)
            lower = upper
        cr = np.asarray(circles, dtype=float).reshape(self.k, 3)
        self.dc, self.dr = cr[:, :2].copy(), cr[:, 2].copy()
        # (M + K, 2) boxes: the pieces in group order, then the discs.
        self.lo = np.concatenate([*(g.lo for g in self.groups), self.dc - self.dr[:, None]])
        self.hi = np.concatenate([*(g.hi for g in self.groups), self.dc + self.dr[:, None]])


class _Batch:
    """A footprint at ``B`` configurations, vertex-first, with per-primitive AABBs."""

    def __init__(self, footprint: Footprint, q: np.ndarray) -> None:
        parts = footprint.parts(q)
        self.p, d = footprint.polygon_count, footprint.disc_count
        lo, hi = [], []
        if self.p:
            n, v = q.shape[0], parts.polygons.shape[2]
            poly = np.moveaxis(parts.polygons, 2, 0).reshape(v, n * self.p, 2)
            axes = np.moveaxis(parts.normals, 2, 0).reshape(-1, n * self.p, 2)
            # Vertex-first (V, B·P) arrays, indexed by state · P + part.
            self.x, self.y = np.ascontiguousarray(poly[..., 0]), np.ascontiguousarray(poly[..., 1])
            self.ax = np.ascontiguousarray(axes[..., 0])
            self.ay = np.ascontiguousarray(axes[..., 1])
            lo.append(np.stack([self.x.min(axis=0), self.y.min(axis=0)], -1).reshape(n, -1, 2))
            hi.append(np.stack([self.x.max(axis=0), self.y.max(axis=0)], -1).reshape(n, -1, 2))
        if d:
            self.dc, self.dr = parts.disc_centres, parts.disc_radii
            lo.append(self.dc - self.dr[None, :, None])
            hi.append(self.dc + self.dr[None, :, None])
        self.lo = lo[0] if len(lo) == 1 else np.concatenate(lo, axis=1)  # (B, F, 2)
        self.hi = hi[0] if len(hi) == 1 else np.concatenate(hi, axis=1)

    def polygon(self, s: np.ndarray, f: np.ndarray) -> tuple:
        """Vertices and axes of polygon parts ``f`` of states ``s``, each ``(V, Q)``/``(A, Q)``."""
        i = s * self.p + f
        return tuple(np.take(a, i, axis=1) for a in (self.x, self.y, self.ax, self.ay))

    def disc(self, s: np.ndarray, f: np.ndarray) -> tuple:
        """Centres ``(Q, 2)`` and radii ``(Q,)`` of disc parts (footprint index ``f``)."""
        return self.dc[s, f - self.p], self.dr[f - self.p]


class CollisionChecker:
    """Collision checks of ``footprint`` in ``workspace`` for states ``(..., n)``.

    Args:
        workspace: bounds and obstacles.
        footprint: the robot's shape at ``q = states[..., config_indices]``.
        config_indices: the state components forming ``q``, e.g. ``(0, 1, 2)`` for a car
            or ``(0, 1)`` for a point mass whose state also holds velocities.
        angle_indices: state components wrapped to (−π, π] when interpolating
            trajectories; default the footprint's heading components.
        chunk_size: most states per vectorised batch; batches also shrink so that the
            broad phase holds at most about 2²¹ (state, part, obstacle piece) entries.

    Touching an obstacle or the workspace boundary counts as collision. The fast path
    (:meth:`is_free`, :meth:`clearance`) is numpy: convex obstacle pieces (of at most 16
    vertices; larger ones are cut) and exact discs, an AABB broad phase, then the
    separating axis theorem and exact circle tests. Set-up time and memory are linear in
    the obstacles' vertices, which a :class:`Workspace` bounds by ``MAX_VERTICES``.
    :attr:`collision_checks` counts the states checked by the fast path.
    """

    def __init__(
        self,
        workspace: Workspace,
        footprint: Footprint,
        config_indices: Sequence[int],
        angle_indices: Sequence[int] | None = None,
        *,
        chunk_size: int = 4096,
    ) -> None:
        if not isinstance(workspace, Workspace):
            raise ConfigError(f"workspace must be a Workspace; got {type(workspace).__name__}")
        if not isinstance(footprint, Footprint):
            raise ConfigError(f"footprint must be a Footprint; got {type(footprint).__name__}")
        self.workspace = workspace
        self.footprint = footprint
        self.config_indices = _indices(config_indices, "config_indices")
        footprint.check_config_dim(len(self.config_indices))
        headings = footprint.heading_components(len(self.config_indices))
        self._heading_state = tuple(self.config_indices[h] for h in headings)
        self.angle_indices = (
            self._heading_state
            if angle_indices is None
            else _indices(angle_indices, "angle_indices")
        )
        if int(chunk_size) < 1:
            raise ConfigError(f"chunk_size must be >= 1 state; got {chunk_size}")
        self.chunk_size = int(chunk_size)
        self.collision_checks = 0
        self._cfg = np.asarray(self.config_indices)
        self._min_dim = 1 + max(self.config_indices + self.angle_indices)
        self._scene = _Scene(workspace)
        pairs = (footprint.polygon_count + footprint.disc_count) * max(
            1, self._scene.m + self._scene.k
        )
        self._rows = min(self.chunk_size, max(16, _PAIR_BUDGET // pairs))
        self._reference: tuple | None = None

    # ------------------------------------------------------------------ fast path

    def is_free(self, states: np.ndarray) -> np.ndarray | bool:
        """Whether each state is collision-free: states ``(..., n)`` → bool ``(...)``.

        Free means the footprint lies strictly inside the workspace bounds and meets no
        obstacle; touching either counts as collision. A ``(n,)`` input gives a Python
        bool. Raises InvalidStateError on NaN/inf.
        """
        x = as_states(states, self._min_dim)
        flat = x.reshape(-1, x.shape[-1])
        out = np.empty(len(flat), dtype=bool)
        for s in range(0, len(flat), self._rows):
            out[s : s + self._rows] = self._free_chunk(flat[s : s + self._rows, self._cfg])
        self.collision_checks += len(flat)
        return bool(out[0]) if x.ndim == 1 else out.reshape(x.shape[:-1])

    def clearance(self, states: np.ndarray) -> np.ndarray | float:
        """Signed clearance (m): states ``(..., n)`` → ``(...)``.

        ``> 0``: the exact Euclidean distance from the footprint to the nearest obstacle
        or to the workspace boundary. ``≤ 0``: in collision (0 = touching), minus a
        penetration depth: the largest over obstacle pieces of the exact minimal
        translation distance between a footprint part and a convex piece (for a
        non-convex obstacle, or a convex one of more than 16 vertices, which is cut into
        pieces of at most 16, the max over its pieces: a lower bound on the true depth),
        or the largest distance by which a part pokes out of the bounds.
        """
        x = as_states(states, self._min_dim)
        flat = x.reshape(-1, x.shape[-1])
        out = np.empty(len(flat))
        for s in range(0, len(flat), self._rows):
            out[s : s + self._rows] = self._clearance_chunk(flat[s : s + self._rows, self._cfg])
        self.collision_checks += len(flat)
        return float(out[0]) if x.ndim == 1 else out.reshape(x.shape[:-1])

    def _pairs(self, batch: _Batch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate (state, footprint primitive, obstacle primitive) index triples whose
        AABBs overlap (touching included)."""
        sc, flo, fhi = self._scene, batch.lo, batch.hi
        hit = flo[:, :, None, 0] <= sc.hi[None, None, :, 0]
        hit &= fhi[:, :, None, 0] >= sc.lo[None, None, :, 0]
        hit &= flo[:, :, None, 1] <= sc.hi[None, None, :, 1]
        hit &= fhi[:, :, None, 1] >= sc.lo[None, None, :, 1]
        return np.nonzero(hit)

    def _free_chunk(self, q: np.ndarray) -> np.ndarray:
        sc = self._scene
        batch = _Batch(self.footprint, q)
        free = (batch.lo > sc.bmin).all(axis=(1, 2)) & (batch.hi < sc.bmax).all(axis=(1, 2))
        if sc.m + sc.k == 0:
            return free
        s, f, o = self._pairs(batch)
        keep = free[s]
        s, f, o = s[keep], f[keep], o[keep]
        hit = np.zeros(len(s), dtype=bool)
        for sel, kind, group in self._split(f, o):
            hit[sel] = self._narrow(kind, group, batch, s[sel], f[sel], o[sel], signed=False)
        free[s[hit]] = False
        return free

    def _clearance_chunk(self, q: np.ndarray) -> np.ndarray:
        sc = self._scene
        batch = _Batch(self.footprint, q)
        flo, fhi = batch.lo, batch.hi
        out = np.minimum((flo - sc.bmin).min(axis=(1, 2)), (sc.bmax - fhi).min(axis=(1, 2)))
        n_obs = sc.m + sc.k
        if n_obs == 0:
            return out
        dlo = np.maximum(sc.lo[None, None, :, :] - fhi[:, :, None, :], 0.0)
        dhi = np.maximum(flo[:, :, None, :] - sc.hi[None, None, :, :], 0.0)
        gap = np.maximum(dlo, dhi)
        lb2 = (gap[..., 0] ** 2 + gap[..., 1] ** 2).reshape(len(q), -1)  # (B, F·O)
        # Exact distance to the nearest AABB first: a tight bound that prunes the rest.
        s = np.arange(len(q))
        best = np.argmin(lb2, axis=1)
        out = np.minimum(out, self._signed(batch, s, best // n_obs, best % n_obs))
        thr = np.maximum(out, 0.0)
        cand = lb2 <= (thr * thr)[:, None]
        cand[s, best] = False
        s, fo = np.nonzero(cand)
        np.minimum.at(out, s, self._signed(batch, s, fo // n_obs, fo % n_obs))
        return out

    def _signed(self, batch: _Batch, s: np.ndarray, f: np.ndarray, o: np.ndarray) -> np.ndarray:
        sd = np.empty(len(s))
        for sel, kind, group in self._split(f, o):
            sd[sel] = self._narrow(kind, group, batch, s[sel], f[sel], o[sel], signed=True)
        return sd

    def _split(self, f: np.ndarray, o: np.ndarray):
        """Masks of the pair kinds: polygon part × piece (per group), × disc; disc part ×
        piece (per group), × disc."""
        sc = self._scene
        fp, od = f < self.footprint.polygon_count, o >= sc.m
        for g in sc.groups:
            og = ~od if len(sc.groups) == 1 else (o >= g.start) & (o < g.stop)
            for sel, kind in ((fp & og, "pp"), (~fp & og, "dp")):
                if sel.any():
                    yield sel, kind, g
        for sel, kind in ((fp & od, "pk"), (~fp & od, "dk")):
            if sel.any():
                yield sel, kind, None

    def _narrow(
        self,
        kind: str,
        group: _Pieces | None,
        batch: _Batch,
        s: np.ndarray,
        f: np.ndarray,
        o: np.ndarray,
        *,
        signed: bool,
    ) -> np.ndarray:
        sc = self._scene
        if group is not None:
            o = o - group.start
        if kind == "pp":
            a, b = batch.polygon(s, f), group.piece(o)
            if signed:
                return K.sat_signed_distance(a, b, group.piece_edges(o))
            return K.sat_collide(a, b)
        fn = K.circle_polygon_signed_distance if signed else K.circle_polygon_collide
        if kind == "dp":
            c, r = batch.disc(s, f)
            x, y = np.take(group.x, o, axis=1), np.take(group.y, o, axis=1)
            return fn(c[:, 0], c[:, 1], r, x, y, group.piece_edges(o))
        if kind == "pk":
            x, y = batch.polygon(s, f)[:2]
            c, r = sc.dc[o - sc.m], sc.dr[o - sc.m]
            return fn(c[:, 0], c[:, 1], r, x, y, K.edges_of(x, y))
        c, r = batch.disc(s, f)
        fn = K.circle_circle_signed_distance if signed else K.circle_circle_collide
        return fn(c, r, sc.dc[o - sc.m], sc.dr[o - sc.m])

    # ------------------------------------------------------------- reference path

    def is_free_reference(self, states: np.ndarray) -> np.ndarray | bool:
        """:meth:`is_free` computed with shapely (slow, independent; for tests).

        Polygonal obstacles are used undecomposed; discs (obstacles and footprint parts)
        as exact circles through point distances. Not counted in :attr:`collision_checks`.
        """
        x = as_states(states, self._min_dim)
        flat = x.reshape(-1, x.shape[-1])
        out = np.empty(len(flat), dtype=bool)
        step = 16 * self._rows
        for s in range(0, len(flat), step):
            out[s : s + step] = self._free_reference(flat[s : s + step, self._cfg])
        return bool(out[0]) if x.ndim == 1 else out.reshape(x.shape[:-1])

    def _reference_scene(self) -> tuple:
        if self._reference is None:
            obs = self.workspace.obstacles
            polys = [o.shapely for o in obs if not o.circles]
            circles = np.array([c for o in obs for c in o.circles], dtype=float).reshape(-1, 3)
            pts = shapely.points(circles[:, :2])
            self._reference = (
                shapely.STRtree(polys),
                shapely.STRtree(pts),
                pts,
                circles[:, 2],
                self.workspace.bounds_polygon,
            )
        return self._reference

    def _free_reference(self, q: np.ndarray) -> np.ndarray:
        poly_tree, disc_tree, disc_pts, disc_r, box = self._reference_scene()
        n = len(q)
        parts = self.footprint.parts(q)
        free = np.ones(n, dtype=bool)
        rmax = float(disc_r.max()) if len(disc_r) else 0.0
        p, d = self.footprint.polygon_count, self.footprint.disc_count
        if p:
            geoms = shapely.polygons(parts.polygons.reshape(n * p, -1, 2))
            owner = np.repeat(np.arange(n), p)
            free &= shapely.contains_properly(box, geoms).reshape(n, p).all(axis=1)
            i, _ = poly_tree.query(geoms, predicate="intersects")
            free[owner[i]] = False
            i, j = disc_tree.query(geoms, predicate="dwithin", distance=rmax)
            near = shapely.distance(geoms[i], disc_pts[j]) <= disc_r[j]
            free[owner[i[near]]] = False
        if d:
            pts = shapely.points(parts.disc_centres.reshape(n * d, 2))
            r = np.tile(parts.disc_radii, n)
            owner = np.repeat(np.arange(n), d)
            inside = shapely.contains_properly(box, pts) & (shapely.distance(pts, box.exterior) > r)
            free &= inside.reshape(n, d).all(axis=1)
            i, _ = poly_tree.query(pts, predicate="dwithin", distance=r)
            free[owner[i]] = False
            i, j = disc_tree.query(pts, predicate="dwithin", distance=r + rmax)
            near = shapely.distance(pts[i], disc_pts[j]) <= r[i] + disc_r[j]
            free[owner[i[near]]] = False
        return free

    # ----------------------------------------------------------------- trajectories

    def check_trajectory(
        self,
        states: np.ndarray,
        resolution: float,
        angle_weight: float | Sequence[float] | None = None,
    ) -> TrajectoryCheck:
        """Check a state sequence ``(T, n)`` and the straight segments between its states.

        Each segment ``states[i] → states[i+1]`` is interpolated linearly (components in
        :attr:`angle_indices` along the shorter arc) into ``ceil(L / resolution)`` equal
        steps, with ``L = |Δ(x, y)| + Σ_h w_h |Δθ_h|`` over the footprint's headings and
        ``w_h = angle_weight`` (m/rad; default the footprint's sweep radii, a bound on how
        far a footprint point moves per radian). So between consecutive checked states no
        point of the footprint moves more than ``resolution`` metres. States are checked
        in order and checking stops at the first collision.

        Args:
            states: ``(T, n)`` with T ≥ 1.
            resolution: largest footprint displacement between checks, m, > 0.
            angle_weight: one radius for all headings or one per heading, m/rad.
        """
        x = as_states(states, self._min_dim)
        if x.ndim != 2 or len(x) == 0:
            raise InvalidStateError(
                f"check_trajectory takes states (T, n) with T >= 1; got shape {x.shape}"
            )
        res = float(resolution)
        if not (np.isfinite(res) and res > 0.0):
            raise ConfigError(f"resolution must be a finite distance > 0 m; got {resolution!r}")
        delta = x[1:] - x[:-1]
        ang = list(self.angle_indices)
        if ang:
            delta[:, ang] = wrap_angle(delta[:, ang])
        length = self._displacement(delta, self._angle_weights(angle_weight))
        steps = np.maximum(np.ceil(length / res), 1.0).astype(np.int64)
        if not self.is_free(x[0]):
            return TrajectoryCheck(False, 0, 0.0, x[0].copy(), 1)
        checks = 1
        ends = np.cumsum(steps)
        total = int(ends[-1]) if len(ends) else 0
        start, batch = 0, 64
        while start < total:
            stop = min(total, start + batch)
            k = np.arange(start, stop)
            seg = np.searchsorted(ends, k, side="right")
            frac = (k - (ends[seg] - steps[seg]) + 1) / steps[seg]
            pts = x[seg] + frac[:, None] * delta[seg]
            if ang:
                pts[:, ang] = wrap_angle(pts[:, ang])
            free = self.is_free(pts)
            checks += len(k)
            if not free.all():
                i = int(np.argmin(free))
                return TrajectoryCheck(False, int(seg[i]), float(frac[i]), pts[i].copy(), checks)
            start, batch = stop, min(2 * batch, self._rows)
        return TrajectoryCheck(True, None, None, None, checks)

    def displacement(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A bound [m] on how far any point of the footprint moves from ``a`` to ``b``.

        ``|Δ(x, y)| + Σ_h w_h |Δθ_h|`` with the footprint's sweep radii ``w_h`` (m/rad)
        and heading differences wrapped: the length :meth:`check_trajectory` divides into
        steps. ``a``, ``b`` ``(..., n)`` broadcast → ``(...)``.
        """
        delta = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        ang = list(self.angle_indices)
        if ang:
            delta[..., ang] = wrap_angle(delta[..., ang])
        return self._displacement(delta, self._angle_weights(None))

    def _displacement(self, delta: np.ndarray, weights: np.ndarray) -> np.ndarray:
        cfg = self.config_indices
        length = np.hypot(delta[..., cfg[0]], delta[..., cfg[1]])
        if self._heading_state:
            length = length + np.abs(delta[..., list(self._heading_state)]) @ weights
        return length

    def _angle_weights(self, angle_weight: float | Sequence[float] | None) -> np.ndarray:
        h = len(self._heading_state)
        if angle_weight is None:
            return np.asarray(self.footprint.sweep_radii(len(self.config_indices)), dtype=float)
        try:
            w = np.asarray(angle_weight, dtype=float)
        except (TypeError, ValueError):
            w = np.array([np.nan])
        if w.ndim == 0:
            w = np.full(h, float(w))
        if w.shape != (h,) or not (np.isfinite(w).all() and (w >= 0.0).all()):
            raise ConfigError(
                f"angle_weight must be one radius or {h} (one per heading), finite and >= 0 "
                f"m/rad; got {angle_weight!r}"
            )
        return w


def _indices(values: Sequence[int], name: str) -> tuple[int, ...]:
    try:
        idx = tuple(int(i) for i in values)
        ok = all(int(i) == i for i in values)
    except (TypeError, ValueError):
        idx, ok = (), False
    if not ok or any(i < 0 for i in idx) or len(set(idx)) != len(idx):
        raise ConfigError(f"{name} must be distinct non-negative state indices; got {values!r}")
    return idx
