"""EKF and UKF: the closed-form Kalman step, angles, dropouts, the registry, MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.angles import wrap_angle
from wf_mujoco.assembly import make_filter, run_rollout
from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.kalman import LinearKalman, discrete_matrices
from wf_mujoco.sensing.measurement import MeasurementModel
from wf_mujoco.sensing.noise import process_noise
from wf_mujoco.sensing.nonlinear import ExtendedKalman, UnscentedKalman, WheelOdometry
from wf_mujoco.sim.gap import GapRow
from wf_mujoco.sim.sensors import SensorSuite
from wf_mujoco.sim.world import TrueWorld

NONLINEAR = [ExtendedKalman, UnscentedKalman]


def linear_filter(kind: str, system, dt, sigma, q):
    """The filter ``kind`` on the double integrator with a position fix (gps_x, gps_y)."""
    if kind == "kalman":
        return LinearKalman(system, dt, {0: 0, 1: 1}, sigma, accel_sigma=q)
    _, G = discrete_matrices(2, dt)
    model = MeasurementModel(system, ["gps_x", "gps_y"])
    cls = ExtendedKalman if kind == "ekf" else UnscentedKalman
    return cls(system, dt, model, sigma, process_noise=G @ G.T * q**2)


@pytest.mark.parametrize("kind", ["kalman", "ekf", "ukf"])
def test_one_step_equals_the_hand_computed_kalman_update(kind):
    """On a linear problem every filter's predict + update is the Kalman step exactly."""
    system = systems.make("double-integrator", dim=2)
    dt, sigma, q = 0.1, 0.2, 0.5
    filt = linear_filter(kind, system, dt, sigma, q)
    x0 = np.array([1.0, 2.0, 0.5, -0.2])
    P0 = np.array(
        [[0.3, 0.05, 0.02, 0], [0.05, 0.2, 0, 0.01], [0.02, 0, 0.4, 0], [0, 0.01, 0, 0.1]]
    )
    filt.reset(x0[None], P0)
    u, z = np.array([0.3, -0.4]), np.array([1.2, 1.85])
    est = filt.update(u[None], z[None])[0]

    F, G = discrete_matrices(2, dt)
    H, R, Q = np.eye(2, 4), np.eye(2) * sigma**2, G @ G.T * q**2
    xp, Pp = F @ x0 + G @ u, F @ P0 @ F.T + Q
    K = Pp @ H.T @ np.linalg.inv(H @ Pp @ H.T + R)
    np.testing.assert_allclose(est, xp + K @ (z - H @ xp), atol=1e-9)
    np.testing.assert_allclose(filt.covariance[0], (np.eye(4) - K @ H) @ Pp, atol=1e-9)


def car_filter(cls, sigma=(0.1, 0.1, 0.05), **kw):
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    return cls(car, 0.1, model, np.array(sigma), **kw), car


@pytest.mark.parametrize("cls", NONLINEAR)
def test_heading_near_pi_does_not_blow_up(cls):
    """A heading of π − 0.02 read as −π + 0.03 is a 0.05 rad innovation, not 2π − 0.05."""
    filt, _ = car_filter(cls)
    filt.reset(np.array([[0.0, 0.0, np.pi - 0.02]]), np.diag([0.01, 0.01, 0.05**2]))
    est = filt.update(None, np.array([[0.0, 0.0, -np.pi + 0.03]]))[0]
    err = wrap_angle(est[2] - (np.pi - 0.02))
    assert 0.0 < err < 0.05
    assert abs(est[2]) > 3.0 and filt.covariance[0, 2, 2] < 0.05**2
    assert filt.nis[0] < 2.0


@pytest.mark.parametrize("cls", NONLINEAR)
def test_turning_through_pi_keeps_the_heading(cls):
    filt, car = car_filter(cls)
    rng = np.random.default_rng(0)
    x = np.array([0.0, 0.0, 2.8])
    filt.reset(x[None], np.diag([0.01, 0.01, 0.01]))
    u = np.array([1.0, 0.4])
    worst = 0.0
    for _ in range(40):  # θ sweeps from 2.8 through ±π to about −2.5
        x = car.step(x, u, 0.1)
        y = x + rng.normal(0, [0.1, 0.1, 0.05])
        y[2] = wrap_angle(y[2])
        est = filt.update(u[None], y[None])[0]
        assert -np.pi < est[2] <= np.pi
        worst = max(worst, abs(wrap_angle(est[2] - x[2])))
    assert x[2] < 0 and worst < 0.1


