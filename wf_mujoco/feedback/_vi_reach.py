"""Almost-sure reachability of X_G over the interpolation graph of a transition model:
the proper states, from which some plan reaches X_G with probability 1."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    from wf_mujoco.feedback._vi_model import TransitionModel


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
