"""Fig. 8 style: a kinodynamic RRT growing forward from x_I, in snapshots.

For the Dubins car in ``dubins-corridor`` and the double integrator in ``bug-trap``:
the tree after a growing number of vertices (edges drawn as the true arcs and
parabolas, by ``system.step``), the last panel with the solution trajectory into the
goal region highlighted. One PNG per system in ``--out``.

    python scripts/fig08_rrt.py --out figures
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from wf_mujoco import scenarios
from wf_mujoco.planning.base import Budget, PlanningProblem
from wf_mujoco.planning.rrt import RRT, Tree
from wf_mujoco.render.figures import draw_scenario, save_figure

CASES = (("dubins-corridor", "Dubins car"), ("bug-trap", "double integrator"))


def edge_curves(system, tree: Tree, count: int, samples: int = 8) -> np.ndarray:
    """The edges into vertices 1..count−1 as ``(count − 1, samples + 1, n)`` states along
    each motion (``system.step`` from the parent for fractions of the duration)."""
    idx = np.arange(1, count)
    idx = idx[tree.parent[idx] >= 0]
    x0 = tree.states[tree.parent[idx]]
    u, d = tree.actions[idx], tree.durations[idx]
    out = np.empty((len(idx), samples + 1, x0.shape[1]))
    out[:, 0] = x0
    for dur in np.unique(d):  # durations are whole chunks: few distinct values
        rows = np.flatnonzero(d == dur)
        for j in range(1, samples + 1):
            out[rows, j] = system.step(x0[rows], u[rows], float(dur) * j / samples)
    return out


def solution_curve(system, sol, samples: int = 8) -> np.ndarray:
    """The solution's states densely along each action ``(K·samples + 1, n)``."""
    pts = [sol.states[:1]]
    for x, u, d in zip(sol.states[:-1], sol.actions, sol.durations, strict=True):
        f = np.linspace(0.0, 1.0, samples + 1)[1:]
        pts.append(np.array([system.step(x, u, float(d) * t) for t in f]))
    return np.concatenate(pts)


def figure(name: str, label: str, seed: int, panels: int) -> tuple[Figure, object]:
    """Snapshots of the RRT of scenario ``name``; returns the figure and the solution."""
    sc = scenarios.load(name)
    problem = PlanningProblem.from_scenario(sc)
    sol = RRT(keep_tree=True).solve(
        problem, Budget(math.inf, iterations=500_000), np.random.default_rng(seed)
    )
    tree: Tree = sol.stats.extra["tree"]
    sys_ = sc.system
    ix, iy = sys_.config_indices[:2]
    total = tree.size
    counts = np.unique(np.geomspace(max(8, total // 27), total, panels).round().astype(int))
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    aspect = (xmax - xmin) / (ymax - ymin)
    cols = 2 if aspect > 1.6 else len(counts)  # wide workspaces: two panels a row
    rows = -(-len(counts) // cols)
    width = 4.2 * max(1.0, aspect / 1.3)
    fig = Figure(figsize=(width * cols, width / aspect * rows + 0.9), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax in axes[len(counts) :]:
        ax.set_visible(False)
    for ax, count in zip(axes, counts, strict=False):
        draw_scenario(ax, sc, title=False)
        curves = edge_curves(sys_, tree, int(count))
        ax.add_collection(
            LineCollection(curves[:, :, [ix, iy]], colors="tab:blue", linewidths=0.5, alpha=0.7)
        )
        ax.plot(tree.states[:count, ix], tree.states[:count, iy], ".", ms=1.5, color="navy")
        last = count == counts[-1]
        if last and sol.solved:
            path = solution_curve(sys_, sol)
            ax.plot(path[:, ix], path[:, iy], color="tab:red", lw=2.0, label="solution")
            ax.legend(loc="upper left", fontsize=7)
        title = f"{count} vertices"
        if last:
            title += f", solved in {sol.stats.time_to_first:.2f} s" if sol.solved else ", unsolved"
        ax.set_title(title, fontsize=9)
    fig.suptitle(
        f"Fig. 8(a): forward RRT from $x_I$, {label} in {name} "
        f"(random controls, Δt = {problem.model.dt:g} s, goal region tested along motions)",
        fontsize=10,
    )
    return fig, sol


def main(argv: list[str] | None = None) -> list[Path]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="figures", help="output directory")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--panels", type=int, default=4, help="snapshots per system")
    args = parser.parse_args(argv)
    written = []
    for name, label in CASES:
        fig, sol = figure(name, label, args.seed, args.panels)
        slug = label.replace(" ", "_")
        path = save_figure(fig, Path(args.out) / f"fig08_rrt_{slug}.png")
        written.append(path)
        print(f"wrote {path}: {sol.message}")
    return written


if __name__ == "__main__":
    main()
