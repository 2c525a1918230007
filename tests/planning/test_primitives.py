"""Motion primitives (II.D): lattice-exact car primitives and the state-lattice planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry import Box, CollisionChecker, DiscFootprint, GoalRegion, Workspace
from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SEARCH_EXHAUSTED,
    Budget,
    PlanningProblem,
    replay,
)
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.primitives import HeadingLattice, PrimitiveLibrary, StateLatticePlanner

RNG = np.random.default_rng(0)
# An expansion budget far above what any search here takes (~1,900 on the parallel
# parking), and no wall-clock limit: the verdicts do not depend on the machine's speed.
WORK = Budget(math.inf, iterations=50_000)


def assert_replays(problem, sol):
    """The solution contract: replay reproduces states, ends in the goal, is free."""
    assert sol.solved, sol.message
    states = replay(problem.system, problem.start, sol.actions, sol.durations)
    np.testing.assert_allclose(states, sol.states, atol=1e-9)
    assert problem.goal.contains(states[-1])
    for i, (u, d) in enumerate(zip(sol.actions, sol.durations, strict=True)):
        assert problem.model.propagate(states[i], u, d).valid[0], f"segment {i} collides"


def test_headings_are_grid_vectors():
    lat = HeadingLattice.make(0.5, 16)
    assert lat.count == 16 and lat.index(0.0) == 0 and lat.index(math.atan2(1, 2)) == 1
    assert lat.index(math.pi / 2) == 4 and lat.index(0.1) is None
    assert HeadingLattice.make(0.5, 8).index(-3 * math.pi / 4) == 5
    with pytest.raises(ConfigError, match="8 or 16"):
        HeadingLattice.make(0.5, 12)


@pytest.mark.parametrize(
    "name, res, headings",
    [
        ("dubins", 0.5, 16),
        ("reeds-shepp", 0.5, 8),
        ("simple-car", 0.4, 16),
        ("diff-drive", 0.2, 16),
    ],
)
def test_every_primitive_ends_exactly_on_the_lattice(name, res, headings):
    sys_ = systems.make(name)
    lib = PrimitiveLibrary.car_lattice(sys_, res, headings=headings)
    lat = lib.lattice
    for p in lib:
        x = np.array([0.0, 0.0, lat.headings[p.start_heading]])
        for u, d in zip(p.actions, p.durations, strict=True):
            assert (u >= sys_.action_lower - 1e-12).all() and (u <= sys_.action_upper + 1e-12).all()
            x = sys_.step(x, u, d)
        target = np.array([p.offset[0] * res, p.offset[1] * res])
        np.testing.assert_allclose(x[:2], target, atol=1e-9)
        assert abs(wrap_angle(x[2] - lat.headings[p.end_heading])) < 1e-9
    per_heading = {len(lib.from_heading(h)) for h in range(lat.count)}
    assert len(per_heading) == 1 and per_heading.pop() >= 5
    backs = any(p.reverses for p in lib)
    assert backs == (name != "dubins")


def test_from_actions_holds_every_action_for_every_duration():
    sys_ = systems.make("reeds-shepp")
    lib = PrimitiveLibrary.from_actions(sys_, [0.5, 1.0])
    assert len(lib) == 2 * len(sys_.action_set) and lib.single_piece and lib.lattice is None
    assert sorted({p.duration for p in lib}) == [0.5, 1.0]
    with pytest.raises(ConfigError, match="durations"):
        PrimitiveLibrary.from_actions(sys_, [0.0])


def open_problem(
    name="dubins",
    goal=(6.0, 3.0, math.pi / 2),
    tol=(0.3, 0.3, 0.1),
    obstacles=(),
    bounds=(-2.0, -4.0, 10.0, 8.0),
):
    ws = Workspace(bounds, tuple(obstacles))
    sys_ = systems.make(name)
    model = DiscreteTimeModel(sys_, CollisionChecker(ws, DiscFootprint(0.3), (0, 1, 2)), dt=0.5)
    g = GoalRegion(np.array(goal), np.array(tol), (2,))
    return PlanningProblem(model, np.zeros(3), g, name=f"{name}-open")


def test_astar_and_dijkstra_agree_on_the_lattice_optimum():
    problem = open_problem(obstacles=(Box((3.0, 1.0), (1.0, 3.0)),))
    lib = PrimitiveLibrary.car_lattice(problem.system, 0.5, headings=16)
    ast = StateLatticePlanner(lib).solve(problem, WORK, RNG)
    dij = StateLatticePlanner(lib, weight=0.0).solve(problem, WORK, RNG)
    assert ast.cost == pytest.approx(dij.cost, abs=1e-9)
    assert ast.stats.iterations < dij.stats.iterations
    assert_replays(problem, ast)
    # at 1 m/s the cost is a length: at least the shortest Dubins path to the pose reached
    from wf_mujoco.planning.steering import dubins_length

    shortest = dubins_length(problem.start, ast.states[-1], problem.system.turning_radius)
    assert shortest - 1e-9 <= ast.cost <= 1.5 * shortest


@pytest.mark.parametrize(
    "name",
    [
        "dubins-corridor",
        "parallel-parking",
        pytest.param("diff-drive-maze", marks=pytest.mark.slow),
    ],
)
def test_solves_library_scenarios_and_the_solution_replays(name):
    problem = PlanningProblem.from_scenario(scenarios.load(name))
    sol = StateLatticePlanner().solve(problem, WORK, RNG)
    assert_replays(problem, sol)
    assert sol.stats.extra["blocked"] == 0  # the grown-footprint check agreed with propagate
    if name == "parallel-parking":
        assert (sol.actions[:, 0] < 0).any()  # it has to back into the slot


def test_an_enclosed_goal_ends_unsolved_with_a_message():
    ring = (
        Box((6.0, 1.5), (3.0, 0.3)),
        Box((6.0, 4.5), (3.0, 0.3)),
        Box((4.6, 3.0), (0.3, 3.2)),
        Box((7.4, 3.0), (0.3, 3.2)),
    )
    problem = open_problem(
        goal=(6.0, 3.0, 0.0), tol=(0.5, 0.5, np.inf), obstacles=ring, bounds=(-1.0, -1.0, 9.0, 7.0)
    )
    # the ~1,200 reachable lattice states run out long before the expansion budget
    sol = StateLatticePlanner(resolution=0.5, headings=8).solve(problem, WORK, RNG)
    assert sol.status == SEARCH_EXHAUSTED and "lattice states" in sol.message
    assert sol.stats.iterations < WORK.iterations
    short = StateLatticePlanner(resolution=0.5).solve(problem, Budget(math.inf, iterations=5), RNG)
    assert short.status == BUDGET_EXHAUSTED and short.stats.iterations == 5
    assert "no solution within the budget (iteration budget of 5 spent" in short.message


def test_bad_inputs_say_what_to_fix():
    with pytest.raises(ConfigError, match="lattice library"):
        StateLatticePlanner(PrimitiveLibrary.from_actions(systems.make("dubins"), [1.0]))
    with pytest.raises(ConfigError, match="turning radius"):
        PrimitiveLibrary.car_lattice(systems.make("dubins"), 0.5, radius=0.5)
    with pytest.raises(ConfigError, match="neither"):
        PrimitiveLibrary.car_lattice(systems.make("double-integrator"), 0.5)
    problem = open_problem()
    off = PlanningProblem(problem.model, np.array([0.0, 0.0, 0.3]), problem.goal)
    with pytest.raises(ConfigError, match="lattice heading"):
        StateLatticePlanner(resolution=0.5).solve(off, WORK, RNG)
    with pytest.raises(ConfigError, match="heading_tol"):
        StateLatticePlanner(heading_tol=-1e-3)


@pytest.mark.parametrize("theta", [1.5708, 1.571, math.pi / 2 - 9e-4])
def test_a_start_heading_near_a_lattice_heading_is_snapped_to_it(theta):
    """π/2 written to 4 or 3 decimals is within the default 1e-3 rad of the lattice
    heading; the solution replays from the true start (its path turned by the snap)."""
    base = open_problem(goal=(3.0, 5.0, 0.0))  # a left turn and a right turn
    problem = PlanningProblem(base.model, np.array([0.0, 0.0, theta]), base.goal, name="snap")
    sol = StateLatticePlanner(resolution=0.5, headings=8).solve(problem, WORK, RNG)
    assert_replays(problem, sol)  # from the start as given, not the snapped one
    np.testing.assert_array_equal(sol.states[0], problem.start)


def test_a_start_heading_off_the_lattice_names_the_nearest_headings():
    problem = open_problem()
    off = PlanningProblem(problem.model, np.array([0.0, 0.0, 1.5]), problem.goal, name="off")
    with pytest.raises(ConfigError) as err:
        StateLatticePlanner(resolution=0.5).solve(off, WORK, RNG)
    msg = str(err.value)
    assert "\n" not in msg and "start heading 1.5 rad is not a lattice heading" in msg
    assert "heading_tol = 0.001 rad" in msg
    assert "nearest are 1.10715 and 1.5708 rad (16 headings)" in msg  # atan2(2, 1), π/2
    # a wider tolerance snaps it (the replay then turns the path by 0.011 rad)
    base = open_problem(goal=(3.0, 5.0, 0.0))
    near = PlanningProblem(base.model, np.array([0.0, 0.0, 1.56]), base.goal, name="near")
    with pytest.raises(ConfigError, match=r"heading_tol = 0\.001 rad"):
        StateLatticePlanner(resolution=0.5, headings=8).solve(near, WORK, RNG)
    sol = StateLatticePlanner(resolution=0.5, headings=8, heading_tol=0.02).solve(near, WORK, RNG)
    assert_replays(near, sol)


def test_heading_lattice_nearest_and_neighbours():
    lat = HeadingLattice.make(0.5, 8)
    k, gap = lat.nearest(math.pi / 2 + 1e-4)
    assert lat.headings[k] == pytest.approx(math.pi / 2) and gap == pytest.approx(1e-4)
    assert lat.neighbours(0.3) == pytest.approx((0.0, math.pi / 4))
    assert lat.neighbours(-3.0) == pytest.approx((math.pi, -3 * math.pi / 4))  # in (−π, π]
    assert lat.index(math.pi / 2 + 1e-4) is None  # index stays exact
