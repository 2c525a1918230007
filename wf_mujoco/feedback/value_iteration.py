"""Optimal feedback by value iteration over a grid (Section III-B, eqs. (6)–(11)).

The optimal cost-to-go G* is stored at the points of a regular :class:`Grid` and
interpolated multilinearly elsewhere (eq. (10)). :func:`value_iteration` repeats the
dynamic-programming step (eq. (9)) ``G(x) ← min_u l(x, u) + G(f_d(x, u))`` as |U_d|
sparse matrix–vector products until G stops changing; with a noise model the successor
term is the expectation of eq. (11). :func:`policy_iteration` and :func:`dijkstra_like`
solve the same discretised problem by the other two methods the text names. The plan of
eq. (8), ``u* = argmin_u l(x, u) + G*(f_d(x, u))``, is :meth:`ValueFunction.policy`.

Where G* = ∞: a step's interpolation is read as a lottery over its cell's corners, and
a state is finite where that chain reaches X_G with probability ≥ ``reach_threshold``
(0.5); a step is interpolated over its corners in that set, renormalised. The strict
rule (∞ as soon as one corner is ∞, ``reach_threshold=1``) lets the ∞ set creep a cell
per step past the truly unreachable set; see :mod:`._vi_reach` for the rule, why its ∞
set converges to the true one as the grid is refined, and what ∞ means with noise.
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
from wf_mujoco.feedback._vi_collision import StepChecker
from wf_mujoco.feedback._vi_grid import Grid
from wf_mujoco.feedback._vi_model import TransitionModel, build_model
from wf_mujoco.feedback._vi_reach import REACH_EPS, proper_states, reachable_model
from wf_mujoco.feedback._vi_stage import (
    STAGE_COSTS,
    Outcome,
    StageCost,
    check_noise,
    stage_cost_function,
    successors,
)
from wf_mujoco.feedback._vi_sweep import Sweeper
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
        is_free: the collision check used (a callable or a CollisionChecker), or None
            (not saved).
        stats: solver statistics (iterations, residuals, times, sizes, memory).
        collision_samples: ``(k,)`` states checked along a step of each action (the
            endpoint included), as in the model the values were solved on.
        reach: ``(size,)`` the interpolation chain's probability of reaching X_G
            (:func:`~wf_mujoco.feedback._vi_reach.reach_probability`), or None with the
            strict rule.
        reach_threshold: p̄; with ``reach`` a step is finite when each outcome's
            interpolated reach is ≥ p̄, its G interpolated over the finite corners and
            renormalised, as in the model G was solved on (1: the strict rule, G(f) = ∞
            as soon as a corner of positive weight is ∞).
    """

    system: Any
    grid: Grid
    values: np.ndarray
    actions: np.ndarray
    dt: float
    stage_cost: str | StageCost = "time"
    noise: tuple[Outcome, ...] = (Outcome(1.0),)
    is_free: Any = None
    stats: dict[str, Any] = field(default_factory=dict)
    collision_samples: np.ndarray | None = None
    reach: np.ndarray | None = None
    reach_threshold: float = 1.0

    def __post_init__(self) -> None:
        k = self.actions.shape[0]
        samples = 1 if self.collision_samples is None else self.collision_samples
        self.collision_samples = np.broadcast_to(np.asarray(samples, np.int64), (k,)).copy()

    def __call__(self, states: ArrayLike) -> np.ndarray:
        """Interpolated G* ``(N,)`` at ``states`` ``(N, n)``; ∞ outside the grid or unreachable.

        With :attr:`reach`: ∞ where the interpolated reach is below :attr:`reach_threshold`,
        else G over the cell's finite corners, renormalised (the rule G was solved with).
        """
        x = np.asarray(states, dtype=float).reshape(-1, self.grid.ndim)
        return self._interpolate(x)

    def _interpolate(self, x: np.ndarray) -> np.ndarray:
        if self.reach is None or self.reach_threshold >= 1.0:
            return self.grid.interpolate(self.values, x)
        index, weight, inside = self.grid.corners(x)
        g = self.values[index]
        finite = np.isfinite(g)
        kept = np.where(finite, weight, 0.0)
        total = kept.sum(axis=1)
        reach = (weight * self.reach[index]).sum(axis=1)
        ok = inside & (total > 0.0) & (reach >= (self.reach_threshold - REACH_EPS) * weight.sum(1))
        out = np.full(x.shape[0], np.inf)
        out[ok] = (kept[ok] * np.where(finite[ok], g[ok], 0.0)).sum(axis=1) / total[ok]
        return out

    def q_values(self, states: ArrayLike) -> np.ndarray:
        """``(N, k)`` l(x, u) + E G*(f(x, u, θ)) for every action of U_d (eqs. (8), (11)).

        A step that collides at any of its ``collision_samples`` states costs ∞, as in
        the model G* was solved on; so does one with an outcome of too little reach
        (see :attr:`reach_threshold`).
        """
        x = np.asarray(states, dtype=float).reshape(-1, self.grid.ndim)
        n_states, k = x.shape[0], self.actions.shape[0]
        cost_fn = stage_cost_function(self.stage_cost)
        checker = None if self.is_free is None else StepChecker(self.is_free)
        expected = np.zeros((k, n_states))
        for outcome in self.noise:
            if outcome.probability == 0.0:
                continue
            ends = np.stack([successors(self.system, x, u, self.dt, outcome) for u in self.actions])
            g = self._interpolate(ends.reshape(-1, self.grid.ndim)).reshape(k, n_states)
            if checker is not None:
                free = checker.steps_free(
                    self.system, x, self.actions, self.dt, outcome, self.collision_samples, ends
                )
                g[~free] = np.inf
            expected += outcome.probability * g
        out = np.empty((n_states, k))
        for a, u in enumerate(self.actions):
            out[:, a] = np.asarray(cost_fn(x, u, self.dt), dtype=float) + expected[a]
        return out

    def policy(self, hold: float | None = None) -> ValueFunctionPlan:
        """The feedback plan π(x) = argmin_u l(x, u) + G*(f_d(x, u)) (eq. (8)), each
        action held ``hold`` s (default Δt; see :class:`ValueFunctionPlan`)."""
        return ValueFunctionPlan(self, hold)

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
            collision_samples=self.collision_samples,
            stats=np.array(json.dumps(self.stats, default=float)),
            reach_threshold=np.array(self.reach_threshold),
            **({} if self.reach is None else {"reach": self.reach}),
        )

    @classmethod
    def load(
        cls,
        path: str | Path,
        *,
        stage_cost: StageCost | None = None,
        is_free: Any = None,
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
                collision_samples=(
                    np.array(data["collision_samples"]) if "collision_samples" in data else None
                ),
                reach=np.array(data["reach"]) if "reach" in data else None,
                reach_threshold=(
                    float(data["reach_threshold"]) if "reach_threshold" in data else 1.0
                ),
            )


