"""A suite cell's rollouts, assembled from names: plan, filter, mismatch, batched worlds.

The suite runner (:mod:`wf_mujoco.evaluation.runner`) hands a worker a scenario, a plan
entry, a filter name, the cell's mismatch and the rollouts' seeds; :func:`run_cell`
builds the plan (once per worker process and scenario text), the filter and a
:class:`~wf_mujoco.sim.batch.BatchedWorlds`, and runs them in lockstep.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from wf_mujoco.assembly.filters import make_filter
from wf_mujoco.assembly.identified import PerWorldPlan, identified_plan
from wf_mujoco.assembly.model_params import split_model_params
from wf_mujoco.assembly.plans import check_plan, make_plan
from wf_mujoco.assembly.run import planned_path
from wf_mujoco.feedback.base import Plan
from wf_mujoco.registry import missing_requirements
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import Rollout
from wf_mujoco.sim.mismatch import MISMATCH_KINDS, MismatchSample, MismatchSpec

PLAN_CACHE_SIZE = 32
"""Plans kept per worker process: building one can take seconds (value iteration)."""

_plans: OrderedDict[tuple[str, str, str], Plan] = OrderedDict()


def mismatch_applies(name: str, system) -> bool:
    """Whether mismatch ``name`` acts on ``system``'s robot: the kind's required tags
    (thrusters) hold, and a ``rebuild`` kind is among the robot's geometry keys."""
    from wf_mujoco.sim.robots import geometry_keys

    if name == "none":
        return True
    kind = MISMATCH_KINDS[name]
    if missing_requirements(kind.requires, system.tags):
        return False
    if kind.kind == "rebuild":
        return name in geometry_keys(system)
    return True


def cell_plan(scenario, name: str, params: Mapping[str, Any], key: str | None = None) -> Plan:
    """The plan ``name`` with ``params`` for ``scenario``, cached per process by ``key``
    (the scenario's text; plans are deterministic given it and the parameters)."""
    if key is None:
        return make_plan(name, scenario, **params)
    digest = hashlib.sha256(key.encode()).hexdigest()
    cache_key = (digest, name, json.dumps(params, sort_keys=True, default=str))
    if cache_key in _plans:
        _plans.move_to_end(cache_key)
        return _plans[cache_key]
    plan = make_plan(name, scenario, **params)
    _plans[cache_key] = plan
    while len(_plans) > PLAN_CACHE_SIZE:
        _plans.popitem(last=False)
    return plan


@dataclass(frozen=True)
class CellRollouts:
    """What :func:`run_cell` returns: one rollout and mismatch sample per seed, and the
    path the plan follows (for the tracking error), if any."""

    rollouts: list[Rollout]
    samples: list[MismatchSample]
    reference: np.ndarray | None


def run_cell(
    scenario,
    plan_name: str,
    plan_params: Mapping[str, Any],
    filter_name: str,
    mismatch: MismatchSpec,
    seeds: Sequence[int],
    *,
    horizon: float | None = None,
    wall_limit: float | None = None,
    info: Sequence[dict[str, Any]] | None = None,
    cache_key: str | None = None,
    filter_params: Mapping[str, Any] | None = None,
) -> CellRollouts:
    """Run one world per seed of a cell, batched; a rollout ends with a status, never an
    exception (building the plan or the filter may raise ConfigError or
    InfeasibleProblemError for the whole cell)."""
    model, options, own = split_model_params(plan_params)
    if model == "identified":
        check_plan(plan_name, scenario.system, dict(plan_params))
        worlds = BatchedWorlds(scenario, list(seeds), mismatch=mismatch, nthread=1)
        # One model per world, from that world's own seeded exploratory rollouts.
        plan: Plan = PerWorldPlan(
            [
                identified_plan(plan_name, scenario, sample, seed, own, options)
                for sample, seed in zip(worlds.samples, worlds.seeds, strict=True)
            ]
        )
    else:
        plan = cell_plan(scenario, plan_name, plan_params, cache_key)
        worlds = BatchedWorlds(scenario, list(seeds), mismatch=mismatch, nthread=1)
    filt = make_filter(filter_name, worlds, **dict(filter_params or {}))
    rollouts = execute_batch(worlds, plan, filt, horizon=horizon, wall_limit=wall_limit, info=info)
    return CellRollouts(rollouts, list(worlds.samples), planned_path(plan))
