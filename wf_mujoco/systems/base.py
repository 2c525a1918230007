"""The System interface: a state transition equation ``ẋ = f(x, u)`` (eq. (3)).

A system writes its dynamics once, in :meth:`System._dynamics`, over lists of scalar
components and an :class:`Ops` namespace. The base class turns that one definition into
a batched numpy ``f``, a CasADi ``f``, CasADi Jacobians, and the discrete-time model of
Section II-C (time step Δt, action held constant, finite action set ``U_d``).
"""

from __future__ import annotations

import abc
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, InvalidStateError

Size = int | Sequence[int]

TAGS: dict[str, str] = {
    "kinematic": "velocities are the actions (first-order)",
    "kinodynamic": "accelerations are the actions (second-order)",
    "wheeled": "drives on wheels with a speed and a turn command (path trackers, odometry)",
    "steered": "Ackermann steering: wheelbase, phi_max, speed_min, speed_max",
    "car": "a single steered body (simple, Dubins, Reeds–Shepp car)",
    "trailers": "pulls passive trailers on hitches",
    "differential": "two driven wheels: wheel_radius, axle_length, wheel_speed_max",
    "point-mass": "a mass pushed by forces, x = (q, v)",
    "point": "older name of point-mass",
    "linear": "f is linear in x and u (the Kalman filter applies)",
    "thrusters": "pushed by on/off thrusters against gravity",
    "heading": "the state has a heading angle (heading_index)",
    "planar": "the configuration is a position in a plane, plus angles",
    "reverses": "can drive backward (speed_min < 0)",
}
"""Capability tags a system may carry, and what each promises. Tags a system's parameters
decide (``heading``, ``planar``, ``reverses``) are added per instance."""


@dataclass(frozen=True)
class Ops:
    """The elementary functions a ``_dynamics`` definition may call (one per backend)."""

    backend: str
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    tan: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]


NUMPY_OPS = Ops("numpy", np.sin, np.cos, np.tan, np.sqrt, np.exp, np.arctan2)
CASADI_OPS = Ops("casadi", ca.sin, ca.cos, ca.tan, ca.sqrt, ca.exp, ca.atan2)


def check_dt(dt: Any) -> float:
    """Return ``dt`` (s) as a float, or raise ConfigError unless it is a finite number > 0."""
    if isinstance(dt, bool) or not isinstance(dt, Real) or not math.isfinite(dt) or dt <= 0:
        raise ConfigError(f"dt={dt!r} is invalid; choose a finite time step dt > 0 (s)")
    return float(dt)


MAX_SUBSTEPS = 10_000
"""The most integrator substeps of one step (RK4 stages per Δt)."""

MAX_PARAM = 1e6
"""The largest magnitude of a real system parameter (m, m/s, kg, N, ...) unless a
tighter range is stated: far beyond any robot, small enough to keep f's arithmetic finite."""


def check_substeps(substeps: Any) -> int:
    """Return ``substeps`` as an int, or raise ConfigError unless it is in [1, MAX_SUBSTEPS]."""
    if (
        isinstance(substeps, bool)
        or not isinstance(substeps, Integral)
        or not 1 <= substeps <= MAX_SUBSTEPS
    ):
        raise ConfigError(
            f"substeps={substeps!r} is invalid; choose an integer 1 <= substeps <= {MAX_SUBSTEPS}"
        )
    return int(substeps)


