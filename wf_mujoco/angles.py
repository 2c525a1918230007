"""Angles: wrapping to (−π, π], shared by the models and the geometry."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def wrap_angle(a: ArrayLike) -> np.ndarray | float:
    """Wrap angles (rad) to (−π, π]; π and −π both map to π. Shape is kept."""
    a = np.asarray(a, dtype=float)
    with np.errstate(invalid="ignore"):
        wrapped = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    # np.mod may round a tiny negative argument up to exactly 2π, which would give −π.
    wrapped = np.where(wrapped <= -np.pi, np.pi, wrapped)
    # Angles already in range are returned untouched, which makes the wrap idempotent.
    out = np.where((a > -np.pi) & (a <= np.pi), a, wrapped)
    return float(out) if out.ndim == 0 else out
