"""The System contract as a public check, for plugin authors' tests and ours.

A system written as a :class:`~wf_mujoco.systems.base.System` subclass gets its numpy
``f``, CasADi ``f``, Jacobians and discrete-time steps from one definition; this module
checks that they agree and behave (the contract the planners, filters and the MuJoCo
loop rely on)::

    from wf_mujoco.systems.contract import check_system

    def test_my_rover_keeps_the_contract():
        check_system(MyRover())  # AssertionError naming the broken check

Each check takes the system and a seed, and raises AssertionError with a message that
names what is wrong; :data:`CHECKS` lists them by name.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wf_mujoco.errors import InvalidStateError
from wf_mujoco.systems.base import TAGS, System, wrap_angle

__all__ = ["BOX", "CHECKS", "check_system", "draws", "state_gap"]

BOX = 5.0
"""Half-width (m, or m/s) of the box sampled for unbounded state components."""


def draws(system: System, seed: int, size: int | tuple[int, ...]):
    """States ``(*size, n)`` and actions ``(*size, m)`` drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    x = system.sample_states(rng, size, lower=-BOX, upper=BOX)
    u = system.sample_actions(rng, size)
    return x, u


def state_gap(system: System, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a − b| ``(..., n)`` with angle components compared on the circle."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    idx = list(system.angle_indices)
    d[..., idx] = wrap_angle(d[..., idx])
    return np.abs(d)


def _close(got, want, what: str, *, rtol: float, atol: float) -> None:
    """AssertionError ``what`` (one line, with the largest difference) unless close."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    if got.shape != want.shape:
        raise AssertionError(f"{what}: shapes {got.shape} and {want.shape}")
    if not np.allclose(got, want, rtol=rtol, atol=atol, equal_nan=False):
        worst = float(np.nanmax(np.abs(got - want))) if got.size else 0.0
        raise AssertionError(f"{what} (largest difference {worst:.3g})")


def check_metadata(system: System, seed: int = 0) -> None:
    """Names, bounds, indices and tags are consistent."""
    n, m = system.state_dim, system.action_dim
    assert len(system.state_names) == n and len(system.action_names) == m, "names vs dims"
    for arr, size, what in [
        (system.state_lower, n, "state_lower"),
        (system.state_upper, n, "state_upper"),
        (system.action_lower, m, "action_lower"),
        (system.action_upper, m, "action_upper"),
    ]:
        assert arr.shape == (size,) and arr.dtype == float, f"{what} must be ({size},) floats"
    assert np.all(system.state_lower <= system.state_upper), "state_lower > state_upper"
    assert np.all(system.action_lower < system.action_upper), "action_lower ≥ action_upper"
    assert np.all(np.isfinite(system.action_lower)), "action bounds must be finite"
    assert np.all(np.isfinite(system.action_upper)), "action bounds must be finite"
    assert set(system.angle_indices) <= set(range(n)), "angle_indices out of range"
    assert system.config_indices and set(system.config_indices) <= set(range(n)), (
        "config_indices must be non-empty state indices"
    )
    if system.heading_index is not None:
        assert system.heading_index in system.angle_indices, "the heading must be an angle"
    for i in system.angle_indices:
        assert (system.state_lower[i], system.state_upper[i]) == (-np.pi, np.pi), (
            f"angle component {i} must be bounded by (−π, π]"
        )
    unknown = set(system.tags) - set(TAGS)
    assert not unknown, f"unknown tags {sorted(unknown)}; known: {sorted(TAGS)}"


def check_action_set(system: System, seed: int = 0) -> None:
    """U_d, if any, is a (k, m) set of distinct actions within the bounds."""
    ud = system.action_set
    if ud is None:
        return
    assert ud.ndim == 2 and ud.shape[1] == system.action_dim, "U_d must be (k, m)"
    assert len(np.unique(ud, axis=0)) == len(ud), "U_d has repeated actions"
    inside = np.all(ud >= system.action_lower) and np.all(ud <= system.action_upper)
    assert inside, "U_d leaves the action bounds"


def check_f(system: System, seed: int = 0) -> None:
    """f is finite, shaped ``(..., n)``, batched equal to a loop, and broadcasts."""
    x, u = draws(system, seed + 1, (4, 5))
    xdot = system.f(x, u)
    assert xdot.shape == (4, 5, system.state_dim), f"f(x, u) has shape {xdot.shape}"
    assert np.all(np.isfinite(xdot)), "f is not finite at sampled states and actions"
    x, u = draws(system, seed + 3, 20)
    batched = system.f(x, u)
    loop = np.array([system.f(xi, ui) for xi, ui in zip(x, u, strict=True)])
    _close(batched, loop, "batched f differs from a loop", rtol=1e-14, atol=1e-14)
    _close(system.f(x, u[0]), system.f(x, np.tile(u[0], (20, 1))), "f broadcast", rtol=0, atol=0)
    assert system.f(x[:2, None, :], u[:3]).shape == (2, 3, system.state_dim), "f broadcasting"


def check_f_casadi(system: System, seed: int = 0) -> None:
    """The CasADi f equals the numpy f (one definition, two backends)."""
    x, u = draws(system, seed + 2, 50)
    fun = system.f_casadi
    assert fun.name_in() == ["x", "u"] and fun.name_out() == ["xdot"], "f_casadi's names"
    want = np.array(fun.map(50)(x.T, u.T)).T
    _close(system.f(x, u), want, "numpy f differs from CasADi f", rtol=1e-12, atol=1e-12)


def check_jacobians(system: System, seed: int = 0) -> None:
    """Jacobians equal CasADi's and central differences of the numpy f."""
    x, u = draws(system, seed + 6, (3, 4))
    n, m = system.state_dim, system.action_dim
    a, b = system.jacobians(x, u)
    assert a.shape == (3, 4, n, n) and b.shape == (3, 4, n, m), "Jacobian shapes"
    a0, b0 = system.jacobians_casadi(x[1, 2], u[1, 2])
    _close(a[1, 2], a0.full(), "A differs from CasADi's", rtol=1e-12, atol=1e-12)
    _close(b[1, 2], b0.full(), "B differs from CasADi's", rtol=1e-12, atol=1e-12)
    eps = 1e-6
    xe, ue = x[..., None, :], u[..., None, :]  # one row per perturbed component
    ex, eu = np.eye(n) * eps, np.eye(m) * eps
    fd_a = (system.f(xe + ex, ue) - system.f(xe - ex, ue)) / (2 * eps)
    fd_b = (system.f(xe, ue + eu) - system.f(xe, ue - eu)) / (2 * eps)
    _close(a, np.swapaxes(fd_a, -1, -2), "A differs from finite differences", rtol=0, atol=1e-6)
    _close(b, np.swapaxes(fd_b, -1, -2), "B differs from finite differences", rtol=0, atol=1e-6)


def check_step(system: System, seed: int = 0) -> None:
    """step is batched equal to a loop, wraps angles, and equals a fine RK4."""
    x, u = draws(system, seed + 4, 12)
    batched = system.step(x, u, 0.2)
    loop = np.array([system.step(xi, ui, 0.2) for xi, ui in zip(x, u, strict=True)])
    _close(batched, loop, "batched step differs from a loop", rtol=1e-13, atol=1e-13)
    assert batched.shape == x.shape and np.all(np.isfinite(batched)), "step not finite"
    x, u = draws(system, seed + 5, 30)
    xn = system.step(x, u, 2.0)
    for i in system.angle_indices:
        assert np.all(xn[:, i] > -np.pi) and np.all(xn[:, i] <= np.pi), f"angle {i} unwrapped"
    x, u = draws(system, seed + 7, 25)
    fine = system.step_rk4(x, u, 0.7, substeps=400)
    step = system.step(x, u, 0.7)
    assert np.all(state_gap(system, step, fine) < 1e-8), "step differs from a fine RK4"


def check_discrete_casadi(system: System, seed: int = 0) -> None:
    """The symbolic discrete-time step equals the numpy RK4 step."""
    x, u = draws(system, seed + 8, 10)
    fun = system.discrete_casadi(0.3, 6)
    assert fun.name_in() == ["x", "u"] and fun.name_out() == ["x_next"], "names"
    sym = np.array(fun.map(10)(x.T, u.T)).T
    num = system.step_rk4(x, u, 0.3, substeps=6)
    assert np.all(state_gap(system, sym, num) < 1e-12), "CasADi step differs from step_rk4"


def check_rejects_bad_states(system: System, seed: int = 0) -> None:
    """Non-finite states and actions raise InvalidStateError, never a NaN result."""
    for bad in (np.nan, np.inf):
        x, u = draws(system, seed + 11, 3)
        x[1, 0] = bad
        for call in (system.f, system.jacobians, lambda x, u: system.step(x, u, 0.1)):
            try:
                call(x, u)
            except InvalidStateError:
                continue
            raise AssertionError(f"a {bad} state was accepted")


def check_seeds(system: System, seed: int = 0) -> None:
    """The same seed draws the same states and actions; actions are within bounds."""
    xa, ua = draws(system, seed + 9, 7)
    xb, ub = draws(system, seed + 9, 7)
    assert np.array_equal(xa, xb) and np.array_equal(ua, ub), "a seed did not repeat"
    inside = np.all(ua >= system.action_lower) and np.all(ua <= system.action_upper)
    assert inside, "sample_actions left the bounds"


CHECKS: dict[str, Callable[[System, int], None]] = {
    "metadata": check_metadata,
    "action-set": check_action_set,
    "f": check_f,
    "f-casadi": check_f_casadi,
    "jacobians": check_jacobians,
    "step": check_step,
    "discrete-casadi": check_discrete_casadi,
    "bad-states": check_rejects_bad_states,
    "seeds": check_seeds,
}
"""Every check of the contract by name."""


def check_system(system: System, *, seed: int = 0) -> None:
    """Run every check of :data:`CHECKS` on ``system``; AssertionError names the first
    that fails (``"f-casadi: numpy f differs from CasADi f ..."``)."""
    if not isinstance(system, System):
        raise AssertionError(f"{system!r} is not a wf_mujoco.systems.System")
    for name, check in CHECKS.items():
        try:
            check(system, seed)
        except AssertionError as exc:
            raise AssertionError(f"{name}: {exc}") from None