class ValueFunctionPlan(Plan):
    """π(x) = argmin_{u ∈ U_d} l(x, u) + G*(f_d(x, u)) (eq. (8)), batched over states.

    Where every action leads to ∞ (goal unreachable) the first action of U_d is returned.
    With ``hold`` (s) an action, once chosen, is held that long before π is evaluated
    again: the discrete-time model G* was computed for (Section II-C) holds each action
    for Δt, and re-deciding sooner breaks the rhythm of its manoeuvres (a car then
    chatters between forward and reverse in place). The decision falls on the control
    period nearest to ``hold`` after the last one. ``hold = 0`` decides at every call.

    Args:
        value_function: G* and its model.
        hold: seconds an action is held; default the model's Δt.
    """

    name = "value-iteration"

    def __init__(self, value_function: ValueFunction, hold: float | None = None):
        self.value_function = value_function
        self.hold = float(value_function.dt if hold is None else hold)
        if not (np.isfinite(self.hold) and self.hold >= 0.0):
            raise ConfigError(f"hold={hold!r} must be a time >= 0 (s)")
        self.reset(1)

    def reset(self, batch: int = 1) -> None:
        """Forget the held actions of ``batch`` worlds."""
        self._held: np.ndarray | None = None
        self._since = np.full(batch, -np.inf)
        self._last_t: float | None = None

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        """Actions ``(B, m)`` for states ``eta`` ``(B, n)`` at time ``t`` (s)."""
        x = np.asarray(eta, dtype=float).reshape(-1, self.value_function.grid.ndim)
        if self._held is None or self._held.shape[0] != x.shape[0]:
            self.reset(x.shape[0])
        fresh = self._held is None or self._last_t is None or t <= self._last_t
        period = 0.0 if fresh else t - self._last_t
        self._last_t = t
        due = t - self._since >= self.hold - 0.5 * period - 1e-9
        if fresh:
            due[:] = True
        if np.any(due):
            q = self.value_function.q_values(x[due])
            chosen = self.value_function.actions[np.argmin(q, axis=1)]
            if self._held is None:
                self._held = np.empty((x.shape[0], chosen.shape[1]))
            self._held[due] = chosen
            self._since[due] = t
        return self._held.copy()


