"""Plans by name, so that the CLI and suites can ask for ``--plan NAME``.

``make_plan(name, scenario, **params)`` builds a plan for a scenario. Names:

- ``tracker``: the system's state-feedback tracker of the scenario's grid reference path
  (pure pursuit for the cars and the differential drive, PD for the double integrator
  and the lander);
- ``pure-pursuit`` and ``pd``: those trackers by name;
- ``open-loop``: the tracker's actions recorded on the simplified model, replayed
  blindly (the plan a model-based planner hands over without feedback);
- ``replanning``: the tracker, planning a new grid path from the current state whenever
  it leaves a tube around its path (parameters ``tube`` [m], ``min_interval`` [s]), or a
  new Section II planner's path (``planner = "rrt"``, ``budget`` [s] per replan);
- ``navigation-function``: descent of the exact Euclidean cost-to-go (visibility graph)
  or its fast-marching approximation (``method = "fast-marching"``), Fig. 12, for the
  double integrator and the cars; for a goal pose, cars descend to a pre-goal point
  ``approach`` metres (default two turning radii) behind it and drive in along its heading;
- ``triangulation``: the constant-per-triangle (``smooth = false``) or blended vector
  field over a constrained triangulation of the free space, Fig. 11;
- ``planner``: a Section II planner's solution (``planner = "rrt" | "sst" | "lattice" |
  "cell-search" | ...``, ``budget`` [s], ``seed``) replayed open loop
  (``execution = "open-loop"``) or tracked along its path (``"tracker"``);
- ``pipeline``: Fig. 1's decoupled pipeline: a geometric path, CasADi smoothing, time
  scaling, then a tracker (``tracker = "tvlqr" | "stanley" | "pure-pursuit"``); a step
  that fails names itself;
- ``trajopt``: one-shot trajectory optimisation (CasADi, ipopt), warm-started from the
  pipeline's trajectory, tracked by TVLQR;
- ``value-iteration``: the greedy plan of eq. (8) on the cost-to-go G* computed by value
  iteration with multilinear interpolation, eqs. (9)–(10), for the planar double
  integrator, the cars, the differential drive and the lander (parameters ``cells``,
  ``dt``, ``speed_bound``, ``stage_cost``, ``tol``, ``max_iterations``,
  ``collision_resolution``, ``dtype``, ``threads``, ``hold``);
- ``localize``: a plan over the particle filter's whole posterior (Section IV): while it
  has several modes, drive to the nearest place where they predict different readings,
  then commit to ``task`` (a plan name, default ``replanning``: it re-plans should the
  estimate jump after the commit; with ``task_params``) built from the winning mode
  (parameters of :class:`~wf_mujoco.sensing.localize.Localize`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError, UnknownNameError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.open_loop import OpenLoop, rest_action
from wf_mujoco.feedback.trackers import PDTracker, PurePursuit

PURSUIT_SYSTEMS = ("simple-car", "dubins", "reeds-shepp", "car-trailers", "diff-drive")
PD_SYSTEMS = ("double-integrator", "lander")


def reference_path(
    scenario, *, approach: float = 0.0, start: np.ndarray | None = None
) -> np.ndarray:
    """The grid path ``(K, 2)`` to the goal, kept away from walls where it can be.

    With ``approach`` > 0 and a heading-constrained goal, the path ends with a straight
    run of that length along the goal heading, so a tracker arrives facing the right way.
    ``start`` ``(2,)`` replaces the scenario's start position (for replanning).
    """
    from wf_mujoco.errors import InfeasibleProblemError
    from wf_mujoco.planning import grid_path
    from wf_mujoco.planning.grid import half_width

    system, goal = scenario.system, scenario.goal
    ix, iy = system.config_indices[:2]
    end = goal.center[[ix, iy]]
    h = system.heading_index
    pre = None
    if approach > 0 and h is not None and np.isfinite(goal.tolerance[h]):
        heading = np.array([np.cos(goal.center[h]), np.sin(goal.center[h])])
        pre = end - approach * heading
    for margin in (2.0, 1.5, 1.25, 1.05):  # a wide berth first, then as tight as it fits
        radius = margin * half_width(scenario)
        checker = _disc_checker(scenario, radius)
        approaches = [pre] if pre is not None and checker.is_free(pre) else []
        for target in [*approaches, None]:
            try:
                found = grid_path(scenario, clearance_radius=radius, goal=target, start=start)
                path = found.points
            except InfeasibleProblemError:
                continue
            if target is None:
                return path
            if checker.check_trajectory(np.stack([target, end]), 0.05).free:
                return np.vstack([path, end])
    return grid_path(scenario, start=start).points


def _disc_checker(scenario, radius: float):
    from wf_mujoco.geometry import CollisionChecker, DiscFootprint

    return CollisionChecker(scenario.workspace, DiscFootprint(radius), (0, 1))


def _turning_radius(system) -> float:
    return float(system.wheelbase / np.tan(system.phi_max))


def _pure_pursuit(scenario, **params: Any) -> Plan:
    if scenario.system.name not in PURSUIT_SYSTEMS:
        raise ConfigError(
            f"pure-pursuit steers wheeled robots ({', '.join(PURSUIT_SYSTEMS)}), not "
            f"{scenario.system.name!r}; use plan 'pd' or 'tracker'"
        )
    defaults = _pursuit_defaults(scenario)
    path = reference_path(scenario, approach=2.0 * defaults["lookahead"])
    return PurePursuit(scenario.system, path, **(defaults | params))


def _pursuit_defaults(scenario) -> dict[str, float]:
    system = scenario.system
    tol = scenario.goal.tolerance[list(system.config_indices[:2])]
    if system.name == "diff-drive":
        speed = 0.6 * system.wheel_speed_max * system.wheel_radius
        scale = 2.0 * system.axle_length
    else:
        speed = 0.8 * system.speed_max
        scale = 1.0 * _turning_radius(system)
    # Stop halfway into the goal's tolerance: stopping on its boundary leaves an estimate
    # a few millimetres off outside the goal for good.
    stop = 0.5 * float(min(tol))
    return {"lookahead": float(scale), "speed": float(speed), "goal_tolerance": stop}


def _pd(scenario, **params: Any) -> Plan:
    if scenario.system.name not in PD_SYSTEMS:
        raise ConfigError(
            f"pd drives point masses ({', '.join(PD_SYSTEMS)}), not {scenario.system.name!r}; "
            "use plan 'pure-pursuit' or 'tracker'"
        )
    return PDTracker(scenario.system, reference_path(scenario), **params)


def _tracker(scenario, **params: Any) -> Plan:
    if scenario.system.name in PD_SYSTEMS:
        return _pd(scenario, **params)
    return _pure_pursuit(scenario, **params)


def _open_loop(scenario, **params: Any) -> Plan:
    import dataclasses

    from wf_mujoco.geometry import GoalRegion
    from wf_mujoco.sensing.base import PerfectState
    from wf_mujoco.sim.executor import execute
    from wf_mujoco.sim.model_world import ModelWorld

    # Recorded until the model is halfway into the goal's tolerance, not on its boundary,
    # which the true world would miss by any drift at all.
    goal = scenario.goal
    inner = GoalRegion(goal.center, 0.5 * goal.tolerance, goal.angle_indices)
    world = ModelWorld(dataclasses.replace(scenario, goal=inner))
    rollout = execute(world, _tracker(scenario, **params), PerfectState())
    return OpenLoop(
        rollout.actions,
        world.control_period,
        final_action=rest_action(scenario.system),
        reference=rollout.states,
    )


def _replanning(
    scenario,
    *,
    tube: float = 0.5,
    min_interval: float = 1.0,
    planner: str | None = None,
    budget: float = 2.0,
    **params: Any,
) -> Plan:
    from wf_mujoco.feedback.replanning import Replanner

    system = scenario.system
    if system.name in PD_SYSTEMS:

        def make_tracker(path):
            return PDTracker(system, path, **params)

        approach = 0.0
    else:
        defaults = _pursuit_defaults(scenario) | params
        approach = 2.0 * defaults["lookahead"]

        def make_tracker(path):
            return PurePursuit(system, path, **defaults)

    ix, iy = system.config_indices[:2]

    def plan_path(sc, state):
        if planner is None:  # the grid path of positions
            start = None if state is None else state[[ix, iy]]
            return reference_path(sc, approach=approach, start=start)
        from wf_mujoco.feedback.planned import solve_scenario

        state = sc.start if state is None else sc.system.wrap(state)
        # The planner's seed follows from the state, so a rollout replays exactly.
        seed = int(np.abs(np.round(1e3 * state)).sum()) % 2**31
        sol = solve_scenario(sc, planner, budget=budget, seed=seed, start=state)
        return sol.states[:, [ix, iy]]

    return Replanner(scenario, plan_path, make_tracker, tube=tube, min_interval=min_interval)


NAVIGATION_SYSTEMS = ("double-integrator", "simple-car", "dubins", "reeds-shepp")


def _navigation(
    scenario,
    *,
    method: str = "exact",
    resolution: float | None = None,
    speed: float | None = None,
    **params: Any,
) -> Plan:
    """Fig. 12: descend the Euclidean cost-to-go of a disc as wide as the robot."""
    from wf_mujoco.feedback.navigation import (
        ExactCostToGo,
        FastMarchingCostToGo,
        NavigationFunctionPlan,
    )
    from wf_mujoco.planning.grid import half_width

    system = scenario.system
    if system.name not in NAVIGATION_SYSTEMS:
        raise ConfigError(
            f"navigation-function plans drive {', '.join(NAVIGATION_SYSTEMS)}, not "
            f"{system.name!r}; use 'tracker'"
        )
    ix, iy = system.config_indices[:2]
    goal = scenario.goal.center[[ix, iy]]
    radius = 1.05 * half_width(scenario)
    h = system.heading_index
    if system.name != "double-integrator" and np.isfinite(scenario.goal.tolerance[h]):
        # a goal pose: descend G to a pre-goal point, then drive straight along the heading
        approach = params.setdefault("approach", 2.0 * _turning_radius(system))
        heading = float(scenario.goal.center[h])
        pre = goal - approach * np.array([np.cos(heading), np.sin(heading)])
        checker = _disc_checker(scenario, radius)
        if approach > 0 and checker.check_trajectory(np.stack([pre, goal]), 0.05).free:
            params["goal_heading"], goal = heading, pre
        else:
            params["approach"] = 0.0
    if method == "exact":
        ctg = ExactCostToGo(scenario.workspace, goal, radius=radius)
    elif method == "fast-marching":
        xmin, _, xmax, _ = scenario.workspace.bounds
        res = resolution or (xmax - xmin) / 200.0
        ctg = FastMarchingCostToGo(scenario.workspace, goal, res, radius=radius)
    else:
        raise ConfigError(f"unknown method {method!r}; use 'exact' or 'fast-marching'")
    if speed is None:
        speed = 0.8 if system.name == "double-integrator" else 0.8 * system.speed_max
    if system.name != "double-integrator":
        params.setdefault("lookahead", _turning_radius(system))
    params.setdefault("slow_radius", 1.0)
    return NavigationFunctionPlan(ctg, system, speed, **params)


TRIANGULATION_SYSTEMS = (*NAVIGATION_SYSTEMS, "diff-drive")


def _triangulation(
    scenario, *, smooth: bool = True, speed: float | None = None, **params: Any
) -> Plan:
    """Fig. 11: a vector field over a triangulation of the free space, toward the goal."""
    from wf_mujoco.feedback.triangulation import TriangulationField, TriangulationPlan
    from wf_mujoco.planning.grid import half_width

    system = scenario.system
    if system.name not in TRIANGULATION_SYSTEMS:
        raise ConfigError(
            f"triangulation plans drive {', '.join(TRIANGULATION_SYSTEMS)}, not "
            f"{system.name!r}; use 'tracker'"
        )
    ix, iy = system.config_indices[:2]
    goal = scenario.goal.center[[ix, iy]]
    field = TriangulationField(scenario.workspace, goal, radius=1.05 * half_width(scenario))
    if speed is None:
        if system.name == "diff-drive":
            speed = 0.6 * system.wheel_speed_max * system.wheel_radius
        elif system.name == "double-integrator":
            speed = 0.8
        else:
            speed = 0.8 * system.speed_max
    if system.name not in ("double-integrator", "diff-drive"):
        params.setdefault("lookahead", _turning_radius(system))
    return TriangulationPlan(field, system, speed, smooth, **params)


VALUE_ITERATION_SYSTEMS = (
    "double-integrator",
    "simple-car",
    "dubins",
    "reeds-shepp",
    "diff-drive",
    "lander",
)


def _value_iteration(
    scenario,
    *,
    cells: list[int | None] | None = None,
    shape: list[int] | None = None,
    dt: float | None = None,
    speed_bound: float | None = None,
    stage_cost: str = "time",
    tol: float = 1e-6,
    max_iterations: int = 5000,
    collision_resolution: float | None = None,
    dtype: str = "float64",
    threads: int | None = None,
    hold: float | None = None,
) -> Plan:
    """III.B: the greedy plan of eq. (8) on G* from value iteration over a grid on X.

    Grid, Δt and collision resolution default from the goal's size and the robot
    (``value_iteration.scenario_defaults``); ``cells`` (points per axis, ``shape`` is
    its older name) overrides them. Obstacles are lifted into X: a step that collides
    anywhere along its motion costs ∞. Each action is held ``hold`` s (default Δt).
    """
    from wf_mujoco.feedback.value_iteration import scenario_value_function

    if shape is not None and cells is not None:
        raise ConfigError("value-iteration: pass cells or its older name shape, not both")
    vf = scenario_value_function(
        scenario,
        cells=cells if cells is not None else shape,
        dt=dt,
        speed_bound=speed_bound,
        stage_cost=stage_cost,
        tol=tol,
        max_iterations=max_iterations,
        collision_resolution=collision_resolution,
        dtype=dtype,
        threads=threads,
    )
    return vf.policy(hold)


def _planner(scenario, *, planner: str = "rrt", **params: Any) -> Plan:
    from wf_mujoco.feedback.planned import planned_plan

    return planned_plan(scenario, planner, **params)


def _pipeline(scenario, **params: Any) -> Plan:
    from wf_mujoco.trajectory.plans import pipeline_plan

    return pipeline_plan(scenario, **params)


def _trajopt(scenario, **params: Any) -> Plan:
    from wf_mujoco.trajectory.plans import trajopt_plan

    return trajopt_plan(scenario, **params)


def _localize(
    scenario, *, task: str = "replanning", task_params: dict | None = None, **params: Any
) -> Plan:
    """IV: resolve an ambiguous posterior (particle filter) first, then run ``task``."""
    import dataclasses

    from wf_mujoco.sensing.localize import Localize

    if task == "localize" or task not in PLANS:
        raise ConfigError(
            f"plan 'localize': task {task!r} is not a plan to commit to; use one of "
            f"{', '.join(n for n in plan_names() if n != 'localize')}"
        )
    task_params = dict(task_params or {})

    def commit(state: np.ndarray) -> Plan:
        # The task plan starts from the committed mode, as if it were the scenario's start.
        return make_plan(task, dataclasses.replace(scenario, start=state), **task_params)

    if scenario.system.name in PURSUIT_SYSTEMS:
        defaults = _pursuit_defaults(scenario)
        params = {"lookahead": defaults["lookahead"], "speed": defaults["speed"]} | params
    return Localize(scenario, commit, **params)


PLANS: dict[str, Callable[..., Plan]] = {
    "tracker": _tracker,
    "pure-pursuit": _pure_pursuit,
    "pd": _pd,
    "open-loop": _open_loop,
    "replanning": _replanning,
    "navigation-function": _navigation,
    "triangulation": _triangulation,
    "planner": _planner,
    "pipeline": _pipeline,
    "trajopt": _trajopt,
    "value-iteration": _value_iteration,
    "localize": _localize,
}


SUPPORTED: dict[str, tuple[str, ...]] = {
    "pure-pursuit": PURSUIT_SYSTEMS,
    "pd": PD_SYSTEMS,
    "navigation-function": NAVIGATION_SYSTEMS,
    "triangulation": TRIANGULATION_SYSTEMS,
    "value-iteration": VALUE_ITERATION_SYSTEMS,
    "localize": PURSUIT_SYSTEMS,
}


def plan_supports(name: str, system_name: str) -> bool:
    """Whether plan ``name`` can drive the system ``system_name`` (others drive every one)."""
    return system_name in SUPPORTED.get(name, (system_name,))


def plan_names() -> list[str]:
    """Names accepted by :func:`make_plan`."""
    return sorted(PLANS)


def make_plan(name: str, scenario, **params: Any) -> Plan:
    """Build the plan called ``name`` for ``scenario`` (``params`` go to its constructor)."""
    if name not in PLANS:
        raise UnknownNameError("plan", name, plan_names())
    try:
        return PLANS[name](scenario, **params)
    except TypeError as exc:
        raise ConfigError(f"plan {name!r}: bad parameters ({exc})") from None
