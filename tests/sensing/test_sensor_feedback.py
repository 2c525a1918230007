"""Sensor feedback (I = Y): readings placed as the state components they measure."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.assembly import make_filter, run_rollout
from wf_mujoco.errors import ConfigError
from wf_mujoco.evaluation.spec import load_suite, resolve_filter
from wf_mujoco.sensing.sensor_feedback import SensorFeedback
from wf_mujoco.sim.world import TrueWorld


def test_readings_replace_the_components_they_measure():
    car = systems.make("car-trailers")  # (x, y, θ0, θ1): the trailer is not sensed
    filt = SensorFeedback(car, ["gps_x", "gps_y", "heading", "gyro_z"])
    prior = np.array([[1.0, 2.0, 0.1, 0.2]])
    np.testing.assert_array_equal(filt.reset(prior), prior)
    eta = filt.update(None, np.array([[3.0, 4.0, 0.5, 9.0]]))
    np.testing.assert_array_equal(eta, [[3.0, 4.0, 0.5, 0.2]])
    eta = filt.update(np.zeros((1, 2)), np.array([[np.nan, 5.0, 0.6, 9.0]]))  # a dropout
    np.testing.assert_array_equal(eta, [[3.0, 5.0, 0.6, 0.2]])


def test_in_a_world_it_returns_the_noisy_readings():
    sc = scenarios.load("bug-trap")
    world = TrueWorld(sc, seed=1)
    filt = make_filter("sensor-feedback", world)
    world.reset()
    y = world.observe()
    filt.reset(sc.start[None])
    eta = filt.update(None, y[None])
    cols = [world.observation_names.index(n) for n in ("gps_x", "gps_y", "vel_x", "vel_y")]
    np.testing.assert_array_equal(eta[0], y[cols])
    assert not np.allclose(eta[0], world.state())  # the sensors are noisy


def test_no_useful_sensor_is_an_error():
    with pytest.raises(ConfigError, match="sensor feedback needs"):
        SensorFeedback(systems.make("dubins"), ["range_0", "range_1"])


def test_the_ispaces_suite_compares_information_states():
    spec = load_suite("ispaces")
    assert set(spec.filters) == {"perfect", "sensor-feedback", "estimate", "particle"}
    assert resolve_filter("estimate", systems.make("dubins")) == "ukf"
    assert resolve_filter("estimate", systems.make("lander")) == "kalman"


@pytest.mark.parametrize("name", ["bug-trap", "canyon-landing", "dubins-corridor"])
def test_the_tracker_on_raw_readings_reaches_the_goal_when_they_measure_the_state(name):
    """Section IV-A: when y measures the whole state (GPS and velocimeter for the puck and
    the lander, GPS and compass for the car), η = y is x up to the sensor noise, and the
    tracker that succeeds on x succeeds on y. At the nominal σ (2 cm, 2 cm/s, 0.01 rad)
    it used to collide: a reading that fell behind the tracker's progress made it skip
    to the next corner of its path and cut across the wall."""
    run = run_rollout(scenarios.load(name), plan="tracker", filter="sensor-feedback", seed=1)
    rollout = run.rollout
    assert rollout.status == "goal", rollout.reason
    error = np.abs(rollout.estimates - rollout.states)[1:-1]  # the last η is not filtered
    assert 0.005 < np.median(error[:, :2]) < 0.05  # η is the noisy reading, not x
