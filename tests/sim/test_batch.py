"""The batched executor equals the one-world loop bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.executor import execute
from wf_mujoco.sim.mismatch import MismatchSpec
from wf_mujoco.sim.world import TrueWorld

FIELDS = ("times", "states", "estimates", "observations", "actions")

CASES = [
    # model-kind mismatch through Batch.expand, latency, sensor noise, initial error
    ("open-field", "perfect", ["mass_scale=uniform:0.3", "control_latency=uniform:2",
                               "initial_state_error=0.1", "sensor_noise_scale=2"]),
    # thrusters and gravity with a filter lag, Kalman filter
    ("canyon-landing", "kalman", ["thrust_scale=uniform:0.2", "gravity_scale=normal:0.1",
                                  "actuator_lag=uniform:0.05"]),
    # rebuilt robots: one compiled model per world (Batch.set_models)
    ("trailer-yard", "perfect", ["wheel_radius_scale=uniform:0.1",
                                 "hitch_length_scale=uniform:0.1", "friction_scale=uniform:0.5"]),
    # a world that reaches the goal while others are still running
    ("bug-trap", "kalman", ["mass_scale=uniform:0.4"]),
]  # fmt: skip


@pytest.mark.parametrize(("name", "filt", "mismatch"), CASES)
def test_batched_equals_one_world_loop(name, filt, mismatch):
    sc = scenarios.load(name)
    spec = MismatchSpec.parse(mismatch)
    seeds = [11, 12, 13]
    horizon = 30.0 if name == "bug-trap" else 4.0
    loop = []
    for s in seeds:
        world = TrueWorld(sc, mismatch=spec, seed=s)
        loop.append(
            execute(world, make_plan("tracker", sc), make_filter(filt, world), horizon=horizon)
        )
    worlds = BatchedWorlds(sc, seeds, mismatch=spec, nthread=2)
    batched = execute_batch(
        worlds, make_plan("tracker", sc), make_filter(filt, worlds), horizon=horizon
    )
    for a, b in zip(loop, batched, strict=True):
        assert (a.status, a.reason) == (b.status, b.reason)
        for key in FIELDS:
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    for w, sample in zip(seeds, worlds.samples, strict=True):
        assert TrueWorld(sc, mismatch=spec, seed=w).sample == sample
    if name == "bug-trap":
        assert {r.status for r in batched} == {"goal"}
        assert len({r.steps for r in batched}) > 1, "worlds should finish at different times"


@pytest.mark.parametrize(("name", "filt"), [("bug-trap", "kalman"), ("dubins-corridor", "ukf")])
def test_one_world_execute_is_the_batched_loop_on_a_batch_of_one(name, filt):
    sc = scenarios.load(name)
    spec = MismatchSpec.parse(["mass_scale=uniform:0.3", "sensor_noise_scale=2"])
    world = TrueWorld(sc, mismatch=spec, seed=21)
    one = execute(
        world, make_plan("tracker", sc), make_filter(filt, world), horizon=2.0, info={"k": 1}
    )
    worlds = BatchedWorlds(sc, [21], mismatch=spec, nthread=1)
    (batched,) = execute_batch(
        worlds, make_plan("tracker", sc), make_filter(filt, worlds), horizon=2.0, info=[{"k": 1}]
    )
    assert (one.status, one.reason, one.events) == (batched.status, batched.reason, batched.events)
    assert one.info == batched.info
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(one, key), getattr(batched, key), err_msg=key)
