"""Triangulation feedback (Fig. 11): coverage, dual-graph Dijkstra, exit edges, integral curves."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.triangulation import (
    TriangulationField,
    TriangulationPlan,
    integral_curves,
)
from wf_mujoco.geometry import Disc, Workspace

SCENARIOS = ["bug-trap", "diff-drive-maze"]


@pytest.fixture(scope="module", params=SCENARIOS)
def case(request):
    sc = scenarios.load(request.param)
    field = TriangulationField(sc.workspace, sc.goal.center[:2], radius=sc.footprint.radius)
    return sc, field


def _random_in_triangles(field: TriangulationField, per: int, rng) -> tuple[np.ndarray, ...]:
    """``per`` uniform points in every triangle: (triangle index, points)."""
    k = len(field.triangles)
    lam = rng.dirichlet(np.ones(3), size=(k, per))
    pts = np.einsum("kpi,kid->kpd", lam, field.vertices[field.triangles])
    return np.repeat(np.arange(k), per), pts.reshape(-1, 2)


def _free_starts(sc, field, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    out = np.empty((0, 2))
    while len(out) < n:
        p = rng.uniform((xmin, ymin), (xmax, ymax), size=(4 * n, 2))
        out = np.concatenate([out, p[field.contains(p)]])
    return out[:n]


def _checker(sc):
    def is_free(xy: np.ndarray) -> np.ndarray:
        states = np.zeros((len(xy), sc.system.state_dim))
        states[:, :2] = xy
        return sc.is_free(states)

    return is_free


def test_triangulation_covers_the_free_space(case):
    _, field = case
    assert field.areas.min() > 0.0
    np.testing.assert_allclose(field.areas.sum(), field.region.area, rtol=1e-6)
    tris = shapely.polygons(field.vertices[field.triangles])
    gap = field.region.difference(shapely.union_all(tris)).area
    assert gap <= 1e-6 * field.region.area


def test_no_triangle_meets_a_grown_obstacle(case):
    sc, field = case
    tris = shapely.polygons(field.vertices[field.triangles])
    r = field.radius
    for o in sc.workspace.obstacles:
        if isinstance(o, Disc):
            clearance = shapely.distance(tris, shapely.Point(o.center)) - o.radius
        else:
            clearance = shapely.distance(tris, o.shapely)
        assert clearance.min() > r
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    v = field.vertices
    assert (v[:, 0] - xmin).min() > r and (xmax - v[:, 0]).min() > r
    assert (v[:, 1] - ymin).min() > r and (ymax - v[:, 1]).min() > r


def test_dijkstra_reaches_the_goal_component(case):
    _, field = case
    nb = field.neighbors
    rows, cols = np.nonzero(nb >= 0)
    adj = coo_matrix((np.ones(len(rows)), (rows, nb[rows, cols])), shape=(len(nb),) * 2)
    _, labels = connected_components(adj, directed=False)
    component = labels == labels[field.goal_triangle]
    np.testing.assert_array_equal(np.isfinite(field.cost), component)
    others = np.flatnonzero(component & (np.arange(len(nb)) != field.goal_triangle))
    succ = field.successor[others]
    assert (succ >= 0).all()
    assert (field.cost[succ] < field.cost[others]).all()
    # The successor is a neighbour across a shared, non-boundary edge.
    assert (nb[others] == succ[:, None]).any(axis=1).all()


def test_direction_exits_through_the_exit_edge_from_every_point(case):
    """The invariant: d = α(A − C) + β(B − C) with α, β > 0, and rays leave through AB."""
    _, field = case
    tri, pts = _random_in_triangles(field, 20, np.random.default_rng(1))
    keep = field.successor[tri] >= 0
    tri, pts = tri[keep], pts[keep]
    d = field.directions[tri]
    corners = field.vertices[field.triangles[tri]]  # (N, 3, 2)
    j = field.exit_corner[tri]
    rows = np.arange(len(tri))
    c, a, b = corners[rows, j], corners[rows, (j + 1) % 3], corners[rows, (j + 2) % 3]
    alpha_beta = np.linalg.solve(np.stack([a - c, b - c], axis=-1), d[..., None])[..., 0]
    assert (alpha_beta > 0.0).all()
    # Independent ray casting: the first edge the ray x + s d crosses.
    first = np.full(len(tri), -1)
    best = np.full(len(tri), np.inf)
    for k in range(3):
        p, q = corners[:, (k + 1) % 3], corners[:, (k + 2) % 3]
        e = q - p
        den = d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0]
        w = p - pts
        s = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / np.where(den == 0, np.nan, den)
        u = (w[:, 0] * d[:, 1] - w[:, 1] * d[:, 0]) / np.where(den == 0, np.nan, den)
        ok = (s > 1e-12) & (u > 0.0) & (u < 1.0) & (s < best)
        best, first = np.where(ok, s, best), np.where(ok, k, first)
    np.testing.assert_array_equal(first, j)
    # Every step enters the successor: the exit point lies on the shared edge.
    exit_pts = pts + (best[:, None] + 1e-9) * d
    assert (field.locate(exit_pts) == field.successor[tri]).mean() > 0.99


def test_goal_triangle_points_at_the_goal(case):
    _, field = case
    g = field.goal_triangle
    tri, pts = _random_in_triangles(field, 50, np.random.default_rng(2))
    pts = pts[tri == g]
    d = field.direction(pts)
    np.testing.assert_allclose(
        d, (field.goal - pts) / np.linalg.norm(field.goal - pts, axis=1)[:, None]
    )


def test_smooth_field_points_inward_on_non_exit_edges_and_out_on_exit_edges(case):
    _, field = case
    rng = np.random.default_rng(3)
    tris = np.flatnonzero(np.isfinite(field.cost))
    for k in range(3):
        u = rng.uniform(0.01, 0.99, size=len(tris))
        corners = field.vertices[field.triangles[tris]]
        p, q, c = corners[:, (k + 1) % 3], corners[:, (k + 2) % 3], corners[:, k]
        x = p + u[:, None] * (q - p)
        e = q - p
        normal = np.stack([e[:, 1], -e[:, 0]], -1)
        normal *= np.sign(((p - c) * normal).sum(-1))[:, None]  # outward
        flux = (field._smooth_in(tris, x) * normal).sum(-1)
        is_exit = field.exit_corner[tris] == k
        assert (flux[is_exit] > 0.0).all()
        assert (flux[~is_exit] <= 1e-12 * np.linalg.norm(e[~is_exit], axis=1)).all()


def test_smooth_field_is_continuous_across_flow_edges(case):
    _, field = case
    t = np.flatnonzero(field.successor >= 0)
    s = field.successor[t]
    corners = field.vertices[field.triangles[t]]
    j = field.exit_corner[t]
    rows = np.arange(len(t))
    a, b = corners[rows, (j + 1) % 3], corners[rows, (j + 2) % 3]
    u = np.random.default_rng(4).uniform(0.05, 0.95, size=len(t))[:, None]
    x = a + u * (b - a)
    np.testing.assert_allclose(field._smooth_in(t, x), field._smooth_in(s, x), atol=1e-9)
    # Half a blend band away from the edge, the field is the plain one again (mid-edge).
    np.testing.assert_allclose(
        field.smooth_direction(field.centroids[t]), field.directions[t], atol=1e-12
    )


def test_vectorised_direction_matches_a_plain_loop(case):
    _, field = case
    pts = _free_starts(case[0], field, 200, seed=5)
    fast = field.direction(pts)
    polys = shapely.polygons(field.vertices[field.triangles])
    for p, f in zip(pts, fast, strict=True):
        k = int(np.flatnonzero(shapely.intersects_xy(polys, *p))[0])
        if k == field.goal_triangle:
            want = (field.goal - p) / np.linalg.norm(field.goal - p)
        else:
            want = field.directions[k]
        # A point on a shared edge may be located in either triangle.
        if not np.allclose(f, want):
            assert shapely.intersects_xy(polys, *p).sum() > 1
        else:
            np.testing.assert_allclose(f, want)


@pytest.mark.parametrize("smooth", [False, True], ids=["constant", "smooth"])
def test_every_integral_curve_reaches_the_goal_without_collision(case, smooth):
    sc, field = case
    starts = _free_starts(sc, field, 1000, seed=0)
    tol = float(sc.goal.tolerance[:2].min())
    _, status = integral_curves(
        field, starts, smooth=smooth, step=0.05, goal_tolerance=tol, is_free=_checker(sc),
        record=False,
    )  # fmt: skip
    assert (status == 1).all(), np.unique(status, return_counts=True)


def test_integral_curve_steps_are_short_and_stay_free(case):
    sc, field = case
    starts = _free_starts(sc, field, 20, seed=6)
    paths, status = integral_curves(field, starts, smooth=True, step=0.05)
    assert (status == 1).all()
    steps = np.linalg.norm(np.diff(paths, axis=0), axis=-1)
    assert steps.max() <= 0.05 + 1e-12
    assert _checker(sc)(paths.reshape(-1, 2)).all()


def test_goal_in_an_obstacle_is_an_error():
    ws = scenarios.load("bug-trap").workspace
    with pytest.raises(ConfigError, match="reduce radius"):
        TriangulationField(ws, (6.5, 10.0), radius=0.3)


def test_disconnected_free_space_leaves_the_other_part_unreachable():
    from wf_mujoco.geometry import Box

    ws = Workspace(bounds=(0.0, 0.0, 4.0, 2.0), obstacles=(Box((2.0, 1.0), (0.2, 2.0)),))
    field = TriangulationField(ws, (1.0, 1.0), radius=0.1)
    right = field.centroids[:, 0] > 2.0
    assert np.isinf(field.cost[right]).all() and np.isfinite(field.cost[~right]).all()
    np.testing.assert_array_equal(field.direction(np.array([[3.0, 1.0]])), [[0.0, 0.0]])


def test_plan_point_double_integrator_and_diff_drive(case):
    sc, field = case
    pts = _free_starts(sc, field, 8, seed=7)
    far = np.linalg.norm(pts - field.goal, axis=1) > 1.0
    pts = pts[far]
    vel = TriangulationPlan(field, speed=0.5).action(pts, 0.0)
    np.testing.assert_allclose(vel, 0.5 * field.smooth_direction(pts))
    system = sc.system
    plan = TriangulationPlan(field, system, speed=0.5, smooth=False)
    if system.name == "double-integrator":
        eta = np.concatenate([pts, np.zeros_like(pts)], axis=1)
        a = plan.action(eta, 0.0)
        want = np.clip(2.0 * 0.5 * field.direction(pts), system.action_lower, system.action_upper)
        np.testing.assert_allclose(a, want)
    else:
        d = field.direction(pts)
        heading = np.arctan2(d[:, 1], d[:, 0])
        eta = np.concatenate([pts, heading[:, None]], axis=1)
        u = plan.action(eta, 0.0)
        np.testing.assert_allclose(u[:, 0], u[:, 1])  # aligned: drive straight
        assert (u[:, 0] > 0).all()
        # Facing away: turn on the spot.
        u = plan.action(np.concatenate([pts, heading[:, None] + np.pi], axis=1), 0.0)
        np.testing.assert_allclose(u[:, 0], -u[:, 1])


def test_triangulation_plan_by_name_reaches_the_goal_in_mujoco():
    """Fig. 11's field, executed in MuJoCo on the double integrator with a Kalman filter."""
    from wf_mujoco import scenarios
    from wf_mujoco.assembly import run_rollout

    run = run_rollout(scenarios.load("bug-trap"), plan="triangulation", filter="kalman")
    assert run.rollout.success, run.rollout.reason


