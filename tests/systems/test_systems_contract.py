"""Contract tests run over every registered system (dm_control suite_test style)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from wf_mujoco.errors import ConfigError, InvalidStateError, UnknownNameError
from wf_mujoco.systems import System, make, names, parameters, wrap_angle

ALL = names()
BOX = 5.0  # m (or m/s) box for the unbounded state components


def draws(system: System, seed: int, size: int | tuple[int, ...]):
    rng = np.random.default_rng(seed)
    x = system.sample_states(rng, size, lower=-BOX, upper=BOX)
    u = system.sample_actions(rng, size)
    return x, u


def state_gap(system: System, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a − b| with angle components compared on the circle."""
    d = np.asarray(a) - np.asarray(b)
    idx = list(system.angle_indices)
    d[..., idx] = wrap_angle(d[..., idx])
    return np.abs(d)


@pytest.fixture(params=ALL)
def system(request) -> System:
    return make(request.param)


def test_registry_has_the_expected_names():
    expected = {
        "simple-car",
        "dubins",
        "reeds-shepp",
        "diff-drive",
        "car-trailers",
        "double-integrator",
        "lander",
    }
    assert set(ALL) == expected


def test_metadata_is_consistent(system):
    n, m = system.state_dim, system.action_dim
    assert len(system.state_names) == n and len(system.action_names) == m
    for arr, size in [
        (system.state_lower, n),
        (system.state_upper, n),
        (system.action_lower, m),
        (system.action_upper, m),
    ]:
        assert arr.shape == (size,) and arr.dtype == float
    assert np.all(system.state_lower <= system.state_upper)
    assert np.all(system.action_lower < system.action_upper)
    assert np.all(np.isfinite(system.action_lower)) and np.all(np.isfinite(system.action_upper))
    assert set(system.angle_indices) <= set(range(n))
    assert set(system.config_indices) <= set(range(n)) and system.config_indices
    if system.heading_index is not None:
        assert system.heading_index in system.angle_indices
    for i in system.angle_indices:
        assert (system.state_lower[i], system.state_upper[i]) == (-np.pi, np.pi)
    assert system.name in repr(system)
    for key, value in system.params.items():
        assert f"{key}={value!r}" in repr(system)
    assert set(system.params) <= set(parameters(system.name))


def test_action_set_within_bounds(system):
    ud = system.action_set
    assert ud is not None and ud.ndim == 2 and ud.shape[1] == system.action_dim
    assert len(np.unique(ud, axis=0)) == len(ud)
    assert np.all(ud >= system.action_lower) and np.all(ud <= system.action_upper)


def test_f_finite_and_shaped(system):
    x, u = draws(system, 1, (4, 5))
    xdot = system.f(x, u)
    assert xdot.shape == (4, 5, system.state_dim)
    assert np.all(np.isfinite(xdot))


def test_f_numpy_equals_casadi(system):
    x, u = draws(system, 2, 50)
    got = system.f(x, u)
    fun = system.f_casadi
    assert fun.name_in() == ["x", "u"] and fun.name_out() == ["xdot"]
    want = np.array(fun.map(50)(x.T, u.T)).T
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert isinstance(fun.sx_in(0), ca.SX)


def test_f_batched_equals_loop_and_broadcasts(system):
    x, u = draws(system, 3, 20)
    batched = system.f(x, u)
    loop = np.array([system.f(xi, ui) for xi, ui in zip(x, u, strict=True)])
    np.testing.assert_allclose(batched, loop, rtol=1e-14, atol=1e-14)
    # one action broadcast against a batch of states, and a (2, 1) × (3,) grid
    np.testing.assert_allclose(system.f(x, u[0]), system.f(x, np.tile(u[0], (20, 1))))
    assert system.f(x[:2, None, :], u[:3]).shape == (2, 3, system.state_dim)


def test_step_batched_equals_loop(system):
    x, u = draws(system, 4, 12)
    batched = system.step(x, u, 0.2)
    loop = np.array([system.step(xi, ui, 0.2) for xi, ui in zip(x, u, strict=True)])
    np.testing.assert_allclose(batched, loop, rtol=1e-13, atol=1e-13)
    assert batched.shape == x.shape and np.all(np.isfinite(batched))


def test_step_wraps_angles(system):
    x, u = draws(system, 5, 30)
    xn = system.step(x, u, 2.0)
    for i in system.angle_indices:
        assert np.all(xn[:, i] > -np.pi) and np.all(xn[:, i] <= np.pi)


