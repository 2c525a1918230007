"""Grid reference paths against known shortest-path lengths."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import InfeasibleProblemError
from wf_mujoco.geometry import CollisionChecker, DiscFootprint
from wf_mujoco.planning import grid_path

BASE = """
[system]
name = "double-integrator"
[robot]
shape = "disc"
radius = 0.2
[workspace]
bounds = [0.0, 0.0, 10.0, 10.0]
{obstacles}
[start]
state = [1.0, 5.0, 0.0, 0.0]
[goal]
center = [9.0, 5.0, 0.0, 0.0]
tolerance = [0.3, 0.3, inf, inf]
"""

WALL_WITH_GAP = """
[[obstacles]]
kind = "box"
center = [5.0, 3.0]
size = [0.4, 6.0]
[[obstacles]]
kind = "box"
center = [5.0, 9.0]
size = [0.4, 2.0]
"""


def scenario(obstacles: str = ""):
    return scenarios.load_text(BASE.format(obstacles=obstacles), origin="test")


def test_empty_workspace_gives_the_straight_line():
    path = grid_path(scenario(), clearance_radius=0.2)
    np.testing.assert_allclose(path.points[[0, -1]], [[1, 5], [9, 5]])
    assert path.length == pytest.approx(8.0)
    assert len(path.points) == 2


def test_wall_with_a_gap_gives_the_path_through_the_gap():
    """The shortest path bends at the gap: |s − g*| + |g* − t|, g* the gap's lower corner
    point pushed by the clearance; the grid path is within a few cells of it."""
    sc = scenario(WALL_WITH_GAP)
    radius, res = 0.2, 0.05
    path = grid_path(sc, clearance_radius=radius, resolution=res)
    # The gap spans y in [6, 8]; the path must pass the wall's top corner (5 ± 0.2, 6) at
    # distance ≥ radius. Lower bound: the taut string around the disc-inflated corner.
    corner = np.array([5.0, 6.0 + radius])
    lower = np.linalg.norm(corner - [1, 5]) + np.linalg.norm([9, 5] - corner)
    assert lower - 1e-9 <= path.length <= lower + 0.5
    checker = CollisionChecker(sc.workspace, DiscFootprint(radius * 0.99), (0, 1))
    assert checker.check_trajectory(path.points, 0.02).free


def test_unreachable_goal_raises():
    sealed = WALL_WITH_GAP.replace(
        "center = [5.0, 9.0]\nsize = [0.4, 2.0]", "center = [5.0, 8.0]\nsize = [0.4, 4.0]"
    )
    assert sealed != WALL_WITH_GAP
    with pytest.raises(InfeasibleProblemError, match="no grid path"):
        grid_path(scenario(sealed), clearance_radius=0.2)


@pytest.mark.parametrize("name", scenarios.names())
def test_library_paths_are_free(name):
    sc = scenarios.load(name)
    path = grid_path(sc)
    assert path.cells_free <= path.cells_total
    checker = CollisionChecker(sc.workspace, DiscFootprint(0.02), (0, 1))
    assert checker.check_trajectory(path.points, 0.02).free
