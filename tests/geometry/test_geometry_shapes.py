"""Obstacles and workspaces: validation, orientation, convex decomposition, sampling."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import Box, Disc, Polygon, Workspace


def star(rng: np.random.Generator, k: int) -> Polygon:
    angles = (np.arange(k) + rng.uniform(-0.3, 0.3, size=k)) * (2 * np.pi / k)
    radii = rng.uniform(0.3, 3.0, size=k)
    return Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))


@pytest.mark.parametrize(
    ("vertices", "match"),
    [
        ([(0, 0), (1, 0)], "at least 3"),
        ([(0, 0), (1, 1), (1, 0), (0, 1)], "simple polygon"),  # a bow tie
        ([(0, 0), (1, 1), (2, 2)], "simple polygon|zero area"),
        ([(0, 0), (1, np.nan), (1, 1)], "finite"),
        ("abc", "finite"),
    ],
)
def test_bad_polygons_are_rejected(vertices, match):
    with pytest.raises(ConfigError, match=match):
        Polygon(vertices)


def test_polygons_are_stored_counter_clockwise_and_unclosed():
    p = Polygon([(0, 0), (0, 1), (1, 1), (1, 0), (0, 0)])
    assert p.vertices == ((1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0))
    assert p.shapely.exterior.is_ccw
    assert p.bounds == (0.0, 0.0, 1.0, 1.0)
    assert len(p.convex_pieces) == 1
    assert hash(p) == hash(Polygon(p.vertices))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(3, 16))
def test_convex_decomposition_tiles_the_polygon(seed, k):
    poly = star(np.random.default_rng(seed), k)
    pieces = poly.convex_pieces
    for piece in pieces:
        e = np.roll(piece, -1, axis=0) - piece
        turns = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        assert (turns >= 0).all()  # convex and counter-clockwise
    shapes = [shapely.Polygon(p) for p in pieces]
    assert sum(s.area for s in shapes) == pytest.approx(poly.shapely.area, rel=1e-12)
    assert shapely.union_all(shapes).symmetric_difference(poly.shapely).area < 1e-9
    assert len(pieces) <= k - 2  # never worse than the triangulation


def test_box_corners_and_disc():
    b = Box((1.0, 2.0), (2.0, 1.0), angle=np.pi / 2)
    np.testing.assert_allclose(
        b.vertex_array, [[1.5, 1.0], [1.5, 3.0], [0.5, 3.0], [0.5, 1.0]], atol=1e-12
    )
    np.testing.assert_allclose(b.bounds, (0.5, 1.0, 1.5, 3.0), atol=1e-12)
    d = Disc((1.0, -1.0), 0.5)
    assert d.bounds == (0.5, -1.5, 1.5, -0.5)
    assert d.circles == ((1.0, -1.0, 0.5),) and d.convex_pieces == ()
    assert d.shapely.area == pytest.approx(np.pi * 0.25, rel=1e-3)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Box((0, 0), (1.0, 0.0)), "Box.size"),
        (lambda: Box((0, 0), (1.0,)), "Box.size"),
        (lambda: Box((0, np.inf), (1.0, 1.0)), "Box.center"),
        (lambda: Disc((0, 0), -1.0), "Disc.radius"),
        (lambda: Workspace((0, 0, -1, 1)), "Workspace.bounds"),
        (lambda: Workspace((0, 0, 1, 1), (Disc((5, 5), 1.0),)), "outside the bounds"),
        (lambda: Workspace((0, 0, 1, 1), ("wall",)), "Polygon, Box or Disc"),
    ],
)
def test_bad_parameters_name_the_parameter(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


def test_free_space_and_sampling():
    ws = Workspace((0, 0, 10, 10), (Box((5, 5), (4, 4)), Disc((1, 1), 1.0)))
    assert ws.free_space.area == pytest.approx(100 - 16 - np.pi, rel=1e-3)
    pts = ws.sample_free_points(2000, np.random.default_rng(7))
    assert pts.shape == (2000, 2)
    assert ws.point_is_free(pts).all()
    assert not ((np.abs(pts - 5) <= 2).all(axis=1)).any()
    assert (np.hypot(pts[:, 0] - 1, pts[:, 1] - 1) > 1).all()
    np.testing.assert_array_equal(pts, ws.sample_free_points(2000, np.random.default_rng(7)))
    with pytest.raises(ConfigError, match="rng"):
        ws.sample_free_points(3, 7)
