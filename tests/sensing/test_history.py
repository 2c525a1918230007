"""The full-history I-state η_k (eq. (12)) with its full-information estimate, in MuJoCo.

Oracles: the Kalman filter (full information on a linear-Gaussian model is the Kalman
filter, mean and covariance), a dense least-squares solve of the same MAP problem, the
EKF's accuracy, and the cost of the true trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from wf_mujoco import scenarios, systems
from wf_mujoco.angles import wrap_angle
from wf_mujoco.assembly import make_filter, run_rollout
from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing import FullHistoryFilter
from wf_mujoco.sensing.history import DEFAULT_WINDOW, HistoryFilter
from wf_mujoco.sensing.kalman import LinearKalman, discrete_matrices
from wf_mujoco.sensing.measurement import MeasurementModel
from wf_mujoco.sensing.nonlinear import ExtendedKalman
from wf_mujoco.sim.world import TrueWorld

# ------------------------------------------------------------------ linear: the Kalman filter

DT, GPS_SIGMA = 0.1, 0.2


def linear_problem(rng):
    """A double integrator with GPS, a full-rank Q (Q⁻¹ is weighed), and its prior."""
    system = systems.make("double-integrator", dim=2)
    a = rng.normal(size=(4, 4)) * 0.05
    Q = a @ a.T + np.diag([1e-4, 1e-4, 1e-3, 1e-3])
    x0 = np.array([0.0, 0.0, 1.0, 0.5])
    P0 = np.diag([0.1, 0.1, 0.2, 0.2])
    return system, Q, x0, P0


@pytest.mark.parametrize("first_action", [False, True])
def test_full_information_and_moving_horizon_are_the_kalman_filter(first_action):
    """x̂_k and P_k at every step, with dropouts, for W = None (the whole history) and
    windows whose arrival cost is carried by the Kalman recursion."""
    rng = np.random.default_rng(0)
    system, Q, x0, P0 = linear_problem(rng)
    kf = LinearKalman(system, DT, {0: 0, 1: 1}, GPS_SIGMA)
    kf.Q = Q  # matched noise: the filter's Q is the simulation's
    model = MeasurementModel(system, ["gps_x", "gps_y"])
    windows = (None, 1, 5)
    hist = {
        w: HistoryFilter(system, DT, model, GPS_SIGMA, process_noise=Q, window=w) for w in windows
    }
    for f in (kf, *hist.values()):
        f.reset(x0[None], P0)
    F, G = discrete_matrices(2, DT)
    L = np.linalg.cholesky(Q)
    x = x0 + rng.normal(size=4) * np.sqrt(np.diag(P0))
    u = rng.normal(size=2) if first_action else None
    worst_mean = dict.fromkeys(windows, 0.0)
    worst_cov = dict.fromkeys(windows, 0.0)
    for k in range(120):
        if u is not None:
            x = F @ x + G @ u + L @ rng.normal(size=4)
        y = x[:2] + rng.normal(size=2) * GPS_SIGMA
        if k % 7 == 3:
            y[1] = np.nan
        if k % 11 == 5:
            y[:] = np.nan
        u2 = None if u is None else u[None]
        want = kf.update(u2, y[None])[0]
        for w, f in hist.items():
            got = f.update(u2, y[None])[0]
            worst_mean[w] = max(worst_mean[w], np.abs(got - want).max())
            worst_cov[w] = max(worst_cov[w], np.abs(f.covariance[0] - kf.covariance[0]).max())
            assert f.costs.shape[1] == 2  # one Gauss–Newton iteration is exact
        u = rng.normal(size=2)
    assert max(worst_mean.values()) < 1e-8, worst_mean  # measured: 2e-14
    assert max(worst_cov.values()) < 1e-8, worst_cov  # measured: 5e-15
    assert hist[None].window_start == 0 and hist[5].window_start == hist[5].stages - 5


# ------------------------------------------------------------------ a nonlinear car

CAR_DT = 0.05
CAR_Q_SIGMA = np.array([0.01, 0.01, 0.01])


def car_run(seed, filters, *, steps=100, sigma=(0.2, 0.2, 1.0), heading_sigma=1.5):
    """Simulate the Dubins car (process noise Q, GPS + a poor compass, the start heading
    known only to ±heading_sigma) and feed every filter; returns errors and truths."""
    car = systems.make("dubins")
    sigma = np.asarray(sigma)
    P0 = np.diag([0.5, 0.5, heading_sigma]) ** 2
    rng = np.random.default_rng(seed)
    x0 = np.zeros(3)
    x = x0 + rng.normal(size=3) * np.sqrt(np.diag(P0))
    for f in filters.values():
        f.reset(x0[None], P0)
    errors = {name: [] for name in filters}
    estimates = {name: [] for name in filters}
    truth, u = [], None
    for k in range(steps):
        y = x + rng.normal(size=3) * sigma
        y[2] = wrap_angle(y[2])
        truth.append(x)
        for name, f in filters.items():
            est = f.update(None if u is None else u[None], y[None])[0]
            e = est - x
            e[2] = wrap_angle(e[2])
            errors[name].append(e)
            estimates[name].append(est)
        u = np.array([1.0, 0.4 * np.sin(0.05 * k)])
        x = car.step(x, u, CAR_DT) + rng.normal(size=3) * CAR_Q_SIGMA
    return (
        {k: np.array(v) for k, v in errors.items()},
        {k: np.array(v) for k, v in estimates.items()},
        np.array(truth),
    )


def car_filters(**windows):
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    sigma, Q = np.array([0.2, 0.2, 1.0]), np.diag(CAR_Q_SIGMA**2)
    out = {"ekf": ExtendedKalman(car, CAR_DT, model, sigma, process_noise=Q)}
    for name, kw in windows.items():
        out[name] = HistoryFilter(car, CAR_DT, model, sigma, process_noise=Q, **kw)
    return out


def test_nonlinear_car_is_at_least_as_accurate_as_the_ekf():
    """A poor compass and an unknown start heading: full information re-linearises the
    whole trajectory where the EKF keeps the linearisations it made early on."""
    position, heading = {}, {}
    for seed in range(8):
        errors = car_run(seed, car_filters(history={}))[0]
        for name, e in errors.items():
            position.setdefault(name, []).append((e[:, :2] ** 2).sum(axis=1).mean())
            heading.setdefault(name, []).append((e[:, 2] ** 2).mean())
    pos = {name: float(np.sqrt(np.mean(v))) for name, v in position.items()}
    head = {name: float(np.sqrt(np.mean(v))) for name, v in heading.items()}
    # measured: 0.097 m and 0.233 rad against the EKF's 0.108 m and 0.289 rad (most seeds
    # tie; in one the EKF locks onto a wrong heading for a while, which the MAP undoes)
    assert pos["history"] <= 1.05 * pos["ekf"], pos
    assert head["history"] <= 1.05 * head["ekf"], head


def test_the_estimate_is_the_map_trajectory_of_the_whole_history():
    """Against a dense least-squares solve of the same problem, and the costs of the true
    and the EKF's trajectories (the MAP's is the smallest); GN never raises the cost."""
    filters = car_filters(history={"window": None})
    _, estimates, truth = car_run(1, filters, steps=40)
    f = filters["history"]
    assert np.all(np.diff(f.costs, axis=1) <= 1e-9 * f.costs[:, :1])
    map_cost = f.cost()[0]
    assert map_cost <= f.cost(truth[None])[0]
    assert map_cost <= f.cost(estimates["ekf"][None])[0]
    assert map_cost < f.costs[0, 0] or f.costs.shape[1] == 1

    # the same cost as whitened residuals, minimised densely by scipy
    car = systems.make("dubins")
    sigma = np.array([0.2, 0.2, 1.0])
    P0 = np.diag([0.5, 0.5, 1.5]) ** 2
    ys, us = f.observations[0], f.actions[0]

    def residuals(flat):
        x = flat.reshape(-1, 3)
        r = [(x[0] - 0.0) / np.sqrt(np.diag(P0))]
        d = x[1:] - car.step(x[:-1], us, CAR_DT)
        d[:, 2] = wrap_angle(d[:, 2])
        r.append((d / CAR_Q_SIGMA).ravel())
        z = x - ys
        z[:, 2] = wrap_angle(z[:, 2])
        r.append((z / sigma).ravel())
        return np.concatenate([np.ravel(a) for a in r])

    start = estimates["ekf"].ravel()
    dense = least_squares(residuals, start, method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12).x
    dense_cost = float(np.sum(residuals(dense) ** 2))
    # measured: costs 2e-9 apart (χ²), x̂_k 3e-6 apart: the default tol stops GN there
    assert map_cost == pytest.approx(dense_cost, abs=1e-6)
    np.testing.assert_allclose(f.trajectory[0, -1], dense.reshape(-1, 3)[-1], atol=1e-4)


def test_the_default_window_matches_full_information():
    errors = car_run(2, car_filters(full={"window": None}, mhe={}), steps=90)[0]
    assert DEFAULT_WINDOW < 90
    np.testing.assert_allclose(errors["mhe"], errors["full"], atol=2e-3)


# ------------------------------------------------------------------ the I-state itself


def test_storage_is_the_history_and_grows_linearly():
    """η_k holds every action and observation: 8 B (k p + (k−1) m) < 8 B k (m + p) bytes,
    whatever the window."""
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    f = HistoryFilter(car, CAR_DT, model, 0.1, obs_index=[0, 1, 2], window=3)
    B, m, p = 2, 2, 4  # y has a fourth column that the model does not use
    f.reset(np.zeros((B, 3)))
    rng = np.random.default_rng(0)
    ys, us, sizes = [], [], []
    u = None
    for k in range(1, 101):
        y = rng.normal(size=(B, p)) * 0.01
        y[0, 2] = np.nan
        f.update(u, y)
        ys.append(y)
        if u is not None:
            us.append(u)
        u = rng.uniform(0.0, 0.5, size=(B, m))
        assert f.stages == k
        assert f.storage_bytes == f.actions.nbytes + f.observations.nbytes
        assert f.storage_bytes == 8 * B * (k * p + (k - 1) * m) <= 8 * B * k * (m + p)
        sizes.append(f.storage_bytes)
    np.testing.assert_array_equal(f.observations, np.stack(ys, axis=1))
    np.testing.assert_array_equal(f.actions, np.stack(us, axis=1))
    assert np.all(np.diff(sizes) == 8 * B * (m + p))  # linear: the same bytes every stage
    assert f.trajectory.shape == (B, 3, 3) and f.window_start == 97
    # the arrays double: no more than twice (plus the first block) is allocated
    assert f._y.nbytes + f._u.nbytes <= 2 * f.storage_bytes + 8 * B * 16 * (m + p)


def test_dropped_readings_drop_their_rows():
    car = systems.make("dubins")
    exact = {"window": None, "iterations": 10, "tol": 1e-14}  # solved to convergence
    both = HistoryFilter(
        car, CAR_DT, MeasurementModel(car, ["gps_x", "gps_y", "heading"]), 0.1, **exact
    )
    gps = HistoryFilter(car, CAR_DT, MeasurementModel(car, ["gps_x", "gps_y"]), 0.1, **exact)
    prior = np.array([[0.0, 0.0, 0.3]])
    for f in (both, gps):
        f.reset(prior, np.eye(3) * 0.04)
    rng = np.random.default_rng(1)
    x, u = prior[0], None
    for _ in range(50):  # the compass never arrives: the same problem as GPS alone
        y = x[:2] + rng.normal(size=2) * 0.1
        a = both.update(u, np.r_[y, np.nan][None])
        b = gps.update(u, y[None])
        u = np.array([[1.0, 0.2]])
        x = car.step(x, u[0], CAR_DT)
    np.testing.assert_allclose(a, b, atol=1e-10)
    np.testing.assert_allclose(both.covariance, gps.covariance, atol=1e-12)
    assert both.nis_dof[0] == 2
    before = both.covariance[0].trace()
    nothing = both.update(u, np.full((1, 3), np.nan))[0]
    # no reading at k: x_k only meets its dynamics residual, so x̂_k = f_d(x̂_{k−1}, u)
    np.testing.assert_allclose(nothing, car.step(a[0], u[0], CAR_DT), atol=1e-9)
    assert both.covariance[0].trace() > before
    assert np.isnan(both.nis[0]) and both.nis_dof[0] == 0


def test_batched_worlds_are_independent():
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=(3, 3)) * 0.1
    ys = rng.normal(size=(30, 3, 3)) * 0.1
    ys[::4, 1, 2] = np.nan
    us = rng.uniform(0, 1, (30, 3, 2))
    batched = HistoryFilter(car, CAR_DT, model, 0.1, window=10)
    batched.reset(x0)
    out = np.array([batched.update(None if k == 0 else us[k], ys[k]) for k in range(30)])
    for b in range(3):
        one = HistoryFilter(car, CAR_DT, model, 0.1, window=10)
        one.reset(x0[b : b + 1])
        alone = [
            one.update(None if k == 0 else us[k, b : b + 1], ys[k, b : b + 1]) for k in range(30)
        ]
        np.testing.assert_allclose(np.array(alone)[:, 0], out[:, b], atol=1e-12)


# ------------------------------------------------------------------ registry and MuJoCo


def test_registry_shares_the_ekf_choices():
    w = TrueWorld(scenarios.load("dubins-corridor"))
    ekf, hist = make_filter("ekf", w), make_filter("history", w, window=7)
    assert isinstance(hist, FullHistoryFilter) and hist.name == "history"
    assert hist.model.names == ekf.model.names and hist.window == 7
    np.testing.assert_array_equal(hist.R, ekf.R)
    np.testing.assert_array_equal(hist.Q, ekf.Q)
    linear = make_filter("history", TrueWorld(scenarios.load("bug-trap")))
    assert linear.system.name == "double-integrator" and linear.window == DEFAULT_WINDOW
    with pytest.raises(ConfigError) as info:
        make_filter("history", w, horizon=3)
    assert "\n" not in str(info.value) and "history" in str(info.value)


def test_tracker_reaches_the_goal_through_the_history_istate():
    sc = scenarios.load("dubins-corridor")
    run = run_rollout(sc, plan="tracker", filter="history")
    assert run.rollout.status == "goal", run.rollout.reason
    assert run.rollout.metrics(sc)["estimation_error"] < 0.02  # measured: 5.9 mm
    assert np.isfinite(run.rollout.info["nees"])


def test_the_same_seed_gives_the_same_estimates():
    sc = scenarios.load("dubins-corridor")
    a, b = (run_rollout(sc, plan="tracker", filter="history", seed=4, horizon=1.5) for _ in "ab")
    assert a.rollout.steps == 30
    np.testing.assert_array_equal(a.rollout.estimates, b.rollout.estimates)


# ------------------------------------------------------------------ bad input


def one_line(call, match):
    with pytest.raises(ConfigError, match=match) as info:
        call()
    assert "\n" not in str(info.value)


def test_bad_input_is_a_one_line_error():
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    f = HistoryFilter(car, CAR_DT, model, 0.1)
    one_line(lambda: f.update(None, np.zeros((1, 3))), "reset")
    one_line(lambda: f.reset(np.array([[0.0, np.nan, 0.0]])), "NaN")
    one_line(lambda: f.reset(np.zeros((1, 4))), r"prior_mean must be \(B, 3\)")
    one_line(lambda: f.reset(np.zeros((1, 3)), np.eye(2)), "prior_cov must be")
    one_line(lambda: f.reset(np.zeros((1, 3)), -np.eye(3)), "positive definite")
    f.reset(np.zeros((2, 3)))
    one_line(lambda: f.update(None, np.zeros((2, 2))), "y must be")
    one_line(lambda: f.update(None, np.zeros((1, 3))), "y must be")
    f.update(None, np.zeros((2, 3)))
    one_line(lambda: f.update(None, np.zeros((2, 3))), "only the first update")
    one_line(lambda: f.update(np.zeros((2, 3)), np.zeros((2, 3))), "u_prev must be")
    one_line(lambda: f.update(np.full((2, 2), np.nan), np.zeros((2, 3))), "NaN")
    one_line(lambda: f.update(np.zeros((2, 2)), np.zeros((2, 4))), "y must be")
    one_line(lambda: HistoryFilter(car, CAR_DT, model, 0.1, window=0), "window")
    one_line(lambda: HistoryFilter(car, CAR_DT, model, 0.1, iterations=0), "iterations")
    one_line(lambda: HistoryFilter(car, CAR_DT, model, 0.0), "sigma")
    singular = np.diag([1e-4, 1e-4, 0.0])
    one_line(lambda: HistoryFilter(car, CAR_DT, model, 0.1, process_noise=singular), "definite")
    one_line(lambda: f.cost(np.zeros((2, 5, 3))), "trajectory must be")
