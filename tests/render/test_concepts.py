"""Concept figures (Figs. 9–12): grid plans, navigation functions, triangulation fields."""

from __future__ import annotations

import ast
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure

from wf_mujoco import scenarios
from wf_mujoco.feedback.grid import TERMINATE, GridProblem, policy, wavefront
from wf_mujoco.feedback.navigation import ExactCostToGo
from wf_mujoco.feedback.triangulation import TriangulationField
from wf_mujoco.render import (
    fig_grid_plan,
    fig_level_sets,
    fig_navigation_function,
    fig_triangulation_field,
    save_figure,
)

MAP = """
#########
#S..#...#
#.#.#.#.#
#.#...#G#
#########
"""


@pytest.fixture(scope="module")
def grid():
    problem = GridProblem.from_text(MAP)
    return problem, wavefront(problem)


def test_grid_plan_has_one_arrow_per_moving_cell(grid, tmp_path):
    problem, phi = grid
    actions = policy(problem, phi)
    fig = fig_grid_plan(problem, actions)
    (ax,) = fig.axes
    assert ax.get_title() == "feedback plan (Fig. 9)"
    assert not ax.get_xticks().size and not ax.get_yticks().size
    (quiver,) = [c for c in ax.collections if hasattr(c, "U")]
    moving = (actions >= 0) & (actions < TERMINATE)
    assert quiver.N == moving.sum()
    assert fig_grid_plan(problem, actions, title="mine").axes[0].get_title() == "mine"
    assert save_figure(fig, tmp_path / "plan.png").stat().st_size > 1_000


def test_grid_plan_takes_any_grid_like_object(grid):
    """render does not depend on feedback: a namespace with the same fields draws."""
    problem, phi = grid
    plain = SimpleNamespace(
        free=problem.free,
        goal_mask=problem.goal_mask,
        start=None,
        shape=problem.shape,
        moves=np.array([(-1, 0), (1, 0), (0, -1), (0, 1)]),
        terminate=4,
    )
    fig = fig_grid_plan(plain, policy(problem, phi))
    assert isinstance(fig, Figure) and fig.axes[0].get_title() == "feedback plan (Fig. 9)"


def test_navigation_function_writes_phi_in_every_reachable_cell(grid):
    problem, phi = grid
    fig = fig_navigation_function(problem, phi)
    ax, cbar = fig.axes
    assert ax.get_title() == "navigation function (Fig. 10)" and cbar.get_ylabel() == "φ"
    assert len(ax.texts) == (problem.free & np.isfinite(phi)).sum()


def test_level_sets_draw_contours_curves_and_the_goal():
    sc = scenarios.load("bug-trap")
    exact = ExactCostToGo(sc.workspace, sc.goal.center[:2], sc.footprint.radius)
    fig = fig_level_sets(exact, sc.workspace, samples=30)
    ax, cbar = fig.axes
    assert ax.get_title() == "navigation function: level sets of G (Fig. 12)"
    assert cbar.get_ylabel() == "cost-to-go G [m]"
    # 8 integral curves, their starts, and the goal
    assert len(ax.lines) == 8 + 1 + 1
    starts = np.array([[2.0, 2.0], [18.0, 18.0]])
    fig = fig_level_sets(exact, starts=starts, samples=20, title="two curves")
    assert fig.axes[0].get_title() == "two curves" and len(fig.axes[0].lines) == 2 + 1 + 1


@pytest.mark.parametrize("smooth", [False, True])
def test_triangulation_field_draws_triangles_arrows_and_curves(smooth):
    sc = scenarios.load("bug-trap")
    field = TriangulationField(sc.workspace, sc.goal.center[:2], radius=sc.footprint.radius)
    fig = fig_triangulation_field(field, curves=4, smooth=smooth)
    (ax,) = fig.axes
    kind = "smooth" if smooth else "piecewise-constant"
    assert ax.get_title() == f"Triangulation feedback ({len(field.triangles)} triangles, {kind})"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    (quiver,) = [c for c in ax.collections if hasattr(c, "U")]
    assert quiver.N == len(field.triangles)
    # the triangulation's edges and vertices, 4 curves with their starts, and the goal
    assert len(ax.lines) == 2 + 2 * 4 + 1


def test_no_algorithm_package_imports_render():
    """render's concept figures are duck-typed, so feedback never needs render."""
    root = Path(__file__).resolve().parents[2] / "wf_mujoco"
    for package in ("feedback", "sensing", "trajectory", "planning"):
        for path in (root / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module or ""]
                    if isinstance(node, ast.ImportFrom)
                    else []
                )
                assert not any(n.startswith("wf_mujoco.render") for n in names), path
