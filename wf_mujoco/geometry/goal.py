"""Goal regions: boxes around a goal state, with angle components compared on the circle."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry.base import as_states

__all__ = ["GoalRegion"]


@dataclass(frozen=True, eq=False)
class GoalRegion:
    """The states within ``tolerance`` of ``center``, component by component.

    ``x`` is in the region iff ``|x_i − c_i| ≤ tol_i`` for every component ``i``; for
    ``i`` in ``angle_indices`` the difference is first wrapped to (−π, π]. A tolerance
    of ``inf`` means "don't care" about that component (e.g. a velocity).

    Args:
        center: goal state ``(n,)``, SI units (stored as a read-only array).
        tolerance: ``(n,)`` tolerances > 0 (``inf`` allowed), or one number for all
            (stored as a read-only ``(n,)`` array).
        angle_indices: components that are angles (rad).
    """

    center: np.ndarray
    tolerance: np.ndarray
    angle_indices: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        try:
            c = np.asarray(self.center, dtype=float)
            tol = np.asarray(self.tolerance, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(
                f"GoalRegion.center and .tolerance must be numbers; got {self.center!r}, "
                f"{self.tolerance!r}"
            ) from None
        if c.ndim != 1 or len(c) == 0 or not np.isfinite(c).all():
            raise ConfigError(f"GoalRegion.center must be a finite state (n,); got {self.center!r}")
        if tol.ndim == 0:
            tol = np.full(c.shape, float(tol))
        if tol.shape != c.shape:
            raise ConfigError(
                f"GoalRegion.tolerance must be one number or {len(c)} (one per component); "
                f"got {self.tolerance!r}"
            )
        if np.isnan(tol).any() or (tol <= 0.0).any():
            raise ConfigError(
                f"GoalRegion.tolerance must be > 0 (inf for don't care); got {tuple(tol)}"
            )
        try:
            ang = tuple(int(i) for i in self.angle_indices)
        except (TypeError, ValueError):
            ang = (-1,)
        if any(not 0 <= i < len(c) for i in ang) or len(set(ang)) != len(ang):
            raise ConfigError(
                f"GoalRegion.angle_indices must be distinct indices in [0, {len(c)}); got "
                f"{self.angle_indices!r}"
            )
        # Read-only copies: the region cannot be changed behind a planner's back.
        c, tol = c.copy(), tol.copy()
        c.setflags(write=False)
        tol.setflags(write=False)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "tolerance", tol)
        object.__setattr__(self, "angle_indices", ang)

    @property
    def dim(self) -> int:
        """State dimension ``n``."""
        return len(self.center)

    def errors(self, states: np.ndarray | Sequence[float]) -> np.ndarray:
        """Component errors ``x − c`` ``(..., n)``, angles wrapped to (−π, π]."""
        x = as_states(states, self.dim)
        if x.shape[-1] != self.dim:
            raise InvalidStateError(
                f"states must have shape (..., {self.dim}) for this GoalRegion; got {x.shape}"
            )
        err = x - self.center
        if self.angle_indices:
            ang = list(self.angle_indices)
            err[..., ang] = wrap_angle(err[..., ang])
        return err

    def contains(self, states: np.ndarray | Sequence[float]) -> np.ndarray | bool:
        """Whether states ``(..., n)`` lie in the region → bool ``(...)`` (bool for ``(n,)``)."""
        err = self.errors(states)
        inside = (np.abs(err) <= self.tolerance).all(axis=-1)
        return bool(inside) if err.ndim == 1 else inside

    def distance(self, states: np.ndarray | Sequence[float]) -> np.ndarray | float:
        """``max_i |x_i − c_i| / tol_i`` over finite tolerances ``(...)``; ≤ 1 inside.

        0 when every tolerance is infinite.
        """
        err = self.errors(states)
        tol = self.tolerance
        finite = np.isfinite(tol)
        if not finite.any():
            d = np.zeros(err.shape[:-1])
        else:
            d = (np.abs(err[..., finite]) / tol[finite]).max(axis=-1)
        return float(d) if err.ndim == 1 else d
