"""The resampling schemes: exact expected copies, their bounds, and the Kalman posterior.

Each scheme must copy particle i M·w_i times in expectation. Three oracles check it:
the expectation by quadrature over the uniforms (no randomness), the mean of many seeded
draws within binomial standard errors, and a bootstrap particle filter on a
linear-Gaussian model against the closed-form Kalman posterior. filterpy 2.0.0's
``residual_resample`` (remainders w − ⌊N w⌋ instead of N w − ⌊N w⌋) fails all three;
the tests that say so keep the oracles honest.
"""

from __future__ import annotations

import filterpy
import numpy as np
import pytest
from filterpy.monte_carlo import resampling as filterpy_resampling
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.resampling import (
    RESAMPLERS,
    multinomial,
    residual,
    stratified,
    systematic,
)

SCHEMES = sorted(RESAMPLERS)
FILTERPY_2_0_0 = pytest.mark.skipif(
    filterpy.__version__ != "2.0.0", reason="documents filterpy 2.0.0's residual_resample"
)


def uneven_weights(n: int = 50, seed: int = 1) -> np.ndarray:
    """``(n,)`` weights with N w from 0 to ~5, some exact zeros and whole numbers."""
    w = np.random.default_rng(seed).random(n) ** 4
    w[[3, 17, 31]] = 0.0
    w[[5, 6]] = 2.0 / n * w.sum() / (1 - 4.0 / n)  # N w = 2 exactly, before rounding
    return w / w.sum()


class GridUniforms:
    """A Generator stand-in whose uniforms all equal one value u (arrays filled with it).

    Copies are step functions of the uniforms, and E[copies] depends only on each
    uniform's marginal law; averaging over a midpoint grid of u is an exact quadrature
    up to (M + 2) / G per particle, with no randomness at all.
    """

    def __init__(self, u: float):
        self.u = u

    def random(self, size=None):
        return self.u if size is None else np.full(size, self.u)


def quadrature_copies(resample, w: np.ndarray, size: int, grid: int = 4000) -> np.ndarray:
    """``(N,)`` E[copies_i] of ``resample`` by the midpoint rule over ``grid`` uniforms."""
    total = np.zeros(len(w))
    for j in range(grid):
        index = resample(w, GridUniforms((j + 0.5) / grid), size)
        total += np.bincount(index, minlength=len(w))
    return total / grid


def filterpy_residual(w, rng, size=None):
    """filterpy 2.0.0's residual_resample, its global ``random`` bound to ``rng.random``."""
    assert size in (None, len(w))
    saved = filterpy_resampling.random
    filterpy_resampling.random = rng.random
    try:
        return np.asarray(filterpy_resampling.residual_resample(np.array(w)), dtype=np.int64)
    finally:
        filterpy_resampling.random = saved


# ------------------------------------------------------------- expected copies


@pytest.mark.parametrize("size", [50, 20, 130])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_expected_copies_are_M_w_by_quadrature(scheme, size):
    w = uneven_weights()
    grid = 4000
    copies = quadrature_copies(RESAMPLERS[scheme], w, size, grid)
    np.testing.assert_allclose(copies, size * w, rtol=0, atol=(size + 2) / grid)


@FILTERPY_2_0_0
def test_filterpy_residual_copies_are_not_N_w():
    """The quadrature oracle sees filterpy's defect: copies off by particles, not noise."""
    w = uneven_weights()
    copies = quadrature_copies(filterpy_residual, w, len(w))
    ours = quadrature_copies(residual, w, len(w))
    # measured: filterpy up to 1.61 copies off N w, ours 0.003 (the quadrature's error)
    assert np.abs(copies - len(w) * w).max() > 1.0
    assert np.abs(ours - len(w) * w).max() < (len(w) + 2) / 4000


