"""NEES and NIS: chi-square bounds, matched simulations (asserted), MuJoCo (reported)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.stats import NEES

from wf_mujoco import scenarios, systems
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.sensing.consistency import (
    ConsistencyRecorder,
    chi2_interval,
    consistency,
    is_consistent,
    nees,
    nis,
    run_filter,
    simulate_matched,
)
from wf_mujoco.sensing.measurement import MeasurementModel
from wf_mujoco.sensing.nonlinear import ExtendedKalman, UnscentedKalman
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.world import TrueWorld


def test_nees_equals_filterpy_and_wraps_angles():
    rng = np.random.default_rng(0)
    x, est = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    A = rng.normal(size=(20, 3, 3))
    P = A @ A.transpose(0, 2, 1) + np.eye(3)
    np.testing.assert_allclose(nees(x, est, P), NEES(x, est, P), rtol=1e-10)
    a, b = np.array([0.0, 0.0, np.pi - 0.1]), np.array([0.0, 0.0, -np.pi + 0.1])
    near_pi = nees(a, b, np.eye(3), angle_indices=[2])
    assert near_pi == pytest.approx(0.2**2)
    v, S = rng.normal(size=(5, 2)), np.eye(2) * 4.0
    np.testing.assert_allclose(nis(v, S), (v**2).sum(axis=1) / 4.0)


def test_chi2_interval_matches_the_tables():
    lo, hi = chi2_interval(1, 1)
    assert lo == pytest.approx(0.000982, abs=1e-6) and hi == pytest.approx(5.024, abs=1e-3)
    lo, hi = chi2_interval(100, 1)
    assert lo == pytest.approx(74.22, abs=0.01) and hi == pytest.approx(129.56, abs=0.01)
    # Bar-Shalom, Li & Kirubarajan (2001), §5.4: 50 runs of a 2-state filter, [1.5, 2.6]
    lo, hi = chi2_interval(2 * 50, 50)
    assert lo == pytest.approx(1.5, abs=0.02) and hi == pytest.approx(2.6, abs=0.02)


def test_consistency_accepts_chi_square_draws_and_rejects_scaled_ones():
    rng = np.random.default_rng(1)
    draws = rng.chisquare(3, size=(40, 200))
    good = consistency(draws, 3)
    assert good.consistent() and good.fraction_inside > 0.9
    assert good.mean_bounds[0] < good.mean < good.mean_bounds[1]
    assert not consistency(2.0 * draws, 3).consistent()
    assert not consistency(0.5 * draws, 3).consistent()
    dof = rng.integers(1, 4, size=(40, 200))  # a varying number of readings (NIS)
    assert consistency(rng.chisquare(dof), dof, statistic="NIS").consistent()


DT, RUNS, STEPS = 0.1, 40, 60
SIGMA = np.array([0.1, 0.1, 0.05])  # gps_x, gps_y [m], heading [rad]
Q = np.diag([0.02, 0.02, 0.01]) ** 2
P0 = np.diag([0.2, 0.2, 0.1]) ** 2


def matched_runs(cls, seed: int = 0):
    """RUNS runs of a Dubins car with gps + heading, the world being the filter's model."""
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    rng = np.random.default_rng(seed)
    mean0 = np.array([0.0, 0.0, np.pi - 0.05])  # the heading crosses ±π early on
    x0 = mean0 + rng.standard_normal((RUNS, 3)) @ np.sqrt(P0)
    t = np.arange(STEPS) * DT
    actions = np.stack([np.ones(STEPS), 0.4 * np.sin(0.5 * t)], -1)
    states, obs = simulate_matched(car, model, x0, actions, DT, Q, SIGMA, rng)
    filt = cls(car, DT, model, SIGMA, process_noise=Q)
    est, cov, nis_, dof = run_filter(filt, obs, actions, np.tile(mean0, (RUNS, 1)), P0)
    return states, est, cov, nis_, dof


@pytest.mark.parametrize("cls", [ExtendedKalman, UnscentedKalman])
def test_nees_and_nis_within_chi_square_bounds_on_a_matched_car(cls):
    states, est, cov, nis_, dof = matched_runs(cls)
    # runs × steps; the standard two-sided 95 % bounds on the average over the runs
    nees_report = consistency(nees(states, est, cov, [2]).T, 3)
    nis_report = consistency(nis_.T, dof.T, statistic="NIS")
    print(nees_report.summary(), nis_report.summary(), sep="\n")
    # measured (EKF and UKF alike): NEES mean 3.02, 95 % of steps inside; NIS 3.06, 97 %
    assert nees_report.fraction_inside >= 0.9 and nis_report.fraction_inside >= 0.9
    assert abs(nees_report.mean - 3) < 0.15 and abs(nis_report.mean - 3) < 0.15
    assert is_consistent(
        states.transpose(1, 0, 2),
        est.transpose(1, 0, 2),
        cov.transpose(1, 0, 2, 3),
        angle_indices=[2],
    )


def test_an_overconfident_filter_fails_the_test():
    car = systems.make("dubins")
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    rng = np.random.default_rng(4)
    x0 = rng.standard_normal((RUNS, 3)) @ np.sqrt(P0)
    actions = np.tile([1.0, 0.2], (STEPS, 1))
    states, obs = simulate_matched(car, model, x0, actions, DT, 25 * Q, SIGMA, rng)
    filt = ExtendedKalman(car, DT, model, SIGMA, process_noise=Q)  # assumes 1/25 of Q
    est, cov, *_ = run_filter(filt, obs, actions, np.zeros((RUNS, 3)), P0)
    assert not consistency(nees(states, est, cov, [2]).T, 3).consistent()


def test_mujoco_consistency_is_reported():
    """Against MuJoCo the model is not matched: NEES and NIS are reported, not asserted."""
    sc = scenarios.load("dubins-corridor")
    values, nis_values, dofs = [], [], []
    for seed in range(3):
        world = TrueWorld(sc, seed=seed)
        rec = ConsistencyRecorder(make_filter("ekf", world))
        run = execute(world, make_plan("tracker", sc), rec, horizon=8.0)
        est, cov, nis_, dof = rec.arrays()
        k = len(est)
        values.append(nees(run.states[:k], est[:, 0], cov[:, 0], [2]))
        nis_values.append(nis_[:, 0])
        dofs.append(dof[:, 0])
    k = min(map(len, values))
    nees_report = consistency(np.array([v[:k] for v in values]), 3)
    nis_report = consistency(
        np.array([v[:k] for v in nis_values]), np.array([d[:k] for d in dofs]), statistic="NIS"
    )
    print("dubins-corridor, EKF in MuJoCo:", nees_report.summary(), nis_report.summary(), sep="\n")
    assert np.isfinite(nees_report.mean) and np.isfinite(nis_report.mean)
    assert nis_report.mean_dof == pytest.approx(4.0, abs=0.1)  # gps_x, gps_y, heading, gyro_z
