"""Section II planners' solutions as Plans: replayed open loop, or tracked by feedback.

A planner solves the scenario on its simplified model once, when the plan is built
(seeded, within a budget); the solution then runs in the true world either as the
action sequence it found (open loop: the plan a model-based planner hands over) or as a
reference path for the system's tracker. A planner that finds no solution within its
budget makes building the plan fail with :class:`InfeasibleProblemError` and the
planner's one-line reason, so a suite records that task as failed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError, InfeasibleProblemError, InvalidStateError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.open_loop import OpenLoop, rest_action

EXECUTIONS = ("open-loop", "tracker")


def solve_scenario(
    scenario,
    planner: str,
    *,
    budget: float = 10.0,
    iterations: int | None = None,
    seed: int = 0,
    dt: float | None = None,
    start: np.ndarray | None = None,
    **planner_params: Any,
):
    """Solve ``scenario`` with the Section II planner ``planner``; returns its Solution.

    Args:
        scenario: the Scenario (its system, workspace, start and goal).
        planner: a name of :func:`wf_mujoco.planning.planner_names`.
        budget: wall-clock seconds.
        iterations: most planner iterations; give it (with a generous ``budget``) when
            results must not depend on the machine's speed, as in suites.
        seed: seed of the planner's Generator.
        dt: Δt of the discrete-time model [s]; default a whole number of control periods
            near 0.5 s.
        start: ``(n,)`` state to plan from instead of the scenario's start.

    Raises:
        InfeasibleProblemError: when no solution is found, with the planner's reason.
    """
    from wf_mujoco.planning import Budget, PlanningProblem, make_planner

    problem = PlanningProblem.from_scenario(scenario, dt=dt)
    if start is not None:
        try:
            problem = PlanningProblem(problem.model, start, problem.goal, name=problem.name)
        except InvalidStateError as exc:  # e.g. a replanning query from a grazing state
            raise InfeasibleProblemError(str(exc)) from None
    solver = make_planner(planner, **planner_params)
    limits = Budget(time=float(budget), iterations=iterations)
    solution = solver.solve(problem, limits, np.random.default_rng(seed))
    if not solution.solved:
        raise InfeasibleProblemError(solution.message)
    return solution


def periods_of(solution, period: float) -> np.ndarray:
    """The solution's actions at the control period ``(K', m)``.

    Durations that are not whole periods are rounded to the nearest (at least one); the
    reference the open-loop plan reports is re-simulated from these, so it is honest.
    """
    counts = np.maximum(1, np.round(solution.durations / period)).astype(int)
    return np.repeat(solution.actions, counts, axis=0)


def planned_plan(
    scenario,
    planner: str,
    *,
    execution: str = "open-loop",
    budget: float = 10.0,
    iterations: int | None = None,
    seed: int = 0,
    dt: float | None = None,
    tracker: dict[str, Any] | None = None,
    **planner_params: Any,
) -> Plan:
    """A Plan from a planner's solution of ``scenario`` (see :func:`solve_scenario`).

    ``execution`` is ``"open-loop"`` (the actions at the control period, whatever is
    observed) or ``"tracker"`` (the system's path tracker along the solution's positions,
    with ``tracker`` parameters); tracking needs a forward-only path for the cars.
    """
    from wf_mujoco.feedback.reference import system_tracker
    from wf_mujoco.planning.base import replay

    if execution not in EXECUTIONS:
        raise ConfigError(f"unknown execution {execution!r}; use one of {', '.join(EXECUTIONS)}")
    system = scenario.system
    solution = solve_scenario(
        scenario, planner, budget=budget, iterations=iterations, seed=seed, dt=dt, **planner_params
    )
    period = scenario.true_world.control_period
    if execution == "open-loop":
        actions = periods_of(solution, period)
        reference = replay(system, scenario.start, actions, np.full(len(actions), period))
        plan = OpenLoop(actions, period, final_action=rest_action(system), reference=reference)
    else:
        ix, iy = system.config_indices[:2]
        path = solution.states[:, [ix, iy]]
        speeds = solution.actions[:, 0] if len(solution.actions) else np.ones(1)
        if "steered" in system.tags and (speeds < 0).any():
            raise ConfigError(
                f"plan {planner!r}: the solution reverses, which a path tracker cannot "
                "follow; use execution = 'open-loop'"
            )
        plan = system_tracker(scenario, path, **(tracker or {}))
        plan.reference = solution.states
    plan.name = f"{planner}/{execution}"
    plan.solution = solution
    return plan
