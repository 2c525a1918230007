"""Steps 1–3 in one shot: trajopt solves a car among obstacles, replays, and is free."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import Disc
from wf_mujoco.planning.base import replay
from wf_mujoco.trajectory import TVLQR, TrajectoryOptimizer, TrajoptResult

# A simple car (turning radius 1.46 m) must pass a tree and a turned shed.
CAR_TOML = """
name = "trajopt-car"
[system]
name = "simple-car"
wheelbase = 1.0
phi_max = 0.6
[robot]
shape = "rectangle"
length = 1.2
width = 0.6
offset = 0.4
[workspace]
bounds = [0.0, 0.0, 20.0, 10.0]
[[obstacles]]
kind = "disc"
center = [8.0, 5.2]
radius = 1.5
[[obstacles]]
kind = "box"
center = [14.0, 4.0]
size = [2.0, 1.5]
angle = 0.4
[start]
state = [2.0, 5.0, 0.0]
[goal]
center = [18.0, 5.0, 0.0]
tolerance = [0.3, 0.3, 0.2]
"""

# Replay tolerance: the program's RK4 (2 substeps per interval) against the car's exact
# step, accumulated over the 60 intervals [m, rad].
REPLAY_TOL = 1e-4
CHECK_RESOLUTION = 0.02


@pytest.fixture(scope="module")
def car():
    sc = scenarios.load_text(CAR_TOML, origin="trajopt-car.toml")
    opt = TrajectoryOptimizer.from_scenario(sc, intervals=60)
    return sc, opt


@pytest.fixture(scope="module")
def solved(car):
    sc, opt = car
    return opt.solve(sc.start, sc.goal.center)


def test_car_trajectory_replays_and_is_collision_free(car, solved):
    sc, _ = car
    result = solved
    assert isinstance(result, TrajoptResult)
    assert result.success, result.status
    assert result.states.shape == (61, 3) and result.actions.shape == (60, 2)
    np.testing.assert_allclose(result.states[0], sc.start, atol=1e-9)
    np.testing.assert_allclose(result.states[-1], sc.goal.center, atol=1e-6)
    lo, hi = sc.system.action_lower, sc.system.action_upper
    assert ((result.actions >= lo - 1e-8) & (result.actions <= hi + 1e-8)).all()
    states = replay(sc.system, result.states[0], result.actions, result.durations)
    err = states - result.states
    err[:, 2] = np.angle(np.exp(1j * err[:, 2]))
    assert np.abs(err).max() < REPLAY_TOL
    check = sc.checker.check_trajectory(states, CHECK_RESOLUTION)
    assert check.free, f"collides in interval {check.first_collision}"
    # Minimum time: not faster than driving the straight-line distance at full speed.
    assert result.duration >= 16.0 / sc.system.speed_max
    assert result.cost == pytest.approx(result.duration, rel=0.05)


def test_warm_starts_with_moved_endpoints_reuse_the_program(car, solved):
    sc, opt = car
    solver_ids = (id(opt._cold), id(opt._warm))
    rng = np.random.default_rng(0)
    before = opt.solves
    for _ in range(3):
        x0 = sc.start + rng.normal(0.0, [0.2, 0.2, 0.05])
        x1 = sc.goal.center + rng.normal(0.0, [0.2, 0.2, 0.05])
        result = opt.solve(x0, x1, warm_start=solved)
        assert result.success and result.warm, result.status
        np.testing.assert_allclose(result.states[-1], x1, atol=1e-6)
        assert sc.checker.check_trajectory(result.states, CHECK_RESOLUTION).free
    assert opt.solves == before + 3
    assert (id(opt._cold), id(opt._warm)) == solver_ids


def test_warm_start_from_a_planner_like_solution(car, solved):
    """Anything with states, actions and durations (a planner's Solution) is resampled."""
    sc, opt = car

    class Coarse:  # every 4th node of a solution, as a planner with a coarser Δt gives
        states = solved.states[::4]
        actions = solved.actions[::4]
        durations = np.full(15, 4 * solved.durations[0])

    result = opt.solve(sc.start, sc.goal.center, warm_start=Coarse())
    assert result.success, result.status
    assert result.duration == pytest.approx(solved.duration, rel=1e-3)
    traj_result = opt.solve(sc.start, sc.goal.center, warm_start=solved.trajectory(sc.system))
    assert traj_result.success


def test_goal_tolerance_is_a_per_solve_bound(car, solved):
    sc, opt = car
    result = opt.solve(sc.start, sc.goal.center, warm_start=solved, tolerance=sc.goal.tolerance)
    assert result.success and sc.in_goal(result.states[-1])
    assert result.duration <= solved.duration + 1e-6


def test_infeasible_target_returns_the_status(car):
    sc, opt = car
    inside = np.array([8.0, 5.2, 0.0])  # the centre of the tree
    result = opt.solve(sc.start, inside)
    assert not result.success
    assert result.status != "Solve_Succeeded" and result.status
    assert result.cost == math.inf


def test_double_integrator_minimum_time_is_bang_bang():
    di = systems.make("double-integrator", dim=2, accel_max=1.0)
    opt = TrajectoryOptimizer(di, 40, regularization=0.0, smoothness=0.0, tolerance=1e-9)
    result = opt.solve(np.zeros(4), np.array([4.0, 0.0, 0.0, 0.0]))
    assert result.success, result.status
    assert result.duration == pytest.approx(2.0 * math.sqrt(4.0), rel=1e-5)
    np.testing.assert_allclose(np.abs(result.actions[:, 0]), 1.0, atol=1e-3)


def test_disc_obstacles_can_move_between_solves():
    di = systems.make("double-integrator", dim=2, accel_max=1.0)
    opt = TrajectoryOptimizer(di, 30, obstacles=[Disc((2.0, 0.1), 0.5)], margin=0.0)
    x0, x1 = np.zeros(4), np.array([4.0, 0.0, 0.0, 0.0])
    first = opt.solve(x0, x1, warm_start=None)
    moved = opt.solve(x0, x1, first, obstacles=[(2.0, -0.3, 0.5)])
    for result, centre in ((first, (2.0, 0.1)), (moved, (2.0, -0.3))):
        assert result.success, result.status
        dist = np.linalg.norm(result.states[1:, :2] - centre, axis=1)
        assert dist.min() >= 0.5 - 1e-6
    with pytest.raises(ConfigError, match="layout"):
        opt.solve(x0, x1, obstacles=[(2.0, 0.0, 0.5), (1.0, 1.0, 0.2)])


def test_trajopt_result_feeds_tvlqr(car, solved):
    sc, _ = car
    plan = TVLQR(sc.system, solved.trajectory(sc.system), dt=sc.true_world.control_period)
    x = sc.start.copy()
    for k in range(plan.trajectory.intervals):
        x = sc.system.step(x, plan.action(x[None], k * plan.dt)[0], plan.dt)
    assert np.linalg.norm(x[:2] - sc.goal.center[:2]) < 0.05


def test_warm_start_from_the_rrt_solution(car):
    """The registry's RRT seeds trajopt; the optimised trajectory is much faster."""
    from wf_mujoco.planning import Budget, PlanningProblem, make_planner

    sc, opt = car
    # an iteration budget (and no wall-clock limit) keeps the RRT's answer machine-independent
    solution = make_planner("rrt").solve(
        PlanningProblem.from_scenario(sc),
        Budget(math.inf, iterations=20000),
        np.random.default_rng(1),
    )
    assert solution.solved, solution.message
    result = opt.solve(sc.start, sc.goal.center, solution, tolerance=sc.goal.tolerance)
    assert result.success, result.status
    assert result.duration < solution.duration
    states = replay(sc.system, result.states[0], result.actions, result.durations)
    assert sc.checker.check_trajectory(states, CHECK_RESOLUTION).free
