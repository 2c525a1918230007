"""Stable Sparse RRT: solutions replay into the goal, anytime improvement, sparsity."""

from __future__ import annotations

import importlib.util
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.errors import ConfigError
from wf_mujoco.planning.base import Budget, PlanningProblem
from wf_mujoco.planning.sst import SST, _prune


def _load_rrt_tests():
    """The shared problem and solution checks of ``test_rrt.py`` (tests are not a package)."""
    path = Path(__file__).with_name("test_rrt.py")
    spec = importlib.util.spec_from_file_location("_planning_test_rrt", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_shared = _load_rrt_tests()
SMALL_DI, check_solution = _shared.SMALL_DI, _shared.check_solution


def _problem(sc):
    return PlanningProblem.from_scenario(sc)


# Iteration budgets and no wall-clock limit: the verdicts do not depend on the machine's speed.
WORK = Budget(math.inf, iterations=20_000)


@pytest.mark.parametrize(
    "scenario", [pytest.param("open-field", marks=pytest.mark.slow), "dubins-corridor", "small-di"]
)
def test_sst_solutions_replay_into_the_goal(scenario):
    sc = scenarios.load_text(SMALL_DI) if scenario == "small-di" else scenarios.load(scenario)
    sol = SST().solve(_problem(sc), WORK, np.random.default_rng(0))
    check_solution(sol, sc)
    extra = sol.stats.extra
    assert extra["active"] <= extra["witnesses"]  # one active representative per witness
    assert sol.stats.nodes == extra["created"] - extra["pruned"]


def test_sst_anytime_cost_never_increases():
    sc = scenarios.load("dubins-corridor")
    budget = Budget(math.inf, iterations=1500, anytime=True)
    sol = SST().solve(_problem(sc), budget, np.random.default_rng(1))
    check_solution(sol, sc)
    hist = sol.stats.cost_history
    costs = [c for _, c in hist]
    times = [t for t, _ in hist]
    assert len(costs) >= 2 and all(b < a for a, b in itertools.pairwise(costs))
    assert times == sorted(times) and times[0] == pytest.approx(sol.stats.time_to_first)
    assert sol.cost == pytest.approx(costs[-1]) and sol.cost <= costs[0]
    assert sol.stats.iterations == 1500  # anytime: the whole budget was used


def test_sst_same_seed_same_solution():
    sc = scenarios.load_text(SMALL_DI)
    a, b = (
        SST().solve(_problem(sc), Budget(math.inf, iterations=800), np.random.default_rng(5))
        for _ in range(2)
    )
    assert a.status == b.status and a.stats.nodes == b.stats.nodes
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)


def test_sst_keeps_the_tree_sparse():
    """Pruning keeps fewer vertices than an unpruned tree would (one per propagation)."""
    sc = scenarios.load_text(SMALL_DI)
    sol = SST(delta_s=0.6, delta_bn=1.2).solve(
        _problem(sc), Budget(math.inf, iterations=2000, anytime=True), np.random.default_rng(2)
    )
    extra = sol.stats.extra
    assert extra["pruned"] > 0 and sol.stats.nodes < extra["created"]
    assert extra["delta_s"] == 0.6 and extra["delta_bn"] == 1.2


def test_prune_removes_inactive_leaves_up_the_tree():
    parent = np.array([-1, 0, 1, 2, 1])
    alive = [True] * 5
    active = [True, False, False, False, True]
    children = [1, 2, 1, 0, 0]
    assert _prune(3, parent, alive, active, children) == 2  # 3 and then 2; 1 keeps child 4
    assert alive == [True, True, False, False, True] and children[1] == 1


@pytest.mark.parametrize("params", [{"delta_s": 0.0}, {"delta_bn": -1.0}, {"steps": 0}])
def test_sst_bad_parameters(params):
    with pytest.raises(ConfigError):
        SST(**params)