# --------------------------------------------------------------------- solvers


def _result(model: TransitionModel, system, values, stage_cost, noise, is_free, stats, reach):
    stats.update(
        states=model.grid.size,
        actions=model.n_actions,
        nnz=int(model.matrix.nnz),
        matrix_bytes=model.matrix_bytes,
        build_time=model.build_time,
        finite_states=int(np.count_nonzero(np.isfinite(values))),
        dtype=model.dtype.name,
        collision_samples=model.collision_samples.tolist(),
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
        collision_samples=model.collision_samples,
        reach=reach,
        reach_threshold=stats.get("reach_threshold", 1.0),
    )


def solve_value_iteration(
    model: TransitionModel,
    *,
    max_iterations: int = 10_000,
    tol: float = 1e-9,
    initial: np.ndarray | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Iterate eq. (9) on a prebuilt model until max |ΔG| < tol and the ∞ set is fixed.

    G starts at l_F on X_G, ∞ where no plan reaches X_G with probability 1
    (:func:`proper_states`) and 0 elsewhere, and rises to G* (costs ≥ 0). Starting at ∞
    everywhere instead would keep ∞ wherever X_G is reached only "eventually", through
    interpolation cells that feed back on themselves. With a float32 model the sweeps
    run in float32 and also stop once max |ΔG| is within 4 units of float32 rounding of
    the largest finite G (they cannot resolve less). Returns G ``(size,)`` (float64) and
    statistics (iterations, residuals, converged, solve_time, proper_time, sweep_time).
    """
    start = time.perf_counter()
    if initial is None:
        proper, _ = proper_states(model)
        values = model.initial_values(proper)
    else:
        values = np.array(initial, dtype=float)
    proper_time = time.perf_counter() - start
    values = np.ascontiguousarray(values, dtype=model.dtype)
    new = np.empty_like(values)
    floor = 0.0 if model.dtype == np.float64 else 4.0 * float(np.finfo(model.dtype).eps)
    residuals: list[float] = []
    converged = False
    sweep_start = time.perf_counter()
    with Sweeper(model, threads if threads is not None else model.threads) as sweeper:
        for _ in range(int(max_iterations)):
            resid, changed, g_max = sweeper.sweep(values, new)
            residuals.append(resid)
            values, new = new, values
            if changed == 0 and (resid < tol or resid <= floor * g_max):
                converged = True
                break
    sweep_time = time.perf_counter() - sweep_start
    stats = {
        "method": "value_iteration",
        "tol": tol,
        "iterations": len(residuals),
        "residuals": residuals,
        "converged": converged,
        "solve_time": time.perf_counter() - start,
        "proper_time": proper_time,
        "sweep_time": sweep_time,
        "threads": sweeper.threads,
    }
    return values.astype(float), stats


def value_iteration(
    system,
    grid: Grid,
    *,
    dt: float,
    actions: ArrayLike | None = None,
    stage_cost: str | StageCost = "time",
    final_cost: Callable[[np.ndarray], np.ndarray] | None = None,
    goal: Any = None,
    is_free: Any = None,
    max_iterations: int = 10_000,
    tol: float = 1e-9,
    noise: Sequence[Outcome] | None = None,
    collision_samples: int | Sequence[int] = 1,
    collision_resolution: float | None = None,
    dtype: str = "float64",
    threads: int | None = None,
    reach_threshold: float = 0.5,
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
        is_free: collision check, a callable ``(N, n) → bool (N,)`` or a
            CollisionChecker; a step that collides at any of its ``collision_samples``
            states, or ends outside the grid, costs ∞.
        max_iterations, tol: stop when max |ΔG| over finite entries < tol (cost units).
        noise: nature outcomes (eq. (11)); None for the deterministic model.
        collision_samples: states checked along each step, evenly spaced in time, the
            endpoint included (1: the endpoint only); one number or one per action.
        collision_resolution: with a CollisionChecker, the largest footprint
            displacement between checked states (m); sets the samples per action.
        dtype: ``"float64"`` (default) or ``"float32"`` sweeps: float32 moves a third
            less memory per sweep; G then differs from float64 by a few 1e-6 relative
            (measured: 4.5e-5 s on G up to 17.6 s, a 41² × 24 Dubins grid).
        threads: threads for the build and the sweeps (default: the usable CPUs).
        reach_threshold: p̄: G is finite where the interpolation chain reaches X_G with
            probability ≥ p̄, each step interpolated over its corners there (renormalised);
            1 keeps the strict rule (∞ as soon as a corner of positive weight is ∞), whose
            ∞ set creeps past the unreachable set. See :mod:`._vi_reach`.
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
        collision_samples=collision_samples,
        collision_resolution=collision_resolution,
        dtype=dtype,
        threads=threads,
    )
    model, reach, reach_stats = reachable_model(
        model, reach_threshold, max_iterations=max_iterations, threads=threads
    )
    values, stats = solve_value_iteration(model, max_iterations=max_iterations, tol=tol)
    stats.update(reach_stats)
    return _result(model, system, values, stage_cost, noise, is_free, stats, reach)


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
    is_free: Any = None,
    max_iterations: int = 1_000,
    noise: Sequence[Outcome] | None = None,
    collision_samples: int | Sequence[int] = 1,
    collision_resolution: float | None = None,
    threads: int | None = None,
    reach_threshold: float = 0.5,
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
        collision_samples=collision_samples,
        collision_resolution=collision_resolution,
        threads=threads,
    )
    model, reach, reach_stats = reachable_model(
        model, reach_threshold, max_iterations=max_iterations, threads=threads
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
        **reach_stats,
    }
    return _result(model, system, values, stage_cost, noise, is_free, stats, reach)


def dijkstra_like(
    system,
    grid: Grid,
    *,
    dt: float,
    actions: ArrayLike | None = None,
    stage_cost: str | StageCost = "time",
    final_cost: Callable[[np.ndarray], np.ndarray] | None = None,
    goal: Any = None,
    is_free: Any = None,
    noise: Sequence[Outcome] | None = None,
    min_weight: float = 0.5,
    collision_samples: int | Sequence[int] = 1,
    collision_resolution: float | None = None,
    threads: int | None = None,
    reach_threshold: float = 0.5,
) -> ValueFunction:
    """G by a Dijkstra-like label-setting search backward from X_G (positive costs).

    Grid states are finalised one at a time, cheapest first, from a priority queue
    seeded with X_G. When a state is finalised, every pair (x, u) whose successor cell
    has it as a corner gains its weight; once the finalised corners of f_d(x, u) carry
    at least ``min_weight`` of the weight, ``l(x, u) + Σ_fin w G / Σ_fin w`` (eq. (10)
    over the finalised corners only, renormalised) is pushed for x, and x takes the
    first value popped. It runs on the model :func:`value_iteration` solves (the same
    reachable set and renormalised steps, ``reach_threshold``). One pass,
    O(nnz log size). Arguments as :func:`value_iteration`; the stage cost must be > 0.

    Why it differs from value and policy iteration: label setting is exact only for a
    *causal* scheme, where every corner of the step x takes is cheaper than x. Eq. (10)
    is not causal in general: with Δt one velocity cell the successor's cell straddles a
    position cell, and one corner is often dearer than x (x itself, or its neighbour).
    With ``min_weight < 1`` those dearer corners are left out and their weight handed
    to the cheaper ones, so every step rounds towards X_G and the error compounds along
    the path; it does not shrink with the grid. Measured, bug trap (41² × 9² grid,
    Δt 0.5 s): G(x_I) = 11.95 s with the strict rule (12.13 s now) where value and
    policy iteration give 13.53 s (13.02 s now); 1-D double integrator, median
    G − G_VI = −0.27 s at h = 0.1 and −0.25 s at h = 0.05. With ``min_weight = 1`` only
    complete cells count: G is then the cost of a plan, ≥ the VI fixed point, and equal
    to it wherever the optimal steps are causal (tested on a 1-D integrator with
    Δt = 1.5 cells), but a state whose cells all have a corner finalised after it stays
    ∞ (bug trap: 13.14 s and all of VI's finite states; double integrator: only 45 of
    1359 states finite at h = 0.1).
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
        collision_samples=collision_samples,
        collision_resolution=collision_resolution,
        threads=threads,
    )
    model, reach, reach_stats = reachable_model(model, reach_threshold, threads=threads)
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
        **reach_stats,
    }
    return _result(model, system, values, stage_cost, noise, is_free, stats, reach)