def real_param(
    name: str,
    value: Any,
    *,
    low: float = -MAX_PARAM,
    high: float = MAX_PARAM,
    low_open: bool = True,
    high_open: bool = False,
    unit: str = "",
) -> float:
    """Return a real parameter as a float, or raise ConfigError naming it and its range.

    The value must be finite and lie in the interval from ``low`` to ``high`` (open or
    closed at each end as flagged); by default (−MAX_PARAM, MAX_PARAM].
    """
    try:
        ok = not isinstance(value, bool) and isinstance(value, Real) and math.isfinite(value)
    except OverflowError:  # an int beyond the floats
        ok = False
    if ok:
        v = float(value)
        ok = (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
    if not ok:
        left = f"{low:g} {'<' if low_open else '<='} " if math.isfinite(low) else ""
        right = f" {'<' if high_open else '<='} {high:g}" if math.isfinite(high) else ""
        allowed = f"{left}{name}{right}" if (left or right) else f"a finite {name}"
        units = f" ({unit})" if unit else ""
        raise ConfigError(f"{name}={value!r} is invalid; choose {allowed}{units}")
    return v


def int_param(name: str, value: Any, *, minimum: int, maximum: int) -> int:
    """Return an integer parameter, or raise ConfigError unless minimum ≤ it ≤ maximum."""
    integer = not isinstance(value, bool) and isinstance(value, Integral)
    if not integer or not minimum <= value <= maximum:
        raise ConfigError(
            f"{name}={value!r} is invalid; choose an integer {minimum} <= {name} <= {maximum}"
        )
    return int(value)


def _readonly(values: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(values, dtype=float).reshape(shape)
    arr.setflags(write=False)
    return arr


class System(abc.ABC):
    """A state transition equation ``ẋ = f(x, u)`` with named, bounded components.

    Subclasses implement :meth:`_dynamics` once and call ``super().__init__`` with their
    metadata. States are ``(..., n)`` arrays, actions ``(..., m)``; SI units, angles in
    rad wrapped to (−π, π].

    Attributes:
        name: registry name (``"dubins"``, ...), set by ``@register``.
        tags: capability tags (:data:`TAGS`): the class's, declared with ``@register``,
            plus those its parameters decide (``heading``, ``planar``, ``reverses``).
        max_rk4_step: the largest RK4 substep (s) that :meth:`step` uses by default.
        has_exact_step: True when :meth:`step` uses a closed form instead of RK4.
        plane: the world plane the configuration's (x, y) lies in, ``"xy"`` (ground
            robots) or ``"xz"`` (the lander: horizontal, vertical).
        robot: the MuJoCo robot template that models the system, a name in
            ``wf_mujoco.sim.robots.ROBOTS`` (``"car"``, ...) or a ``"module:attribute"``
            reference; None when there is none (its true world then needs an MJCF and
            an adapter table).
    """

    name: ClassVar[str] = ""
    tags: frozenset[str] = frozenset()
    plane: ClassVar[str] = "xy"
    robot: ClassVar[str | None] = None
    max_rk4_step: ClassVar[float] = 0.01
    has_exact_step: ClassVar[bool] = False

    def __init__(
        self,
        *,
        state_names: Sequence[str],
        action_names: Sequence[str],
        state_lower: ArrayLike,
        state_upper: ArrayLike,
        action_lower: ArrayLike,
        action_upper: ArrayLike,
        config_indices: Sequence[int],
        angle_indices: Sequence[int] = (),
        heading_index: int | None = None,
        action_set: ArrayLike | None = None,
        params: dict[str, Any],
    ):
        self.state_names: tuple[str, ...] = tuple(state_names)
        self.action_names: tuple[str, ...] = tuple(action_names)
        n, m = len(self.state_names), len(self.action_names)
        self.state_lower = _readonly(state_lower, (n,))
        self.state_upper = _readonly(state_upper, (n,))
        self.action_lower = _readonly(action_lower, (m,))
        self.action_upper = _readonly(action_upper, (m,))
        self.config_indices: tuple[int, ...] = tuple(int(i) for i in config_indices)
        self.angle_indices: tuple[int, ...] = tuple(int(i) for i in angle_indices)
        self.heading_index = heading_index
        self.action_set = None if action_set is None else _readonly(action_set, (-1, m))
        self._params = dict(params)
        self._angle_idx = np.array(self.angle_indices, dtype=int)
        self._discrete_cache: dict[tuple, ca.Function] = {}
        self.tags = frozenset(type(self).tags) | self._derived_tags()

    def _derived_tags(self) -> frozenset[str]:
        """The tags this instance's parameters decide (see :data:`TAGS`)."""
        found = set()
        if self.heading_index is not None:
            found.add("heading")
        positions = [i for i in self.config_indices if i not in self.angle_indices]
        if len(positions) == 2:
            found.add("planar")
        if "steered" in type(self).tags and self.action_lower[0] < 0:
            found.add("reverses")
        return frozenset(found)

    # ----------------------------------------------------------------- definition

    @abc.abstractmethod
    def _dynamics(self, x: list[Any], u: list[Any], ops: Ops) -> list[Any]:
        """Return the components of ``ẋ`` from components of ``x`` and ``u``.

        Each component is a numpy array (broadcastable) or a CasADi SX scalar; write
        the equations with arithmetic operators and ``ops`` only.
        """

    def _step_exact(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """Closed-form step for systems with ``has_exact_step``; the result is wrapped after."""
        raise NotImplementedError(f"{type(self).__name__} has no closed-form step")

    # ------------------------------------------------------------------- metadata

    @property
    def state_dim(self) -> int:
        """n, the dimension of the state space X."""
        return len(self.state_names)

    @property
    def action_dim(self) -> int:
        """m, the dimension of the action space U."""
        return len(self.action_names)

    @property
    def params(self) -> dict[str, Any]:
        """The constructor parameters in use (a copy, for records)."""
        return dict(self._params)

    def __repr__(self) -> str:
        parts = [type(self).__name__, repr(self.name)]
        parts += [f"{k}={v!r}" for k, v in self._params.items()]
        return f"<{' '.join(parts)}>"

    # ----------------------------------------------------------------- validation

    def _check(self, values: ArrayLike, size: int, what: str) -> np.ndarray:
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidStateError(
                f"{self.name}: {what} must be a float array of shape (..., {size}); {exc}"
            ) from None
        if arr.ndim == 0 or arr.shape[-1] != size:
            raise InvalidStateError(
                f"{self.name}: expected {what} of shape (..., {size}), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise InvalidStateError(
                f"{self.name}: {what} holds NaN or inf at index {tuple(int(i) for i in bad)}"
            )
        return arr

    def check_state(self, x: ArrayLike) -> np.ndarray:
        """Return ``x`` as a float ``(..., n)`` array; InvalidStateError on bad shape, NaN, inf."""
        return self._check(x, self.state_dim, "state")

    def check_action(self, u: ArrayLike) -> np.ndarray:
        """Return ``u`` as a float ``(..., m)`` array; InvalidStateError on bad shape, NaN, inf."""
        return self._check(u, self.action_dim, "action")

    def clip_action(self, u: ArrayLike) -> np.ndarray:
        """Clip actions ``(..., m)`` to ``[action_lower, action_upper]``."""
        return np.clip(self.check_action(u), self.action_lower, self.action_upper)

    def wrap(self, x: ArrayLike) -> np.ndarray:
        """Return a copy of states ``(..., n)`` with the angle components wrapped to (−π, π]."""
        return self._wrap(self.check_state(x))

    def _wrap(self, x: np.ndarray) -> np.ndarray:
        out = np.array(x, dtype=float)
        if self.angle_indices:
            out[..., self._angle_idx] = wrap_angle(out[..., self._angle_idx])
        return out

    # ------------------------------------------------------------------- sampling

    def sample_states(
        self,
        rng: np.random.Generator,
        size: Size = (),
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> np.ndarray:
        """Uniform states ``(*size, n)`` in the state bounds intersected with [lower, upper].

        ``lower``/``upper`` (scalar or ``(n,)``) must make every component bounded.
        """
        lo, hi = self.state_lower, self.state_upper
        if lower is not None:
            lo = np.maximum(lo, np.broadcast_to(np.asarray(lower, dtype=float), lo.shape))
        if upper is not None:
            hi = np.minimum(hi, np.broadcast_to(np.asarray(upper, dtype=float), hi.shape))
        return self._uniform(rng, size, lo, hi, self.state_names, "sample_states")

    def sample_actions(self, rng: np.random.Generator, size: Size = ()) -> np.ndarray:
        """Uniform actions ``(*size, m)`` within the action bounds."""
        return self._uniform(
            rng, size, self.action_lower, self.action_upper, self.action_names, "sample_actions"
        )

    def _uniform(self, rng, size, lo, hi, names, caller) -> np.ndarray:
        for i, name in enumerate(names):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) or lo[i] > hi[i]:
                raise ConfigError(
                    f"{self.name}: component {name!r} has bounds [{lo[i]}, {hi[i]}]; "
                    f"pass finite lower=/upper= to {caller}"
                )
        shape = (int(size),) if isinstance(size, Integral) else tuple(size)
        return rng.uniform(lo, hi, size=(*shape, len(names)))

    # -------------------------------------------------------------- continuous f

    def _rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        xs = [x[..., i] for i in range(self.state_dim)]
        us = [u[..., j] for j in range(self.action_dim)]
        out = self._dynamics(xs, us, NUMPY_OPS)
        return np.stack([np.broadcast_to(np.asarray(c, dtype=float), batch) for c in out], -1)

    def f(self, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        """ẋ = f(x, u) (eq. (3)): states ``(..., n)``, actions ``(..., m)`` → ``(..., n)``.

        Leading axes of ``x`` and ``u`` broadcast against each other.
        """
        return self._rhs(self.check_state(x), self.check_action(u))

    def _symbols(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        x = ca.SX.sym("x", self.state_dim)
        u = ca.SX.sym("u", self.action_dim)
        xs = [x[i] for i in range(self.state_dim)]
        us = [u[j] for j in range(self.action_dim)]
        return x, u, ca.vertcat(*self._dynamics(xs, us, CASADI_OPS))

    @functools.cached_property
    def f_casadi(self) -> ca.Function:
        """``casadi.Function("f", [x (n,1), u (m,1)], [xdot (n,1)])`` of the same f."""
        x, u, xdot = self._symbols()
        return ca.Function("f", [x, u], [xdot], ["x", "u"], ["xdot"])

    @functools.cached_property
    def jacobians_casadi(self) -> ca.Function:
        """``casadi.Function("jacobians", [x, u], [A (n,n), B (n,m)])``, A = ∂f/∂x, B = ∂f/∂u."""
        x, u, xdot = self._symbols()
        a, b = ca.jacobian(xdot, x), ca.jacobian(xdot, u)
        return ca.Function("jacobians", [x, u], [a, b], ["x", "u"], ["A", "B"])

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Linearisation of f: A = ∂f/∂x ``(..., n, n)`` and B = ∂f/∂u ``(..., n, m)``."""
        x, u = self.check_state(x), self.check_action(u)
        n, m = self.state_dim, self.action_dim
        batch = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        count = math.prod(batch)
        if count == 0:
            return np.zeros((*batch, n, n)), np.zeros((*batch, n, m))
        xb = np.broadcast_to(x, (*batch, n)).reshape(count, n)
        ub = np.broadcast_to(u, (*batch, m)).reshape(count, m)
        a, b = self.jacobians_casadi.map(count)(xb.T, ub.T)
        # map() concatenates the per-sample matrices horizontally: (n, count * cols).
        a = a.full().reshape(n, count, n).transpose(1, 0, 2)
        b = b.full().reshape(n, count, m).transpose(1, 0, 2)
        return a.reshape(*batch, n, n), b.reshape(*batch, n, m)

    # -------------------------------------------------------- discrete-time model

    def default_substeps(self, dt: float) -> int:
        """RK4 substeps used when none are given: ⌈dt / max_rk4_step⌉."""
        return max(1, math.ceil(check_dt(dt) / self.max_rk4_step * (1.0 - 1e-12)))

    def _substeps(self, dt: float, substeps: int | None) -> int:
        return self.default_substeps(dt) if substeps is None else check_substeps(substeps)

    def _rk4(self, x: np.ndarray, u: np.ndarray, dt: float, substeps: int) -> np.ndarray:
        h = dt / substeps
        for _ in range(substeps):
            k1 = self._rhs(x, u)
            k2 = self._rhs(x + 0.5 * h * k1, u)
            k3 = self._rhs(x + 0.5 * h * k2, u)
            k4 = self._rhs(x + h * k3, u)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x

    def step_rk4(
        self, x: ArrayLike, u: ArrayLike, dt: float, *, substeps: int | None = None
    ) -> np.ndarray:
        """State after holding ``u`` for ``dt`` s, by RK4 with ``substeps`` equal substeps.

        ``x`` ``(..., n)``, ``u`` ``(..., m)`` → ``(..., n)``, angles wrapped.
        """
        x, u = self.check_state(x), self.check_action(u)
        dt = check_dt(dt)
        return self._wrap(self._rk4(x, u, dt, self._substeps(dt, substeps)))

    def step(
        self, x: ArrayLike, u: ArrayLike, dt: float, *, substeps: int | None = None
    ) -> np.ndarray:
        """Discrete-time model: the state after holding ``u`` constant for ``dt`` s.

        Exact (closed form) when ``has_exact_step``, where ``substeps`` is not needed and
        is ignored; otherwise RK4 with ``substeps`` (default ⌈dt / max_rk4_step⌉).
        ``x`` ``(..., n)``, ``u`` ``(..., m)`` → ``(..., n)``, angles wrapped.
        """
        if not self.has_exact_step:
            return self.step_rk4(x, u, dt, substeps=substeps)
        x, u = self.check_state(x), self.check_action(u)
        dt = check_dt(dt)
        if substeps is not None:
            check_substeps(substeps)
        return self._wrap(self._step_exact(x, u, dt))

    def rk4_casadi(self, substeps: int) -> ca.Function:
        """``casadi.Function("rk4", [x, u, h], [x_next])``: ``substeps`` RK4 steps over a
        symbolic duration ``h`` [s], for optimisers whose interval length is a variable
        (free final time). Angles are not wrapped."""
        substeps = check_substeps(substeps)
        key = ("h", substeps)
        if key not in self._discrete_cache:
            x = ca.SX.sym("x", self.state_dim)
            u = ca.SX.sym("u", self.action_dim)
            h = ca.SX.sym("h")
            self._discrete_cache[key] = ca.Function(
                "rk4", [x, u, h], [self._rk4_symbolic(x, u, h / substeps, substeps)]
            )
        return self._discrete_cache[key]

    def _rk4_symbolic(self, x, u, h, substeps: int):
        f, xk = self.f_casadi, x
        for _ in range(substeps):
            k1 = f(xk, u)
            k2 = f(xk + 0.5 * h * k1, u)
            k3 = f(xk + 0.5 * h * k2, u)
            k4 = f(xk + h * k3, u)
            xk = xk + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return xk

    def discrete_casadi(self, dt: float, substeps: int | None = None) -> ca.Function:
        """``casadi.Function("F", [x, u], [x_next])``: the RK4 step of :meth:`step_rk4`.

        Symbolic, for BVPs and trajectory optimisation; angles are not wrapped (the wrap
        is discontinuous).
        """
        dt = check_dt(dt)
        substeps = self._substeps(dt, substeps)
        key = (dt, substeps)
        if key not in self._discrete_cache:
            x = ca.SX.sym("x", self.state_dim)
            u = ca.SX.sym("u", self.action_dim)
            xk = self._rk4_symbolic(x, u, dt / substeps, substeps)
            self._discrete_cache[key] = ca.Function("F", [x, u], [xk], ["x", "u"], ["x_next"])
        return self._discrete_cache[key]
