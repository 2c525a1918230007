"""Barraquand–Latombe cell search (Fig. 7): one vertex per cell, refinement, replays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import (
    Box,
    CollisionChecker,
    DiscFootprint,
    GoalRegion,
    RectangleChainFootprint,
    Workspace,
)
from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SEARCH_EXHAUSTED,
    Budget,
    PlanningProblem,
    replay,
)
from wf_mujoco.planning.cell_search import CellGrid, CellSearch
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.primitives import PrimitiveLibrary

RNG = np.random.default_rng(0)


def assert_replays(problem, sol):
    """The solution contract: replay reproduces states, ends in the goal, is free."""
    assert sol.solved, sol.message
    states = replay(problem.system, problem.start, sol.actions, sol.durations)
    np.testing.assert_allclose(states, sol.states, atol=1e-9)
    assert problem.goal.contains(states[-1])
    for i, (u, d) in enumerate(zip(sol.actions, sol.durations, strict=True)):
        assert problem.model.propagate(states[i], u, d).valid[0], f"segment {i} collides"


def gap_problem(gap: float | None):
    """A diff-drive robot behind a wall with a slot ``gap`` m wide at y = 2 (None: closed)."""
    if gap is None:
        walls = (Box((3.0, 2.0), (0.2, 4.0)),)
    else:
        lo, hi = 2.0 - gap / 2, 2.0 + gap / 2
        walls = (Box((3.0, lo / 2), (0.2, lo)), Box((3.0, (4.0 + hi) / 2), (0.2, 4.0 - hi)))
    ws = Workspace((0.0, 0.0, 6.0, 4.0), walls)
    sys_ = systems.make("diff-drive")
    model = DiscreteTimeModel(sys_, CollisionChecker(ws, DiscFootprint(0.2), (0, 1, 2)), dt=0.5)
    goal = GoalRegion(np.array([5.0, 2.0, 0.0]), np.array([0.4, 0.4, np.inf]), (2,))
    return PlanningProblem(model, np.array([1.0, 1.3, 0.0]), goal, name="slot")


def trailer_problem():
    sys_ = systems.make(
        "car-trailers", num_trailers=1, hitch_lengths=[1.5], wheelbase=1.0, phi_max=0.6
    )
    fp = RectangleChainFootprint((1.5,), (1.4, 1.6), (0.8, 0.9), (0.4, 0.5))
    ws = Workspace((0.0, 0.0, 12.0, 10.0), (Box((6.0, 2.5), (1.0, 5.0)),))
    model = DiscreteTimeModel(sys_, CollisionChecker(ws, fp, sys_.config_indices), dt=0.5)
    goal = GoalRegion(
        np.array([9.0, 3.0, -np.pi / 2, -np.pi / 2]), np.array([0.75, 0.75, 0.5, 0.5]), (2, 3)
    )
    start = np.array([3.0, 2.0, np.pi / 2, np.pi / 2])
    return PlanningProblem(model, start, goal, name="trailer-over-the-wall")


@pytest.mark.parametrize("name", ["diff-drive-maze", "parallel-parking"])
def test_solves_library_mazes_and_the_solution_replays(name):
    problem = PlanningProblem.from_scenario(scenarios.load(name))
    res = CellSearch().explore(problem, Budget(math.inf, iterations=200_000), RNG)
    assert_replays(problem, res.solution)
    st = res.solution.stats
    assert st.nodes == res.tree.size and st.collision_checks > 0 and st.iterations > 0
    assert st.extra["cells_visited"] == len(res.visited) > 0


@pytest.mark.parametrize("components", ["pose", "config"])
def test_solves_a_trailer_problem(components):
    problem = trailer_problem()
    sizes = (0.5, 0.5, 2 * np.pi / 16) + ((2 * np.pi / 16,) if components == "config" else ())
    search = CellSearch(cells=sizes, components=components)
    sol = search.solve(problem, Budget(math.inf, iterations=20_000), RNG)
    assert_replays(problem, sol)
    assert sol.stats.extra["components"] == ([0, 1, 2] if components == "pose" else [0, 1, 2, 3])


def test_at_most_one_vertex_per_cell():
    problem = gap_problem(None)  # exhausts: no goal vertex shares a cell
    res = CellSearch(cells=(0.5, 0.5, np.pi / 4), max_refinements=0).explore(
        problem, Budget(math.inf, iterations=10_000), RNG
    )
    keys = res.grid.keys(res.tree.vertices)
    assert len(np.unique(keys, axis=0)) == res.tree.size
    assert len(res.visited) == res.tree.size and len(res.collision) > 0
    visited = {tuple(k) for k in res.visited.tolist()}
    assert not visited & {tuple(k) for k in res.collision.tolist()}


def test_refinement_opens_a_slot_the_coarse_cells_prune_away():
    problem = gap_problem(0.44)  # 4 cm wider than the robot
    coarse = CellSearch(cells=(1.0, 1.0, np.pi / 2), max_refinements=0).solve(
        problem, Budget(math.inf, iterations=10_000), RNG
    )
    assert coarse.status == SEARCH_EXHAUSTED and "max_refinements" in coarse.message
    res = CellSearch(cells=(1.0, 1.0, np.pi / 2), max_refinements=3).explore(
        problem, Budget(math.inf, iterations=10_000), RNG
    )
    assert_replays(problem, res.solution)
    assert res.solution.stats.extra["refinements"] >= 1
    assert res.runs[0]["outcome"] == SEARCH_EXHAUSTED
    np.testing.assert_allclose(res.grid.sizes[:2], [1.0 / 2 ** (len(res.runs) - 1)] * 2)


def test_an_enclosed_goal_ends_unsolved_with_a_message():
    problem = gap_problem(None)
    # the expansion cap is far above the ~8,000 the two resolutions take: exhaustion ends it
    sol = CellSearch(max_refinements=1).solve(problem, Budget(math.inf, iterations=100_000), RNG)
    assert sol.status == SEARCH_EXHAUSTED and math.isinf(sol.cost)
    assert "2 resolutions" in sol.message and len(sol.stats.extra["runs"]) == 2
    short = CellSearch(max_refinements=5).solve(problem, Budget(math.inf, iterations=2000), RNG)
    assert short.status == BUDGET_EXHAUSTED and short.stats.iterations == 2000
    assert "no solution within the budget (iteration budget of 2000 spent" in short.message


def test_one_action_primitives_of_several_durations():
    problem = gap_problem(0.6)
    lib = PrimitiveLibrary.from_actions(problem.system, [0.25, 0.5, 1.0])
    sol = CellSearch(primitives=lib).solve(problem, Budget(math.inf, iterations=10_000), RNG)
    assert_replays(problem, sol)
    assert set(np.round(sol.durations, 9)) <= {0.25, 0.5, 1.0}


def test_cells_are_periodic_in_angles():
    grid = CellGrid.make((0, 1, 2), (0.5, 0.5, 0.3), np.array([0.0, 0.0, 0.0]), {2})
    n = grid.counts_per_turn[2]
    assert grid.sizes[2] == pytest.approx(2 * np.pi / n)
    theta = [np.pi - 1e-9, -np.pi + 1e-9, 1.0, 1.0 + 6 * np.pi]
    x = np.column_stack([np.full(4, 0.1), np.full(4, 0.1), theta])
    k = grid.keys(x)
    assert (k[:, 2] >= 0).all() and (k[:, 2] < n).all()
    assert k[2, 2] == k[3, 2]
    assert abs(int(k[0, 2]) - int(k[1, 2])) in (0, 1, n - 1)  # neighbours across ±π
    assert grid.refined().counts_per_turn[2] == 2 * n


def test_bad_options_say_what_to_fix():
    with pytest.raises(ConfigError, match="max_refinements"):
        CellSearch(max_refinements=-1)
    with pytest.raises(ConfigError, match="heuristic"):
        CellSearch(heuristic="manhattan")
    with pytest.raises(ConfigError, match="components"):
        CellSearch(components="velocity")
    problem = gap_problem(0.6)
    with pytest.raises(ConfigError, match="cells must be 3 sizes"):
        CellSearch(cells=(0.5, 0.5)).solve(problem, Budget(math.inf, iterations=1), RNG)
