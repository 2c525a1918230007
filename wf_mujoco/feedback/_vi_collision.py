"""Collision checks of whole steps of value iteration's grid: sub-samples along a step,
skipped where the clearance of the step's start proves them free."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback._vi_grid import Grid
from wf_mujoco.feedback._vi_stage import Outcome, successors

CLEARANCE_SLACK = 1e-9
"""Metres by which a sub-sample may seem nearer than the clearance and still be checked:
touching is collision, and a move equal to the clearance may round either way."""


class StepChecker:
    """Collision checks of whole steps: ``samples`` states evenly spaced in time per step.

    ``is_free`` is a callable ``(N, n) → bool (N,)`` or a CollisionChecker. With a
    CollisionChecker, free grid points are found on the grid of its configuration axes
    alone when the other axes (velocities) do not matter, and a sub-sample is checked
    only if it moved at least the clearance of the step's start away from it (the
    checker's ``displacement`` bounds how far any footprint point moved, so a closer
    sub-sample is free for certain): the outcome equals checking every sub-sample.
    """

    def __init__(self, is_free: Any):
        self.checker = is_free if hasattr(is_free, "clearance") else None
        self.is_free = is_free.is_free if self.checker is not None else is_free
        if not callable(self.is_free):
            raise ConfigError(
                "is_free must be a callable (N, n) -> bool (N,) or a CollisionChecker"
            )

    def free_points(self, grid: Grid, points: np.ndarray) -> np.ndarray:
        """``(size,)`` bool: collision-free grid points."""
        axes = self._config_axes(grid)
        if axes is None:
            return np.asarray(self.is_free(points), bool).reshape(grid.size)
        table = np.asarray(self.is_free(self._config_points(grid, axes)), bool)
        return self._broadcast(grid, axes, table)

    def clearance(self, grid: Grid, points: np.ndarray, free: np.ndarray) -> np.ndarray:
        """``(size,)`` clearance (m) of the free grid points, −∞ elsewhere."""
        out = np.full(grid.size, -np.inf)
        axes = self._config_axes(grid)
        if axes is None:
            out[free] = self.checker.clearance(points[free])
            return out
        table = np.asarray(self.checker.clearance(self._config_points(grid, axes)), float)
        out[free] = self._broadcast(grid, axes, table)[free]
        return out

    def _config_axes(self, grid: Grid) -> np.ndarray | None:
        if self.checker is None:
            return None
        axes = np.array(sorted(set(self.checker.config_indices)))
        return axes if axes.size < grid.ndim else None

    @staticmethod
    def _config_points(grid: Grid, axes: np.ndarray) -> np.ndarray:
        """The grid's points over ``axes`` alone, the other components at their lower bound."""
        sub = _subgrid(grid, axes)
        full = np.tile(grid.lower, (sub.size, 1))
        full[:, axes] = sub.points()
        return full

    @staticmethod
    def _broadcast(grid: Grid, axes: np.ndarray, table: np.ndarray) -> np.ndarray:
        shape = [grid.shape[d] if d in axes else 1 for d in range(grid.ndim)]
        return np.broadcast_to(table.reshape(shape), grid.shape).reshape(-1).copy()

    def step_is_free(
        self,
        system,
        points: np.ndarray,
        rows: np.ndarray,
        u: np.ndarray,
        dt: float,
        outcome: Outcome,
        x_next: np.ndarray,
        samples: int,
        clearance: np.ndarray | None,
        reach: float | None = None,
    ) -> np.ndarray:
        """Which of the steps from ``points[rows]`` are free at all ``samples`` sub-samples.

        ``x_next`` ``(len(rows), n)`` is the end of each step (the last sub-sample).
        With ``clearance`` (of ``points``), a sub-sample nearer its start than the
        start's clearance is free; with ``reach`` (m, a bound on every footprint point's
        path in the step) too, steps starting farther than it from obstacles are free.
        Returns bool ``(len(rows),)``.
        """
        ok = np.ones(rows.size, dtype=bool)
        live = np.arange(rows.size)
        if clearance is not None and reach is not None:
            live = live[clearance[rows] <= reach + CLEARANCE_SLACK]
        for j in range(samples, 0, -1):  # the endpoint first: most failures show there
            if live.size == 0:
                break
            start = points[rows[live]]
            if j == samples:
                x_j = x_next[live]
            else:
                x_j = successors(system, start, u, dt, outcome, j / samples)
            check = np.arange(live.size)
            if clearance is not None:
                moved = self.checker.displacement(start, x_j)
                check = check[clearance[rows[live]] <= moved + CLEARANCE_SLACK]
            bad = check[~np.asarray(self.is_free(x_j[check]), bool)]
            ok[live[bad]] = False
            live = live[ok[live]]
        return ok

    def steps_free(
        self,
        system,
        states: np.ndarray,
        actions: np.ndarray,
        dt: float,
        outcome: Outcome,
        samples: np.ndarray,
        ends: np.ndarray,
    ) -> np.ndarray:
        """``(k, N)`` bool: whether the step of each action from each state is free at all
        its sub-samples (``ends`` ``(k, N, n)`` the endpoints), in one collision query."""
        batch = []
        for a, u in enumerate(actions):
            n_a = int(samples[a])
            batch += [successors(system, states, u, dt, outcome, j / n_a) for j in range(1, n_a)]
            batch.append(ends[a])
        free = np.asarray(self.is_free(np.concatenate(batch)), bool).reshape(-1, states.shape[0])
        out, row = np.empty((len(actions), states.shape[0]), dtype=bool), 0
        for a in range(len(actions)):
            n_a = int(samples[a])
            out[a] = free[row : row + n_a].all(axis=0)
            row += n_a
        return out


