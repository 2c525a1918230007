"""Plans by name, so that the CLI and suites can ask for ``--plan NAME``.

``make_plan(name, scenario, **params)`` builds a plan for a scenario; :data:`PLANS` is the
registry (:class:`wf_mujoco.registry.Registry`): each name with the capability tags it
needs of the system (``plan_requirements``) and its parameters, checked before it is
built. A plugin plan is a ``"package.module:attribute"`` reference or an entry point in
the group ``wf_mujoco.plans``: a factory ``factory(scenario, **params) -> Plan`` (a
:class:`~wf_mujoco.feedback.base.Plan` subclass whose constructor takes
``(scenario, **params)`` is one), with an optional ``requires`` attribute of tags.
Names:

- ``tracker``: the system's state-feedback tracker of the scenario's grid reference path
  (pure pursuit for the cars and the differential drive, PD for the double integrator
  and the lander);
- ``pure-pursuit`` and ``pd``: those trackers by name;
- ``open-loop``: the tracker's actions recorded on the simplified model, replayed
  blindly (the plan a model-based planner hands over without feedback);
- ``replanning``: the tracker, planning a new grid path from the current state whenever
  it leaves a tube around its path (parameters ``tube`` [m], ``min_interval`` [s]), or a
  new Section II planner's path (``planner = "rrt"``, ``budget`` [s] and ``iterations``
  per replan);
- ``navigation-function``: descent of the exact Euclidean cost-to-go (visibility graph)
  or its fast-marching approximation (``method = "fast-marching"``), Fig. 12, for the
  double integrator and the cars; for a goal pose, cars descend to a pre-goal point
  ``approach`` metres (default two turning radii) behind it and drive in along its heading;
- ``triangulation``: the constant-per-triangle (``smooth = false``) or blended vector
  field over a constrained triangulation of the free space, Fig. 11;
- ``planner``: a Section II planner's solution (``planner = "rrt" | "sst" | "lattice" |
  "cell-search" | ...``, ``budget`` [s], ``iterations``, ``seed``) replayed open loop
  (``execution = "open-loop"``) or tracked along its path (``"tracker"``);
- ``pipeline``: Fig. 1's decoupled pipeline: a geometric path, CasADi smoothing, time
  scaling, then a tracker (``tracker = "tvlqr" | "stanley" | "pure-pursuit"``); a step
  that fails names itself;
- ``trajopt``: one-shot trajectory optimisation (CasADi, ipopt), warm-started from the
  pipeline's trajectory, tracked by TVLQR (or replayed blindly: ``execution =
  "open-loop"``);
- ``mpc``: nonlinear model predictive control on f (III-C, "dynamic replanning as
  feedback"): N intervals of Δt by multiple shooting (CasADi, ipopt), re-solved every
  control period from the estimate, warm-started from the previous solution shifted,
  toward the grid path's reference (``reference = "path"``) or the goal (``"goal"``),
  obstacles as soft distance constraints with a ``margin``; the lander's thrusters
  relaxed to [0, 1]; a failed solve falls back to the previous solution, counted
  (:class:`~wf_mujoco.trajectory.mpc.NonlinearMPC`);
- ``sampling-mpc``: predictive sampling on the planner's nominal MuJoCo model: each
  period K action sequences (the previous best shifted, and Gaussian perturbations of
  its spline knots) rolled out with ``mujoco.rollout``, scored by the same cost, the
  best one's first action applied (:class:`~wf_mujoco.feedback.sampling_mpc.SamplingMPC`);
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

Every plan also takes ``model = "identified"`` (with an ``identification`` table): it is
then built, per world, on f identified in that world
(:mod:`wf_mujoco.assembly.identified`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from wf_mujoco.assembly.model_params import check_identifiable, split_model_params
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.navigation import NavigationFunctionPlan
from wf_mujoco.feedback.open_loop import OpenLoop, rest_action
from wf_mujoco.feedback.planned import planned_plan
from wf_mujoco.feedback.reference import (
    cruise_speed,
    disc_checker,
    pursuit_defaults,
    reference_path,
    system_tracker,
    turning_radius,
)
from wf_mujoco.feedback.sampling_mpc import SamplingMPC
from wf_mujoco.feedback.trackers import PDTracker, PurePursuit
from wf_mujoco.feedback.triangulation import TriangulationPlan
from wf_mujoco.feedback.value_iteration import SCENARIO_REQUIRES, scenario_value_function
from wf_mujoco.planning import PLANNERS
from wf_mujoco.registry import Entry, Registry, factory_parameters
from wf_mujoco.sensing.localize import Localize
from wf_mujoco.trajectory.mpc import NonlinearMPC
from wf_mujoco.trajectory.plans import pipeline_plan, trajopt_plan
from wf_mujoco.trajectory.tracking import TVLQR, Stanley

PLANS = Registry("plan", group="wf_mujoco.plans", skip=1)
"""Every plan by name: ``factory(scenario, **params) -> Plan``."""

TRACKED = ("wheeled|point-mass",)
"""What the system's tracker needs: wheels (pure pursuit) or a point mass (PD)."""