@pytest.mark.parametrize("size", [50, 130])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_mean_copies_over_seeded_draws_are_M_w(scheme, size):
    """Within 5 binomial standard errors (Var copies_i ≤ M w_i (1 − w_i) for every scheme)
    plus 5 copies in all the draws, for the weights too small for a normal tail."""
    w = uneven_weights()
    rng = np.random.default_rng(11)
    draws = 2000
    counts = np.stack(
        [np.bincount(RESAMPLERS[scheme](w, rng, size), minlength=len(w)) for _ in range(draws)]
    )
    stderr = np.sqrt(size * w * (1 - w) / draws)
    assert (np.abs(counts.mean(axis=0) - size * w) <= 5 * stderr + 5 / draws).all()
    assert (counts[:, w == 0] == 0).all()


@FILTERPY_2_0_0
def test_filterpy_residual_fails_the_seeded_draws_oracle():
    w = uneven_weights()
    rng = np.random.default_rng(11)
    draws = 2000
    counts = np.stack(
        [np.bincount(filterpy_residual(w, rng), minlength=len(w)) for _ in range(draws)]
    )
    stderr = np.sqrt(len(w) * w * (1 - w) / draws)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.abs(counts.mean(axis=0) - len(w) * w) / stderr
    assert np.nanmax(z) > 20


# ------------------------------------------------------------- exact properties

weights_strategy = hnp.arrays(
    np.float64,
    st.integers(1, 40),
    elements=st.one_of(st.just(0.0), st.floats(1e-12, 1e3), st.floats(0.0, 1.0)),
).filter(lambda w: w.max() > 0)


@settings(max_examples=150, deadline=None)
@given(
    w=weights_strategy,
    size=st.one_of(st.none(), st.integers(0, 120)),
    seed=st.integers(0, 2**32 - 1),
    scheme=st.sampled_from(SCHEMES),
)
def test_indexes_in_range_of_length_size_and_repeatable(w, size, seed, scheme):
    resample = RESAMPLERS[scheme]
    index = resample(w, np.random.default_rng(seed), size)
    M = len(w) if size is None else size
    assert index.shape == (M,) and index.dtype == np.int64
    if M:
        assert index.min() >= 0 and index.max() < len(w)
    assert not np.isin(index, np.flatnonzero(w == 0)).any(), "a zero weight was copied"
    np.testing.assert_array_equal(index, resample(w, np.random.default_rng(seed), size))


@settings(max_examples=150, deadline=None)
@given(w=weights_strategy, size=st.integers(1, 120), seed=st.integers(0, 2**32 - 1))
def test_copies_within_each_schemes_bounds(w, size, seed):
    """systematic: ⌊M w⌋ or ⌈M w⌉; stratified: within 2 of M w; residual: ≥ ⌊M w⌋."""
    expected = size * w / w.sum()
    low, high = np.floor(expected - 1e-9), np.ceil(expected + 1e-9)

    def copies(resample):
        index = resample(w, np.random.default_rng(seed), size)
        return np.bincount(index, minlength=len(w))

    c = copies(systematic)
    assert ((c >= low) & (c <= high)).all()
    c = copies(stratified)
    assert (np.abs(c - expected) < 2 + 1e-9).all()
    c = copies(residual)
    assert (c >= low).all()
    assert copies(multinomial).sum() == size


def test_unnormalised_weights_give_the_same_draws():
    w = uneven_weights()
    for scheme in SCHEMES:
        a = RESAMPLERS[scheme](w, np.random.default_rng(4), 77)
        b = RESAMPLERS[scheme](w * 3e5, np.random.default_rng(4), 77)
        np.testing.assert_array_equal(a, b)


def test_global_random_state_is_left_alone():
    state = np.random.get_state()  # noqa: NPY002 (checking that it is left alone)
    for scheme in SCHEMES:
        RESAMPLERS[scheme](uneven_weights(), np.random.default_rng(0), 64)
    after = np.random.get_state()  # noqa: NPY002
    assert all(
        (a == b).all() if isinstance(a, np.ndarray) else a == b
        for a, b in zip(state, after, strict=True)
    )


