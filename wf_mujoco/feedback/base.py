"""Plans π : I → U (eq. (14)): what to do from every information state.

An information state η is, for the plans here, an estimated state of the simplified
model (certainty equivalence: the filter's mean). Every Plan works on a batch of
information states at once, so the batched executor can call it once per control period
for many worlds.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Plan(ABC):
    """A feedback plan π: information states ``(B, n)`` and time → actions ``(B, m)``.

    Attributes:
        name: registry name of the plan kind.
        reference: the state trajectory ``(T, n)`` the plan tracks, or None; used for
            tracking error and for drawing the planned path.
    """

    name: str = ""
    reference: np.ndarray | None = None

    def reset(self, batch: int = 1) -> None:  # noqa: B027 - stateless plans need nothing
        """Forget any internal state (counters, progress along a path) for ``batch`` worlds."""

    @abstractmethod
    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        """Actions ``(B, m)`` for information states ``eta`` ``(B, n)`` at time ``t`` [s]."""
