"""Baseline trackers: pure pursuit converges onto its path, PD maps to eq. (4)'s thrusters."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.feedback import PDTracker, PurePursuit, make_plan, plan_names


@pytest.mark.parametrize("name", ["simple-car", "dubins", "diff-drive"])
def test_pure_pursuit_converges_onto_a_straight_path(name):
    system = systems.make(name)
    path = np.array([[0.0, 0.0], [40.0, 0.0]])
    plan = PurePursuit(system, path, lookahead=1.5, speed=0.5)
    x = np.array([[0.0, 1.0, 0.3]])  # 1 m off the line, heading away from it
    plan.reset(1)
    for k in range(600):
        x = system.step(x, plan.action(x, k * 0.05), 0.05)
    assert abs(x[0, 1]) < 0.02 and abs(x[0, 2]) < 0.02
    assert x[0, 0] > 5.0


def test_pd_drives_the_double_integrator_to_rest_at_the_goal():
    system = systems.make("double-integrator", accel_max=2.0)
    plan = PDTracker(system, np.array([[0.0, 0.0], [3.0, 4.0]]))
    x = np.zeros((1, 4))
    plan.reset(1)
    for k in range(800):
        x = system.step(x, plan.action(x, k * 0.05), 0.05)
    np.testing.assert_allclose(x[0], [3.0, 4.0, 0.0, 0.0], atol=0.05)


def test_lander_thrusters_follow_the_desired_acceleration():
    lander = systems.make("lander")
    plan = PDTracker(lander, np.array([[0.0, 0.0], [10.0, 0.0]]))
    eta = np.array([[0.0, 0.0, 0.0, 0.0], [20.0, 5.0, 0.0, 0.0]])
    u = plan.action(eta, 0.0)
    a = plan.desired_acceleration(eta)
    # Left pushes +x (eq. (4)): on when a_x > 0; up on when the lander must rise or hover.
    assert u[0].tolist() == [float(a[0, 0] > 0.5), 0.0, float(a[0, 1] + 1.62 > 1.5)]
    assert u[1, 1] == 1.0 and u[1, 2] == 0.0  # far right and above: right thruster, fall


def test_registry_names_and_errors():
    assert {"tracker", "pure-pursuit", "pd", "open-loop"} <= set(plan_names())
    sc = scenarios.load("bug-trap")
    with pytest.raises(UnknownNameError, match="tracker"):
        make_plan("rrt-star", sc)
    with pytest.raises(ConfigError, match="use plan 'pd'"):
        make_plan("pure-pursuit", sc)
    with pytest.raises(ConfigError, match="bad parameters"):
        make_plan("pd", sc, gain=3)