def test_recovery_direction_leads_back_into_the_field(case):
    """Off the shrunk free space (a drifting robot) the field steers back in, never zero."""
    sc, field = case
    rng = np.random.default_rng(3)
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    p = rng.uniform((xmin, ymin), (xmax, ymax), size=(4000, 2))
    gap = shapely.distance(shapely.points(p), field.region)
    p = p[(gap > 0) & (gap < 0.5 * field.radius)]  # near misses, as a real robot makes
    d = field.recovery_direction(p)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    q = shapely.get_coordinates(shapely.shortest_line(shapely.points(p), field.region))
    inward = q.reshape(-1, 2, 2)[:, 1] - p
    assert ((d * inward).sum(1) > 0).all()  # each step closes the gap
    inside = _free_starts(sc, field, 50, seed=4)
    np.testing.assert_array_equal(field.recovery_direction(inside), field.smooth_direction(inside))


@pytest.mark.parametrize("smooth", [False, True], ids=["constant", "smooth"])
def test_diff_drive_follows_the_field_through_the_maze_in_mujoco(smooth):
    """The differential drive in MuJoCo drifts off the shrunk free space at turns; the
    recovery direction brings it back, and the field reaches the goal."""
    from wf_mujoco.assembly import make_plan
    from wf_mujoco.sensing.base import PerfectState
    from wf_mujoco.sim.executor import execute
    from wf_mujoco.sim.world import TrueWorld

    sc = scenarios.load("diff-drive-maze")
    world = TrueWorld(sc, seed=0)
    rollout = execute(world, make_plan("triangulation", sc, smooth=smooth), PerfectState())
    assert rollout.success, rollout.reason  # success excludes any collision
