"""Per-rollout metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.evaluation.metrics import rollout_metrics, suite_status
from wf_mujoco.feedback import Plan
from wf_mujoco.geometry import distance_to_polyline
from wf_mujoco.sensing import PerfectState
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.model_world import ModelWorld


def test_distance_to_polyline():
    path = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]])
    pts = np.array([[2.0, 1.0], [5.0, 1.5], [-3.0, 4.0], [4.0, 3.0]])
    np.testing.assert_allclose(distance_to_polyline(pts, path), [1.0, 1.0, 5.0, 0.0])


class Straight(Plan):
    def action(self, eta, t):
        return np.tile([1.0, 0.0], (len(eta), 1))


def test_metrics_of_a_straight_drive():
    sc = scenarios.load("open-field")  # start (3, 3, 0)
    r = execute(ModelWorld(sc), Straight(), PerfectState(), horizon=2.0)
    ref = np.array([[3.0, 4.0], [30.0, 4.0]])  # a line 1 m to the left
    m = rollout_metrics(r, sc, ref)
    assert m["success"] == 0.0 and m["collided"] == 0.0 and math.isnan(m["time_to_goal"])
    assert math.isclose(m["path_length"], 2.0) and math.isclose(m["control_effort"], 2.0)
    assert math.isclose(m["tracking_error"], 1.0)
    assert m["constraint_violations"] == 0.0 and math.isnan(m["nees"])
    assert m["estimation_error"] == 0.0
    assert suite_status(r) == "failed"
