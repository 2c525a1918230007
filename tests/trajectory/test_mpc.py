"""Nonlinear MPC on f: the LQR oracle, trajopt's minimum time, soft obstacles, fallbacks,
MuJoCo closed loops and batched == one world."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.receding import HorizonCost
from wf_mujoco.sensing.base import PerfectState
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.model_world import ModelWorld
from wf_mujoco.sim.world import TrueWorld
from wf_mujoco.trajectory.mpc import NonlinearMPC, horizon_cost_casadi
from wf_mujoco.trajectory.trajopt import TrajectoryOptimizer

FREE_TOML = """
name = "mpc-free"
[system]
name = "double-integrator"
dim = 2
accel_max = {accel}
[robot]
shape = "disc"
radius = 0.3
[workspace]
bounds = [{lo}, {lo}, {hi}, {hi}]
[start]
state = [2.0, 5.0, 0.0, 0.0]
[goal]
center = [10.0, 5.0, 0.0, 0.0]
tolerance = [0.2, 0.2, 0.2, 0.2]
[true_world]
horizon = 30.0
"""


def free_double_integrator(accel: float = 1.0, lo: float = 0.0, hi: float = 20.0):
    text = FREE_TOML.format(accel=accel, lo=lo, hi=hi)
    return scenarios.load_text(text, origin="mpc-free.toml")


@pytest.mark.parametrize("name", ["open-field", "bug-trap", "canyon-landing"])
def test_casadi_cost_equals_the_numpy_cost(name):
    system = scenarios.load(name).system
    rng = np.random.default_rng(3)
    n, m, big_n = system.state_dim, system.action_dim, 7
    cost = HorizonCost(
        system,
        state_weight=rng.uniform(0.1, 2.0, n),
        action_weight=rng.uniform(0.1, 2.0, m),
        terminal_weight=rng.uniform(0.1, 9.0, n),
    )
    xs = rng.normal(0.0, 3.0, (big_n + 1, n))  # angles well beyond (−π, π]
    us = rng.normal(0.0, 1.0, (big_n, m))
    refs = rng.normal(0.0, 3.0, (big_n + 1, n))
    want = cost.total(xs, us, refs, 0.07)
    got = horizon_cost_casadi(cost, ca.DM(xs.T), ca.DM(us.T), ca.DM(refs.T), 0.07)
    np.testing.assert_allclose(float(got), want, rtol=1e-12)


def test_unconstrained_linear_mpc_is_finite_horizon_lqr():
    """Double integrator, bounds far away, goal regulation: the MPC's first action is
    −K_0 e_0 of the backward Riccati recursion on the exact discretisation (A, B) with
    stage weights Δt Q, Δt R / s², terminal Q_f (RK4 is exact for it)."""
    accel, dt, big_n = 100.0, 0.1, 20
    sc = free_double_integrator(accel=accel, lo=-1000.0, hi=1000.0)
    # R / s² = 0.1 per unit of acceleration: the gains stay moderate.
    plan = NonlinearMPC(
        sc, horizon=big_n, dt=dt, reference="goal", action_weight=0.1 * accel**2, tolerance=1e-10
    )
    cost = plan.cost
    eye = np.eye(2)
    a = np.block([[eye, dt * eye], [np.zeros((2, 2)), eye]])
    b = np.vstack([0.5 * dt**2 * eye, dt * eye])
    q, r = dt * np.diag(cost.q), dt * np.diag(cost.r / cost.u_scale**2)
    p = np.diag(cost.qf)
    for _ in range(big_n):
        k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        p = q + a.T @ p @ (a - b @ k)
    goal = sc.goal.center
    for x in ([2.0, 5.0, 0.0, 0.0], [9.0, 3.0, 1.5, -0.5], [12.0, 7.5, -2.0, 1.0]):
        x = np.asarray(x)
        plan.reset(1)
        u = plan.action(x[None], 0.0)[0]
        np.testing.assert_allclose(u, -k @ (x - goal), atol=1e-6)
        assert np.abs(u).max() < accel  # the bounds are not active
    assert plan.rollout_info(0)["fallbacks"] == 0


def test_closed_loop_time_is_close_to_the_minimum_time():
    """8 m from rest to rest (goal tolerance 0.2 m and 0.2 m/s): regulation with cheap
    control over a 3 s horizon saturates like bang-bang, so the time to the goal region is
    within 10 % of trajopt's minimum time to it (measured 1.01 × 5.40 s), and never
    below it but for trajopt's own discretisation."""
    sc = free_double_integrator()
    opt = TrajectoryOptimizer.from_scenario(sc, intervals=100)
    best = opt.solve(sc.start, sc.goal.center, tolerance=sc.goal.tolerance)
    assert best.success, best.status
    plan = NonlinearMPC(sc, horizon=60, dt=0.05, reference="goal", action_weight=0.001)
    rollout = execute(ModelWorld(sc), plan, PerfectState())
    assert rollout.success, rollout.reason
    ratio = rollout.times[-1] / best.duration
    assert 0.99 <= ratio <= 1.10, ratio
    assert rollout.info["plan_info"]["fallbacks"] == 0