def _subgrid(grid: Grid, axes: Sequence[int]) -> Grid:
    axes = list(axes)
    return Grid(
        grid.lower[axes], grid.upper[axes], tuple(np.array(grid.shape)[axes]), grid.periodic[axes]
    )


REACH_MARGIN = 1.25
"""Factor on the probed footprint path length of a step: steps that start farther than
it from every obstacle are free without sub-samples. The probe (:func:`probe_points`)
covers every velocity, and the path length of a step depends on nothing else for the
systems here (they are invariant to translation and rotation); its sum of chords falls
short of the path length by well under 1 %."""


def probe_points(grid: Grid, checker) -> np.ndarray:
    """Grid points ``(P, n)`` on which a step's footprint path length is measured: every
    combination of the axes the checker ignores (velocities) at the grid's middle
    configuration, and up to 4096 evenly strided grid points."""
    other = [d for d in range(grid.ndim) if d not in set(checker.config_indices)]
    middle = np.array([ax[len(ax) // 2] for ax in grid.axes()])
    if other:
        sub = _subgrid(grid, other)
        combos = np.tile(middle, (sub.size, 1))
        combos[:, other] = sub.points()
    else:
        combos = middle[None]
    stride = max(1, grid.size // 4096)
    return np.concatenate([combos, grid.points()[::stride]])


def path_lengths(
    checker,
    system,
    points: np.ndarray,
    actions: np.ndarray,
    dt: float,
    outcomes: Sequence[Outcome],
    pieces: int = 8,
) -> np.ndarray:
    """``(k,)`` largest footprint path length (m) of each action's step from ``points``
    over the outcomes: the sum over ``pieces`` equal sub-steps of the checker's
    ``displacement`` bound."""
    out = np.zeros(len(actions))
    for a, u in enumerate(actions):
        for outcome in outcomes:
            total, prev = np.zeros(points.shape[0]), points
            for j in range(1, pieces + 1):
                nxt = successors(system, points, u, dt, outcome, j / pieces)
                total += checker.displacement(prev, nxt)
                prev = nxt
            out[a] = max(out[a], float(total.max()) if total.size else 0.0)
    return out
