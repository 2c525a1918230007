"""The Kalman filter against the closed-form predict/update step."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.kalman import LinearKalman, acceleration, discrete_matrices


def test_discrete_matrices_are_the_exact_double_integrator_step():
    di = systems.make("double-integrator", dim=2)
    F, G = discrete_matrices(2, 0.1)
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=4), rng.normal(size=2) * 0.5
    np.testing.assert_allclose(F @ x + G @ u, di.step(x, u, 0.1), atol=1e-12)


def test_lander_acceleration_matches_eq_4():
    lander = systems.make("lander")
    u = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    x = np.zeros((2, 4))
    np.testing.assert_allclose(acceleration(lander, u), lander.f(x, u)[:, 2:], atol=1e-12)


@pytest.mark.parametrize("name", ["double-integrator", "lander"])
def test_one_step_equals_the_hand_computed_kalman_step(name):
    system = systems.make(name)
    dt, sigma, q = 0.05, 0.2, 0.3
    kf = LinearKalman(system, dt, {0: 0, 1: 1}, sigma, accel_sigma=q)
    x0, P0 = np.array([1.0, 2.0, 0.5, -0.2]), np.diag([0.1, 0.2, 0.3, 0.4])
    kf.reset(x0[None], P0)
    u = np.array([[0.3, -0.4]]) if name == "double-integrator" else np.array([[1.0, 0, 1.0]])
    y = np.array([[1.1, 1.9]])
    est = kf.update(u, y)[0]

    F, G = discrete_matrices(2, dt)
    a = acceleration(system, u)[0]
    Q = G @ G.T * q**2
    H = np.eye(2, 4)
    R = np.eye(2) * sigma**2
    xp, Pp = F @ x0 + G @ a, F @ P0 @ F.T + Q
    K = Pp @ H.T @ np.linalg.inv(H @ Pp @ H.T + R)
    np.testing.assert_allclose(est, xp + K @ (y[0] - H @ xp), atol=1e-12)
    np.testing.assert_allclose(kf.covariance[0], (np.eye(4) - K @ H) @ Pp, atol=1e-12)


def test_dropout_updates_with_the_readings_that_arrived():
    system = systems.make("double-integrator")
    kf = LinearKalman(system, 0.1, {0: 0, 1: 1}, 0.1)
    kf.reset(np.zeros((2, 4)), np.eye(4))
    est = kf.update(np.zeros((2, 2)), np.array([[1.0, np.nan], [np.nan, np.nan]]))
    assert est[0, 0] > 0.5 and est[0, 1] == 0.0  # only x measured
    np.testing.assert_array_equal(est[1], 0.0)  # nothing arrived: the prediction


def test_batched_filters_are_independent():
    system = systems.make("double-integrator")
    one, two = (LinearKalman(system, 0.1, {0: 0, 1: 1}, 0.1) for _ in range(2))
    rng = np.random.default_rng(4)
    x0, y, u = rng.normal(size=(3, 4)), rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    batched = (one.reset(x0), one.update(u, y))[1]
    for b in range(3):
        two.reset(x0[b : b + 1])
        np.testing.assert_array_equal(two.update(u[b : b + 1], y[b : b + 1])[0], batched[b])


def test_nonlinear_system_is_refused_with_the_fix():
    with pytest.raises(ConfigError, match="EKF/UKF"):
        LinearKalman(systems.make("dubins"), 0.1, {0: 0}, 0.1)
