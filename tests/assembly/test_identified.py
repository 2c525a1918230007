"""Plans on an identified model: ``model = "identified"``, per world, in commands."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import check_plan, make_plan
from wf_mujoco.assembly.cells import run_cell
from wf_mujoco.assembly.identified import CommandPlan, PerWorldPlan, identified_plan
from wf_mujoco.assembly.model_params import split_model_params
from wf_mujoco.assembly.run import run_rollout
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.sim.mismatch import MismatchSpec

QUICK = {"rollouts": 1, "duration": 3.0}  # a small identification keeps the tests fast


def test_model_params_are_split_from_the_plans_own_and_checked():
    assert split_model_params({"lookahead": 2.0}) == ("nominal", {}, {"lookahead": 2.0})
    model, options, own = split_model_params({"model": "identified", "identification": QUICK})
    assert (model, options, own) == ("identified", QUICK, {})
    with pytest.raises(ConfigError, match="model='learned' is unknown"):
        split_model_params({"model": "learned"})
    with pytest.raises(ConfigError, match="option 'budget' is unknown"):
        split_model_params({"model": "identified", "identification": {"budget": 1}})
    with pytest.raises(ConfigError, match="for model = 'identified'"):
        split_model_params({"identification": QUICK})


def test_check_plan_refuses_what_cannot_be_identified():
    yard = scenarios.load("trailer-yard")
    with pytest.raises(ConfigError, match=r"trailers|car-trailers"):
        check_plan("tracker", yard.system, {"model": "identified"})
    car = scenarios.load("open-field").system
    with pytest.raises(ConfigError, match="'mass' is not identifiable"):
        check_plan("tracker", car, {"model": "identified", "identification": {"params": "mass"}})
    check_plan("tracker", car, {"model": "identified", "identification": {"params": ["wheelbase"]}})
    # the plan's own parameters are still checked against it
    with pytest.raises(ConfigError, match="horizon_length"):
        check_plan("tracker", car, {"model": "identified", "horizon_length": 3})


def test_make_plan_alone_cannot_identify():
    with pytest.raises(ConfigError, match="needs the true world"):
        make_plan("tracker", scenarios.load("open-field"), model="identified")


class _Constant(Plan):
    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def action(self, eta, t):
        return np.tile(self.u, (len(np.atleast_2d(eta)), 1))


class _Gains:
    """An identified model's command map (the oracle: u / g, clipped)."""

    def __init__(self, gains, lo, hi):
        self.gains, self.lo, self.hi = np.asarray(gains), np.asarray(lo), np.asarray(hi)

    def command(self, u):
        return np.clip(np.asarray(u) / self.gains, self.lo, self.hi)


def test_a_command_plan_divides_by_the_gains_and_a_per_world_plan_routes_rows():
    model = _Gains([0.5, 2.0], [-1.0, -0.5], [1.0, 0.5])
    plan = CommandPlan(_Constant([0.4, 0.6]), model)
    np.testing.assert_allclose(plan.action(np.zeros((2, 3)), 0.0), [[0.8, 0.3], [0.8, 0.3]])
    clipped = CommandPlan(_Constant([0.9, 0.6]), model).action(np.zeros((1, 3)), 0.0)
    np.testing.assert_allclose(clipped, [[1.0, 0.3]])
    rows = PerWorldPlan([_Constant([1.0, 0.0]), _Constant([2.0, 0.0])])
    rows.reset(2)
    np.testing.assert_allclose(rows.action(np.zeros((2, 3)), 0.0), [[1.0, 0.0], [2.0, 0.0]])
    assert rows.row(1).u[0] == 2.0
    with pytest.raises(ConfigError, match="holds 2 plans, not 3"):
        rows.action(np.zeros((3, 3)), 0.0)


def test_the_identified_plan_is_the_plan_on_the_identified_scenario():
    """Oracle: the tracker built by hand on identified_scenario, its actions divided by
    the fitted gains."""
    from wf_mujoco.sim.identify import identified_scenario, identify

    sc = scenarios.load("open-field")
    spec = MismatchSpec.parse(["actuator_gain_scale=fixed:-0.3"])
    sample = spec.sample(np.random.default_rng(0))
    plan = identified_plan("tracker", sc, sample, 7, {}, QUICK)
    rng = np.random.default_rng([0x1D, 7])
    model = identify(sc, sample, rng=rng, **QUICK)
    by_hand = make_plan("tracker", identified_scenario(sc, model))
    eta = np.array([[3.0, 3.0, 0.0], [10.0, 4.0, 1.0]])
    plan.reset(2)
    by_hand.reset(2)
    np.testing.assert_allclose(plan.action(eta, 0.0), model.command(by_hand.action(eta, 0.0)))
    assert dict(model.estimates) == dict(plan.model.estimates)


def test_a_cell_identifies_per_world_and_equals_each_world_run_alone():
    """Batched rows equal one rollout per world (each identified from its own seed)."""
    sc = scenarios.load("canyon-landing")
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3"])
    params = {"model": "identified", "identification": QUICK}
    seeds = [11, 12]
    cell = run_cell(sc, "tracker", params, "perfect", spec, seeds, horizon=4.0)
    for seed, batched in zip(seeds, cell.rollouts, strict=True):
        alone = run_rollout(
            sc, plan="tracker", mismatch=spec, seed=seed, horizon=4.0, plan_params=params
        ).rollout
        np.testing.assert_array_equal(batched.states, alone.states)
        np.testing.assert_array_equal(batched.actions, alone.actions)
        info = batched.info["plan_info"]
        assert info["model"] == "identified"
        assert info["identified"] == alone.info["plan_info"]["identified"]
        assert set(info["identified"]) == {"mass", "gravity"}
    masses = [r.info["plan_info"]["identified"]["mass"]["estimate"] for r in cell.rollouts]
    truths = [s.values["mass_scale"] for s in cell.samples]
    # the heavier world is identified heavier
    assert (masses[0] - masses[1]) * (truths[0] - truths[1]) > 0
