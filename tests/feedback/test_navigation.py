"""Continuous navigation functions (Fig. 12): exact visibility-graph and fast-marching G."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco.feedback.navigation import (
    ExactCostToGo,
    FastMarchingCostToGo,
    NavigationFunctionPlan,
    integral_curves,
)
from wf_mujoco.geometry import Box, CollisionChecker, DiscFootprint, Workspace
from wf_mujoco.scenarios import load
from wf_mujoco.systems import make


@pytest.fixture(scope="module")
def bug_trap():
    sc = load("bug-trap")
    radius = sc.footprint.radius
    exact = ExactCostToGo(sc.workspace, sc.goal.center[:2], radius)
    return sc, radius, exact


def test_empty_workspace_is_euclidean_distance():
    ws = Workspace((0.0, 0.0, 10.0, 10.0))
    g = np.array([3.0, 4.0])
    ctg = ExactCostToGo(ws, g)
    p = np.random.default_rng(0).uniform(0.1, 9.9, (50, 2))
    np.testing.assert_allclose(ctg(p), np.linalg.norm(p - g, axis=1), rtol=1e-12)
    np.testing.assert_allclose(
        ctg.gradient(p), (p - g) / np.linalg.norm(p - g, axis=1, keepdims=True), rtol=1e-12
    )
    assert ctg(g[None])[0] == 0.0


def test_one_box_path_around_a_corner():
    ws = Workspace((0.0, 0.0, 10.0, 10.0), (Box((5.0, 5.0), (2.0, 2.0)),))
    goal, x = np.array([3.0, 7.0]), np.array([7.0, 3.5])
    ctg = ExactCostToGo(ws, goal)
    c = np.array([6.0, 6.0])  # shorter than around (4, 4): 5.855 m against 6.204 m
    expected = np.linalg.norm(x - c) + np.linalg.norm(c - goal)
    assert ctg(x[None])[0] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(ctg.gradient(x[None])[0], (x - c) / np.linalg.norm(x - c))
    assert ctg(np.array([[5.0, 5.0]]))[0] == np.inf  # inside the box
    fmm = FastMarchingCostToGo(ws, goal, 0.05)
    assert fmm(x[None])[0] == pytest.approx(expected, abs=4 * 0.05)


def test_exact_and_fast_marching_agree_on_bug_trap(bug_trap):
    sc, radius, exact = bug_trap
    rng = np.random.default_rng(1)
    p = sc.workspace.sample_free_points(400, rng)
    p = p[exact.is_free(p)]
    ge = exact(p)
    assert np.isfinite(ge).all()
    errors = {}
    for res in (0.1, 0.05):
        gf = FastMarchingCostToGo(sc.workspace, sc.goal.center[:2], res, radius)(p)
        errors[res] = np.abs(gf - ge)
        # First-order scheme: the error around the trap's three corners is ≲ 7 cells.
        assert errors[res].max() < 8 * res
        assert np.median(errors[res]) < 1.5 * res
    assert errors[0.05].max() < 0.7 * errors[0.1].max()  # converges with the grid


def test_fast_marching_gradient_matches_exact_away_from_corners(bug_trap):
    sc, radius, exact = bug_trap
    fmm = FastMarchingCostToGo(sc.workspace, sc.goal.center[:2], 0.05, radius)
    p = np.array([[10.0, 10.0], [2.0, 2.0], [17.0, 12.0], [3.0, 16.0]])
    cos = (fmm.gradient(p) * exact.gradient(p)).sum(1)
    assert (cos > 0.98).all()


def test_integral_curves_reach_goal_without_collision(bug_trap):
    sc, radius, exact = bug_trap
    rng = np.random.default_rng(2)
    starts = sc.workspace.sample_free_points(300, rng)
    starts = starts[exact.is_free(starts)][:100]
    assert len(starts) == 100
    curves, reached = integral_curves(exact, starts, step=0.05, max_steps=1200)
    assert reached.all()
    # The grown polygons lie outside the true disc-sum: the disc of the true radius (less
    # rounding) never touches an obstacle along the curves.
    checker = CollisionChecker(sc.workspace, DiscFootprint(radius * (1 - 1e-6)), (0, 1))
    assert np.asarray(checker.is_free(curves.reshape(-1, 2))).all()
    # Euler steps of unit length follow the shortest paths: length ≈ G(start).
    length = np.linalg.norm(np.diff(curves, axis=0), axis=2).sum(0)
    np.testing.assert_allclose(length, exact(starts), atol=2 * 0.05)


def test_plan_actions_for_point_double_integrator_and_car():
    ws = Workspace((0.0, 0.0, 10.0, 10.0))
    ctg = ExactCostToGo(ws, (8.0, 5.0))
    eta = np.array([[2.0, 5.0], [8.0, 2.0]])
    np.testing.assert_allclose(
        NavigationFunctionPlan(ctg, speed=0.5).action(eta, 0.0), [[0.5, 0.0], [0.0, 0.5]]
    )
    di = make("double-integrator", dim=2, accel_max=1.0)
    a = NavigationFunctionPlan(ctg, di, gain=2.0).action(np.array([[2.0, 5.0, 0.8, 0.0]]), 0.0)
    np.testing.assert_allclose(a, [[0.4, 0.0]])
    car = make("simple-car", wheelbase=1.0)
    plan = NavigationFunctionPlan(ctg, car, speed=1.0)
    u = plan.action(np.array([[2.0, 5.0, 0.0], [2.0, 5.0, 0.5]]), 0.0)
    assert u[0, 0] == pytest.approx(1.0) and u[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert u[1, 1] < 0  # heading left of the field: steer right


def test_navigation_function_plan_by_name_reaches_the_goal_in_mujoco():
    """Fig. 12's feedback, executed in MuJoCo on the double integrator with a Kalman filter."""
    from wf_mujoco import scenarios
    from wf_mujoco.assembly import run_rollout

    run = run_rollout(scenarios.load("bug-trap"), plan="navigation-function", filter="kalman")
    assert run.rollout.success, run.rollout.reason


def test_car_navigation_function_arrives_facing_the_goal_heading_in_mujoco():
    """open-field's goal is a pose facing north: the car descends G to the pre-goal point,
    then drives in along the goal heading, so it enters the goal region's heading band."""
    from wf_mujoco.assembly import run_rollout

    sc = load("open-field")
    run = run_rollout(sc, plan="navigation-function")
    assert run.plan.approach > 0
    assert run.rollout.success, run.rollout.reason
    theta = run.rollout.states[-1, sc.system.heading_index]
    assert abs(theta - sc.goal.center[2]) <= sc.goal.tolerance[2]


def test_car_steers_fully_when_the_field_points_behind_it():
    sc = load("open-field")
    ctg = ExactCostToGo(sc.workspace, np.array([5.0, 15.0]), 0.4)
    plan = NavigationFunctionPlan(ctg, sc.system, 1.0, lookahead=1.5)
    # facing east at (15, 15): the goal is straight behind, pure pursuit's sin α ≈ 0
    u = plan.action(np.array([[15.0, 15.0, 1e-3], [15.0, 15.0, -1e-3]]), 0.0)
    np.testing.assert_allclose(np.abs(u[:, 1]), sc.system.phi_max)
    assert u[0, 1] * u[1, 1] < 0
