"""Value-iteration plans by name (eq. (8) on G* of eqs. (9)–(10)), executed in MuJoCo.

Each plan is built from the scenario alone (grid, Δt and U_d from the goal's size and the
robot, see ``value_iteration.scenario_defaults``) and must bring the true-world robot
into the goal region without touching an obstacle.
"""

from __future__ import annotations

import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.world import TrueWorld


def _closed_loop(name: str, filter_name: str = "perfect", **params):
    sc = scenarios.load(name)
    plan = make_plan("value-iteration", sc, **params)
    world = TrueWorld(sc, seed=0)
    rollout = execute(world, plan, make_filter(filter_name, world))
    return sc, plan, rollout


def _assert_reached_without_collision(sc, plan, rollout, predicted_slack: float):
    assert rollout.success, rollout.reason
    assert sc.in_goal(rollout.states[-1])
    assert np.all(sc.is_free(rollout.states)), "a true state touched an obstacle"
    # The time to the goal is the model's G*(x_I) up to model mismatch and the grid.
    g_start = plan.value_function(sc.start[None])[0]
    assert np.isfinite(g_start)
    assert rollout.times[-1] < predicted_slack * g_start + 5.0, (rollout.times[-1], g_start)


def test_reeds_shepp_car_parallel_parks_without_touching_a_car_or_the_curb():
    """The known failure this guards: with only step endpoints checked, the plan reversed
    into a wall; every step is now checked along its arc. Measured: goal at 15.4 s
    (G*(x_I) = 13.4 s; 15.9 s and 13.6 s under the strict ∞ rule), 222 k states, ~5 s
    to plan."""
    sc, plan, rollout = _closed_loop("parallel-parking")
    _assert_reached_without_collision(sc, plan, rollout, 1.5)
    assert np.any(rollout.actions[:, 0] < 0), "the car parks by reversing"


def test_endpoint_checks_alone_would_allow_steps_through_the_parked_cars():
    from wf_mujoco.feedback._vi_grid import scenario_grid
    from wf_mujoco.feedback._vi_model import build_model
    from wf_mujoco.feedback.value_iteration import scenario_defaults

    sc = scenarios.load("parallel-parking")
    grid = scenario_grid(sc, spacing=[0.4, 0.25, 0.12], cells=[31, 21, None])
    dt = 4 * grid.spacing[2] * sc.system.turning_radius  # long steps: 1.8 m arcs
    kw = dict(dt=dt, goal=sc.goal, is_free=sc.checker)
    ends = build_model(sc.system, grid, **kw)
    along = build_model(sc.system, grid, collision_resolution=0.1, **kw)
    assert scenario_defaults(sc)["dt"] is None
    assert np.isfinite(along.cost).sum() < np.isfinite(ends.cost).sum()
    assert np.all(np.isfinite(ends.cost)[np.isfinite(along.cost)])


def test_differential_drive_finds_its_way_through_the_maze():
    """Measured: goal at 54.7 s (G*(x_I) = 54.2 s), 123 k states, ~1.2 s to plan."""
    sc, plan, rollout = _closed_loop("diff-drive-maze")
    _assert_reached_without_collision(sc, plan, rollout, 1.3)


def test_lander_lands_in_the_canyon_on_kalman_estimates():
    """4-D grid (61 × 85 × 9 × 9, 420 k states), throttles that change the velocity by
    one cell per step. Measured: landed at 16.4 s (G*(x_I) = 11.8 s; 19.5 s and 12.1 s
    under the strict ∞ rule), ~5 s to plan."""
    sc, plan, rollout = _closed_loop("canyon-landing", "kalman")
    _assert_reached_without_collision(sc, plan, rollout, 2.0)
    assert plan.value_function.grid.shape[1] < 100  # a coarse grid from the goal's size
