"""wf_mujoco: LaValle's *Motion Planning: Wild Frontiers* (Part II), runnable and measurable.

Plans are computed on simplified models ``x' = f(x, u)`` (:mod:`wf_mujoco.systems`) in
workspaces with obstacles (:mod:`wf_mujoco.geometry`), described by scenarios
(:mod:`wf_mujoco.scenarios`), and executed in MuJoCo, the "true" world.
"""

from __future__ import annotations

import os

# Offscreen rendering on a machine without a display goes through EGL; a user's own
# choice wins.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