def test_jacobians_match_casadi_and_finite_differences(system):
    x, u = draws(system, 6, (3, 4))
    n, m = system.state_dim, system.action_dim
    a, b = system.jacobians(x, u)
    assert a.shape == (3, 4, n, n) and b.shape == (3, 4, n, m)
    fun = system.jacobians_casadi
    assert fun.name_out() == ["A", "B"]
    a0, b0 = fun(x[1, 2], u[1, 2])
    np.testing.assert_allclose(a[1, 2], a0.full(), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b[1, 2], b0.full(), rtol=1e-12, atol=1e-12)
    # an independent check: central differences of the numpy f
    eps = 1e-6
    xe, ue = x[..., None, :], u[..., None, :]  # one row per perturbed component
    ex, eu = np.eye(n) * eps, np.eye(m) * eps
    fd_a = (system.f(xe + ex, ue) - system.f(xe - ex, ue)) / (2 * eps)
    fd_b = (system.f(xe, ue + eu) - system.f(xe, ue - eu)) / (2 * eps)
    np.testing.assert_allclose(a, np.swapaxes(fd_a, -1, -2), atol=1e-6)
    np.testing.assert_allclose(b, np.swapaxes(fd_b, -1, -2), atol=1e-6)


def test_step_equals_fine_rk4(system):
    x, u = draws(system, 7, 25)
    fine = system.step_rk4(x, u, 0.7, substeps=400)
    if system.has_exact_step:
        assert np.all(state_gap(system, system.step(x, u, 0.7), fine) < 1e-8)
    else:  # the default step is RK4 with ⌈dt / max_rk4_step⌉ substeps
        default = system.step_rk4(x, u, 0.7, substeps=system.default_substeps(0.7))
        np.testing.assert_array_equal(system.step(x, u, 0.7), default)
        assert np.all(state_gap(system, default, fine) < 1e-8)


def test_discrete_casadi_equals_step_rk4(system):
    x, u = draws(system, 8, 10)
    fun = system.discrete_casadi(0.3, 6)
    assert fun.name_in() == ["x", "u"] and fun.name_out() == ["x_next"]
    sym = np.array(fun.map(10)(x.T, u.T)).T
    num = system.step_rk4(x, u, 0.3, substeps=6)
    assert np.all(state_gap(system, sym, num) < 1e-12)
    assert system.discrete_casadi(0.3, 6) is fun


def test_same_seed_same_draws(system):
    xa, ua = draws(system, 9, 7)
    xb, ub = draws(system, 9, 7)
    xc, _ = draws(system, 10, 7)
    np.testing.assert_array_equal(xa, xb)
    np.testing.assert_array_equal(ua, ub)
    assert not np.array_equal(xa, xc)
    assert np.all(ua >= system.action_lower) and np.all(ua <= system.action_upper)


def test_clip_action(system):
    big = np.stack([system.action_lower - 3.0, system.action_upper + 3.0])
    np.testing.assert_array_equal(
        system.clip_action(big), np.stack([system.action_lower, system.action_upper])
    )


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_state_raises(system, bad):
    x, u = draws(system, 11, 3)
    x[1, 0] = bad
    for call in (system.f, system.jacobians, lambda x, u: system.step(x, u, 0.1)):
        with pytest.raises(InvalidStateError, match="NaN or inf"):
            call(x, u)
    with pytest.raises(InvalidStateError):
        system.check_state(x)
    u[0, -1] = bad
    with pytest.raises(InvalidStateError, match="action"):
        system.f(x[0], u)


def test_wrong_shape_raises(system):
    x, u = draws(system, 12, 3)
    n, m = system.state_dim, system.action_dim
    with pytest.raises(InvalidStateError, match=rf"\(\.\.\., {n}\), got shape \(3, {n + 1}\)"):
        system.f(np.zeros((3, n + 1)), u)
    with pytest.raises(InvalidStateError, match=rf"\(\.\.\., {m}\)"):
        system.step(x, np.zeros(m + 1), 0.1)
    with pytest.raises(InvalidStateError):
        system.check_state(1.0)
    with pytest.raises(InvalidStateError):
        system.wrap(np.zeros(n - 1))


@pytest.mark.parametrize("dt", [0.0, -0.1, np.nan, np.inf, "0.1", True])
def test_bad_dt_raises(system, dt):
    x, u = draws(system, 13, 2)
    with pytest.raises(ConfigError, match="dt"):
        system.step(x, u, dt)
    with pytest.raises(ValueError):
        system.step_rk4(x, u, dt)


@pytest.mark.parametrize("substeps", [0, -1, 2.5])
def test_bad_substeps_raises(system, substeps):
    x, u = draws(system, 14, 2)
    with pytest.raises(ConfigError, match="substeps"):
        system.step(x, u, 0.1, substeps=substeps)


def test_default_substeps_cover_max_rk4_step(system):
    dt = 0.3
    k = system.default_substeps(dt)
    assert dt / k <= system.max_rk4_step * (1 + 1e-9) and dt / (k - 1) > system.max_rk4_step


def test_unknown_parameter_is_named(system):
    with pytest.raises(ConfigError, match="'bogus'") as info:
        make(system.name, bogus=1.0)
    for accepted in parameters(system.name):
        assert accepted in str(info.value)


def test_unknown_system_lists_known_names():
    with pytest.raises(UnknownNameError) as info:
        make("hovercraft")
    message = str(info.value)
    assert "'hovercraft'" in message
    for name in ALL:
        assert name in message


def test_sampling_unbounded_state_needs_a_box():
    with pytest.raises(ConfigError, match="lower=/upper="):
        make("dubins").sample_states(np.random.default_rng(0), 3)
