"""Planning (Section II); so far the grid shortest path used as a tracking reference."""

from __future__ import annotations

from wf_mujoco.planning.grid import GridPath, grid_path

__all__ = ["GridPath", "grid_path"]
