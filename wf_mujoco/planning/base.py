"""The planner interface of Section II: ``solve(problem, budget, rng) → Solution``.

A :class:`PlanningProblem` is a discrete-time planning model (II.C) plus a start and a
goal region; a :class:`Budget` bounds the work; a :class:`Solution` carries the
trajectory (states, piecewise-constant actions and their durations), its cost, and the
statistics every planner reports in the same record (:class:`PlannerStats`).
"""

from __future__ import annotations

import abc
import math
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import GoalRegion
from wf_mujoco.planning.model import DiscreteTimeModel

#: Solution statuses: a trajectory into the goal, or why there is none.
SOLVED = "solved"
BUDGET_EXHAUSTED = "budget-exhausted"  # time, iterations or nodes ran out first
SEARCH_EXHAUSTED = "search-exhausted"  # nothing left to explore at this resolution
STATUSES = (SOLVED, BUDGET_EXHAUSTED, SEARCH_EXHAUSTED)


@dataclass(frozen=True)
class Budget:
    """How much work a planner may do; it stops at the first limit reached.

    The ``iterations`` and ``nodes`` limits count work, so a seeded planner stopped by
    one of them gives the same answer on any machine; ``time`` counts wall-clock seconds,
    so an answer it cuts short depends on the machine's speed and load. For results that
    must be reproducible (tests, suites, benchmarks of search effort) give an
    ``iterations`` or ``nodes`` limit and ``time=math.inf``.

    Args:
        time: wall-clock seconds, > 0; ``math.inf`` for no wall-clock limit (then only
            the other limits, the first solution or the search's exhaustion end the
            search: a sampling planner on an unsolvable problem needs ``iterations`` or
            ``nodes`` to stop).
        iterations: most iterations (expansions, samples), or None for no limit.
        nodes: most vertices in the tree or graph, or None for no limit.
        anytime: keep improving the cost after the first solution until the budget ends
            (optimising planners such as SST); otherwise stop at the first solution.
    """

    time: float = 10.0
    iterations: int | None = None
    nodes: int | None = None
    anytime: bool = False

    def __post_init__(self) -> None:
        t = self.time
        if isinstance(t, bool) or not isinstance(t, int | float) or math.isnan(t) or t <= 0:
            raise ConfigError(
                f"Budget.time must be a number of seconds > 0 (math.inf for no wall-clock "
                f"limit); got {t!r}"
            )
        for key in ("iterations", "nodes"):
            v = getattr(self, key)
            if v is not None and not (isinstance(v, int) and v >= 1):
                raise ConfigError(f"Budget.{key} must be an integer >= 1 or None; got {v!r}")


@dataclass(frozen=True)
class PlanningProblem:
    """Reach ``goal`` from ``start`` in the discrete-time model ``model``.

    Args:
        model: the discrete-time model (system, Δt, U_d, collision checks along steps).
        start: x_I ``(n,)``; must be valid (free, within the state bounds).
        goal: the goal region X_G.
        name: for statistics and logs.
    """

    model: DiscreteTimeModel
    start: np.ndarray
    goal: GoalRegion
    name: str = "problem"

    def __post_init__(self) -> None:
        x = np.asarray(self.start, dtype=float)
        n = self.model.system.state_dim
        if x.shape != (n,) or not np.isfinite(x).all():
            raise InvalidStateError(
                f"{self.name}: the start must be a finite state of shape ({n},); got {self.start!r}"
            )
        if self.goal.dim != n:
            raise ConfigError(
                f"{self.name}: the goal region has {self.goal.dim} components; the system has {n}"
            )
        if not self.model.valid(x):
            raise InvalidStateError(
                f"{self.name}: the start {np.round(x, 3).tolist()} is in collision or outside "
                "the state bounds; move it into free space"
            )
        x.setflags(write=False)
        object.__setattr__(self, "start", x)

    @property
    def system(self):
        """The simplified model x' = f(x, u)."""
        return self.model.system

    @classmethod
    def from_scenario(cls, scenario, **model_params: Any) -> PlanningProblem:
        """The scenario's start and goal in a :class:`DiscreteTimeModel` of its system.

        ``model_params`` go to :meth:`DiscreteTimeModel.from_scenario` (``dt``,
        ``actions``, ``resolution``).
        """
        model = DiscreteTimeModel.from_scenario(scenario, **model_params)
        return cls(model, scenario.start, scenario.goal, name=scenario.name)


