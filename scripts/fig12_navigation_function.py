"""Fig. 12: level sets of the Euclidean cost-to-go in the bug-trap workspace.

Exact (visibility graph) and fast-marching versions side by side as two files.
Usage: python scripts/fig12_navigation_function.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from wf_mujoco.feedback.navigation import ExactCostToGo, FastMarchingCostToGo
from wf_mujoco.render import fig_level_sets, save_figure
from wf_mujoco.scenarios import load


def main(out_dir: str = "figures") -> None:
    sc = load("bug-trap")
    goal, radius = sc.goal.center[:2], sc.footprint.radius
    out = Path(out_dir)
    exact = ExactCostToGo(sc.workspace, goal, radius)
    save_figure(fig_level_sets(exact, samples=120), out / "fig12_navigation_exact.png")
    fmm = FastMarchingCostToGo(sc.workspace, goal, 0.05, radius)
    save_figure(
        fig_level_sets(fmm, samples=120, title="fast marching, 0.05 m cells"),
        out / "fig12_navigation_fmm.png",
    )
    print(f"wrote {out}/fig12_navigation_exact.png and {out}/fig12_navigation_fmm.png")


if __name__ == "__main__":
    main(*sys.argv[1:2])