@pytest.mark.parametrize(
    ("weights", "size", "match"),
    [
        ([0.5, np.nan], None, "finite"),
        ([0.5, np.inf], None, "finite"),
        ([0.5, -0.1], None, "non-negative"),
        ([0.0, 0.0], None, "positive"),
        ([], None, "non-empty"),
        ([[0.5, 0.5]], None, "non-empty"),
        ([0.5, 0.5], -1, "size"),
        ([0.5, 0.5], 2.0, "size"),
    ],
)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_bad_weights_or_size_are_one_line_config_errors(scheme, weights, size, match):
    with pytest.raises(ConfigError, match=match) as err:
        RESAMPLERS[scheme](weights, np.random.default_rng(0), size)
    assert isinstance(err.value, ValueError) and "\n" not in str(err.value)


def test_huge_weights_do_not_overflow():
    w = np.array([1e308, 1e308, 0.0])
    for scheme in SCHEMES:
        counts = np.bincount(RESAMPLERS[scheme](w, np.random.default_rng(0), 1000), minlength=3)
        assert counts[2] == 0 and abs(counts[0] - 500) < 100


# ------------------------------------------------------------- the Kalman posterior

Q, R = 1.0, 1.0  # random walk x' = x + w, w ~ N(0, Q); reading y = x + v, v ~ N(0, R)
STEPS, PARTICLES = 50, 4000


def kalman(ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior means and variances ``(steps,)`` of x_k given y_1..y_k, x_0 ~ N(0, 1)."""
    m, p, out = 0.0, 1.0, []
    for y in ys:
        p += Q
        k = p / (p + R)
        m, p = m + k * (y - m), (1 - k) * p
        out.append((m, p))
    return tuple(np.array(a) for a in zip(*out, strict=True))


def bootstrap(ys: np.ndarray, resample, rng: np.random.Generator):
    """Weighted means and variances ``(steps,)`` of a bootstrap filter resampling each step."""
    x = rng.normal(0.0, 1.0, PARTICLES)
    means, variances = [], []
    for y in ys:
        x = x + rng.normal(0.0, np.sqrt(Q), PARTICLES)
        logw = -0.5 * (y - x) ** 2 / R
        w = np.exp(logw - logw.max())
        w /= w.sum()
        means.append(w @ x)
        variances.append(w @ (x - means[-1]) ** 2)
        x = x[resample(w, rng)]
    return np.array(means), np.array(variances)


def posterior_errors(resample, seed: int = 0) -> tuple[float, float]:
    """The particle mean's error in Kalman posterior σ averaged over the steps, and the
    particle variance over the Kalman variance averaged over the steps."""
    rng = np.random.default_rng(seed)
    x = rng.normal() + np.cumsum(rng.normal(0.0, np.sqrt(Q), STEPS))
    ys = x + rng.normal(0.0, np.sqrt(R), STEPS)
    mean, var = kalman(ys)
    pf_mean, pf_var = bootstrap(ys, resample, np.random.default_rng(seed + 1))
    return float(np.mean(np.abs(pf_mean - mean) / np.sqrt(var))), float(np.mean(pf_var / var))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_particle_filter_matches_the_kalman_posterior(scheme):
    """N = 4000: Monte Carlo error ≈ 1/√N σ; a biased scheme sits several times further."""
    error, ratio = posterior_errors(RESAMPLERS[scheme])
    print(f"{scheme}: mean |error| {error:.3f} σ, variance ratio {ratio:.3f}")
    # measured: 0.014–0.015 σ and 0.991–1.001 at seed 0; at most 0.031 σ and within
    # 0.988–1.012 over seeds 0–19; filterpy's residual: 0.075–0.12 σ and 0.91–0.93
    assert error < 0.05
    assert abs(ratio - 1.0) < 0.03


@FILTERPY_2_0_0
def test_filterpy_residual_misses_the_kalman_posterior():
    """The same oracle rejects filterpy 2.0.0's residual_resample."""
    error, ratio = posterior_errors(filterpy_residual)
    print(f"filterpy residual: mean |error| {error:.3f} σ, variance ratio {ratio:.3f}")
    assert error > 0.05 or abs(ratio - 1.0) > 0.03
    assert ratio < 0.95  # it over-copies the heavy particles: the cloud is too narrow
