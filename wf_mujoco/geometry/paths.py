"""Distances to paths in the plane."""

from __future__ import annotations

import numpy as np


def distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Euclidean distance ``(T,)`` of points ``(T, 2)`` to the polyline ``path`` ``(K, 2)``."""
    path = np.asarray(path, dtype=float)
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    a, d = path[:-1], np.diff(path, axis=0)
    L2 = (d * d).sum(axis=1)
    safe = np.where(L2 > 0, L2, 1.0)
    t = np.clip(((points[:, None] - a[None]) * d[None]).sum(-1) / safe, 0.0, 1.0)
    t = np.where(L2[None] > 0, t, 0.0)
    closest = a[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None] - closest, axis=-1).min(axis=1)
