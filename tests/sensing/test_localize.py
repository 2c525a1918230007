"""Active localisation (a plan over the particle posterior) and augmented-MCL recovery."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.angles import wrap_angle
from wf_mujoco.assembly import make_plan, run_rollout
from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.consistency import simulate_matched
from wf_mujoco.sensing.localize import aliases, informative_place, pose_grid
from wf_mujoco.sensing.particle import ParticleFilter

PILLAR = np.array([10.8, 0.7])  # the room's one asymmetric feature, a 0.8 m box


def body_to_world(pose: np.ndarray, ref: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points given in the world frame of hypothesis ``ref``, mapped to hypothesis ``pose``."""
    c, s = np.cos(ref[2]), np.sin(ref[2])
    d = (points - ref[:2]) @ np.array([[c, -s], [s, c]])  # into the body frame
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return pose[:2] + d @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize("start", [(6.5, 1.5, 0.0), (5.0, 1.2, 1.0), (3.0, 2.0, -2.5)])
def test_informative_place_tells_the_twins_apart_and_is_free_under_both(room, start, twin, ring):
    sc, model = room
    pf = ParticleFilter(sc, 0.05, model, 0.3)
    poses = np.array([start, twin(np.array(start))])
    path, told = informative_place(sc, pf, poses, np.array([0.5, 0.5]), spacing=0.2)
    assert told == pytest.approx(0.25)
    assert np.allclose(path[0], poses[0, :2], atol=0.15)
    for pose in poses:  # the same body-frame motion is free under every hypothesis
        pts = body_to_world(pose, poses[0], path)
        assert sc.checker.is_free(np.column_stack([pts, np.zeros(len(pts))])).all()
    end = body_to_world(poses[1], poses[0], path[-1:])[0]
    heading = np.arctan2(*(path[-1] - path[-2])[::-1]) if len(path) > 1 else poses[0, 2]
    states = np.array([[*path[-1], heading], [*end, wrap_angle(heading + np.pi)]])
    z = model.predict(states)
    assert (np.abs(z[0] - z[1]) > 4 * 0.3).sum() >= 3
    # Only the pillar breaks the symmetry: one of the two places has it within range.
    reach = ring.range_max + 0.4 * np.sqrt(2)
    assert min(np.hypot(*(path[-1] - PILLAR)), np.hypot(*(end - PILLAR))) <= reach
    # ... and no place nearer along the grid does (the start itself is not one).
    z0 = model.predict(np.array([poses[0], poses[1]]))
    if (np.abs(z0[0] - z0[1]) > 4 * 0.3).sum() < 3:
        assert len(path) > 2


@pytest.mark.parametrize(
    ("pose", "expected"), [((6.5, 1.5, 0.0), 2), ((5.0, 1.2, 1.0), 2), ((9.5, 1.0, 0.0), 1)]
)
def test_aliases_are_the_pose_and_its_twin_until_the_pillar_is_in_range(room, pose, expected, twin):
    """One-shot grid localisation: the readings of a pose are explained equally well by
    its half-turned twin, and only there, while the pillar is out of range."""
    sc, model = room
    pose = np.array(pose)
    pf = ParticleFilter(sc, 0.05, model, 0.3)
    pf.reset(pose[None])
    pf.update(None, model.predict(pose[None]))
    found, best = aliases(pf, pose_grid(sc, 0.2, 36), slack=3.0)
    assert len(found) == expected
    near = [min(np.hypot(*(f[:2] - x[:2])) for f in found) for x in (pose, twin(pose))]
    assert near[0] < 0.2
    if expected == 2:
        assert near[1] < 0.2
    assert best <= pf.log_likelihood(pose[None])[0] + 1e-9  # the exact pose is the best


def test_identical_hypotheses_cannot_be_told_apart(room):
    sc, model = room
    pf = ParticleFilter(sc, 0.05, model, 0.3)
    pose = np.array([6.5, 1.5, 0.0])
    assert informative_place(sc, pf, np.stack([pose, pose]), np.array([0.5, 0.5])) is None


def test_augmented_mcl_recovers_a_kidnapped_robot(room):
    """Tracking one pose, then carried off and reading from another: only recovery
    (fresh particles once the readings' likelihood drops) finds it."""
    sc, model = room
    dt = 0.25
    here, there = np.array([9.0, 1.5, 0.0]), np.array([2.5, 2.2, 1.5])
    rng = np.random.default_rng(3)
    still = np.zeros((60, 2))
    obs = [
        simulate_matched(sc.system, model, x[None], still, dt, np.zeros((3, 3)), 0.02, rng)[1]
        for x in (here, there)
    ]
    readings = np.concatenate([obs[0][:10], obs[1][:50]])
    found = {}
    for recovery in (None, (0.001, 0.1)):
        pf = ParticleFilter(sc, dt, model, 0.3, seed=1, global_init=False, recovery=recovery)
        pf.reset(here[None], np.diag([0.01, 0.01, 0.01]))
        for k, y in enumerate(readings):
            est = pf.update(None if k == 0 else still[0][None], y)
            if k == 9:
                assert np.hypot(*(est[0, :2] - here[:2])) < 0.2
        found[recovery is not None] = est[0]
    assert np.hypot(*(found[True][:2] - there[:2])) < 0.3
    assert abs(wrap_angle(found[True][2] - there[2])) < 0.3
    assert np.hypot(*(found[False][:2] - there[:2])) > 2.0


def test_recovery_parameters_are_checked(room):
    sc, model = room
    with pytest.raises(ConfigError, match="recovery"):
        ParticleFilter(sc, 0.05, model, 0.3, recovery=(0.2, 0.1))


def test_localize_needs_a_posterior_with_modes():
    sc = scenarios.load("symmetric-room")
    plan = make_plan("localize", sc)
    with pytest.raises(ConfigError, match="particle"):
        plan.attach(object())
    with pytest.raises(ConfigError, match="task"):
        make_plan("localize", sc, task="localize")
    with pytest.raises(ConfigError, match="confidence"):
        make_plan("localize", sc, confidence=0.3)


def test_resolving_the_symmetry_first_reaches_the_goal_where_trusting_the_mean_fails():
    """Section IV: the particle filter alone is not enough; the plan over its posterior is."""
    sc = scenarios.load("symmetric-room")
    # Seed 1: the posterior's heavier twin is the wrong one, and the mean between them
    # leads the tracker astray (it reaches the goal on 6 of 10 seeds).
    trusting = run_rollout(sc, plan="tracker", filter="particle", seed=1, horizon=25.0).rollout
    assert trusting.status != "goal"
    run = run_rollout(sc, plan="localize", filter="particle", seed=1)
    assert run.rollout.status == "goal", run.rollout.reason
    kinds = [e.kind for e in run.plan.events]
    assert kinds[0] == "plan" and "commit" in kinds
    commit = next(e for e in run.plan.events if e.kind == "commit")
    k = round(commit.time / 0.05)
    assert np.hypot(*(run.rollout.estimates[k, :2] - run.rollout.states[k, :2])) < 0.3


def test_the_localization_suite_compares_trusting_the_mean_with_resolving_first():
    from wf_mujoco.evaluation.spec import load_suite

    spec = load_suite("localization")
    assert spec.filters == ("particle",)
    assert {p.name for p in spec.plans} == {"tracker", "localize"}
    cells = spec.cells()
    assert {c.plan_entry.name for c in cells} == {"tracker", "localize"}
    assert all(c.scenario == "symmetric-room" for c in cells)
