"""The discretised stage problem of value iteration: sparse transitions, costs, ∞ masks.

For every action u of U_d the successors ``f_d(x, u)`` of all grid points are computed
once; their multilinear weights form a sparse matrix P_u (``size × size``), so
``P_u @ G`` is ``G(f_d(x, u))`` at every grid point (eqs. (9)–(10)). With nature
actions θ (eq. (11)) P_u is the probability-weighted sum of the matrices of each θ, so
``P_u @ G = Σ_θ P(θ) G(f(x, u, θ))``. Pairs (x, u) whose successor leaves the grid or
collides have cost ∞ and an empty row; so do goal states (termination).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike
from scipy.sparse import csgraph

from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback._vi_grid import Grid

StageCost = Callable[[np.ndarray, np.ndarray, float], np.ndarray]
"""l(x, u): states ``(N, n)``, one action ``(m,)``, dt (s) → cost ``(N,)`` ≥ 0."""


def _time_cost(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return np.full(x.shape[0], dt)


def _quadratic_cost(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return dt * (np.sum(x * x, axis=1) + float(np.dot(u, u)))


def _energy_cost(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return np.full(x.shape[0], dt * float(np.dot(u, u)))


STAGE_COSTS: dict[str, StageCost] = {
    "time": _time_cost,
    "quadratic": _quadratic_cost,
    "energy": _energy_cost,
}
"""Named stage costs l(x, u) Δt: ``time`` = Δt (G in s), ``quadratic`` = (|x|² + |u|²) Δt,
``energy`` = |u|² Δt (zero for a zero action, so only with actions that all act)."""


def stage_cost_function(stage_cost: str | StageCost) -> StageCost:
    """The callable l(x, u, dt) for a name of :data:`STAGE_COSTS` or a callable."""
    if callable(stage_cost):
        return stage_cost
    try:
        return STAGE_COSTS[stage_cost]
    except (KeyError, TypeError):
        raise ConfigError(
            f"stage_cost={stage_cost!r} is unknown; choose one of {sorted(STAGE_COSTS)} "
            "or pass a callable l(x (N, n), u (m,), dt) -> (N,)"
        ) from None


@dataclass(frozen=True)
class Outcome:
    """One nature action θ of eq. (11) with its probability P(θ).

    The perturbed step is ``f_d(x, scale ⊙ u + offset, Δt) + state_offset``: wheel slip
    on the speed of a car is ``Outcome(0.2, action_scale=(0.8, 1.0))``.

    Args:
        probability: P(θ) in [0, 1]; the outcomes of one noise model sum to 1.
        action_scale: scalar or ``(m,)`` factor on the action.
        action_offset: scalar or ``(m,)`` added to the scaled action (action units).
        state_offset: scalar or ``(n,)`` added to the successor state (state units).
    """

    probability: float
    action_scale: Any = 1.0
    action_offset: Any = 0.0
    state_offset: Any = 0.0

    def as_row(self, m: int, n: int) -> np.ndarray:
        """``(1 + 2m + n,)``: probability, scale, offset, state offset (for saving)."""
        return np.concatenate(
            [
                [float(self.probability)],
                np.broadcast_to(np.asarray(self.action_scale, dtype=float), (m,)),
                np.broadcast_to(np.asarray(self.action_offset, dtype=float), (m,)),
                np.broadcast_to(np.asarray(self.state_offset, dtype=float), (n,)),
            ]
        )

    @classmethod
    def from_row(cls, row: np.ndarray, m: int, n: int) -> Outcome:
        """Inverse of :meth:`as_row`."""
        return cls(float(row[0]), row[1 : 1 + m], row[1 + m : 1 + 2 * m], row[1 + 2 * m :])


def check_noise(noise: Sequence[Outcome] | None) -> tuple[Outcome, ...]:
    """The outcomes of a noise model (one certain outcome for None); ConfigError if invalid."""
    if noise is None:
        return (Outcome(1.0),)
    outcomes = tuple(noise)
    if not outcomes or not all(isinstance(o, Outcome) for o in outcomes):
        raise ConfigError("noise must be a non-empty list of Outcome(probability, ...)")
    probs = np.array([o.probability for o in outcomes], dtype=float)
    if np.any(probs < 0) or abs(probs.sum() - 1.0) > 1e-9:
        raise ConfigError(
            f"noise probabilities {probs.tolist()} must be >= 0 and sum to 1; rescale them"
        )
    return outcomes


def successors(
    system, states: np.ndarray, u: np.ndarray, dt: float, outcome: Outcome
) -> np.ndarray:
    """``f(x, u, θ)`` ``(N, n)`` for states ``(N, n)`` and one action ``(m,)`` (eq. (11))."""
    m, n = system.action_dim, system.state_dim
    row = outcome.as_row(m, n)
    u_theta = row[1 : 1 + m] * u + row[1 + m : 1 + 2 * m]
    x_next = system.step(states, np.broadcast_to(u_theta, (states.shape[0], m)), dt)
    return x_next + row[1 + 2 * m :]


@dataclass
class TransitionModel:
    """The precomputed stage problem over a grid, actions stacked as blocks of rows.

    Attributes:
        grid: the grid over X.
        actions: U_d ``(k, m)``.
        dt: Δt (s).
        matrix: csr ``(k·size, size)``; rows ``a·size .. (a+1)·size`` are P_{u_a}.
        cost: ``(k·size,)`` stage cost l(x, u_a), ∞ where the step collides or leaves
            the grid (its row is then empty).
        goal: ``(size,)`` bool, grid points in X_G (terminal, G = final cost).
        terminal: ``(size,)`` final cost at goal points (0 elsewhere).
        free: ``(size,)`` bool, grid points that are collision-free.
        build_time: wall time of the precomputation (s).
    """

    grid: Grid
    actions: np.ndarray
    dt: float
    matrix: sp.csr_matrix
    cost: np.ndarray
    goal: np.ndarray
    terminal: np.ndarray
    free: np.ndarray
    build_time: float

    @property
    def n_actions(self) -> int:
        """k = |U_d|."""
        return self.actions.shape[0]

    @property
    def matrix_bytes(self) -> int:
        """Memory of the sparse matrices and the cost vector (bytes)."""
        m = self.matrix
        return int(m.data.nbytes + m.indices.nbytes + m.indptr.nbytes + self.cost.nbytes)

    def initial_values(self, proper: np.ndarray | None = None) -> np.ndarray:
        """G_0 ``(size,)``: l_F on X_G, 0 on the ``proper`` states, ∞ elsewhere.

        Starting below G* and rising to it needs no sentinel for ∞: a state keeps ∞ only
        if no plan reaches X_G from it with probability 1 (see :func:`proper_states`).
        """
        values = np.where(self.goal, self.terminal, np.inf)
        if proper is not None:
            values[proper & ~self.goal] = 0.0
        return values

    def q_values(self, values: np.ndarray) -> np.ndarray:
        """``(k, size)`` l(x, u) + G(f_d(x, u)) for all grid points and actions (eq. (9))."""
        return (self.cost + self.matrix @ values).reshape(self.n_actions, self.grid.size)

    def backup(self, values: np.ndarray) -> np.ndarray:
        """One sweep of eq. (9) over the grid: ``(size,)`` min over u, goal fixed.

        ∞ stays ∞ where ``values`` has it (improper states); weights are > 0, so the
        products never form 0 · ∞, and costs ≥ 0 never form ∞ − ∞.
        """
        out = self.q_values(values).min(axis=0)
        out[~np.isfinite(values)] = np.inf
        out[self.goal] = self.terminal[self.goal]
        return out


def build_model(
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
) -> TransitionModel:
    """Precompute P_u, l(x, u) and the ∞ masks for every action (see the module doc)."""
    start = time.perf_counter()
    if grid.ndim != system.state_dim:
        raise ConfigError(
            f"grid has {grid.ndim} axes but {system.name} has n={system.state_dim}; "
            f"build the grid over {system.state_names}"
        )
    acts = system.action_set if actions is None else actions
    if acts is None:
        raise ConfigError(f"{system.name} has no action_set; pass actions=(k, m) array")
    acts = np.asarray(acts, dtype=float).reshape(-1, system.action_dim)
    cost_fn = stage_cost_function(stage_cost)
    outcomes = check_noise(noise)
    points = grid.points()
    size = grid.size
    goal_mask = (
        np.zeros(size, dtype=bool) if goal is None else np.asarray(goal.contains(points), bool)
    )
    terminal = np.zeros(size)
    if final_cost is not None:
        terminal[goal_mask] = np.asarray(final_cost(points[goal_mask]), dtype=float)
    free = np.ones(size, dtype=bool) if is_free is None else np.asarray(is_free(points), bool)
    blocks, costs = [], []
    for u in acts:
        cost = np.asarray(cost_fn(points, u, dt), dtype=float).reshape(size)
        if np.any(cost < 0) or np.any(np.isnan(cost)):
            raise ConfigError("stage_cost must be >= 0 and not NaN; shift it by a constant")
        valid = free & ~goal_mask
        total = None
        for outcome in outcomes:
            if outcome.probability == 0.0:
                continue
            x_next = successors(system, points, u, dt, outcome)
            weights, inside = grid.interpolation_matrix(x_next)
            ok = inside if is_free is None else inside & np.asarray(is_free(x_next), bool)
            valid &= ok
            term = weights if outcome.probability == 1.0 else weights * outcome.probability
            total = term if total is None else total + term
        block = sp.diags(valid.astype(float)) @ total
        block = sp.csr_matrix(block)
        block.eliminate_zeros()
        blocks.append(block)
        costs.append(np.where(valid, cost, np.inf))
    matrix = sp.csr_matrix(sp.vstack(blocks, format="csr"))
    if matrix.indices.dtype != np.int32 and matrix.nnz < 2**31 - 1 and size < 2**31 - 1:
        matrix.indices = matrix.indices.astype(np.int32)
        matrix.indptr = matrix.indptr.astype(np.int32)
    return TransitionModel(
        grid=grid,
        actions=acts,
        dt=float(dt),
        matrix=matrix,
        cost=np.concatenate(costs),
        goal=goal_mask,
        terminal=terminal,
        free=free,
        build_time=time.perf_counter() - start,
    )


def proper_states(model: TransitionModel, max_rounds: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """States from which some plan reaches X_G with probability 1, and one such plan.

    The almost-sure reachability fixed point over the interpolation graph (a corner with
    positive weight is a possible successor): keep the states Y that can reach X_G with
    positive probability using only actions whose every successor lies in Y, until Y is
    stable. Each round is a breadth-first search backward from X_G (O(nnz)).

    Returns ``proper`` ``(size,)`` bool (goal included) and ``policy`` ``(size,)`` int:
    for each proper non-goal state, the action by which the search reached it, a plan
    that reaches X_G with probability 1 (−1 elsewhere).
    """
    size, k = model.grid.size, model.n_actions
    mat = model.matrix
    row_state = np.tile(np.arange(size), k)
    row_action = np.repeat(np.arange(k), size)
    valid = np.isfinite(model.cost)
    goal_idx = np.flatnonzero(model.goal)
    keep = np.ones(size, dtype=bool)
    policy = np.full(size, -1, dtype=np.int64)
    for _ in range(max_rounds):
        leaves = (mat @ (~keep).astype(float)) > 0.0
        allowed = valid & ~leaves & keep[row_state]
        sub = mat[allowed]
        sources = np.repeat(row_state[allowed], np.diff(sub.indptr))
        # Reverse edges corner -> state, and a virtual root (index size) -> every goal state.
        rows = np.concatenate([sub.indices.astype(np.int64), np.full(goal_idx.size, size)])
        cols = np.concatenate([sources, goal_idx])
        graph = sp.csr_matrix(
            (np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(size + 1, size + 1)
        )
        order, pred = csgraph.breadth_first_order(
            graph, size, directed=True, return_predecessors=True
        )
        reached = np.zeros(size + 1, dtype=bool)
        reached[order] = True
        new_keep = reached[:size] | model.goal
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    states = np.flatnonzero(keep & ~model.goal)
    corner = pred[states]
    allowed_sa = allowed.reshape(k, size)
    for a in range(k):
        todo = policy[states] < 0
        if not np.any(todo):
            break
        s_a, c_a = states[todo], corner[todo]
        hit = np.asarray(mat[a * size + s_a, c_a]).ravel() > 0.0
        hit &= allowed_sa[a, s_a]
        policy[s_a[hit]] = a
    del row_action
    return keep, policy
