"""Exceptions of a plan, a filter or the simulator end worlds, not the executor.

In the loop, a batched call that raises ends every world active in it as ``diverged``
with the exception as reason (``isolate=False``); worlds that ended before keep their
records, and the records of the failing worlds up to the failure are those of a run
without it. ``execute_batch`` then runs those worlds again alone, so only the world that
raised ends ``diverged``: the others get exactly the rollouts of a batch without the
failure. ``KeyboardInterrupt`` passes through.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.feedback.base import Plan, ProgressChoice
from wf_mujoco.sensing.base import Filter
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.world import TrueWorld

FIELDS = ("times", "states", "estimates", "observations", "actions")
SPEC = MismatchSpec.parse(["mass_scale=uniform:0.3"])
HORIZON = 2.0


@pytest.fixture(scope="module")
def bug_trap():
    return scenarios.load("bug-trap")


class Failing(Plan):
    """A real plan that raises ``exc`` once ``t`` passes ``after`` [s], and gives NaN
    actions to the rows ``nan_rows`` once ``t`` passes ``nan_after``."""

    def __init__(self, plan, *, after=math.inf, exc=ValueError, nan_rows=(), nan_after=math.inf):
        self.plan, self.after, self.exc = plan, after, exc
        self.nan_rows, self.nan_after = list(nan_rows), nan_after

    def reset(self, batch=1):
        self.plan.reset(batch)

    def attach(self, filt):
        self.plan.attach(filt)

    def action(self, eta, t):
        if t > self.after:
            raise self.exc("no action beyond the map")
        u = np.array(self.plan.action(eta, t), dtype=float)
        if t > self.nan_after:
            u[self.nan_rows] = np.nan
        return u


class FailingFilter(Filter):
    """A real filter that raises ``exc`` at its ``at``-th update (0: the first) or at its
    reset, and may claim a singular covariance for some rows."""

    def __init__(self, filt, *, at=math.inf, exc=RuntimeError, in_reset=False, singular=()):
        self.filt, self.at, self.exc, self.in_reset = filt, at, exc, in_reset
        self.singular = list(singular)
        self.calls = 0

    @property
    def covariance(self):
        cov = self.filt.covariance
        if cov is None or not self.singular:
            return cov
        cov = np.array(cov)
        cov[self.singular] = 0.0
        return cov

    def reset(self, prior_mean, prior_cov=None):
        if self.in_reset:
            raise self.exc("bad prior")
        self.calls = 0
        return self.filt.reset(prior_mean, prior_cov)

    def update(self, u_prev, y, x_true=None):
        if self.calls == self.at:
            raise self.exc("filter broke")
        self.calls += 1
        return self.filt.update(u_prev, y, x_true)


class PerfectFilter(Filter):
    def reset(self, prior_mean, prior_cov=None):
        return np.array(prior_mean, dtype=float)

    def update(self, u_prev, y, x_true=None):
        return np.array(x_true, dtype=float)


class FailingWorld(TrueWorld):
    """A TrueWorld whose physics raises once its time passes ``after``."""

    after = 1.0

    def apply(self, u):
        if self.time > self.after:
            raise RuntimeError("mj_step: simulation unstable")
        super().apply(u)


class FailingWorlds(BatchedWorlds):
    after = 1.0

    def apply(self, u, active):
        if self.time > self.after:
            raise RuntimeError("mj_step: simulation unstable")
        super().apply(u, active)


def _one(sc, plan=None, filt=None, world_cls=TrueWorld, **kw):
    world = world_cls(sc, mismatch=SPEC, seed=7)
    plan = make_plan("tracker", sc) if plan is None else plan
    filt = make_filter("kalman", world) if filt is None else filt
    return execute(world, plan, filt, horizon=HORIZON, **kw)


def _batch(sc, wrap_plan=None, wrap_filter=None, worlds_cls=BatchedWorlds, **kw):
    worlds = worlds_cls(sc, [11, 12, 13], mismatch=SPEC, nthread=1)
    plan, filt = make_plan("tracker", sc), make_filter("kalman", worlds)
    plan = wrap_plan(plan) if wrap_plan else plan
    filt = wrap_filter(filt) if wrap_filter else filt
    return execute_batch(worlds, plan, filt, horizon=HORIZON, **kw)


def assert_prefix(r, ref, k):
    """``r`` (ended at step k) is ``ref`` up to step k; the estimate at k may be missing."""
    for key in FIELDS:
        got, want = getattr(r, key), getattr(ref, key)[: k if key == "actions" else k + 1]
        if key == "estimates":
            got, want = got[:k], want[:k]
        np.testing.assert_array_equal(got, want, err_msg=key)


def assert_same(a, b):
    assert (a.status, a.reason, a.info, a.events) == (b.status, b.reason, b.info, b.events)
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


@pytest.mark.parametrize("choose", [None, ProgressChoice("first")])
def test_a_raising_plan_ends_the_world_as_diverged(bug_trap, choose):
    ref = _one(bug_trap, choose=choose)
    r = _one(bug_trap, Failing(make_plan("tracker", bug_trap), after=1.0), choose=choose)
    assert r.status == "diverged"
    assert r.reason == "the plan raised ValueError: no action beyond the map"
    assert r.times[-1] > 1.0 >= r.times[-2]  # it ended where the plan raised
    assert_prefix(r, ref, r.steps)
    np.testing.assert_array_equal(r.estimates, ref.estimates[: r.steps + 1])
    # The next rollout is not affected.
    assert_same(_one(bug_trap, choose=choose), ref)


def test_a_raising_plan_ends_the_active_worlds_and_finished_ones_keep_their_records(bug_trap):
    # World 0 ends at 0.5 s on a NaN action (that row only); at 1 s the plan raises.
    ref = _batch(bug_trap, lambda p: Failing(p, nan_rows=[0], nan_after=0.5))
    out = _batch(
        bug_trap, lambda p: Failing(p, nan_rows=[0], nan_after=0.5, after=1.0), isolate=False
    )
    assert ref[0].status == "diverged" and "non-finite action" in ref[0].reason
    assert {r.status for r in ref[1:]} == {"timeout"}
    assert_same(out[0], ref[0])
    for r, want in zip(out[1:], ref[1:], strict=True):
        assert r.status == "diverged"
        assert r.reason == "the plan raised ValueError: no action beyond the map"
        assert r.times[-1] > 1.0 >= r.times[-2]
        assert_prefix(r, want, r.steps)
        assert r.events == [{"time": r.times[-1], "kind": "diverged", "reason": r.reason}]


def test_a_raising_filter_ends_the_world_as_diverged(bug_trap):
    ref = _one(bug_trap)
    world = TrueWorld(bug_trap, mismatch=SPEC, seed=7)
    filt = FailingFilter(make_filter("kalman", world), at=10)
    r = execute(world, make_plan("tracker", bug_trap), filt, horizon=HORIZON)
    assert r.status == "diverged"
    assert r.reason == "the filter raised RuntimeError: filter broke"
    # Updates 0..9 gave η_0..η_9; the world reached step 10, whose estimate is missing.
    assert r.steps == 10 and np.isnan(r.estimates[-1]).all()
    assert_prefix(r, ref, r.steps)


def test_a_raising_filter_ends_every_active_world_of_a_batch(bug_trap):
    ref = _batch(bug_trap)
    out = _batch(bug_trap, wrap_filter=lambda f: FailingFilter(f, at=10), isolate=False)
    for r, want in zip(out, ref, strict=True):
        assert (r.status, r.steps) == ("diverged", 10)
        assert r.reason == "the filter raised RuntimeError: filter broke"
        assert_prefix(r, want, r.steps)


def test_a_raising_simulator_ends_the_world_as_diverged(bug_trap):
    ref = _one(bug_trap)
    r = _one(bug_trap, world_cls=FailingWorld)
    assert r.status == "diverged"
    assert r.reason == "the simulator raised RuntimeError: mj_step: simulation unstable"
    assert r.times[-1] > 1.0  # the period that failed is not recorded
    assert_prefix(r, ref, r.steps)
    np.testing.assert_array_equal(r.estimates, ref.estimates[: r.steps + 1])


def test_a_raising_batch_step_ends_the_stepped_worlds(bug_trap):
    ref = _batch(bug_trap)
    out = _batch(bug_trap, worlds_cls=FailingWorlds, isolate=False)
    for r, want in zip(out, ref, strict=True):
        assert r.status == "diverged" and "simulation unstable" in r.reason
        assert r.reason.startswith("the simulator raised RuntimeError")
        assert_prefix(r, want, r.steps)


class RaisingPast(Plan):
    """A real plan that raises at the start for any world that starts beyond ``x`` along
    q1: what one world of a batch does decides whether the batched call fails."""

    def __init__(self, plan, x):
        self.plan, self.x = plan, x

    def reset(self, batch=1):
        self.plan.reset(batch)

    def action(self, eta, t):
        if t == 0.0 and (eta[:, 0] > self.x).any():
            raise ValueError(f"q1 beyond {self.x}")
        return self.plan.action(eta, t)


def test_only_the_world_that_raises_ends_and_the_others_of_its_batch_go_on(bug_trap):
    spec = MismatchSpec.parse(["initial_state_error=normal:0.5"])
    plan = make_plan("tracker", bug_trap)
    worlds = BatchedWorlds(bug_trap, [21, 22, 23], mismatch=spec, nthread=1)
    filt = make_filter("perfect", worlds)
    ref = execute_batch(worlds, plan, filt, horizon=HORIZON)
    starts = np.sort([r.states[0, 0] for r in ref])  # each reset draws the start anew
    high = int(np.argmax([r.states[0, 0] for r in ref]))
    x = 0.5 * (starts[-1] + starts[-2])  # only world `high` starts beyond x
    # Each run of the same worlds draws new starts and noise, so the reference is the
    # run just before: the same worlds, rebuilt.
    worlds = BatchedWorlds(bug_trap, [21, 22, 23], mismatch=spec, nthread=1)
    filt = make_filter("perfect", worlds)
    out = execute_batch(
        worlds, RaisingPast(make_plan("tracker", bug_trap), x), filt, horizon=HORIZON
    )
    for i, (r, want) in enumerate(zip(out, ref, strict=True)):
        if i == high:
            assert (r.status, r.steps) == ("diverged", 0)
            assert r.reason == f"the plan raised ValueError: q1 beyond {x}"
        else:  # never beyond x: the rollout of the batch without the failure
            assert_same(r, want)
    # Without isolation the loop's rule ends every world of the failing call.
    worlds = BatchedWorlds(bug_trap, [21, 22, 23], mismatch=spec, nthread=1)
    filt = make_filter("perfect", worlds)
    shared = execute_batch(
        worlds, RaisingPast(make_plan("tracker", bug_trap), x), filt, horizon=HORIZON,
        isolate=False,
    )  # fmt: skip
    assert {r.status for r in shared} == {"diverged"}


def test_worlds_of_a_failed_batch_step_run_alone_reach_their_own_ends(bug_trap):
    ref = _batch(bug_trap)
    out = _batch(bug_trap, worlds_cls=FailingWorlds)  # the batch's physics fails at 1 s
    for r, want in zip(out, ref, strict=True):
        assert_same(r, want)  # each world alone does not fail, and is the batch's row


def test_a_single_world_of_a_batch_is_its_row_of_the_last_run(bug_trap):
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3", "initial_state_error=normal:0.3"])
    worlds = BatchedWorlds(bug_trap, [5, 6], mismatch=spec, nthread=1)
    plan = make_plan("tracker", bug_trap)
    for _ in range(2):  # a second run draws new starts and noise: single() follows
        rows = execute_batch(worlds, plan, make_filter("kalman", worlds), horizon=HORIZON)
        for i in range(2):
            alone = worlds.single(i)
            got = execute(alone, plan, make_filter("kalman", alone), horizon=HORIZON)
            assert_same(got, rows[i])


def test_a_failing_start_is_a_diverged_rollout_of_every_world(bug_trap):
    out = _batch(bug_trap, wrap_filter=lambda f: FailingFilter(f, in_reset=True))
    for r in out:
        assert (r.status, r.steps, len(r.times)) == ("diverged", 0, 1)
        assert r.reason == "initialisation failed: the filter raised RuntimeError: bad prior"
    world = TrueWorld(bug_trap, seed=1)
    filt = FailingFilter(make_filter("kalman", world), in_reset=True)
    r = execute(world, make_plan("tracker", bug_trap), filt)
    assert r.status == "diverged" and r.reason.startswith("initialisation failed: the filter")


def test_keyboard_interrupt_is_not_swallowed(bug_trap):
    with pytest.raises(KeyboardInterrupt):
        _one(bug_trap, Failing(make_plan("tracker", bug_trap), after=0.2, exc=KeyboardInterrupt))
    with pytest.raises(KeyboardInterrupt):
        _batch(bug_trap, wrap_filter=lambda f: FailingFilter(f, at=3, exc=KeyboardInterrupt))
    with pytest.raises(KeyboardInterrupt):
        _one(bug_trap, filt=FailingFilter(PerfectFilter(), in_reset=True, exc=KeyboardInterrupt))


def test_a_singular_covariance_makes_only_that_worlds_nees_nan(bug_trap):
    ref = _batch(bug_trap)
    out = _batch(bug_trap, wrap_filter=lambda f: FailingFilter(f, singular=[1]))
    assert math.isnan(out[1].info["nees"])
    for r, want in zip(out, ref, strict=True):
        assert (r.status, r.reason) == (want.status, want.reason)
        for key in FIELDS:
            np.testing.assert_array_equal(getattr(r, key), getattr(want, key), err_msg=key)
    for i in (0, 2):
        assert out[i].info == ref[i].info and math.isfinite(out[i].info["nees"])


def test_the_wall_time_limit_of_one_world(bug_trap):
    r = _one(bug_trap, wall_limit=0.0)
    assert (r.status, r.steps) == ("time-limit", 0)
    assert "wall-time limit of 0 s" in r.reason