@PLANS.register("pure-pursuit", requires=("wheeled",), params_from=(PurePursuit,))
def _pure_pursuit(scenario, **params: Any) -> Plan:
    """Pure pursuit of the scenario's grid path (wheeled systems)."""
    defaults = pursuit_defaults(scenario)
    path = reference_path(scenario, approach=2.0 * defaults["lookahead"])
    return PurePursuit(scenario.system, path, **(defaults | params))


@PLANS.register("pd", requires=("point-mass",), params_from=(PDTracker,))
def _pd(scenario, **params: Any) -> Plan:
    """PD tracking of the scenario's grid path (point masses)."""
    return PDTracker(scenario.system, reference_path(scenario), **params)


@PLANS.register("tracker", requires=TRACKED, params_from=(PurePursuit, PDTracker))
def _tracker(scenario, **params: Any) -> Plan:
    """The system's tracker of the grid path: PD for point masses, else pure pursuit."""
    # By name, so that the chosen tracker's own parameters are checked.
    return PLANS.make(
        "pd" if "point-mass" in scenario.system.tags else "pure-pursuit", scenario, **params
    )


@PLANS.register("open-loop", requires=TRACKED, params_from=(PurePursuit, PDTracker))
def _open_loop(scenario, **params: Any) -> Plan:
    """The tracker's actions recorded on the simplified model, replayed blindly."""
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


@PLANS.register("replanning", requires=TRACKED, params_from=(PurePursuit, PDTracker))
def _replanning(
    scenario,
    *,
    tube: float = 0.5,
    min_interval: float = 1.0,
    planner: str | None = None,
    budget: float = 2.0,
    iterations: int | None = None,
    **params: Any,
) -> Plan:
    """The tracker, re-planning from the current state whenever it leaves a tube.

    With a Section II ``planner``, each replan has ``budget`` seconds and at most
    ``iterations`` iterations; give ``iterations`` (and a generous ``budget``) for
    rollouts that do not depend on the machine's speed.
    """
    from wf_mujoco.feedback.replanning import Replanner

    system = scenario.system
    approach = 0.0
    if "point-mass" not in system.tags:
        approach = 2.0 * (pursuit_defaults(scenario) | params)["lookahead"]

    def make_tracker(path):
        return system_tracker(scenario, path, **params)

    ix, iy = system.config_indices[:2]

    def plan_path(sc, state):
        if planner is None:  # the grid path of positions
            start = None if state is None else state[[ix, iy]]
            return reference_path(sc, approach=approach, start=start)
        from wf_mujoco.feedback.planned import solve_scenario

        state = sc.start if state is None else sc.system.wrap(state)
        # The planner's seed follows from the state, so a rollout replays exactly.
        seed = int(np.abs(np.round(1e3 * state)).sum()) % 2**31
        sol = solve_scenario(
            sc, planner, budget=budget, iterations=iterations, seed=seed, start=state
        )
        return sol.states[:, [ix, iy]]

    return Replanner(scenario, plan_path, make_tracker, tube=tube, min_interval=min_interval)


