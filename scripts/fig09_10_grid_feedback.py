"""Figs. 9–10: a feedback plan on a grid and the wavefront navigation function behind it.

Usage: python scripts/fig09_10_grid_feedback.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from wf_mujoco.feedback.grid import (
    GridProblem,
    check_navigation_function,
    policy,
    wavefront,
)
from wf_mujoco.render import fig_grid_plan, fig_navigation_function, save_figure

MAP = """
################
#S.....#.......#
#.####.#.#####.#
#.#....#.#...#.#
#.#.####.#.#.#.#
#.#......#.#...#
#.########.###.#
#..........#G..#
################
"""


def main(out_dir: str = "figures") -> None:
    problem = GridProblem.from_text(MAP)
    phi = wavefront(problem)
    assert check_navigation_function(problem, phi) == []
    out = Path(out_dir)
    save_figure(fig_grid_plan(problem, policy(problem, phi)), out / "fig09_grid_plan.png")
    save_figure(fig_navigation_function(problem, phi), out / "fig10_navigation_function.png")
    print(f"wrote {out}/fig09_grid_plan.png and {out}/fig10_navigation_function.png")


if __name__ == "__main__":
    main(*sys.argv[1:2])
