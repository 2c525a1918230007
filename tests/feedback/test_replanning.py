"""Dynamic replanning (III.C): a new path from where the robot is, when it leaves the tube."""

from __future__ import annotations

import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_plan
from wf_mujoco.geometry import CollisionChecker, Disc, DiscFootprint, Workspace
from wf_mujoco.sensing import PerfectState
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.model_world import ModelWorld


def test_leaving_the_tube_replans_from_the_current_position():
    sc = scenarios.load("bug-trap")
    plan = make_plan("replanning", sc, tube=0.5)
    x = sc.start.copy()
    x[:2] += [0.0, 0.9]  # 0.9 m off the path's start, still inside the trap
    assert sc.is_free(x)
    plan.reset(1)
    plan.action(x[None], 0.0)
    assert plan.replans.tolist() == [1]
    np.testing.assert_allclose(plan.paths[0][0], x[:2])
    plan.action(x[None], 0.05)  # now on its new path: no replan
    assert plan.replans.tolist() == [1]


def test_new_obstacles_trigger_a_replan_around_them():
    sc = scenarios.load("open-field")
    plan = make_plan("replanning", sc)
    plan.reset(1)
    old = plan.paths[0]
    mid = old[len(old) // 2] if len(old) > 2 else old.mean(axis=0)
    blocked = Workspace(sc.workspace.bounds, (*sc.workspace.obstacles, Disc(tuple(mid), 1.5)))
    checker = CollisionChecker(blocked, sc.footprint, sc.system.config_indices)
    changed = type(sc)(**{**sc.__dict__, "workspace": blocked, "checker": checker})
    assert (
        not CollisionChecker(blocked, DiscFootprint(0.3), (0, 1)).check_trajectory(old, 0.05).free
    )
    plan.set_scenario(changed)
    plan.action(sc.start[None], 1.0)
    assert plan.replans.tolist() == [1]
    assert (
        CollisionChecker(blocked, DiscFootprint(0.3), (0, 1))
        .check_trajectory(plan.paths[0], 0.05)
        .free
    )


def test_replanner_reaches_the_goal_from_far_off_its_path():
    sc = scenarios.load("bug-trap")

    class Offset(ModelWorld):
        def reset(self, x0=None):
            super().reset(x0)
            self._x[:2] = [11.5, 11.0]  # started somewhere else in the trap

    r = execute(Offset(sc), make_plan("replanning", sc), PerfectState())
    assert r.success, r.reason
