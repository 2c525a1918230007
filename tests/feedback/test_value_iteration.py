"""Value iteration on a grid (Section III-B): analytic oracles and the sparse sweep."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from wf_mujoco import systems
from wf_mujoco.feedback.value_iteration import (
    Grid,
    Outcome,
    ValueFunction,
    build_model,
    dijkstra_like,
    policy_iteration,
    value_iteration,
)
from wf_mujoco.planning.steering import dubins_length


class Box:
    """A goal region [lo, hi] in X (GoalRegion-like: ``.contains``)."""

    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def contains(self, x):
        return np.all((x >= self.lo) & (x <= self.hi), axis=1)


DI_ACTIONS = np.array([[-1.0], [0.0], [1.0]])


def min_time_double_integrator(q, v):
    """Bang-bang minimum time to (0, 0) for q̈ = u, |u| ≤ 1 (switching curve q = −v|v|/2)."""
    s = q + v * np.abs(v) / 2.0
    above = v + 2.0 * np.sqrt(np.maximum(q + v * v / 2.0, 0.0))
    below = -v + 2.0 * np.sqrt(np.maximum(-q + v * v / 2.0, 0.0))
    return np.where(s > 0, above, below)


def solve_di(points, method=value_iteration, **kw):
    system = systems.make("double-integrator", dim=1)
    grid = Grid([-2.0, -2.0], [2.0, 2.0], (points, points))
    h = grid.spacing[1]
    goal = Box([-2.01 * h] * 2, [2.01 * h] * 2)
    return method(system, grid, dt=h, actions=DI_ACTIONS, goal=goal, **kw), grid


def di_error(vf, grid):
    p = grid.points()
    exact = min_time_double_integrator(p[:, 0], p[:, 1])
    s = p[:, 0] + p[:, 1] * np.abs(p[:, 1]) / 2.0
    mask = (np.abs(s) > 0.3) & (exact < 2.5) & np.isfinite(vf.values)
    assert mask.sum() > 100
    return np.abs(vf.values[mask] - exact[mask])


def test_double_integrator_matches_bang_bang_time_and_refines():
    # Measured: max error 0.71 s (mean 0.26 s) at 41², 0.22 s (mean 0.067 s) at 81².
    coarse, fine = (di_error(*solve_di(n)) for n in (41, 81))
    assert coarse.max() < 0.8 and fine.max() < 0.3
    assert fine.max() < 0.5 * coarse.max() and fine.mean() < 0.5 * coarse.mean()


def test_policy_iteration_agrees_with_value_iteration():
    vi, _ = solve_di(41, tol=1e-12)
    pi, _ = solve_di(41, method=policy_iteration)
    assert pi.stats["converged"]
    np.testing.assert_array_equal(np.isfinite(vi.values), np.isfinite(pi.values))
    finite = np.isfinite(vi.values)
    np.testing.assert_allclose(pi.values[finite], vi.values[finite], atol=1e-8)


def test_dijkstra_like_agrees_within_interpolation_error():
    vi, grid = solve_di(41)
    dl, _ = solve_di(41, method=dijkstra_like)
    finite = np.isfinite(vi.values) & np.isfinite(dl.values)
    assert finite.sum() > 0.9 * np.isfinite(vi.values).sum()
    gap = np.abs(dl.values[finite] - vi.values[finite])
    # Measured on 41²: median gap 0.24 s, 95th percentile 0.52 s, max 0.81 s, the
    # Dijkstra-like G below VI's (it leaves out the dearer corners); against the
    # bang-bang time its mean error is 0.47 s, VI's 0.26 s (max 1.34 s vs 0.71 s).
    assert np.median(gap) < 0.35 and np.percentile(gap, 95) < 0.7
    assert np.all(dl.values[finite] <= vi.values[finite] + 0.1)
    assert di_error(dl, grid).mean() < 2.5 * di_error(vi, grid).mean()


# --------------------------------------------------------------------- Dubins


def test_dubins_length_oracle_itself():
    r = 2.0
    assert dubins_length((0, 0, 0), (3, 0, 0), r) == pytest.approx(3.0)
    assert dubins_length((0, 0, 0), (0, 2 * r, math.pi), r) == pytest.approx(math.pi * r)
    assert dubins_length((0, 0, 0), (r, r + 1, math.pi / 2), r) == pytest.approx(
        math.pi * r / 2 + 1
    )
    # A quarter turn right then straight: RS.
    assert dubins_length((0, 0, 0), (r, -r - 1, -math.pi / 2), r) == pytest.approx(
        math.pi * r / 2 + 1
    )


DUBINS_GOAL = (0.4, 0.3)  # half-widths of the goal box: position [m], heading [rad]


@pytest.fixture(scope="module")
def dubins_solution():
    system = systems.make("dubins", wheelbase=1.0, phi_max=0.6)
    # ±6 m leaves room for the turns (radius 1.46 m): leaving the grid costs ∞.
    grid = Grid.for_system(system, (61, 61, 36), lower=(-6, -6, None), upper=(6, 6, None))
    dtheta = grid.spacing[2]
    dt = dtheta * system.turning_radius  # a turn moves one θ cell per step
    p, h = DUBINS_GOAL
    goal = Box([-p, -p, -h], [p, p, h])
    return system, value_iteration(system, grid, dt=dt, goal=goal, tol=1e-6)


def region_dubins_length(start, radius):
    """Shortest Dubins length from ``start`` into the goal box: the least over its poses."""
    p, h = DUBINS_GOAL
    poses = itertools.product(np.linspace(-p, p, 5), np.linspace(-p, p, 5), np.linspace(-h, h, 5))
    return min(dubins_length(start, pose, radius) for pose in poses)


@pytest.mark.parametrize(
    "start", [(-3.0, 0.0, 0.0), (-2.5, 1.5, 0.0), (-2.0, -2.0, 1.0), (0.0, 2.5, math.pi / 2)]
)
def test_dubins_cost_to_go_matches_shortest_path_length(dubins_solution, start):
    """G* (time = length at unit speed) bracketed by exact Dubins lengths: no shorter than
    the shortest path into the goal box, no longer than the path to its centre pose, each
    up to the discretisation's slack (0.2 m, 10° cells, Δt 0.25 s: measured within 12 %)."""
    system, vf = dubins_solution
    assert vf.stats["converged"]
    r = system.turning_radius
    into_box = region_dubins_length(start, r)
    to_centre = dubins_length(start, (0.0, 0.0, 0.0), r)
    g = vf(np.array([start]))[0]
    assert 0.85 * into_box - 0.3 <= g <= 1.15 * to_centre + 0.3, (into_box, g, to_centre)