@dataclass
class PlannerStats:
    """What a planner did, in one uniform record.

    Attributes:
        planner: the planner's name.
        time: wall-clock seconds spent in ``solve``.
        iterations: iterations (samples drawn, vertices expanded).
        nodes: vertices in the tree or graph at the end.
        collision_checks: states checked for collision (also inside steps).
        time_to_first: seconds to the first solution, or None.
        cost_history: ``[(seconds, cost), ...]`` each time the best cost improved.
        extra: planner-specific figures (cells visited, resolution used, ...).
    """

    planner: str
    time: float = 0.0
    iterations: int = 0
    nodes: int = 0
    collision_checks: int = 0
    time_to_first: float | None = None
    cost_history: list[tuple[float, float]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python fields for JSON and logs."""
        return {
            "planner": self.planner,
            "time": self.time,
            "iterations": self.iterations,
            "nodes": self.nodes,
            "collision_checks": self.collision_checks,
            "time_to_first": self.time_to_first,
            "cost_history": [list(p) for p in self.cost_history],
            **self.extra,
        }


@dataclass(frozen=True)
class Solution:
    """A planner's answer: a trajectory into the goal, or the reason there is none.

    Attributes:
        status: one of :data:`STATUSES`.
        states: ``(K + 1, n)`` states from x_I, each the step of the previous one.
        actions: ``(K, m)`` actions, each held for its duration.
        durations: ``(K,)`` seconds.
        cost: the trajectory's cost (by default its duration [s]); inf if unsolved.
        stats: the planner's statistics.
        message: one line for people ("no solution within 2 s: ...").
    """

    status: str
    states: np.ndarray
    actions: np.ndarray
    durations: np.ndarray
    cost: float
    stats: PlannerStats
    message: str = ""

    @property
    def solved(self) -> bool:
        """Whether the trajectory reaches the goal region."""
        return self.status == SOLVED

    @property
    def duration(self) -> float:
        """Total duration [s] of the trajectory."""
        return float(np.sum(self.durations))

    def action_sequence(self, dt: float) -> np.ndarray:
        """The actions resampled at period ``dt`` ``(K', m)``, for an open-loop plan.

        Each action's duration must be a whole number of ``dt`` (to 1e-6 of ``dt``), so
        the resampled sequence drives the same trajectory.
        """
        counts = self.durations / dt
        whole = np.round(counts)
        if not np.allclose(counts, whole, atol=1e-6) or (whole < 1).any():
            raise ConfigError(
                f"the solution's action durations are not whole multiples of {dt} s; "
                "plan with a model whose dt divides the control period"
            )
        return np.repeat(self.actions, whole.astype(int), axis=0)

    def resimulate(self, system) -> np.ndarray:
        """The states ``(K + 1, n)`` reached by replaying the actions through ``system.step``."""
        return replay(system, self.states[0], self.actions, self.durations)


def replay(system, start: np.ndarray, actions: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """States ``(K + 1, n)`` from ``start`` holding each action for its duration (``step``)."""
    x = [np.asarray(start, dtype=float)]
    for u, d in zip(actions, durations, strict=True):
        x.append(system.step(x[-1], u, float(d)))
    return np.array(x)


class Planner(abc.ABC):
    """A Section II planner: ``solve(problem, budget, rng)`` returns a :class:`Solution`.

    A planner never raises because no solution was found: the Solution's status and
    message say why (budget or search space exhausted).
    """

    name: ClassVar[str] = ""

    @abc.abstractmethod
    def solve(self, problem: PlanningProblem, budget: Budget, rng: np.random.Generator) -> Solution:
        """Search for a trajectory from ``problem.start`` into ``problem.goal``."""


class Clock:
    """Wall-clock budget keeping: ``elapsed`` seconds and ``expired`` against a Budget."""

    def __init__(self, budget: Budget):
        self.budget = budget
        self.t0 = time.perf_counter()

    @property
    def elapsed(self) -> float:
        """Seconds since the clock started."""
        return time.perf_counter() - self.t0

    def expired(self, iterations: int = 0, nodes: int = 0) -> bool:
        """Whether any limit of the budget is reached."""
        return self.limit_reached(iterations, nodes) is not None

    def batch(self, size: int, iterations: int = 0) -> int:
        """``size`` cut to the iterations left (at least 1), so a batched planner never
        does more iterations than the budget allows."""
        b = self.budget.iterations
        return max(1, size if b is None else min(size, b - iterations))

    def limit_reached(self, iterations: int = 0, nodes: int = 0) -> str | None:
        """Which limit of the budget is reached: ``"iterations"``, ``"nodes"``, ``"time"``
        (checked in that order), or None."""
        b = self.budget
        if b.iterations is not None and iterations >= b.iterations:
            return "iterations"
        if b.nodes is not None and nodes >= b.nodes:
            return "nodes"
        if self.elapsed >= b.time:
            return "time"
        return None

    def spent(self, iterations: int = 0, nodes: int = 0) -> str:
        """The limit that stopped the search, for messages: ``"iteration budget of 500
        spent"``, ``"node budget of 2000 spent"`` or ``"time budget of 2 s spent"``."""
        b = self.budget
        which = self.limit_reached(iterations, nodes)
        if which == "iterations":
            return f"iteration budget of {b.iterations} spent"
        if which == "nodes":
            return f"node budget of {b.nodes} spent"
        return f"time budget of {b.time:g} s spent"


def no_solution(
    problem: PlanningProblem, stats: PlannerStats, status: str, reason: str
) -> Solution:
    """An unsolved Solution holding only the start, with a one-line message."""
    m = problem.system.action_dim
    return Solution(
        status,
        problem.start[None].copy(),
        np.zeros((0, m)),
        np.zeros(0),
        math.inf,
        stats,
        f"{problem.name}: no solution within the budget ({reason})"
        if status == BUDGET_EXHAUSTED
        else f"{problem.name}: no solution ({reason})",
    )
