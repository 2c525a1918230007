"""Sweeps of eq. (9) on a transition model: one compiled pass over the transition rows.

``G'(x) = min_a l(x, u_a) + (P_a G)(x)``, then G' = l_F on X_G and ∞ where G is ∞, with
the residual statistics of the stopping rule gathered in the same pass: the rows are
read once, G' written once, and no ``(k·size,)`` products or scratch vectors exist.

The pass reads the rows state-major (:class:`StateMajor`, row ``x·k + a``), a copy of
the model's action-major matrix kept on the model: the k rows of a grid point are then
adjacent, and so are the entries of G they gather, which measured ~2× faster than
walking the action-major matrix (in tiles or row by row) on the 100³ benchmark.

The kernel is compiled by numba (``cache=True`` keeps the machine code in
``__pycache__``, so only a process that finds no cache pays the JIT, ~1 s per dtype;
:func:`warm_up` triggers it) and releases the GIL, so the blocks of a sweep run truly in
parallel on the threads. It indexes with unsigned integers, which spares the check for
negative indices numba adds to every signed array access (measured ~1.8× on the
sweep).
"""

from __future__ import annotations

import itertools
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
import scipy.sparse as sp

from wf_mujoco.feedback._vi_stage import check_threads

if TYPE_CHECKING:
    from wf_mujoco.feedback._vi_model import TransitionModel


