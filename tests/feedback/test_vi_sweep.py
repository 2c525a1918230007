"""The compiled sweep of eq. (9) against the plain scipy formula, on random small models."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from wf_mujoco.feedback._vi_grid import Grid
from wf_mujoco.feedback._vi_model import TransitionModel
from wf_mujoco.feedback._vi_stage import VALUE_DTYPES
from wf_mujoco.feedback._vi_sweep import StateMajor, Sweeper, warm_up


def random_model(rng, size: int, k: int, dtype, empty: float = 0.2) -> TransitionModel:
    """A model with random rows: 1–6 distinct corners of weight > 0 (so never 0 · ∞) and
    cost ≥ 0, or (a fraction ``empty``) an empty row of cost ∞; random goal states."""
    counts = np.where(rng.random(k * size) < empty, 0, rng.integers(1, 7, k * size))
    counts = np.minimum(counts, size)
    indptr = np.zeros(k * size + 1, dtype=np.int32)
    np.cumsum(counts, out=indptr[1:])
    # Distinct corners per row, in a random (not sorted) order, as a build may store them.
    indices = np.concatenate([rng.permutation(size)[:c] for c in counts] + [np.zeros(0, int)])
    data = rng.uniform(0.05, 1.0, int(indptr[-1]))
    matrix = sp.csr_matrix(
        (data.astype(dtype), indices.astype(np.int32), indptr), shape=(k * size, size)
    )
    cost = np.where(counts > 0, rng.uniform(0.0, 2.0, k * size), np.inf).astype(dtype)
    cost[rng.random(k * size) < 0.1] = 0.0  # zero costs occur (energy cost, zero action)
    goal = rng.random(size) < 0.15
    terminal = np.where(goal, rng.uniform(0.0, 3.0, size), 0.0)
    return TransitionModel(
        grid=Grid([0.0], [1.0], (size,)),
        actions=np.arange(k, dtype=float).reshape(k, 1),
        dt=1.0,
        matrix=matrix,
        cost=cost,
        goal=goal,
        terminal=terminal,
        free=np.ones(size, dtype=bool),
        build_time=0.0,
        threads=1,
    )


def random_values(rng, model: TransitionModel, inf: float = 0.2) -> np.ndarray:
    """G ≥ 0 with ∞ entries, goal states included (a goal state's G may be ∞)."""
    size = model.grid.size
    values = rng.uniform(0.0, 10.0, size)
    values[rng.random(size) < inf] = np.inf
    return values.astype(model.dtype)


def plain_sweep(model: TransitionModel, values: np.ndarray) -> np.ndarray:
    """``(cost + matrix @ G).reshape(k, size).min(0)``, ∞ kept where G is ∞, l_F on X_G."""
    k, size = model.n_actions, model.grid.size
    out = (model.cost + model.matrix @ values).reshape(k, size).min(axis=0)
    out[~np.isfinite(values)] = np.inf
    out[model.goal] = model.terminal[model.goal]
    return out


def check_sweep(model: TransitionModel, values: np.ndarray, threads: int, block: int) -> None:
    dtype = model.dtype
    expected = plain_sweep(model, values)
    out = np.full_like(values, np.nan)  # every entry must be written
    with Sweeper(model, threads, block=block) as sweeper:
        resid, changed, g_max = sweeper.sweep(values, out)
    assert out.dtype == dtype
    np.testing.assert_array_equal(np.isfinite(out), np.isfinite(expected))
    # All terms are ≥ 0, so each sum is within (entries + 1) roundings of the other's.
    rtol = 1e-12 if dtype == np.float64 else 8 * float(np.finfo(np.float32).eps)
    np.testing.assert_allclose(out, expected, rtol=rtol, atol=0)
    fin_old, fin_new = np.isfinite(values), np.isfinite(out)
    both = fin_old & fin_new
    assert resid == np.max(np.abs(out[both] - values[both]), initial=0.0)
    assert changed == int(np.count_nonzero(fin_old != fin_new))
    if dtype == np.float64:
        assert g_max == 0.0  # float64's stopping rule does not need it
    else:
        assert g_max == np.max(out[fin_new], initial=0.0)
    np.testing.assert_array_equal(model.backup(values, threads=threads), out)


@pytest.mark.parametrize("dtype", VALUE_DTYPES)
@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("seed", range(4))
def test_sweep_equals_the_plain_scipy_formula(dtype, threads, seed):
    rng = np.random.default_rng(seed)
    model = random_model(
        rng, size=int(rng.integers(20, 400)), k=int(rng.integers(1, 7)), dtype=dtype
    )
    values = random_values(rng, model)
    for block in (0, 1, 7, 64):  # the default, one state per block, ragged blocks
        check_sweep(model, values, threads, block)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    size=st.integers(2, 60),
    k=st.integers(1, 5),
    empty=st.sampled_from([0.0, 0.3, 1.0]),
    inf=st.sampled_from([0.0, 0.3, 1.0]),
    dtype=st.sampled_from(VALUE_DTYPES),
    threads=st.integers(1, 3),
    block=st.integers(0, 9),
)
def test_sweep_property(seed, size, k, empty, inf, dtype, threads, block):
    rng = np.random.default_rng(seed)
    model = random_model(rng, size, k, dtype, empty=empty)
    check_sweep(model, random_values(rng, model, inf=inf), threads, block)


