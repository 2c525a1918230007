"""The double-integrator lattice (Section II-C, Fig. 6) searched by Dijkstra and A*.

With U_d = {−a, 0, a}^d held for Δt, a state reached from a start at rest (or moving at
a whole number of a Δt) lies on a lattice: per axis, the position is ``q0 + i·h`` with
``h = a Δt²/2`` and the velocity ``j·w`` with ``w = a Δt``. One stage with action
``s·a`` (s ∈ {−1, 0, 1}) maps the integers exactly: ``(i, j) → (i + 2j + s, j + s)``
(because ``v Δt = j a Δt² = 2j·h``). Vertices are keyed by these integers, so two motions
reaching the same state merge without any float rounding; the reachability tree becomes
the directed graph of Fig. 6, searched like a grid.

The same holds for any system ``q̈ = g(u)`` whose accelerations under U_d are integer
multiples of one quantum α per axis (the lander's thrusters, for one); α is found as
the exact rational gcd of the accelerations.
"""

from __future__ import annotations

import functools
import heapq
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import ClassVar

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SEARCH_EXHAUSTED,
    Budget,
    Clock,
    Planner,
    PlannerStats,
    PlanningProblem,
    Solution,
    no_solution,
)
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.reachability import in_goal, solution_from_branch

__all__ = [
    "DoubleIntegratorLattice",
    "LatticePlanner",
    "LatticeSearchResult",
    "min_time_lower_bound",
]

HEURISTICS = ("min-time", "none")


def _rational_gcd(values: np.ndarray, what: str) -> float:
    """The largest α with every value an integer multiple of α (exact rationals)."""
    fracs = []
    for v in values:
        f = Fraction(float(v)).limit_denominator(10**6)
        if abs(float(f) - v) > 1e-12 * max(1.0, abs(v)):
            raise ConfigError(
                f"{what}: acceleration {v!r} is not a simple fraction, so the actions do not "
                "form a lattice; use accelerations that are multiples of one quantum"
            )
        if f != 0:
            fracs.append(abs(f))
    if not fracs:
        return 1.0
    den = math.lcm(*(f.denominator for f in fracs))
    num = math.gcd(*(int(f * den) for f in fracs))
    return num / den


class DoubleIntegratorLattice:
    """Exact integer coordinates of the states reachable from ``origin`` (Fig. 6).

    Args:
        model: a discrete-time model of a system with state ``(q_1..q_d, v_1..v_d)``,
            ``q̇ = v`` and accelerations that depend on the action only.
        origin: the start state ``(2d,)``; its velocities must be whole multiples of
            ``α_i Δt``.

    Attributes:
        quantum: ``(d,)`` acceleration quantum α per axis [m/s²].
        position_unit: ``(d,)`` h = α Δt²/2 [m].
        velocity_unit: ``(d,)`` w = α Δt [m/s].
        steps: ``(k, d)`` integer acceleration of each action, in quanta.
        accel_bounds: ``(2, d)`` least and greatest acceleration over U_d [m/s²].
    """

    def __init__(self, model: DiscreteTimeModel, origin: np.ndarray):
        sys_ = model.system
        n = sys_.state_dim
        if n % 2:
            raise ConfigError(
                f"{sys_.name}: a lattice needs a state (q, v) of even dimension; got {n}"
            )
        d = n // 2
        x0 = np.asarray(origin, dtype=float)
        acts = model.actions
        probe = np.vstack([x0, x0 + np.linspace(0.5, 1.5, n)])
        f = sys_.f(probe[:, None, :], acts[None])  # (2, k, n)
        if not (
            np.allclose(f[:, :, :d], probe[:, None, d:], atol=1e-12)
            and np.allclose(f[0, :, d:], f[1, :, d:], atol=1e-12)
        ):
            raise ConfigError(
                f"{sys_.name}: a lattice needs q̇ = v and an acceleration that depends on the "
                "action only (a double integrator); use CellSearch for other systems"
            )
        acc = f[0, :, d:]
        self.dim = d
        self.dt = model.dt
        self.origin = x0.copy()
        self.quantum = np.array([_rational_gcd(acc[:, i], sys_.name) for i in range(d)])
        self.steps = np.rint(acc / self.quantum).astype(np.int64)
        self.accel_bounds = np.array([acc.min(axis=0), acc.max(axis=0)])
        self.position_unit = self.quantum * self.dt**2 / 2
        self.velocity_unit = self.quantum * self.dt
        j0 = x0[d:] / self.velocity_unit
        if not np.allclose(j0, np.rint(j0), atol=1e-9):
            raise ConfigError(
                f"{sys_.name}: the start velocity {x0[d:].tolist()} is not a whole multiple of "
                f"α Δt = {self.velocity_unit.tolist()} m/s, so it lies on no lattice; start "
                "at rest or change Δt"
            )
        self.start_coords = np.concatenate([np.zeros(d, np.int64), np.rint(j0).astype(np.int64)])

    def successors(self, coords: np.ndarray) -> np.ndarray:
        """Lattice coordinates ``(N, 2d)`` → ``(N·k, 2d)`` after each action (state-major,
        the order of :meth:`DiscreteTimeModel.successors`)."""
        d, k = self.dim, len(self.steps)
        c = np.repeat(coords, k, axis=0)
        s = np.tile(self.steps, (len(coords), 1))
        i, j = c[:, :d], c[:, d:]
        return np.concatenate([i + 2 * j + s, j + s], axis=1)

    def states(self, coords: np.ndarray) -> np.ndarray:
        """Lattice coordinates ``(N, 2d)`` → states ``(N, 2d)`` [m, m/s]."""
        d = self.dim
        q = self.origin[:d] + coords[:, :d] * self.position_unit
        return np.concatenate([q, coords[:, d:] * self.velocity_unit], axis=1)


