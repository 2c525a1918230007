"""Kinodynamic RRTs (Fig. 8): forward, backward, bidirectional; nearest neighbours; BVPs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.geometry import GoalRegion
from wf_mujoco.planning.base import SOLVED, Budget, PlanningProblem, replay
from wf_mujoco.planning.metrics import WeightedEuclidean, make_metric
from wf_mujoco.planning.registry import PLANNERS, make_planner, planner_names, register_planner
from wf_mujoco.planning.rrt import (
    RRT,
    BackwardRRT,
    BidirectionalRRT,
    NearestNeighbors,
    ShootingConnect,
    StateSampler,
    Tree,
    default_metric,
    integrate,
)

# A small double-integrator problem: one wall between start and goal.
SMALL_DI = """
name = "small-di"
[system]
name = "double-integrator"
dim = 2
accel_max = 1.0
speed_max = 1.5
[robot]
shape = "disc"
radius = 0.2
[workspace]
bounds = [0.0, 0.0, 8.0, 6.0]
[[obstacles]]
kind = "box"
center = [4.0, 2.0]
size = [0.4, 4.0]
[start]
state = [1.5, 1.5, 0.0, 0.0]
[goal]
center = [6.5, 1.5, 0.0, 0.0]
tolerance = [0.5, 0.5, 0.5, 0.5]
"""

# The goal is walled in by a closed ring of boxes: no trajectory reaches it.
ENCLOSED = """
name = "enclosed"
[system]
name = "simple-car"
[robot]
shape = "disc"
radius = 0.3
[workspace]
bounds = [0.0, 0.0, 12.0, 12.0]
[[obstacles]]
kind = "box"
center = [9.0, 7.0]
size = [4.0, 0.4]
[[obstacles]]
kind = "box"
center = [9.0, 11.0]
size = [4.0, 0.4]
[[obstacles]]
kind = "box"
center = [7.0, 9.0]
size = [0.4, 4.4]
[[obstacles]]
kind = "box"
center = [11.0, 9.0]
size = [0.4, 4.4]
[start]
state = [2.0, 2.0, 0.0]
[goal]
center = [9.0, 9.0, 0.0]
tolerance = [0.5, 0.5, inf]
"""


SAMPLING_PLANNERS = ("rrt", "rrt-backward", "birrt", "sst")

# An iteration budget far above what the seeded searches here take (a few hundred), and
# no wall-clock limit: the verdicts do not depend on the machine's speed.
WORK = Budget(math.inf, iterations=20_000)


@pytest.fixture(scope="module")
def small_di():
    return scenarios.load_text(SMALL_DI)


def _problem(sc):
    return PlanningProblem.from_scenario(sc)


def check_solution(sol, sc):
    """Replays to the same states, ends in the goal, every motion free, cost = duration."""
    assert sol.status == SOLVED, sol.message
    again = replay(sc.system, sol.states[0], sol.actions, sol.durations)
    np.testing.assert_allclose(again, sol.states, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(sol.states[0], sc.start)
    assert sc.goal.contains(sol.states[-1])
    assert sol.cost == pytest.approx(sol.duration)
    assert (sol.durations > 0).all()
    lo, hi = sc.system.action_lower, sc.system.action_upper
    assert (sol.actions >= lo - 1e-9).all() and (sol.actions <= hi + 1e-9).all()
    model = _problem(sc).model
    for x, u, d in zip(sol.states[:-1], sol.actions, sol.durations, strict=True):
        assert model.propagate(x[None], u, float(d)).valid[0]
    s = sol.stats
    assert s.nodes >= 1 and s.iterations >= 1 and s.collision_checks > 0
    assert s.time_to_first is not None and s.time_to_first <= s.time
    assert s.cost_history and s.cost_history[-1][1] == pytest.approx(sol.cost)


# --- nearest neighbours ----------------------------------------------------------------


@pytest.mark.parametrize("angles", [(), (2,)])
def test_nearest_equals_brute_force(angles):
    rng = np.random.default_rng(1)
    metric = WeightedEuclidean(4, np.array([1.0, 0.5, 1.7, 0.8]), angles)
    nn = NearestNeighbors(metric, 4)
    pts = []
    for _ in range(12):  # grow past several rebuilds of the k-d tree
        x = rng.uniform(-5, 5, size=(rng.integers(1, 200), 4))
        if angles:
            x[:, 2] = rng.uniform(-math.pi, math.pi, len(x))
        nn.add(x)
        pts.append(x)
        allp = np.concatenate(pts)
        q = rng.uniform(-6, 6, size=(20, 4))
        idx, d = nn.nearest(q)
        for i in range(len(q)):
            brute = metric(allp, q[i])
            assert d[i] == pytest.approx(brute.min(), abs=1e-12)
            assert idx[i] == int(np.argmin(brute))
        r = 2.0
        np.testing.assert_array_equal(nn.within(q[0], r), np.flatnonzero(metric(allp, q[0]) <= r))


def test_nearest_skips_removed_points_and_matches_brute_force():
    rng = np.random.default_rng(2)
    metric = WeightedEuclidean(3, np.ones(3), (2,))
    nn = NearestNeighbors(metric, 3)
    x = rng.uniform(-3, 3, size=(1500, 3))
    nn.add(x)
    dead = rng.choice(1500, 700, replace=False)
    nn.remove(dead)
    alive = np.setdiff1d(np.arange(1500), dead)
    assert len(nn) == len(alive)
    q = rng.uniform(-3, 3, size=(50, 3))
    idx, _ = nn.nearest(q)
    for i in range(len(q)):
        assert idx[i] == alive[np.argmin(metric(x[alive], q[i]))]
    np.testing.assert_array_equal(nn.within(q[0], 1.0), alive[metric(x[alive], q[0]) <= 1.0])


def test_nearest_brute_force_for_a_plain_callable_metric():
    rng = np.random.default_rng(3)
    metric = lambda a, b: np.abs(a - b).sum(axis=-1)  # noqa: E731
    nn = NearestNeighbors(metric, 2)
    x = rng.uniform(0, 1, size=(300, 2))
    nn.add(x)
    q = rng.uniform(0, 1, size=(10, 2))
    idx, d = nn.nearest(q)
    for i in range(10):
        assert idx[i] == np.argmin(metric(x, q[i])) and d[i] == metric(x, q[i]).min()


def test_nearest_under_the_dubins_metric_is_brute_force():
    sys_ = systems.make("dubins")
    metric = make_metric("dubins", sys_)
    rng = np.random.default_rng(6)
    nn = NearestNeighbors(metric, 3)
    x = sys_.sample_states(rng, 200, lower=-5, upper=5)
    nn.add(x)
    q = sys_.sample_states(rng, 5, lower=-5, upper=5)
    idx, d = nn.nearest(q)
    for i in range(5):
        brute = metric(x, q[i])  # from each vertex to the sample
        assert idx[i] == np.argmin(brute) and d[i] == pytest.approx(brute.min())


def test_default_metric_scales_angles_by_the_turning_radius():
    sys_ = systems.make("dubins")
    m = default_metric(sys_)
    a, b = np.array([0.0, 0.0, math.pi - 0.1]), np.array([0.0, 0.0, -math.pi + 0.1])
    assert m(a[None], b)[0] == pytest.approx(0.2 * min(sys_.turning_radius, 3.0))


def test_tree_paths_and_growth():
    tree = Tree(2, 1, capacity=2)
    tree.add(np.zeros(2), -1, np.zeros(1), 0.0, 0.0)
    for i in range(1, 10):
        tree.add(np.full(2, i), i - 1, np.array([i]), 0.5, 0.5 * i)
    np.testing.assert_array_equal(tree.path(9), np.arange(10))
    u, d = tree.edges_to(4)
    np.testing.assert_array_equal(u[:, 0], [1, 2, 3, 4])
    assert d.sum() == pytest.approx(tree.cost[4])


# --- sampling, integration, BVP --------------------------------------------------------


def test_sampler_stays_in_the_box_and_samples_the_goal(small_di):
    p = _problem(small_di)
    s = StateSampler(p, goal_bias=1.0)
    x = s.sample(np.random.default_rng(0), 500)
    assert small_di.goal.contains(x).all()
    s = StateSampler(p, goal_bias=0.0)
    x = s.sample(np.random.default_rng(0), 500)
    assert (x[:, :2] >= 0).all() and (x[:, 0] <= 8).all() and (np.abs(x[:, 2:]) <= 1.5).all()


def test_reverse_integration_undoes_the_step():
    rng = np.random.default_rng(4)
    for name in ("dubins", "double-integrator"):
        sys_ = systems.make(name)
        x = sys_.sample_states(rng, 16, lower=-3, upper=3)
        u = sys_.sample_actions(rng, 16)
        back = integrate(sys_, x, u, -0.7)
        fwd = sys_.step(back, u, 0.7)
        err = WeightedEuclidean(sys_.state_dim, None, sys_.angle_indices)(fwd, x)
        assert err.max() < 1e-8


def test_shooting_connect_reaches_the_target(small_di):
    p = _problem(small_di)
    rng = np.random.default_rng(5)
    x0 = p.start
    target = small_di.system.step(x0, np.array([0.8, 0.5]), 1.0)
    target = small_di.system.step(target, np.array([-0.5, 0.2]), 0.8)
    conn = ShootingConnect(pieces=2)(p, x0, target, rng)
    assert conn is not None
    end = replay(small_di.system, x0, conn.actions, conn.durations)[-1]
    assert default_metric(small_di.system)(end[None], target)[0] <= 1e-3
    np.testing.assert_allclose(end, conn.end)


# --- planners --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("scenario", "params"),
    [
        pytest.param("open-field", {}, marks=pytest.mark.slow),
        ("dubins-corridor", {}),
        ("dubins-corridor", {"extend": "best-of-ud", "duration": "random"}),
        ("small-di", {"duration": "fixed"}),
    ],
)
def test_forward_rrt_solutions_replay_into_the_goal(scenario, params, small_di):
    sc = small_di if scenario == "small-di" else scenarios.load(scenario)
    sol = RRT(**params).solve(_problem(sc), WORK, np.random.default_rng(0))
    check_solution(sol, sc)
    assert sol.message.startswith(f"{sc.name}: solved")


@pytest.mark.parametrize(
    "scenario", [pytest.param("open-field", marks=pytest.mark.slow), "small-di"]
)
def test_backward_rrt_solutions_replay_into_the_goal(scenario, small_di):
    sc = small_di if scenario == "small-di" else scenarios.load(scenario)
    sol = BackwardRRT().solve(_problem(sc), WORK, np.random.default_rng(1))
    check_solution(sol, sc)
    assert sol.stats.extra["bvp_attempts"] >= 1


@pytest.mark.parametrize(
    "scenario", [pytest.param("open-field", marks=pytest.mark.slow), "small-di"]
)
def test_bidirectional_rrt_solutions_replay_into_the_goal(scenario, small_di):
    sc = small_di if scenario == "small-di" else scenarios.load(scenario)
    sol = BidirectionalRRT().solve(_problem(sc), WORK, np.random.default_rng(2))
    check_solution(sol, sc)
    extra = sol.stats.extra
    assert extra["forward_nodes"] + extra["backward_nodes"] == sol.stats.nodes


def test_bidirectional_joins_the_trees_with_a_bvp(small_di):
    """Without goal samples the forward tree rarely enters the goal itself: the trees
    meet, and the bang-bang connection (durations not whole Δt) is part of the plan."""
    sol = BidirectionalRRT(goal_bias=0.0, connect_attempts=4).solve(
        _problem(small_di), WORK, np.random.default_rng(3)
    )
    check_solution(sol, small_di)
    assert sol.stats.extra["solution_via"] == "bvp"
    dt = _problem(small_di).model.dt
    assert not np.allclose(sol.durations / dt, np.round(sol.durations / dt))


def test_connect_hook_is_used(small_di):
    calls = []
    shooting = ShootingConnect(pieces=2)

    def connect(problem, a, b, rng):
        calls.append((a.copy(), b.copy()))
        return shooting(problem, a, b, rng)

    sol = BackwardRRT(connect=connect).solve(_problem(small_di), WORK, np.random.default_rng(1))
    check_solution(sol, small_di)
    assert calls and all(np.array_equal(a, small_di.start) for a, _ in calls)


@pytest.mark.parametrize("cls", [RRT, BackwardRRT, BidirectionalRRT])
def test_same_seed_same_solution(cls, small_di):
    sols = [
        cls().solve(_problem(small_di), Budget(math.inf, iterations=1500), np.random.default_rng(7))
        for _ in range(2)
    ]
    a, b = sols
    assert a.status == b.status
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.durations, b.durations)
    assert a.stats.iterations == b.stats.iterations and a.stats.nodes == b.stats.nodes


@pytest.mark.parametrize("name", SAMPLING_PLANNERS)
def test_enclosed_goal_ends_unsolved_within_the_budget(name):
    sc = scenarios.load_text(ENCLOSED)
    budget = Budget(math.inf, iterations=400)
    sol = make_planner(name).solve(_problem(sc), budget, np.random.default_rng(0))
    assert not sol.solved and sol.status == "budget-exhausted"
    assert sol.stats.iterations == 400  # the iteration budget stopped it, all of it spent
    assert sol.message.startswith("enclosed: no solution within the budget (iteration budget")
    assert sol.states.shape == (1, 3) and math.isinf(sol.cost)


def test_goal_in_collision_is_named():
    sc = scenarios.load_text(ENCLOSED)
    inside_wall = GoalRegion(np.array([9.0, 7.0, 0.0]), np.array([0.1, 0.1, np.inf]), (2,))
    p = PlanningProblem(_problem(sc).model, sc.start, inside_wall, name="walled")
    sol = RRT().solve(p, Budget(math.inf, iterations=300), np.random.default_rng(0))
    assert not sol.solved and "goal region may lie in collision" in sol.message


def test_start_in_goal_is_an_empty_trajectory(small_di):
    sc = scenarios.load_text(SMALL_DI.replace("[6.5, 1.5, 0.0, 0.0]", "[1.6, 1.5, 0.0, 0.0]"))
    for name in SAMPLING_PLANNERS:
        sol = make_planner(name).solve(_problem(sc), WORK, np.random.default_rng(0))
        assert sol.solved and sol.cost == 0.0 and len(sol.actions) == 0


def test_iteration_budget_is_kept(small_di):
    sol = RRT(batch=8).solve(
        _problem(small_di), Budget(math.inf, iterations=20), np.random.default_rng(0)
    )
    assert sol.stats.iterations == 20 and "iteration budget of 20 spent" in sol.message


def test_anytime_rrt_keeps_the_cheapest(small_di):
    sc = small_di
    budget = Budget(math.inf, iterations=1500, anytime=True)
    sol = RRT().solve(_problem(sc), budget, np.random.default_rng(0))
    check_solution(sol, sc)
    costs = [c for _, c in sol.stats.cost_history]
    assert len(costs) >= 2 and costs == sorted(costs, reverse=True) and sol.cost == costs[-1]
    assert sol.stats.iterations == 1500  # anytime: the whole budget was used


def test_registry():
    assert {"rrt", "rrt-backward", "birrt", "sst"} <= set(planner_names())
    assert isinstance(make_planner("rrt", controls=3), RRT)
    with pytest.raises(UnknownNameError, match="known planners"):
        make_planner("no-such-planner")
    with pytest.raises(ConfigError, match="no parameter 'radius'"):
        make_planner("sst", radius=1.0)
    with pytest.raises(ConfigError, match="already registered"):
        register_planner("rrt", RRT)
    register_planner("rrt-test-alias", RRT)
    try:
        assert "rrt-test-alias" in planner_names()
    finally:
        PLANNERS.unregister("rrt-test-alias")


@pytest.mark.parametrize(
    "params",
    [{"extend": "nope"}, {"duration": "x"}, {"controls": 0}, {"goal_bias": 2.0}, {"dt": -1.0}],
)
def test_bad_parameters_are_one_line_errors(params):
    with pytest.raises(ConfigError):
        RRT(**params)
