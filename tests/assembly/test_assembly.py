"""The composition layer: plans and filters by name, their capability checks, plugins."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.assembly import (
    FILTERS,
    PLANS,
    check_filter,
    check_plan,
    make_filter,
    make_plan,
    plan_supports,
    resolve_filter,
    run_rollout,
)
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback import Plan
from wf_mujoco.sim import TrueWorld

# Plans whose construction is cheap enough to build for every scenario in a test.
CHEAP = ("tracker", "pure-pursuit", "pd", "open-loop", "replanning")


@pytest.mark.parametrize("scenario", scenarios.names())
def test_every_plan_either_builds_or_names_the_missing_capability(scenario):
    sc = scenarios.load(scenario)
    for name in PLANS.names():
        entry = PLANS.get(name)
        if entry.supports(sc.system.tags):
            check_plan(name, sc.system)
            if name in CHEAP:
                assert isinstance(make_plan(name, sc), Plan)
        else:
            with pytest.raises(ConfigError, match=f"plan '{name}' cannot drive") as info:
                make_plan(name, sc)
            assert all(req in str(info.value) for req in entry.missing(sc.system.tags))


def test_capabilities_are_read_from_tags_not_names():
    # A system that is not a built-in but carries the double integrator's tags is driven
    # by the same plans and filtered by the same filters.
    class Puck(systems.DoubleIntegrator):
        name = "test-puck"

    puck, di = Puck(), systems.make("double-integrator")
    assert puck.tags == di.tags
    for name in PLANS.names():
        assert plan_supports(name, puck) == plan_supports(name, di)
    for name in FILTERS.names():
        assert FILTERS.supports(name, puck.tags) == FILTERS.supports(name, di.tags)
    assert resolve_filter("auto", puck) == "kalman"
    assert resolve_filter("estimate", systems.make("dubins")) == "ukf"
    with pytest.raises(ConfigError, match="needs linear"):
        check_filter("kalman", systems.make("dubins"))


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    (tmp_path / "asmplug.py").write_text(
        textwrap.dedent(
            '''
            import numpy as np

            from wf_mujoco.assembly import make_plan
            from wf_mujoco.feedback import Plan
            from wf_mujoco.sensing import PerfectState


            class Braking(Plan):
                """Track the grid path, at a fraction of the PD tracker's speed."""

                requires = ("point-mass",)

                def __init__(self, scenario, *, fraction: float = 0.5):
                    self.inner = make_plan("pd", scenario, speed=0.8 * fraction)
                    self.reference = self.inner.reference

                def reset(self, batch=1):
                    self.inner.reset(batch)

                def action(self, eta, t):
                    return self.inner.action(eta, t)


            def oracle(world, *, delay: int = 0):
                """The true state (a filter factory)."""
                return PerfectState()


            def not_a_plan(scenario):
                return 42
            '''
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "asmplug"
    for reg, name in ((PLANS, "asmplug:Braking"), (FILTERS, "asmplug:oracle")):
        reg.unregister(name)
    PLANS.unregister("asmplug:not_a_plan")
    sys.modules.pop("asmplug", None)


def test_a_plugin_plan_and_filter_by_reference_run_a_rollout(plugin):
    sc = scenarios.load("bug-trap")
    run = run_rollout(
        sc,
        plan="asmplug:Braking",
        filter="asmplug:oracle",
        plan_params={"fraction": 1.0},
        horizon=3.0,
    )
    same = run_rollout(sc, plan="pd", plan_params={"speed": 0.8}, horizon=3.0)
    np.testing.assert_array_equal(run.rollout.states, same.rollout.states)
    with pytest.raises(
        ConfigError, match="has no parameter 'fractoin'; accepted parameters: fraction"
    ):
        make_plan("asmplug:Braking", sc, fractoin=1.0)
    with pytest.raises(ConfigError, match="cannot drive 'simple-car': it needs point-mass"):
        make_plan("asmplug:Braking", scenarios.load("open-field"))
    with pytest.raises(ConfigError, match=r"returned int, not a wf_mujoco\.feedback\.Plan"):
        make_plan("asmplug:not_a_plan", sc)
    world = TrueWorld(sc, seed=0)
    with pytest.raises(ConfigError, match="filter 'asmplug:oracle' has no parameter 'lag'"):
        make_filter("asmplug:oracle", world, lag=1)


def test_a_scenario_file_names_a_plugin_system_by_reference(tmp_path, monkeypatch):
    (tmp_path / "sysplug.py").write_text(
        textwrap.dedent(
            '''
            from wf_mujoco.systems import DoubleIntegrator


            class Hovercraft(DoubleIntegrator):
                """A puck by another name: the double integrator's tags and MuJoCo robot."""

                name = "hovercraft"
            '''
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    text = (Path(scenarios.__file__).parent / "library" / "bug-trap.toml").read_text()
    text = text.replace('name = "double-integrator"', 'name = "sysplug:Hovercraft"')
    (tmp_path / "hover.toml").write_text(text)
    try:
        sc = scenarios.load(tmp_path / "hover.toml")
        assert sc.system.name == "hovercraft" and "linear" in sc.system.tags
        run = run_rollout(sc, plan="tracker", filter="kalman", horizon=2.0)
        reference = run_rollout(scenarios.load("bug-trap"), filter="kalman", horizon=2.0)
        np.testing.assert_array_equal(run.rollout.states, reference.rollout.states)
        bad = text.replace("sysplug:Hovercraft", "sysplug:Nope")
        (tmp_path / "bad.toml").write_text(bad)
        with pytest.raises(ConfigError, match="module 'sysplug' has no attribute 'Nope'"):
            scenarios.load(tmp_path / "bad.toml")
    finally:
        systems.registry.SYSTEMS.unregister("sysplug:Hovercraft")
        sys.modules.pop("sysplug", None)


def test_the_tracker_a_plan_picks_checks_its_own_parameters():
    car, puck = scenarios.load("open-field"), scenarios.load("bug-trap")
    with pytest.raises(ConfigError, match="'pure-pursuit' has no parameter 'kp'; accepted"):
        make_plan("tracker", car, kp=1.0)
    with pytest.raises(ConfigError, match=r"PurePursuit tracker of 'simple-car' has no .* 'kp'"):
        make_plan("replanning", car, kp=1.0)
    assert isinstance(make_plan("tracker", puck, kp=1.5), Plan)