@PLANS.register(
    "navigation-function",
    requires=("car|point-mass", "planar", "!thrusters"),
    params_from=((NavigationFunctionPlan, 3),),
)
def _navigation(
    scenario,
    *,
    method: str = "exact",
    resolution: float | None = None,
    speed: float | None = None,
    **params: Any,
) -> Plan:
    """Fig. 12: descend the Euclidean cost-to-go of a disc as wide as the robot."""
    from wf_mujoco.feedback.navigation import ExactCostToGo, FastMarchingCostToGo
    from wf_mujoco.planning.grid import half_width

    system = scenario.system
    ix, iy = system.config_indices[:2]
    goal = scenario.goal.center[[ix, iy]]
    radius = 1.05 * half_width(scenario)
    h = system.heading_index
    steered = "steered" in system.tags
    if steered and np.isfinite(scenario.goal.tolerance[h]):
        # a goal pose: descend G to a pre-goal point, then drive straight along the heading
        approach = params.setdefault("approach", 2.0 * turning_radius(system))
        heading = float(scenario.goal.center[h])
        pre = goal - approach * np.array([np.cos(heading), np.sin(heading)])
        checker = disc_checker(scenario, radius)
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
        speed = cruise_speed(system)
    if steered:
        params.setdefault("lookahead", turning_radius(system))
    params.setdefault("slow_radius", 1.0)
    return NavigationFunctionPlan(ctg, system, speed, **params)


@PLANS.register(
    "triangulation",
    requires=("car|point-mass|differential", "planar", "!thrusters"),
    params_from=((TriangulationPlan, 4),),
)
def _triangulation(
    scenario, *, smooth: bool = True, speed: float | None = None, **params: Any
) -> Plan:
    """Fig. 11: a vector field over a triangulation of the free space, toward the goal."""
    from wf_mujoco.feedback.triangulation import TriangulationField
    from wf_mujoco.planning.grid import half_width

    system = scenario.system
    ix, iy = system.config_indices[:2]
    goal = scenario.goal.center[[ix, iy]]
    field = TriangulationField(scenario.workspace, goal, radius=1.05 * half_width(scenario))
    if speed is None:
        speed = cruise_speed(system)
    if "steered" in system.tags:
        params.setdefault("lookahead", turning_radius(system))
    return TriangulationPlan(field, system, speed, smooth, **params)


@PLANS.register(
    "value-iteration",
    requires=SCENARIO_REQUIRES,
    params_from=((scenario_value_function, 1),),
)
def _value_iteration(
    scenario,
    *,
    cells: list[int | None] | None = None,
    shape: list[int] | None = None,
    hold: float | None = None,
    **params: Any,
) -> Plan:
    """III.B: the greedy plan of eq. (8) on G* from value iteration over a grid on X.

    Grid, Δt and collision resolution default from the goal's size and the robot
    (``value_iteration.scenario_defaults``); ``cells`` (points per axis, ``shape`` is
    its older name) overrides them; the other parameters are those of
    ``scenario_value_function``. Obstacles are lifted into X: a step that collides
    anywhere along its motion costs ∞. Each action is held ``hold`` s (default Δt).
    """
    if shape is not None and cells is not None:
        raise ConfigError("value-iteration: pass cells or its older name shape, not both")
    vf = scenario_value_function(scenario, cells=cells if cells is not None else shape, **params)
    return vf.policy(hold)


@PLANS.register("planner", params_from=((planned_plan, 2),))
def _planner(scenario, *, planner: str = "rrt", **params: Any) -> Plan:
    """A Section II planner's solution, replayed open loop or tracked; the parameters
    that are not the plan's own go to the planner, checked by its registry first."""
    own, _ = factory_parameters(planned_plan, 2)
    PLANNERS.check(planner, {k: v for k, v in params.items() if k not in own})
    return planned_plan(scenario, planner, **params)


