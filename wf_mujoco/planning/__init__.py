"""Planning (Section II); so far the grid shortest path used as a tracking reference and
the exact Dubins path length."""

from __future__ import annotations

from wf_mujoco.planning.grid import GridPath, grid_path
from wf_mujoco.planning.steering import dubins_length

__all__ = ["GridPath", "dubins_length", "grid_path"]