@numba.njit(nogil=True, cache=True, fastmath=False)
def sweep_rows(indptr, indices, data, cost, values, out, goal, terminal, s0, s1):
    """``out[s0:s1]`` ← eq. (9) at grid points ``s0 .. s1``; returns the block's statistics.

    ``indptr, indices, data``: the state-major CSR ``(k·size, size)`` (row ``x·k + a``);
    ``cost`` ``(k·size,)`` in the same order; ``values``, ``out`` ``(size,)``, distinct;
    ``goal`` sorted goal indices (int64) and ``terminal`` their l_F, in the dtype of
    ``values``. Each row's sum starts from l(x, u) and adds its entries in order (as
    scipy's ``csr_matvec`` onto l), in the dtype of the arrays; fastmath stays off so
    the sums are not reordered. Returns (max |out − values| over entries finite in
    both, entries that changed finiteness, largest finite entry of ``out`` or 0).
    """
    size = values.shape[0]
    one, two = np.uint64(1), np.uint64(2)
    k = np.uint64(cost.shape[0] // size)
    inf = np.inf
    resid = 0.0
    changed = 0
    g_max = 0.0
    gi = np.searchsorted(goal, s0)
    n_goal = goal.shape[0]
    r = np.uint64(s0) * k
    j = np.uint64(indptr[r])  # rows are adjacent: each starts where the last ended
    for i in range(np.uint64(s0), np.uint64(s1)):
        # The first action's row apart, not ``a == 0 or acc < best``, which measured
        # slower. Two entries per turn halve the loops' branches (rows have 4 entries,
        # or 2, or 0, so the exit is poorly predicted); the additions stay in order.
        best = cost[r]
        end = np.uint64(indptr[r + one])
        while j + one < end:
            best += data[j] * values[np.uint64(indices[j])]
            best += data[j + one] * values[np.uint64(indices[j + one])]
            j += two
        if j < end:
            best += data[j] * values[np.uint64(indices[j])]
            j = end
        r += one
        for _ in range(one, k):
            acc = cost[r]
            end = np.uint64(indptr[r + one])
            while j + one < end:
                acc += data[j] * values[np.uint64(indices[j])]
                acc += data[j + one] * values[np.uint64(indices[j + one])]
                j += two
            if j < end:
                acc += data[j] * values[np.uint64(indices[j])]
                j = end
            r += one
            if acc < best:
                best = acc
        old = values[i]
        if gi < n_goal and goal[gi] == np.int64(i):
            best = terminal[gi]
            gi += 1
        elif old == inf:  # improper: G ≥ 0, so ∞ is the only non-finite value
            best = old
        out[i] = best
        if best < inf:
            g_max = max(g_max, best)
            if old < inf:
                resid = max(resid, abs(best - old))
            else:
                changed += 1
        elif old < inf:
            changed += 1
    return resid, changed, g_max


@numba.njit(nogil=True, cache=True)
def reach_rows(indptr, indices, data, valid, m, values, out, goal, s0, s1):
    """``out[s0:s1]`` ← ``max_a min_t Σ_c w^t_c P(c)`` (0 without a valid action, 1 on
    X_G): a sweep of the reach probability of
    :func:`~wf_mujoco.feedback._vi_reach.reach_probability`.

    ``indptr, indices, data``: a state-major CSR whose rows ``(x·k + a)·m + t`` hold
    outcome t of action a at x (``m = 1``: the model's own state-major rows); ``valid``
    ``(k·size,)`` bool in the order ``x·k + a``; ``values``, ``out`` ``(size,)`` float64
    in [0, 1], distinct; ``goal`` sorted goal indices (int64). Each row's sum is divided
    by its weights' sum (1 up to rounding: float32 weights summing to 1 + 1e-7 would
    otherwise let P creep up around a loop), and the result never falls below ``values``
    (the iteration rises from a sub-solution, so a fall is rounding). Returns
    max |out − values| over the block.
    """
    size = values.shape[0]
    k = valid.shape[0] // size
    resid = 0.0
    gi = np.searchsorted(goal, s0)
    n_goal = goal.shape[0]
    for i in range(s0, s1):
        best = 0.0
        if gi < n_goal and goal[gi] == i:
            best = 1.0
            gi += 1
        else:
            for a in range(k):
                if not valid[i * k + a]:
                    continue
                worst = 1.0
                for t in range(m):
                    r = (i * k + a) * m + t
                    acc = 0.0
                    total = 0.0
                    for j in range(indptr[r], indptr[r + 1]):
                        acc += data[j] * values[indices[j]]
                        total += data[j]
                    worst = min(worst, acc / total if total > 0.0 else 0.0)
                best = max(best, worst)
            best = max(best, values[i])
        out[i] = best
        resid = max(resid, abs(best - values[i]))
    return resid


@numba.njit(nogil=True, cache=True)
def _copy_rows(indptr, indices, data, new_indptr, new_indices, new_data, size, s0, s1):
    """Rows ``a·size + x`` of the action-major CSR into rows ``x·k + a``, for x in s0..s1."""
    k = (indptr.shape[0] - 1) // size
    for x in range(s0, s1):
        for a in range(k):
            src, dst = a * size + x, x * k + a
            q = new_indptr[dst]
            for p in range(indptr[src], indptr[src + 1]):
                new_indices[q] = indices[p]
                new_data[q] = data[p]
                q += 1


@dataclass(frozen=True)
class StateMajor:
    """The transition rows and stage costs reordered state-major: row ``x·k + a`` is row
    ``a·size + x`` of :attr:`TransitionModel.matrix` (same entries, same order).

    Attributes: ``indptr`` ``(k·size + 1,)``, ``indices`` ``(nnz,)``, ``data`` ``(nnz,)``
    and ``cost`` ``(k·size,)``, dtypes as in the model; ``source``, the arrays it was
    made from (to tell when the model's were replaced).
    """

    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray
    cost: np.ndarray
    source: tuple

    @classmethod
    def of(cls, matrix: sp.csr_matrix, cost: np.ndarray, k: int, threads: int) -> StateMajor:
        """Reorder ``matrix`` ``(k·size, size)`` and ``cost``; the copy on ``threads``."""
        size = matrix.shape[1]
        counts = np.diff(matrix.indptr).reshape(k, size).T.reshape(-1)
        indptr = np.zeros(k * size + 1, dtype=matrix.indptr.dtype)
        np.cumsum(counts, out=indptr[1:])
        indices = np.empty_like(matrix.indices)
        data = np.empty_like(matrix.data)
        spans = np.linspace(0, size, 4 * threads + 1).astype(np.int64)
        args = (matrix.indptr, matrix.indices, matrix.data, indptr, indices, data, size)
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(lambda s: _copy_rows(*args, s[0], s[1]), itertools.pairwise(spans)))
        major = np.ascontiguousarray(cost.reshape(k, size).T, dtype=matrix.dtype).reshape(-1)
        return cls(indptr, indices, data, major, cls._key(matrix, cost))

    @staticmethod
    def _key(matrix: sp.csr_matrix, cost: np.ndarray) -> tuple:
        return (matrix.indptr, matrix.indices, matrix.data, cost)

    def matches(self, matrix: sp.csr_matrix, cost: np.ndarray) -> bool:
        """Whether this was made from these very arrays (not copies or replacements)."""
        return all(a is b for a, b in zip(self.source, self._key(matrix, cost), strict=True))


