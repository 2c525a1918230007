"""CollisionChecker.check_trajectory: interpolation, resolution, angle wrapping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import Box, CollisionChecker, DiscFootprint, RectangleFootprint, Workspace

THIN_WALL = Workspace((-5, -5, 5, 5), (Box((0.0, 0.0), (0.02, 4.0)),))


def test_finds_a_thin_wall_that_the_endpoints_miss():
    checker = CollisionChecker(THIN_WALL, DiscFootprint(0.1), (0, 1))
    path = np.array([[-2.0, 0.0], [2.0, 0.0]])
    assert checker.is_free(path).all()
    coarse = checker.check_trajectory(path, resolution=10.0)
    assert coarse.free and coarse.checks == 2
    fine = checker.check_trajectory(path, resolution=0.05)
    assert not fine.free and fine.first_collision == 0
    assert not checker.is_free(fine.state)
    # The first colliding check lies within one resolution step past first contact.
    contact = (2.0 - 0.11) / 4.0
    assert contact <= fine.time_fraction <= contact + 0.05 / 4.0
    np.testing.assert_allclose(fine.state, path[0] + fine.time_fraction * (path[1] - path[0]))


def test_number_of_checks_follows_the_resolution():
    checker = CollisionChecker(Workspace((-9, -9, 9, 9)), RectangleFootprint(1.0, 0.5), (0, 1, 2))
    path = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 1.0]])
    res = 0.1
    r = checker.footprint.circumscribed_radius
    result = checker.check_trajectory(path, res)
    assert result.free
    assert result.checks == 1 + math.ceil(5.0 / res) + math.ceil(r * 1.0 / res)
    heavy = checker.check_trajectory(path, res, angle_weight=2.0)
    assert heavy.checks == 1 + math.ceil(5.0 / res) + math.ceil(2.0 / res)
    assert checker.collision_checks == result.checks + heavy.checks


def test_headings_interpolate_along_the_short_arc():
    # A box right in front of the car; turning from θ = 3.0 to −3.0 through π avoids it,
    # turning the long way through θ = 0 hits it.
    ws = Workspace((-5, -5, 5, 5), (Box((1.2, 0.0), (0.4, 0.4)),))
    checker = CollisionChecker(ws, RectangleFootprint(2.0, 0.4, offset=1.0), (0, 1, 2))
    path = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, -3.0]])
    assert checker.check_trajectory(path, 0.05).free
    unwrapped = CollisionChecker(ws, checker.footprint, (0, 1, 2), angle_indices=())
    hit = unwrapped.check_trajectory(path, 0.05)
    assert not hit.free and abs(hit.state[2]) < 0.6


def test_reports_the_first_colliding_segment():
    checker = CollisionChecker(THIN_WALL, DiscFootprint(0.1), (0, 1))
    path = np.array([[-2.0, 3.0], [-1.0, 3.0], [-1.0, -1.0], [2.0, -1.0], [2.0, 1.0]])
    result = checker.check_trajectory(path, 0.02)
    assert result.first_collision == 2 and not result.free
    start = checker.check_trajectory(np.array([[0.0, 0.0], [2.0, 2.0]]), 0.02)
    assert (start.first_collision, start.time_fraction, start.checks) == (0, 0.0, 1)
    single = checker.check_trajectory(np.array([[-2.0, 0.0]]), 0.02)
    assert single.free and single.checks == 1


def test_bad_arguments():
    checker = CollisionChecker(THIN_WALL, RectangleFootprint(1.0, 0.5), (0, 1, 2))
    with pytest.raises(ConfigError, match="angle_weight"):
        checker.check_trajectory(np.zeros((2, 3)), 0.1, angle_weight=(1.0, 2.0))
    with pytest.raises(ConfigError, match="angle_weight"):
        checker.check_trajectory(np.zeros((2, 3)), 0.1, angle_weight=-1.0)