def min_time_lower_bound(states: np.ndarray, goal, accel_bounds: np.ndarray, d: int) -> np.ndarray:
    """A lower bound [s] on the time from states ``(N, 2d)`` into the goal box ``(N,)``.

    Per axis i, with accelerations in ``[a_lo, a_hi]`` (``accel_bounds`` ``(2, d)``) and
    obstacles and velocity bounds ignored: ``T_i = max(T_q, T_v)``, where ``T_q`` is the
    least time for q_i to enter the goal interval [q_l, q_h] (full acceleration towards
    it, ``q + v t ± a t²/2`` first reaching the near end) and ``T_v`` the least time for
    v_i to enter [v_l, v_h] (``|v − v_l| / a``). The bound is ``max_i T_i``; ``inf`` when
    the relaxation cannot reach the box at all.

    Admissible: a trajectory entering the goal at time T has, on every axis, q_i in its
    interval and v_i in its interval at T, so T ≥ T_q and T ≥ T_v on every axis.
    Consistent: each T_q, T_v is the exact minimum-time function of a relaxed continuous
    problem in which one Δt stage of the lattice is a feasible motion, so
    ``T(x) ≤ Δt + T(x')`` for every edge x → x'; max over terms keeps that inequality.
    """
    x = np.atleast_2d(states)
    err = goal.errors(x)  # x − c, angles wrapped (none here)
    tol = goal.tolerance
    out = np.zeros(len(x))
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(d):
            a_lo, a_hi = float(accel_bounds[0, i]), float(accel_bounds[1, i])
            v = x[:, d + i]
            # position: distance to the near end of the interval, signed towards it
            below = err[:, i] < -tol[i]  # must go up by D
            above = err[:, i] > tol[i]
            t_q = np.zeros(len(x))
            if below.any():
                dist = -tol[i] - err[below, i]
                t_q[below] = _first_reach(dist, v[below], a_hi)
            if above.any():
                dist = err[above, i] - tol[i]
                t_q[above] = _first_reach(dist, -v[above], -a_lo)
            # velocity
            vl, vh = goal.center[d + i] - tol[d + i], goal.center[d + i] + tol[d + i]
            t_v = np.zeros(len(x))
            lo, hi = v < vl, v > vh
            t_v[lo] = (vl - v[lo]) / a_hi if a_hi > 0 else np.inf
            t_v[hi] = (v[hi] - vh) / (-a_lo) if a_lo < 0 else np.inf
            out = np.maximum(out, np.maximum(t_q, t_v))
    return out


