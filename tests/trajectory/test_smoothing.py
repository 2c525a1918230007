"""Steps 1–2: geometric paths reach the goal; smoothed paths keep κ ≤ κ_max and stay free."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import CollisionChecker, DiscFootprint, GoalRegion
from wf_mujoco.trajectory import (
    FreeSpace,
    body_discs,
    corridor_boxes,
    curvature_bound,
    geometric_path,
    path_states,
    smooth_path,
    turning_curvature,
)

# The resolution [m] of the independent collision check of smoothed paths: no point of
# the footprint moves more than this between checked states.
CHECK_RESOLUTION = 0.02


def _ends(sc) -> tuple[np.ndarray, np.ndarray]:
    ix, iy = sc.system.config_indices[:2]
    return sc.start[[ix, iy]], sc.goal.center[[ix, iy]]


@pytest.mark.parametrize(
    ("name", "method"),
    [("bug-trap", "visibility"), ("dubins-corridor", "auto"), ("open-field", "grid")],
)
def test_geometric_path_joins_start_and_goal_with_clearance(name, method):
    sc = scenarios.load(name)
    tau = geometric_path(sc, method)
    start, goal = _ends(sc)
    np.testing.assert_allclose(tau[0], start)
    np.testing.assert_allclose(tau[-1], goal)
    # Clear of the obstacles by (at least) half the robot's width along the way.
    fp = sc.footprint
    half = fp.radius if isinstance(fp, DiscFootprint) else 0.5 * fp.width
    checker = CollisionChecker(sc.workspace, DiscFootprint(half), (0, 1))
    assert checker.check_trajectory(tau, 0.02).free


def test_geometric_path_from_the_sampling_planner():
    sc = scenarios.load("symmetric-room")
    # No wall-clock limit: the seeded RRT's answer (160 iterations) is the same on any
    # machine (geometric_path has no iteration budget to pass).
    tau = geometric_path(sc, "rrt", np.random.default_rng(0), budget=math.inf, iterations=20_000)
    start, goal = _ends(sc)
    np.testing.assert_allclose(tau[0], start)
    assert np.linalg.norm(tau[-1] - goal) <= 0.5
    result = smooth_path(sc, tau, samples=40)
    assert result.success and result.collision_free


def test_unknown_method_is_a_config_error():
    with pytest.raises(ConfigError, match="visibility"):
        geometric_path(scenarios.load("bug-trap"), "prm")


def _assert_smooth(sc, result, samples):
    assert result.success, result.status
    path = result.path
    assert path.shape == (samples, 2)
    start, goal = _ends(sc)
    np.testing.assert_allclose(path[[0, -1]], [start, goal], atol=1e-9)
    # Equal-ish segments: within (1 ± δ) of a common length (δ = 0.2 by default).
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert seg.max() / seg.min() <= 1.2 / 0.8 + 1e-6
    # The curvature bound, recomputed from the points.
    kappa = turning_curvature(path)
    if result.curvature_max is not None:
        assert kappa.max() <= result.curvature_max * (1 + 1e-6)
    # Collision-free with the real footprint, checked independently of the corridors.
    states = path_states(sc, path, result.headings)
    check = sc.checker.check_trajectory(states, CHECK_RESOLUTION)
    assert check.free, f"collides at segment {check.first_collision}"


@pytest.mark.parametrize(
    "name", ["bug-trap", "dubins-corridor", "open-field", "diff-drive-maze", "canyon-landing"]
)
def test_smoothed_path_is_curvature_bounded_and_free(name):
    sc = scenarios.load(name)
    tau = geometric_path(sc)
    result = smooth_path(sc, tau, samples=80)
    _assert_smooth(sc, result, 80)
    if curvature_bound(sc.system) is not None:
        assert result.curvature_max == pytest.approx(curvature_bound(sc.system))
        # The car leaves along its start heading (and arrives along the goal's).
        h = sc.system.heading_index
        assert math.cos(result.headings[0] - sc.start[h]) == pytest.approx(1.0, abs=1e-9)
        assert math.cos(result.headings[-1] - sc.goal.center[h]) == pytest.approx(1.0, abs=1e-9)


def test_trailer_path_keeps_the_tractor_turning_radius():
    sc = scenarios.load("trailer-yard")
    goal = GoalRegion(np.array([22.0, 18.0, np.pi / 2, np.pi / 2]), np.full(4, 0.5), (2, 3))
    sc = dataclasses.replace(sc, goal=goal)
    result = smooth_path(sc, geometric_path(sc), samples=60)
    assert result.success, result.status
    kappa_max = math.tan(sc.system.phi_max) / sc.system.wheelbase
    assert result.curvature_max == pytest.approx(kappa_max)
    assert turning_curvature(result.path).max() <= kappa_max * (1 + 1e-6)
    assert result.collision_free  # the whole chain, trailers placed by driving the path


def test_tighter_bound_than_the_car_is_honoured():
    sc = scenarios.load("open-field")
    result = smooth_path(sc, geometric_path(sc), curvature_max=0.3, samples=60)
    _assert_smooth(sc, result, 60)
    assert result.curvature.max() <= 0.3 * (1 + 1e-6)


def test_infeasible_smoothing_returns_the_status():
    sc = scenarios.load("dubins-corridor")
    tau = geometric_path(sc)
    # Facing backwards in a 3 m corridor with a 1.8 m turning radius: no U-turn fits.
    result = smooth_path(sc, tau, start_heading=math.pi, samples=60, max_iter=150)
    assert not result.success
    assert result.status != "Solve_Succeeded" and result.status
    # A path ending inside an obstacle cannot even be given corridors.
    inside = np.array([[1.5, 3.0], [10.0, 0.5]])
    result = smooth_path(sc, inside, curvature_max=None, start_heading=None, end_heading=None)
    assert not result.success and result.status.startswith("warm-start-in-collision")
    assert result.violation == math.inf


def test_corridor_boxes_are_free_and_contain_their_seeds():
    sc = scenarios.load("bug-trap")
    space = FreeSpace(sc.workspace, body_discs(sc).radius)
    rng = np.random.default_rng(1)
    points = sc.workspace.sample_free_points(200, rng)
    points = points[space.points_free(points)]
    seeds = np.concatenate([points, points], axis=1)
    boxes = corridor_boxes(space, seeds, growth=2.0)
    assert space.boxes_free(boxes).all()
    assert (boxes[:, :2] <= points).all() and (boxes[:, 2:] >= points).all()
    assert ((boxes[:, 2:] - boxes[:, :2]) > 0).any(axis=1).all()  # they grew
    # Every corner of every box is free for the robot's disc, by the real checker.
    corners = np.concatenate(
        [boxes[:, [0, 1]], boxes[:, [2, 3]], boxes[:, [0, 3]], boxes[:, [2, 1]]]
    )
    states = np.column_stack([corners, np.zeros((len(corners), 2))])
    assert sc.checker.is_free(states).all()


def test_body_discs_cover_the_footprint():
    rng = np.random.default_rng(2)
    for name in ("open-field", "parallel-parking", "trailer-yard", "bug-trap", "canyon-landing"):
        sc = scenarios.load(name)
        cover = body_discs(sc)
        fp = sc.footprint
        q = np.zeros(len(sc.checker.config_indices))
        q[:2] = (3.0, 4.0)
        q[2:] = 0.7
        # The robot's body (the tractor alone for a car with trailers).
        parts = fp.parts(q[None])
        if fp.polygon_count:
            body = shapely.Polygon(parts.polygons[0, 0])
        else:
            body = shapely.Point(parts.disc_centres[0, 0]).buffer(parts.disc_radii[0], 64)
        theta = 0.7 if cover.turns else 0.0
        centres = q[:2] + np.outer(cover.offsets, [math.cos(theta), math.sin(theta)])
        pts = rng.uniform(*np.reshape(body.bounds, (2, 2)), size=(2000, 2))
        pts = pts[shapely.contains_xy(body, pts[:, 0], pts[:, 1])]
        dist = np.linalg.norm(pts[:, None, :] - centres[None], axis=-1).min(axis=1)
        assert (dist <= cover.radius + 1e-9).all(), name