STAGE_COST_NAMES = tuple(STAGE_COSTS)


# ------------------------------------------------------------------ scenarios

SCENARIO_REQUIRES = ("car|differential|point-mass", "planar")
"""The tags of the systems :func:`scenario_value_function` picks a grid, Δt and U_d for:
the cars, the differential drive, the planar double integrator and the lander."""


def _supported(system) -> bool:
    tags = system.tags
    return ("car" in tags or "differential" in tags or "point-mass" in tags) and "planar" in tags


def scenario_defaults(scenario) -> dict[str, Any]:
    """Grid spacing per axis, Δt (s), speed bound (m/s) and U_d for a scenario's system.

    Positions: no wider than the goal tolerance nor than half the robot's half-width
    (the lander, coarser: the goal one cell thick, at most its half-width); headings:
    the goal's heading tolerance, at most π/16; velocities: 0.5 m/s over ±2 m/s.
    Δt: 0.5 s for the double integrator and the lander (one velocity cell per step at
    1 m/s²; the lander's U_d is :func:`lander_actions`, throttles that accelerate it by
    exactly that); None for the cars and the differential drive, whose Δt follows the
    grid: one heading cell per step at full steer (cars), one position cell per step
    at full speed (differential drive). The planar double integrator keeps its
    51² × 9² default grid.
    """
    from wf_mujoco.planning.grid import half_width

    system = scenario.system
    if not _supported(system):
        raise ConfigError(
            "value-iteration plans are built for planar cars, differential drives and point "
            f"masses (tags {' and '.join(SCENARIO_REQUIRES)}), not {system.name!r} "
            f"(tags: {', '.join(sorted(system.tags))}); use 'tracker' (value_iteration() "
            "itself takes any system)"
        )
    tol = np.asarray(scenario.goal.tolerance, dtype=float)
    ix, iy = system.config_indices[:2]
    xmin, ymin, xmax, ymax = scenario.workspace.bounds
    if "point-mass" in system.tags and "thrusters" not in system.tags:
        spacing = [(xmax - xmin) / 50, (ymax - ymin) / 50, 0.5, 0.5]
        return {"spacing": spacing, "dt": 0.5, "speed_bound": 2.0}
    if "thrusters" in system.tags:
        pos = np.minimum(2.0 * tol[[ix, iy]], half_width(scenario))
        spacing = [pos[0], pos[1], 0.5, 0.5]
        return {
            "spacing": spacing,
            "dt": 0.5,
            "speed_bound": 2.0,
            "actions": lander_actions(system, 1.0),
        }
    finite = [t for t in tol[[ix, iy]] if np.isfinite(t)]
    h = float(min([*finite, 0.5 * half_width(scenario)]))
    h_theta = float(min(tol[system.heading_index], np.pi / 16))
    return {"spacing": [h, h, h_theta], "dt": None, "speed_bound": 2.0}


