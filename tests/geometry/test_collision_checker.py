"""CollisionChecker: fast numpy path == shapely reference, hand-computed cases, clearance."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import (
    Box,
    CollisionChecker,
    Disc,
    DiscFootprint,
    Polygon,
    RectangleFootprint,
    Workspace,
)


def shapely_clearance(checker: CollisionChecker, q: np.ndarray) -> float:
    """Exact distance from a free footprint to obstacles and bounds, through shapely."""
    parts = checker.footprint.parts(q[None, :])
    geoms = (
        [(g, 0.0) for g in shapely.polygons(parts.polygons[0])] if len(parts.polygons[0]) else []
    )
    geoms += [
        (shapely.Point(c), r) for c, r in zip(parts.disc_centres[0], parts.disc_radii, strict=True)
    ]
    ws = checker.workspace
    best = np.inf
    for g, r in geoms:
        best = min(best, shapely.distance(g, ws.bounds_polygon.exterior) - r)
        for ob in ws.obstacles:
            if ob.circles:
                cx, cy, rr = ob.circles[0]
                best = min(best, shapely.distance(g, shapely.Point(cx, cy)) - r - rr)
            else:
                best = min(best, shapely.distance(g, ob.shapely) - r)
    return best


def test_fast_equals_reference_on_random_batches(footprint_case, make_states):
    name, checker = footprint_case
    rng = np.random.default_rng(1)
    x = make_states(rng, 6000, len(checker.config_indices))
    fast, ref = checker.is_free(x), checker.is_free_reference(x)
    assert 0.05 < fast.mean() < 0.95, name
    np.testing.assert_array_equal(fast, ref)


def test_fast_equals_reference_on_grazing_states(footprint_case, make_states):
    """States within ~20 µm of touching, found by bisecting free→colliding translations."""
    _, checker = footprint_case
    rng = np.random.default_rng(2)
    x = make_states(rng, 4000, len(checker.config_indices), margin=-0.5)
    free = checker.is_free(x)
    a, b = x[free][:600], x[~free][:600]
    m = min(len(a), len(b))
    a, b = a[:m].copy(), b[:m].copy()
    b[:, 2:] = a[:, 2:]  # translate only, so headings stay put
    hit = ~checker.is_free(b)
    a, b = a[hit], b[hit]
    assert len(a) > 100
    for _ in range(20):
        mid = 0.5 * (a + b)
        ok = checker.is_free(mid)
        a[ok], b[~ok] = mid[ok], mid[~ok]
    graze = np.concatenate([a, b])
    assert np.abs(checker.clearance(graze)).max() < 1e-3
    np.testing.assert_array_equal(checker.is_free(graze), checker.is_free_reference(graze))


def test_clearance_sign_agrees_with_is_free(footprint_case, make_states):
    _, checker = footprint_case
    x = make_states(np.random.default_rng(3), 4000, len(checker.config_indices))
    np.testing.assert_array_equal(checker.clearance(x) > 0.0, checker.is_free(x))


def test_clearance_is_the_exact_distance_when_free(footprint_case, make_states):
    _, checker = footprint_case
    x = make_states(np.random.default_rng(4), 400, len(checker.config_indices), margin=-1.0)
    c = checker.clearance(x)
    free = np.flatnonzero(c > 0.0)[:60]
    expected = [shapely_clearance(checker, x[i, list(checker.config_indices)]) for i in free]
    np.testing.assert_allclose(c[free], expected, rtol=0.0, atol=1e-9)


def test_unit_disc_at_known_distance_from_box():
    ws = Workspace((-10, -10, 10, 10), (Box((3.0, 0.0), (2.0, 2.0)),))
    checker = CollisionChecker(ws, DiscFootprint(1.0), (0, 1))
    # Box spans x in [2, 4], y in [-1, 1]; a unit disc at (0, 0) is 1 m from its face,
    # one at (-1, 3) is √((2+1)² + (3−1)²) − 1 from its corner.
    x = np.array([[0.0, 0.0], [-1.0, 3.0], [1.5, 0.0], [3.0, 0.0], [0.5, 0.0]])
    np.testing.assert_allclose(
        checker.clearance(x), [1.0, np.sqrt(13.0) - 1.0, -0.5, -2.0, 0.5], atol=1e-12
    )
    np.testing.assert_array_equal(checker.is_free(x), [True, True, False, False, True])
    assert checker.is_free(np.array([1.0, 0.0])) is False  # touching counts as collision
    assert checker.clearance(np.array([1.0, 0.0])) == 0.0


def test_rectangle_just_inside_and_outside_a_wall():
    wall = Box((0.0, 5.0), (20.0, 0.2))  # y in [4.9, 5.1]
    ws = Workspace((-10, -10, 10, 10), (wall,))
    checker = CollisionChecker(ws, RectangleFootprint(1.0, 0.5, offset=0.25), (0, 1, 2))
    # Heading +y: the front edge is at y + 0.25 + 0.5 = y + 0.75.
    x = np.array([[0.0, 4.15 - 1e-6, np.pi / 2], [0.0, 4.15 + 1e-6, np.pi / 2]])
    np.testing.assert_array_equal(checker.is_free(x), [True, False])
    np.testing.assert_array_equal(checker.is_free_reference(x), [True, False])
    np.testing.assert_allclose(checker.clearance(x), [1e-6, -1e-6], atol=1e-12)


def test_state_outside_the_bounds_collides():
    ws = Workspace((0, 0, 4, 3))
    checker = CollisionChecker(ws, RectangleFootprint(1.0, 0.5), (0, 1, 2))
    # Heading π/2 turns the rectangle so that it spans x ± 0.25.
    x = np.array(
        [
            [2.0, 1.5, 0.0],
            [5.0, 1.5, 0.0],
            [3.6, 1.5, 0.0],
            [0.2, 1.5, np.pi / 2],
            [0.3, 1.5, np.pi / 2],
        ]
    )
    expected_free = [True, False, False, False, True]
    np.testing.assert_array_equal(checker.is_free(x), expected_free)
    np.testing.assert_array_equal(checker.is_free_reference(x), expected_free)
    np.testing.assert_allclose(checker.clearance(x), [1.25, -1.5, -0.1, -0.05, 0.05], atol=1e-12)


def test_penetration_depths_are_exact_for_convex_pieces():
    ws = Workspace((-10, -10, 10, 10), (Box((0.0, 0.0), (2.0, 2.0)), Disc((6.0, 0.0), 1.0)))
    rect = CollisionChecker(ws, RectangleFootprint(1.0, 0.5), (0, 1, 2))
    # Overlap 0.1 along x with the box; rectangle reaching 0.3 into the disc.
    x = np.array([[1.4, 0.0, 0.0], [4.8, 0.0, 0.0]])
    np.testing.assert_allclose(rect.clearance(x), [-0.1, -0.3], atol=1e-12)
    disc = CollisionChecker(ws, DiscFootprint(0.5), (0, 1))
    # Centre inside the box 0.2 from its right face: depth 0.5 + 0.2.
    np.testing.assert_allclose(disc.clearance(np.array([[0.8, 0.0], [6.5, 0.0]])), [-0.7, -1.0])


def test_non_convex_obstacle_pocket_is_free():
    """The inside of the U is free although it lies in the U's convex hull."""
    u = Polygon([(0, 0), (4, 0), (4, 4), (3, 4), (3, 1), (1, 1), (1, 4), (0, 4)])
    checker = CollisionChecker(Workspace((-5, -5, 9, 9), (u,)), DiscFootprint(0.4), (0, 1))
    x = np.array([[2.0, 2.5], [2.0, 0.5], [2.0, 1.39]])
    np.testing.assert_array_equal(checker.is_free(x), [True, False, False])
    np.testing.assert_allclose(checker.clearance(x[:1]), [0.6])


