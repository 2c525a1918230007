"""The model gap: zero for the model against itself, and it sees a perturbed model."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios, systems
from wf_mujoco.sim.gap import format_gap, measure_gap, sample_free_states
from wf_mujoco.sim.model_world import ModelWorld


@pytest.mark.parametrize("name", scenarios.names())
def test_the_model_has_no_gap_to_itself(name):
    sc = scenarios.load(name)
    rows = measure_gap(
        lambda rng: ModelWorld(sc), sc, samples=4, horizon=3, rng=np.random.default_rng(0)
    )
    assert [r.horizon for r in rows] == [1, 3]
    for r in rows:
        assert r.position == (0.0, 0.0, 0.0)
        assert np.isnan(r.heading[0]) or r.heading == (0.0, 0.0, 0.0)
    assert "nominal" in format_gap(rows)


def test_a_longer_wheelbase_opens_a_gap_that_grows_with_the_horizon():
    sc = scenarios.load("open-field")
    other = type(sc)(**{**sc.__dict__, "system": systems.make("simple-car", wheelbase=1.5)})
    rows = measure_gap(
        lambda rng: ModelWorld(other), sc, samples=16, horizon=10, rng=np.random.default_rng(1)
    )
    one, ten = rows
    assert 0.0 < one.heading[0] < ten.heading[0]
    assert one.position[0] < ten.position[0]


def test_sampled_states_are_free_and_reproducible():
    sc = scenarios.load("diff-drive-maze")
    a = sample_free_states(sc, 50, np.random.default_rng(5))
    b = sample_free_states(sc, 50, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    assert sc.is_free(a).all()
