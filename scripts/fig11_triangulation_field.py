"""Fig. 11: a triangulation of the bug-trap free space turned into a vector field.

Piecewise-constant and smooth (bump-blended) versions, each with a few integral curves.
Usage: python scripts/fig11_triangulation_field.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from wf_mujoco.feedback.triangulation import TriangulationField
from wf_mujoco.render import fig_triangulation_field, save_figure
from wf_mujoco.scenarios import load


def main(out_dir: str = "figures") -> None:
    sc = load("bug-trap")
    field = TriangulationField(
        sc.workspace, sc.goal.center[:2], radius=sc.footprint.radius, max_area=2.0
    )
    out = Path(out_dir)
    for smooth, name in ((False, "constant"), (True, "smooth")):
        fig = fig_triangulation_field(field, curves=12, smooth=smooth)
        save_figure(fig, out / f"fig11_triangulation_{name}.png")
    print(f"wrote {out}/fig11_triangulation_constant.png and {out}/fig11_triangulation_smooth.png")


if __name__ == "__main__":
    main(*sys.argv[1:2])
