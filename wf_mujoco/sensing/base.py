"""Filters κ (eq. (13)): η_k = κ(η_{k−1}, u_{k−1}, y_k), turning observations into I-states.

Every filter works on a batch of worlds: ``reset`` takes ``(B, n)`` prior means and
``update`` returns ``(B, n)`` information states (the estimated states of the simplified
model, for certainty-equivalent plans).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Filter(ABC):
    """The filter transition κ of eq. (13), batched over worlds.

    Attributes:
        name: registry name.
        covariance: ``(B, n, n)`` estimate covariances after the last update, or None for
            filters that keep none.
    """

    name: str = ""
    covariance: np.ndarray | None = None

    @abstractmethod
    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        """Start from the prior ``(B, n)`` (and ``(B, n, n)`` or ``(n, n)`` covariance).

        Returns the initial information states ``(B, n)``.
        """

    @abstractmethod
    def update(
        self, u_prev: np.ndarray | None, y: np.ndarray, x_true: np.ndarray | None = None
    ) -> np.ndarray:
        """One step of κ: the previous actions ``(B, m)`` (None at the first step), the new
        observations ``(B, p)`` (NaN marks a dropped reading) → I-states ``(B, n)``.

        ``x_true`` ``(B, n)`` is the true state; only the perfect-state filter (an
        oracle sensor) reads it.
        """


class PerfectState(Filter):
    """The identity filter of perfect state feedback: η = x, the true state."""

    name = "perfect"

    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        return np.array(prior_mean, dtype=float, ndmin=2)

    def update(
        self, u_prev: np.ndarray | None, y: np.ndarray, x_true: np.ndarray | None = None
    ) -> np.ndarray:
        if x_true is None:
            raise ValueError("the perfect-state filter needs the true state x_true")
        return np.array(x_true, dtype=float, ndmin=2)
