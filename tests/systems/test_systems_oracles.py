"""Each system against an analytic answer: circles, parabolas, free fall, steady turns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco.systems import (
    CarTrailers,
    DifferentialDrive,
    DoubleIntegrator,
    DubinsCar,
    Lander,
    ReedsSheppCar,
    SimpleCar,
    wrap_angle,
)


def rollout(step, x0, u, dt, steps):
    xs = [np.asarray(x0, dtype=float)]
    for _ in range(steps):
        xs.append(step(xs[-1], u, dt))
    return np.array(xs)


# ------------------------------------------------------------------- simple car


@pytest.mark.parametrize(
    ("car", "u"),
    [
        (SimpleCar(wheelbase=2.0, phi_max=0.6), (0.8, 0.3)),
        (ReedsSheppCar(), (-1.0, -0.5)),
        (DubinsCar(wheelbase=0.5), (1.0, 0.2)),
    ],
)
@pytest.mark.parametrize("method", ["step", "step_rk4"])
def test_car_at_constant_steering_traces_its_circle(car, u, method):
    speed, steer = u
    radius = car.wheelbase / math.tan(steer)  # signed: > 0 turns left
    x0 = np.array([1.0, -2.0, 0.4])
    centre = x0[:2] + radius * np.array([-math.sin(x0[2]), math.cos(x0[2])])
    xs = rollout(getattr(car, method), x0, np.array(u), 0.1, 100)
    dist = np.linalg.norm(xs[:, :2] - centre, axis=-1)
    np.testing.assert_allclose(dist, abs(radius), atol=1e-8)
    t = 0.1 * np.arange(101)
    heading = wrap_angle(x0[2] + speed * t / radius)
    np.testing.assert_allclose(wrap_angle(xs[:, 2] - heading), 0.0, atol=1e-9)
    # the heading stays tangent to the circle: velocity ⟂ radius vector
    tangent = np.stack([np.cos(xs[:, 2]), np.sin(xs[:, 2])], -1)
    np.testing.assert_allclose(np.sum(tangent * (xs[:, :2] - centre), -1), 0.0, atol=1e-8)


def test_car_quarter_turn_lands_where_geometry_says():
    car = DubinsCar(wheelbase=1.0, phi_max=0.5)
    radius = 2.0
    steer = math.atan(car.wheelbase / radius)
    x = car.step([0.0, 0.0, 0.0], [1.0, steer], math.pi * radius / 2)
    np.testing.assert_allclose(x, [radius, radius, math.pi / 2], atol=1e-12)


def test_car_straight_and_stopped():
    car = ReedsSheppCar()
    back = car.step([1.0, 1.0, math.pi / 2], [-1.0, 0.0], 2.0)
    np.testing.assert_allclose(back, [1.0, -1.0, math.pi / 2], atol=1e-15)
    np.testing.assert_allclose(car.step([1.0, 1.0, 0.3], [0.0, 0.5], 2.0), [1.0, 1.0, 0.3])


def test_car_turning_radius_and_action_sets():
    car = SimpleCar(wheelbase=2.0, phi_max=0.4, speed_min=0.0, speed_max=2.0)
    assert car.turning_radius == pytest.approx(2.0 / math.tan(0.4))
    np.testing.assert_array_equal(car.action_set, [[2.0, -0.4], [2.0, 0.0], [2.0, 0.4]])
    np.testing.assert_array_equal(
        DubinsCar(phi_max=0.5).action_set, [[1.0, -0.5], [1.0, 0.0], [1.0, 0.5]]
    )
    rs = ReedsSheppCar(phi_max=0.5).action_set
    assert {tuple(a) for a in rs} == {(s, p) for s in (-1.0, 1.0) for p in (-0.5, 0.0, 0.5)}
    assert (DubinsCar().action_lower[0], DubinsCar().action_upper[0]) == (0.0, 1.0)


# --------------------------------------------------------------- differential drive


@pytest.mark.parametrize("method", ["step", "step_rk4"])
def test_diff_drive_equal_wheels_go_straight(method):
    robot = DifferentialDrive(wheel_radius=0.1, axle_length=0.4)
    omega, theta = 4.0, 0.7
    xs = rollout(getattr(robot, method), [0.5, 0.5, theta], [omega, omega], 0.25, 8)
    t = 0.25 * np.arange(9)
    speed = 0.1 * omega
    np.testing.assert_allclose(xs[:, 0], 0.5 + speed * t * math.cos(theta), atol=1e-12)
    np.testing.assert_allclose(xs[:, 1], 0.5 + speed * t * math.sin(theta), atol=1e-12)
    np.testing.assert_allclose(xs[:, 2], theta, atol=1e-12)


@pytest.mark.parametrize("method", ["step", "step_rk4"])
def test_diff_drive_opposite_wheels_spin_in_place(method):
    robot = DifferentialDrive(wheel_radius=0.1, axle_length=0.4)
    omega = 4.0
    xs = rollout(getattr(robot, method), [0.5, -0.5, 0.0], [-omega, omega], 0.1, 20)
    t = 0.1 * np.arange(21)
    np.testing.assert_allclose(xs[:, :2], [[0.5, -0.5]] * 21, atol=1e-12)
    rate = 2 * 0.1 * omega / 0.4
    np.testing.assert_allclose(wrap_angle(xs[:, 2] - rate * t), 0.0, atol=1e-10)
    v, w = robot.body_velocity([omega, -omega])
    assert (v, w) == (0.0, -rate)


def test_diff_drive_action_set():
    w = 6.0
    ud = {tuple(a) for a in DifferentialDrive(wheel_speed_max=w).action_set}
    assert ud == {(w, w), (-w, -w), (-w, w), (w, -w), (w / 2, w), (w, w / 2)}


# ------------------------------------------------------------- double integrator


@pytest.mark.parametrize("dim", [1, 3])
@pytest.mark.parametrize("method", ["step", "step_rk4"])
def test_double_integrator_follows_the_parabola(dim, method):
    system = DoubleIntegrator(dim=dim, accel_max=2.0)
    rng = np.random.default_rng(dim)
    q0, v0 = rng.normal(size=dim), rng.normal(size=dim)
    a = system.action_set[rng.integers(len(system.action_set))]
    xs = rollout(getattr(system, method), np.concatenate([q0, v0]), a, 0.3, 10)
    t = 0.3 * np.arange(11)[:, None]
    np.testing.assert_allclose(xs[:, :dim], q0 + v0 * t + 0.5 * a * t**2, atol=1e-12)
    np.testing.assert_allclose(xs[:, dim:], v0 + a * t, atol=1e-12)


def test_double_integrator_metadata():
    system = DoubleIntegrator(dim=3, speed_max=2.0)
    assert system.state_names == ("q1", "q2", "q3", "v1", "v2", "v3")
    assert system.config_indices == (0, 1, 2) and system.heading_index is None
    assert system.action_set.shape == (27, 3)
    np.testing.assert_array_equal(system.state_upper, [np.inf] * 3 + [2.0] * 3)


# ------------------------------------------------------------------------ lander


@pytest.mark.parametrize("method", ["step", "step_rk4"])
def test_lander_with_thrusters_off_falls_with_g(method):
    lander = Lander(gravity=1.62)
    x0 = np.array([3.0, 10.0, 0.5, 1.0])
    xs = rollout(getattr(lander, method), x0, [0.0, 0.0, 0.0], 0.5, 8)
    t = 0.5 * np.arange(9)
    np.testing.assert_allclose(xs[:, 0], 3.0 + 0.5 * t, atol=1e-12)
    np.testing.assert_allclose(xs[:, 1], 10.0 + 1.0 * t - 0.5 * 1.62 * t**2, atol=1e-12)
    np.testing.assert_allclose(xs[:, 3], 1.0 - 1.62 * t, atol=1e-12)


def test_lander_thrusters_follow_eq_4():
    lander = Lander(mass=2.0, thrust_left=1.0, thrust_right=0.5, thrust_up=5.0, gravity=1.6)
    xdot = lander.f([0.0, 0.0, 0.3, -0.2], lander.action_set)
    expect_a1 = (lander.action_set[:, 0] * 1.0 - lander.action_set[:, 1] * 0.5) / 2.0
    expect_a2 = lander.action_set[:, 2] * 5.0 / 2.0 - 1.6
    np.testing.assert_allclose(xdot[:, 2], expect_a1, atol=1e-15)
    np.testing.assert_allclose(xdot[:, 3], expect_a2, atol=1e-15)
    np.testing.assert_allclose(xdot[:, :2], [[0.3, -0.2]] * 8)
    assert {tuple(a) for a in lander.action_set} == {
        (a, b, c) for a in (0.0, 1.0) for b in (0.0, 1.0) for c in (0.0, 1.0)
    }


# ---------------------------------------------------------------------- trailers


def steady_turn(system: CarTrailers, steer: float, seconds: float) -> np.ndarray:
    x = np.zeros(system.state_dim)  # straight chain: all hitch angles 0
    return system.step(x, [1.0, steer], seconds, substeps=int(seconds / 0.05))


def test_one_trailer_hitch_angle_settles_in_a_constant_turn():
    system = CarTrailers(num_trailers=1, hitch_lengths=[1.0], wheelbase=1.0)
    steer = 0.5
    radius = 1.0 / math.tan(steer)
    x = steady_turn(system, steer, 40.0)
    # steady state: θ̇1 = θ̇0 ⇔ (1/d) sin β = 1/R
    np.testing.assert_allclose(system.hitch_angles(x), [math.asin(1.0 / radius)], atol=1e-7)
    # geometry: the trailer axle circles the same centre at radius sqrt(R² − d²)
    poses = system.body_poses(x)
    centre = x[:2] + radius * np.array([-math.sin(x[2]), math.cos(x[2])])
    dist = np.linalg.norm(poses[:, :2] - centre, axis=-1)
    np.testing.assert_allclose(dist, [radius, math.sqrt(radius**2 - 1.0)], atol=1e-6)


def test_two_trailers_settle_on_nested_circles():
    d1, d2 = 1.0, 0.8
    system = CarTrailers(num_trailers=2, hitch_lengths=[d1, d2])
    steer = 0.5
    radius = 1.0 / math.tan(steer)
    radius1 = math.sqrt(radius**2 - d1**2)  # radius of the first trailer's axle circle
    x = steady_turn(system, steer, 40.0)
    assert np.all(np.isfinite(x))
    want = [math.asin(d1 / radius), math.asin(d2 / radius1)]
    np.testing.assert_allclose(system.hitch_angles(x), want, atol=1e-6)
    poses = system.body_poses(x)
    centre = x[:2] + radius * np.array([-math.sin(x[2]), math.cos(x[2])])
    dist = np.linalg.norm(poses[:, :2] - centre, axis=-1)
    np.testing.assert_allclose(dist, [radius, radius1, math.sqrt(radius1**2 - d2**2)], atol=1e-6)


def test_trailer_geometry_and_straight_line():
    system = CarTrailers(num_trailers=2, hitch_lengths=[1.5, 0.5])
    x = np.array([[1.0, 2.0, 0.3, -0.2, 3.0]])
    poses = system.body_poses(x)
    assert poses.shape == (1, 3, 3)
    p1 = np.array([1.0, 2.0]) - 1.5 * np.array([math.cos(-0.2), math.sin(-0.2)])
    p2 = p1 - 0.5 * np.array([math.cos(3.0), math.sin(3.0)])
    np.testing.assert_allclose(poses[0, :, :2], [[1.0, 2.0], p1, p2])
    np.testing.assert_allclose(poses[0, :, 2], [0.3, -0.2, 3.0])
    np.testing.assert_allclose(system.hitch_angles(x), [[0.5, wrap_angle(-3.2)]])
    # a straight chain driven straight stays straight: the car moves, trailers follow
    straight = system.step([0.0, 0.0, 0.4, 0.4, 0.4], [1.0, 0.0], 2.0)
    np.testing.assert_allclose(straight, [2 * math.cos(0.4), 2 * math.sin(0.4), 0.4, 0.4, 0.4])
    assert system.state_names == ("x", "y", "theta0", "theta1", "theta2")
    assert system.angle_indices == (2, 3, 4) and system.config_indices == (0, 1, 2, 3, 4)
