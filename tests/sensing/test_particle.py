"""The particle filter: global localisation in the symmetric room, resampling, summaries."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco import scenarios
from wf_mujoco.angles import wrap_angle
from wf_mujoco.assembly import make_filter
from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.consistency import simulate_matched
from wf_mujoco.sensing.particle import RESAMPLERS, ParticleFilter
from wf_mujoco.sim.world import TrueWorld

DT = 0.25  # the filter runs every 5 control periods here, to keep the test short
FORWARD = np.array([8.0, 8.0])  # wheel speeds [rad/s]: 0.28 m/s straight ahead


def weight_near(clusters, pose, radius=0.3, angle=0.3) -> float:
    return sum(
        w
        for w, m in clusters
        if np.hypot(*(m[:2] - pose[:2])) < radius and abs(wrap_angle(m[2] - pose[2])) < angle
    )


def test_room_is_symmetric_until_the_pillar(room, twin):
    _, model = room
    for x in (6.5, 7.0, 7.5):
        pose = np.array([x, 1.5, 0.0])
        z = model.predict(np.stack([pose, twin(pose)]))
        np.testing.assert_allclose(z[0], z[1], atol=1e-12)
    pose = np.array([8.5, 1.5, 0.0])  # within 3 m of the pillar at (10.8, 0.7)
    z = model.predict(np.stack([pose, twin(pose)]))
    assert np.abs(z[0] - z[1]).max() > 0.5


def test_global_localisation_is_two_modal_then_collapses_on_the_true_pose(room, twin):
    """Rangefinders alone: two modes on the symmetric poses until the pillar is in range."""
    sc, model = room
    steps = 30
    actions = np.tile(FORWARD, (steps, 1))
    rng = np.random.default_rng(0)
    states, obs = simulate_matched(
        sc.system, model, sc.start[None], actions, DT, np.eye(3) * 1e-6, 0.02, rng
    )
    pf = ParticleFilter(sc, DT, model, 0.3, seed=0)
    pf.reset(sc.start[None])
    assert pf.particles.shape == (1, pf.max_count, 3)
    true_w, twin_w = [], []
    for k in range(steps + 1):
        est = pf.update(None if k == 0 else actions[k - 1][None], obs[k])
        clusters = pf.clusters(0)
        true_w.append(weight_near(clusters, states[k, 0]))
        twin_w.append(weight_near(clusters, twin(states[k, 0])))
    x = states[:, 0, 0]
    blind = (x > 6.8) & (x < 7.6)  # the modes have formed; the pillar is out of range
    assert blind.sum() >= 8
    # measured (seed 0): 0.37–0.62 on the true pose, 0.39–0.63 on its twin
    assert min(np.array(true_w)[blind]) > 0.15 and min(np.array(twin_w)[blind]) > 0.15
    collapsed = next(k for k in range(steps + 1) if true_w[k] > 0.95)
    print(f"collapsed onto the true pose at step {collapsed}, x = {x[collapsed]:.2f} m")
    assert x[collapsed] < 8.4  # measured: step 23, x = 8.12 m
    assert min(true_w[collapsed:]) > 0.95
    err = est[0] - states[-1, 0]
    assert np.hypot(*err[:2]) < 0.03 and abs(wrap_angle(err[2])) < 0.03
    assert pf.particles.shape[1] == pf.count  # KLD-sampling shrank the cloud


@pytest.mark.parametrize("scheme", sorted(RESAMPLERS))
def test_resampling_draws_in_proportion_to_the_weights(room, scheme):
    """The filter's draws, to N and to other sizes (KLD-sampling), on its own Generator."""
    sc, model = room
    pf = ParticleFilter(sc, DT, model, 0.3, resample=scheme, seed=3)
    rng = np.random.default_rng(1)
    w = rng.random(50) ** 4
    w /= w.sum()
    state = np.random.get_state()  # noqa: NPY002 (checking that it is left alone)
    for size in (50, 20, 130):
        index = pf._draw(w, size)
        assert index.shape == (size,) and index.min() >= 0 and index.max() < 50
        counts = np.bincount(index, minlength=50)
        expected = size * w
        if scheme == "systematic":
            assert (counts >= np.floor(expected)).all() and (counts <= np.ceil(expected)).all()
        elif scheme == "stratified":
            assert np.abs(counts - expected).max() < 2
        elif scheme == "residual":
            assert (counts >= np.floor(expected)).all()
    assert all(
        (a == b).all() if isinstance(a, np.ndarray) else a == b
        for a, b in zip(state, np.random.get_state(), strict=True)  # noqa: NPY002
    ), "the filter must not touch NumPy's global random state"


