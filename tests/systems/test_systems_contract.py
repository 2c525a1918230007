"""Contract tests run over every registered system (dm_control suite_test style)."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco.errors import ConfigError, InvalidStateError, UnknownNameError
from wf_mujoco.systems import System, make, names, parameters
from wf_mujoco.systems.contract import CHECKS, check_system, draws

ALL = names()


@pytest.fixture(params=ALL)
def system(request) -> System:
    return make(request.param)


@pytest.mark.parametrize("check", sorted(CHECKS))
def test_public_contract_check(system, check):
    CHECKS[check](system, 0)


def test_the_public_check_names_what_a_broken_system_breaks():
    class BadCasadi(type(make("double-integrator"))):
        def _dynamics(self, x, u, ops):
            out = super()._dynamics(x, u, ops)
            if ops.backend == "numpy":  # a numpy f that drifts from the symbolic one
                out[0] = out[0] + 1e-3
            return out

    with pytest.raises(AssertionError, match=r"^f-casadi: numpy f differs from CasADi f"):
        check_system(BadCasadi())
    check_system(make("double-integrator"))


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


def test_repr_names_the_system_and_its_parameters(system):
    assert system.action_set is not None  # every built-in has a U_d
    assert system.name in repr(system)
    for key, value in system.params.items():
        assert f"{key}={value!r}" in repr(system)
    assert set(system.params) <= set(parameters(system.name))


def test_default_step_is_rk4_with_the_default_substeps(system):
    x, u = draws(system, 7, 25)
    if not system.has_exact_step:  # RK4 with ⌈dt / max_rk4_step⌉ substeps
        default = system.step_rk4(x, u, 0.7, substeps=system.default_substeps(0.7))
        np.testing.assert_array_equal(system.step(x, u, 0.7), default)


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