def _first_reach(dist: np.ndarray, v: np.ndarray, a: float) -> np.ndarray:
    """First t ≥ 0 with ``v t + a t²/2 = dist`` (dist > 0), or inf when never."""
    if a == 0.0:
        return np.where(v > 0, dist / np.where(v > 0, v, 1.0), np.inf)
    disc = v * v + 2.0 * a * dist
    ok = disc >= 0
    root = np.sqrt(np.where(ok, disc, 0.0))
    if a > 0:
        return (root - v) / a
    # the best acceleration still points away: only a head start in speed gets there
    return np.where(ok & (v > 0), (v - root) / -a, np.inf)


@dataclass(frozen=True)
class LatticeSearchResult:
    """A lattice search and the states it touched.

    Attributes:
        solution: the planner's answer.
        expanded: ``(E, n)`` states expanded, in order.
        generated: ``(V, n)`` every lattice state reached (the vertices of the graph).
    """

    solution: Solution
    expanded: np.ndarray
    generated: np.ndarray


class LatticePlanner(Planner):
    """Dijkstra or A* over the double-integrator lattice (Fig. 6); cost = time [s].

    Every edge is one stage of Δt, so costs are whole numbers of stages and the search
    pops whole groups of equal priority together (one batched collision check per group,
    at most ``batch`` vertices). The goal test is applied when a vertex is selected for
    expansion, which makes the first goal vertex optimal.

    With ``heuristic="min-time"`` the priority adds ``⌈T/Δt⌉`` stages, T the bound of
    :func:`min_time_lower_bound`: still admissible (an integer number of stages k with
    k Δt ≥ T is ≥ ⌈T/Δt⌉) and consistent (``⌈T(x)/Δt⌉ ≤ 1 + ⌈T(x')/Δt⌉`` follows from
    ``T(x) ≤ Δt + T(x')``). So A* returns the same optimal cost as Dijkstra, expanding a
    subset of Dijkstra's vertices (ties broken towards deeper vertices).

    Args:
        heuristic: "min-time" (A*) or "none" (Dijkstra).
        batch: most vertices expanded in one batched call.
    """

    name: ClassVar[str] = "lattice"

    def __init__(self, heuristic: str = "min-time", *, batch: int = 2048):
        if heuristic not in HEURISTICS:
            raise ConfigError(
                f"unknown heuristic {heuristic!r}; known heuristics: {', '.join(HEURISTICS)}"
            )
        if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise ConfigError(f"batch must be an integer >= 1; got {batch!r}")
        self.heuristic = heuristic
        self.batch = batch

    def solve(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator | None = None
    ) -> Solution:
        """Search the lattice from ``problem.start`` for the least-time stage sequence."""
        return self.explore(problem, budget, rng).solution

    def explore(
        self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator | None = None
    ) -> LatticeSearchResult:
        """:meth:`solve`, also returning the states expanded and generated (for figures)."""
        clock = Clock(budget)
        model = problem.model
        lat = DoubleIntegratorLattice(model, problem.start)
        d, k = lat.dim, model.num_actions
        label = "A*" if self.heuristic == "min-time" else "Dijkstra"
        stats = PlannerStats(f"{self.name} ({label})")
        checks0 = model.collision_checks

        def h_stages(x: np.ndarray) -> np.ndarray:
            if self.heuristic == "none":
                return np.zeros(len(x))
            t = min_time_lower_bound(x, problem.goal, lat.accel_bounds, d)
            return np.ceil(t / model.dt - 1e-9)

        # Per vertex: lattice coords, the state reached (the step of its parent's, so a
        # replay reproduces it bit for bit), stages from the start g, parent, action.
        index: dict[tuple[int, ...], int] = {}
        coords: list[np.ndarray] = [lat.start_coords]
        xs: list[np.ndarray] = [problem.start]
        g: list[int] = [0]
        parent: list[int] = [-1]
        action: list[int] = [-1]
        closed: list[bool] = [False]
        index[tuple(lat.start_coords.tolist())] = 0
        h0 = h_stages(problem.start[None])[0]
        heap: list[tuple[float, int, int, int]] = [(h0, 0, 0, 0)] if np.isfinite(h0) else []
        counter = 1
        expansions = batches = reopened = 0

        expanded: list[int] = []

        def finish(status: str, reason: str, goal_id: int | None = None) -> LatticeSearchResult:
            result = functools.partial(
                LatticeSearchResult,
                expanded=np.array([xs[v] for v in expanded]).reshape(-1, len(problem.start)),
                generated=np.array(xs),
            )
            stats.time = clock.elapsed
            stats.iterations = expansions
            stats.nodes = len(g)
            stats.collision_checks = model.collision_checks - checks0
            stats.extra.update(
                expansions=expansions,
                batches=batches,
                reopened=reopened,
                heuristic=self.heuristic,
                position_unit=lat.position_unit.tolist(),
                velocity_unit=lat.velocity_unit.tolist(),
            )
            if goal_id is None:
                return result(no_solution(problem, stats, status, reason))
            chain = [goal_id]
            while parent[chain[-1]] >= 0:
                chain.append(parent[chain[-1]])
            acts = model.actions[[action[v] for v in chain[-2::-1]]]
            stats.time_to_first = stats.time
            stats.cost_history.append((stats.time, g[goal_id] * model.dt))
            return result(
                solution_from_branch(
                    problem,
                    stats,
                    acts,
                    np.full(len(acts), model.dt),
                    f"{problem.name}: {label} found an optimal lattice path of {g[goal_id]} "
                    f"stages ({g[goal_id] * model.dt:.3g} s) after {expansions} expansions",
                )
            )

        while heap:
            if clock.expired(iterations=expansions, nodes=len(g)):
                spent = clock.spent(expansions, len(g))
                return finish(
                    BUDGET_EXHAUSTED, f"{spent}: {expansions} expansions, {len(g)} vertices"
                )
            top = heap[0][:2]
            group: list[int] = []
            size = clock.batch(self.batch, expansions)
            while heap and heap[0][:2] == top and len(group) < size:
                _, neg_g, _, vid = heapq.heappop(heap)
                if closed[vid] or -neg_g != g[vid]:
                    continue  # a stale entry
                group.append(vid)
            if not group:
                continue
            ids = np.array(group)
            X = np.array([xs[v] for v in group])
            hit = in_goal(problem.goal, X)
            if hit.any():
                return finish("", "", int(ids[np.argmax(hit)]))
            for v in group:
                closed[v] = True
            expansions += len(group)
            expanded.extend(group)
            batches += 1
            step = model.successors(X)
            nxt = lat.successors(np.array([coords[v] for v in group]))
            ok = np.flatnonzero(step.valid)
            if len(ok) == 0:
                continue
            hx = h_stages(step.states[ok])
            par = ids[ok // k]
            act = ok % k
            for key_arr, x_new, hv, p, a in zip(
                nxt[ok], step.states[ok], hx, par, act, strict=True
            ):
                if not np.isfinite(hv):
                    continue
                key = tuple(key_arr.tolist())
                gn = g[p] + 1
                vid = index.get(key)
                if vid is None:
                    vid = len(g)
                    index[key] = vid
                    coords.append(key_arr)
                    xs.append(x_new)
                    g.append(gn)
                    parent.append(int(p))
                    action.append(int(a))
                    closed.append(False)
                elif gn < g[vid]:
                    reopened += closed[vid]
                    g[vid], parent[vid], action[vid], closed[vid] = gn, int(p), int(a), False
                    xs[vid] = x_new
                else:
                    continue
                heapq.heappush(heap, (gn + hv, -gn, counter, vid))
                counter += 1
        return finish(
            SEARCH_EXHAUSTED,
            f"the {len(g)} lattice states reachable from the start hold no goal state; "
            "the goal may be enclosed, or try a smaller Δt",
        )
