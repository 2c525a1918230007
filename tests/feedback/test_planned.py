"""Section II planners' solutions as Plans by name, run in MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_plan
from wf_mujoco.errors import ConfigError, InfeasibleProblemError
from wf_mujoco.feedback.planned import periods_of, solve_scenario
from wf_mujoco.planning import replay
from wf_mujoco.sensing.base import PerfectState
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.world import TrueWorld

# Every planner here runs to an iteration budget with no wall-clock limit
# (budget=math.inf), so what it finds does not depend on the machine's speed.


def test_lattice_solution_replayed_open_loop_reaches_the_goal_in_mujoco():
    sc = scenarios.load("bug-trap")
    plan = make_plan("planner", sc, planner="lattice", dt=1.0, budget=math.inf, iterations=50_000)
    assert plan.solution.solved and plan.solution.cost == pytest.approx(14.0)
    # the open-loop actions at the control period drive the model along the solution
    period = sc.true_world.control_period
    actions = periods_of(plan.solution, period)
    states = replay(sc.system, sc.start, actions, np.full(len(actions), period))
    np.testing.assert_allclose(states[-1], plan.solution.states[-1], atol=1e-6)
    rollout = execute(TrueWorld(sc, seed=0), plan, PerfectState())
    assert rollout.success, rollout.reason


def test_rrt_path_tracked_in_mujoco_and_seeds_reproduce():
    sc = scenarios.load("bug-trap")
    a, b = (
        make_plan(
            "planner", sc, planner="rrt", execution="tracker", iterations=20_000, budget=math.inf
        )
        for _ in range(2)
    )
    np.testing.assert_array_equal(a.solution.states, b.solution.states)
    rollout = execute(TrueWorld(sc, seed=0), a, PerfectState())
    assert rollout.success, rollout.reason


def test_failures_say_why():
    sc = scenarios.load("parallel-parking")
    with pytest.raises(ConfigError, match="reverses"):
        make_plan(
            "planner",
            sc,
            planner="cell-search",
            execution="tracker",
            budget=math.inf,
            iterations=200_000,
        )
    with pytest.raises(InfeasibleProblemError, match="iteration budget of 5 spent"):
        solve_scenario(scenarios.load("bug-trap"), "rrt", budget=math.inf, iterations=5)
    with pytest.raises(ConfigError, match="execution"):
        make_plan("planner", sc, planner="cell-search", execution="teleport")


def test_replanning_with_a_section_ii_planner_plans_from_the_current_state():
    """The replanner's paths come from the RRT: from the queried state into the goal."""
    # budget=math.inf lifts the wall-clock limit: every replan stops on iterations alone.
    sc = scenarios.load("bug-trap")
    plan = make_plan("replanning", sc, planner="rrt", budget=math.inf, iterations=30_000)
    np.testing.assert_allclose(plan.path[0], sc.start[:2])
    assert (np.abs(plan.path[-1] - sc.goal.center[:2]) <= sc.goal.tolerance[:2]).all()
    query = sc.start.copy()
    query[:2] += (1.0, 0.5)
    path = plan.plan_path(sc, query)
    np.testing.assert_allclose(path[0], query[:2])
    rollout = execute(TrueWorld(sc, seed=0), plan, PerfectState())
    assert rollout.status != "diverged", rollout.reason