def lander_actions(system, accel: float) -> np.ndarray | None:
    """Throttles ``(9, 3)`` that accelerate the lander by exactly −a, 0 or a along each
    axis (no side thrust, left or right × vertical thrust at hover − a, hover, hover + a),
    so that with Δt = cell / a every step moves each velocity by one grid cell; None if
    the thrusters cannot (a side thruster weaker than m a, or f_u < m (g + a) or g < a).
    """
    m, g = system.mass, system.gravity
    left, right = m * accel / system.thrust_left, m * accel / system.thrust_right
    ups = [m * (g + s * accel) / system.thrust_up for s in (-1.0, 0.0, 1.0)]
    if max(left, right, ups[-1]) > 1.0 or ups[0] < 0.0:
        return None
    sides = [(0.0, 0.0), (left, 0.0), (0.0, right)]
    return np.array([(lt, rt, up) for lt, rt in sides for up in ups])


def _default_dt(system, grid: Grid) -> float:
    """Δt (s) for a car or differential drive: one heading cell per step at full steer
    (cars), one position cell per step at full speed (differential drive)."""
    if "differential" in system.tags:
        return float(min(grid.spacing[:2]) / (system.wheel_speed_max * system.wheel_radius))
    return float(grid.spacing[system.heading_index] * system.turning_radius / system.speed_max)


