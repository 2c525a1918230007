"""Plans π : I → U (eq. (14)): what to do from every information state.

An information state η is, for the plans here, an estimated state of the simplified
model (certainty equivalence: the filter's mean). Every Plan works on a batch of
information states at once, so the batched executor can call it once per control period
for many worlds.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError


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

    def attach(self, filt) -> None:  # noqa: B027 - plans on the estimate need nothing
        """Called by the executors after the filter's reset: a plan over the whole I-state
        (eq. (14)), not only the estimate ``eta``, keeps ``filt`` to read it."""

    def set_active(self, active: np.ndarray) -> None:  # noqa: B027 - most plans need nothing
        """Called by the executors before each period's :meth:`action`: ``active`` ``(B,)``
        says which worlds are still running (a plan that optimises per world may skip
        the others; their actions are not applied)."""

    def rollout_info(self, i: int) -> dict[str, Any]:
        """What the plan records with world ``i``'s rollout (JSON-able; solver statuses,
        counts), kept in ``Rollout.info["plan_info"]``; empty by default."""
        return {}

    @abstractmethod
    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        """Actions ``(B, m)`` for information states ``eta`` ``(B, n)`` at time ``t`` [s]."""

    def progress_actions(self, eta: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The actions that make progress (Section III-C), if the plan knows them.

        Returns ``(candidates (k, m), mask (B, k))``: ``mask[b, j]`` says candidate j
        makes progress toward the goal from ``eta[b]`` (for a cost-to-go G, it lowers
        l(x, u) + G(f(x, u)) below G(x)). The executor may pick any of them
        (:class:`ProgressChoice`); None (the default) means the plan gives one action.
        """
        return None


class ProgressChoice:
    """How an executor picks one of a plan's progress actions (Section III-C).

    Any action that makes progress keeps the plan a feedback plan to the goal; the rule
    picks among them: ``"first"`` (the plan's order), ``"smooth"`` (the one closest to the
    previous action: fewer switches, gentler on actuators) or ``"random"`` (uniform, from
    ``rng``). Where no candidate makes progress the plan's own action is used.

    Args:
        rule: "first", "smooth" or "random".
        rng: the Generator of the "random" rule.
    """

    RULES = ("first", "smooth", "random")

    def __init__(self, rule: str = "smooth", rng: np.random.Generator | None = None):
        if rule not in self.RULES:
            raise ConfigError(f"unknown progress rule {rule!r}; use one of {', '.join(self.RULES)}")
        if rule == "random" and rng is None:
            raise ConfigError("the 'random' progress rule needs rng=np.random.default_rng(seed)")
        self.rule, self.rng = rule, rng

    def pick(
        self, plan: Plan, eta: np.ndarray, t: float, previous: np.ndarray | None
    ) -> np.ndarray:
        """Actions ``(B, m)`` for ``eta`` ``(B, n)``; ``previous`` ``(B, m)`` or None."""
        own = np.asarray(plan.action(eta, t), dtype=float)
        got = plan.progress_actions(eta, t)
        if got is None:
            return own
        cand, mask = np.asarray(got[0], dtype=float), np.asarray(got[1], dtype=bool)
        if self.rule == "first":
            score = np.broadcast_to(np.arange(len(cand), dtype=float), mask.shape).copy()
        elif self.rule == "smooth":
            ref = own if previous is None else np.where(np.isfinite(previous), previous, own)
            score = np.linalg.norm(cand[None] - ref[:, None], axis=-1)
        else:
            score = self.rng.random(mask.shape)
        score[~mask] = np.inf
        j = np.argmin(score, axis=1)
        return np.where(mask.any(axis=1)[:, None], cand[j], own)
