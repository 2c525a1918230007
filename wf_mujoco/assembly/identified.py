"""Plans built on an identified model: ``model = "identified"`` in any plan's parameters.

Closing the model gap the obvious way: run a few exploratory rollouts in the true world,
fit the parameters of f that a mismatch moves (:mod:`wf_mujoco.sim.identify`), then build
the plan on the identified f. The identified model acts through *effective* actions
(``gains ⊙ command``), so the plan is built on :func:`~wf_mujoco.sim.identify.identified_scenario`
and its actions are turned into commands by :class:`CommandPlan`.

Identification needs the world it identifies, so it happens where worlds exist: once per
world in :func:`~wf_mujoco.assembly.run.run_rollout` and in a suite cell
(:func:`~wf_mujoco.assembly.cells.run_cell`, one model per world sample, from that world's
own seeded exploratory rollouts, so a world's plan does not depend on its batch). The
rollout's ``plan_info`` records the fitted values, their intervals and the wall time.

Parameters (beside the plan's own): ``model`` = "nominal" (default: the scenario's f) or
"identified"; ``identification`` = a table of :func:`~wf_mujoco.sim.identify.identify`'s
options (``rollouts``, ``duration``, ``hold``, ``params``, ``window``, ``settle``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from wf_mujoco.assembly.model_params import IDENTIFICATION_SEED
from wf_mujoco.assembly.plans import make_plan
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan


class CommandPlan(Plan):
    """A plan made on an identified model, executed in commands: ``model.command(π(η))``.

    Args:
        plan: the plan built on ``identified_scenario(scenario, model)`` (effective actions).
        model: the :class:`~wf_mujoco.sim.identify.IdentifiedModel`.
    """

    def __init__(self, plan: Plan, model):
        self.plan, self.model = plan, model
        self.name = f"{plan.name or 'plan'}@identified"
        self.reference = plan.reference
        for attr in ("path", "solution", "optimisation"):  # what reports draw and read
            if hasattr(plan, attr):
                setattr(self, attr, getattr(plan, attr))

    def reset(self, batch: int = 1) -> None:
        self.plan.reset(batch)

    def attach(self, filt) -> None:
        self.plan.attach(filt)

    def set_active(self, active: np.ndarray) -> None:
        self.plan.set_active(active)

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        return self.model.command(self.plan.action(eta, t))

    def rollout_info(self, i: int) -> dict[str, Any]:
        m = self.model
        record = {
            "model": "identified",
            "identified": {
                name: {
                    "nominal": m.nominal[name],
                    "estimate": m.estimates[name],
                    "low": m.intervals[name][0],
                    "high": m.intervals[name][1],
                }
                for name in m.names
            },
            "residual_rms": m.residual_rms,
            "windows": m.samples,
            "seconds": {"collect": m.collect_seconds, "fit": m.fit_seconds},
        }
        return dict(self.plan.rollout_info(i)) | record


class PerWorldPlan(Plan):
    """One plan per world of a batch: row i of every call goes to ``plans[i]``.

    A batch that runs a world again alone (:func:`~wf_mujoco.sim.batch.execute_batch`'s
    isolation) takes that world's plan with :meth:`row`.
    """

    def __init__(self, plans: Sequence[Plan]):
        if not plans:
            raise ConfigError("a per-world plan needs at least one plan")
        self.plans = list(plans)
        self.name = self.plans[0].name
        self.reference = self.plans[0].reference

    def row(self, i: int) -> Plan:
        """World ``i``'s plan."""
        return self.plans[i]

    def _check(self, batch: int) -> None:
        if batch != len(self.plans):
            raise ConfigError(
                f"this per-world plan holds {len(self.plans)} plans, not {batch}; run world "
                "i alone with plan.row(i)"
            )

    def reset(self, batch: int = 1) -> None:
        self._check(batch)
        for p in self.plans:
            p.reset(1)

    def set_active(self, active: np.ndarray) -> None:
        for p, a in zip(self.plans, np.asarray(active, dtype=bool), strict=True):
            p.set_active(np.array([a]))

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(eta)
        self._check(len(eta))
        return np.concatenate([p.action(eta[i : i + 1], t) for i, p in enumerate(self.plans)])

    def rollout_info(self, i: int) -> dict[str, Any]:
        return self.plans[i].rollout_info(0)


def identified_plan(
    name: str,
    scenario,
    sample,
    seed: int,
    params: Mapping[str, Any] | None = None,
    options: Mapping[str, Any] | None = None,
) -> CommandPlan:
    """Plan ``name`` (with ``params``) built on f identified in the true world of
    ``scenario`` with mismatch ``sample``, from exploratory rollouts seeded by ``seed``
    (the world's seed, mixed with :data:`IDENTIFICATION_SEED`)."""
    from wf_mujoco.sim.identify import identified_scenario, identify

    rng = np.random.default_rng([IDENTIFICATION_SEED, int(seed)])
    model = identify(scenario, sample, rng=rng, **dict(options or {}))
    plan = make_plan(name, identified_scenario(scenario, model), **dict(params or {}))
    return CommandPlan(plan, model)
