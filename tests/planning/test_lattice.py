"""The double-integrator lattice (Fig. 6): exact keys, optimal Dijkstra and A*."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import Box, CollisionChecker, DiscFootprint, GoalRegion, Workspace
from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SEARCH_EXHAUSTED,
    Budget,
    PlanningProblem,
    replay,
)
from wf_mujoco.planning.lattice import (
    DoubleIntegratorLattice,
    LatticePlanner,
    min_time_lower_bound,
)
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.reachability import reachability_tree

RNG = np.random.default_rng(0)
# An expansion budget far above what any search here takes (5,138 on the bug trap), and
# no wall-clock limit: the verdicts do not depend on the machine's speed.
WORK = Budget(math.inf, iterations=50_000)


def di_model(obstacles=(), bounds=(-10.0, -10.0, 10.0, 10.0), dt=1.0, speed_max=1.0, actions=None):
    sys_ = systems.make("double-integrator", dim=2, accel_max=1.0, speed_max=speed_max)
    ws = Workspace(bounds, tuple(obstacles))
    checker = CollisionChecker(ws, DiscFootprint(0.2), (0, 1))
    return DiscreteTimeModel(sys_, checker, dt=dt, actions=actions, resolution=0.05)


def assert_replays(problem, sol):
    """The solution contract: replay reproduces states, ends in the goal, is free."""
    assert sol.solved, sol.message
    states = replay(problem.system, problem.start, sol.actions, sol.durations)
    np.testing.assert_allclose(states, sol.states, atol=1e-9)
    assert problem.goal.contains(states[-1])
    for i, (u, d) in enumerate(zip(sol.actions, sol.durations, strict=True)):
        assert problem.model.propagate(states[i], u, d).valid[0], f"segment {i} collides"
    assert sol.cost == pytest.approx(sol.durations.sum())


def test_lattice_keys_follow_the_steps_exactly():
    model = di_model(bounds=(-100.0, -100.0, 100.0, 100.0), speed_max=np.inf)
    start = np.array([0.3, -0.7, 2.0, -1.0])  # velocities are whole multiples of a Δt
    lat = DoubleIntegratorLattice(model, start)
    np.testing.assert_array_equal(lat.start_coords, [0, 0, 2, -1])
    coords, x = lat.start_coords[None], start[None]
    for a in RNG.integers(0, model.num_actions, 40):
        coords = lat.successors(coords)[[a]]
        x = model.system.step(x, model.actions[a], model.dt)
        np.testing.assert_allclose(lat.states(coords), x, atol=1e-10)
    assert coords.dtype == np.int64


def test_the_lander_lattice_has_an_exact_rational_quantum():
    sc = scenarios.load("canyon-landing")
    model = DiscreteTimeModel.from_scenario(sc, dt=0.5)
    lat = DoubleIntegratorLattice(model, sc.start)
    np.testing.assert_allclose(lat.quantum, [1.0, 0.06])  # thrusts 1, 1 and 3 − 1.62 vs −1.62
    acc = sc.system.f(np.zeros(4), model.actions)[:, 2:]
    np.testing.assert_allclose(lat.steps * lat.quantum, acc, atol=1e-12)


@pytest.mark.parametrize("stages", [2, 4, 6, 8])
def test_rest_to_rest_time_is_bang_bang(stages):
    # 1-D (actions along x only): d = a (kΔt/2)² is on the lattice; T* = 2 sqrt(d / a).
    dt, a = 0.5, 1.0
    model = di_model(dt=dt, speed_max=np.inf, actions=[[-a, 0.0], [0.0, 0.0], [a, 0.0]])
    d = a * (stages * dt / 2) ** 2
    goal = GoalRegion(np.array([d, 0.0, 0.0, 0.0]), np.array([0.05, 0.05, 0.1, 0.1]))
    problem = PlanningProblem(model, np.zeros(4), goal)
    for heuristic in ("none", "min-time"):
        sol = LatticePlanner(heuristic).solve(problem, WORK, RNG)
        assert sol.cost == pytest.approx(2 * math.sqrt(d / a), abs=1e-12)
        assert_replays(problem, sol)
        np.testing.assert_array_equal(sol.actions[: stages // 2, 0], a)
        np.testing.assert_array_equal(sol.actions[stages // 2 :, 0], -a)


def bfs_cost(problem, max_stages):
    """Fewest stages to the goal by exhaustive enumeration of action sequences."""
    tree = reachability_tree(problem.model, problem.start, max_stages, keep_edges=False)
    inside = problem.goal.contains(tree.vertices)
    return int(tree.stages[inside].min()) if inside.any() else None


PILLAR = Box((1.0, 1.0), (0.6, 0.6))
WALL = Box((1.0, 0.0), (0.4, 2.4))  # between the start and the goals: a detour
CASES = [
    (PILLAR, [2.0, 1.0, 0.0, 0.0], [0.3, 0.3, 0.5, 0.5]),  # at rest
    (PILLAR, [1.5, 2.0, 0.0, 0.0], [0.3, 0.3, np.inf, np.inf]),  # any velocity
    (PILLAR, [1.5, -1.0, 1.0, 0.0], [0.3, 0.3, 0.5, 0.5]),  # arriving along +x
    (WALL, [2.0, 1.0, 0.0, 0.0], [0.3, 0.3, 0.5, 0.5]),  # 5 stages (3 without the wall)
    (WALL, [2.0, 0.5, 0.0, 0.0], [0.3, 0.3, np.inf, np.inf]),
]


@pytest.mark.parametrize("obstacle, center, tol", CASES)
def test_dijkstra_and_astar_are_optimal_against_exhaustive_enumeration(obstacle, center, tol):
    model = di_model([obstacle], bounds=(-3.0, -3.0, 3.0, 3.5))
    goal = GoalRegion(np.array(center), np.array(tol))
    problem = PlanningProblem(model, np.zeros(4), goal)
    best = bfs_cost(problem, 5)
    assert best is not None
    dij = LatticePlanner("none").solve(problem, WORK, RNG)
    ast = LatticePlanner("min-time").solve(problem, WORK, RNG)
    assert dij.cost == pytest.approx(best * model.dt) == ast.cost
    assert ast.stats.iterations <= dij.stats.iterations
    assert_replays(problem, dij)
    assert_replays(problem, ast)


def test_both_searches_agree_that_a_lattice_goal_is_unreachable():
    # at rest at (2, 0.5) past the wall: no stage sequence gets there (lattice parity)
    model = di_model([WALL], bounds=(-3.0, -3.0, 3.0, 3.5))
    goal = GoalRegion(np.array([2.0, 0.5, 0.0, 0.0]), np.array([0.3, 0.3, 0.5, 0.5]))
    problem = PlanningProblem(model, np.zeros(4), goal)
    assert bfs_cost(problem, 5) is None
    for heuristic in ("none", "min-time"):
        sol = LatticePlanner(heuristic).solve(problem, WORK, RNG)
        assert sol.status == SEARCH_EXHAUSTED


def test_astar_expands_fewer_vertices_on_the_bug_trap():
    sc = scenarios.load("bug-trap")
    problem = PlanningProblem.from_scenario(sc, dt=1.0)
    dij = LatticePlanner("none").solve(problem, WORK, RNG)
    ast = LatticePlanner("min-time").solve(problem, WORK, RNG)
    assert dij.cost == ast.cost == 14.0
    assert ast.stats.iterations < dij.stats.iterations
    assert_replays(problem, ast)


def test_min_time_bound_is_exact_without_velocity_targets_and_admissible():
    goal = GoalRegion(np.array([4.0, 0.0, 0.0, 0.0]), np.array([1e-9, np.inf, np.inf, np.inf]))
    bounds = np.array([[-1.0, -1.0], [1.0, 1.0]])
    x = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0]])
    t = min_time_lower_bound(x, goal, bounds, 2)
    # from rest sqrt(2D/a); moving away at 1 m/s: (v_away + sqrt(v² + 2aD)) / a
    np.testing.assert_allclose(t, [math.sqrt(8.0), 1.0 + math.sqrt(9.0)], rtol=1e-6)
    # never above the optimal time, to rest at d = 1 (2 s), from any lattice state
    goal = GoalRegion(np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.01, 0.01, 0.01, 0.01]))
    assert min_time_lower_bound(np.zeros((1, 4)), goal, bounds, 2)[0] <= 2.0
    # gravity-like bounds: an axis that can only push down cannot rise from rest
    up = GoalRegion(np.array([0.0, 5.0, 0.0, 0.0]), np.array([0.1, 0.1, np.inf, np.inf]))
    x = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 3.0]])
    t = min_time_lower_bound(x, up, np.array([[-1.0, -1.62], [1.0, -0.5]]), 2)
    # rising at 2 m/s tops out at 4 m < 4.9 m; at 3 m/s it gets there at (3 − √4.1) / 0.5
    assert math.isinf(t[0]) and math.isinf(t[1])
    assert t[2] == pytest.approx((3.0 - math.sqrt(4.1)) / 0.5)


def enclosed_problem():
    ring = [
        Box((5.0, 3.5), (4.0, 0.4)),
        Box((5.0, 6.5), (4.0, 0.4)),
        Box((3.2, 5.0), (0.4, 3.4)),
        Box((6.8, 5.0), (0.4, 3.4)),
    ]
    model = di_model(ring, bounds=(0.0, 0.0, 8.0, 8.0), speed_max=1.0)
    goal = GoalRegion(np.array([5.0, 5.0, 0.0, 0.0]), np.array([0.5, 0.5, 0.5, 0.5]))
    return PlanningProblem(model, np.array([1.0, 1.0, 0.0, 0.0]), goal, name="enclosed")


@pytest.mark.parametrize("heuristic", ["none", "min-time"])
def test_an_enclosed_goal_ends_unsolved_with_a_message(heuristic):
    problem = enclosed_problem()
    sol = LatticePlanner(heuristic).solve(problem, WORK, RNG)  # exhausted after 280
    assert sol.status == SEARCH_EXHAUSTED and not sol.solved and sol.stats.iterations < 1000
    assert "no solution" in sol.message and "reachable" in sol.message
    assert sol.states.shape == (1, 4) and math.isinf(sol.cost)
    short = LatticePlanner(heuristic).solve(problem, Budget(math.inf, iterations=50), RNG)
    assert short.status == BUDGET_EXHAUSTED and short.stats.iterations == 50
    assert "no solution within the budget (iteration budget of 50 spent" in short.message


def test_bad_inputs_say_what_to_fix():
    with pytest.raises(ConfigError, match="heuristic"):
        LatticePlanner("euclid")
    model = di_model()
    goal = GoalRegion(np.zeros(4), 0.5)
    with pytest.raises(ConfigError, match="whole multiple"):
        LatticePlanner().solve(PlanningProblem(model, np.array([0, 0, 0.3, 0]), goal), WORK)
    car = DiscreteTimeModel(
        systems.make("dubins"),
        CollisionChecker(Workspace((-5.0, -5.0, 5.0, 5.0)), DiscFootprint(0.2), (0, 1, 2)),
        dt=1.0,
    )
    with pytest.raises(ConfigError, match=r"even dimension|double integrator"):
        LatticePlanner().solve(
            PlanningProblem(car, np.zeros(3), GoalRegion(np.ones(3), 0.5, (2,))), WORK
        )
