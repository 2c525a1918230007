"""Re-simulating a stored rollout from its recorded seed, for videos and checks."""

from __future__ import annotations

import math

from wf_mujoco.assembly import RolloutRun, planned_path
from wf_mujoco.evaluation.metrics import rollout_metrics
from wf_mujoco.evaluation.spec import SuiteSpec


def resimulate(spec: SuiteSpec, row: dict) -> tuple[RolloutRun, bool]:
    """Run the rollout of ``row`` again in one TrueWorld from its seed alone.

    Returns:
        (the run, whether its metrics reproduce the stored ones exactly).
    """
    from wf_mujoco.assembly import make_filter, make_plan
    from wf_mujoco.sim.executor import execute
    from wf_mujoco.sim.world import TrueWorld

    cell = next(c for c in spec.cells() if c.key == row["cell"])
    sc = spec.scenario(cell.scenario)
    plan = make_plan(cell.plan_entry.name, sc, **cell.plan_entry.params)
    world = TrueWorld(sc, mismatch=cell.spec, seed=row["seed"])
    rollout = execute(world, plan, make_filter(cell.filter, world), horizon=spec.horizon)
    metrics = rollout_metrics(rollout, sc, planned_path(plan))
    same = (
        all((math.isnan(v) and math.isnan(row[k])) or v == row[k] for k, v in metrics.items())
        and rollout.status == row["outcome"]
    )
    return RolloutRun(rollout, world, plan), same
