"""The discretised stage problem of value iteration: sparse transitions, costs, ∞ masks.

For every action u of U_d the successors ``f_d(x, u)`` of all grid points are computed
once; their multilinear weights form a sparse matrix P_u (``size × size``), so
``P_u @ G`` is ``G(f_d(x, u))`` at every grid point (eqs. (9)–(10)). With nature
actions θ (eq. (11)) P_u is the probability-weighted sum of the matrices of each θ, so
``P_u @ G = Σ_θ P(θ) G(f(x, u, θ))``. Pairs (x, u) whose step collides anywhere along
the motion (checked at sub-samples of the step, :mod:`._vi_collision`) or leaves the
grid have cost ∞ and an empty row; so do goal states (termination). With two or more
outcomes the model also keeps each outcome's own rows (:attr:`TransitionModel.outcome_matrix`),
which the reachability of :mod:`._vi_reach` treats one outcome at a time.

Speed: the matrices are built with array arithmetic only (no per-state Python), with
int32 indices, optionally float32 weights; a sweep of eq. (9) is one compiled pass over
them (:mod:`._vi_sweep`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback._vi_collision import REACH_MARGIN, StepChecker, path_lengths, probe_points
from wf_mujoco.feedback._vi_grid import Grid
from wf_mujoco.feedback._vi_stage import (
    Outcome,
    StageCost,
    check_noise,
    check_threads,
    default_threads,
    stage_cost_function,
    successors,
    value_dtype,
)
from wf_mujoco.feedback._vi_sweep import StateMajor, Sweeper

# -------------------------------------------------------------------- the model


@dataclass
class TransitionModel:
    """The precomputed stage problem over a grid, actions stacked as blocks of rows.

    Attributes:
        grid: the grid over X.
        actions: U_d ``(k, m)``.
        dt: Δt (s).
        matrix: csr ``(k·size, size)``; rows ``a·size .. (a+1)·size`` are P_{u_a}; int32
            indices, float64 or float32 weights (:attr:`dtype`).
        cost: ``(k·size,)`` stage cost l(x, u_a) in :attr:`dtype`, ∞ where the step
            collides or leaves the grid (its row is then empty).
        goal: ``(size,)`` bool, grid points in X_G (terminal, G = final cost).
        terminal: ``(size,)`` final cost at goal points (0 elsewhere).
        free: ``(size,)`` bool, grid points that are collision-free.
        build_time: wall time of the precomputation (s).
        collision_samples: ``(k,)`` states checked along each step of each action.
        threads: threads of a sweep (:func:`default_threads` unless set).
        outcome_matrix: with ``m ≥ 2`` nature outcomes, csr ``(k·m·size, size)`` float64:
            row ``(a·m + t)·size + x`` holds the interpolation weights of outcome t alone
            (summing to 1, not scaled by P(θ_t)), empty where the step is invalid; None
            for a deterministic model (:attr:`matrix` is then its one outcome).
        outcome_probabilities: ``(m,)`` P(θ_t) of those rows, or None.

    A sweep reads the rows state-major (:meth:`state_major`, made on first use and kept:
    as much memory again as :attr:`matrix_bytes`).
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
    collision_samples: np.ndarray = field(default=None)  # type: ignore[assignment]
    threads: int = field(default_factory=default_threads)
    outcome_matrix: sp.csr_matrix | None = None
    outcome_probabilities: np.ndarray | None = None
    _state_major: StateMajor | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.collision_samples is None:
            self.collision_samples = np.ones(self.n_actions, dtype=np.int64)

    @property
    def n_actions(self) -> int:
        """k = |U_d|."""
        return self.actions.shape[0]

    @property
    def n_outcomes(self) -> int:
        """m, the nature outcomes with their own rows (1 for a deterministic model)."""
        return 1 if self.outcome_probabilities is None else len(self.outcome_probabilities)

    @property
    def dtype(self) -> np.dtype:
        """Precision of the weights, costs and G in a sweep."""
        return self.matrix.dtype

    @property
    def matrix_bytes(self) -> int:
        """Memory of the sparse matrices and the cost vector (bytes)."""
        m = self.matrix
        return int(m.data.nbytes + m.indices.nbytes + m.indptr.nbytes + self.cost.nbytes)

    def state_major(self) -> StateMajor:
        """:attr:`matrix` and :attr:`cost` with rows reordered ``x·k + a``, as a sweep reads
        them; made once (on :attr:`threads`) and remade if either attribute is replaced."""
        rows = self._state_major
        if rows is None or not rows.matches(self.matrix, self.cost):
            rows = StateMajor.of(self.matrix, self.cost, self.n_actions, self.threads)
            self._state_major = rows
        return rows

    def initial_values(self, proper: np.ndarray | None = None) -> np.ndarray:
        """G_0 ``(size,)``: l_F on X_G, 0 on the ``proper`` states, ∞ elsewhere.

        Starting below G* and rising to it needs no sentinel for ∞: a state keeps ∞ only
        if no plan reaches X_G from it with probability 1 (see
        :func:`~wf_mujoco.feedback._vi_reach.proper_states`).
        """
        values = np.where(self.goal, self.terminal, np.inf)
        if proper is not None:
            values[proper & ~self.goal] = 0.0
        return values

    def q_values(self, values: np.ndarray) -> np.ndarray:
        """``(k, size)`` l(x, u) + G(f_d(x, u)) for all grid points and actions (eq. (9))."""
        v = np.asarray(values, dtype=self.dtype)
        return (self.cost + self.matrix @ v).reshape(self.n_actions, self.grid.size)

    def backup(self, values: np.ndarray, threads: int | None = None) -> np.ndarray:
        """One sweep of eq. (9) over the grid: ``(size,)`` min over u, goal fixed.

        ∞ stays ∞ where ``values`` has it (improper states); weights are > 0, so the
        products never form 0 · ∞, and costs ≥ 0 never form ∞ − ∞. Equal to
        ``q_values(values).min(axis=0)`` with those fixes up to rounding (each row's sum
        starts from l(x, u) instead of adding it last).
        """
        v = np.ascontiguousarray(values, dtype=self.dtype)
        out = np.empty_like(v)
        with Sweeper(self, threads if threads is not None else self.threads) as sweeper:
            sweeper.sweep(v, out)
        return out