KERNELS = (sweep_rows, _copy_rows)
"""The compiled kernels, in the order :func:`warm_up` takes them."""


def warm_up(dtype, dispatchers: tuple | None = None) -> float:
    """Compile (or load from the cache) the kernels for ``dtype`` weights and G; seconds.

    ``dispatchers``: other compilations of :data:`KERNELS` to warm instead (the
    benchmark times an uncached compile with them).
    """
    sweep, copy = dispatchers or KERNELS
    start = time.perf_counter()
    dt = np.dtype(dtype)
    indptr, empty = np.zeros(3, dtype=np.int32), np.zeros(0, dtype=np.int32)
    values = np.zeros(1, dtype=dt)
    sweep(
        indptr, empty, np.zeros(0, dt), np.zeros(2, dt), values, np.empty_like(values),
        np.zeros(0, np.int64), np.zeros(0, dt), 0, 1,
    )  # fmt: skip
    copy(indptr, empty, np.zeros(0, dt), indptr, empty, np.zeros(0, dt), 1, 0, 1)
    return time.perf_counter() - start


class Sweeper:
    """Sweeps of eq. (9) on a model, over blocks of grid points on ``threads`` threads.

    Each block is one call of :func:`sweep_rows` (which releases the GIL) on the
    model's :meth:`~TransitionModel.state_major` rows; worker ``w`` takes blocks
    ``w, w + threads, …``. Use as a context manager (it holds a thread pool).
    """

    def __init__(self, model: TransitionModel, threads: int | None = None, block: int = 0):
        self.model = model
        self.threads = check_threads(threads)
        size = model.grid.size
        # Several blocks per thread keep the threads evenly loaded (the cost of a state
        # varies with how many of its steps are valid); a call costs only ~µs.
        block = block or int(np.clip(size // (4 * self.threads), 2048, 131072))
        self.blocks = [(s, min(size, s + block)) for s in range(0, size, block)]
        dtype = model.dtype
        self._rows = model.state_major()
        self._goal = np.flatnonzero(model.goal).astype(np.int64)
        self._terminal = model.terminal[self._goal].astype(dtype)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._track_max = dtype != np.float64  # the float32 stopping rule needs max G

    def __enter__(self) -> Sweeper:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the thread pool."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def sweep(self, values: np.ndarray, out: np.ndarray) -> tuple[float, int, float]:
        """``out`` ← eq. (9) applied to ``values`` (both ``(size,)``, :attr:`model.dtype`,
        C-contiguous, not overlapping).

        Returns max |out − values| over entries finite in both, how many entries changed
        finiteness, and the largest finite entry of ``out`` (0 if none; reported in
        float32 only, whose stopping rule needs it).
        """
        dtype, size = self.model.dtype, self.model.grid.size
        for name, arr in (("values", values), ("out", out)):
            if arr.dtype != dtype or arr.shape != (size,) or not arr.flags.c_contiguous:
                raise ValueError(f"{name} must be a C-contiguous ({size},) {dtype} array")
        if np.may_share_memory(values, out):
            raise ValueError("out must not overlap values (G' is computed from all of G)")
        if self._pool is None:
            parts = [self._work(0, values, out)]
        else:
            jobs = [self._pool.submit(self._work, w, values, out) for w in range(self.threads)]
            parts = [j.result() for j in jobs]
        g_max = max(p[2] for p in parts) if self._track_max else 0.0
        return max(p[0] for p in parts), sum(p[1] for p in parts), g_max

    def _work(self, worker: int, values: np.ndarray, out: np.ndarray) -> tuple[float, int, float]:
        rows = self._rows
        resid, changed, g_max = 0.0, 0, 0.0
        for s0, s1 in self.blocks[worker :: self.threads]:
            r, c, g = sweep_rows(
                rows.indptr, rows.indices, rows.data, rows.cost, values, out,
                self._goal, self._terminal, s0, s1,
            )  # fmt: skip
            resid, changed, g_max = max(resid, float(r)), changed + int(c), max(g_max, float(g))
        return resid, changed, g_max