@pytest.mark.parametrize("cls", NONLINEAR)
def test_dropouts_update_with_the_readings_that_arrived(cls):
    filt, car = car_filter(cls)
    only_gps = cls(car, 0.1, MeasurementModel(car, ["gps_x", "gps_y"]), np.array([0.1, 0.1]))
    prior = np.array([[0.0, 0.0, 0.3]])
    for f in (filt, only_gps):
        f.reset(prior, np.eye(3) * 0.04)
    a = filt.update(np.array([[1.0, 0.2]]), np.array([[0.1, 0.05, np.nan]]))
    b = only_gps.update(np.array([[1.0, 0.2]]), np.array([[0.1, 0.05]]))
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert filt.nis_dof[0] == 2
    before = filt.covariance[0].trace()
    nothing = filt.update(np.array([[1.0, 0.2]]), np.full((1, 3), np.nan))[0]
    # the prediction alone: the EKF's is step(x̂, u), the UKF's the sigma points' mean
    tol = 1e-12 if cls is ExtendedKalman else 0.01
    np.testing.assert_allclose(nothing, car.step(a[0], [1.0, 0.2], 0.1), atol=tol)
    assert filt.covariance[0].trace() > before
    assert np.isnan(filt.nis[0]) and filt.nis_dof[0] == 0


def test_batched_worlds_are_independent():
    filt, _ = car_filter(ExtendedKalman)
    one, _ = car_filter(ExtendedKalman)
    rng = np.random.default_rng(3)
    x0, y, u = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.uniform(0, 1, (3, 2))
    batched = (filt.reset(x0), filt.update(u, y))[1]
    for b in range(3):
        one.reset(x0[b : b + 1])
        np.testing.assert_array_equal(one.update(u[b : b + 1], y[b : b + 1])[0], batched[b])


def test_wheel_odometry_turns_encoder_increments_into_wheel_speeds():
    odo = WheelOdometry([0, 1], 0.1, 0.0)
    odo.reset(1)
    assert odo.inputs(None, np.array([[1.0, 2.0, 9.9]])) is None
    got = odo.inputs(np.array([[5.0, 5.0]]), np.array([[1.3, 2.1, 9.9]]))
    np.testing.assert_allclose(got, [[3.0, 1.0]])
    dropped = odo.inputs(np.array([[5.0, 5.0]]), np.array([[np.nan, 2.2, 9.9]]))
    np.testing.assert_allclose(dropped, [[5.0, 1.0]])  # the command stands in
    later = odo.inputs(np.array([[5.0, 5.0]]), np.array([[1.7, 2.3, 9.9]]))
    np.testing.assert_allclose(later, [[2.0, 1.0]])  # over the two periods since 1.3


# ------------------------------------------------------------------ registry


def world(name="dubins-corridor", **suite):
    sensors = SensorSuite(**suite) if suite else None
    return TrueWorld(scenarios.load(name), sensors=sensors)


@pytest.mark.parametrize("name", ["ekf", "ukf", "particle"])
def test_missing_position_sensor_is_a_one_line_error_naming_the_fix(name):
    w = world(gps=False, compass=True, gyro=True)
    with pytest.raises(ConfigError) as info:
        make_filter(name, w)
    message = str(info.value)
    assert "\n" not in message and "gps" in message and "rangefinders" in message


def test_registry_uses_the_nominal_noise_and_every_predictable_reading():
    w = world(gps=True, compass=True, gyro=True, velocimeter=True, encoders=("wheel_rl",))
    filt = make_filter("ekf", w)
    assert filt.model.names == ("gps_x", "gps_y", "heading", "gyro_z", "vel_x", "vel_y")
    sigma = np.sqrt(np.diag(filt.R))
    np.testing.assert_allclose(sigma, np.maximum(w.nominal_noise.sigma[:6], 1e-3))
    chosen = make_filter("ukf", w, measurements=["gps_x", "gps_y"], sigma={"gps": 0.5})
    np.testing.assert_allclose(np.diag(chosen.R), 0.25)
    with pytest.raises(ConfigError, match="enc_wheel_rl"):
        make_filter("ekf", w, measurements=["enc_wheel_rl"])


