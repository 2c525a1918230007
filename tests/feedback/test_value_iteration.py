"""Value iteration on a grid (Section III-B): analytic oracles and the sparse sweep."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from wf_mujoco import systems
from wf_mujoco.feedback._vi_stage import VALUE_DTYPES
from wf_mujoco.feedback.value_iteration import (
    Grid,
    Outcome,
    ValueFunction,
    build_model,
    dijkstra_like,
    policy_iteration,
    value_iteration,
)
from wf_mujoco.geometry import Box as GeoBox
from wf_mujoco.geometry import CollisionChecker, DiscFootprint, Workspace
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
    np.testing.assert_array_equal(np.isfinite(vi.values), np.isfinite(dl.values))
    finite = np.isfinite(vi.values)
    gap = np.abs(dl.values[finite] - vi.values[finite])
    # Measured on 41²: median gap 0.27 s, 95th percentile 0.53 s, max 0.81 s, the
    # Dijkstra-like G below VI's (it leaves out the dearer corners); against the
    # bang-bang time its mean error is 0.47 s, VI's 0.26 s. Both run on the same
    # reachable set, so they are finite at the same states.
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
    # Measured: 601 of the 769 deterministic finite states stay finite under slip (103 of
    # 665 under the strict rule, where any ∞ corner of the half-strength outcome, which
    # lands between velocity points, made the step ∞).
    assert both.sum() > 500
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
    from wf_mujoco.assembly import run_rollout

    sc = scenarios.load("bug-trap")
    vi = run_rollout(sc, plan="value-iteration", filter="kalman").rollout
    tracked = run_rollout(sc, plan="tracker", filter="kalman").rollout
    assert vi.success, vi.reason
    assert vi.times[-1] < tracked.times[-1]


# ------------------------------------------- fast paths against plain references


def _cell_reference(grid, x):
    """Lower corner and fraction of one state along each axis, in plain Python floats."""
    cells, fracs = [], []
    for d in range(grid.ndim):
        count = grid.shape[d]
        s = (float(x[d]) - float(grid.lower[d])) / float(grid.spacing[d])
        s = s % count if grid.periodic[d] else min(max(s, 0.0), count - 1.0)
        i = math.floor(s)
        f = s - i
        if grid.periodic[d]:
            i %= count
        elif i >= count - 1:
            i, f = count - 2, 1.0
        f = 0.0 if f < 1e-9 else 1.0 if f > 1.0 - 1e-9 else f
        cells.append(i)
        fracs.append(f)
    return cells, fracs


def _interpolation_reference(grid, states):
    """Dense weights ``(N, size)`` of eq. (10), one state and one corner at a time."""
    strides = [int(np.prod(grid.shape[d + 1 :])) for d in range(grid.ndim)]
    dense = np.zeros((len(states), grid.size))
    for s, x in enumerate(states):
        cells, fracs = _cell_reference(grid, x)
        for bits in itertools.product((0, 1), repeat=grid.ndim):
            w, index = 1.0, 0
            for d, bit in enumerate(bits):
                i = cells[d] + bit
                if grid.periodic[d]:
                    i %= grid.shape[d]
                index += i * strides[d]
                w *= fracs[d] if bit else 1.0 - fracs[d]
            if w > 0.0:
                dense[s, index] += w
    return dense


@pytest.mark.parametrize("on_planes", [False, True])
def test_interpolation_matrix_equals_a_corner_by_corner_loop(on_planes):
    grid = Grid([0.0, -1.0, -math.pi], [2.0, 1.0, math.pi], (5, 4, 8), [False, False, True])
    rng = np.random.default_rng(7)
    states = rng.uniform(grid.lower - 0.1, grid.upper + 0.1, (60, 3))
    if on_planes:  # θ exactly on grid planes (one corner on that axis), with the top face
        states[:, 2] = grid.axes()[2][rng.integers(0, 8, 60)]
        states[:5, 0] = grid.upper[0]
    w, _ = grid.interpolation_matrix(states)
    assert w.indices.dtype == np.int32 and w.indptr.dtype == np.int32
    np.testing.assert_array_equal(w.toarray(), _interpolation_reference(grid, states))


def _proper_reference(model):
    """The almost-sure reachability fixed point, recomputed from scratch every round by
    mat-vecs over the whole stacked matrix (the definition, spelt out)."""
    size, k = model.grid.size, model.n_actions
    mat = model.matrix.astype(float)
    valid = np.isfinite(model.cost)
    row_state = np.tile(np.arange(size), k)
    keep = np.ones(size, dtype=bool)
    while True:
        leaves = (mat @ (~keep).astype(float)) > 0.0
        allowed = valid & ~leaves & keep[row_state]
        sub, rows = mat[allowed], row_state[allowed]
        reached = model.goal.copy()
        while True:
            hit = (sub @ reached.astype(float)) > 0.0
            grown = reached.copy()
            grown[rows[hit]] = True
            if np.array_equal(grown, reached):
                break
            reached = grown
        if np.array_equal(reached, keep):
            return keep
        keep = reached


def _dubins_wall_model(dtype="float64"):
    """A Dubins car around a box, a goal box behind it (any heading)."""
    car = systems.make("dubins", wheelbase=1.0, phi_max=0.6)
    ws = Workspace((0.0, 0.0, 8.0, 6.0), (GeoBox((4.0, 2.0), (1.0, 4.0)),))
    checker = CollisionChecker(ws, DiscFootprint(0.3), (0, 1))
    grid = Grid.for_system(car, (33, 25, 16), lower=(0, 0, None), upper=(8, 6, None))
    dt = grid.spacing[2] * car.turning_radius
    goal = Box([6, 0.5, -3.2], [7.5, 2.0, 3.2])
    return build_model(car, grid, dt=dt, goal=goal, is_free=checker, dtype=dtype)


def _models():
    yield _dubins_wall_model()
    di = systems.make("double-integrator", dim=1)
    grid = Grid([-2.0, -2.0], [2.0, 2.0], (31, 31))
    goal = Box([-0.3] * 2, [0.3] * 2)
    yield build_model(di, grid, dt=grid.spacing[1], actions=DI_ACTIONS, goal=goal)
    slip = [Outcome(0.8), Outcome(0.2, action_scale=0.5)]
    yield build_model(di, grid, dt=grid.spacing[1], actions=DI_ACTIONS, goal=goal, noise=slip)


@pytest.mark.parametrize("model", list(_models()), ids=["dubins-wall", "di", "di-slip"])
def test_proper_states_equal_the_round_by_round_fixed_point(model):
    from wf_mujoco.feedback._vi_reach import proper_states

    proper, policy = proper_states(model)
    np.testing.assert_array_equal(proper, _proper_reference(model))
    size = model.grid.size
    states = np.flatnonzero(proper & ~model.goal)
    assert states.size > 50 and np.all(policy[states] >= 0) and np.all(policy[~proper] < 0)
    rows = policy[states] * size + states
    assert np.all(np.isfinite(model.cost[rows]))
    chosen = model.matrix[rows]
    assert np.all(proper[chosen.indices])  # every successor corner stays proper
    # Following the plan, every proper state reaches X_G with positive probability.
    reach = model.goal.copy()
    for _ in range(size):
        grown = reach.copy()
        grown[states[(chosen @ reach.astype(float)) > 0.0]] = True
        if np.array_equal(grown, reach):
            break
        reach = grown
    assert np.all(reach[proper])


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("dtype", VALUE_DTYPES)
def test_blocked_threaded_sweep_equals_the_plain_sweep(threads, dtype):
    from wf_mujoco.feedback._vi_reach import proper_states
    from wf_mujoco.feedback._vi_sweep import Sweeper

    model = _dubins_wall_model(dtype)
    proper, _ = proper_states(model)
    rng = np.random.default_rng(5)
    values = model.initial_values(proper).astype(dtype)
    inner = proper & ~model.goal
    values[inner] = rng.uniform(0.0, 9.0, int(inner.sum()))
    plain = model.q_values(values).min(axis=0)
    plain[~np.isfinite(values)] = np.inf
    plain[model.goal] = model.terminal[model.goal]
    out = np.empty_like(values)
    with Sweeper(model, threads, block=97) as sweeper:  # many blocks, ragged last one
        resid, changed, g_max = sweeper.sweep(values, out)
    # Rows sum from l(x, u) on instead of adding it last: equal up to rounding.
    np.testing.assert_array_equal(np.isfinite(out), np.isfinite(plain))
    np.testing.assert_allclose(out, plain, rtol=4 * np.finfo(dtype).eps, atol=0)
    finite = np.isfinite(values)
    assert resid == np.max(np.abs(out[finite] - values[finite])) and changed == 0
    assert g_max == (np.max(out[np.isfinite(out)]) if dtype == "float32" else 0.0)
    np.testing.assert_array_equal(model.backup(values, threads=threads), out)
    # States whose G becomes ∞ are counted, and left out of the residual.
    values[inner & (model.grid.points()[:, 0] < 3.0)] = np.inf
    with Sweeper(model, threads, block=97) as sweeper:
        resid, changed, _ = sweeper.sweep(values, out)
    became = np.isfinite(values) & ~np.isfinite(out)
    assert changed == int(became.sum()) > 0
    kept = np.isfinite(values) & np.isfinite(out)
    assert resid == np.max(np.abs(out[kept] - values[kept]))


def test_float32_sweeps_match_float64_within_rounding():
    system = systems.make("dubins", wheelbase=1.0, phi_max=0.6)
    grid = Grid.for_system(system, (41, 41, 24), lower=(-5, -5, None), upper=(5, 5, None))
    dt = grid.spacing[2] * system.turning_radius
    goal = Box([-0.4, -0.4, -0.3], [0.4, 0.4, 0.3])
    g64, g32 = (value_iteration(system, grid, dt=dt, goal=goal, dtype=d) for d in VALUE_DTYPES)
    assert g32.stats["converged"] and g32.stats["dtype"] == "float32"
    finite = np.isfinite(g64.values)
    np.testing.assert_array_equal(finite, np.isfinite(g32.values))
    # Measured: max |G32 − G64| = 4.5e-5 s on G up to 17.6 s (float32 rounding, ~1e-7
    # relative per sweep, and the float32 stop within 4 roundings of max G).
    np.testing.assert_allclose(g32.values[finite], g64.values[finite], rtol=0, atol=2e-4)


def test_float32_sparse_sweep_equals_regular_grid_interpolator_to_float32_rounding():
    system = systems.make("dubins")
    grid = Grid.for_system(system, (13, 11, 16), lower=(-3, -2, None), upper=(3, 2, None))
    values = np.random.default_rng(3).uniform(0.0, 5.0, grid.size)
    model = build_model(system, grid, dt=0.37, dtype="float32")
    assert model.matrix.dtype == np.float32 and model.cost.dtype == np.float32
    sweep = model.q_values(values)
    points = grid.points()
    for a, u in enumerate(model.actions):
        x_next = system.step(points, np.broadcast_to(u, (grid.size, u.size)), 0.37)
        ok = np.isfinite(model.cost[a * grid.size : (a + 1) * grid.size])
        ref = model.dt + _regular_grid_reference(grid, values, x_next[ok])
        np.testing.assert_allclose(sweep[a, ok], ref, rtol=0, atol=5e-6)


# ------------------------------------------------------- collisions along steps


def _thin_wall():
    """A Dubins car left of a 5 cm wall that spans the workspace between two columns of
    grid points (x = 5.1 m), the goal right of it."""
    system = systems.make("dubins", wheelbase=1.0, phi_max=0.5)
    ws = Workspace((0.0, 0.0, 10.0, 6.0), (GeoBox((5.1, 3.0), (0.05, 6.0)),))
    checker = CollisionChecker(ws, DiscFootprint(0.05), (0, 1))
    grid = Grid.for_system(system, (41, 25, 16), lower=(0, 0, None), upper=(10, 6, None))
    dt = grid.spacing[2] * system.turning_radius  # 0.72 m per step, 14 wall widths
    goal = Box([7.5, 2.5, -3.2], [8.5, 3.5, 3.2])
    return system, grid, dt, goal, checker


def test_a_step_through_a_thin_wall_costs_infinity():
    system, grid, dt, goal, checker = _thin_wall()
    start = np.array([[2.0, 3.0, 0.0]])
    ends_only = value_iteration(system, grid, dt=dt, goal=goal, is_free=checker)
    assert np.isfinite(ends_only(start)[0])  # endpoints alone jump the wall
    along = value_iteration(
        system, grid, dt=dt, goal=goal, is_free=checker, collision_resolution=0.02
    )
    assert along.collision_samples.min() >= 36  # ⌈0.72 m / 0.02 m⌉
    assert np.isinf(along(start)[0])
    assert np.all(np.isinf(along.values[grid.points()[:, 0] < 5.1]))
    assert along.policy().value_function.q_values(start).min() == np.inf


def test_clearance_pruned_step_checks_equal_checking_every_sub_sample():
    system, grid, dt, goal, checker = _thin_wall()
    pruned = build_model(system, grid, dt=dt, goal=goal, is_free=checker, collision_samples=9)
    every = build_model(
        system, grid, dt=dt, goal=goal, is_free=checker.is_free, collision_samples=9
    )
    np.testing.assert_array_equal(pruned.cost, every.cost)
    for name in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(pruned.matrix, name), getattr(every.matrix, name))
    ends = build_model(system, grid, dt=dt, goal=goal, is_free=checker)
    assert np.isfinite(ends.cost).sum() > np.isfinite(pruned.cost).sum()


# ------------------------------------------------------------------ the plan


def test_plan_holds_each_action_for_dt_then_decides_again(dubins_solution):
    system, vf = dubins_solution
    plan = vf.policy()
    assert plan.hold == vf.dt
    period = 0.05
    per_hold = round(vf.dt / period)  # decisions fall on the nearest control period
    x, t = np.array([[-3.0, 0.5, 0.0], [-2.0, -2.0, 1.0]]), 0.0
    plan.reset(2)
    for step in range(4 * per_hold):
        u = plan.action(x, t)
        if step % per_hold == 0:
            expected = vf.actions[np.argmin(vf.q_values(x), axis=1)]  # eq. (8) afresh
        np.testing.assert_array_equal(u, expected)  # and held in between
        x = system.step(x, u, period)
        t += period
    # A caller that does not advance time gets π(x) itself at every call; so does hold = 0.
    for p, times in ((vf.policy(), [0.0] * 3), (vf.policy(hold=0.0), [0.0, 0.05, 0.1])):
        y = np.array([[-3.0, 0.5, 0.0]])
        for t in times:
            greedy = vf.actions[np.argmin(vf.q_values(y), axis=1)]
            np.testing.assert_array_equal(p.action(y, t), greedy)
            y = system.step(y, greedy, 0.05)


# ---------------------------------------------------------------- by name


def test_value_iteration_plan_supports_cars_diff_drive_lander_and_double_integrator():
    from wf_mujoco import systems
    from wf_mujoco.assembly import plan_supports

    for name in ("double-integrator", "simple-car", "dubins", "reeds-shepp", "diff-drive"):
        assert plan_supports("value-iteration", systems.make(name))
    assert plan_supports("value-iteration", systems.make("lander"))
    assert not plan_supports("value-iteration", systems.make("car-trailers"))
    assert not plan_supports("value-iteration", systems.make("double-integrator", dim=3))


def test_value_iteration_plan_errors_say_what_to_change():
    from wf_mujoco import scenarios
    from wf_mujoco.assembly import make_plan
    from wf_mujoco.errors import ConfigError

    with pytest.raises(ConfigError, match="car-trailers"):
        make_plan("value-iteration", scenarios.load("trailer-yard"))
    landing = scenarios.load("canyon-landing")
    with pytest.raises(ConfigError, match=r"along q2 .* raise cells\[1\] from 41 to at least"):
        make_plan("value-iteration", landing, cells=[61, 40, 9, 9])
    with pytest.raises(ConfigError, match="not both"):
        make_plan("value-iteration", landing, cells=[61, 90, 9, 9], shape=[61, 90, 9, 9])
    with pytest.raises(ConfigError, match="no parameter 'cell'; accepted parameters: cells, "):
        make_plan("value-iteration", landing, cell=[61, 90, 9, 9])


def test_scenario_grid_puts_a_point_on_the_goal_centre_and_spans_the_workspace():
    from wf_mujoco import scenarios
    from wf_mujoco.feedback._vi_grid import scenario_grid
    from wf_mujoco.feedback.value_iteration import scenario_defaults

    for name in ("parallel-parking", "diff-drive-maze", "canyon-landing", "bug-trap"):
        sc = scenarios.load(name)
        grid = scenario_grid(sc, spacing=scenario_defaults(sc)["spacing"])
        xmin, ymin, xmax, ymax = sc.workspace.bounds
        assert grid.lower[0] <= xmin and grid.upper[0] >= xmax
        assert grid.lower[1] <= ymin and grid.upper[1] >= ymax
        _, frac, inside = grid.locate(sc.goal.center[None])
        assert inside[0] and np.all(frac == 0.0), name
        assert sc.goal.contains(grid.points()).any()


def test_bad_solver_options_are_one_line_config_errors():
    from wf_mujoco.errors import ConfigError

    system, grid, dt, goal, checker = _thin_wall()
    cases = [
        ({"dtype": "float16"}, "dtype"),
        ({"threads": 0}, "threads"),
        ({"collision_samples": 0}, "collision_samples"),
        ({"is_free": checker.is_free, "collision_resolution": 0.1}, "CollisionChecker"),
        ({"is_free": checker, "collision_resolution": -1.0}, "collision_resolution"),
    ]
    for kw, word in cases:
        with pytest.raises(ConfigError, match=word):
            build_model(system, grid, dt=dt, goal=goal, **kw)
