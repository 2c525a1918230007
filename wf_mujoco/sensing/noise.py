"""Process noise Q for the filters: set by hand, or derived from a measured model gap.

:func:`process_noise` turns gap rows of :func:`wf_mujoco.sim.gap.measure_gap` (the
simplified model's one-period prediction error against MuJoCo), a table of σ per state
component, or σ / Q arrays into the Q of one control period.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.special import gammaln

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.sensing.nonlinear import default_process_sigma

__all__ = ["gap_row", "isotropic_sigma", "process_noise"]


def isotropic_sigma(mean_norm: float, k: int) -> float:
    """σ of each of k i.i.d. N(0, σ²) components whose norm has mean ``mean_norm``.

    E|e| = σ √2 Γ((k+1)/2) / Γ(k/2): σ √(2/π) for k = 1, σ √(π/2) for k = 2.
    """
    scale = math.sqrt(2.0) * math.exp(gammaln((k + 1) / 2) - gammaln(k / 2))
    return float(mean_norm) / scale


def gap_row(gap):
    """Of the one-period gap rows, the largest (a filter tuned to the worst setting)."""
    rows = [gap] if hasattr(gap, "horizon") else list(gap)
    if not rows or not all(hasattr(r, "horizon") for r in rows):
        raise ConfigError("gap must be GapRow results of wf_mujoco.sim.gap.measure_gap")
    shortest = min(r.horizon for r in rows)
    # Of the one-period rows (one per setting), the largest gap: a filter tuned to the
    # worst setting it will meet.
    return max((r for r in rows if r.horizon == shortest), key=lambda r: r.position[0])


def process_noise(system, source, *, dt: float | None = None) -> np.ndarray:
    """Process noise Q ``(n, n)`` per control period for ``system``.

    Args:
        system: the simplified model.
        source: one of
            - GapRow results of :func:`wf_mujoco.sim.gap.measure_gap` (one row or a
              list): the one-period prediction errors give σ per axis from their means
              (a 2-D position error of mean m has σ = m / √(π/2) per axis, a heading
              error σ = m √(π/2); velocities likewise); rows of a longer horizon H only
              are divided by √H (a random walk); the largest setting wins;
            - a mapping of σ per state component name (``"x"``, ``"theta"``) or per kind
              (``"position"``, ``"angle"``, ``"velocity"``), others defaulting;
            - σ per component ``(n,)`` or a full Q ``(n, n)``.
        dt: the control period [s], for the defaults of components not given.

    Returns:
        A diagonal Q (or the matrix given), every σ at least 1e-6.
    """
    n = system.state_dim
    base = default_process_sigma(system, dt if dt is not None else 0.05)
    kinds = {
        "position": list(system.config_indices[: min(2, len(system.config_indices))]),
        "angle": list(system.angle_indices),
        "velocity": [i for i in range(n) if i not in system.config_indices],
    }
    if hasattr(source, "horizon") or (
        isinstance(source, Sequence) and source and hasattr(source[0], "horizon")
    ):
        row = gap_row(source)
        shrink = math.sqrt(row.horizon)
        sigma = base.copy()
        for kind, stat, k in (
            ("position", row.position, 2),
            ("angle", row.heading, 1),
            ("velocity", row.velocity, len(kinds["velocity"])),
        ):
            if kinds[kind] and math.isfinite(stat[0]):
                sigma[kinds[kind]] = isotropic_sigma(stat[0], k) / shrink
        return np.diag(np.maximum(sigma, 1e-6) ** 2)
    if isinstance(source, Mapping):
        sigma = base.copy()
        for key, value in source.items():
            if key in kinds:
                sigma[kinds[key]] = float(value)
            elif key in system.state_names:
                sigma[system.state_names.index(key)] = float(value)
            else:
                known = [*kinds, *system.state_names]
                raise UnknownNameError("process-noise component", key, known)
        return np.diag(np.maximum(sigma, 1e-6) ** 2)
    arr = np.asarray(source, dtype=float)
    if arr.shape == (n,):
        return np.diag(np.maximum(arr, 1e-6) ** 2)
    if arr.shape == (n, n):
        return arr
    raise ConfigError(
        f"process noise for {system.name} must be gap rows, a name → σ table, σ of shape "
        f"({n},) or Q of shape ({n}, {n}); got shape {arr.shape}"
    )