def scenario_value_function(
    scenario,
    *,
    cells: Sequence[int | None] | None = None,
    dt: float | None = None,
    speed_bound: float | None = None,
    stage_cost: str = "time",
    tol: float = 1e-6,
    max_iterations: int = 5000,
    collision_resolution: float | None = None,
    dtype: str = "float64",
    threads: int | None = None,
    reach_threshold: float = 0.9,
) -> ValueFunction:
    """G* by value iteration for a scenario, on the grid of :func:`scenario_defaults`.

    The grid spans the workspace (positions), the circle (headings) and ±``speed_bound``
    (velocities) with a point at the goal centre (:func:`scenario_grid`). Obstacles are
    lifted into X through the scenario's collision checker, every step checked at
    states no more than ``collision_resolution`` m of footprint motion apart (default:
    half the coarser position spacing, at most a quarter of the robot's half-width).

    Args:
        cells: grid points per axis, None entries (or None) for the defaults.
        dt: Δt (s) of f_d; default from :func:`scenario_defaults`.
        speed_bound: velocity half-range of the grid (m/s).
        reach_threshold: as :func:`value_iteration`, but 0.9 by default: this plan runs
            in a mismatched true world, and the states the grid chain reaches with
            probability 1/2 to 9/10, a band O(√h) wide along obstacles and the edge of
            the reachable set, are a margin it needs (measured with 0.5: the parallel
            parker and the lander touch an obstacle in MuJoCo, the bug-trap plan passes
            3 cm from a corner; with 0.9 all three reach the goal, in 15.4 s, 16.4 s and
            14.5 s, against 15.9 s, 19.5 s and 16.1 s with the strict rule).
        stage_cost, tol, max_iterations, dtype, threads: as :func:`value_iteration`.
    """
    from wf_mujoco.feedback._vi_grid import scenario_grid

    defaults = scenario_defaults(scenario)
    grid = scenario_grid(
        scenario,
        spacing=defaults["spacing"],
        cells=cells,
        speed_bound=defaults["speed_bound"] if speed_bound is None else float(speed_bound),
    )
    ix, iy = scenario.system.config_indices[:2]
    if collision_resolution is None:
        from wf_mujoco.planning.grid import half_width

        coarse = 0.5 * float(max(grid.spacing[ix], grid.spacing[iy]))
        collision_resolution = min(coarse, 0.25 * half_width(scenario))
    if dt is None:
        dt = defaults["dt"] if defaults["dt"] is not None else _default_dt(scenario.system, grid)
    return value_iteration(
        scenario.system,
        grid,
        dt=float(dt),
        actions=defaults.get("actions"),
        stage_cost=stage_cost,
        goal=scenario.goal,
        is_free=scenario.checker,
        max_iterations=max_iterations,
        tol=tol,
        collision_resolution=collision_resolution,
        dtype=dtype,
        threads=threads,
        reach_threshold=reach_threshold,
    )
