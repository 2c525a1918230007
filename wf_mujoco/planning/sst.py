"""Stable Sparse RRT (SST; Li, Littlefield and Bekris 2016): asymptotically near-optimal
kinodynamic planning by random propagation alone, without a BVP.

Each iteration samples x_rand, selects the cheapest *active* vertex within δ_BN of it
(best-first selection; the nearest active vertex when none is that close), and holds a
random control for a random number of Δt chunks. The new vertex is kept only if it is
the cheapest in its witness's δ_s ball ("locally the best"): a sample farther than δ_s
from every witness becomes a new witness; otherwise the witness's current
representative, if dearer, becomes inactive, and inactive leaves are pruned up the tree
(dominated branches disappear). Cost is duration [s]. Vertices no cheaper than the best
solution are dropped too (branch and bound). With ``Budget(anytime=True)`` the search
goes on after the first solution and records every improvement in ``cost_history``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.planning.base import Budget, Clock, PlanningProblem, Solution
from wf_mujoco.planning.metrics import WeightedEuclidean
from wf_mujoco.planning.rrt import (
    NearestNeighbors,
    Tree,
    _distances_to,
    _goal_is_free,
    _Rollout,
    _solution,
    _TreePlanner,
    _trivial,
    _unsolved,
    _verified,
)

__all__ = ["SST"]


class SST(_TreePlanner):
    """Stable Sparse RRT with best-first selection, witnesses and pruning.

    Args:
        delta_bn: selection radius δ_BN (metric units); default 4 % of the diagonal of
            the sampling box (angles left out) under the metric's scales.
        delta_s: witness radius δ_s; default half of δ_BN.
        steps: most Δt chunks per propagation (uniform in 1..steps).
        controls: random controls tried per selected vertex (1 in SST; more keeps the
            one ending closest to x_rand).
        **params: ``dt``, ``goal_bias``, ``batch``, ``metric``, ``sample_extent`` as for
            :class:`~wf_mujoco.planning.rrt.RRT`.
    """

    name = "sst"

    def __init__(
        self,
        *,
        delta_bn: float | None = None,
        delta_s: float | None = None,
        steps: int = 4,
        controls: int = 1,
        **params: Any,
    ):
        params.setdefault("duration", "random")
        super().__init__(steps=steps, controls=controls, **params)
        for key, v in (("delta_bn", delta_bn), ("delta_s", delta_s)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{key} must be a distance > 0 or None; got {v!r}")
        self.delta_bn, self.delta_s = delta_bn, delta_s

    def _radii(self, sampler, metric) -> tuple[float, float]:
        lo, hi = sampler.lower, sampler.upper
        scale = np.sqrt(metric.weights) if isinstance(metric, WeightedEuclidean) else 1.0
        span = (hi - lo) * scale
        span[list(getattr(metric, "angle_indices", ()))] = 0.0  # angles: the box wraps
        diag = float(np.sqrt(span @ span)) or 1.0
        bn = self.delta_bn if self.delta_bn is not None else 0.04 * diag
        ws = self.delta_s if self.delta_s is not None else 0.5 * bn
        return bn, ws

    def solve(self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator) -> Solution:
        clock = Clock(budget)
        model, metric, sampler, dt = self._setup(problem)
        checks0 = model.collision_checks
        sys_ = problem.system
        n, m = sys_.state_dim, sys_.action_dim
        if problem.goal.contains(problem.start):
            return _trivial(problem, self._stats(clock, model, checks0, 0, 1))
        goal_free = _goal_is_free(problem, sampler, rng)
        delta_bn, delta_s = self._radii(sampler, metric)
        goal = problem.goal

        tree = Tree(n, m)
        tree.add(problem.start, -1, np.zeros(m), 0.0, 0.0)
        active_nn = NearestNeighbors(metric, n)  # indexed like the tree
        active_nn.add(problem.start[None])
        alive = [True]
        active = [True]
        children = [0]
        witnesses = NearestNeighbors(metric, n)
        witnesses.add(problem.start[None])
        rep = [0]  # each witness's representative vertex
        rollout = _Rollout(model)

        best = None
        best_cost = math.inf
        first = None
        history: list[tuple[float, float]] = []
        it = 0
        live = 1
        pruned = 0
        while not clock.expired(it, live):
            b = self._batch(budget, it)
            targets = sampler.sample(rng, b)
            sel = np.empty(b, dtype=int)
            nearest, _ = active_nn.nearest(targets)
            for i in range(b):
                close = active_nn.within(targets[i], delta_bn)
                sel[i] = close[np.argmin(tree.cost[close])] if len(close) else nearest[i]
            u = self._candidates(model, rng, b)
            k = u.shape[1]
            src = np.repeat(sel, k)
            u = u.reshape(b * k, m)
            chunks = rng.integers(1, self.steps + 1, size=b * k)
            states, ok = rollout(tree.states[src], u, dt, chunks)
            it += b
            last = ok[np.arange(b * k), chunks - 1]
            inside = ok & np.asarray(goal.contains(states), dtype=bool)
            # a motion that enters the goal ends there
            enters = inside.any(axis=1)
            end = np.where(enters, np.argmax(inside, axis=1), chunks - 1)
            usable = enters | last
            x_end = states[np.arange(b * k), end]
            if k > 1:  # keep the candidate ending closest to x_rand
                d = _distances_to(metric, x_end.reshape(b, k, n), targets)
                d = np.where(usable.reshape(b, k), d, np.inf)
                pick = np.arange(b) * k + np.argmin(d, axis=1)
            else:
                pick = np.arange(b)
            for c in pick:
                if not (usable[c] and alive[src[c]]):  # its vertex may be pruned by now
                    continue
                cost = tree.cost[src[c]] + (end[c] + 1) * dt
                if cost >= best_cost:
                    continue
                x_new = x_end[c]
                w, wd = witnesses.nearest(x_new[None])
                w, wd = int(w[0]), float(wd[0])
                if wd > delta_s:
                    w = int(witnesses.add(x_new[None])[0])
                    rep.append(-1)
                peer = rep[w]
                if peer >= 0 and cost >= tree.cost[peer]:
                    continue
                new = int(tree.add(x_new, src[c], u[c], (end[c] + 1) * dt, cost)[0])
                active_nn.add(x_new[None])
                alive.append(True)
                active.append(True)
                children.append(0)
                children[src[c]] += 1
                live += 1
                rep[w] = new
                if peer >= 0:
                    active[peer] = False
                    active_nn.remove(peer)
                    removed = _prune(peer, tree.parent, alive, active, children)
                    pruned += removed
                    live -= removed
                if enters[c]:
                    actions, durations = tree.edges_to(new)
                    replayed = _verified(problem, actions, durations, check=False)
                    if replayed is not None:
                        best = (replayed, actions, durations)
                        best_cost = cost
                        now = clock.elapsed
                        first = now if first is None else first
                        history.append((now, float(np.sum(durations))))
            if best is not None and not budget.anytime:
                break
        stats = self._stats(
            clock,
            model,
            checks0,
            it,
            live,
            batch=self.batch,
            delta_bn=delta_bn,
            delta_s=delta_s,
            witnesses=len(witnesses),
            pruned=pruned,
            active=int(np.sum(active)),
            created=tree.size,
        )
        stats.time_to_first, stats.cost_history = first, history
        if self.keep_tree:
            stats.extra["tree"] = tree
            stats.extra["alive"] = np.array(alive)
        if best is None:
            return _unsolved(problem, stats, goal_free, "", clock)
        return _solution(problem, *best, stats, f", {len(witnesses)} witnesses")


def _prune(x: int, parent: np.ndarray, alive: list, active: list, children: list) -> int:
    """Remove inactive leaves from ``x`` up the tree; returns how many were removed."""
    removed = 0
    while x >= 0 and alive[x] and not active[x] and children[x] == 0:
        alive[x] = False
        removed += 1
        p = int(parent[x])
        if p >= 0:
            children[p] -= 1
        x = p
    return removed
