"""Incremental sampling and searching (Section II-C, Fig. 8): kinodynamic RRTs.

Search trees grow by selecting a vertex and applying the incremental simulator to a
control; a motion that stays free becomes an edge. Three directions, as in Fig. 8:

- :class:`RRT` grows forward from x_I and tests the goal region along every motion, so
  no boundary-value problem (BVP) arises (Fig. 8a);
- :class:`BackwardRRT` grows from states sampled in the goal with the reversed-time
  dynamics ẋ = −f(x, u) and needs a BVP to reach x_I exactly (Fig. 8c);
- :class:`BidirectionalRRT` grows both and connects them with a BVP (Fig. 8d).

A BVP is solved by a ``connect`` hook ``(problem, x_from, x_to, rng) → Connection | None``:
:class:`ShootingConnect` by default (random control sequences refined by the
cross-entropy method and Gauss–Newton), exact steering where
:mod:`wf_mujoco.planning.steering` provides it; a CasADi BVP solver can be plugged in.
Every solution is rebuilt by replaying its actions forward through ``system.step``, its
motions checked again and its end tested in the goal, so a backward or bidirectional
solution is as exact as a forward one.

Trees are growable numpy arrays; :class:`NearestNeighbors` finds nearest vertices with a
k-d tree on weighted, angle-periodic coordinates plus a scan of the newest vertices (the
same answer as brute force), or by brute force under any other metric. Each iteration
draws a batch of samples and propagates all their candidate controls in one call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from scipy.spatial import cKDTree

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, WfError
from wf_mujoco.planning import steering
from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SOLVED,
    Budget,
    Clock,
    Planner,
    PlannerStats,
    PlanningProblem,
    Solution,
    no_solution,
    replay,
)
from wf_mujoco.planning.metrics import Metric, WeightedEuclidean, make_metric, weighted_euclidean

__all__ = [
    "RRT",
    "BackwardRRT",
    "BidirectionalRRT",
    "Connection",
    "NearestNeighbors",
    "ShootingConnect",
    "StateSampler",
    "Tree",
    "default_connect",
    "default_metric",
    "integrate",
    "resolve_metric",
]

MetricFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


# --- metrics ---------------------------------------------------------------------------


def default_metric(system) -> WeightedEuclidean:
    """The weighted Euclidean metric (:mod:`wf_mujoco.planning.metrics`) with scales 1 for
    positions, the turning radius [m/rad] (else 1, clipped to [0.5, 3]) for angles and
    1 [s] for the other components (velocities); weights are the squared scales."""
    scale = np.ones(system.state_dim)
    radius = float(getattr(system, "turning_radius", 1.0) or 1.0)
    for i in system.angle_indices:
        scale[i] = min(max(radius, 0.5), 3.0)
    return weighted_euclidean(system, scale**2)


def resolve_metric(metric: Any, system) -> MetricFn:
    """A metric from ``None`` (:func:`default_metric`), a name of
    :func:`~wf_mujoco.planning.metrics.make_metric` or a callable ``(a (N, n), b (n,)) →
    (N,)`` (the cost from each ``a`` to ``b``)."""
    if metric is None:
        return default_metric(system)
    if isinstance(metric, str):
        return make_metric(metric, system)
    if not callable(metric):
        raise ConfigError(f"metric must be None, a name or a callable; got {metric!r}")
    return metric


def _distances_to(
    metric: MetricFn, states: np.ndarray, targets: np.ndarray, reverse: bool = False
) -> np.ndarray:
    """ρ(states[b, k], targets[b]) ``(B, K)`` for ``states`` ``(B, K, n)``, ``targets``
    ``(B, n)``; with ``reverse`` ρ(targets[b], states[b, k]) (a backward tree). One metric
    call per target unless the metric broadcasts."""
    if isinstance(metric, Metric):  # broadcasts over leading axes
        t = targets[:, None, :]
        return metric(t, states) if reverse else metric(states, t)
    rows = [
        np.asarray(metric(t, s) if reverse else metric(s, t), dtype=float)
        for s, t in zip(states, targets, strict=True)
    ]
    return np.stack(rows)


# --- nearest neighbours ----------------------------------------------------------------


class _Growable:
    """A numpy array that doubles its capacity along axis 0."""

    def __init__(self, shape: tuple[int, ...], dtype=float, capacity: int = 1024, fill=0):
        self.data = np.full((capacity, *shape), fill, dtype=dtype)
        self.size = 0
        self._fill = fill

    def extend(self, values: np.ndarray) -> np.ndarray:
        k = len(values)
        if self.size + k > len(self.data):
            cap = max(2 * len(self.data), self.size + k)
            new = np.full((cap, *self.data.shape[1:]), self._fill, dtype=self.data.dtype)
            new[: self.size] = self.data[: self.size]
            self.data = new
        idx = np.arange(self.size, self.size + k)
        self.data[self.size : self.size + k] = values
        self.size += k
        return idx

    @property
    def view(self) -> np.ndarray:
        return self.data[: self.size]


class NearestNeighbors:
    """Nearest points under ``metric`` among a growing set that may lose points.

    With a :class:`~wf_mujoco.planning.metrics.WeightedEuclidean` metric the points are
    embedded as ``√w ⊙ x`` with angle axes periodic (period 2π√w), indexed by a cKDTree
    rebuilt as the set grows; points added since the last build, and removed points, are
    handled by direct scans. Other metrics are evaluated by brute force, ``metric(points,
    query)``. Either way the answer equals a brute-force scan (up to ties).

    Args:
        metric: ``(a (N, n), b (n,)) → (N,)``, the cost from each point to the query.
        dim: n.
        reverse: rank points by the cost from the query to them instead (for a backward
            tree; the metric must then broadcast ``(n,)`` against ``(N, n)``).
    """

    def __init__(self, metric: MetricFn, dim: int, reverse: bool = False):
        self.metric = metric
        self.dim = dim
        self.reverse = bool(reverse)
        self._kd_ok = isinstance(metric, WeightedEuclidean) and metric.dim == dim
        if self._kd_ok:
            self._w = np.sqrt(metric.weights)
            ang = [i for i in metric.angle_indices if self._w[i] > 0]
            self._period = np.zeros(dim)
            self._period[ang] = 2.0 * math.pi * self._w[ang]
            self._ang = np.asarray(ang, dtype=int)
        self._x = _Growable((dim,))
        self._z = _Growable((dim,))
        self._alive = _Growable((), dtype=bool, fill=False)
        self._kd: cKDTree | None = None
        self._kd_count = 0
        self._dead = 0

    def __len__(self) -> int:
        return self._x.size - self._dead

    def _cost(self, points: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self.metric(q, points) if self.reverse else self.metric(points, q)

    def _embed(self, x: np.ndarray) -> np.ndarray:
        z = x * self._w
        if len(self._ang):
            p = self._period[self._ang]
            za = np.mod(z[:, self._ang], p)
            z[:, self._ang] = np.where(za >= p, 0.0, za)
        return z

    def add(self, x: np.ndarray) -> np.ndarray:
        """Add points ``(k, n)``; returns their indices ``(k,)`` (0, 1, ... in order)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        idx = self._x.extend(x)
        self._alive.extend(np.ones(len(x), dtype=bool))
        if self._kd_ok:
            self._z.extend(self._embed(x))
            tail = self._x.size - self._kd_count
            if tail > max(256, self._kd_count // 4):
                self._rebuild()
        return idx

    def remove(self, idx: np.ndarray | int) -> None:
        """Drop points by index (they are never returned again)."""
        idx = np.atleast_1d(idx)
        alive = self._alive.data
        self._dead += int(alive[idx].sum())
        alive[idx] = False
        if self._kd_ok and self._dead > max(256, self._x.size // 2):
            self._rebuild()

    def _rebuild(self) -> None:
        self._kd_count = self._x.size
        z = self._z.view
        alive = self._alive.view
        self._kd_index = np.flatnonzero(alive)
        self._kd = cKDTree(z[self._kd_index], boxsize=self._period) if len(self._kd_index) else None

    def _tail_distances(self, zq: np.ndarray, lo: int) -> np.ndarray:
        """Embedded distances ``(B, T)`` from queries to points ``lo..size``."""
        d = zq[:, None, :] - self._z.view[lo:][None]
        if len(self._ang):
            p = self._period[self._ang]
            da = d[..., self._ang]
            d[..., self._ang] = da - p * np.round(da / p)
        return np.sqrt(np.einsum("bti,bti->bt", d, d))

    def nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Indices ``(B,)`` and distances ``(B,)`` of the nearest live point to each query
        ``(B, n)``; index −1 and distance inf when the set is empty."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        best_i = np.full(len(q), -1)
        best_d = np.full(len(q), np.inf)
        if len(self) == 0:
            return best_i, best_d
        if not self._kd_ok:
            alive = np.flatnonzero(self._alive.view)
            pts = self._x.view[alive]
            for b in range(len(q)):
                d = np.asarray(self._cost(pts, q[b]), dtype=float)
                j = int(np.argmin(d))
                best_i[b], best_d[b] = alive[j], d[j]
            return best_i, best_d
        zq = self._embed(q.copy())
        if self._kd is not None:
            k = min(len(self._kd_index), 1 if self._dead == 0 else 8)
            d, j = self._kd.query(zq, k=k)
            d, j = d.reshape(len(q), k), j.reshape(len(q), k)
            idx = self._kd_index[j]
            ok = self._alive.view[idx]
            first = np.argmax(ok, axis=1)
            has = ok[np.arange(len(q)), first]
            best_i = np.where(has, idx[np.arange(len(q)), first], -1)
            best_d = np.where(has, d[np.arange(len(q)), first], np.inf)
            if not has.all():  # all k candidates dead: scan the indexed live points
                miss = np.flatnonzero(~has)
                live = self._kd_index[self._alive.view[self._kd_index]]
                if len(live):
                    dd = self._scan(zq[miss], live)
                    jj = np.argmin(dd, axis=1)
                    best_i[miss], best_d[miss] = live[jj], dd[np.arange(len(miss)), jj]
        lo = self._kd_count
        if self._x.size > lo:
            dd = self._tail_distances(zq, lo)
            dd[:, ~self._alive.view[lo:]] = np.inf
            jj = np.argmin(dd, axis=1)
            dj = dd[np.arange(len(q)), jj]
            better = dj < best_d
            best_i[better], best_d[better] = lo + jj[better], dj[better]
        return best_i, best_d

    def _scan(self, zq: np.ndarray, idx: np.ndarray) -> np.ndarray:
        d = zq[:, None, :] - self._z.view[idx][None]
        if len(self._ang):
            p = self._period[self._ang]
            da = d[..., self._ang]
            d[..., self._ang] = da - p * np.round(da / p)
        return np.sqrt(np.einsum("bti,bti->bt", d, d))

    def within(self, q: np.ndarray, radius: float) -> np.ndarray:
        """Indices (ascending) of the live points within ``radius`` of ``q`` ``(n,)``."""
        q = np.asarray(q, dtype=float)
        if len(self) == 0:
            return np.zeros(0, dtype=int)
        if not self._kd_ok:
            alive = np.flatnonzero(self._alive.view)
            d = np.asarray(self._cost(self._x.view[alive], q), dtype=float)
            return alive[d <= radius]
        zq = self._embed(q[None].copy())
        found = []
        if self._kd is not None:
            j = self._kd.query_ball_point(zq[0], radius)
            if j:
                idx = self._kd_index[np.asarray(j)]
                found.append(idx[self._alive.view[idx]])
        lo = self._kd_count
        if self._x.size > lo:
            dd = self._tail_distances(zq, lo)[0]
            sel = np.flatnonzero((dd <= radius) & self._alive.view[lo:])
            found.append(lo + sel)
        return np.sort(np.concatenate(found)) if found else np.zeros(0, dtype=int)


# --- trees -----------------------------------------------------------------------------


class Tree:
    """A search tree as growable arrays, one row per vertex.

    Attributes (views of the first ``size`` rows):
        states: ``(N, n)`` vertex states.
        parent: ``(N,)`` parent index, −1 for a root.
        actions: ``(N, m)`` the action held along the edge from the parent (for a
            backward tree: the forward action that drives this vertex to its parent).
        durations: ``(N,)`` seconds the action is held.
        cost: ``(N,)`` seconds from the root along the tree.
    """

    def __init__(self, n: int, m: int, capacity: int = 1024):
        self._x = _Growable((n,), capacity=capacity)
        self._p = _Growable((), dtype=np.int64, capacity=capacity, fill=-1)
        self._u = _Growable((m,), capacity=capacity)
        self._d = _Growable((), capacity=capacity)
        self._c = _Growable((), capacity=capacity)

    @property
    def size(self) -> int:
        return self._x.size

    def __len__(self) -> int:
        return self._x.size

    def add(
        self,
        states: np.ndarray,
        parent: np.ndarray,
        actions: np.ndarray,
        durations: np.ndarray,
        cost: np.ndarray,
    ) -> np.ndarray:
        """Append vertices; returns their indices ``(k,)``."""
        states = np.atleast_2d(states)
        k = len(states)
        idx = self._x.extend(states)
        self._p.extend(np.broadcast_to(parent, (k,)))
        self._u.extend(np.broadcast_to(actions, (k, self._u.data.shape[1])))
        self._d.extend(np.broadcast_to(durations, (k,)))
        self._c.extend(np.broadcast_to(cost, (k,)))
        return idx

    states = property(lambda self: self._x.view)
    parent = property(lambda self: self._p.view)
    actions = property(lambda self: self._u.view)
    durations = property(lambda self: self._d.view)
    cost = property(lambda self: self._c.view)

    def path(self, i: int) -> np.ndarray:
        """Vertex indices from the root to ``i``."""
        out = [int(i)]
        parent = self._p.data
        while parent[out[-1]] >= 0:
            out.append(int(parent[out[-1]]))
        return np.array(out[::-1])

    def edges_to(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Actions ``(K, m)`` and durations ``(K,)`` of the edges from the root to ``i``."""
        p = self.path(i)[1:]
        return self._u.data[p].copy(), self._d.data[p].copy()


# --- sampling --------------------------------------------------------------------------


class StateSampler:
    """Uniform states in a box, or in the goal region with probability ``goal_bias``.

    The box is the workspace bounds for the planar position, [−π, π] for angles, the
    state bounds elsewhere, and ``±extent`` around 0 (widened to hold x_I and the goal
    centre) where a component is unbounded.

    Args:
        problem: the planning problem.
        goal_bias: probability of a goal sample, in [0, 1].
        extent: half-width of unbounded non-position components (velocities).
        bounds: ``(lower (n,), upper (n,))`` overriding the box.
    """

    def __init__(
        self,
        problem: PlanningProblem,
        goal_bias: float = 0.05,
        *,
        extent: float = 2.0,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        if not 0.0 <= goal_bias <= 1.0:
            raise ConfigError(f"goal_bias must be in [0, 1]; got {goal_bias!r}")
        self.goal_bias = float(goal_bias)
        sys_ = problem.system
        if bounds is not None:
            lo, hi = (np.asarray(b, dtype=float).copy() for b in bounds)
        else:
            lo, hi = sys_.state_lower.copy(), sys_.state_upper.copy()
            ws = getattr(problem.model.checker, "workspace", None)
            ix = list(sys_.config_indices[:2])
            if ws is not None and len(ix) == 2:
                b = ws.bounds
                lo[ix] = np.maximum(lo[ix], b[:2])
                hi[ix] = np.minimum(hi[ix], b[2:])
            ang = list(sys_.angle_indices)
            lo[ang], hi[ang] = -math.pi, math.pi
            reach = np.maximum(np.abs(problem.start), np.abs(problem.goal.center)) + extent
            lo = np.where(np.isfinite(lo), lo, -reach)
            hi = np.where(np.isfinite(hi), hi, reach)
        if lo.shape != (sys_.state_dim,) or not (np.isfinite(lo).all() and (hi >= lo).all()):
            raise ConfigError(f"sampling bounds must be finite (n,) with lower <= upper; got {lo}")
        self.lower, self.upper = lo, hi
        g = problem.goal
        self.goal = g
        glo, ghi = g.center - g.tolerance, g.center + g.tolerance
        self.goal_lower = np.where(np.isfinite(glo), np.maximum(glo, lo), lo)
        self.goal_upper = np.where(np.isfinite(ghi), np.minimum(ghi, hi), hi)
        for i in g.angle_indices:  # an angle box is compared on the circle: keep it whole
            if np.isfinite(g.tolerance[i]):
                self.goal_lower[i], self.goal_upper[i] = glo[i], ghi[i]
        self.goal_upper = np.maximum(self.goal_upper, self.goal_lower)

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``(size, n)`` states: uniform in the box, goal samples mixed in."""
        x = rng.uniform(self.lower, self.upper, size=(size, len(self.lower)))
        if self.goal_bias > 0:
            pick = rng.random(size) < self.goal_bias
            if pick.any():
                x[pick] = self.sample_goal(rng, int(pick.sum()))
        return x

    def sample_goal(self, rng: np.random.Generator, size: int, shrink: float = 1.0) -> np.ndarray:
        """``(size, n)`` states uniform in the goal box (scaled by ``shrink`` about its
        centre where the tolerance is finite), angles wrapped."""
        lo, hi = self.goal_lower, self.goal_upper
        c = self.goal.center
        fin = np.isfinite(self.goal.tolerance)
        lo = np.where(fin, c + shrink * (lo - c), lo)
        hi = np.where(fin, c + shrink * (hi - c), hi)
        x = rng.uniform(lo, hi, size=(size, len(lo)))
        ang = list(self.goal.angle_indices)
        if ang:
            x[:, ang] = wrap_angle(x[:, ang])
        return x


# --- integration and propagation --------------------------------------------------------


def integrate(
    system, x: np.ndarray, u: np.ndarray, t: np.ndarray | float, max_step: float | None = None
) -> np.ndarray:
    """States ``(N, n)`` after holding ``u`` ``(N, m)`` for signed durations ``t`` ``(N,)``
    [s] from ``x`` ``(N, n)``, by RK4 on f (negative ``t``: the reversed-time dynamics
    ẋ = −f). Substeps are at most ``max_step`` s long (default ``system.max_rk4_step``);
    angles wrapped. For the search only: solutions are replayed with ``system.step``."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    u = np.broadcast_to(np.asarray(u, dtype=float), (len(x), system.action_dim))
    t = np.broadcast_to(np.asarray(t, dtype=float), (len(x),))
    h_max = system.max_rk4_step if max_step is None else float(max_step)
    longest = float(np.abs(t).max()) if len(t) else 0.0
    if longest == 0.0:
        return x.copy()
    k = max(1, math.ceil(longest / h_max * (1.0 - 1e-12)))
    h = (t / k)[:, None]
    f = system.f
    for _ in range(k):
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return system.wrap(x)


class _Rollout:
    """Holds candidate controls for up to ``steps`` chunks of ``dt`` from many states.

    ``states[c, j]`` is the state after ``j + 1`` chunks of candidate ``c`` and
    ``ok[c, j]`` whether the whole motion up to it is free. Forward chunks use the
    model's incremental simulator (``system.step``, collision checks along the motion);
    backward chunks integrate ẋ = −f and check samples at the model's resolution.
    """

    def __init__(self, model, backward: bool = False, max_step: float = 0.05):
        self.model = model
        self.backward = backward
        self.max_step = max_step
        self._pieces = 4

    def __call__(
        self, x: np.ndarray, u: np.ndarray, dt: float, steps: np.ndarray | int
    ) -> tuple[np.ndarray, np.ndarray]:
        n_c = len(x)
        steps = np.broadcast_to(np.asarray(steps), (n_c,))
        jmax = int(steps.max()) if n_c else 0
        states = np.zeros((n_c, max(jmax, 1), x.shape[1]))
        ok = np.zeros((n_c, max(jmax, 1)), dtype=bool)
        alive = np.ones(n_c, dtype=bool)
        cur = x
        for j in range(jmax):
            alive &= steps > j
            rows = np.flatnonzero(alive)
            if not len(rows):
                break
            end, valid = self._chunk(cur[rows], u[rows], dt)
            states[rows, j] = end
            ok[rows, j] = valid
            alive[rows] &= valid
            cur = states[:, j]
        return states, ok

    def _chunk(self, x: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        model = self.model
        if not self.backward:
            step = model.propagate(x, u, dt)
            return step.states, step.valid
        sys_ = model.system
        checker = model.checker
        while True:
            p = self._pieces
            samples = [x]
            cur = x
            for _ in range(p):
                cur = integrate(sys_, cur, u, -dt / p, self.max_step)
                samples.append(cur)
            pts = np.stack(samples, axis=1)
            gap = checker.displacement(pts[:, :-1], pts[:, 1:])
            worst = float(gap.max()) if gap.size else 0.0
            if worst <= model.resolution or p >= 1024:
                break
            self._pieces = min(1024, 2 ** math.ceil(math.log2(p * worst / model.resolution)))
        n = x.shape[1]
        valid = np.asarray(model.valid(pts[:, 1:].reshape(-1, n))).reshape(len(x), -1).all(axis=1)
        return pts[:, -1], valid


# --- BVP connections -------------------------------------------------------------------


@dataclass(frozen=True)
class Connection:
    """The answer to a BVP: actions ``(K, m)`` held for ``durations`` ``(K,)`` [s] drive
    ``start`` to ``end`` (by ``system.step``), ``error`` (metric) from the target."""

    actions: np.ndarray
    durations: np.ndarray
    end: np.ndarray
    error: float


ConnectFn = Callable[[PlanningProblem, np.ndarray, np.ndarray, np.random.Generator], Any]


class ShootingConnect:
    """A short BVP by shooting: drive ``x_from`` to ``x_to`` with ``pieces`` constant
    controls of free durations.

    ``samples`` random sequences (controls uniform in the bounds, durations uniform in
    [0, ``horizon`` / pieces]) are refined by ``rounds`` of the cross-entropy method and
    then by damped Gauss–Newton on the weighted residual (forward-difference Jacobians,
    evaluated in the same batch as each trial step); it gives up early when the
    cross-entropy stage leaves more than ``give_up`` of the initial distance. Success
    when the end state replayed with ``system.step`` is within ``tolerance`` (metric)
    and the motion is free.

    Args:
        pieces: constant-control pieces, ≥ 1 (3 suits the cars' CSC words).
        samples: sequences per cross-entropy round, ≥ 8.
        rounds: cross-entropy rounds.
        newton: Gauss–Newton iterations.
        tolerance: largest accepted end error (metric units).
        horizon: longest total duration [s].
        max_step: RK4 substep [s] of the search (the replay uses ``system.step``).
        give_up: fraction of the initial distance above which no refinement is tried.
    """

    def __init__(
        self,
        pieces: int = 3,
        samples: int = 64,
        rounds: int = 2,
        newton: int = 8,
        tolerance: float = 1e-3,
        horizon: float = 4.0,
        max_step: float = 0.25,
        give_up: float = 0.6,
    ):
        if pieces < 1 or samples < 8 or rounds < 0 or newton < 0:
            raise ConfigError(
                "ShootingConnect needs pieces >= 1, samples >= 8, rounds >= 0, newton >= 0"
            )
        if not (tolerance > 0 and horizon > 0 and max_step > 0 and give_up > 0):
            raise ConfigError("ShootingConnect needs tolerance, horizon, max_step, give_up > 0")
        self.pieces, self.samples, self.rounds, self.newton = pieces, samples, rounds, newton
        self.tolerance, self.horizon, self.max_step = float(tolerance), float(horizon), max_step
        self.give_up = float(give_up)

    def _simulate(self, system, x0: np.ndarray, params: np.ndarray) -> np.ndarray:
        m = system.action_dim
        x = np.repeat(x0[None], len(params), axis=0)
        for k in range(self.pieces):
            u = params[:, k * (m + 1) : k * (m + 1) + m]
            d = params[:, k * (m + 1) + m]
            x = integrate(system, x, u, d, self.max_step)
        return x

    def __call__(
        self,
        problem: PlanningProblem,
        x_from: np.ndarray,
        x_to: np.ndarray,
        rng: np.random.Generator,
    ) -> Connection | None:
        system = problem.system
        metric = default_metric(system)
        m, p = system.action_dim, self.pieces
        lo = np.tile(np.append(system.action_lower, 0.0), p)
        hi = np.tile(np.append(system.action_upper, self.horizon / p), p)

        scale = np.sqrt(metric.weights)

        def errors(par: np.ndarray) -> np.ndarray:
            return scale * metric.difference(self._simulate(system, x_from, par), x_to)

        params = rng.uniform(lo, hi, size=(self.samples, len(lo)))
        res = errors(params)
        cost = np.einsum("ij,ij->i", res, res)
        elite = max(4, self.samples // 8)
        for _ in range(self.rounds):
            best = params[np.argsort(cost)[:elite]]
            mu, sd = best.mean(axis=0), best.std(axis=0) + 1e-3 * (hi - lo)
            params = np.clip(rng.normal(mu, sd, size=params.shape), lo, hi)
            params[:elite] = best
            res = errors(params)
            cost = np.einsum("ij,ij->i", res, res)
        start = float(metric(x_from[None], x_to)[0])
        j = int(np.argmin(cost))
        if math.sqrt(cost[j]) > self.give_up * max(start, self.tolerance):
            return None
        par, c = self._gauss_newton(errors, params[j], lo, hi)
        if math.sqrt(c) > 10 * self.tolerance:
            return None
        u = par.reshape(p, m + 1)
        keep = u[:, m] > 1e-9
        actions, durations = u[keep, :m].copy(), u[keep, m].copy()
        if not len(durations):
            return None
        end = replay(system, x_from, actions, durations)
        error = float(metric(end[-1][None], x_to)[0])
        if error > self.tolerance or not _motion_free(problem.model, end, actions, durations):
            return None
        return Connection(actions, durations, end[-1], error)

    def _gauss_newton(self, errors, par, lo, hi) -> tuple[np.ndarray, float]:
        """Levenberg–Marquardt steps; each evaluation holds a trial and its probes."""
        scale = np.where(hi > lo, hi - lo, 1.0)
        eps = 1e-6 * scale
        rows = errors(np.vstack([par, par + np.diag(eps)]))
        r, jac = rows[0], ((rows[1:] - rows[0]) / eps[:, None]).T  # (n, P)
        c = float(r @ r)
        lam = 1e-3
        for _ in range(self.newton):
            if math.sqrt(c) <= 0.1 * self.tolerance:
                break
            a = jac.T @ jac
            step = np.linalg.solve(a + lam * np.diag(np.diag(a) + 1e-9), -(jac.T @ r))
            trial = np.clip(par + step, lo, hi)
            rows = errors(np.vstack([trial, trial + np.diag(eps)]))
            ct = float(rows[0] @ rows[0])
            if ct < c:
                par, r, c, lam = trial, rows[0], ct, lam * 0.3
                jac = ((rows[1:] - rows[0]) / eps[:, None]).T
            else:
                lam *= 10.0
        return par, c


def _steering_connect(system) -> ConnectFn | None:
    """Exact steering from :mod:`wf_mujoco.planning.steering` for this system, if any.

    Chosen by the system's tags (:data:`wf_mujoco.systems.base.TAGS`), not its name:

    * ``"car"`` and ``"reverses"`` (reeds-shepp, a simple-car with speed_min < 0):
      Reeds–Shepp paths (``path.actions(system)``);
    * ``"car"`` without ``"reverses"`` and speeds u_s ∈ [0, 1] m/s (dubins): Dubins paths,
      whose forward-only arcs at unit speed take as many seconds as metres, so the path
      length is the connection's time;
    * ``"point-mass"`` without ``"thrusters"`` and an ``accel_max`` (double-integrator:
      q̈ = u, |u_i| ≤ accel_max): the synchronised bang-bang profile.

    The result is replayed with ``system.step`` and its motions checked.
    """
    tags = getattr(system, "tags", frozenset())
    radius = getattr(system, "turning_radius", None)
    point_mass = False
    if "car" in tags and "reverses" in tags:

        def solver(a, b):
            return steering.reeds_shepp(a, b, radius)
    elif "car" in tags and system.speed_min == 0.0 and system.speed_max == 1.0:

        def solver(a, b):
            return steering.dubins(a, b, radius)
    elif "point-mass" in tags and "thrusters" not in tags and hasattr(system, "accel_max"):
        d = system.state_dim // 2
        point_mass = True

        def solver(a, b):
            return steering.bang_bang_synchronised(a[:d], a[d:], b[:d], b[d:], system.accel_max)
    else:
        return None

    def connect(problem, x_from, x_to, rng):
        try:
            path = solver(np.asarray(x_from), np.asarray(x_to))
            if point_mass:
                actions, durations = path.actions()
            else:
                actions, durations = path.actions(system)
        except (WfError, ValueError):  # no path between these states
            return None
        actions = np.atleast_2d(np.asarray(actions, dtype=float))
        durations = np.asarray(durations, dtype=float).reshape(-1)
        keep = durations > 1e-12
        actions, durations = actions[keep], durations[keep]
        if not len(durations):
            return None
        if (actions < system.action_lower - 1e-9).any() or (
            actions > system.action_upper + 1e-9
        ).any():
            return None
        end = replay(system, x_from, actions, durations)
        error = float(default_metric(system)(end[-1][None], x_to)[0])
        if error > 1e-6 or not _motion_free(problem.model, end, actions, durations):
            return None
        return Connection(actions, durations, end[-1], error)

    return connect


def default_connect(system) -> ConnectFn:
    """The BVP hook for ``system``: exact steering where :mod:`wf_mujoco.planning.steering`
    has it (Dubins, Reeds–Shepp, synchronised bang-bang), else :class:`ShootingConnect`
    (three pieces for systems with a heading, two otherwise)."""
    exact = _steering_connect(system)
    return exact if exact is not None else ShootingConnect(pieces=3 if system.angle_indices else 2)


def _motion_free(model, states: np.ndarray, actions: np.ndarray, durations: np.ndarray) -> bool:
    """Whether every motion ``states[k] → states[k+1]`` (action k held for durations[k])
    is free, checked by the model's incremental simulator (grouped by duration)."""
    if not len(durations):
        return bool(model.valid(states[0]))
    for d in np.unique(durations):
        rows = np.flatnonzero(durations == d)
        step = model.propagate(states[rows], actions[rows], float(d))
        if not step.valid.all():
            return False
    return True


# --- planners --------------------------------------------------------------------------

EXTENSIONS = ("random", "best-of-ud")
DURATIONS = ("fixed", "random", "prefix")


class _TreePlanner(Planner):
    """Shared parameters, extension step and solution assembly of the RRT family.

    Args:
        extend: ``"random"`` (``controls`` random controls) or ``"best-of-ud"`` (every
            action of U_d); the candidate ending closest to the sample is kept.
        controls: random controls tried per extension (``extend="random"``).
        duration: how long a candidate is held, in chunks of ``dt``: ``"fixed"`` (one
            chunk, Δt), ``"random"`` (uniform in 1..``steps``), or ``"prefix"`` (every
            prefix 1..``steps`` of the motion is a candidate).
        steps: most chunks per edge.
        dt: chunk length [s]; default the model's Δt (so durations are whole Δt).
        goal_bias: probability that a sample is drawn from the goal region (or, for a
            backward tree, is x_I).
        batch: samples drawn per iteration, all propagated in one call.
        metric: None (weighted Euclidean), a name from ``planning.metrics``, or a callable.
        sample_extent: half-width of unbounded sampled components (velocities).
        keep_tree: put the search tree(s) in ``stats.extra["tree"]`` (a :class:`Tree`;
            for the bidirectional RRT ``(forward, backward)``), for figures.
    """

    name: ClassVar[str] = ""

    def __init__(
        self,
        *,
        extend: str = "random",
        controls: int = 8,
        duration: str = "prefix",
        steps: int = 4,
        dt: float | None = None,
        goal_bias: float = 0.05,
        batch: int = 16,
        metric: Any = None,
        sample_extent: float = 2.0,
        keep_tree: bool = False,
    ):
        if extend not in EXTENSIONS:
            raise ConfigError(f"extend must be one of {', '.join(EXTENSIONS)}; got {extend!r}")
        if duration not in DURATIONS:
            raise ConfigError(f"duration must be one of {', '.join(DURATIONS)}; got {duration!r}")
        for key, v in (("controls", controls), ("steps", steps), ("batch", batch)):
            if not (isinstance(v, int) and v >= 1):
                raise ConfigError(f"{key} must be an integer >= 1; got {v!r}")
        if dt is not None and not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a number of seconds > 0 or None; got {dt!r}")
        if not 0.0 <= goal_bias <= 1.0:
            raise ConfigError(f"goal_bias must be in [0, 1]; got {goal_bias!r}")
        self.extend, self.controls, self.duration = extend, controls, duration
        self.steps = 1 if duration == "fixed" else steps
        self.dt, self.goal_bias, self.batch = dt, float(goal_bias), batch
        self.metric = metric
        self.sample_extent = float(sample_extent)
        self.keep_tree = bool(keep_tree)

    # -- the extension step of Fig. 8 -------------------------------------------------

    def _candidates(self, model, rng: np.random.Generator, count: int) -> np.ndarray:
        """Controls ``(count, k, m)`` to try from each of ``count`` selected vertices."""
        if self.extend == "best-of-ud":
            return np.broadcast_to(model.actions, (count, *model.actions.shape)).copy()
        return model.system.sample_actions(rng, (count, self.controls))

    def _extend(
        self,
        tree: Tree,
        nn: NearestNeighbors,
        rollout: _Rollout,
        targets: np.ndarray,
        near: np.ndarray,
        rng: np.random.Generator,
        dt: float,
        metric: MetricFn,
        goal=None,
    ) -> tuple[np.ndarray, int | None]:
        """Extend from vertices ``near`` ``(B,)`` toward ``targets`` ``(B, n)``.

        Returns the new vertex indices and, when ``goal`` is given and some motion entered
        it, the index of the cheapest vertex added in the goal (else None).
        """
        model = rollout.model
        b = len(near)
        u = self._candidates(model, rng, b)
        k = u.shape[1]
        src = np.repeat(near, k)
        u = u.reshape(b * k, -1)
        steps = self.steps
        if self.duration == "random":
            chunks = rng.integers(1, steps + 1, size=b * k)
        else:
            chunks = np.full(b * k, steps)
        states, ok = rollout(tree.states[src], u, dt, chunks)
        jmax = states.shape[1]
        if self.duration == "prefix":
            usable = ok
        else:
            usable = np.zeros_like(ok)
            usable[np.arange(b * k), chunks - 1] = ok[np.arange(b * k), chunks - 1]
        dist = _distances_to(
            metric, states.reshape(b, k * jmax, -1), targets, reverse=rollout.backward
        )
        dist[~usable.reshape(b, k * jmax)] = np.inf
        pick = np.argmin(dist, axis=1)
        good = np.isfinite(dist[np.arange(b), pick])
        rows = np.flatnonzero(good)
        cand = rows * k + pick[rows] // jmax
        chunk = pick[rows] % jmax
        new_x = states[cand, chunk]
        new_d = (chunk + 1) * dt
        new_c = tree.cost[src[cand]] + new_d
        idx = tree.add(new_x, src[cand], u[cand], new_d, new_c)
        nn.add(new_x)
        hit = None
        if goal is not None:
            inside = ok & np.asarray(goal.contains(states), dtype=bool).reshape(ok.shape)
            if inside.any():
                c_all = tree.cost[src][:, None] + (np.arange(jmax)[None] + 1) * dt
                c_all = np.where(inside, c_all, np.inf)
                flat_i = int(np.argmin(c_all))
                ci, cj = divmod(flat_i, jmax)
                mine = np.flatnonzero((cand == ci) & (chunk == cj))
                if len(mine):
                    hit = int(idx[mine[0]])
                else:
                    hit = int(
                        tree.add(states[ci, cj], src[ci], u[ci], (cj + 1) * dt, c_all[ci, cj])[0]
                    )
                    nn.add(states[ci, cj][None])
        return idx, hit

    # -- bookkeeping ------------------------------------------------------------------

    def _setup(self, problem: PlanningProblem):
        model = problem.model
        metric = resolve_metric(self.metric, model.system)
        sampler = StateSampler(problem, self.goal_bias, extent=self.sample_extent)
        dt = model.dt if self.dt is None else float(self.dt)
        return model, metric, sampler, dt

    def _stats(self, clock: Clock, model, checks0: int, iterations: int, nodes: int, **extra):
        return PlannerStats(
            self.name,
            time=clock.elapsed,
            iterations=iterations,
            nodes=nodes,
            collision_checks=model.collision_checks - checks0,
            extra=dict(extra),
        )

    def _batch(self, budget: Budget, iterations: int) -> int:
        b = self.batch
        if budget.iterations is not None:
            b = min(b, budget.iterations - iterations)
        return max(1, b)


def _trivial(problem: PlanningProblem, stats: PlannerStats) -> Solution:
    """The empty trajectory when x_I is already in the goal."""
    stats.time_to_first = stats.time
    stats.cost_history.append((stats.time, 0.0))
    m = problem.system.action_dim
    return Solution(
        SOLVED,
        problem.start[None].copy(),
        np.zeros((0, m)),
        np.zeros(0),
        0.0,
        stats,
        f"{problem.name}: the start is in the goal",
    )


def _verified(
    problem: PlanningProblem, actions: np.ndarray, durations: np.ndarray, check: bool
) -> np.ndarray | None:
    """States replayed from x_I with ``system.step`` if they end in the goal (and, with
    ``check``, every motion is free), else None."""
    states = replay(problem.system, problem.start, actions, durations)
    if not problem.goal.contains(states[-1]):
        return None
    if check and not _motion_free(problem.model, states, actions, durations):
        return None
    return states


def _solution(
    problem: PlanningProblem,
    states: np.ndarray,
    actions: np.ndarray,
    durations: np.ndarray,
    stats: PlannerStats,
    note: str = "",
) -> Solution:
    cost = float(np.sum(durations))
    msg = (
        f"{problem.name}: solved, {cost:.3g} s in {len(durations)} actions, "
        f"{stats.nodes} nodes, {stats.iterations} iterations{note}"
    )
    return Solution(SOLVED, states, actions, durations, cost, stats, msg)


def _unsolved(problem, stats, goal_free: bool, what: str, clock: Clock | None = None) -> Solution:
    """The budget-exhausted Solution; with ``clock``, the message names the limit reached."""
    reason = f"{stats.iterations} iterations, {stats.nodes} nodes, {stats.time:.3g} s"
    if clock is not None:
        reason = f"{clock.spent(stats.iterations, stats.nodes)}: {reason}"
    if not goal_free:
        reason += "; no sampled goal state is free: the goal region may lie in collision"
    elif what:
        reason += f"; {what}"
    return no_solution(problem, stats, BUDGET_EXHAUSTED, reason)


def _goal_is_free(problem: PlanningProblem, sampler: StateSampler, rng) -> bool:
    """Whether any of 256 goal samples is free (a hint for the unsolved message)."""
    x = sampler.sample_goal(rng, 256)
    return bool(np.asarray(problem.model.valid(x)).any()) or bool(
        problem.model.valid(problem.goal.center)
    )


class RRT(_TreePlanner):
    """Kinodynamic RRT forward from x_I (Fig. 8a); the goal region is tested along every
    motion, so no BVP is solved.

    Each iteration draws ``batch`` samples x_rand (from the goal region with probability
    ``goal_bias``), finds each one's nearest vertex under the metric, and extends it by
    the candidate control (and duration) ending closest to x_rand. With
    ``Budget(anytime=True)`` the search goes on after the first solution and keeps the
    cheapest (cost = duration [s]). See :class:`_TreePlanner` for the parameters.
    """

    name = "rrt"

    def solve(self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator) -> Solution:
        clock = Clock(budget)
        model, metric, sampler, dt = self._setup(problem)
        checks0 = model.collision_checks
        n, m = problem.system.state_dim, problem.system.action_dim
        if problem.goal.contains(problem.start):
            return _trivial(problem, self._stats(clock, model, checks0, 0, 1))
        goal_free = _goal_is_free(problem, sampler, rng)
        tree = Tree(n, m)
        tree.add(problem.start, -1, np.zeros(m), 0.0, 0.0)
        nn = NearestNeighbors(metric, n)
        nn.add(problem.start[None])
        rollout = _Rollout(model)
        best: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        history: list[tuple[float, float]] = []
        first = None
        it = 0
        while not clock.expired(it, tree.size):
            b = self._batch(budget, it)
            targets = sampler.sample(rng, b)
            near, _ = nn.nearest(targets)
            _, hit = self._extend(tree, nn, rollout, targets, near, rng, dt, metric, problem.goal)
            it += b
            if hit is not None and (best is None or tree.cost[hit] < np.sum(best[2]) - 1e-12):
                actions, durations = tree.edges_to(hit)
                states = _verified(problem, actions, durations, check=False)
                if states is not None:
                    best = (states, actions, durations)
                    now = clock.elapsed
                    first = now if first is None else first
                    history.append((now, float(np.sum(durations))))
                    if not budget.anytime:
                        break
        stats = self._stats(clock, model, checks0, it, tree.size, batch=self.batch)
        stats.time_to_first, stats.cost_history = first, history
        if self.keep_tree:
            stats.extra["tree"] = tree
        if best is None:
            return _unsolved(problem, stats, goal_free, "", clock)
        return _solution(problem, *best, stats)


class BackwardRRT(_TreePlanner):
    """Kinodynamic RRT backward from the goal (Fig. 8c), with a BVP to reach x_I.

    ``roots`` states sampled in the goal region (its box shrunk by ``root_shrink``, so
    the small errors of the reversed-time integration and of the BVP stay inside) are
    the roots. Vertices are extended with the reversed-time dynamics ẋ = −f(x, u)
    (``system.step`` takes no negative Δt, so :func:`integrate` runs RK4 on −f); each
    edge stores the forward action that drives the child back to its parent. When a new
    vertex comes within ``connect_radius`` of x_I, ``connect(problem, x_I, vertex, rng)``
    solves the BVP; the solution is the connection followed by the tree path, replayed
    forward with ``system.step``, its motions checked and its end tested in the goal.

    Args:
        roots: goal states sampled as roots.
        root_shrink: scale of the goal box the roots are sampled in, in (0, 1].
        connect: the BVP hook (default :func:`default_connect`).
        connect_radius: metric radius for a BVP attempt; default the median reach of one
            extension from x_I.
        connect_attempts: most BVP attempts per iteration.
        **params: see :class:`_TreePlanner`.
    """

    name = "rrt-backward"

    def __init__(
        self,
        *,
        roots: int = 4,
        root_shrink: float = 0.5,
        connect: ConnectFn | None = None,
        connect_radius: float | None = None,
        connect_attempts: int = 2,
        **params: Any,
    ):
        super().__init__(**params)
        if not (isinstance(roots, int) and roots >= 1):
            raise ConfigError(f"roots must be an integer >= 1; got {roots!r}")
        if not 0.0 < root_shrink <= 1.0:
            raise ConfigError(f"root_shrink must be in (0, 1]; got {root_shrink!r}")
        if connect_radius is not None and not connect_radius > 0:
            raise ConfigError(f"connect_radius must be > 0 or None; got {connect_radius!r}")
        self.roots, self.root_shrink = roots, float(root_shrink)
        self.connect = connect
        self.connect_radius = connect_radius
        self.connect_attempts = int(connect_attempts)

    def _reach(self, problem, metric, dt, rng) -> float:
        """Median metric length of one extension (``steps`` chunks) from x_I."""
        if self.connect_radius is not None:
            return self.connect_radius
        sys_ = problem.system
        u = sys_.sample_actions(rng, 32)
        x = integrate(sys_, np.repeat(problem.start[None], 32, axis=0), u, self.steps * dt)
        return float(np.median(metric(x, problem.start)))

    def _roots(self, problem, sampler, rng) -> np.ndarray:
        model = problem.model
        found = []
        for _ in range(64):
            x = sampler.sample_goal(rng, 8 * self.roots, shrink=self.root_shrink)
            found.extend(x[np.asarray(model.valid(x), dtype=bool)])
            if len(found) >= self.roots:
                break
        return np.array(found[: self.roots]).reshape(-1, problem.system.state_dim)

    def _join(self, problem, connect, fwd, rng, x_from, b_tree, b_idx):
        """Connect ``x_from`` to backward vertex ``b_idx`` and assemble the forward plan
        ``fwd`` (actions, durations) + connection + tree path to the root, verified."""
        conn = connect(problem, x_from, b_tree.states[b_idx], rng)
        if conn is None:
            return None
        path = b_tree.path(b_idx)[::-1][:-1]  # b_idx up to (not including) the root
        actions = np.concatenate([fwd[0], conn.actions, b_tree.actions[path]])
        durations = np.concatenate([fwd[1], conn.durations, b_tree.durations[path]])
        states = _verified(problem, actions, durations, check=True)
        return None if states is None else (states, actions, durations)

    def solve(self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator) -> Solution:
        clock = Clock(budget)
        model, metric, sampler, dt = self._setup(problem)
        checks0 = model.collision_checks
        sys_ = problem.system
        n, m = sys_.state_dim, sys_.action_dim
        if problem.goal.contains(problem.start):
            return _trivial(problem, self._stats(clock, model, checks0, 0, 1))
        connect = self.connect or default_connect(sys_)
        roots = self._roots(problem, sampler, rng)
        if not len(roots):
            stats = self._stats(clock, model, checks0, 0, 0)
            return _unsolved(problem, stats, False, "")
        radius = self._reach(problem, metric, dt, rng)
        tree = Tree(n, m)
        tree.add(roots, -1, np.zeros(m), 0.0, 0.0)
        nn = NearestNeighbors(metric, n, reverse=True)
        nn.add(roots)
        rollout = _Rollout(model, backward=True)
        start_sampler = StateSampler(problem, 0.0, extent=self.sample_extent)
        no_fwd = (np.zeros((0, m)), np.zeros(0))
        failed = NearestNeighbors(metric, n)  # BVP targets that could not be reached
        best, first, history, attempts, it = None, None, [], 0, 0
        while not clock.expired(it, tree.size):
            b = self._batch(budget, it)
            targets = start_sampler.sample(rng, b)
            bias = rng.random(b) < self.goal_bias
            targets[bias] = problem.start
            near, _ = nn.nearest(targets)
            idx, _ = self._extend(tree, nn, rollout, targets, near, rng, dt, metric)
            it += b
            if not len(idx):
                continue
            d = _distances_to(metric, tree.states[idx][None], problem.start[None], reverse=True)[0]
            for j in np.argsort(d)[: self.connect_attempts]:
                if d[j] > radius or clock.expired(it, tree.size):
                    break
                if failed.nearest(tree.states[idx[j]][None])[1][0] <= 0.1 * radius:
                    continue  # next to a vertex whose BVP already failed
                attempts += 1
                found = self._join(problem, connect, no_fwd, rng, problem.start, tree, idx[j])
                if found is None:
                    failed.add(tree.states[idx[j]][None])
                if found is not None and (best is None or np.sum(found[2]) < np.sum(best[2])):
                    best = found
                    now = clock.elapsed
                    first = now if first is None else first
                    history.append((now, float(np.sum(found[2]))))
            if best is not None and not budget.anytime:
                break
        stats = self._stats(
            clock,
            model,
            checks0,
            it,
            tree.size,
            batch=self.batch,
            bvp_attempts=attempts,
            connect_radius=radius,
        )
        stats.time_to_first, stats.cost_history = first, history
        if self.keep_tree:
            stats.extra["tree"] = tree
        if best is None:
            return _unsolved(problem, stats, True, f"{attempts} BVP attempts", clock)
        return _solution(problem, *best, stats, f", {attempts} BVP attempts")


class BidirectionalRRT(BackwardRRT):
    """Bidirectional kinodynamic RRT (Fig. 8d): a forward tree from x_I, a backward tree
    from goal roots, joined by a BVP.

    Each iteration one tree extends toward ``batch`` random samples and the other toward
    the first tree's new vertices (the roles swap every iteration). New vertices within
    ``connect_radius`` of the other tree trigger ``connect(problem, x_forward,
    x_backward, rng)``; a connection gives forward path + connection + backward path,
    replayed forward and verified. The forward tree also tests the goal region along its
    motions. ``stats.extra["solution_via"]`` says which made the solution (``"bvp"`` or
    ``"goal"``). Parameters as :class:`BackwardRRT`.
    """

    name = "birrt"

    def solve(self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator) -> Solution:
        clock = Clock(budget)
        model, metric, sampler, dt = self._setup(problem)
        checks0 = model.collision_checks
        sys_ = problem.system
        n, m = sys_.state_dim, sys_.action_dim
        if problem.goal.contains(problem.start):
            return _trivial(problem, self._stats(clock, model, checks0, 0, 1))
        connect = self.connect or default_connect(sys_)
        roots = self._roots(problem, sampler, rng)
        goal_free = len(roots) > 0
        radius = self._reach(problem, metric, dt, rng)
        trees = [Tree(n, m), Tree(n, m)]
        nns = [NearestNeighbors(metric, n), NearestNeighbors(metric, n, reverse=True)]
        trees[0].add(problem.start, -1, np.zeros(m), 0.0, 0.0)
        nns[0].add(problem.start[None])
        if goal_free:
            trees[1].add(roots, -1, np.zeros(m), 0.0, 0.0)
            nns[1].add(roots)
        rollouts = [_Rollout(model), _Rollout(model, backward=True)]
        best, first, history, attempts, it, turn = None, None, [], 0, 0, 0
        via = None
        while not clock.expired(it, trees[0].size + trees[1].size):
            b = self._batch(budget, it)
            a_side = turn % 2 if goal_free else 0
            turn += 1
            targets = sampler.sample(rng, b)
            new = [np.zeros(0, dtype=int), np.zeros(0, dtype=int)]
            near, _ = nns[a_side].nearest(targets)
            goal = problem.goal if a_side == 0 else None
            new[a_side], hit = self._extend(
                trees[a_side], nns[a_side], rollouts[a_side], targets, near, rng, dt, metric, goal
            )
            if goal_free and len(new[a_side]):
                o = 1 - a_side
                tg = trees[a_side].states[new[a_side]]
                near, _ = nns[o].nearest(tg)
                goal = problem.goal if o == 0 else None
                new[o], hit_o = self._extend(
                    trees[o], nns[o], rollouts[o], tg, near, rng, dt, metric, goal
                )
                hit = hit if hit is not None else hit_o
            it += b
            found = []
            if hit is not None:
                actions, durations = trees[0].edges_to(hit)
                states = _verified(problem, actions, durations, check=False)
                if states is not None:
                    found.append(((states, actions, durations), "goal"))
            if goal_free and not found:
                joined, tried = self._try_joins(problem, connect, trees, nns, new, radius, rng)
                found += [(j, "bvp") for j in joined]
                attempts += tried
            for cand, how in found:
                if best is None or np.sum(cand[2]) < np.sum(best[2]):
                    best, via = cand, how
                    now = clock.elapsed
                    first = now if first is None else first
                    history.append((now, float(np.sum(cand[2]))))
            if best is not None and not budget.anytime:
                break
        nodes = trees[0].size + trees[1].size
        stats = self._stats(
            clock,
            model,
            checks0,
            it,
            nodes,
            batch=self.batch,
            bvp_attempts=attempts,
            forward_nodes=trees[0].size,
            backward_nodes=trees[1].size,
            connect_radius=radius,
            solution_via=via,
        )
        stats.time_to_first, stats.cost_history = first, history
        if self.keep_tree:
            stats.extra["tree"] = tuple(trees)
        if best is None:
            return _unsolved(problem, stats, goal_free, f"{attempts} BVP attempts", clock)
        return _solution(problem, *best, stats, f", {attempts} BVP attempts")

    def _try_joins(self, problem, connect, trees, nns, new, radius, rng) -> tuple[list, int]:
        """BVP attempts between new vertices and their nearest vertex in the other tree;
        returns the verified joins and the number of attempts."""
        pairs = []
        for side in (0, 1):
            if not len(new[side]):
                continue
            near, d = nns[1 - side].nearest(trees[side].states[new[side]])
            for i, j, dist in zip(new[side], near, d, strict=True):
                if dist <= radius:
                    f_i, b_i = (i, j) if side == 0 else (j, i)
                    pairs.append((float(dist), int(f_i), int(b_i)))
        pairs.sort()
        out, tried = [], set()
        for _, f_i, b_i in pairs:
            if len(tried) >= self.connect_attempts:
                break
            if (f_i, b_i) in tried:
                continue
            tried.add((f_i, b_i))
            fwd = trees[0].edges_to(f_i)
            found = self._join(problem, connect, fwd, rng, trees[0].states[f_i], trees[1], b_i)
            if found is not None:
                out.append(found)
                break
        return out, len(tried)