def test_a_start_inside_the_margin_is_soft_and_reported():
    """The puck 0.33 m from the trap's outer wall (radius 0.3 + margin 0.05): a hard
    distance constraint at node 1 could not hold (it moves < 1 cm in 0.1 s)."""
    sc = scenarios.load("bug-trap")
    plan = NonlinearMPC(sc)
    x = np.array([5.67, 10.0, 0.0, 0.0])
    assert sc.is_free(x)
    u = plan.action(x[None], 0.0)[0]
    assert np.isfinite(u).all()
    info = plan.rollout_info(0)
    assert info["fallbacks"] == 0, info["statuses"]
    assert 0.01 < info["max_slack"] < 0.1  # metres inside the margin
    assert info["softened"] == 1
    deep = np.array([6.3, 10.0, 0.0, 0.0])  # inside the wall itself: still an action
    plan.reset(1)
    assert np.isfinite(plan.action(deep[None], 0.0)).all()
    assert plan.rollout_info(0)["max_slack"] > 0.3


def test_a_failed_solve_falls_back_and_is_counted():
    sc = scenarios.load("open-field")
    plan = NonlinearMPC(sc, max_iter=1)
    for k in range(2):
        u = plan.action(sc.start[None], 0.05 * k)[0]
        assert np.isfinite(u).all()
        assert (u >= sc.system.action_lower).all() and (u <= sc.system.action_upper).all()
    info = plan.rollout_info(0)
    assert info["fallbacks"] == 2
    assert info["statuses"] == ["Maximum_Iterations_Exceeded"] * 2


def test_the_fallback_is_the_last_good_plan_at_the_elapsed_time():
    sc = scenarios.load("open-field")
    plan = NonlinearMPC(sc)
    plan.action(sc.start[None], 0.0)
    good = plan._last[0]
    failing = dict(plan._warm_options, **{"ipopt.max_iter": 1})
    plan._warm = ca.nlpsol("failing", "ipopt", plan._nlp, failing)
    x = good.xs[:, 3]  # where the plan said it would be 0.3 s on
    u = plan.action(x[None], 0.25)[0]
    np.testing.assert_allclose(
        u, np.clip(good.us[:, 2], sc.system.action_lower, sc.system.action_upper)
    )
    info = plan.rollout_info(0)
    assert info["statuses"] == ["Solve_Succeeded", "Maximum_Iterations_Exceeded"]
    assert info["fallbacks"] == 1


def test_trailers_are_refused_and_parameters_checked():
    with pytest.raises(ConfigError, match="trailers"):
        NonlinearMPC(scenarios.load("trailer-yard"))
    sc = free_double_integrator()
    for bad in ({"soft_weight": 0.0}, {"margin": -0.1}, {"substeps": 0}, {"max_iter": 0}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            NonlinearMPC(sc, **bad)


def test_the_lander_is_relaxed_and_deterministic():
    sc = scenarios.load("canyon-landing")
    runs = [
        execute(ModelWorld(sc), NonlinearMPC(sc), PerfectState(), horizon=1.0) for _ in range(2)
    ]
    assert runs[0].info["plan_info"]["relaxed"] is True
    assert runs[0].info == runs[1].info
    np.testing.assert_array_equal(runs[0].actions, runs[1].actions)
    assert ((runs[0].actions >= 0.0) & (runs[0].actions <= 1.0)).all()


def test_mujoco_smoke():
    sc = scenarios.load("open-field")
    rollout = execute(TrueWorld(sc, seed=0), NonlinearMPC(sc), PerfectState(), horizon=0.5)
    info = rollout.info["plan_info"]
    assert info["solves"] == rollout.steps == 10
    assert info["fallbacks"] == 0
    assert info["status_counts"] == {"Solve_Succeeded": 10}
    assert info["iterations"] >= 10 and info["max_slack"] == 0.0
    assert "relaxed" not in info
    assert not any("time" in key for key in info)  # wall times stay out of the record


def test_batched_worlds_equal_one_world_each():
    sc = scenarios.load("bug-trap")
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3", "initial_state_error=0.1"])
    seeds = [11, 12, 13]
    horizon = 1.5
    alone = [
        execute(
            TrueWorld(sc, mismatch=spec, seed=s), NonlinearMPC(sc), PerfectState(), horizon=horizon
        )
        for s in seeds
    ]
    worlds = BatchedWorlds(sc, seeds, mismatch=spec, nthread=1)
    batched = execute_batch(worlds, NonlinearMPC(sc), PerfectState(), horizon=horizon)
    assert len({a.actions.tobytes() for a in alone}) == 3  # the worlds differ
    for a, b in zip(alone, batched, strict=True):
        assert (a.status, a.reason) == (b.status, b.reason)
        assert a.info["plan_info"] == b.info["plan_info"]
        for key in ("times", "states", "estimates", "actions"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["open-field", "bug-trap"])
def test_mujoco_reaches_the_goal(name):
    sc = scenarios.load(name)
    rollout = execute(TrueWorld(sc, seed=0), NonlinearMPC(sc), PerfectState())
    assert rollout.success, rollout.reason
    assert rollout.info["plan_info"]["fallbacks"] == 0


def test_a_car_at_rest_before_a_corner_it_cannot_turn_moves_on():
    """Regression: on open-field's last corner (sharper than this car turns), the warm
    start held the car at rest 3 m short of the goal until the horizon ran out; moving
    the reference on while it stands still brings it in."""
    car = systems.make("simple-car", phi_max=0.6 * 1.051, speed_min=-0.969, speed_max=0.969)
    sc = dataclasses.replace(
        scenarios.load("open-field"), system=car, start=np.array([23.5, 21.0, 0.68])
    )
    rollout = execute(ModelWorld(sc), NonlinearMPC(sc), PerfectState(), horizon=20.0)
    assert rollout.status == "goal", rollout.states[-1]
    assert rollout.info["plan_info"]["stalls"] >= 1
