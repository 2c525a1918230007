"""One closed-loop rollout in MuJoCo by names, and its video: what the CLI and demo run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wf_mujoco.assembly.filters import check_filter, make_filter
from wf_mujoco.assembly.identified import identified_plan
from wf_mujoco.assembly.model_params import split_model_params
from wf_mujoco.assembly.plans import check_plan, make_plan
from wf_mujoco.feedback.base import Plan
from wf_mujoco.sim.executor import Rollout, execute
from wf_mujoco.sim.mismatch import MismatchSpec, geometry_overrides
from wf_mujoco.sim.world import TrueWorld, build_world_model

MAX_DRAWN_POINTS = 25


@dataclass(frozen=True)
class RolloutRun:
    """A rollout with the world and plan that produced it.

    Attributes:
        rollout: the record.
        world: the TrueWorld (its ``qpos_log`` replays the rollout).
        plan: the plan executed.
    """

    rollout: Rollout
    world: TrueWorld
    plan: Plan


def run_rollout(
    scenario,
    *,
    plan: str = "tracker",
    filter: str = "perfect",
    mismatch: Sequence[str] | MismatchSpec | None = None,
    seed: int = 0,
    horizon: float | None = None,
    plan_params: Mapping[str, Any] | None = None,
    filter_params: Mapping[str, Any] | None = None,
    wall_limit: float | None = None,
) -> RolloutRun:
    """Execute the plan ``plan`` with the filter ``filter`` in a TrueWorld of ``scenario``.

    ``plan`` and ``filter`` are registered names or ``module:attr`` plugin references,
    built with ``plan_params`` and ``filter_params`` (checked against their signatures
    first). ``mismatch`` is a MismatchSpec or ``KEY=VALUE`` strings
    (``mass_scale=uniform:0.2``). The rollout's ``info`` records the names, the seed and
    every sampled mismatch value. ``wall_limit`` [s of wall time, finite, ≥ 0] stops the
    closed loop with status ``time-limit`` (as a suite's ``time_limit``); building the
    plan is not counted. ``plan_params`` may hold ``model = "identified"``: the plan is
    then built on f identified in this world (:mod:`wf_mujoco.assembly.identified`).
    """
    spec = mismatch if isinstance(mismatch, MismatchSpec) else MismatchSpec.parse(mismatch or [])
    check_filter(filter, scenario.system, filter_params)
    model, options, own = split_model_params(plan_params)
    if model == "identified":
        check_plan(plan, scenario.system, dict(plan_params or {}))
        world = TrueWorld(scenario, mismatch=spec, seed=seed)
        the_plan: Plan = identified_plan(plan, scenario, world.sample, seed, own, options)
    else:
        the_plan = make_plan(plan, scenario, **dict(plan_params or {}))
        world = TrueWorld(scenario, mismatch=spec, seed=seed)
    info = {
        "scenario": scenario.name,
        "plan": plan,
        "filter": filter,
        "seed": seed,
        "mismatch": spec.to_strings(),
        "mismatch_values": world.sample.to_dict(),
    }
    filt = make_filter(filter, world, **dict(filter_params or {}))
    rollout = execute(world, the_plan, filt, horizon=horizon, info=info, wall_limit=wall_limit)
    return RolloutRun(rollout, world, the_plan)


def planned_path(plan: Plan) -> np.ndarray | None:
    """The positions ``(K, 2)`` a plan follows, if it has a path or a reference."""
    path = getattr(plan, "path", None)
    if path is not None:
        return np.asarray(getattr(path, "points", path), dtype=float)
    if plan.reference is not None:
        return np.asarray(plan.reference, dtype=float)[:, :2]
    return None


def render_run(
    run: RolloutRun,
    path: str | Path,
    *,
    camera: str = "track",
    width: int = 320,
    height: int = 240,
    fps: float | None = None,
    fast: bool = True,
    progress: bool = True,
) -> Path:
    """Render a rollout into ``path`` (.mp4 or .gif) with its planned path and goal drawn.

    ``fps`` defaults to one frame per control period; a lower rate skips periods, so the
    video still plays in real time.
    """
    from wf_mujoco.render.video import render_rollout

    world = run.world
    scenario = world.scenario
    ix, iy = scenario.system.config_indices[:2]
    drawn = planned_path(run.plan)
    if drawn is not None and scenario.system.config_indices[:2] != (0, 1):
        drawn = drawn[:, [ix, iy]]
    if drawn is not None and len(drawn) > MAX_DRAWN_POINTS:
        # A dense reference (an open-loop plan's states) as a few dozen segments: each is
        # a translucent capsule, and hundreds of them slow software rendering tenfold.
        keep = np.unique(np.linspace(0, len(drawn) - 1, MAX_DRAWN_POINTS).round().astype(int))
        drawn = drawn[keep]
    # The same robot (geometry included) with the path drawn in; qpos has the same layout.
    render_model = build_world_model(
        scenario, geometry=geometry_overrides(world.sample), plan_path=drawn
    ).scene.model
    real_time = 1.0 / world.control_period
    fps = fps or real_time
    # Fewer frames than control periods: skip periods, so the video still plays in real time.
    stride = max(1, round(real_time / fps))
    return render_rollout(
        render_model,
        np.array(world.qpos_log)[::stride],
        path,
        camera=camera,
        fps=real_time / stride,
        width=width,
        height=height,
        fast=fast,
        progress=progress,
    )
