"""Open-loop plans: an action sequence indexed by time (the counter I-space of IV.A)."""

from __future__ import annotations

import math

import numpy as np

from wf_mujoco.feedback.base import Plan


class OpenLoop(Plan):
    """Apply ``actions[k]`` during [k Δt, (k + 1) Δt), whatever is observed.

    After the sequence ends, ``final_action`` is held (by default the action closest to
    zero within the bounds: stop, or thrusters off).

    Args:
        actions: ``(K, m)`` actions.
        dt: Δt [s] each action is held.
        final_action: ``(m,)`` held after the sequence.
        reference: ``(K + 1, n)`` states the sequence is expected to produce, if known.
    """

    name = "open-loop"

    def __init__(
        self,
        actions: np.ndarray,
        dt: float,
        *,
        final_action: np.ndarray,
        reference: np.ndarray | None = None,
    ):
        self.actions = np.atleast_2d(np.asarray(actions, dtype=float))
        self.dt = float(dt)
        self.final_action = np.asarray(final_action, dtype=float)
        self.reference = reference

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        k = math.floor(t / self.dt + 1e-9)
        u = self.actions[k] if k < len(self.actions) else self.final_action
        return np.tile(u, (np.atleast_2d(eta).shape[0], 1))


def rest_action(system) -> np.ndarray:
    """The action closest to zero within the system's bounds ``(m,)``."""
    return np.clip(np.zeros(system.action_dim), system.action_lower, system.action_upper)
