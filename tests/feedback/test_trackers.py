"""Baseline trackers: pure pursuit converges onto its path, PD maps to eq. (4)'s thrusters."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.assembly import make_plan, plan_names
from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.feedback import PDTracker, PurePursuit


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


CORNER = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])  # 2 m east, then 2 m north


def test_a_reading_just_behind_the_progress_keeps_it_instead_of_skipping_to_the_corner():
    # PD window: 4 lookahead + 1 = 3 m ahead of the progress s.
    plan = PDTracker(systems.make("double-integrator"), CORNER, kp=1.0, kd=1.8, lookahead=0.5)
    plan.reset(1)
    plan.desired_acceleration(np.array([[1.0, 0.0, 0.0, 0.0]]))
    assert plan.path.s[0] == pytest.approx(1.0)
    # A noisy position 2 cm behind s: the closest point of the piece [1, 4] m is s itself
    # (0.022 m away); the corner's leg passes 1.02 m away. Progress stays at 1 m, the
    # target is (1.5, 0), v* = 0.8 m/s east: a = (1.5 - 0.98, -0.01) + 1.8 (0.8, 0).
    a = plan.desired_acceleration(np.array([[0.98, 0.01, 0.0, 0.0]]))
    assert plan.path.s[0] == pytest.approx(1.0)
    np.testing.assert_allclose(a[0], [0.52 + 1.44, -0.01], atol=1e-9)
    # A reading ahead of s still advances it, onto its orthogonal projection.
    plan.desired_acceleration(np.array([[1.3, -0.02, 0.0, 0.0]]))
    assert plan.path.s[0] == pytest.approx(1.3)


def test_pure_pursuit_progress_does_not_skip_to_the_corner_either():
    dubins = systems.make("dubins")
    plan = PurePursuit(dubins, CORNER * 3.0, lookahead=1.5, speed=0.5)  # window 4.5 m
    plan.reset(1)
    plan.action(np.array([[3.0, 0.0, 0.0]]), 0.0)
    plan.action(np.array([[2.97, 0.02, 0.0]]), 0.05)  # 3 cm behind; the corner is 3 m on
    assert plan.path.s[0] == pytest.approx(3.0)


def _arc_length_of_closest_point(path: np.ndarray, p: np.ndarray) -> float:
    """Arc length of the point of ``path`` closest to ``p``, over the whole path."""
    best, s0, arc = np.inf, 0.0, 0.0
    for a, b in itertools.pairwise(path):
        d = b - a
        t = np.clip((p - a) @ d / (d @ d), 0.0, 1.0)
        dist = np.linalg.norm(p - (a + t * d))
        if dist < best:
            best, arc = dist, s0 + t * np.linalg.norm(d)
        s0 += np.linalg.norm(d)
    return arc


@pytest.mark.parametrize("name", ["double-integrator", "dubins"])
def test_noisy_positions_keep_the_progress_with_the_robot(name):
    """σ = 2 cm readings (the worlds' nominal GPS noise) along a path with a corner."""
    system = systems.make(name)
    path = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]])
    if name == "dubins":
        plan, x = PurePursuit(system, path, lookahead=1.5, speed=0.5), np.zeros((1, 3))
    else:
        plan, x = PDTracker(system, path), np.zeros((1, 4))
    rng = np.random.default_rng(0)
    plan.reset(1)
    lead = []
    for k in range(1200):
        eta = x + rng.normal(0.0, 0.02, x.shape)
        u = plan.action(eta, k * 0.05)
        lead.append(plan.path.s[0] - _arc_length_of_closest_point(path, x[0, :2]))
        x = system.step(x, u, 0.05)
    # The progress follows the true state's projection to within the noise, except that
    # where the robot cuts the corner a reading near the bisector may switch legs one
    # period early (about 0.5 m for the car). A projection that drops the segment under
    # a reading that falls behind the progress skips to the corner once it is within the
    # search window (3 m for PD, 4.5 m here for pure pursuit): 1.5 m or more ahead.
    assert max(lead) < 1.0
    assert np.median(np.abs(lead)) < 0.05
    assert np.linalg.norm(x[0, :2] - path[-1]) < 0.6


def test_registry_names_and_errors():
    assert {"tracker", "pure-pursuit", "pd", "open-loop"} <= set(plan_names())
    sc = scenarios.load("bug-trap")
    with pytest.raises(UnknownNameError, match="tracker"):
        make_plan("rrt-star", sc)
    with pytest.raises(ConfigError, match="needs wheeled, and 'double-integrator' has "):
        make_plan("pure-pursuit", sc)
    with pytest.raises(ConfigError, match="no parameter 'gain'; accepted parameters: kd, kp, "):
        make_plan("pd", sc, gain=3)