def test_dubins_policy_reaches_the_goal(dubins_solution):
    system, vf = dubins_solution
    plan = vf.policy()
    x = np.array([[-3.0, 0.5, 0.0], [-2.0, -2.0, 1.0]])
    p, h = DUBINS_GOAL
    goal = Box([-p, -p, -h], [p, p, h])
    reached = np.zeros(2, dtype=bool)
    for _ in range(80):
        u = plan.action(x, 0.0)
        assert u.shape == (2, 2)
        x = system.step(x, u, vf.dt)
        reached |= goal.contains(x)
    assert reached.all()


# ------------------------------------------------------- sweep vs interpolator


def _regular_grid_reference(grid, values, states):
    """G(states) by scipy's RegularGridInterpolator, periodic axes padded by one slice."""
    axes, table = grid.axes(), values.reshape(grid.shape)
    x = np.array(states, dtype=float)
    for d in np.flatnonzero(grid.periodic):
        period = grid.upper[d] - grid.lower[d]
        axes[d] = np.append(axes[d], grid.upper[d])
        table = np.concatenate([table, np.take(table, [0], axis=d)], axis=d)
        x[:, d] = grid.lower[d] + np.mod(x[:, d] - grid.lower[d], period)
    return RegularGridInterpolator(axes, table, method="linear")(x)


@pytest.mark.parametrize("name", ["double-integrator", "dubins"])
def test_sparse_sweep_equals_regular_grid_interpolator(name):
    rng = np.random.default_rng(3)
    if name == "dubins":
        system = systems.make("dubins")
        grid = Grid.for_system(system, (13, 11, 16), lower=(-3, -2, None), upper=(3, 2, None))
    else:
        system = systems.make("double-integrator", dim=1)
        grid = Grid([-2.0, -1.5], [2.0, 1.5], (17, 23))
    values = rng.uniform(0.0, 5.0, grid.size)
    model = build_model(system, grid, dt=0.37)
    sweep = model.q_values(values)
    points = grid.points()
    for a, u in enumerate(model.actions):
        x_next = system.step(points, np.broadcast_to(u, (grid.size, u.size)), 0.37)
        ok = np.isfinite(model.cost[a * grid.size : (a + 1) * grid.size])
        assert ok.sum() > grid.size // 3
        ref = model.dt + _regular_grid_reference(grid, values, x_next[ok])
        np.testing.assert_allclose(sweep[a, ok], ref, rtol=0, atol=1e-10)


