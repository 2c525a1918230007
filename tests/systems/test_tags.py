"""Capabilities are read from tags, never from names: a plugin system that declares the
built-in car's tags is tracked, steered and connected like the built-in car, and a system
without the tag is refused with a message naming it."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.planning.base import PlanningProblem
from wf_mujoco.planning.rrt import ShootingConnect, default_connect
from wf_mujoco.sensing.kalman import LinearKalman
from wf_mujoco.systems.registry import SYSTEMS
from wf_mujoco.trajectory import Stanley, system_trajectory, time_scale
from wf_mujoco.trajectory.plans import speed_limits

CAR_TAGS = ("kinematic", "wheeled", "steered", "car")


class PluginCar(systems.SimpleCar):
    """A plugin car: the simple car's dynamics under another name, its own tags."""

    name = "test-car"
    tags = frozenset(CAR_TAGS)


class UntaggedCar(systems.SimpleCar):
    """The same dynamics, but it declares no steering: no tracker may assume one."""

    name = "test-untagged-car"
    tags = frozenset({"kinematic"})


OPEN = """
name = "open"
[system]
name = "{system}"
{params}
[robot]
shape = "disc"
radius = 0.3
[workspace]
bounds = [0.0, 0.0, 12.0, 12.0]
[start]
state = [2.0, 2.0, 0.0]
[goal]
center = [9.0, 9.0, 0.0]
tolerance = [0.5, 0.5, inf]
"""


@pytest.fixture
def plugin():
    SYSTEMS.register("test-car", PluginCar, tags=CAR_TAGS)
    try:
        yield "test-car"
    finally:
        SYSTEMS.unregister("test-car")


def _scenario(system: str, params: str = ""):
    return scenarios.load_text(OPEN.format(system=system, params=params))


def _path() -> np.ndarray:
    th = np.linspace(-np.pi / 2, 0.0, 30)
    arc = np.column_stack([6 + 3 * np.cos(th), 3 + 3 * np.sin(th)])
    return np.vstack([np.column_stack([np.linspace(0, 6, 20)[:-1], np.zeros(19)]), arc])


def test_plugin_car_carries_the_builtin_tags(plugin):
    car = systems.make(plugin)
    assert isinstance(car, PluginCar)
    assert car.tags == systems.make("simple-car").tags
    assert car.tags == frozenset(CAR_TAGS) | {"heading", "planar", "reverses"}
    assert plugin in systems.names("car")
    forward = systems.make(plugin, speed_min=0.0)
    assert forward.tags == systems.make("dubins").tags


@pytest.mark.parametrize(
    ("params", "builtin"),
    [("", "simple-car"), ("speed_min = 0.0", "dubins")],
    ids=["reeds-shepp", "dubins"],
)
def test_rrt_connects_a_plugin_car_like_the_builtin_car(plugin, params, builtin):
    """Reversing car → Reeds–Shepp steering; forward car at u_s ∈ [0, 1] → Dubins."""
    mine, theirs = _scenario(plugin, params), _scenario(builtin)
    assert mine.system.name == "test-car"
    connections = []
    for sc in (mine, theirs):
        connect = default_connect(sc.system)
        assert not isinstance(connect, ShootingConnect)
        problem = PlanningProblem.from_scenario(sc)
        target = np.array([5.0, 4.0, 1.2])
        connections.append(connect(problem, problem.start, target, np.random.default_rng(0)))
    a, b = connections
    assert a is not None and b is not None
    np.testing.assert_allclose(a.actions, b.actions, atol=1e-12)
    np.testing.assert_allclose(a.durations, b.durations, atol=1e-12)
    np.testing.assert_allclose(a.end, b.end, atol=1e-12)


def test_stanley_steers_a_plugin_car_like_the_builtin_car(plugin):
    mine, theirs = systems.make(plugin), systems.make("simple-car")
    eta = np.array([[0.5, 0.3, 0.1], [3.0, -0.4, -0.2]])
    actions = [Stanley(s, _path()).action(eta, 0.0) for s in (mine, theirs)]
    np.testing.assert_array_equal(*actions)


def test_the_lift_and_speed_limits_of_a_plugin_car_match_the_builtin_car(plugin):
    mine, theirs = systems.make(plugin), systems.make("simple-car")
    assert speed_limits(mine) == speed_limits(theirs)
    timed = time_scale(_path(), 0.8, 0.5)
    a, b = (system_trajectory(s, timed, 0.05) for s in (mine, theirs))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)


def test_a_car_without_the_tag_is_refused_naming_the_tag():
    untagged = UntaggedCar()
    assert "steered" not in untagged.tags
    with pytest.raises(ConfigError, match="'steered'"):
        Stanley(untagged, _path())
    with pytest.raises(ConfigError, match="'steered'"):
        system_trajectory(untagged, time_scale(_path(), 0.8, 0.5), 0.05)
    assert isinstance(default_connect(untagged), ShootingConnect)
    with pytest.raises(ConfigError, match="'steered'"):
        Stanley(systems.make("diff-drive"), _path())
    with pytest.raises(ConfigError, match="'linear'"):
        LinearKalman(systems.make("simple-car"), 0.1, {0: 0}, 0.1)
