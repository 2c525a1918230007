"""Optimal feedback by value iteration over a grid (Section III-B, eqs. (6)–(11)).

The optimal cost-to-go G* is stored at the points of a regular :class:`Grid` and
interpolated multilinearly elsewhere (eq. (10)). :func:`value_iteration` repeats the
dynamic-programming step (eq. (9)) ``G(x) ← min_u l(x, u) + G(f_d(x, u))`` as |U_d|
sparse matrix–vector products until G stops changing; with a noise model the successor
term is the expectation of eq. (11). :func:`policy_iteration` and :func:`dijkstra_like`
solve the same discretised problem by the other two methods the text names. The plan of
eq. (8), ``u* = argmin_u l(x, u) + G*(f_d(x, u))``, is :meth:`ValueFunction.policy`.
"""

from __future__ import annotations

import heapq
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback._vi_grid import Grid
from wf_mujoco.feedback._vi_model import (
    STAGE_COSTS,
    Outcome,
    StageCost,
    TransitionModel,
    build_model,
    check_noise,
    proper_states,
    stage_cost_function,
    successors,
)
from wf_mujoco.feedback.base import Plan

__all__ = [
    "Grid",
    "Outcome",
    "TransitionModel",
    "ValueFunction",
    "ValueFunctionPlan",
    "build_model",
    "dijkstra_like",
    "policy_iteration",
    "value_iteration",
]


# ---------------------------------------------------------------------- result


