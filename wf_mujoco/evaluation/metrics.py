"""Per-rollout metrics of a suite (the :data:`~wf_mujoco.evaluation.records.METRICS`)."""

from __future__ import annotations

import math

import numpy as np

from wf_mujoco.geometry.paths import distance_to_polyline
from wf_mujoco.sim.executor import Rollout


def rollout_metrics(rollout: Rollout, scenario, reference: np.ndarray | None) -> dict:
    """Every metric of one rollout (NaN where one does not apply).

    Args:
        rollout: the record.
        scenario: its Scenario.
        reference: ``(K, 2)`` positions of the plan's reference path, or None.
    """
    base = rollout.metrics(scenario)
    system = scenario.system
    ix, iy = system.config_indices[:2]
    finite = np.isfinite(rollout.states).all(axis=1)
    xy = rollout.states[finite][:, [ix, iy]]
    tracking = (
        float(distance_to_polyline(xy, reference).mean())
        if reference is not None and len(xy)
        else math.nan
    )
    return {
        "success": float(rollout.success),
        "collided": float(rollout.collided),
        "time_to_goal": float(rollout.times[-1]) if rollout.success else math.nan,
        "final_error": base["final_error"],
        "path_length": base["path_length"],
        "control_effort": base["control_effort"],
        "tracking_error": tracking,
        "constraint_violations": float(rollout.info.get("constraint_violations", math.nan)),
        "estimation_error": base["estimation_error"],
        "nees": float(rollout.info.get("nees", math.nan)),
    }


def suite_status(rollout: Rollout) -> str:
    """The store's status of a rollout: ok, failed (collision, time-out), diverged, or error
    (stopped at the wall-time limit)."""
    if rollout.success:
        return "ok"
    return {"diverged": "diverged", "time-limit": "error"}.get(rollout.status, "failed")
