"""Feedback plans (Section III): π : I → U, batched over worlds.

Navigation functions on grids (Figs. 9–10) and in polygonal workspaces (Fig. 12),
triangulation vector fields (Fig. 11), value and policy iteration (III.B), the
baseline trackers (pure pursuit, PD), open-loop action sequences and replanning. Plans
are built by name in the composition layer, :func:`wf_mujoco.assembly.make_plan`.
"""

from __future__ import annotations

from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.grid import (
    GridProblem,
    check_navigation_function,
    dijkstra_navigation,
    policy,
    wavefront,
)
from wf_mujoco.feedback.navigation import (
    ExactCostToGo,
    FastMarchingCostToGo,
    NavigationFunctionPlan,
)
from wf_mujoco.feedback.open_loop import OpenLoop, rest_action
from wf_mujoco.feedback.trackers import PDTracker, PurePursuit
from wf_mujoco.feedback.triangulation import TriangulationField, TriangulationPlan
from wf_mujoco.feedback.value_iteration import (
    Grid,
    Outcome,
    ValueFunction,
    dijkstra_like,
    policy_iteration,
    value_iteration,
)

__all__ = [
    "ExactCostToGo",
    "FastMarchingCostToGo",
    "Grid",
    "GridProblem",
    "NavigationFunctionPlan",
    "OpenLoop",
    "Outcome",
    "PDTracker",
    "Plan",
    "PurePursuit",
    "TriangulationField",
    "TriangulationPlan",
    "ValueFunction",
    "check_navigation_function",
    "dijkstra_like",
    "dijkstra_navigation",
    "policy",
    "policy_iteration",
    "rest_action",
    "value_iteration",
    "wavefront",
]