@dataclass
class ValueFunction:
    """G* on a grid: interpolated cost-to-go and the greedy plan of eq. (8).

    Attributes:
        system: the System whose discrete-time model f_d was used.
        grid: the grid the values live on.
        values: ``(size,)`` G* at the grid points (cost units; s for ``"time"``), ∞ where
            the goal is unreachable.
        actions: U_d ``(k, m)``.
        dt: Δt (s) of f_d.
        stage_cost: the name of l (see ``STAGE_COSTS``) or a callable.
        noise: the nature outcomes of eq. (11) (one certain outcome when deterministic).
        is_free: the collision check used, or None (not saved).
        stats: solver statistics (iterations, residuals, times, sizes, memory).
    """

    system: Any
    grid: Grid
    values: np.ndarray
    actions: np.ndarray
    dt: float
    stage_cost: str | StageCost = "time"
    noise: tuple[Outcome, ...] = (Outcome(1.0),)
    is_free: Callable[[np.ndarray], np.ndarray] | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    def __call__(self, states: ArrayLike) -> np.ndarray:
        """Interpolated G* ``(N,)`` at ``states`` ``(N, n)``; ∞ outside the grid or unreachable."""
        x = np.asarray(states, dtype=float).reshape(-1, self.grid.ndim)
        return self.grid.interpolate(self.values, x)

    def q_values(self, states: ArrayLike) -> np.ndarray:
        """``(N, k)`` l(x, u) + E G*(f(x, u, θ)) for every action of U_d (eqs. (8), (11))."""
        x = np.asarray(states, dtype=float).reshape(-1, self.grid.ndim)
        cost_fn = stage_cost_function(self.stage_cost)
        out = np.empty((x.shape[0], self.actions.shape[0]))
        for a, u in enumerate(self.actions):
            expected = np.zeros(x.shape[0])
            for outcome in self.noise:
                if outcome.probability == 0.0:
                    continue
                x_next = successors(self.system, x, u, self.dt, outcome)
                g = self(x_next)
                if self.is_free is not None:
                    g[~np.asarray(self.is_free(x_next), bool)] = np.inf
                expected += outcome.probability * g
            out[:, a] = np.asarray(cost_fn(x, u, self.dt), dtype=float) + expected
        return out

    def policy(self) -> ValueFunctionPlan:
        """The feedback plan π(x) = argmin_u l(x, u) + G*(f_d(x, u)) (eq. (8))."""
        return ValueFunctionPlan(self)

    # ------------------------------------------------------------------ storage

    def save(self, path: str | Path) -> None:
        """Write an ``.npz`` with the grid, values, actions, dt, system name and params."""
        if not isinstance(self.stage_cost, str):
            cost_name = "custom"
        else:
            cost_name = self.stage_cost
        m, n = self.system.action_dim, self.system.state_dim
        np.savez_compressed(
            path,
            lower=self.grid.lower,
            upper=self.grid.upper,
            shape=np.array(self.grid.shape),
            periodic=self.grid.periodic,
            values=self.values,
            actions=self.actions,
            dt=np.array(self.dt),
            system_name=np.array(self.system.name),
            system_params=np.array(json.dumps(self.system.params)),
            stage_cost=np.array(cost_name),
            noise=np.stack([o.as_row(m, n) for o in self.noise]),
            stats=np.array(json.dumps(self.stats, default=float)),
        )

    @classmethod
    def load(
        cls,
        path: str | Path,
        *,
        stage_cost: StageCost | None = None,
        is_free: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> ValueFunction:
        """Read a file written by :meth:`save`; the system is rebuilt with ``systems.make``.

        A custom (callable) stage cost is not stored: pass it again as ``stage_cost``.
        """
        from wf_mujoco import systems

        with np.load(path, allow_pickle=False) as data:
            system = systems.make(
                str(data["system_name"]), **json.loads(str(data["system_params"]))
            )
            grid = Grid(data["lower"], data["upper"], tuple(data["shape"]), data["periodic"])
            name = str(data["stage_cost"])
            if name == "custom" and stage_cost is None:
                raise ConfigError(
                    f"{path}: was solved with a custom stage cost; pass stage_cost= to load()"
                )
            m, n = system.action_dim, system.state_dim
            noise = tuple(Outcome.from_row(r, m, n) for r in data["noise"])
            return cls(
                system=system,
                grid=grid,
                values=np.array(data["values"]),
                actions=np.array(data["actions"]),
                dt=float(data["dt"]),
                stage_cost=stage_cost if stage_cost is not None else name,
                noise=noise,
                is_free=is_free,
                stats=json.loads(str(data["stats"])),
            )


class ValueFunctionPlan(Plan):
    """π(x) = argmin_{u ∈ U_d} l(x, u) + G*(f_d(x, u)) (eq. (8)), batched over states.

    Where every action leads to ∞ (goal unreachable) the first action of U_d is returned.
    """

    name = "value-iteration"

    def __init__(self, value_function: ValueFunction):
        self.value_function = value_function

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        """Actions ``(B, m)`` for states ``eta`` ``(B, n)``; ``t`` (s) is unused (stationary)."""
        q = self.value_function.q_values(eta)
        return self.value_function.actions[np.argmin(q, axis=1)].copy()


# --------------------------------------------------------------------- solvers


def _result(model: TransitionModel, system, values, stage_cost, noise, is_free, stats):
    stats.update(
        states=model.grid.size,
        actions=model.n_actions,
        nnz=int(model.matrix.nnz),
        matrix_bytes=model.matrix_bytes,
        build_time=model.build_time,
        finite_states=int(np.count_nonzero(np.isfinite(values))),
    )
    return ValueFunction(
        system=system,
        grid=model.grid,
        values=values,
        actions=model.actions,
        dt=model.dt,
        stage_cost=stage_cost,
        noise=check_noise(noise),
        is_free=is_free,
        stats=stats,
    )


def _residual(old: np.ndarray, new: np.ndarray) -> tuple[float, int]:
    """max |ΔG| over entries finite in both, and how many entries changed finiteness."""
    fin_old, fin_new = np.isfinite(old), np.isfinite(new)
    both = fin_old & fin_new
    resid = float(np.max(np.abs(new[both] - old[both]))) if np.any(both) else 0.0
    return resid, int(np.count_nonzero(fin_old != fin_new))


def solve_value_iteration(
    model: TransitionModel,
    *,
    max_iterations: int = 10_000,
    tol: float = 1e-9,
    initial: np.ndarray | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Iterate eq. (9) on a prebuilt model until max |ΔG| < tol and the ∞ set is fixed.

    G starts at l_F on X_G, ∞ where no plan reaches X_G with probability 1
    (:func:`proper_states`) and 0 elsewhere, and rises to G* (costs ≥ 0). Starting at ∞
    everywhere instead would keep ∞ wherever X_G is reached only "eventually", through
    interpolation cells that feed back on themselves. Returns G ``(size,)`` and
    statistics (iterations, residuals, converged, solve_time, proper_time).
    """
    start = time.perf_counter()
    if initial is None:
        proper, _ = proper_states(model)
        values = model.initial_values(proper)
    else:
        values = np.array(initial, dtype=float)
    proper_time = time.perf_counter() - start
    residuals: list[float] = []
    converged = False
    for _ in range(int(max_iterations)):
        new = model.backup(values)
        resid, changed = _residual(values, new)
        residuals.append(resid)
        values = new
        if changed == 0 and resid < tol:
            converged = True
            break
    stats = {
        "method": "value_iteration",
        "tol": tol,
        "iterations": len(residuals),
        "residuals": residuals,
        "converged": converged,
        "solve_time": time.perf_counter() - start,
        "proper_time": proper_time,
    }
    return values, stats


def value_iteration(
    system,
    grid: Grid,
    *,
    dt: float,
    actions: ArrayLike | None = None,
    stage_cost: str | StageCost = "time",
    final_cost: Callable[[np.ndarray], np.ndarray] | None = None,
    goal: Any = None,
    is_free: Callable[[np.ndarray], np.ndarray] | None = None,
    max_iterations: int = 10_000,
    tol: float = 1e-9,
    noise: Sequence[Outcome] | None = None,
) -> ValueFunction:
    """G* by value iteration, eqs. (9)–(10) (eq. (11) with ``noise``).

    Args:
        system: a System; ``system.step`` is f_d.
        grid: grid over X (``Grid.for_system`` makes the angle axes periodic).
        dt: Δt (s) an action is held.
        actions: U_d ``(k, m)``; default ``system.action_set``.
        stage_cost: ``"time"``, ``"quadratic"``, ``"energy"`` or l(x (N, n), u (m,), dt).
        final_cost: l_F(x) ``(N, n) → (N,)`` on goal states (default 0).
        goal: anything with ``.contains(states (N, n)) -> bool (N,)``; goal states
            terminate with G = l_F.
        is_free: collision check ``(N, n) → bool (N,)``; a step ending in collision,
            or outside the grid, costs ∞ (only the endpoint of the step is checked).
        max_iterations, tol: stop when max |ΔG| over finite entries < tol (cost units).
        noise: nature outcomes (eq. (11)); None for the deterministic model.
    """
    model = build_model(
        system,
        grid,
        dt=dt,
        actions=actions,
        stage_cost=stage_cost,
        final_cost=final_cost,
        goal=goal,
        is_free=is_free,
        noise=noise,
    )
    values, stats = solve_value_iteration(model, max_iterations=max_iterations, tol=tol)
    return _result(model, system, values, stage_cost, noise, is_free, stats)


def _reaching(adjacency: sp.csr_matrix, seed: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """States (in ``allowed``) with a path of non-zero entries to a ``seed`` state."""
    reach = seed.copy()
    while True:
        grow = allowed & ~reach & ((adjacency @ reach.astype(float)) > 0.0)
        if not np.any(grow):
            return reach
        reach |= grow


def policy_iteration(
    system,
    grid: Grid,
    *,
    dt: float,
    actions: ArrayLike | None = None,
    stage_cost: str | StageCost = "time",
    final_cost: Callable[[np.ndarray], np.ndarray] | None = None,
    goal: Any = None,
    is_free: Callable[[np.ndarray], np.ndarray] | None = None,
    max_iterations: int = 1_000,
    noise: Sequence[Outcome] | None = None,
) -> ValueFunction:
    """G* by policy iteration on the same discretisation as :func:`value_iteration`.

    Evaluation solves ``(I − P_π) G = l_π`` exactly (sparse LU) on the states from which
    π reaches X_G with probability 1; the others get G = ∞. Improvement is greedy
    (eq. (8)), keeping the current action on ties. The first policy is the proper one
    found by :func:`proper_states`, so G stays finite wherever G* is.
    Arguments as :func:`value_iteration`.
    """
    model = build_model(
        system,
        grid,
        dt=dt,
        actions=actions,
        stage_cost=stage_cost,
        final_cost=final_cost,
        goal=goal,
        is_free=is_free,
        noise=noise,
    )
    start = time.perf_counter()
    size = grid.size
    goal_mask = model.goal
    _, policy = proper_states(model)
    policy = np.where(policy < 0, 0, policy)
    rows = np.arange(size)
    converged, rounds = False, 0
    for rounds in range(1, int(max_iterations) + 1):  # noqa: B007 - reported in stats
        idx = policy * size + rows
        p_pi = model.matrix[idx]
        c_pi = model.cost[idx]
        ok = np.isfinite(c_pi) & ~goal_mask
        reach_goal = _reaching(p_pi, goal_mask, ok)
        improper = _reaching(p_pi, ~reach_goal, ok)
        proper = ~improper & ~goal_mask
        values = model.initial_values()
        if np.any(proper):
            sub = p_pi[proper]
            a = sp.identity(int(proper.sum()), format="csc") - sub[:, proper].tocsc()
            rhs = c_pi[proper] + sub[:, goal_mask] @ model.terminal[goal_mask]
            values[proper] = spla.spsolve(a, rhs)
        q = model.q_values(values)
        best = q.min(axis=0)
        current = q[policy, rows]
        keep = current <= best + 1e-12 * (1.0 + np.abs(best))
        new_policy = np.where(keep, policy, np.argmin(q, axis=0))
        if np.array_equal(new_policy, policy):
            converged = True
            break
        policy = new_policy
    stats = {
        "method": "policy_iteration",
        "iterations": rounds,
        "converged": converged,
        "solve_time": time.perf_counter() - start,
    }
    return _result(model, system, values, stage_cost, noise, is_free, stats)


def dijkstra_like(
    system,
    grid: Grid,
    *,
    dt: float,
    actions: ArrayLike | None = None,
    stage_cost: str | StageCost = "time",
    final_cost: Callable[[np.ndarray], np.ndarray] | None = None,
    goal: Any = None,
    is_free: Callable[[np.ndarray], np.ndarray] | None = None,
    noise: Sequence[Outcome] | None = None,
    min_weight: float = 0.5,
) -> ValueFunction:
    """G by a Dijkstra-like label-setting search backward from X_G (positive costs).

    Grid states are finalised one at a time, cheapest first, from a priority queue
    seeded with X_G. When a state is finalised, every pair (x, u) whose successor cell
    has it as a corner gains its weight; once the finalised corners of f_d(x, u) carry
    at least ``min_weight`` of the weight, ``l(x, u) + Σ_fin w G / Σ_fin w`` (eq. (10)
    over the finalised corners only, renormalised) is pushed for x, and x takes the
    first value popped. The approximation: the corners not yet finalised, which cost
    more, are left out, so G is optimistic near the successor's cell where VI's is
    exact; with ``min_weight = 1`` only complete cells count (then G ≥ the VI fixed
    point, but a cell with a corner finalised after x, e.g. x itself, is never used and
    much of X stays ∞). One pass, O(nnz log size). Arguments as :func:`value_iteration`;
    the stage cost must be > 0.
    """
    model = build_model(
        system,
        grid,
        dt=dt,
        actions=actions,
        stage_cost=stage_cost,
        final_cost=final_cost,
        goal=goal,
        is_free=is_free,
        noise=noise,
    )
    finite_cost = model.cost[np.isfinite(model.cost)]
    if np.any(finite_cost <= 0.0):
        raise ConfigError("dijkstra_like needs a stage cost > 0; use value_iteration instead")
    if not 0.0 < min_weight <= 1.0:
        raise ConfigError(f"min_weight={min_weight!r} is invalid; choose 0 < min_weight <= 1")
    start = time.perf_counter()
    size = grid.size
    by_corner = model.matrix.tocsc()
    usable = np.isfinite(model.cost)
    weight = np.zeros(model.matrix.shape[0])
    weighted = np.zeros(model.matrix.shape[0])
    values = np.full(size, np.inf)
    done = np.zeros(size, dtype=bool)
    heap = [(float(model.terminal[j]), int(j)) for j in np.flatnonzero(model.goal)]
    heapq.heapify(heap)
    pops = 0
    threshold = min_weight - 1e-12
    while heap:
        g, j = heapq.heappop(heap)
        if done[j]:
            continue
        done[j] = True
        values[j] = g
        pops += 1
        lo, hi = by_corner.indptr[j], by_corner.indptr[j + 1]
        pairs, w = by_corner.indices[lo:hi], by_corner.data[lo:hi]
        weight[pairs] += w
        weighted[pairs] += w * g
        states = pairs % size
        ready = usable[pairs] & (weight[pairs] >= threshold) & ~done[states]
        for r, s in zip(pairs[ready].tolist(), states[ready].tolist(), strict=True):
            heapq.heappush(heap, (float(model.cost[r] + weighted[r] / weight[r]), s))
    stats = {
        "method": "dijkstra_like",
        "iterations": pops,
        "converged": True,
        "min_weight": min_weight,
        "solve_time": time.perf_counter() - start,
    }
    return _result(model, system, values, stage_cost, noise, is_free, stats)


STAGE_COST_NAMES = tuple(STAGE_COSTS)