# -------------------------------------------------------------------- building


def build_model(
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
    collision_samples: int | Sequence[int] = 1,
    collision_resolution: float | None = None,
    dtype: str = "float64",
    threads: int | None = None,
) -> TransitionModel:
    """Precompute P_u, l(x, u) and the ∞ masks for every action (see the module doc).

    Args:
        collision_samples: states checked along each step (evenly spaced in time, the
            endpoint included), one number or one per action; 1 checks the endpoint.
        collision_resolution: with a CollisionChecker as ``is_free``, the largest
            footprint displacement between checks (m); raises ``collision_samples``
            per action to ⌈footprint path length / resolution⌉.
        dtype: ``"float64"`` or ``"float32"`` weights and costs (float32 halves the
            weights' memory; the sweeps then run in float32, ~1e-7 relative rounding
            per sweep).
        threads: threads for the build and the sweeps (default: the usable CPUs).
    Other arguments as :func:`~wf_mujoco.feedback.value_iteration.value_iteration`.
    """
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
    k = acts.shape[0]
    cost_fn = stage_cost_function(stage_cost)
    outcomes = tuple(o for o in check_noise(noise) if o.probability != 0.0)
    dtype_ = value_dtype(dtype)
    n_threads = check_threads(threads)
    checker = None if is_free is None else StepChecker(is_free)
    samples = _samples(collision_samples, k)
    reach = None
    if collision_resolution is not None and (checker is None or checker.checker is None):
        raise ConfigError(
            "collision_resolution needs a CollisionChecker as is_free (it bounds how far the "
            "footprint moves); with a plain callable pass collision_samples instead"
        )
    if checker is not None and checker.checker is not None:
        probe = probe_points(grid, checker.checker)
        lengths = path_lengths(checker.checker, system, probe, acts, dt, outcomes)
        reach = REACH_MARGIN * lengths
        if collision_resolution is not None:
            res = float(collision_resolution)
            if not (np.isfinite(res) and res > 0):
                raise ConfigError(
                    f"collision_resolution={collision_resolution!r} must be a distance > 0 (m)"
                )
            samples = np.maximum(samples, np.ceil(lengths / res - 1e-9).astype(np.int64))
    points = grid.points()
    size = grid.size
    goal_mask = (
        np.zeros(size, dtype=bool) if goal is None else np.asarray(goal.contains(points), bool)
    )
    terminal = np.zeros(size)
    if final_cost is not None:
        terminal[goal_mask] = np.asarray(final_cost(points[goal_mask]), dtype=float)
    free = np.ones(size, dtype=bool) if checker is None else checker.free_points(grid, points)
    clearance = None
    if checker is not None and checker.checker is not None:
        clearance = checker.clearance(grid, points, free & ~goal_mask)

    movable = free & ~goal_mask

    def block(a: int) -> tuple[np.ndarray, list, list, np.ndarray]:
        return _action_block(
            system, grid, points, acts[a], dt, cost_fn, outcomes, movable,
            checker, int(samples[a]), clearance, None if reach is None else float(reach[a]),
        )  # fmt: skip

    with ThreadPoolExecutor(max(1, min(n_threads, k))) as pool:
        parts = list(pool.map(block, range(k)))
        counts = np.concatenate([p[0] for p in parts])
        nnz = int(counts.sum(dtype=np.int64))
        itype = np.int32 if max(nnz, size) < 2**31 - 1 else np.int64
        indptr = np.zeros(k * size + 1, dtype=itype)
        np.cumsum(counts, dtype=itype, out=indptr[1:])
        indices = _gather_parts([i for p in parts for i in p[1]], itype, pool)
        data = _gather_parts([w for p in parts for w in p[2]], dtype_, pool)
        cost = _gather_parts([p[3] for p in parts], dtype_, pool)
    outcome_matrix = _outcome_matrix([p[4] for p in parts], size) if len(outcomes) > 1 else None
    del parts
    matrix = sp.csr_matrix((data, indices, indptr), shape=(k * size, size))
    return TransitionModel(
        grid=grid,
        actions=acts,
        dt=float(dt),
        matrix=matrix,
        cost=cost,
        goal=goal_mask,
        terminal=terminal,
        free=free,
        build_time=time.perf_counter() - start,
        collision_samples=samples,
        threads=n_threads,
        outcome_matrix=outcome_matrix,
        outcome_probabilities=(
            None if outcome_matrix is None else np.array([o.probability for o in outcomes])
        ),
    )


