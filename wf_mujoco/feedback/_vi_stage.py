"""Ingredients of the stage problem of value iteration: stage costs l(x, u), nature
outcomes θ (eq. (11)) and their successors f(x, u, θ), value precisions, thread counts."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError

StageCost = Callable[[np.ndarray, np.ndarray, float], np.ndarray]
"""l(x, u): states ``(N, n)``, one action ``(m,)``, dt (s) → cost ``(N,)`` ≥ 0."""


def _time_cost(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return np.full(x.shape[0], dt)


def _quadratic_cost(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return dt * (np.sum(x * x, axis=1) + float(np.dot(u, u)))


def _energy_cost(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return np.full(x.shape[0], dt * float(np.dot(u, u)))


STAGE_COSTS: dict[str, StageCost] = {
    "time": _time_cost,
    "quadratic": _quadratic_cost,
    "energy": _energy_cost,
}
"""Named stage costs l(x, u) Δt: ``time`` = Δt (G in s), ``quadratic`` = (|x|² + |u|²) Δt,
``energy`` = |u|² Δt (zero for a zero action, so only with actions that all act)."""

VALUE_DTYPES = ("float64", "float32")
"""Precisions of the sweep: float64 (default) or float32 weights, costs and G."""


def stage_cost_function(stage_cost: str | StageCost) -> StageCost:
    """The callable l(x, u, dt) for a name of :data:`STAGE_COSTS` or a callable."""
    if callable(stage_cost):
        return stage_cost
    try:
        return STAGE_COSTS[stage_cost]
    except (KeyError, TypeError):
        raise ConfigError(
            f"stage_cost={stage_cost!r} is unknown; choose one of {sorted(STAGE_COSTS)} "
            "or pass a callable l(x (N, n), u (m,), dt) -> (N,)"
        ) from None


def value_dtype(dtype: Any) -> np.dtype:
    """``np.dtype`` of a name in :data:`VALUE_DTYPES` (or the dtype itself); ConfigError else."""
    try:
        dt = np.dtype(dtype)
    except TypeError:
        dt = None
    if dt is None or dt.name not in VALUE_DTYPES:
        raise ConfigError(f"dtype={dtype!r} is invalid; choose one of {list(VALUE_DTYPES)}")
    return dt


def default_threads() -> int:
    """The CPUs this process may run on (the default number of sweep threads)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_threads(threads: int | None) -> int:
    """``threads`` as an int ≥ 1 (None: :func:`default_threads`); ConfigError if invalid."""
    if threads is None:
        return default_threads()
    if isinstance(threads, bool) or int(threads) != threads or threads < 1:
        raise ConfigError(f"threads={threads!r} is invalid; choose an integer >= 1 or None")
    return int(threads)


@dataclass(frozen=True)
class Outcome:
    """One nature action θ of eq. (11) with its probability P(θ).

    The perturbed step is ``f_d(x, scale ⊙ u + offset, Δt) + state_offset``: wheel slip
    on the speed of a car is ``Outcome(0.2, action_scale=(0.8, 1.0))``.

    Args:
        probability: P(θ) in [0, 1]; the outcomes of one noise model sum to 1.
        action_scale: scalar or ``(m,)`` factor on the action.
        action_offset: scalar or ``(m,)`` added to the scaled action (action units).
        state_offset: scalar or ``(n,)`` added to the successor state (state units).
    """

    probability: float
    action_scale: Any = 1.0
    action_offset: Any = 0.0
    state_offset: Any = 0.0

    def as_row(self, m: int, n: int) -> np.ndarray:
        """``(1 + 2m + n,)``: probability, scale, offset, state offset (for saving)."""
        return np.concatenate(
            [
                [float(self.probability)],
                np.broadcast_to(np.asarray(self.action_scale, dtype=float), (m,)),
                np.broadcast_to(np.asarray(self.action_offset, dtype=float), (m,)),
                np.broadcast_to(np.asarray(self.state_offset, dtype=float), (n,)),
            ]
        )

    @classmethod
    def from_row(cls, row: np.ndarray, m: int, n: int) -> Outcome:
        """Inverse of :meth:`as_row`."""
        return cls(float(row[0]), row[1 : 1 + m], row[1 + m : 1 + 2 * m], row[1 + 2 * m :])


def check_noise(noise: Sequence[Outcome] | None) -> tuple[Outcome, ...]:
    """The outcomes of a noise model (one certain outcome for None); ConfigError if invalid."""
    if noise is None:
        return (Outcome(1.0),)
    outcomes = tuple(noise)
    if not outcomes or not all(isinstance(o, Outcome) for o in outcomes):
        raise ConfigError("noise must be a non-empty list of Outcome(probability, ...)")
    probs = np.array([o.probability for o in outcomes], dtype=float)
    if np.any(probs < 0) or abs(probs.sum() - 1.0) > 1e-9:
        raise ConfigError(
            f"noise probabilities {probs.tolist()} must be >= 0 and sum to 1; rescale them"
        )
    return outcomes


def successors(
    system, states: np.ndarray, u: np.ndarray, dt: float, outcome: Outcome, fraction: float = 1.0
) -> np.ndarray:
    """``f(x, u, θ)`` ``(N, n)`` for states ``(N, n)`` and one action ``(m,)`` (eq. (11)).

    With ``fraction`` < 1, the state ``fraction · Δt`` into the step (and that fraction of
    the state offset): the sub-samples at which a step is checked for collision.
    """
    m, n = system.action_dim, system.state_dim
    row = outcome.as_row(m, n)
    u_theta = row[1 : 1 + m] * u + row[1 + m : 1 + 2 * m]
    x_next = system.step(states, np.broadcast_to(u_theta, (states.shape[0], m)), dt * fraction)
    return x_next + fraction * row[1 + 2 * m :]