def test_a_sweep_sums_each_row_from_its_cost_in_stored_order():
    """Bit for bit: acc = l(x, u), then acc += w_j G(c_j) for the row's entries in order."""
    for dtype in VALUE_DTYPES:
        rng = np.random.default_rng(11)
        model = random_model(rng, 50, 3, dtype)
        values = random_values(rng, model)
        mat, size, t = model.matrix, model.grid.size, np.dtype(dtype).type
        q = np.empty(mat.shape[0], dtype=dtype)
        for r in range(mat.shape[0]):
            acc = model.cost[r]
            for j in range(mat.indptr[r], mat.indptr[r + 1]):
                acc = t(acc + mat.data[j] * values[mat.indices[j]])
            q[r] = acc
        expected = q.reshape(3, size).min(axis=0)
        expected[~np.isfinite(values)] = np.inf
        expected[model.goal] = model.terminal[model.goal]
        np.testing.assert_array_equal(model.backup(values), expected)


def test_state_major_rows_are_the_matrix_rows_reordered_and_kept():
    rng = np.random.default_rng(2)
    model = random_model(rng, 30, 4, "float32")
    rows = model.state_major()
    size, k = 30, 4
    order = (np.arange(size)[:, None] + size * np.arange(k)[None, :]).reshape(-1)
    ref = model.matrix[order]
    np.testing.assert_array_equal(rows.indptr, ref.indptr)
    np.testing.assert_array_equal(rows.indices, ref.indices)
    np.testing.assert_array_equal(rows.data, ref.data)
    np.testing.assert_array_equal(rows.cost, model.cost[order])
    assert rows.indices.dtype == np.int32 and rows.data.dtype == rows.cost.dtype == np.float32
    assert model.state_major() is rows  # made once
    model.cost = model.cost.copy()
    assert model.state_major() is not rows  # remade when an array is replaced
    assert isinstance(model.state_major(), StateMajor)


def test_sweep_rejects_arrays_it_cannot_write_in_place():
    model = random_model(np.random.default_rng(0), 20, 2, "float64")
    values = np.zeros(20)
    with Sweeper(model, 1) as sweeper:
        with pytest.raises(ValueError, match="overlap"):
            sweeper.sweep(values, values)
        with pytest.raises(ValueError, match="float64"):
            sweeper.sweep(values.astype(np.float32), np.empty(20))
        with pytest.raises(ValueError, match="C-contiguous"):
            sweeper.sweep(np.zeros(40)[::2], np.empty(20))


@pytest.mark.parametrize("dtype", VALUE_DTYPES)
def test_warm_up_compiles_the_kernels(dtype):
    assert warm_up(dtype) >= 0.0
