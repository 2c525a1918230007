"""Fig. 1's decoupled pipeline and the one-shot alternative, as Plans by name.

``pipeline``: Step 1 a geometric path, Step 2 smoothing, Step 3 time scaling, Step 4 a
tracker. ``trajopt``: trajectory optimisation in one shot (warm-started from the
pipeline's trajectory when it exists), then the same tracker. A step that fails raises
:class:`~wf_mujoco.errors.InfeasibleProblemError` whose message names the step and the
solver's status ("step 2 (smoothing) failed: Infeasible_Problem_Detected"), so a suite
records every rollout of that task as failed with that reason.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError, InfeasibleProblemError
from wf_mujoco.feedback.base import Plan


def speed_limits(system) -> tuple[float, float]:
    """Cruise speed [m/s] and acceleration [m/s²] bounds for time scaling ``system``, by
    its tags: "thrusters" (the lander) 1.0 m/s and 0.2 m/s²; another "point-mass" (the
    double integrator) 0.8 speed_max (2 m/s when unbounded) and 0.5 accel_max;
    "differential" 0.6 of the wheels' top speed and 0.5 m/s²; else (the cars) 0.8
    speed_max and 0.5 m/s²."""
    tags = system.tags
    if "thrusters" in tags:
        return 1.0, 0.2
    if "point-mass" in tags:
        a = float(system.accel_max)
        v = float(system.speed_max) if np.isfinite(system.speed_max) else 2.0
        return 0.8 * v, 0.5 * a
    if "differential" in tags:
        return 0.6 * system.wheel_speed_max * system.wheel_radius, 0.5
    return 0.8 * float(system.speed_max), 0.5


def pipeline_trajectory(
    scenario,
    *,
    method: str = "auto",
    samples: int = 100,
    v_max: float | None = None,
    a_max: float | None = None,
    a_lat_max: float | None = 0.5,
    rng: np.random.Generator | None = None,
):
    """Steps 1–3 for ``scenario``: returns ``(path τ, SmoothResult, timed Trajectory)``.

    Raises:
        InfeasibleProblemError: naming the step that failed and why.
    """
    from wf_mujoco.trajectory.smoothing import geometric_path, smooth_path
    from wf_mujoco.trajectory.time_scaling import time_scale

    system = scenario.system
    try:
        tau = geometric_path(scenario, method=method, rng=rng)
    except InfeasibleProblemError as exc:
        raise InfeasibleProblemError(f"step 1 (geometric path) failed: {exc}") from None
    smooth = smooth_path(scenario, tau, samples=samples)
    if not smooth.success:
        raise InfeasibleProblemError(f"step 2 (smoothing) failed: {smooth.status}")
    v_default, a_default = speed_limits(system)
    angles = tuple(system.angle_indices) if system.heading_index is not None else ()
    path = smooth.poses if angles else smooth.path
    timed = time_scale(
        path,
        v_max or v_default,
        a_max or a_default,
        a_lat_max,
        angle_indices=angles[:1],
    )
    if not np.isfinite(timed.duration) or timed.duration <= 0:
        raise InfeasibleProblemError(
            f"step 3 (time scaling) failed: duration {timed.duration} s under "
            f"v_max={v_max or v_default}, a_max={a_max or a_default}"
        )
    return tau, smooth, timed


def pipeline_plan(
    scenario,
    *,
    tracker: str = "tvlqr",
    method: str = "auto",
    samples: int = 100,
    v_max: float | None = None,
    a_max: float | None = None,
    seed: int = 0,
    **tracker_params: Any,
) -> Plan:
    """The decoupled pipeline of Fig. 1 for ``scenario``, tracked by ``tracker``."""
    from wf_mujoco.trajectory.tracking import trajectory_plan

    rng = np.random.default_rng(seed)
    _, smooth, timed = pipeline_trajectory(
        scenario, method=method, samples=samples, v_max=v_max, a_max=a_max, rng=rng
    )
    period = scenario.true_world.control_period
    plan = trajectory_plan(
        scenario.system, timed, tracker=tracker, dt=period, x0=scenario.start, **tracker_params
    )
    plan.name = f"pipeline/{tracker}"
    plan.smoothing = smooth
    return plan


def trajopt_plan(
    scenario,
    *,
    intervals: int = 100,
    objective: str = "time",
    tracker: str = "tvlqr",
    warm: str = "pipeline",
    seed: int = 0,
    execution: str = "tracker",
    **tracker_params: Any,
) -> Plan:
    """One-shot trajectory optimisation of ``scenario``, tracked by TVLQR
    (``execution = "tracker"``) or replayed blindly (``"open-loop"``: the optimised
    actions at each control period's midpoint, whatever is observed).

    ``warm`` = "pipeline" starts ipopt from the pipeline's trajectory (falling back to a
    cold start when a pipeline step fails), "none" starts cold.
    """
    from wf_mujoco.trajectory.tracking import TVLQR, system_trajectory
    from wf_mujoco.trajectory.trajopt import TrajectoryOptimizer

    if warm not in ("pipeline", "none"):
        raise ConfigError(f"unknown warm start {warm!r}; use 'pipeline' or 'none'")
    if tracker != "tvlqr":
        raise ConfigError("trajopt plans track their optimised trajectory with 'tvlqr'")
    if execution not in ("tracker", "open-loop"):
        raise ConfigError(f"unknown execution {execution!r}; use 'tracker' or 'open-loop'")
    if execution == "open-loop" and tracker_params:
        raise ConfigError(
            f"trajopt: {', '.join(sorted(tracker_params))} are tracker parameters, which an "
            "open-loop execution has none of; drop them or use execution = 'tracker'"
        )
    system = scenario.system
    period = scenario.true_world.control_period
    guess = None
    if warm == "pipeline":
        try:
            _, _, timed = pipeline_trajectory(scenario, rng=np.random.default_rng(seed))
            guess = system_trajectory(system, timed, period, x0=scenario.start, rest=0.05)
        except InfeasibleProblemError:
            guess = None
    opt = TrajectoryOptimizer.from_scenario(scenario, intervals=intervals, objective=objective)
    result = opt.solve(scenario.start, scenario.goal.center, warm_start=guess)
    if not result.success:
        raise InfeasibleProblemError(f"trajectory optimisation failed: {result.status}")
    traj = result.trajectory(system)
    if execution == "open-loop":
        from wf_mujoco.feedback.open_loop import OpenLoop, rest_action
        from wf_mujoco.planning.base import replay

        count = max(1, round(traj.duration / period))
        actions = traj.action_at((np.arange(count) + 0.5) * period)
        reference = replay(system, scenario.start, actions, np.full(count, period))
        plan = OpenLoop(actions, period, final_action=rest_action(system), reference=reference)
        plan.name = "trajopt/open-loop"
        plan.optimisation = result
        return plan
    plan = TVLQR(system, traj, dt=period, **tracker_params)
    plan.name = "trajopt/tvlqr"
    plan.optimisation = result
    return plan
