"""The composition layer: rollouts assembled from names.

Plans (:func:`make_plan`, :data:`PLANS`), filters (:func:`make_filter`, :data:`FILTERS`)
and worlds by name, with their capability checks, plugins (``"package.module:attr"``
references and the ``wf_mujoco.*`` entry-point groups), one rollout by names
(:func:`run_rollout`, :func:`render_run`) and a suite cell's rollouts (:mod:`.cells`).
It sits above the tutorial's algorithms (feedback, sensing, trajectory, planning) and
the true world (sim), and below evaluation.

>>> from wf_mujoco import scenarios
>>> from wf_mujoco.assembly import make_filter, make_plan
>>> from wf_mujoco.sim import TrueWorld, execute
>>> sc = scenarios.load("bug-trap")
>>> world = TrueWorld(sc, seed=1)
>>> execute(world, make_plan("tracker", sc), make_filter("kalman", world)).status
'goal'
"""

from __future__ import annotations

from wf_mujoco.assembly.filters import (
    FILTERS,
    PSEUDO_FILTERS,
    check_filter,
    filter_names,
    make_filter,
    resolve_filter,
)
from wf_mujoco.assembly.plans import PLANS, check_plan, make_plan, plan_names, plan_supports
from wf_mujoco.assembly.run import RolloutRun, planned_path, render_run, run_rollout

__all__ = [
    "FILTERS",
    "PLANS",
    "PSEUDO_FILTERS",
    "RolloutRun",
    "check_filter",
    "check_plan",
    "filter_names",
    "make_filter",
    "make_plan",
    "plan_names",
    "plan_supports",
    "planned_path",
    "render_run",
    "resolve_filter",
    "run_rollout",
]