def test_grid_weights_wrap_periodic_axes_and_flag_outside():
    grid = Grid([0.0, -math.pi], [1.0, math.pi], (3, 8), periodic=[False, True])
    states = np.array([[0.25, math.pi - 0.1], [0.5, -math.pi + 1e-3], [1.5, 0.0]])
    w, inside = grid.interpolation_matrix(states)
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0)
    assert inside.tolist() == [True, True, False]
    corners = set((w[0].indices % 8).tolist())
    assert corners == {7, 0}  # θ cell between the last point and the first (wrapped)
    assert math.isinf(grid.interpolate(np.zeros(grid.size), states)[2])


# ------------------------------------------------------------------ stochastic


def test_zero_noise_equals_deterministic_exactly():
    det, _ = solve_di(31)
    certain, _ = solve_di(31, noise=[Outcome(1.0)])
    split, _ = solve_di(31, noise=[Outcome(0.5), Outcome(0.5), Outcome(0.0, action_scale=0.3)])
    np.testing.assert_array_equal(det.values, certain.values)
    np.testing.assert_array_equal(det.values, split.values)


def test_slip_noise_raises_the_expected_cost_to_go():
    det, _ = solve_di(31)
    slip, _ = solve_di(31, noise=[Outcome(0.8), Outcome(0.2, action_scale=0.5)])
    both = np.isfinite(det.values) & np.isfinite(slip.values)
    # Measured: 103 of the 665 deterministic finite states stay finite under slip (the
    # half-strength outcome lands between velocity points, widening the support).
    assert both.sum() > 50
    assert np.mean(slip.values[both] - det.values[both]) > 0.01
    assert np.all(slip.values[both] >= det.values[both] - 0.05)


# ------------------------------------------------------------ result object


def test_save_load_round_trip_and_policy(tmp_path):
    vf, _ = solve_di(31)
    path = tmp_path / "vf.npz"
    vf.save(path)
    back = ValueFunction.load(path)
    assert back.system.name == "double-integrator" and back.system.params == vf.system.params
    np.testing.assert_array_equal(back.values, vf.values)
    assert back.dt == vf.dt and back.grid.shape == vf.grid.shape
    states = np.array([[1.0, 0.0], [-0.5, 0.8], [0.3, -0.2]])
    np.testing.assert_array_equal(back(states), vf(states))
    u = back.policy().action(states, 0.0)
    assert u.shape == (3, 1)
    assert u[0, 0] == -1.0  # at rest right of the origin: accelerate towards it
    for key in ("iterations", "residuals", "states", "actions", "matrix_bytes", "solve_time"):
        assert key in vf.stats


def test_quadratic_and_callable_costs_run():
    quad, _ = solve_di(21, stage_cost="quadratic")
    custom, _ = solve_di(21, stage_cost=lambda x, u, dt: np.full(x.shape[0], 2.0 * dt))
    timed, _ = solve_di(21)
    finite = np.isfinite(timed.values)
    np.testing.assert_allclose(custom.values[finite], 2.0 * timed.values[finite], atol=1e-6)
    assert np.isfinite(quad.values).sum() == finite.sum()


def test_value_iteration_plan_by_name_escapes_the_bug_trap_in_mujoco():
    """G* over (q, v) on the bug trap: its greedy plan (eq. (8)) reaches the goal in MuJoCo,
    sooner than the path tracker, which follows a shortest path at a cruise speed."""
    from wf_mujoco import scenarios
    from wf_mujoco.sim.run import run_rollout

    sc = scenarios.load("bug-trap")
    vi = run_rollout(sc, plan="value-iteration", filter="kalman").rollout
    tracked = run_rollout(sc, plan="tracker", filter="kalman").rollout
    assert vi.success, vi.reason
    assert vi.times[-1] < tracked.times[-1]
