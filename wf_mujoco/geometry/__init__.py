"""Geometry: obstacles, workspaces, robot footprints, batched collision checks, goal regions.

Obstacles are defined in the workspace (the plane, metres) and lifted into the state
space X through the configuration components of a state (Fig. 4): velocities never
affect collision. Touching an obstacle or the workspace boundary counts as collision.
"""

from __future__ import annotations

from wf_mujoco.geometry.base import Footprint, FootprintParts, Obstacle
from wf_mujoco.geometry.collision import CollisionChecker, TrajectoryCheck
from wf_mujoco.geometry.footprints import (
    DiscFootprint,
    RectangleChainFootprint,
    RectangleFootprint,
)
from wf_mujoco.geometry.goal import GoalRegion
from wf_mujoco.geometry.paths import distance_to_polyline
from wf_mujoco.geometry.shapes import MAX_VERTICES, Box, Disc, Polygon, Workspace

__all__ = [
    "MAX_VERTICES",
    "Box",
    "CollisionChecker",
    "Disc",
    "DiscFootprint",
    "Footprint",
    "FootprintParts",
    "GoalRegion",
    "Obstacle",
    "Polygon",
    "RectangleChainFootprint",
    "RectangleFootprint",
    "TrajectoryCheck",
    "Workspace",
    "distance_to_polyline",
]
