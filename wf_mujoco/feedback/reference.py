"""The scenario's reference path and the system's tracker of it, chosen by capability.

The grid path of positions to the goal (kept away from walls where it fits) and the
tracker that follows it: pure pursuit for ``wheeled`` systems, PD for ``point-mass``
ones, with defaults from the system's scales (speed, turning radius, axle length).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wf_mujoco.errors import ConfigError, InfeasibleProblemError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.feedback.trackers import PDTracker, PurePursuit
from wf_mujoco.geometry import CollisionChecker, DiscFootprint
from wf_mujoco.registry import factory_parameters

__all__ = [
    "cruise_speed",
    "disc_checker",
    "pursuit_defaults",
    "reference_path",
    "system_tracker",
    "turning_radius",
]


def disc_checker(scenario, radius: float) -> CollisionChecker:
    """A collision checker of a disc of ``radius`` [m] in the scenario's workspace."""
    return CollisionChecker(scenario.workspace, DiscFootprint(radius), (0, 1))


def turning_radius(system) -> float:
    """L / tan φmax [m] of a ``steered`` system."""
    return float(system.wheelbase / np.tan(system.phi_max))


def cruise_speed(system) -> float:
    """A speed [m/s] the system's trackers drive at: 80 % of the car's top speed, 60 %
    of the differential drive's, 0.8 m/s for point masses."""
    if "differential" in system.tags:
        return 0.6 * system.wheel_speed_max * system.wheel_radius
    if "steered" in system.tags:
        return 0.8 * system.speed_max
    return 0.8


def reference_path(
    scenario, *, approach: float = 0.0, start: np.ndarray | None = None
) -> np.ndarray:
    """The grid path ``(K, 2)`` to the goal, kept away from walls where it can be.

    With ``approach`` > 0 and a heading-constrained goal, the path ends with a straight
    run of that length along the goal heading, so a tracker arrives facing the right way.
    ``start`` ``(2,)`` replaces the scenario's start position (for replanning).
    """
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
        checker = disc_checker(scenario, radius)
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


def pursuit_defaults(scenario) -> dict[str, float]:
    """Pure pursuit's ``lookahead`` [m], ``speed`` [m/s] and ``goal_tolerance`` [m] from
    the system's scales: two axle lengths or one turning radius ahead."""
    system = scenario.system
    tol = scenario.goal.tolerance[list(system.config_indices[:2])]
    if "differential" in system.tags:
        scale = 2.0 * system.axle_length
    elif "steered" in system.tags:
        scale = turning_radius(system)
    else:
        raise ConfigError(
            f"pure pursuit needs a steered or differential-drive system, not {system.name!r}"
        )
    # Stop halfway into the goal's tolerance: stopping on its boundary leaves an estimate
    # a few millimetres off outside the goal for good.
    stop = 0.5 * float(min(tol))
    return {"lookahead": float(scale), "speed": cruise_speed(system), "goal_tolerance": stop}


def system_tracker(scenario, path: np.ndarray, **params: Any) -> Plan:
    """The system's tracker of ``path`` ``(K, 2)``: PD for ``point-mass`` systems, pure
    pursuit (with :func:`pursuit_defaults`) for ``wheeled`` ones."""
    system = scenario.system
    if "point-mass" in system.tags:
        cls, defaults = PDTracker, {}
    elif "wheeled" in system.tags:
        cls, defaults = PurePursuit, pursuit_defaults(scenario)
    else:
        raise ConfigError(
            f"no path tracker for {system.name!r}: it is neither 'wheeled' nor 'point-mass' "
            f"(its tags: {', '.join(sorted(system.tags)) or 'none'})"
        )
    accepted, _ = factory_parameters(cls, 2)  # after (system, path)
    for key in params:
        if key not in accepted:
            raise ConfigError(
                f"the {cls.__name__} tracker of {system.name!r} has no parameter {key!r}; "
                f"accepted parameters: {', '.join(sorted(accepted))}"
            )
    return cls(system, path, **(defaults | params))
