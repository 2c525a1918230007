"""Grid navigation functions (Figs. 9–10): wavefront, Dijkstra, plans and their checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_array
from scipy.sparse.csgraph import shortest_path

from wf_mujoco.feedback.grid import (
    MOVES,
    NO_ACTION,
    TERMINATE,
    GridProblem,
    check_navigation_function,
    dijkstra_navigation,
    execute,
    policy,
    progress_actions,
    wavefront,
)
from wf_mujoco.scenarios import load

MAP = """
#########
#S..#...#
#.#.#.#.#
#.#...#G#
#########
"""


def random_problems(count: int = 20, shape=(15, 20), seed: int = 7) -> list[GridProblem]:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        free = rng.random(shape) > rng.uniform(0.1, 0.4)
        cells = np.argwhere(free)
        if len(cells) < 3:
            continue
        goal = cells[rng.choice(len(cells), size=rng.integers(1, 3), replace=False)]
        out.append(GridProblem(free, frozenset(map(tuple, goal))))
    return out


def cell_graph(problem: GridProblem, weights: np.ndarray) -> csr_array:
    """Directed graph x → f(x, u), weight = cost of entering f(x, u)."""
    h, w = problem.shape
    rows, cols, vals = [], [], []
    for r, c in np.argwhere(problem.free):
        for dr, dc in MOVES:
            r2, c2 = r + dr, c + dc
            if 0 <= r2 < h and 0 <= c2 < w and problem.free[r2, c2]:
                rows.append(r * w + c)
                cols.append(r2 * w + c2)
                vals.append(weights[r2, c2])
    return csr_array((vals, (rows, cols)), shape=(h * w, h * w))


def test_text_map_and_hand_values():
    p = GridProblem.from_text(MAP)
    assert p.start == (1, 1) and p.goal == {(3, 7)}
    phi = wavefront(p)
    assert phi[1, 1] == 12 and phi[3, 7] == 0 and phi[0, 0] == np.inf
    assert check_navigation_function(p, phi) == []
    path = execute(p, policy(p, phi), p.start)
    assert path[-1] == (3, 7) and len(path) == 13


def test_random_grids_wavefront_equals_unit_dijkstra_and_is_valid():
    for p in random_problems():
        phi = wavefront(p)
        np.testing.assert_array_equal(phi, dijkstra_navigation(p))
        assert check_navigation_function(p, phi) == []


def test_policy_reaches_goal_in_exactly_phi_steps():
    for p in random_problems(count=8):
        phi = wavefront(p)
        actions = policy(p, phi)
        assert (actions[p.goal_mask] == TERMINATE).all()
        assert (actions[~p.free | np.isinf(phi)] == NO_ACTION).all()
        for r, c in np.argwhere(np.isfinite(phi)):
            path = execute(p, actions, (r, c))
            assert path[-1] in p.goal and len(path) - 1 == phi[r, c]


def test_weighted_dijkstra_equals_scipy_shortest_path():
    rng = np.random.default_rng(3)
    for p in random_problems(count=6, seed=11):
        weights = rng.uniform(0.5, 3.0, p.shape)
        phi = dijkstra_navigation(p, weights)
        # Cost-to-go: shortest path from each cell to the nearest goal cell.
        d = shortest_path(cell_graph(p, weights).T, indices=[r * p.shape[1] + c for r, c in p.goal])
        expected = np.where(p.free, d.min(axis=0).reshape(p.shape), np.inf)
        np.testing.assert_allclose(phi, expected, rtol=1e-12)
        assert check_navigation_function(p, phi) == []
        # The eq. (8) plan follows the optimal cost exactly.
        actions = policy(p, phi, weights)
        for r, c in np.argwhere(np.isfinite(phi))[:40]:
            path = execute(p, actions, (r, c))
            cost = sum(weights[q] for q in path[1:])
            assert path[-1] in p.goal and cost == pytest.approx(phi[r, c])


def test_broken_navigation_functions_are_flagged():
    p = GridProblem.from_text(MAP)
    phi = wavefront(p)
    planted = phi.copy()
    planted[1, 3] = 0.5  # a local minimum off the goal
    msgs = check_navigation_function(p, planted)
    assert any("property 3" in m for m in msgs)
    off = phi.copy()
    off[3, 7] = 1.0
    assert any("property 1" in m for m in check_navigation_function(p, off))
    cut = phi.copy()
    cut[1, 1] = np.inf
    assert any("property 2" in m for m in check_navigation_function(p, cut))
    island = GridProblem.from_text("#####\n#G#.#\n#####")
    bad = wavefront(island)
    bad[1, 3] = 4.0
    assert any("property 2" in m for m in check_navigation_function(island, bad))


def test_from_scenario():
    sc = load("bug-trap")
    p = GridProblem.from_scenario(sc, 0.5, radius=0.3)
    assert p.shape == (40, 40) and p.start is not None
    centres = p.cell_centres()
    assert not p.free[np.linalg.norm(centres - [10.0, 6.5], axis=-1) < 0.3].any()
    phi = wavefront(p)
    assert np.isfinite(phi[p.start]) and check_navigation_function(p, phi) == []
    point = GridProblem.from_scenario(sc, 0.5)
    assert point.free.sum() > p.free.sum()


def test_any_choice_of_progress_actions_reaches_the_goal():
    """III.C: every progress motion lowers φ, and random choices among them reach X_G."""
    rng = np.random.default_rng(11)
    for p in random_problems(count=8, seed=5):
        phi = dijkstra_navigation(p, rng.uniform(1.0, 3.0, p.shape))
        mask = progress_actions(p, phi)
        live = p.free & np.isfinite(phi) & ~p.goal_mask
        assert mask.any(axis=0)[live].all() and not mask[:, ~live].any()
        h, w = p.shape
        for r, c in np.argwhere(live)[:30]:
            for _ in range(h * w):
                if (r, c) in p.goal:
                    break
                u = rng.choice(np.flatnonzero(mask[:, r, c]))
                r2, c2 = r + MOVES[u, 0], c + MOVES[u, 1]
                assert p.free[r2, c2] and phi[r2, c2] < phi[r, c]
                r, c = r2, c2
            assert (r, c) in p.goal