# The tracker's parameters go to TVLQR, Stanley or pure pursuit, by ``tracker``.
_TRACKER_CLASSES = (TVLQR, Stanley, PurePursuit)
PLANS.register("pipeline", pipeline_plan, requires=TRACKED, params_from=_TRACKER_CLASSES)
PLANS.register("trajopt", trajopt_plan, requires=TRACKED, params_from=_TRACKER_CLASSES)


@PLANS.register(
    "mpc",
    requires=("car|point-mass|differential", "planar", "!trailers"),
    params_from=((NonlinearMPC, 2),),
)
def _mpc(scenario, **params: Any) -> Plan:
    """III-C: nonlinear MPC on f (CasADi multiple shooting, ipopt), re-solved each period."""
    return NonlinearMPC(scenario, **params)


@PLANS.register("sampling-mpc", requires=("planar",), params_from=((SamplingMPC, 2),))
def _sampling_mpc(scenario, **params: Any) -> Plan:
    """III-C: predictive sampling on the planner's nominal MuJoCo model, each period."""
    return SamplingMPC(scenario, **params)


@PLANS.register("localize", requires=("wheeled",), params_from=((Localize, 2),))
def _localize(
    scenario, *, task: str = "replanning", task_params: dict | None = None, **params: Any
) -> Plan:
    """IV: resolve an ambiguous posterior (particle filter) first, then run ``task``."""
    if task == "localize" or task not in PLANS:
        raise ConfigError(
            f"plan 'localize': task {task!r} is not a plan to commit to; use one of "
            f"{', '.join(n for n in plan_names() if n != 'localize')}"
        )
    task_params = dict(task_params or {})
    PLANS.check(task, task_params)

    def commit(state: np.ndarray) -> Plan:
        # The task plan starts from the committed mode, as if it were the scenario's start.
        return make_plan(task, dataclasses.replace(scenario, start=state), **task_params)

    if "steered" in scenario.system.tags or "differential" in scenario.system.tags:
        defaults = pursuit_defaults(scenario)
        params = {"lookahead": defaults["lookahead"], "speed": defaults["speed"]} | params
    return Localize(scenario, commit, **params)


def plan_names() -> list[str]:
    """Names accepted by :func:`make_plan` (built-in and entry-point plugins)."""
    return PLANS.names()


def plan_entry(name: str) -> Entry:
    """The registry entry of plan ``name`` (a name or a ``module:attr`` reference)."""
    return PLANS.get(name)


def plan_supports(name: str, system) -> bool:
    """Whether plan ``name`` can drive ``system`` (its requirements hold for its tags)."""
    return PLANS.get(name).supports(system.tags)


def check_plan(name: str, system, params: dict[str, Any] | None = None) -> Entry:
    """ConfigError (one line) unless plan ``name`` exists, takes ``params`` and can drive
    ``system``; nothing is built. ``model`` and ``identification`` (any plan's, see
    :mod:`wf_mujoco.assembly.identified`) are checked here too."""
    model, options, own = split_model_params(params)
    entry = PLANS.check_for(
        name,
        system,
        own,
        verb="drive",
        instead="use 'tracker', which picks the system's tracker",
    )
    if model == "identified":
        check_identifiable(name, system, options)
    return entry


def make_plan(name: str, scenario, **params: Any) -> Plan:
    """Build the plan called ``name`` for ``scenario`` (``params`` go to its factory).

    The parameters and the system's capabilities are checked first (ConfigError naming
    the accepted parameters or the missing tags); a factory that returns something other
    than a Plan is refused.
    """
    entry = check_plan(name, scenario.system, params)
    model, _, params = split_model_params(params)
    if model == "identified":
        raise ConfigError(
            f"plan {name!r}: model = 'identified' needs the true world to identify f in; "
            "run it with run_rollout or in a suite (or build it with "
            "wf_mujoco.assembly.identified.identified_plan)"
        )
    plan = entry.factory(scenario, **params)
    if not isinstance(plan, Plan):
        raise ConfigError(
            f"plan {name!r} returned {type(plan).__name__}, not a wf_mujoco.feedback.Plan; "
            "a plan factory is factory(scenario, **params) -> Plan"
        )
    return plan
