"""Which grid states can reach X_G: where G* is finite, and the model G* is solved on.

Eq. (10) makes a step a random move. From x under u (and nature's outcome θ, eq. (11))
the interpolated successor is a lottery over the corners c of the cell of f(x, u, θ)
with probabilities w_c: a Markov chain whose mean step is the model's own and whose
step deviates from it by less than a cell (Kushner and Dupuis' locally consistent
chain). Which states get G = ∞ is a choice of how that lottery is read.

**The strict rule** (G(f) = ∞ as soon as one corner of positive weight is ∞: the
almost-sure reachability of :func:`proper_states`, ``reach_threshold = 1``) asks X_G to
be reached along *every* corner sequence. One sequence may round the same way at every
step, a fraction of a cell each time; over the T/Δt steps of a path with Δt ∝ h that
adds up to O(T) whatever h, so the ∞ set grows past the truly unreachable set by a band
that does not shrink as the grid is refined (the front creeps about a cell per braking
step). Renormalising over the finite corners, ∞ only when all are, errs the other way
as widely (one corner sequence drifts *towards* X_G). A threshold on the finite
corners' share of the weight is a rounding rule, and rounding is no consistent dynamics
either (with Δt one cell, a step slower than half a cell rounds to standing still);
measured, even a threshold on the one-step reach probability inside the recursion below
creeps (5 % of the 1-D double integrator's grid wrongly ∞, at every h).

**The rule used** reads the lottery as chance. The reach probability P
(:func:`reach_probability`) is the least fixed point of ``P(x) = max_u min_θ Q_θ(x, u)``,
``Q_θ = Σ_c w^θ_c P(c)``, with P = 1 on X_G and 0 where no step is valid
(:func:`valid_steps`). The finite set is Y = {P ≥ p̄} (``reach_threshold``). On Y, G
solves eq. (9)/(11) with each outcome's interpolation taken over its corners in Y, the
weights renormalised, using the steps whose every outcome has ``Q_θ ≥ p̄``
(:func:`restrict`); off Y, G = ∞.

Why its ∞ set converges to the true unreachable set as h → 0 (Δt ∝ h, f Lipschitz),
for any p̄ in (0, 1): the chain's deviation from the model's path under the same
(feedback) actions is a martingale of roundings, each of mean 0 and variance at most
n h²/4; over the N = T/Δt steps its variance is O(n T h) (times Gronwall's factor), so
by Doob's inequality the chain stays within any δ of the model's path with probability
→ 1. Hence a state from which the model reaches X_G (δ deep) staying δ inside the valid
region has P → 1, finite once h is small; a state from which every model path collides
or leaves the grid δ before reaching X_G has P → 0: ∞. Only a band of width O(√h) about
the true boundary may be misclassified, either way. (With X_G shrinking with the grid,
as in the double-integrator test, the open-loop argument fails near X_G but feedback
steers the chain in. Measured there, the grid's share wrongly ∞ (analytic T* finite):
strict 13.1 %, 13.8 %, 14.2 %, 14.4 % at h = 0.1, 0.05, 0.025, 0.0125; p̄ = 0.5: 0.71 %,
0.37 %, 0.18 %, 0.10 %; p̄ = 0.9: 4.8 %, 3.05 %, 2.15 %, 1.5 %; none wrongly finite.)

Nature's outcomes enter as an adversary (min over θ) and the grid's lottery as chance:
a state is finite when some plan reaches X_G, whatever the outcomes, with grid
probability ≥ p̄, and a step may be taken only if each of its outcomes keeps Q_θ ≥ p̄.
In the limit this is eq. (11)'s ∞: an expected cost is finite only if X_G is reached
with probability 1, and collisions and exits being absorbing, no finite sequence of
outcomes (each of positive probability) may lead to one. The expectation over θ itself
is kept exact; only each outcome's interpolation is renormalised (conditioned on the
corners in Y). The one case this is stricter than eq. (11): an outcome that can stall a
plan for ever (e.g. ``action_scale = 0``), which chance would end but an adversary
repeats.

Every state of Y has a plan reaching X_G with probability 1 in the restricted chain,
so G is finite on Y: take an optimal stationary plan σ of P; at x in Y its step has
every Q_θ ≥ P(x) ≥ p̄, so it is kept. If a closed class C ⊆ Y ∖ X_G of the restricted
chain under σ existed, on its states of largest P = m ≥ p̄ every Q_θ ≥ m forces all the
weight (kept or dropped) onto states of P = m, so that set is closed in the full chain
and never reaches X_G under σ, contradicting P = m > 0. :func:`proper_states` of the
restricted model checks it.
"""

