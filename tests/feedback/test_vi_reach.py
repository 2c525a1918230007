"""Where value iteration's G* is ∞: the reach-probability rule against analytic oracles.

The oracle is the 1-D double integrator (q̈ = u, |u| ≤ 1) on the box [−2, 2]²: from
(q, v) the bang-bang path to the origin first brakes to s = q + v|v|/2, so a state can
reach the origin without leaving the box iff |s| ≤ 2, and then in
T* = v + 2 √(q + v²/2) (s > 0), −v + 2 √(−q + v²/2) (s < 0), |v| (s = 0).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

from wf_mujoco import systems
from wf_mujoco.feedback._vi_reach import (
    proper_states,
    reach_probability,
    restrict,
    valid_steps,
)
from wf_mujoco.feedback.value_iteration import (
    Grid,
    Outcome,
    build_model,
    dijkstra_like,
    value_iteration,
)

DI_ACTIONS = np.array([[-1.0], [0.0], [1.0]])


class Box:
    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def contains(self, x):
        return np.all((x >= self.lo) & (x <= self.hi), axis=1)


def bang_bang_time(q, v):
    s = q + v * np.abs(v) / 2.0
    above = v + 2.0 * np.sqrt(np.maximum(q + v * v / 2.0, 0.0))
    below = -v + 2.0 * np.sqrt(np.maximum(-q + v * v / 2.0, 0.0))
    return np.where(s > 0, above, np.where(s < 0, below, np.abs(v)))


def bang_bang_extent(q, v):
    """Largest |q| and |v| along the bang-bang path from (q, v) to the origin."""
    s = q + v * np.abs(v) / 2.0
    qq, vv = np.where(s > 0, q, -q), np.where(s > 0, v, -v)  # mirror onto s > 0
    q_max = np.maximum(np.abs(qq), np.where(vv > 0, qq + vv * vv / 2.0, qq))
    v_max = np.maximum(np.abs(vv), np.sqrt(np.maximum(qq + vv * vv / 2.0, 0.0)))
    return q_max, v_max


def test_the_oracle_itself():
    # From rest at q = 1: accelerate 1 s, brake 1 s.
    assert bang_bang_time(np.array(1.0), np.array(0.0)) == pytest.approx(2.0)
    # On the switching curve q = v²/2, v < 0: brake only.
    assert bang_bang_time(np.array(0.5), np.array(-1.0)) == pytest.approx(1.0)
    assert bang_bang_time(np.array(-1.0), np.array(0.0)) == pytest.approx(2.0)
    q_max, v_max = bang_bang_extent(np.array(1.0), np.array(1.0))
    assert q_max == pytest.approx(1.5) and v_max == pytest.approx(np.sqrt(1.5))


def solve_di(points, **kw):
    system = systems.make("double-integrator", dim=1)
    grid = Grid([-2.0, -2.0], [2.0, 2.0], (points, points))
    h = grid.spacing[1]
    goal = Box([-2.01 * h] * 2, [2.01 * h] * 2)
    vf = value_iteration(system, grid, dt=h, actions=DI_ACTIONS, goal=goal, **kw)
    return vf, grid


def shares(vf, grid):
    """(wrongly-∞ share of the whole grid, of the points whose bang-bang path stays 0.5 m
    and 0.5 m/s inside it, wrongly-finite share, max and mean |G − T*| away from the
    switching curve)."""
    p = grid.points()
    q, v = p[:, 0], p[:, 1]
    s = q + v * np.abs(v) / 2.0
    reachable = np.abs(s) <= 2.0
    q_max, v_max = bang_bang_extent(q, v)
    inner = (q_max <= 1.5) & (v_max <= 1.5)
    finite = np.isfinite(vf.values)
    exact = bang_bang_time(q, v)
    away = inner & finite & (np.abs(s) > 0.3) & (exact < 2.5)
    err = np.abs(vf.values[away] - exact[away])
    return (
        float(np.mean(~finite & reachable)),
        float(np.mean(~finite[inner])),
        float(np.mean(finite & ~reachable)),
        float(err.max()),
        float(err.mean()),
    )


def test_infinite_set_converges_to_the_unreachable_set_and_values_to_bang_bang_time():
    """Fails on the strict rule (∞ as soon as a corner is ∞), which measured 13.8 % and
    14.2 % of the grid wrongly ∞ at h = 0.05 and 0.025 (2.5 % and 2.6 % of the interior
    points). Measured now: 0.37 % and 0.18 % (none interior), nothing wrongly finite;
    |G − T*| max 0.23 s / 0.057 s, mean 0.081 s / 0.024 s."""
    coarse, fine = (shares(*solve_di(n)) for n in (81, 161))
    assert coarse[1] == 0.0 and fine[1] == 0.0  # no interior point is ∞
    assert coarse[0] < 0.006 and fine[0] < 0.6 * coarse[0]  # the band shrinks with h
    assert coarse[2] == 0.0 and fine[2] == 0.0  # no unreachable point is finite
    assert coarse[3] < 0.3 and fine[3] < 0.1
    assert fine[4] < 0.5 * coarse[4] < 0.05
    # The point reachable at h = 0.025 (stops at q = −1.975) is finite and its G
    # is within a grid step of T*; (−0.025, −2) stops at −2.025, outside the grid: ∞.
    vf, _ = solve_di(161)
    g = vf(np.array([[0.025, -2.0], [-0.025, -2.0]]))
    assert np.isfinite(g[0]) and abs(g[0] - bang_bang_time(0.025, -2.0)) < 0.1
    assert np.isinf(g[1])


def test_the_strict_rule_creeps_and_does_not_refine_away():
    coarse, fine = (shares(*solve_di(n, reach_threshold=1.0)) for n in (81, 161))
    assert coarse[0] > 0.1 and fine[0] > 0.1  # measured 13.8 %, 14.2 %
    assert coarse[1] > 0.02 and fine[1] > 0.02  # measured 2.5 %, 2.6 % of interior points


def test_a_higher_threshold_is_a_margin_that_still_refines_away():
    coarse, fine = (shares(*solve_di(n, reach_threshold=0.9)) for n in (81, 161))
    assert fine[0] < 0.8 * coarse[0] < 0.035  # measured 3.05 %, 2.15 %
    assert coarse[2] == 0.0 and fine[2] == 0.0


def _plain_reach(model, initial, iterations):
    """P ← max_u min_θ Σ_c w^θ_c P(c) / Σ_c w^θ_c by whole-matrix products, as defined."""
    size, k, m = model.grid.size, model.n_actions, model.n_outcomes
    rows = model.matrix if model.outcome_matrix is None else model.outcome_matrix
    total = rows @ np.ones(size)
    valid = valid_steps(model).reshape(k, 1, size)
    p = initial.astype(float).copy()
    p[model.goal] = 1.0
    for _ in range(iterations):
        with np.errstate(invalid="ignore", divide="ignore"):
            q = np.where(total > 0, (rows @ p) / total, 0.0).reshape(k, m, size)
        best = np.where(valid, q, 0.0).min(axis=1).max(axis=0)
        best[model.goal] = 1.0
        p = np.maximum(best, p)
    return p


def _di_models():
    di = systems.make("double-integrator", dim=1)
    grid = Grid([-2.0, -2.0], [2.0, 2.0], (31, 31))
    goal = Box([-0.3] * 2, [0.3] * 2)
    kw = dict(dt=grid.spacing[1], actions=DI_ACTIONS, goal=goal)
    yield build_model(di, grid, **kw)
    yield build_model(di, grid, noise=[Outcome(0.8), Outcome(0.2, action_scale=0.5)], **kw)


@pytest.mark.parametrize("model", list(_di_models()), ids=["di", "di-slip"])
def test_reach_probability_kernel_equals_the_plain_products(model):
    start = np.zeros(model.grid.size)
    for threads in (1, 2):
        p, stats = reach_probability(
            model, initial=start, max_iterations=7, tol=0.0, threads=threads
        )
        assert stats["reach_iterations"] == 7
        np.testing.assert_allclose(p, _plain_reach(model, start, 7), rtol=0, atol=1e-12)
    p, stats = reach_probability(model)
    assert stats["reach_converged"] and np.all((p >= 0) & (p <= 1))
    proper, _ = proper_states(model)
    assert np.all(p[proper] == 1.0)  # almost surely reachable: P = 1


@pytest.mark.parametrize("model", list(_di_models()), ids=["di", "di-slip"])
def test_restricted_rows_are_renormalised_over_the_reachable_corners(model):
    p, _ = reach_probability(model)
    restricted = restrict(model, p, 0.5)
    in_y = (p >= 0.5 - 1e-9) | model.goal
    mat = restricted.matrix
    assert np.all(in_y[mat.indices])  # every kept corner is reachable
    sums = np.asarray(mat.sum(axis=1)).ravel()
    ok = np.isfinite(restricted.cost)
    np.testing.assert_allclose(sums[ok], 1.0, atol=1e-12)
    assert np.all(sums[~ok] == 0.0)
    assert np.all(np.isfinite(model.cost)[ok])  # only steps that were valid
    # A row that lost no corner keeps its weights bit for bit.
    same = ok & (np.diff(mat.indptr) == np.diff(model.matrix.indptr))
    rows = np.flatnonzero(same)[:200]
    for r in rows:
        a, b = mat[r], model.matrix[r]
        if np.array_equal(a.indices, b.indices):
            np.testing.assert_array_equal(a.data, b.data)
    # Every reachable state has a plan in the restricted chain (the module doc's claim).
    proper, _ = proper_states(restricted)
    np.testing.assert_array_equal(proper, in_y & (model.goal | np.any(
        np.isfinite(restricted.cost).reshape(model.n_actions, -1), axis=0
    )))  # fmt: skip


def test_slip_on_the_double_integrator_keeps_most_of_the_grid_finite():
    """Eq. (11) with 10 % slip (half the action). Measured at h = 0.05: strict, 3.9 % of
    the grid finite and G(1, 0) = 9.05 s (T* = 2 s); now 65 % finite and G(1, 0) =
    1.99 s, the deterministic G 1.93 s. (What stays ∞ inside: states that need full
    braking, which a slip every step would deny: eq. (11)'s ∞.)"""
    slip = [Outcome(0.9), Outcome(0.1, action_scale=0.5)]
    start = np.array([[1.0, 0.0]])
    strict, _ = solve_di(81, noise=slip, reach_threshold=1.0)
    vf, _ = solve_di(81, noise=slip)
    det, _ = solve_di(81)
    assert np.isfinite(strict.values).mean() < 0.05 and strict(start)[0] > 4.0
    assert np.isfinite(vf.values).mean() > 0.6
    assert det(start)[0] <= vf(start)[0] < det(start)[0] + 0.15


@pytest.mark.slow
def test_slip_on_the_bug_trap_keeps_the_start_finite():
    """10 % slip (half the action): under the strict rule G(x_I) = ∞ and 0.25 % of the
    41² × 9² grid finite (the issue); measured now on that grid 13.52 s and 52 % finite.
    Here a coarser grid (~10 s)."""
    from wf_mujoco import scenarios

    sc = scenarios.load("bug-trap")
    grid = Grid((0, 0, -2, -2), (20, 20, 2, 2), shape=(31, 31, 9, 9))
    slip = [Outcome(0.9), Outcome(0.1, action_scale=0.5)]
    kw = dict(dt=0.5, goal=sc.goal, is_free=sc.is_free, tol=1e-6)
    det = value_iteration(sc.system, grid, **kw)
    vf = value_iteration(sc.system, grid, noise=slip, **kw)
    g, g_det = vf(sc.start[None])[0], det(sc.start[None])[0]
    assert np.isfinite(g) and g_det <= g < 1.3 * g_det
    assert np.isfinite(vf.values).mean() > 0.3
    # The plan is consistent with the values: at the start, the greedy Q is G.
    assert vf.q_values(sc.start[None]).min() == pytest.approx(g, abs=0.5)


class _Line:
    """A 1-D integrator q' = u, u ∈ {−1, 1}: the minimal System value iteration needs."""

    name = "line"
    params: ClassVar[dict] = {}
    state_dim = action_dim = 1
    action_set = np.array([[-1.0], [1.0]])

    def step(self, x, u, dt):
        return x + u * dt


def test_dijkstra_like_equals_value_iteration_where_the_scheme_is_causal():
    """Δt = 1.5 cells: a step towards X_G lands between two points both nearer to it, so
    every corner of the optimal step is cheaper than x and label setting is exact."""
    grid = Grid([-5.0], [5.0], (41,))
    dt = 1.5 * grid.spacing[0]
    goal = Box([-0.26], [0.26])
    kw = dict(dt=dt, goal=goal)
    vi = value_iteration(_Line(), grid, tol=1e-13, **kw)
    dl = dijkstra_like(_Line(), grid, min_weight=1.0, **kw)
    np.testing.assert_array_equal(np.isfinite(vi.values), np.isfinite(dl.values))
    finite = np.isfinite(vi.values)
    assert finite.sum() == grid.size
    np.testing.assert_allclose(dl.values[finite], vi.values[finite], rtol=0, atol=1e-9)
    exact = np.maximum(np.abs(grid.points()[:, 0]) - 0.25, 0.0)  # distance at unit speed
    assert np.all(vi.values >= exact - 1e-9) and np.all(vi.values <= exact + dt + 1e-9)


def test_dijkstra_like_with_partial_cells_is_optimistic_by_a_grid_independent_margin():
    """The known difference, quantified (see dijkstra_like's docstring)."""
    gaps = []
    for n in (41, 81):
        vi, _ = solve_di(n, tol=1e-12)
        system = systems.make("double-integrator", dim=1)
        grid = vi.grid
        h = grid.spacing[1]
        goal = Box([-2.01 * h] * 2, [2.01 * h] * 2)
        dl = dijkstra_like(system, grid, dt=h, actions=DI_ACTIONS, goal=goal)
        np.testing.assert_array_equal(np.isfinite(dl.values), np.isfinite(vi.values))
        finite = np.isfinite(vi.values)
        gaps.append(np.median(dl.values[finite] - vi.values[finite]))
        # Complete cells only: the cost of a plan, never below the VI fixed point.
        full = dijkstra_like(system, grid, dt=h, actions=DI_ACTIONS, goal=goal, min_weight=1.0)
        both = np.isfinite(full.values)
        assert np.all(full.values[both] >= vi.values[both] - 1e-9)
    # Measured median G_DL − G_VI: −0.27 s (h = 0.1), −0.25 s (h = 0.05).
    assert -0.35 < gaps[0] < -0.15 and -0.35 < gaps[1] < -0.15


def test_value_function_saves_and_reloads_its_reach(tmp_path):
    vf, _ = solve_di(31)
    assert vf.reach is not None and vf.reach_threshold == 0.5
    path = tmp_path / "vf.npz"
    vf.save(path)
    from wf_mujoco.feedback.value_iteration import ValueFunction

    back = ValueFunction.load(path)
    np.testing.assert_array_equal(back.reach, vf.reach)
    states = np.random.default_rng(0).uniform(-2, 2, (50, 2))
    np.testing.assert_array_equal(back(states), vf(states))
    # At the grid points the interpolated G is the stored one, ∞ included.
    np.testing.assert_array_equal(vf(vf.grid.points()), vf.values)


def test_reach_threshold_is_checked():
    from wf_mujoco.errors import ConfigError

    for bad in (0.0, 1.5, -1.0):
        with pytest.raises(ConfigError, match="reach_threshold"):
            solve_di(11, reach_threshold=bad)
