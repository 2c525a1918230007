"""Planning under differential constraints (Section II).

The planner interface (``solve(problem, budget, rng) → Solution``), discrete-time models
with collision checks along each step, steering (Dubins, Reeds–Shepp, bang-bang),
metrics over X, and the grid shortest path the trackers use as a reference.
"""

from __future__ import annotations

from wf_mujoco.planning.base import (
    BUDGET_EXHAUSTED,
    SEARCH_EXHAUSTED,
    SOLVED,
    Budget,
    Planner,
    PlannerStats,
    PlanningProblem,
    Solution,
    replay,
)
from wf_mujoco.planning.bvp import DEFAULT_TIME_BOUNDS, BVPResult, BVPSolver
from wf_mujoco.planning.cell_search import CellGrid, CellSearch, CellSearchResult
from wf_mujoco.planning.grid import GridPath, grid_path
from wf_mujoco.planning.lattice import (
    DoubleIntegratorLattice,
    LatticePlanner,
    LatticeSearchResult,
    min_time_lower_bound,
)
from wf_mujoco.planning.metrics import (
    DoubleIntegratorTimeMetric,
    DubinsMetric,
    KDTreeIndex,
    Metric,
    ReedsSheppMetric,
    WeightedEuclidean,
    make_metric,
    metric_names,
    nearest,
    weighted_euclidean,
)
from wf_mujoco.planning.model import DiscreteTimeModel, Step
from wf_mujoco.planning.ompl_log import write_planning_log
from wf_mujoco.planning.primitives import (
    HeadingLattice,
    MotionPrimitive,
    PrimitiveLibrary,
    StateLatticePlanner,
)
from wf_mujoco.planning.reachability import Tree, reachability_tree
from wf_mujoco.planning.registry import PLANNERS, make_planner, planner_names, register_planner
from wf_mujoco.planning.ric import (
    InevitableCollision,
    RicStats,
    point_mass_accelerations,
    region_of_inevitable_collision,
)
from wf_mujoco.planning.rrt import (
    RRT,
    BackwardRRT,
    BidirectionalRRT,
    NearestNeighbors,
    ShootingConnect,
    default_connect,
)
from wf_mujoco.planning.sst import SST
from wf_mujoco.planning.steering import (
    BangBang,
    SteeringPath,
    SynchronisedBangBang,
    bang_bang,
    bang_bang_fixed_time,
    bang_bang_synchronised,
    bang_bang_time,
    bang_bang_window,
    double_integrator_min_time,
    dubins,
    dubins_distance,
    dubins_length,
    reeds_shepp,
    reeds_shepp_distance,
)

__all__ = [
    "BUDGET_EXHAUSTED",
    "DEFAULT_TIME_BOUNDS",
    "PLANNERS",
    "RRT",
    "SEARCH_EXHAUSTED",
    "SOLVED",
    "SST",
    "BVPResult",
    "BVPSolver",
    "BackwardRRT",
    "BangBang",
    "BidirectionalRRT",
    "Budget",
    "CellGrid",
    "CellSearch",
    "CellSearchResult",
    "DiscreteTimeModel",
    "DoubleIntegratorLattice",
    "DoubleIntegratorTimeMetric",
    "DubinsMetric",
    "GridPath",
    "HeadingLattice",
    "InevitableCollision",
    "KDTreeIndex",
    "LatticePlanner",
    "LatticeSearchResult",
    "Metric",
    "MotionPrimitive",
    "NearestNeighbors",
    "Planner",
    "PlannerStats",
    "PlanningProblem",
    "PrimitiveLibrary",
    "ReedsSheppMetric",
    "RicStats",
    "ShootingConnect",
    "Solution",
    "StateLatticePlanner",
    "SteeringPath",
    "Step",
    "SynchronisedBangBang",
    "Tree",
    "WeightedEuclidean",
    "bang_bang",
    "bang_bang_fixed_time",
    "bang_bang_synchronised",
    "bang_bang_time",
    "bang_bang_window",
    "default_connect",
    "double_integrator_min_time",
    "dubins",
    "dubins_distance",
    "dubins_length",
    "grid_path",
    "make_metric",
    "make_planner",
    "metric_names",
    "min_time_lower_bound",
    "nearest",
    "planner_names",
    "point_mass_accelerations",
    "reachability_tree",
    "reeds_shepp",
    "reeds_shepp_distance",
    "region_of_inevitable_collision",
    "register_planner",
    "replay",
    "weighted_euclidean",
    "write_planning_log",
]
