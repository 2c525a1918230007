"""Footprints: hand-computed parts, configuration dimensions, shapely drawings."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import DiscFootprint, RectangleChainFootprint, RectangleFootprint


def test_rectangle_corners_with_offset():
    fp = RectangleFootprint(2.0, 1.0, offset=0.5)
    parts = fp.parts(np.array([[1.0, 1.0, np.pi / 2], [0.0, 0.0, 0.0]]))
    assert parts.polygons.shape == (2, 1, 4, 2)
    # Heading +y: centre at (1, 1.5); length along y, width along x.
    np.testing.assert_allclose(
        parts.polygons[0, 0], [[1.5, 0.5], [1.5, 2.5], [0.5, 2.5], [0.5, 0.5]], atol=1e-12
    )
    np.testing.assert_allclose(
        parts.polygons[1, 0], [[-0.5, -0.5], [1.5, -0.5], [1.5, 0.5], [-0.5, 0.5]]
    )
    np.testing.assert_allclose(parts.normals[1, 0], [[1, 0], [0, 1]])
    xy = fp.parts(np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(xy.polygons[0], parts.polygons[1])
    assert fp.circumscribed_radius == pytest.approx(np.hypot(1.5, 0.5))


def test_chain_kinematics():
    fp = RectangleChainFootprint((1.0, 2.0), (1.0, 1.0, 1.0), (0.5, 0.5, 0.5), (0.5, 0.0, -0.5))
    q = np.array([[0.0, 0.0, 0.0, np.pi / 2, np.pi]])
    parts = fp.parts(q)
    assert parts.polygons.shape == (1, 3, 4, 2)
    centres = parts.polygons[0].mean(axis=1)
    # p0 = (0, 0); p1 = p0 − 1·(0, 1) = (0, −1); p2 = p1 − 2·(−1, 0) = (2, −1).
    # Centres: p0 + 0.5 (1, 0); p1; p2 − 0.5 (−1, 0).
    np.testing.assert_allclose(centres, [[0.5, 0.0], [0.0, -1.0], [2.5, -1.0]], atol=1e-12)
    assert fp.heading_components(5) == (2, 3, 4)
    r = np.hypot(1.0, 0.25)
    np.testing.assert_allclose(fp.sweep_radii(5), [r, 1.0 + np.hypot(0.5, 0.25), 2.0 + r])
    drawing = fp.shapely_at(q[0])
    assert drawing.area == pytest.approx(3 * 0.5, rel=1e-12)


def test_disc_footprint_and_drawing():
    fp = DiscFootprint(0.5)
    parts = fp.parts(np.array([[1.0, 2.0, 3.0]]))
    np.testing.assert_allclose(parts.disc_centres, [[[1.0, 2.0]]])
    assert parts.polygons.shape[1] == 0 and fp.heading_components(3) == ()
    assert fp.shapely_at(np.array([1.0, 2.0])).area == pytest.approx(np.pi / 4, rel=1e-3)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: DiscFootprint(0.0), "radius"),
        (lambda: RectangleFootprint(1.0, -0.5), "width"),
        (lambda: RectangleFootprint(1.0, 0.5, offset=np.nan), "offset"),
        (lambda: RectangleChainFootprint((1.0,), (1.0,), (0.5,)), "2 lengths"),
        (lambda: RectangleChainFootprint((1.0,), (1.0, 1.0), (0.5, 0.5), (0.0,)), "offsets"),
        (lambda: RectangleChainFootprint((-1.0,), (1.0, 1.0), (0.5, 0.5)), "hitch_lengths"),
    ],
)
def test_bad_parameters(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


def test_config_dimensions():
    with pytest.raises(ConfigError, match="length 3"):
        RectangleFootprint(1.0, 0.5).check_config_dim(4)
    with pytest.raises(ConfigError, match="length 5"):
        RectangleChainFootprint((1.0, 1.0), (1, 1, 1), (1, 1, 1)).check_config_dim(3)
    with pytest.raises(ConfigError, match=">= 2"):
        DiscFootprint(1.0).check_config_dim(1)