def _outcome_matrix(blocks: list[list[list[tuple]]], size: int) -> sp.csr_matrix:
    """The per-outcome rows ``(a·m + t)·size + x`` from ``blocks[a][b][t]`` = (entries per
    row, indices, weights) of action a, row block b, outcome t."""
    counts, indices, data = [], [], []
    for per_action in blocks:
        m = len(per_action[0])
        for t in range(m):
            for block in per_action:
                c, i, w = block[t]
                counts.append(c)
                indices.append(i)
                data.append(w)
    counts_all = np.concatenate(counts)
    indptr = np.zeros(counts_all.size + 1, dtype=np.int64)
    np.cumsum(counts_all, out=indptr[1:])
    return sp.csr_matrix(
        (np.concatenate(data), np.concatenate(indices), indptr),
        shape=(counts_all.size, size),
    )


def _gather_parts(parts: list[np.ndarray], dtype: Any, pool: ThreadPoolExecutor) -> np.ndarray:
    """``np.concatenate(parts)`` as ``dtype``, the copies spread over ``pool``'s threads
    (first writes to fresh memory are slow enough to be worth sharing)."""
    ends = np.cumsum([p.size for p in parts])
    out = np.empty(int(ends[-1]) if len(parts) else 0, dtype=dtype)

    def put(j: int) -> None:
        out[ends[j] - parts[j].size : ends[j]] = parts[j]

    list(pool.map(put, range(len(parts))))
    return out


