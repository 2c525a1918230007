"""Resampling schemes of particle filters, on an explicit ``numpy.random.Generator``.

Each scheme draws ``size`` (M) indexes into N weights such that particle i is copied
c_i times with E[c_i] = M w_i (w normalised to sum 1): the weights stay exact in
expectation, the schemes differ only in the variance of c_i (Douc, Cappé & Moulines
2005; Hol, Schön & Gustafsson 2006).

- ``multinomial``: M independent draws; Var c_i = M w_i (1 − w_i).
- ``stratified``: one uniform in each of the M strata [k/M, (k+1)/M); |c_i − M w_i| < 2.
- ``systematic``: one uniform shared by the strata; c_i ∈ {⌊M w_i⌋, ⌈M w_i⌉}.
- ``residual``: ⌊M w_i⌋ copies without randomness, the other R = M − Σ⌊M w_i⌋ drawn
  multinomially from the remainders M w_i − ⌊M w_i⌋ normalised (Liu & Chen 1998);
  c_i ≥ ⌊M w_i⌋.

filterpy 2.0.0's ``residual_resample`` takes the remainders as w_i − ⌊N w_i⌋ (without
the factor N) and so draws the wrong copies, by up to a few particles each; these
functions replace filterpy's four and read no global random state.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError

__all__ = ["RESAMPLERS", "multinomial", "residual", "stratified", "systematic"]

Resampler = Callable[..., np.ndarray]


def _checked(weights: ArrayLike, size: int | None) -> tuple[np.ndarray, int]:
    """Weights ``(N,)`` as floats summing to 1 and the output size M, or a ConfigError."""
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or len(w) == 0:
        raise ConfigError(f"weights of shape {w.shape} are invalid; pass a non-empty (N,) array")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ConfigError("weights must be finite and non-negative; got NaN, inf or < 0")
    top = w.max()
    if not top > 0:
        raise ConfigError("weights are all zero; at least one must be positive")
    w = w / top  # the sum of weights near the largest float would overflow
    total = w.sum()
    if size is None:
        size = len(w)
    if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 0:
        raise ConfigError(f"size={size!r} is invalid; choose an integer ≥ 0 or None (N)")
    return w / total, int(size)


def _search(w: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``(M,)`` int64 indexes i with C_{i−1} ≤ position < C_i, C the cumulative weights.

    A zero weight spans an empty interval and is never chosen; a position rounded up to
    1 falls on the last positive weight.
    """
    cdf = np.cumsum(w)
    cdf /= cdf[-1]
    index = np.searchsorted(cdf, positions, side="right")
    return np.minimum(index, np.flatnonzero(w)[-1]).astype(np.int64)


def multinomial(
    weights: ArrayLike, rng: np.random.Generator, size: int | None = None
) -> np.ndarray:
    """``(size,)`` int64 indexes drawn independently with probabilities ``weights`` ``(N,)``.

    ``weights`` need not be normalised; ``size`` defaults to N.
    """
    w, M = _checked(weights, size)
    return _search(w, rng.random(M))


def stratified(weights: ArrayLike, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """``(size,)`` int64 indexes, ascending, one uniform draw in each stratum [k/M, (k+1)/M).

    ``weights`` ``(N,)`` need not be normalised; ``size`` (M) defaults to N.
    """
    w, M = _checked(weights, size)
    return _search(w, (np.arange(M) + rng.random(M)) / M)


def systematic(weights: ArrayLike, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """``(size,)`` int64 indexes, ascending, at positions (k + u) / M for one uniform u.

    Particle i gets ⌊M w_i⌋ or ⌈M w_i⌉ copies. ``weights`` ``(N,)`` need not be
    normalised; ``size`` (M) defaults to N.
    """
    w, M = _checked(weights, size)
    return _search(w, (np.arange(M) + rng.random()) / M)


def residual(weights: ArrayLike, rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """``(size,)`` int64 indexes: ⌊M w_i⌋ copies of each particle i, ascending, then the
    R = M − Σ⌊M w_i⌋ others drawn multinomially from the remainders M w_i − ⌊M w_i⌋.

    ``weights`` ``(N,)`` need not be normalised; ``size`` (M) defaults to N.
    """
    w, M = _checked(weights, size)
    expected = M * w
    copies = np.floor(expected)
    index = np.repeat(np.arange(len(w), dtype=np.int64), copies.astype(np.int64))
    rest = M - len(index)
    if rest <= 0:
        return index[:M]
    return np.concatenate([index, multinomial(expected - copies, rng, rest)])


RESAMPLERS: dict[str, Resampler] = {
    "systematic": systematic,
    "stratified": stratified,
    "residual": residual,
    "multinomial": multinomial,
}
"""The schemes by the names ``ParticleFilter(resample=...)`` accepts."""
