"""Fig. 6: the double-integrator lattice, and Dijkstra vs A* searching it on the bug trap.

(a) The reachability graph of q̈ = u, u ∈ {−a, 0, a}, from the origin after three stages in
the phase plane (q, q̇): motions that reach the same state merge, so the tree becomes a
lattice (positions multiples of a Δt²/2, velocities of a Δt); edges are the true
parabolic arcs. (b, c) The 2-D lattice of the bug-trap scenario searched without and with
the minimum-time heuristic: expanded states, and the optimal path both find.
Usage: python scripts/fig06_lattice.py [--out DIR] [--dt SECONDS]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from wf_mujoco import scenarios, systems
from wf_mujoco.geometry import CollisionChecker, DiscFootprint, Workspace
from wf_mujoco.planning.base import Budget, PlanningProblem
from wf_mujoco.planning.lattice import DoubleIntegratorLattice, LatticePlanner
from wf_mujoco.planning.model import DiscreteTimeModel
from wf_mujoco.planning.reachability import reachability_tree
from wf_mujoco.render.figures import draw_scenario, save_figure


def draw_phase_lattice(ax: Axes, stages: int = 3, dt: float = 1.0) -> None:
    """The 1-D lattice after ``stages`` stages, in the (q, q̇) plane."""
    # the planar double integrator with actions along q1 only: a 1-D lattice in (q1, q̇1)
    sys_ = systems.make("double-integrator", dim=2, accel_max=1.0)
    ws = Workspace((-50.0, -50.0, 50.0, 50.0))
    model = DiscreteTimeModel(
        sys_,
        CollisionChecker(ws, DiscFootprint(0.01), (0, 1)),
        dt=dt,
        actions=[[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]],
    )
    tree = reachability_tree(model, np.zeros(4), stages)
    lat = DoubleIntegratorLattice(model, np.zeros(4))
    ax.add_collection(
        LineCollection(tree.edge_curves((0, 2)), colors="tab:blue", linewidths=1.0, alpha=0.8)
    )
    units = [lat.position_unit[0], lat.velocity_unit[0]]
    keys = np.rint(tree.vertices[:, [0, 2]] / units).astype(int)
    distinct = {tuple(k) for k in keys.tolist()}
    for k in range(stages + 1):
        pts = tree.vertices[tree.level(k)]
        ax.plot(pts[:, 0], pts[:, 2], "o", ms=4 + 1.5 * (stages - k), label=f"stage {k}")
    ax.set_xlabel("q [m]")
    ax.set_ylabel("q̇ [m/s]")
    ax.set_title(
        f"(a) 1-D lattice, {stages} stages: {tree.size} tree vertices, {len(distinct)} distinct\n"
        f"q on multiples of aΔt²/2 = {lat.position_unit[0]:g} m, q̇ of aΔt = "
        f"{lat.velocity_unit[0]:g} m/s",
        fontsize=9,
    )
    h, w = lat.position_unit[0], lat.velocity_unit[0]
    ax.set_xticks(np.arange(-(stages**2), stages**2 + 1) * h, minor=True)
    ax.set_yticks(np.arange(-stages, stages + 1) * w, minor=True)
    ax.grid(which="minor", alpha=0.25)
    ax.legend(fontsize=7, loc="upper left")
    ax.autoscale()


def draw_search(ax: Axes, sc, result, label: str) -> None:
    sol = result.solution
    draw_scenario(ax, sc, title=False)
    e = result.expanded
    ax.plot(e[:, 0], e[:, 1], ".", ms=1.5, color="tab:purple", alpha=0.35, label="expanded")
    ax.plot(sol.states[:, 0], sol.states[:, 1], "-o", ms=2.5, color="tab:orange", label="path")
    ax.set_title(
        f"{label}: {sol.stats.iterations} expansions, {sol.stats.time:.2f} s\n"
        f"optimal time {sol.cost:g} s ({len(sol.actions)} stages)",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower left")


def figure(dt: float = 1.0) -> Figure:
    fig = Figure(figsize=(15, 5), layout="constrained")
    axes = fig.subplots(1, 3)
    draw_phase_lattice(axes[0], 3, 1.0)
    sc = scenarios.load("bug-trap")
    problem = PlanningProblem.from_scenario(sc, dt=dt)
    for ax, (heuristic, label) in zip(
        axes[1:],
        (("none", "(b) Dijkstra"), ("min-time", "(c) A*, min-time heuristic")),
        strict=True,
    ):
        result = LatticePlanner(heuristic).explore(problem, Budget(math.inf, iterations=2_000_000))
        draw_search(ax, sc, result, label)
    fig.suptitle(f"The double-integrator lattice (Fig. 6); bug trap at Δt = {dt:g} s", fontsize=10)
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures", help="output directory")
    parser.add_argument(
        "--dt", type=float, default=1.0, help="stage duration Δt [s] on the bug trap"
    )
    args = parser.parse_args(argv)
    path = save_figure(figure(args.dt), Path(args.out) / "fig06_lattice.png")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
