"""Section III's feedback plans on estimated I-states (certainty equivalence) in MuJoCo.

The Kalman-filter cases of the puck and the lander live with their plans' tests; these
are the cars and the differential drive, on the UKF, the EKF and the full history.
"""

from __future__ import annotations

import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import run_rollout


@pytest.mark.parametrize(
    ("plan", "scenario", "filter_name"),
    [
        ("replanning", "dubins-corridor", "ukf"),
        ("navigation-function", "dubins-corridor", "ekf"),
        ("triangulation", "diff-drive-maze", "ekf"),
        ("pure-pursuit", "dubins-corridor", "history"),
    ],
)
def test_feedback_plan_reaches_the_goal_on_an_estimated_state(plan, scenario, filter_name):
    run = run_rollout(scenarios.load(scenario), plan=plan, filter=filter_name)
    r = run.rollout
    assert r.status == "goal", r.reason
    # The plan really ran on the estimate: it differs from the true state, a little.
    err = abs(r.estimates[:-1, :2] - r.states[:-1, :2]).max()
    assert 0.0 < err < 0.3