def _action_block(
    system,
    grid: Grid,
    points: np.ndarray,
    u: np.ndarray,
    dt: float,
    cost_fn: StageCost,
    outcomes: tuple[Outcome, ...],
    valid: np.ndarray,
    checker: StepChecker | None,
    samples: int,
    clearance: np.ndarray | None,
    reach: float | None,
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray], np.ndarray, list]:
    """P_u's rows of one action: entries per row, index and weight blocks, l(x, u) (∞ if
    invalid), and per row block the rows of each outcome alone (empty with one outcome).

    ``valid`` ``(size,)``: the grid points whose steps may be finite (free, not goal).
    """
    size = grid.size
    cost = np.asarray(cost_fn(points, u, dt), dtype=float).reshape(size)
    if np.any(cost < 0) or np.any(np.isnan(cost)):
        raise ConfigError("stage_cost must be >= 0 and not NaN; shift it by a constant")
    valid = valid.copy()
    counts = np.zeros(size, dtype=np.int32)
    index_parts, weight_parts, outcome_parts = [], [], []
    # Blocks of grid points keep the temporaries (2^n corners per state) in cache.
    for s0 in range(0, size, BUILD_BLOCK):
        s1 = min(size, s0 + BUILD_BLOCK)
        c, i, w, per_outcome = _block_rows(
            system, grid, points, s0, s1, u, dt, outcomes, valid, checker, samples,
            clearance, reach,
        )  # fmt: skip
        counts[s0:s1] = c
        index_parts.append(i)
        weight_parts.append(w)
        outcome_parts.append(per_outcome)
    return counts, index_parts, weight_parts, np.where(valid, cost, np.inf), outcome_parts


BUILD_BLOCK = 1 << 15
"""Grid points per block of the matrix build."""


def _block_rows(
    system,
    grid: Grid,
    points: np.ndarray,
    s0: int,
    s1: int,
    u: np.ndarray,
    dt: float,
    outcomes: tuple[Outcome, ...],
    valid: np.ndarray,
    checker: StepChecker | None,
    samples: int,
    clearance: np.ndarray | None,
    reach: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Rows ``s0 .. s1`` of P_u: entries per row, indices, weights, and (with two or more
    outcomes) each outcome's own (entries per row, indices, unscaled weights); clears
    ``valid`` there."""
    pts = points[s0:s1]
    ok = valid[s0:s1]  # a view: the checks below clear it in place
    index_parts, weight_parts, raw_parts = [], [], []
    for outcome in outcomes:
        x_next = successors(system, pts, u, dt, outcome)
        index, weight, inside = grid.corners(x_next)
        ok &= inside
        if checker is not None:
            rows = np.flatnonzero(ok)
            free = checker.step_is_free(
                system, pts, rows, u, dt, outcome, x_next[rows], samples,
                None if clearance is None else clearance[s0:s1], reach,
            )  # fmt: skip
            ok[rows[~free]] = False
        index_parts.append(index)
        raw_parts.append(weight)
        weight_parts.append(weight if outcome.probability == 1.0 else weight * outcome.probability)
    per_outcome = []
    if len(outcomes) > 1:
        for index_t, weight_t in zip(index_parts, raw_parts, strict=True):
            keep_t = (weight_t > 0.0) & ok[:, None]
            per_outcome.append(
                (np.count_nonzero(keep_t, axis=1), index_t[keep_t], weight_t[keep_t])
            )
    index = index_parts[0] if len(index_parts) == 1 else np.concatenate(index_parts, axis=1)
    weight = weight_parts[0] if len(weight_parts) == 1 else np.concatenate(weight_parts, axis=1)
    keep = weight > 0.0
    keep &= ok[:, None]
    counts = np.count_nonzero(keep, axis=1)
    indices, data = index[keep], weight[keep]
    if len(index_parts) > 1:
        # The outcomes' corners overlap: merge them (duplicates summed), each row in
        # decreasing index order, as a deterministic row on a non-periodic grid has it.
        n_rows = s1 - s0
        indptr = np.zeros(n_rows + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        merged = sp.csr_matrix((data, indices, indptr), shape=(n_rows, grid.size))
        merged.sum_duplicates()
        merged.eliminate_zeros()
        counts = np.diff(merged.indptr)
        start = np.repeat(merged.indptr[:-1], counts)
        flip = start + np.repeat(merged.indptr[1:], counts) - 1 - np.arange(merged.nnz)
        indices, data = merged.indices[flip], merged.data[flip]
    return counts, indices, data, per_outcome


def _samples(collision_samples: int | Sequence[int], k: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(collision_samples), (k,))
    if not np.all(np.equal(np.mod(arr, 1), 0)) or np.any(arr < 1):
        raise ConfigError(
            f"collision_samples={collision_samples!r} must be integers >= 1 (one or per action)"
        )
    return arr.astype(np.int64)