def test_shapes_scalars_and_counter(mixed, footprints, make_states):
    footprint, cfg = footprints["rectangle"]
    checker = CollisionChecker(mixed, footprint, cfg)
    x = make_states(np.random.default_rng(5), 24, 3).reshape(2, 3, 4, 3)
    out = checker.is_free(x)
    assert out.shape == (2, 3, 4) and out.dtype == bool
    assert checker.clearance(x).shape == (2, 3, 4)
    assert isinstance(checker.is_free(x[0, 0, 0]), bool)
    assert isinstance(checker.clearance(x[0, 0, 0]), float)
    assert checker.collision_checks == 24 + 24 + 1 + 1
    np.testing.assert_array_equal(out, checker.is_free_reference(x))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_states_raise(bad, mixed, footprints):
    footprint, cfg = footprints["rectangle"]
    checker = CollisionChecker(mixed, footprint, cfg)
    x = np.zeros((5, 3))
    x[3, 2] = bad
    for fn in (checker.is_free, checker.clearance, checker.is_free_reference):
        with pytest.raises(InvalidStateError, match="NaN"):
            fn(x)
    with pytest.raises(InvalidStateError, match="NaN"):
        checker.check_trajectory(x, 0.1)


def test_bad_shapes_and_parameters_raise(mixed, footprints):
    footprint, cfg = footprints["rectangle"]
    checker = CollisionChecker(mixed, footprint, cfg)
    with pytest.raises(InvalidStateError, match="shape"):
        checker.is_free(np.zeros((4, 2)))
    with pytest.raises(ConfigError, match="config_indices"):
        CollisionChecker(mixed, footprint, (0, 1, 2, 3))
    with pytest.raises(ConfigError, match="config_indices"):
        CollisionChecker(mixed, footprint, (0, 0, 1))
    with pytest.raises(ConfigError, match="resolution"):
        checker.check_trajectory(np.zeros((2, 3)), 0.0)


def test_point_mass_velocities_are_ignored(mixed):
    """Fig. 4: the obstacle region lifted into X = C × velocities."""
    checker = CollisionChecker(mixed, DiscFootprint(0.3), (0, 1))
    rng = np.random.default_rng(6)
    xy = rng.uniform(-10.0, 10.0, size=(3000, 2))
    base = checker.is_free(xy)
    for _ in range(3):
        x = np.column_stack([xy, rng.normal(scale=50.0, size=(3000, 2))])
        np.testing.assert_array_equal(checker.is_free(x), base)


def test_penetration_depth_matches_the_minkowski_difference():
    """For convex A, B the depth is the distance from 0 to the boundary of A ⊖ B."""
    hexagon = Polygon(
        [(np.cos(a), np.sin(a)) for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)]
    )
    checker = CollisionChecker(
        Workspace((-9, -9, 9, 9), (hexagon,)), RectangleFootprint(1.0, 0.5, offset=0.2), (0, 1, 2)
    )
    rng = np.random.default_rng(8)
    x = np.column_stack([rng.uniform(-1.5, 1.5, size=(300, 2)), rng.uniform(-np.pi, np.pi, 300)])
    c = checker.clearance(x)
    hit = np.flatnonzero(c < 0.0)[:80]
    assert len(hit) > 40
    b = hexagon.vertex_array
    for i in hit:
        a = checker.footprint.parts(x[i : i + 1]).polygons[0, 0]
        diff = shapely.MultiPoint((a[:, None, :] - b[None, :, :]).reshape(-1, 2)).convex_hull
        assert c[i] == pytest.approx(-diff.exterior.distance(shapely.Point(0, 0)), abs=1e-9)