from __future__ import annotations

import itertools
import time
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback._vi_stage import check_threads
from wf_mujoco.feedback._vi_sweep import StateMajor, reach_rows

if TYPE_CHECKING:
    from wf_mujoco.feedback._vi_model import TransitionModel

REACH_EPS = 1e-9
"""Slack on the reach threshold for rounding (a step whose corners all have P = 1 may sum
to 1 − 1e-16)."""


def _gather_rows(
    indptr: np.ndarray, indices: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The entries of CSR ``rows`` concatenated, and the end of each row's run in them."""
    start = indptr[rows]
    lens = indptr[rows + 1] - start
    ends = np.cumsum(lens, dtype=np.int64)
    total = int(ends[-1]) if ends.size else 0
    itype = np.int32 if indices.size < 2**31 - 1 else np.int64
    offsets = np.arange(total, dtype=itype)
    offsets += np.repeat((start - (ends - lens)).astype(itype), lens)
    return indices[offsets], ends


def _owners(ends: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Which row of a :func:`_gather_rows` result each entry ``positions`` came from."""
    return np.searchsorted(ends, positions, side="right")


def _first_of_each(keys: np.ndarray, stamp: np.ndarray) -> np.ndarray:
    """Positions of one occurrence of every distinct key (linear time, via ``stamp``)."""
    pos = np.arange(keys.size, dtype=stamp.dtype)
    stamp[keys] = pos
    return pos[stamp[keys] == pos]


class _Reach:
    """Backward search over the interpolation graph: corner c → pair (x, u) → state x.

    Keeps, for every state attached to the search tree, the pair ``(x, u)`` through
    which it was reached and the corner ``c`` of that pair's successor cell it came
    from; the tree's root is X_G.
    """

    def __init__(self, model: TransitionModel):
        mat = model.matrix
        self.size, self.k = model.grid.size, model.n_actions
        self.p_indptr, self.p_indices = mat.indptr, mat.indices
        structure = sp.csr_matrix(
            (np.ones(mat.nnz, dtype=np.int8), mat.indices, mat.indptr), shape=mat.shape
        ).tocsc()
        self.t_indptr, self.t_pairs = structure.indptr, structure.indices  # c → pairs (x, u)
        self.allowed = np.isfinite(model.cost)
        self.pair = np.full(self.size, -1, dtype=np.int64)
        self.corner = np.full(self.size, -1, dtype=np.int64)
        self.stamp = np.empty(max(self.size, 1), dtype=np.int64)

    def grow(self, frontier: np.ndarray, open_: np.ndarray) -> None:
        """Attach the ``open_`` states that reach ``frontier`` by allowed pairs (BFS)."""
        size = self.size
        while frontier.size:
            pairs, ends = _gather_rows(self.t_indptr, self.t_pairs, frontier)
            states = pairs % size
            sel = np.flatnonzero(self.allowed[pairs] & open_[states])
            first = sel[_first_of_each(states[sel], self.stamp)]
            new = states[first]
            self.pair[new] = pairs[first]
            self.corner[new] = frontier[_owners(ends, first)]
            open_[new] = False
            frontier = new

    def subtree(self, roots: np.ndarray, in_tree: np.ndarray) -> np.ndarray:
        """``(size,)`` bool: ``roots`` and every state attached below them."""
        size = self.size
        below = np.zeros(size, dtype=bool)
        below[roots] = True
        frontier = roots
        while frontier.size:
            pairs, ends = _gather_rows(self.t_indptr, self.t_pairs, frontier)
            states = pairs % size
            held = np.flatnonzero(self.pair[states] == pairs)  # tree pairs; check the corner
            child = held[self.corner[states[held]] == frontier[_owners(ends, held)]]
            child = child[in_tree[states[child]] & ~below[states[child]]]
            frontier = np.unique(states[child])
            below[frontier] = True
        return below

    def reattach(self, orphans: np.ndarray, in_tree: np.ndarray) -> None:
        """Attach ``orphans`` (bool, cleared as they attach) to the rest of the tree."""
        size, k = self.size, self.k
        xs = np.flatnonzero(orphans)
        pairs = (np.arange(k)[:, None] * size + xs[None, :]).reshape(-1)
        pairs = pairs[self.allowed[pairs]]
        corners, ends = _gather_rows(self.p_indptr, self.p_indices, pairs)
        attached = in_tree & ~orphans
        hit = np.flatnonzero(attached[corners])
        pairs_hit, corners_hit = pairs[_owners(ends, hit)], corners[hit].astype(np.int64)
        states = pairs_hit % size
        first = _first_of_each(states, self.stamp)
        new = states[first]
        self.pair[new] = pairs_hit[first]
        self.corner[new] = corners_hit[first]
        orphans[new] = False
        self.grow(new, orphans)

    def disallow(self, removed: np.ndarray) -> np.ndarray:
        """Forbid the pairs with a corner in ``removed`` states; the tree states they held."""
        pairs, _ = _gather_rows(self.t_indptr, self.t_pairs, removed)
        pairs = pairs[self.allowed[pairs]]
        self.allowed[pairs] = False
        states = pairs % self.size
        return np.unique(states[self.pair[states] == pairs])


def proper_states(
    model: TransitionModel, max_rounds: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """States from which some plan reaches X_G with probability 1, and one such plan.

    The almost-sure reachability fixed point over the interpolation graph (a corner with
    positive weight is a possible successor): the largest set Y of states that can reach
    X_G with positive probability using only actions whose every successor lies in Y.
    One breadth-first search backward from X_G over all valid pairs gives a first Y and
    a search tree; then, round by round, the pairs with a corner outside Y are forbidden,
    the states below a forbidden tree pair are detached and searched again from the rest
    of the tree, and those that find no way back leave Y. Each round costs only the
    detached part, and the result equals recomputing the whole search every round.

    Returns ``proper`` ``(size,)`` bool (goal included) and ``policy`` ``(size,)`` int:
    for each proper non-goal state, the action of its tree pair, a plan that reaches X_G
    with probability 1 (−1 elsewhere). ``max_rounds`` caps the rounds (None: until Y is
    stable).
    """
    size = model.grid.size
    search = _Reach(model)
    goal_idx = np.flatnonzero(model.goal)
    open_ = ~model.goal
    search.grow(goal_idx, open_)
    in_tree = ~open_
    removed = np.flatnonzero(open_)
    rounds = 0
    while removed.size and (max_rounds is None or rounds < max_rounds):
        rounds += 1
        broken = search.disallow(removed)
        broken = broken[in_tree[broken] & ~model.goal[broken]]
        if broken.size == 0:
            break
        orphans = search.subtree(broken, in_tree)
        search.pair[orphans] = -1
        search.corner[orphans] = -1
        search.reattach(orphans, in_tree)
        removed = np.flatnonzero(orphans)
        in_tree[removed] = False
    policy = np.full(size, -1, dtype=np.int64)
    attached = in_tree & ~model.goal
    policy[attached] = search.pair[attached] // size
    return in_tree, policy


# ------------------------------------------------------------- reach probability


def check_reach_threshold(threshold: float) -> float:
    """``threshold`` as a float in (0, 1]; ConfigError otherwise."""
    value = float(threshold)
    if not 0.0 < value <= 1.0:
        raise ConfigError(
            f"reach_threshold={threshold!r} is invalid; choose 0 < reach_threshold <= 1 "
            "(0.5: finite where X_G is reached with grid probability >= 1/2; 1: the strict rule)"
        )
    return value


def valid_steps(model: TransitionModel) -> np.ndarray:
    """``(k·size,)`` bool: the steps G may use. A step must be valid (collision-free along
    its motion, inside the grid) and its successor's cell (each outcome's) must have no
    corner in collision: eq. (10) cannot blend G across an obstacle's boundary, and such
    a cell lies within a cell of one (the strict rule forbids these steps too). The margin
    is at most a cell, so it vanishes as the grid is refined."""
    valid = np.isfinite(model.cost)
    blocked = ~model.free & ~model.goal
    if blocked.any():
        valid &= (model.matrix @ blocked.astype(model.dtype)) == 0.0
    return valid


def _outcome_rows(model: TransitionModel, threads: int) -> StateMajor:
    """The rows of each outcome state-major, ``(x·k + a)·m + t``."""
    if model.outcome_matrix is None:
        return model.state_major()
    k, m = model.n_actions, model.n_outcomes
    return StateMajor.of(
        model.outcome_matrix, np.zeros(model.outcome_matrix.shape[0]), k * m, threads
    )


def reach_probability(
    model: TransitionModel,
    *,
    initial: np.ndarray | None = None,
    max_iterations: int = 10_000,
    tol: float = 1e-7,
    threads: int | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """P ``(size,)``: the probability that the interpolation chain reaches X_G (module doc).

    The least fixed point of ``P(x) = max_u min_θ Q_θ(x, u)``, ``Q_θ = Σ_c w^θ_c P(c)``
    (0 where no step is valid, 1 on X_G), by Jacobi sweeps (deterministic, on
    ``threads``) rising from ``initial`` (default the indicator of :func:`proper_states`,
    where P = 1 already) until max |ΔP| < ``tol``. Returns P and statistics
    (reach_iterations, reach_converged, reach_residual).
    """
    n_threads = check_threads(threads)
    size = model.grid.size
    if initial is None:
        initial = proper_states(model)[0].astype(float)
    values = np.array(initial, dtype=np.float64)
    values[model.goal] = 1.0
    new = np.empty_like(values)
    rows = _outcome_rows(model, n_threads)
    k, m = model.n_actions, model.n_outcomes
    valid = np.ascontiguousarray(valid_steps(model).reshape(k, size).T).reshape(-1)
    goal = np.flatnonzero(model.goal).astype(np.int64)
    block = int(np.clip(size // (4 * n_threads), 2048, 131072))
    spans = [(s, min(size, s + block)) for s in range(0, size, block)]

    def work(span: tuple[int, int], g: np.ndarray, out: np.ndarray) -> float:
        return float(
            reach_rows(
                rows.indptr, rows.indices, rows.data, valid, m, g, out, goal,
                span[0], span[1],
            )
        )  # fmt: skip

    resid, iterations, converged = np.inf, 0, False
    with ThreadPoolExecutor(n_threads) as pool:
        for iterations in range(1, int(max_iterations) + 1):  # noqa: B007 - in the stats
            parts = pool.map(work, spans, itertools.repeat(values), itertools.repeat(new))
            resid = max(parts, default=0.0)
            values, new = new, values
            if resid < tol:
                converged = True
                break
    return values, {
        "reach_iterations": iterations,
        "reach_converged": converged,
        "reach_residual": float(resid),
    }


def restrict(model: TransitionModel, reach: np.ndarray, threshold: float) -> TransitionModel:
    """The model G is solved on: the admissible steps only, each outcome interpolated over
    its corners in Y = {reach ≥ threshold} with the weights renormalised (module doc).

    A step is admissible when it is valid and every outcome's ``Σ_c w_c reach(c)`` is at
    least ``threshold``; the others get cost ∞ and an empty row. Rows that lose no corner
    keep their weights bit for bit, in their order; the model itself is returned when
    nothing changes.
    """
    from wf_mujoco.feedback._vi_model import TransitionModel

    size, k = model.grid.size, model.n_actions
    bar = float(threshold) - REACH_EPS
    in_y = (np.asarray(reach) >= bar) | model.goal
    valid = valid_steps(model)
    if model.outcome_matrix is None:
        per_outcome, probs = model.matrix, np.ones(1)
    else:
        per_outcome, probs = model.outcome_matrix, np.asarray(model.outcome_probabilities)
    m = probs.size
    q = (per_outcome @ np.asarray(reach, dtype=float)).reshape(k, m, size)
    kept_weight = (per_outcome @ in_y.astype(float)).reshape(k, m, size)
    weight = (per_outcome @ np.ones(size)).reshape(k, m, size)
    allowed = valid & np.all(q >= bar * weight, axis=1).reshape(-1)
    keep = in_y[per_outcome.indices]
    counts = np.diff(per_outcome.indptr)
    row_of = np.repeat(np.arange(per_outcome.shape[0]), counts)
    outcome_row_allowed = np.repeat(allowed.reshape(k, 1, size), m, axis=1).reshape(-1)
    keep &= outcome_row_allowed[row_of]
    lossy = np.bincount(row_of[~in_y[per_outcome.indices]], minlength=per_outcome.shape[0]) > 0
    lossy &= outcome_row_allowed
    if np.array_equal(allowed, valid) and not lossy.any():
        return model
    scale = np.where(lossy, 1.0 / np.where(lossy, kept_weight.reshape(-1), 1.0), 1.0)
    if m == 1:
        data = per_outcome.data.copy()
        lossy_entries = lossy[row_of]
        data[lossy_entries] *= scale[row_of[lossy_entries]]
        new_counts = np.bincount(row_of[keep], minlength=per_outcome.shape[0])
        indptr = np.zeros(per_outcome.shape[0] + 1, dtype=per_outcome.indptr.dtype)
        np.cumsum(new_counts, out=indptr[1:])
        matrix = sp.csr_matrix(
            (data[keep].astype(model.dtype), per_outcome.indices[keep], indptr),
            shape=model.matrix.shape,
        )
    else:
        matrix = _merge_outcomes(per_outcome, probs, scale, keep, row_of, k, size, model.dtype)
    cost = np.where(allowed, model.cost, np.inf).astype(model.dtype)
    return TransitionModel(
        grid=model.grid,
        actions=model.actions,
        dt=model.dt,
        matrix=matrix,
        cost=cost,
        goal=model.goal,
        terminal=model.terminal,
        free=model.free,
        build_time=model.build_time,
        collision_samples=model.collision_samples,
        threads=model.threads,
    )


def _merge_outcomes(per_outcome, probs, scale, keep, row_of, k, size, dtype) -> sp.csr_matrix:
    """Rows ``a·size + x`` = Σ_t P(θ_t) · scale · (outcome t's kept entries), merged as the
    model build merges them (outcome by outcome, duplicates summed, indices decreasing)."""
    m = probs.size
    a, t, x = np.unravel_index(row_of[keep], (k, m, size))
    target = a * size + x
    data = per_outcome.data[keep] * (probs[t] * scale[row_of[keep]])
    # Stable by target row: within a row, outcome 0's entries first, then outcome 1's, ...
    order = np.argsort(target, kind="stable")
    target, data, cols = target[order], data[order], per_outcome.indices[keep][order]
    indptr = np.zeros(k * size + 1, dtype=np.int64)
    np.cumsum(np.bincount(target, minlength=k * size), out=indptr[1:])
    merged = sp.csr_matrix((data, cols, indptr), shape=(k * size, size))
    merged.sum_duplicates()
    merged.eliminate_zeros()
    counts = np.diff(merged.indptr)
    start = np.repeat(merged.indptr[:-1], counts)
    flip = start + np.repeat(merged.indptr[1:], counts) - 1 - np.arange(merged.nnz)
    itype = np.int32 if max(merged.nnz, size) < 2**31 - 1 else np.int64
    return sp.csr_matrix(
        (merged.data[flip].astype(dtype), merged.indices[flip].astype(itype),
         merged.indptr.astype(itype)),
        shape=(k * size, size),
    )  # fmt: skip


def reachable_model(
    model: TransitionModel,
    reach_threshold: float = 0.5,
    *,
    max_iterations: int = 10_000,
    tol: float = 1e-7,
    threads: int | None = None,
) -> tuple[TransitionModel, np.ndarray | None, dict[str, Any]]:
    """The model G is solved on, the reach probability P (None with the strict rule,
    ``reach_threshold = 1``) and statistics (reach_time and those of
    :func:`reach_probability`). See the module doc."""
    threshold = check_reach_threshold(reach_threshold)
    start = time.perf_counter()
    if threshold >= 1.0:
        return model, None, {"reach_threshold": 1.0, "reach_time": 0.0}
    proper, _ = proper_states(model)
    reach, stats = reach_probability(
        model,
        initial=proper.astype(float),
        max_iterations=max_iterations,
        tol=tol,
        threads=threads if threads is not None else model.threads,
    )
    restricted = restrict(model, reach, threshold)
    stats.update(reach_threshold=threshold, reach_time=time.perf_counter() - start)
    return restricted, reach, stats