def test_same_seed_same_cloud_and_unknown_scheme_refused(room):
    sc, model = room
    y = model.predict(sc.start[None])
    a, b = (ParticleFilter(sc, DT, model, 0.3, seed=7, max_particles=2000) for _ in range(2))
    for f in (a, b):
        f.reset(sc.start[None])
        f.update(None, y)
        f.update(FORWARD[None], y)
    np.testing.assert_array_equal(a.particles, b.particles)
    with pytest.raises(ConfigError, match=r"systematic.*multinomial"):
        ParticleFilter(sc, DT, model, 0.3, resample="roulette")
    with pytest.raises(ConfigError, match="max_particles"):
        ParticleFilter(sc, DT, model, 0.3, particles=500, max_particles=100)


def test_ess_threshold_decides_when_to_resample(room):
    sc, model = room
    y = model.predict(sc.start[None])
    counts = {}
    for threshold in (1.0, 1e-6):
        pf = ParticleFilter(
            sc, DT, model, 0.3, ess_threshold=threshold, global_init=False, max_particles=None
        )
        pf.reset(sc.start[None], np.eye(3) * 0.01)
        for k in range(5):
            pf.update(None if k == 0 else FORWARD[None], y)
        counts[threshold] = int(pf.resamples[0])
    assert counts[1.0] == 5 and counts[1e-6] == 0


def test_mean_and_covariance_use_the_circular_mean(room):
    sc, model = room
    pf = ParticleFilter(sc, DT, model, 0.3, global_init=False, max_particles=None)
    pf.reset(np.array([[6.0, 1.5, np.pi]]), np.diag([0.01, 0.01, 0.05**2]))
    est = pf._summarise()[0]
    assert abs(abs(est[2]) - np.pi) < 0.01  # not 0, the arithmetic mean of ±π
    assert pf.covariance[0, 2, 2] == pytest.approx(0.05**2, rel=0.2)


def test_kld_sampling_sizes_the_cloud(room):
    sc, model = room
    pf = ParticleFilter(sc, DT, model, 0.3, particles=500, max_particles=8000)
    pf.reset(sc.start[None])
    assert pf.kld_size() == 8000  # spread over the room: as many as allowed
    pf.particles[:] = sc.start
    assert pf.kld_size() == 500  # one bin: as few as allowed


def test_registry_builds_it_from_the_world_rangefinders(ring):
    sc = scenarios.load("symmetric-room")
    world = TrueWorld(sc, sensors=ring, noise={"rangefinders": 0.02})
    pf = make_filter("particle", world, seed=1, resample="stratified")
    assert pf.model.names == world.observation_names
    np.testing.assert_allclose(pf.sigma, 0.3)  # the particle filter's floor on rays
    assert pf.resample_name == "stratified"


@pytest.mark.slow
def test_global_localisation_in_mujoco(twin, ring):
    sc = scenarios.load("symmetric-room")
    world = TrueWorld(sc, sensors=ring, noise={"rangefinders": 0.02}, seed=0)
    pf = make_filter("particle", world, seed=0)
    pf.reset(sc.start[None])
    pf.update(None, world.observe()[None])
    twin_weights = []
    for _ in range(150):  # 7.5 s, 2.1 m east
        world.apply(FORWARD)
        est = pf.update(FORWARD[None], world.observe()[None])[0]
        x = world.state()
        if x[0] < 7.6:
            twin_weights.append(weight_near(pf.clusters(0), twin(x)))
    # measured: the twin keeps 0.57–0.66 while the pillar is out of range, then 0
    assert min(twin_weights[15:]) > 0.1
    assert weight_near(pf.clusters(0), x) > 0.95
    assert np.hypot(*(est[:2] - x[:2])) < 0.05 and abs(wrap_angle(est[2] - x[2])) < 0.05
