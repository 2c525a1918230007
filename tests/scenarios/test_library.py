"""Contract tests over every built-in scenario."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios, systems

NAMES = scenarios.names()


def test_library_covers_every_system():
    assert len(NAMES) >= 7
    used = {scenarios.load(n).system.name for n in NAMES}
    assert used == set(systems.names())


@pytest.mark.parametrize("name", NAMES)
def test_scenario_is_consistent(name):
    sc = scenarios.load(name)
    n = sc.system.state_dim
    assert sc.name == name
    assert sc.start.shape == (n,) and np.isfinite(sc.start).all()
    assert bool(sc.is_free(sc.start))
    assert bool(sc.is_free(sc.goal.center))
    assert bool(sc.in_goal(sc.goal.center))
    assert not bool(sc.in_goal(sc.start)), "a scenario that starts in its goal is no problem"
    assert sc.description and sc.tags
    tw = sc.true_world
    assert tw.substeps * tw.physics_dt == pytest.approx(tw.control_period)


@pytest.mark.parametrize("name", NAMES)
def test_is_free_batched_equals_one_at_a_time(name):
    sc = scenarios.load(name)
    rng = np.random.default_rng(7)
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    states = np.tile(sc.start, (64, 1))
    ix, iy = sc.system.config_indices[:2]
    states[:, ix] = rng.uniform(xmin, xmax, 64)
    states[:, iy] = rng.uniform(ymin, ymax, 64)
    if sc.system.heading_index is not None:
        states[:, list(sc.system.angle_indices)] = rng.uniform(
            -np.pi, np.pi, (64, len(sc.system.angle_indices))
        )
    batched = sc.is_free(states)
    assert batched.shape == (64,) and batched.dtype == bool
    assert [bool(sc.is_free(s)) for s in states] == batched.tolist()
    assert 0 < batched.sum() < 64, "random states should hit both free space and obstacles"


@pytest.mark.parametrize("name", ["bug-trap", "dubins-corridor"])
def test_straight_line_to_goal_is_blocked(name):
    """The hard scenarios are hard: the straight segment from start to goal collides."""
    sc = scenarios.load(name)
    result = sc.checker.check_trajectory(np.stack([sc.start, sc.goal.center]), 0.05)
    assert not result.free


def test_parallel_parking_slot_is_short():
    """The slot is shorter than what a forward-only manoeuvre of radius R needs."""
    sc = scenarios.load("parallel-parking")
    car_a, car_b = sc.workspace.obstacles[:2]
    slot = car_b.bounds[0] - car_a.bounds[2]
    car_length = 4.4
    assert slot < 1.6 * car_length
    assert sc.system.turning_radius > 0.5 * slot


def test_names_by_tag():
    smoke = scenarios.names("smoke")
    assert smoke and set(smoke) <= set(NAMES)
    assert all("smoke" in scenarios.load(n).tags for n in smoke)


def test_load_by_path(tmp_path):
    text = (scenarios._library() / "open-field.toml").read_text()
    path = tmp_path / "copy.toml"
    path.write_text(text)
    a, b = scenarios.load(path), scenarios.load("open-field")
    np.testing.assert_array_equal(a.start, b.start)
    assert a.source == str(path)


def random_open_loop(sc, rng, periods=100):
    """Random actions from U_d (uniform in the bounds without one), each held 5 periods."""
    from wf_mujoco.feedback import OpenLoop, rest_action

    system = sc.system
    if system.action_set is not None:
        picks = system.action_set[rng.integers(len(system.action_set), size=periods // 5)]
    else:
        picks = rng.uniform(
            system.action_lower, system.action_upper, (periods // 5, system.action_dim)
        )
    actions = np.repeat(picks, 5, axis=0)
    return OpenLoop(actions, sc.true_world.control_period, final_action=rest_action(system))


@pytest.mark.parametrize("name", NAMES)
def test_seeded_rollouts_reproduce_and_respect_obstacles(name):
    """Same seed, same rollout on the model; a rollout never passes an obstacle unnoticed."""
    from wf_mujoco.sensing import PerfectState
    from wf_mujoco.sim.executor import execute
    from wf_mujoco.sim.model_world import ModelWorld

    sc = scenarios.load(name)
    runs = [
        execute(
            ModelWorld(sc),
            random_open_loop(sc, np.random.default_rng(s)),
            PerfectState(),
            horizon=5.0,
        )
        for s in (11, 11, 12)
    ]
    a, b, c = runs
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.actions[:3], c.actions[:3]) or len(a.actions) < 3
    assert a.states.shape[1] == sc.system.state_dim and np.isfinite(a.states).all()
    assert sc.is_free(a.states[:-1]).all()
    assert a.collided == (not sc.is_free(a.states[-1]))
