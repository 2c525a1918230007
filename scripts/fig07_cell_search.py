"""Fig. 7: reachability graph search pruned to one vertex per cell (Barraquand–Latombe).

(a) The dense reachability tree of the Dubins car after four stages over a grid of cells:
many vertices share a cell. (b, c) Cell search on two library scenarios: the cells (over
(x, y, θ), shown projected on the plane) that a vertex kept, those that only collided
motions reached, the pruned search tree and the path found.
Usage: python scripts/fig07_cell_search.py [--out DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from wf_mujoco import scenarios, systems
from wf_mujoco.geometry import CollisionChecker, DiscFootprint, Workspace
from wf_mujoco.planning.base import Budget, PlanningProblem
from wf_mujoco.planning.cell_search import CellGrid, CellSearch
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.reachability import reachability_tree
from wf_mujoco.render.figures import draw_scenario, save_figure

VISITED_COLOR, COLLISION_COLOR = "#9ecae1", "#fc9272"


def draw_cells(ax: Axes, grid: CellGrid, keys: np.ndarray, color: str) -> None:
    """Fill the planar projection of cells ``keys`` (first two components x, y)."""
    if len(keys) == 0:
        return
    planar = np.unique(keys[:, :2], axis=0)
    corners = grid.lower_corners(
        np.column_stack([planar, np.zeros((len(planar), len(keys[0]) - 2))])
    )
    w, h = grid.sizes[:2]
    patches = [Rectangle((x, y), w, h) for x, y in corners[:, :2]]
    ax.add_collection(PatchCollection(patches, facecolor=color, edgecolor="none", alpha=0.7))


def dense_tree_panel(ax: Axes) -> None:
    car = systems.make("dubins", wheelbase=1.0, phi_max=0.5)
    ws = Workspace((-20.0, -20.0, 20.0, 20.0))
    model = DiscreteTimeModel(car, CollisionChecker(ws, DiscFootprint(0.05), (0, 1, 2)), dt=1.0)
    tree = reachability_tree(model, np.zeros(3), 4)
    grid = CellGrid.make((0, 1), (0.5, 0.5), np.zeros(3), set())
    keys = grid.keys(tree.vertices)
    shared = len(tree.vertices) - len(np.unique(keys, axis=0))
    draw_cells(ax, grid, keys, VISITED_COLOR)
    ax.add_collection(LineCollection(tree.edge_curves(), colors="tab:blue", linewidths=0.8))
    ax.plot(tree.vertices[:, 0], tree.vertices[:, 1], "o", ms=2, color="k")
    ticks = (np.arange(-8, 10) - 0.5) * 0.5
    ax.set_xticks(ticks, minor=True)
    ax.set_yticks(ticks, minor=True)
    ax.grid(which="minor", alpha=0.4)
    ax.set_xlim(-0.3, 4.3)
    ax.set_ylim(-3.2, 3.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"(a) Dubins car, 4 stages: {tree.size} vertices,\n{shared} share a 0.5 m cell "
        "(one per cell would be kept)",
        fontsize=9,
    )


def search_panel(ax: Axes, name: str, label: str, planner: CellSearch) -> None:
    sc = scenarios.load(name)
    problem = PlanningProblem.from_scenario(sc)
    res = planner.explore(problem, Budget(math.inf, iterations=2_000_000))
    draw_cells(ax, res.grid, res.collision, COLLISION_COLOR)
    draw_cells(ax, res.grid, res.visited, VISITED_COLOR)
    draw_scenario(ax, sc, title=False)
    ix, iy = sc.system.config_indices[:2]
    ax.add_collection(
        LineCollection(res.tree.edge_curves((ix, iy)), colors="0.35", linewidths=0.3, alpha=0.6)
    )
    sol = res.solution
    if sol.solved:
        ax.plot(sol.states[:, ix], sol.states[:, iy], color="tab:orange", lw=2.0)
    st = sol.stats
    sizes = ", ".join(f"{s:.3g}" for s in res.grid.sizes)
    ax.set_title(
        f"{label} {name}: {sol.status}, {st.time:.2f} s\n{st.iterations} expansions, "
        f"{st.extra['cells_visited']} cells of ({sizes})",
        fontsize=9,
    )
    ax.legend(
        handles=[
            Patch(color=VISITED_COLOR, label="visited"),
            Patch(color=COLLISION_COLOR, label="collision"),
            Patch(facecolor="white", edgecolor="0.5", label="free, unvisited"),
        ],
        fontsize=7,
        loc="upper left",
    )


def figure() -> Figure:
    fig = Figure(figsize=(16, 5.5), layout="constrained")
    axes = fig.subplots(1, 3, width_ratios=[1.0, 2.2, 1.3])
    dense_tree_panel(axes[0])
    search_panel(axes[1], "dubins-corridor", "(b)", CellSearch())
    search_panel(axes[2], "diff-drive-maze", "(c)", CellSearch())
    fig.suptitle("Cell-pruned reachability graph search (Barraquand–Latombe, Fig. 7)", fontsize=10)
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures", help="output directory")
    args = parser.parse_args(argv)
    path = save_figure(figure(), Path(args.out) / "fig07_cell_search.png")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