def test_diff_drive_encoders_become_odometry():
    w = world("diff-drive-maze", encoders=("wheel_l", "wheel_r"))
    filt = make_filter("ekf", w)
    assert isinstance(filt.odometry, WheelOdometry)
    assert "enc_wheel_l" not in filt.model.names
    assert make_filter("ekf", w, odometry=False).odometry is None
    with pytest.raises(ConfigError, match="encoders"):
        make_filter("ekf", world("diff-drive-maze"), odometry=True)


def test_process_noise_from_a_measured_gap():
    car = systems.make("dubins")
    nan3 = (np.nan,) * 3
    rows = [
        GapRow("nominal", 1, (0.002, 0.0, 0.0), (0.004, 0.0, 0.0), nan3, 10),
        GapRow("nominal", 20, (0.1, 0.0, 0.0), (0.1, 0.0, 0.0), nan3, 10),
    ]
    Q = process_noise(car, rows)
    # mean of a 2-D error = σ √(π/2); of a 1-D one σ √(2/π)
    np.testing.assert_allclose(
        np.sqrt(np.diag(Q)), [0.002 / np.sqrt(np.pi / 2)] * 2 + [0.004 * np.sqrt(np.pi / 2)]
    )
    np.testing.assert_allclose(
        process_noise(car, {"position": 0.1, "theta": 0.2}), np.diag([0.01, 0.01, 0.04])
    )
    np.testing.assert_allclose(process_noise(car, [0.1, 0.2, 0.3]), np.diag([0.01, 0.04, 0.09]))
    w = world()
    filt = make_filter("ekf", w, gap=rows)
    np.testing.assert_allclose(filt.Q, Q)
    with pytest.raises(ConfigError, match="one of"):
        make_filter("ekf", w, gap=rows, process_sigma=[0.1, 0.1, 0.1])
    di = TrueWorld(scenarios.load("bug-trap"))
    vel = [GapRow("nominal", 1, (0.001,) * 3, nan3, (0.01, 0.0, 0.0), 10)]
    kf = make_filter("kalman", di, gap=vel)
    expected = 0.01 / np.sqrt(np.pi / 2) / di.control_period
    np.testing.assert_allclose(np.sqrt(kf.Q[2, 2]) / di.control_period, expected)


# ------------------------------------------------------------------ MuJoCo


ESTIMATION_BOUND = 0.02  # m, mean position error over a rollout (GPS σ = 0.02 m)


@pytest.mark.parametrize(
    ("scenario", "filt"),
    [
        ("dubins-corridor", "ekf"),
        pytest.param("dubins-corridor", "ukf", marks=pytest.mark.slow),
        pytest.param("diff-drive-maze", "ukf", marks=pytest.mark.slow),
    ],
)
def test_tracker_reaches_the_goal_on_estimated_states(scenario, filt):
    sc = scenarios.load(scenario)
    run = run_rollout(sc, plan="tracker", filter=filt)
    metrics = run.rollout.metrics(sc)
    assert run.rollout.status == "goal", run.rollout.reason
    assert metrics["estimation_error"] < ESTIMATION_BOUND
    assert np.isfinite(run.rollout.info["nees"])


def trailer_errors(encoders: tuple[str, ...]) -> np.ndarray:
    """Mean |error| per state component of a UKF on a MuJoCo trailer rig, after 1 s."""
    sc = scenarios.load("trailer-yard")
    suite = SensorSuite(gps=True, compass=True, encoders=encoders)
    w = TrueWorld(sc, sensors=suite, noise={"gps": 0.02, "compass": 0.01, "encoders": 0.01})
    filt = make_filter("ukf", w)
    filt.reset((sc.start + np.array([0, 0, 0, 0.1]))[None], np.eye(sc.system.state_dim) * 0.01)
    filt.update(None, w.observe()[None])
    u = np.array([0.8, 0.2])
    errors = []
    for _ in range(100):
        w.apply(u)
        e = filt.update(u[None], w.observe()[None])[0] - w.state()
        errors.append(np.abs(np.r_[e[:2], wrap_angle(e[2:])]))
    return np.mean(errors[20:], axis=0)


@pytest.mark.slow
def test_hitch_encoder_makes_the_trailer_observable():
    """The tractor's sensors never see the trailer; its hitch encoder does."""
    with_encoder, without = trailer_errors(("hitch_1",)), trailer_errors(())
    assert with_encoder.max() < 0.01  # measured: 3 mm, 3 mrad
    assert without[3] > 3 * with_encoder[3]  # measured: 57 mrad against 3
