"""The MuJoCo true world in the closed loop: events, seeds, latency, divergence."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.feedback import Plan
from wf_mujoco.sensing import PerfectState
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.world import TrueWorld


class Constant(Plan):
    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def action(self, eta, t):
        return np.tile(self.u, (len(eta), 1))


@pytest.mark.parametrize("name", ["bug-trap", "canyon-landing"])
def test_tracker_with_kalman_filter_reaches_the_goal_in_mujoco(name):
    sc = scenarios.load(name)
    world = TrueWorld(sc, seed=0)
    r = execute(world, make_plan("tracker", sc), make_filter("kalman", world))
    assert r.success, r.reason
    m = r.metrics(sc)
    assert m["estimation_error"] < 0.05  # GPS σ = 2 cm, filtered
    assert sc.in_goal(r.states[-1])


def test_reversing_into_the_wall_is_a_collision_from_mujoco_contacts():
    sc = scenarios.load("open-field")  # start (3, 3) facing +x: the x = 0 wall is behind
    r = execute(TrueWorld(sc), Constant([-1.0, 0.0]), PerfectState())
    assert r.status == "collision", r.reason
    # The chassis reaches back 0.2 m behind the axle: it touches near x = 0.2.
    assert 0.1 < r.states[-1, 0] < 0.4


def test_same_seed_same_rollout_and_samples_are_recorded():
    sc = scenarios.load("open-field")
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3", "initial_state_error=0.2"])
    plan = make_plan("tracker", sc)
    a = execute(TrueWorld(sc, mismatch=spec, seed=5), plan, PerfectState(), horizon=3)
    b = execute(TrueWorld(sc, mismatch=spec, seed=5), plan, PerfectState(), horizon=3)
    c = TrueWorld(sc, mismatch=spec, seed=6)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.observations, b.observations)
    w = TrueWorld(sc, mismatch=spec, seed=5)
    assert w.sample == TrueWorld(sc, mismatch=spec, seed=5).sample != c.sample
    assert 0.7 <= w.sample.get("mass_scale") <= 1.3
    assert not np.allclose(a.states[0], sc.start)  # the initial-state error acted


def test_control_latency_delays_the_action_by_whole_periods():
    sc = scenarios.load("bug-trap")
    push = Constant([1.0, 0.0])
    late = TrueWorld(sc, mismatch=MismatchSpec.parse(["control_latency=2"]))
    now = TrueWorld(sc)
    r_late = execute(late, push, PerfectState(), horizon=0.5)
    r_now = execute(now, push, PerfectState(), horizon=0.5)
    assert np.allclose(r_late.states[:3, 2], 0.0)  # at rest for two periods
    np.testing.assert_array_equal(r_late.states[2:], r_now.states[:-2])


def test_a_blown_up_simulation_is_a_diverged_rollout(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT where it warns
    sc = scenarios.load("canyon-landing")
    world = TrueWorld(sc)
    # A thrust 1e13 times the nominal, beyond any mismatch's range: set on the model itself.
    world.model.actuator_gainprm[:, 0] *= 1e13
    r = execute(world, Constant([0.0, 0.0, 1.0]), PerfectState())
    assert r.status == "diverged"
    assert "unstable" in r.reason or "non-finite" in r.reason


def test_observations_are_named_and_noisy():
    sc = scenarios.load("open-field")
    world = TrueWorld(sc, seed=1)
    y, x = world.observe(), world.state()
    names = world.observation_names
    assert names[:3] == ("gps_x", "gps_y", "heading")
    assert 0 < abs(y[0] - x[0]) < 0.1 and abs(y[2] - x[2]) < 0.05


def _with_model(tmp_path, xml: str):
    from wf_mujoco.scenarios import _library

    (tmp_path / "robot.xml").write_text(xml)
    text = (_library() / "open-field.toml").read_text()
    text = text.replace("[true_world]", '[true_world]\nmodel = "robot.xml"')
    path = tmp_path / "custom.toml"
    path.write_text(text)
    return scenarios.load(path)


def test_a_custom_mjcf_replaces_the_template(tmp_path):
    from wf_mujoco.resources import asset_xml

    xml = asset_xml("car").replace('model="car"', 'model="my-car"')
    assert 'model="my-car"' in xml
    sc = _with_model(tmp_path, xml)
    assert sc.true_world.model == str(tmp_path / "robot.xml")
    r = execute(TrueWorld(sc), Constant([1.0, 0.0]), PerfectState(), horizon=1.0)
    assert r.status == "timeout" and r.states[-1, 0] > 3.5


def test_an_invalid_mjcf_names_the_file_and_mujocos_message(tmp_path):
    from wf_mujoco.errors import ConfigError

    sc = _with_model(tmp_path, "<mujoco><worldbody><body name='base'></mujoco>")
    with pytest.raises(ConfigError, match=r"robot\.xml.*invalid MJCF") as info:
        TrueWorld(sc)
    assert "\n" not in str(info.value)
    sc = _with_model(tmp_path, "<mujoco><worldbody><body name='base'/></worldbody></mujoco>")
    with pytest.raises(ConfigError, match=r"give it the element names of assets/car\.xml"):
        TrueWorld(sc)


def test_a_missing_mjcf_file_is_a_scenario_error(tmp_path):
    from wf_mujoco.errors import ConfigError
    from wf_mujoco.scenarios import _library

    text = (_library() / "open-field.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[true_world]", '[true_world]\nmodel = "nope.xml"'))
    with pytest.raises(ConfigError, match="no MJCF file"):
        scenarios.load(path)
