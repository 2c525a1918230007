"""The discrete-time model (II.C): steps checked along the motion, budgets, solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import systems
from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.geometry import Box, CollisionChecker, DiscFootprint, GoalRegion, Workspace
from wf_mujoco.planning.base import (
    Budget,
    Clock,
    PlannerStats,
    PlanningProblem,
    Solution,
    replay,
)
from wf_mujoco.planning.model import DiscreteTimeModel


def thin_wall_model(resolution=0.05):
    # a 2 cm wall across the way: a 1 m step jumps it unless the motion is checked
    ws = Workspace((0.0, 0.0, 10.0, 10.0), [Box((5.0, 5.0), (0.02, 8.0))])
    sys_ = systems.make("dubins")
    checker = CollisionChecker(ws, DiscFootprint(0.1), (0, 1, 2))
    return DiscreteTimeModel(sys_, checker, dt=1.0, resolution=resolution)


def test_a_step_through_a_thin_wall_is_invalid_though_both_ends_are_free():
    model = thin_wall_model()
    x = np.array([[4.5, 5.0, 0.0]])
    step = model.propagate(x, model.actions[[1]])
    assert model.checker.is_free(x[0]) and model.checker.is_free(step.states[0])
    assert not step.valid[0]


def test_samples_are_resolution_apart_and_end_at_step():
    model = thin_wall_model(resolution=0.01)
    x = np.array([[1.0, 1.0, 0.3], [2.0, 8.0, -2.0]])
    step = model.successors(x)
    gaps = model.checker.displacement(step.samples[:, :-1], step.samples[:, 1:])
    assert gaps.max() <= 0.01 + 1e-12
    np.testing.assert_allclose(step.samples[:, -1], step.states)
    np.testing.assert_allclose(
        step.states, model.system.step(np.repeat(x, 3, 0), np.tile(model.actions, (2, 1)), 1.0)
    )


def test_car_arc_samples_lie_on_the_turning_circle():
    model = thin_wall_model()
    sys_ = model.system
    r = sys_.wheelbase / math.tan(sys_.phi_max)
    left = model.actions[np.argmax(model.actions[:, -1])]
    step = model.propagate(np.array([[1.0, 1.0, 0.0]]), left)
    centre = np.array([1.0, 1.0 + r])
    radii = np.linalg.norm(step.samples[0, :, :2] - centre, axis=1)
    np.testing.assert_allclose(radii, r, atol=1e-9)


def test_rk4_systems_are_sampled_too():
    ws = Workspace((-10.0, -10.0, 10.0, 10.0), [])
    sys_ = systems.make("double-integrator")
    model = DiscreteTimeModel(sys_, CollisionChecker(ws, DiscFootprint(0.2), (0, 1)), dt=0.5)
    x = np.zeros((1, sys_.state_dim))
    step = model.propagate(x, sys_.action_set[0])
    np.testing.assert_allclose(step.states, sys_.step(x, sys_.action_set[0], 0.5))
    assert step.valid[0]


def test_velocity_bounds_make_a_step_invalid():
    ws = Workspace((-100.0, -100.0, 100.0, 100.0), [])
    sys_ = systems.make("double-integrator", speed_max=2.0)
    model = DiscreteTimeModel(sys_, CollisionChecker(ws, DiscFootprint(0.2), (0, 1)), dt=0.5)
    x = np.zeros((1, sys_.state_dim))
    x[0, sys_.state_dim // 2] = sys_.state_upper[sys_.state_dim // 2] - 1e-3
    up = np.zeros(sys_.action_dim)
    up[0] = sys_.action_upper[0]
    assert not model.propagate(x, up).valid[0]


def test_bad_inputs_say_what_to_fix():
    model = thin_wall_model()
    with pytest.raises(ConfigError, match="dt"):
        DiscreteTimeModel(model.system, model.checker, dt=0.0)
    with pytest.raises(ConfigError, match="within the action bounds"):
        DiscreteTimeModel(model.system, model.checker, dt=1.0, actions=[[5.0, 0.0]])
    for bad in (-1, 0, math.nan, True):
        with pytest.raises(ConfigError, match=r"Budget\.time"):
            Budget(time=bad)
    goal = GoalRegion(np.array([8.0, 5.0, 0.0]), 0.5, (2,))
    with pytest.raises(InvalidStateError, match="in collision"):
        PlanningProblem(model, np.array([5.0, 5.0, 0.0]), goal)
    with pytest.raises(InvalidStateError, match="finite"):
        PlanningProblem(model, np.array([np.nan, 5.0, 0.0]), goal)


def test_budget_limits_and_which_one_stopped_the_search():
    clock = Clock(Budget(math.inf, iterations=100, nodes=50))
    assert not clock.expired(99, 49) and clock.limit_reached(99, 49) is None
    assert clock.limit_reached(100, 0) == "iterations" and clock.expired(100, 0)
    assert clock.limit_reached(0, 50) == "nodes"
    assert clock.spent(100, 50) == "iteration budget of 100 spent"  # iterations first
    assert clock.spent(0, 50) == "node budget of 50 spent"
    assert [clock.batch(64, k) for k in (0, 60, 99, 100)] == [64, 40, 1, 1]
    assert Clock(Budget(math.inf)).batch(64, 10**9) == 64  # no iteration limit
    timed = Clock(Budget(time=1e-9))  # wall-clock: spent by the time it is read
    assert timed.limit_reached() == "time" and timed.spent() == "time budget of 1e-09 s spent"


def test_replay_and_action_sequence():
    model = thin_wall_model()
    sys_ = model.system
    actions = model.actions[[0, 1, 2]]
    durations = np.array([0.5, 1.0, 0.25])
    states = replay(sys_, np.array([1.0, 1.0, 0.0]), actions, durations)
    sol = Solution("solved", states, actions, durations, 1.75, PlannerStats("test"))
    np.testing.assert_allclose(sol.resimulate(sys_), states)
    seq = sol.action_sequence(0.25)
    assert seq.shape == (7, sys_.action_dim) and sol.duration == 1.75
    with pytest.raises(ConfigError, match="whole multiples"):
        sol.action_sequence(0.3)
