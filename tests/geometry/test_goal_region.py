"""GoalRegion: per-component tolerances, angle wrapping, "don't care" components."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import GoalRegion


def test_angle_wrapping_at_pi():
    goal = GoalRegion((0.0, 0.0, np.pi), (0.1, 0.1, 0.05), angle_indices=(2,))
    assert goal.contains(np.array([0.0, 0.0, -np.pi + 0.01]))
    assert goal.contains(np.array([0.05, -0.05, np.pi + 2 * np.pi - 0.01]))
    assert not goal.contains(np.array([0.0, 0.0, -np.pi + 0.06]))
    assert goal.distance(np.array([0.0, 0.0, -np.pi + 0.01])) == pytest.approx(0.2)
    plain = GoalRegion((0.0, 0.0, np.pi), (0.1, 0.1, 0.05))
    assert not plain.contains(np.array([0.0, 0.0, -np.pi + 0.01]))


def test_batches_and_dont_care_components():
    goal = GoalRegion((1.0, 2.0, 0.0, 0.0), (0.5, 0.5, np.inf, np.inf))
    x = np.array([[1.2, 2.4, 100.0, -5.0], [1.6, 2.0, 0.0, 0.0], [0.5, 2.5, 0.0, 0.0]])
    np.testing.assert_array_equal(goal.contains(x), [True, False, True])
    np.testing.assert_allclose(goal.distance(x), [0.8, 1.2, 1.0])
    assert goal.contains(x.reshape(1, 3, 4)).shape == (1, 3)
    free = GoalRegion((0.0,), (np.inf,))
    assert free.contains(np.array([1e9])) and free.distance(np.array([3.0])) == 0.0


def test_scalar_tolerance_broadcasts():
    goal = GoalRegion((0.0, 0.0), 0.2)
    assert goal.tolerance.tolist() == [0.2, 0.2]
    assert not goal.tolerance.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"center": (0.0, 0.0), "tolerance": (0.1, 0.0)}, "> 0"),
        ({"center": (0.0, 0.0), "tolerance": (0.1, np.nan)}, "> 0"),
        ({"center": (0.0, 0.0), "tolerance": (0.1, 0.1, 0.1)}, "one per component"),
        ({"center": (0.0, np.nan), "tolerance": 0.1}, "finite"),
        ({"center": (0.0, 0.0), "tolerance": 0.1, "angle_indices": (2,)}, "angle_indices"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        GoalRegion(**kwargs)


def test_bad_states():
    goal = GoalRegion((0.0, 0.0), 0.1)
    with pytest.raises(InvalidStateError, match="NaN"):
        goal.contains(np.array([[0.0, np.nan]]))
    with pytest.raises(InvalidStateError, match="shape"):
        goal.contains(np.zeros((4, 3)))
