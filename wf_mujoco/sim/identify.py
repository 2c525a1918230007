"""Model identification: fit the parameters of f that a mismatch moves, from true-world rollouts.

The identified model is the system's own class with fitted physical parameters θ, plus a
gain g per action component on the command: the action that acts is ``g ⊙ u_cmd``, and

    f_id(x, u_cmd) = f_θ(x, g ⊙ u_cmd).

What is fitted is decided by the system's capability tags (never its name):

============================  ==========================================  ==============
tag                           parameters                                  gains act on
============================  ==========================================  ==============
``steered`` (not trailers)    ``speed_gain``, ``steering_gain``,          u_s, u_φ
                              ``wheelbase`` [m]
``differential``              ``wheel_radius`` [m], ``axle_length`` [m]   (none)
``thrusters``                 ``mass`` [kg], ``gravity`` [m/s²]           (none)
other ``point-mass``          ``accel_gain``                              every u_i
============================  ==========================================  ==============

A car's ``wheelbase`` is fitted only when named (``params=("speed_gain", "steering_gain",
"wheelbase")``): under steering bounds well below π/2 the data determine the ratio of
steering gain to wheelbase, not each (their correlation is ≈ 1 and the estimates of both
wander to absurd values), so by default the two gains are fitted.

The lander's thrusts stay nominal, so its ``mass`` is the one that fits the thrust/mass
ratio. No lag is fitted: none of the simplified models has an actuator-lag state. The
first-order lags of MuJoCo's servos and thrusters (and an ``actuator_lag`` or
``actuator_gain_scale`` mismatch, which slows a velocity servo but not the speed it
reaches) are kept out of the fit by ``settle``: a window starts only once its command has
been held that long, as :func:`~wf_mujoco.sim.gap.measure_gap` warms up. With
``settle=0`` a lag shows as a loss of gain averaged over the command changes.

The fit (:func:`fit_model`) is a least-squares prediction error over disjoint windows of
H control periods: each window predicts the measured x_{k+H} from the measured x_k under
the recorded commands, with the model's ``step`` (exact where the system has one); its
error is whitened by its sensor-noise covariance (both readings are noisy, see
:class:`_Windows`), and angles are wrapped. Confidence intervals come from the Jacobian
at the optimum, cov = s² (JᵀJ)⁻¹ with s² = RSS / (N − p), and Student's t.
:func:`collect_data` records exploratory rollouts in the true world, :func:`identify`
does both, and :func:`identified_scenario` is the scenario a planner believes afterwards.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize, stats

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.sim.gap import sample_free_states
from wf_mujoco.sim.mismatch import MismatchSample, MismatchSpec, geometry_overrides
from wf_mujoco.sim.sensors import SensorSuite
from wf_mujoco.sim.world import TrueWorld, _sample, build_world_model
from wf_mujoco.systems.base import System, check_dt, int_param, real_param

__all__ = [
    "PHI_MAX_CAP",
    "IdentificationData",
    "IdentifiedModel",
    "collect_data",
    "default_parameters",
    "fit_model",
    "identifiable_parameters",
    "identified_scenario",
    "identify",
]

PHI_MAX_CAP = math.pi / 2 - 0.01
"""The largest effective steering angle [rad] (tan u_φ stays finite): a fitted
steering_gain keeps gain × φmax at most this."""
MAX_ROLLOUTS = 1000
MAX_WINDOW = 1000
MAX_DURATION = 3600.0
"""The longest exploratory rollout [s]."""
SPEED_FRACTION = 0.5
"""Exploratory speeds are at least this fraction of their bound: a car's steering acts
only while it moves, and slow wheels tell little about wheel radius and track."""
SPEED_LIMIT = 1.0
"""Exploration of a system with velocity states keeps the nominal model's speed below
this [m/s], so that rollouts stay near their start instead of flying into a wall."""
CANDIDATES = 8
"""Random commands drawn per hold segment, among which exploration chooses."""
MAX_RESTARTS = 20
"""The most times one exploratory rollout starts again after a contact."""
SIGMA_FLOOR = 1e-3
"""The residual scale of a noiseless sensor's component (its units)."""
CONFIDENCE = 0.95
SINGULAR = 1e-12
"""A Jacobian whose smallest singular value is below this times its largest leaves some
parameter combination undetermined: its standard deviations are infinite."""


# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class _Param:
    """One identifiable parameter: a constructor parameter or a gain on actions."""

    name: str
    nominal: float
    low: float  # bounds of the fit, in units of the nominal value (ratios)
    high: float
    actions: tuple[int, ...] = ()  # the action components a gain multiplies
    default: bool = True  # fitted when no parameters are named

    @property
    def is_gain(self) -> bool:
        return bool(self.actions)


_SUPPORTED = (
    "steered cars (speed_gain, steering_gain, wheelbase), differential drives "
    "(wheel_radius, axle_length), thruster landers (mass, gravity) and other point masses "
    "(accel_gain)"
)


def _parameters(system: System) -> tuple[_Param, ...]:
    """The identifiable parameters of ``system``, by its tags; ConfigError if none."""
    tags = system.tags
    given = system.params

    def physical(name: str, *, low: float = 1e-3, default: bool = True) -> _Param:
        if name not in given:
            raise ConfigError(
                f"system {system.name!r} is tagged like a system with parameter {name!r} "
                f"but its parameters are {sorted(given)}; identification cannot fit it"
            )
        return _Param(name, float(given[name]), low, 1e3, default=default)

    if "trailers" in tags:
        pass  # a car, but its trailers' hitches are not modelled here
    elif "steered" in tags:
        phi_max = float(given.get("phi_max", system.action_upper[1]))
        return (
            _Param("speed_gain", 1.0, 1e-3, 1e3, actions=(0,)),
            _Param("steering_gain", 1.0, 1e-3, PHI_MAX_CAP / phi_max, actions=(1,)),
            # Under steering bounds well below π/2 the data fix tan(g φ) / L, i.e. the
            # ratio of the steering gain to the wheelbase (|ρ| ≈ 1): fitting both by
            # default gives absurd values of each, so the wheelbase is fitted on request.
            physical("wheelbase", default=False),
        )
    elif "differential" in tags:
        return physical("wheel_radius"), physical("axle_length")
    elif "thrusters" in tags:
        return physical("mass"), physical("gravity", low=0.0)
    elif "point-mass" in tags or "point" in tags:
        return (_Param("accel_gain", 1.0, 1e-3, 1e3, actions=tuple(range(system.action_dim))),)
    raise ConfigError(
        f"identification supports {_SUPPORTED}; system {system.name!r} "
        f"(tags: {', '.join(sorted(tags)) or 'none'}) is none of these"
    )


def identifiable_parameters(system: System) -> tuple[str, ...]:
    """The names of the parameters :func:`fit_model` can fit for ``system``."""
    return tuple(p.name for p in _parameters(system))


def default_parameters(system: System) -> tuple[str, ...]:
    """The names of the parameters :func:`fit_model` fits for ``system`` when none are
    named: all but a car's ``wheelbase``, which trades off with ``steering_gain``."""
    return tuple(p.name for p in _parameters(system) if p.default)


def _choose(system: System, params: Sequence[str] | str | None) -> tuple[_Param, ...]:
    """The parameters to fit: all identifiable ones, or the named subset (checked)."""
    every = _parameters(system)
    if params is None:
        return tuple(p for p in every if p.default)
    names = [params] if isinstance(params, str) else list(params)
    allowed = [p.name for p in every]
    bad = [n for n in names if n not in allowed]
    if bad or not names or len(set(names)) != len(names):
        what = f"unknown parameter {bad[0]!r}" if bad else "give each parameter once"
        if not names:
            what = "no parameters given"
        raise ConfigError(
            f"{what}; {system.name!r} identifies {', '.join(allowed)} (any non-empty subset)"
        )
    return tuple(p for p in every if p.name in names)


def _physical_values(params: Sequence[_Param], values: np.ndarray) -> dict[str, float]:
    return {p.name: float(v) for p, v in zip(params, values, strict=True) if not p.is_gain}


def _gains(system: System, params: Sequence[_Param], values: np.ndarray) -> np.ndarray:
    gains = np.ones(system.action_dim)
    for p, v in zip(params, values, strict=True):
        if p.is_gain:
            gains[list(p.actions)] = v
    return gains


def _rebuild(system: System, changes: Mapping[str, float]) -> System:
    """A system of ``system``'s class with constructor parameters ``changes`` replaced."""
    if not changes:
        return system
    return type(system)(**{**system.params, **changes})


def _effective_system(system: System, physical: Mapping[str, float], gains: np.ndarray) -> System:
    """The identified system: fitted physical parameters, action bounds scaled by the gains
    where the class has speed / steering / acceleration bound parameters."""
    changes = dict(physical)
    given = system.params
    if "steered" in system.tags:
        for key in ("speed_min", "speed_max"):
            if key in given:
                changes[key] = float(given[key]) * gains[0]
        if "phi_max" in given:
            changes["phi_max"] = min(float(given["phi_max"]) * gains[1], PHI_MAX_CAP)
    elif "thrusters" not in system.tags and "accel_max" in given:
        changes["accel_max"] = float(given["accel_max"]) * gains[0]
    return _rebuild(system, changes)


# ----------------------------------------------------------------------------- data


def _frozen(a: ArrayLike, what: str, ndim: int) -> np.ndarray:
    try:
        arr = np.array(a, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"IdentificationData {what} must be a float array") from None
    if arr.ndim != ndim:
        raise ConfigError(f"IdentificationData {what} must have {ndim} axes, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class IdentificationData:
    """Measured rollouts for identification.

    Attributes:
        states: ``(R, T+1, n)`` measured states of R rollouts (units of the state); NaN
            marks a missing measurement (a dropout, or padding after ``lengths``).
        commands: ``(R, T, m)`` the commands held over each control period.
        dt: the control period [s].
        sigma: ``(n,)`` measurement standard deviation per state component (> 0), the
            weights of the residuals.
        lengths: ``(R,)`` periods of rollout r that count (it may end early on a
            contact): commands ``[:L]`` and states ``[:L+1]``; default T for every one.
    """

    states: np.ndarray
    commands: np.ndarray
    dt: float
    sigma: np.ndarray
    lengths: np.ndarray | None = None

    def __post_init__(self) -> None:
        states = _frozen(self.states, "states", 3)
        commands = _frozen(self.commands, "commands", 3)
        r, t = commands.shape[:2]
        if states.shape[:2] != (r, t + 1):
            raise ConfigError(
                f"IdentificationData states {states.shape} and commands {commands.shape} "
                "disagree; give states (R, T+1, n) for commands (R, T, m)"
            )
        if r == 0 or t == 0:
            raise ConfigError("IdentificationData holds no rollout periods; collect some")
        n = states.shape[2]
        sigma = _frozen(self.sigma, "sigma", 1)
        if sigma.shape != (n,) or not (np.isfinite(sigma).all() and (sigma > 0).all()):
            raise ConfigError(
                f"IdentificationData sigma must be {n} finite values > 0 (one per state "
                f"component), got {sigma.tolist()}"
            )
        if self.lengths is None:
            lengths = np.full(r, t, dtype=int)
        else:
            raw = np.asarray(self.lengths)
            if raw.shape != (r,) or not np.issubdtype(raw.dtype, np.integer):
                raise ConfigError(
                    f"IdentificationData lengths must be {r} whole numbers, got {raw.tolist()}"
                )
            lengths = raw.astype(int)
            if (lengths < 0).any() or (lengths > t).any():
                raise ConfigError(
                    f"IdentificationData lengths must lie in [0, {t}], got {lengths.tolist()}"
                )
        lengths.setflags(write=False)
        for i, length in enumerate(lengths):
            if not np.isfinite(commands[i, :length]).all():
                raise ConfigError(
                    f"IdentificationData commands of rollout {i} hold NaN or inf within its "
                    f"{length} periods; record finite commands"
                )
            if np.isinf(states[i, : length + 1]).any():
                raise ConfigError(
                    f"IdentificationData states of rollout {i} hold inf; use NaN for a "
                    "missing measurement"
                )
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "commands", commands)
        object.__setattr__(self, "dt", check_dt(self.dt))
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "lengths", lengths)

    @property
    def periods(self) -> int:
        """The control periods that count, over all rollouts."""
        return int(self.lengths.sum())

    def windows(self, horizon: int, settle: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Disjoint prediction windows of ``horizon`` periods.

        Windows are placed greedily from the start of each rollout: a window at k covers
        the measurements k..k+H, and the next one starts at k+H+1 or later, so that one
        window's last measurement and the next one's first are different readings. A
        window needs finite measurements at both ends and, with ``settle`` > 0, a command
        held unchanged from ``settle`` periods before k to the window's end (the
        actuators have settled: a lag f cannot represent is left out of the fit).

        Returns:
            x_start ``(W, n)``, commands ``(W, H, m)``, x_end ``(W, n)``.
        """
        h = int_param("window", horizon, minimum=1, maximum=MAX_WINDOW)
        settle = int_param("settle", settle, minimum=0, maximum=MAX_WINDOW)
        rows, starts = [], []
        for r, length in enumerate(self.lengths):
            u = self.commands[r, : int(length)]
            # held[k]: periods the command of period k has been held before it
            same = np.concatenate([[False], (u[1:] == u[:-1]).all(axis=-1)])
            held = np.zeros(len(u), dtype=int)
            for k in range(1, len(u)):
                held[k] = held[k - 1] + 1 if same[k] else 0
            k = 0
            while k + h <= length:
                steady = settle == 0 or (held[k] >= settle and held[k + h - 1] - held[k] == h - 1)
                ok = (
                    steady
                    and np.isfinite(self.states[r, k]).all()
                    and np.isfinite(self.states[r, k + h]).all()
                )
                if ok:
                    rows.append(r)
                    starts.append(k)
                    k += h + 1
                else:
                    k += 1
        rows_a, starts_a = np.array(rows, dtype=int), np.array(starts, dtype=int)
        steps = starts_a[:, None] + np.arange(h)
        return (
            self.states[rows_a, starts_a],
            self.commands[rows_a[:, None], steps],
            self.states[rows_a, starts_a + h],
        )


# ----------------------------------------------------------------------------- model


def _proxy(mapping: Mapping) -> Mapping:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """The identified model ``f_id(x, u_cmd) = f_θ(x, gains ⊙ u_cmd)``.

    Attributes:
        system: the system's class rebuilt with the fitted physical parameters; its
            action bounds are the *effective* ones where the class has bound parameters
            (a car's speeds × speed_gain, φmax × steering_gain capped at
            :data:`PHI_MAX_CAP`, a double integrator's accel_max × accel_gain). Dubins and
            Reeds–Shepp cars fix their speeds, so theirs stay nominal.
        nominal_system: the model identification started from; its action bounds are
            the command bounds.
        gains: ``(m,)`` effective action / command, per action component.
        estimates, std, nominal: parameter name → value (its unit: m, kg, m/s², × for
            gains); std is inf for a parameter the data do not determine.
        intervals: name → (low, high), the 95 % confidence interval (Student t).
        residual_rms: RMS of the whitened window residuals (≈ 1 when the model explains
            the data down to the sensor noise; larger: model error remains).
        condition: condition number of the weighted Jacobian in units of the nominal
            values (large: parameters trade off against each other, e.g. wheelbase and
            steering_gain under small steering angles; the intervals then are wide).
        samples: prediction windows used; residuals: N, scalar residuals (windows × n).
        correlation: ``(p, p)`` correlation of the estimates (NaN where a std is inf);
            |ρ| near 1 between two parameters: the data fix a combination of them only.
        window: H, control periods per window; dt: the control period [s].
        at_bound: parameters whose estimate sits at a bound of the fit (their interval is
            not meaningful).
        fit_seconds, collect_seconds: wall time of the fit and of the data collection [s].
    """

    system: System
    nominal_system: System
    gains: np.ndarray
    estimates: Mapping[str, float]
    std: Mapping[str, float]
    intervals: Mapping[str, tuple[float, float]]
    nominal: Mapping[str, float]
    residual_rms: float
    condition: float
    samples: int
    residuals: int
    window: int
    dt: float
    correlation: np.ndarray | None = None
    at_bound: tuple[str, ...] = ()
    fit_seconds: float = 0.0
    collect_seconds: float = 0.0

    def __post_init__(self) -> None:
        if type(self.system) is not type(self.nominal_system):
            raise ConfigError(
                f"the identified system is a {type(self.system).__name__}, the nominal one a "
                f"{type(self.nominal_system).__name__}; they must be of one class"
            )
        gains = np.array(self.gains, dtype=float)
        m = self.nominal_system.action_dim
        if gains.shape != (m,) or not (np.isfinite(gains).all() and (gains > 0).all()):
            raise ConfigError(f"gains must be {m} finite values > 0, got {gains.tolist()}")
        gains.setflags(write=False)
        object.__setattr__(self, "gains", gains)
        names = list(self.estimates)
        p = len(names)
        corr = np.full((p, p), np.nan) if self.correlation is None else np.array(self.correlation)
        if corr.shape != (p, p):
            raise ConfigError(f"correlation must have shape ({p}, {p}), got {corr.shape}")
        corr.setflags(write=False)
        object.__setattr__(self, "correlation", corr)
        for field in ("std", "intervals", "nominal"):
            if list(getattr(self, field)) != names:
                raise ConfigError(f"{field} must name the parameters {names}")
            object.__setattr__(self, field, _proxy(getattr(self, field)))
        object.__setattr__(self, "estimates", _proxy(self.estimates))
        object.__setattr__(self, "at_bound", tuple(self.at_bound))

    def __reduce__(self):
        # A mapping proxy does not pickle: rebuild from plain dicts.
        values = [getattr(self, f.name) for f in dataclasses.fields(self)]
        return (type(self), tuple(dict(v) if isinstance(v, Mapping) else v for v in values))

    @property
    def names(self) -> tuple[str, ...]:
        """The fitted parameters, in the order of :func:`identifiable_parameters`."""
        return tuple(self.estimates)

    @property
    def trade_off(self) -> float:
        """The largest |correlation| between two fitted parameters (0 for one parameter,
        1 when some are not determined separately)."""
        p = len(self.names)
        if p < 2:
            return 0.0
        off = np.abs(self.correlation[~np.eye(p, dtype=bool)])
        return 1.0 if np.isnan(off).any() else float(off.max())

    @property
    def seconds(self) -> float:
        """Wall time of collection and fit [s]."""
        return self.collect_seconds + self.fit_seconds

    def effective(self, u: ArrayLike) -> np.ndarray:
        """The effective actions ``gains ⊙ u`` ``(..., m)`` of commands ``u`` ``(..., m)``."""
        return self.nominal_system.check_action(u) * self.gains

    def command(self, u_eff: ArrayLike) -> np.ndarray:
        """The commands ``(..., m)`` that give effective actions ``u_eff`` ``(..., m)``:
        ``u_eff / gains``, clipped to the nominal command bounds."""
        u = self.nominal_system.check_action(u_eff) / self.gains
        return np.clip(u, self.nominal_system.action_lower, self.nominal_system.action_upper)

    def f(self, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        """ẋ = f_θ(x, gains ⊙ u): states ``(..., n)``, commands ``(..., m)`` → ``(..., n)``."""
        return self.system.f(x, self.effective(u))

    def step(
        self, x: ArrayLike, u: ArrayLike, dt: float, *, substeps: int | None = None
    ) -> np.ndarray:
        """The state ``(..., n)`` after holding commands ``u`` ``(..., m)`` for ``dt`` s
        (the system's exact step where it has one)."""
        return self.system.step(x, self.effective(u), dt, substeps=substeps)

    def to_dict(self) -> dict:
        """A JSON-able record (non-finite numbers as None)."""

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "system": self.nominal_system.name,
            "params": {
                name: {
                    "nominal": num(self.nominal[name]),
                    "estimate": num(self.estimates[name]),
                    "std": num(self.std[name]),
                    "low": num(self.intervals[name][0]),
                    "high": num(self.intervals[name][1]),
                }
                for name in self.names
            },
            "gains": {
                a: num(g) for a, g in zip(self.nominal_system.action_names, self.gains, strict=True)
            },
            "system_params": {
                k: (num(v) if isinstance(v, float) else v) for k, v in self.system.params.items()
            },
            "residual_rms": num(self.residual_rms),
            "condition": num(self.condition),
            "correlation": [[num(v) for v in row] for row in self.correlation.tolist()],
            "samples": self.samples,
            "residuals": self.residuals,
            "window": self.window,
            "dt": self.dt,
            "at_bound": list(self.at_bound),
            "seconds": {"collect": self.collect_seconds, "fit": self.fit_seconds},
        }


# ----------------------------------------------------------------------------- fit


class _Windows:
    """The prediction-error problem of one set of windows, in units of the nominal values.

    A window's error is the predicted minus the measured x_{k+H}. Both the end reading
    and the start reading are noisy, and the start's noise reaches the prediction
    through A = ∂x_{k+H}/∂x_k, so a window's error has covariance
    S = Σ + A Σ Aᵀ (Σ = diag σ²): the residuals are the errors whitened by S^(-1/2),
    i.i.d. N(0, 1) when only sensor noise remains. Windows share no reading, so their
    residuals are independent, which is what makes s² (JᵀJ)⁻¹ the covariance of the
    estimate (windows that shared x_{k+H} as the next start would correlate).
    """

    def __init__(self, system, params, x0, commands, x1, dt, sigma):
        self.system, self.params = system, params
        self.x0, self.commands, self.x1, self.dt = x0, commands, x1, dt
        self.sigma = sigma
        nominal = np.array([p.nominal for p in params])
        self.scale = np.where(nominal > 0, nominal, 1.0)
        self.angles = np.array(system.angle_indices, dtype=int)
        self.whiten = np.broadcast_to(np.diag(1.0 / sigma), (len(x0), len(sigma), len(sigma)))

    def predict(self, ratio: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """x_{k+H} ``(..., W, n)`` from starts ``(..., W, n)`` under the window commands."""
        values = ratio * self.scale
        model = _rebuild(self.system, _physical_values(self.params, values))
        gains = _gains(self.system, self.params, values)
        x = x0
        for h in range(self.commands.shape[1]):
            x = model.step(x, self.commands[:, h] * gains, self.dt)
        return x

    def _difference(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = a - b
        if self.angles.size:
            d[..., self.angles] = wrap_angle(d[..., self.angles])
        return d

    def residuals(self, ratio: np.ndarray) -> np.ndarray:
        """``(W·n,)`` whitened errors; inf where f cannot be evaluated (a rejected step)."""
        try:
            err = self._difference(self.predict(ratio, self.x0), self.x1)
        except (ValueError, ArithmeticError):
            return np.full(self.x0.size, np.inf)
        return np.einsum("wij,wj->wi", self.whiten, err).ravel()

    def update_whitening(self, ratio: np.ndarray, eps: float = 1e-6) -> None:
        """Whiten by S^(-1/2) with A by finite differences at ``ratio``."""
        n = self.x0.shape[1]
        starts = np.repeat(self.x0[None], n + 1, axis=0)
        for j in range(n):
            starts[j + 1, :, j] += eps
        with np.errstate(all="ignore"):
            out = self.predict(ratio, starts)
        a = np.moveaxis(self._difference(out[1:], out[:1]) / eps, 0, -1)  # (W, n, n)
        cov = np.diag(self.sigma**2) + np.einsum("wij,j,wkj->wik", a, self.sigma**2, a)
        if np.isfinite(cov).all():
            self.whiten = np.linalg.inv(np.linalg.cholesky(cov))


def _solve(problem: _Windows, ratio0: np.ndarray, lower, upper):
    with np.errstate(all="ignore"):
        return optimize.least_squares(
            problem.residuals,
            ratio0,
            jac="2-point",
            bounds=(lower, upper),
            method="trf",
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-10,
            max_nfev=200 * (len(ratio0) + 1),
        )


def fit_model(
    system: System,
    data: IdentificationData,
    params: Sequence[str] | str | None = None,
    *,
    window: int = 5,
    settle: int = 0,
) -> IdentifiedModel:
    """Fit the identifiable parameters of ``system`` to ``data`` by least squares.

    The residuals are the H-period prediction errors (angles wrapped) over the disjoint
    windows of :meth:`IdentificationData.windows`, whitened by their sensor-noise
    covariance (:class:`_Windows`), minimised with ``scipy.optimize.least_squares``
    (trust region; bounds keep every parameter > 0). The whitening is taken at the
    nominal values, then again at the first estimate for a second fit.

    Args:
        system: the nominal model (its parameters are the starting point and the values
            of the parameters not fitted).
        data: the measured rollouts (commands in the system's action units).
        params: the parameters to fit, a subset of :func:`identifiable_parameters`
            (default: all of them).
        window: H, control periods per prediction window.
        settle: use only windows whose command has been held at least this many periods
            before the window starts and is held through it (0: every window).

    Raises:
        ConfigError: the system is not supported, a parameter name is unknown, the data
            do not match the system, or there are too few windows for the parameters.
    """
    start = time.perf_counter()
    chosen = _choose(system, params)
    h = int_param("window", window, minimum=1, maximum=MAX_WINDOW)
    n, m = system.state_dim, system.action_dim
    if data.states.shape[2] != n or data.commands.shape[2] != m:
        raise ConfigError(
            f"the data hold {data.states.shape[2]} state and {data.commands.shape[2]} action "
            f"components but {system.name!r} has {n} and {m}; record rollouts of this system"
        )
    x0, commands, x1 = data.windows(h, settle)
    count, p = len(x0), len(chosen)
    total = count * n
    if total <= p:
        held = f", each after a command held {settle} periods" if settle else ""
        raise ConfigError(
            f"too little data to fit {p} parameter{'s' * (p > 1)}: {data.periods} measured "
            f"periods give {count} windows of {h} periods{held}, {total} residuals; record "
            "more or longer rollouts, or use a shorter window or settle"
        )
    problem = _Windows(system, chosen, x0, commands, x1, data.dt, data.sigma)
    lower = np.array([p_.low for p_ in chosen])
    upper = np.array([p_.high for p_ in chosen])
    ratio = np.clip(np.ones(p), lower + 1e-9, upper - 1e-9)
    for _ in range(2):
        problem.update_whitening(ratio)
        result = _solve(problem, ratio, lower, upper)
        ratio = np.clip(result.x, lower + 1e-12, upper - 1e-12)
    if not np.isfinite(result.fun).all():
        raise ConfigError(
            f"the fit of {system.name!r} did not reach finite residuals; check the data "
            "(commands in the system's units, states of this system)"
        )
    estimate = result.x * problem.scale
    rss = float(result.fun @ result.fun)
    std, correlation, condition = _covariance(np.asarray(result.jac, float), rss / (total - p))
    std = std * problem.scale
    t = float(stats.t.ppf(0.5 + CONFIDENCE / 2, total - p))
    names = [p_.name for p_ in chosen]
    gains = _gains(system, chosen, estimate)
    return IdentifiedModel(
        system=_effective_system(system, _physical_values(chosen, estimate), gains),
        nominal_system=system,
        gains=gains,
        estimates=dict(zip(names, estimate.tolist(), strict=True)),
        std=dict(zip(names, std.tolist(), strict=True)),
        intervals={
            name: (e - t * s, e + t * s)
            for name, e, s in zip(names, estimate.tolist(), std.tolist(), strict=True)
        },
        nominal={p_.name: p_.nominal for p_ in chosen},
        residual_rms=math.sqrt(rss / total),
        condition=condition,
        correlation=correlation,
        samples=count,
        residuals=total,
        window=h,
        dt=data.dt,
        at_bound=tuple(
            nm for nm, a in zip(names, _at_bound(result.x, lower, upper), strict=True) if a
        ),
        fit_seconds=time.perf_counter() - start,
    )


def _at_bound(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``(p,)`` True where the fit ended on a bound (the trust region stays just inside)."""
    near = {"rtol": 1e-4, "atol": 1e-9}
    return np.isclose(x, lower, **near) | np.isclose(x, upper, **near)


def _covariance(jac: np.ndarray, s2: float) -> tuple[np.ndarray, np.ndarray, float]:
    """std ``(p,)``, correlation ``(p, p)`` and condition number of cov = s² (JᵀJ)⁻¹."""
    p = jac.shape[1]
    sv = np.linalg.svd(jac, compute_uv=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if not (sv[0] > 0 and sv[-1] > SINGULAR * sv[0]):
        return np.full(p, math.inf), np.full((p, p), np.nan), condition
    cov = s2 * np.linalg.inv(jac.T @ jac)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = np.clip(cov / np.outer(sd, sd), -1.0, 1.0)
    return sd, correlation, condition


# ----------------------------------------------------------------------------- collect


def _velocity_indices(system: System) -> list[int]:
    return [i for i in range(system.state_dim) if i not in system.config_indices]


def _sensors(system: System) -> SensorSuite:
    """Sensors whose readings are the state components: GPS, compass, velocimeter."""
    return SensorSuite(
        gps=True,
        compass=system.heading_index is not None,
        velocimeter=bool(_velocity_indices(system)),
    )


def _observed_state(system: System, layout) -> np.ndarray:
    """``(n,)`` the column of y that measures each state component."""
    positions = [i for i in system.config_indices if i not in system.angle_indices]
    velocities = _velocity_indices(system)
    others = [i for i in system.angle_indices if i != system.heading_index]
    if len(positions) != 2 or len(velocities) not in (0, 2) or others:
        raise ConfigError(
            f"identification measures the state with GPS, compass and velocimeter; "
            f"{system.name!r}'s state ({', '.join(system.state_names)}) is not a planar "
            "position with a heading or a planar velocity"
        )
    column = np.empty(system.state_dim, dtype=int)
    gps = layout.slices["gps"]
    column[positions] = np.arange(gps.start, gps.stop)
    if system.heading_index is not None:
        column[system.heading_index] = layout.slices["compass"].start
    if velocities:
        vel = layout.slices["velocimeter"]
        column[velocities] = np.arange(vel.start, vel.stop)
    return column


def _draw(system: System, rng: np.random.Generator, count: int) -> np.ndarray:
    """``(count, m)`` random commands: the action set of thrusters; speeds (a car's u_s, a
    differential drive's wheel speeds) of random sign and at least :data:`SPEED_FRACTION`
    of their bound; anything else uniform within the action bounds."""
    if "thrusters" in system.tags and system.action_set is not None:
        return system.action_set[rng.integers(len(system.action_set), size=count)]
    u = system.sample_actions(rng, count)
    speeds = [0] if "steered" in system.tags else []
    if "differential" in system.tags:
        speeds = list(range(system.action_dim))
    for j in speeds:
        lo, hi = system.action_lower[j], system.action_upper[j]
        sides = np.array([b for b in (lo, hi) if b != 0.0])
        side = sides[rng.integers(len(sides), size=count)]
        u[:, j] = np.clip(side * rng.uniform(SPEED_FRACTION, 1.0, count), lo, hi)
    return u


def _explore(
    scenario, x0: np.ndarray, hold: int, dt: float, rng: np.random.Generator
) -> Iterator[np.ndarray]:
    """Random piecewise-constant commands ``(m,)`` from ``x0``, one per control period,
    each held ``hold`` periods.

    Open loop, so that the commands are independent of the sensor noise: each segment's
    command is drawn among :data:`CANDIDATES` random ones (:func:`_draw`) whose path in
    the nominal model, predicted from ``x0``, stays collision-free and (where the state
    has velocities) below :data:`SPEED_LIMIT`; when none does, the one that stays free
    longest (then the slowest).
    """
    system = scenario.system
    velocity = _velocity_indices(system)
    x = np.asarray(x0, dtype=float)
    while True:
        cand = _draw(system, rng, CANDIDATES)
        path = [np.broadcast_to(x, (CANDIDATES, x.size))]
        for _ in range(hold):
            path.append(system.step(path[-1], cand, dt))
        path = np.stack(path[1:])  # (hold, K, n)
        free_run = np.cumprod(scenario.is_free(path), axis=0).sum(axis=0)
        speed = np.zeros(CANDIDATES)
        if velocity:
            speed = np.linalg.norm(path[:, :, velocity], axis=-1).max(axis=0)
        good = np.flatnonzero((free_run == hold) & (speed <= SPEED_LIMIT))
        if good.size:
            pick = int(good[rng.integers(good.size)])
        else:
            pick = int(np.lexsort((speed, -free_run))[0])
        x = path[-1, pick]
        for _ in range(hold):
            yield cand[pick]


def collect_data(
    scenario,
    mismatch: MismatchSpec | MismatchSample | None = None,
    *,
    rng: np.random.Generator,
    rollouts: int = 3,
    duration: float = 8.0,
    hold: float = 2.0,
) -> IdentificationData:
    """Exploratory rollouts in the true world of ``scenario``, measured by its sensors.

    A rollout starts at a random free state (:func:`~wf_mujoco.sim.gap.sample_free_states`,
    plus the world's initial-state error) and holds random commands for ``hold`` s each
    (:func:`_explore`). At the first contact with an obstacle (or a diverging
    simulation) the piece ends there, keeping only the periods before the contact, and
    the rollout goes on from a new random free state (at most :data:`MAX_RESTARTS`
    times) until ``duration`` s are used: each piece is one row of the data. The robot
    carries GPS, a compass (if the state has a heading) and a velocimeter (if it has
    velocities), so the observations are the state components, with the world's sensor
    noise (and any ``sensor_noise_scale`` / ``sensor_bias`` mismatch).

    Args:
        scenario: the Scenario (its system must be identifiable, see module docstring).
        mismatch: the true world's mismatch: one sample for every rollout (a spec is
            sampled once, from ``rng``); None for the nominal world.
        rng: the source of every random choice (starts, commands, world seeds).
        rollouts: R, the number of rollouts.
        duration: the simulated time of each rollout [s].
        hold: how long each random command is held [s] (whole control periods, ≥ 1).

    Returns:
        the measurements; ``sigma`` is the sensors' σ per state component (the nominal
        σ, else :data:`SIGMA_FLOOR`, where a sensor is noiseless).
    """
    system = scenario.system
    _parameters(system)  # fails before MuJoCo is built for an unsupported system
    rollouts = int_param("rollouts", rollouts, minimum=1, maximum=MAX_ROLLOUTS)
    duration = real_param("duration", duration, low=0.0, high=MAX_DURATION, unit="s")
    hold = real_param("hold", hold, low=0.0, high=MAX_DURATION, unit="s")
    dt = scenario.true_world.control_period
    periods = max(1, round(duration / dt))
    hold_periods = max(1, round(hold / dt))
    sample = _sample(mismatch, rng)
    sensors = _sensors(system)
    world_model = build_world_model(
        scenario,
        sensors=sensors,
        geometry=geometry_overrides(sample),
        lag_ready="actuator_lag" in sample.values,
    )
    column = _observed_state(system, world_model.layout)
    pieces: list[tuple[np.ndarray, np.ndarray, int]] = []
    sigma = None
    for _ in range(rollouts):
        world = TrueWorld(
            scenario,
            mismatch=sample,
            sensors=sensors,
            seed=int(rng.integers(2**63)),
            world_model=world_model,
        )
        if sigma is None:
            sigma = _sigma(world, column)
        left = periods
        for _ in range(MAX_RESTARTS + 1):
            if left <= 0:
                break
            x0 = sample_free_states(scenario, 1, rng)[0]
            explore = _explore(scenario, x0, hold_periods, dt, rng)
            states = np.full((left + 1, system.state_dim), np.nan)
            commands = np.zeros((left, system.action_dim))
            world.reset(x0)
            states[0] = world.observe()[column]
            length = left
            for k in range(left):
                commands[k] = next(explore)
                world.apply(commands[k])
                if world.collided() or world.diverged() is not None:
                    length = k
                    break
                states[k + 1] = world.observe()[column]
            pieces.append((states, commands, length))
            left -= length + 1  # the period of the contact is spent too
    longest = max(len(c) for _, c, _ in pieces)
    all_states = np.full((len(pieces), longest + 1, system.state_dim), np.nan)
    all_commands = np.zeros((len(pieces), longest, system.action_dim))
    for i, (states, commands, _) in enumerate(pieces):
        all_states[i, : len(states)] = states
        all_commands[i, : len(commands)] = commands
    lengths = np.array([length for _, _, length in pieces], dtype=int)
    return IdentificationData(all_states, all_commands, dt, sigma, lengths)


def _sigma(world: TrueWorld, column: np.ndarray) -> np.ndarray:
    """σ per state component: the world's noise, else its nominal noise, else SIGMA_FLOOR."""
    sigma = np.asarray(world.noise.sigma, dtype=float)[column]
    nominal = np.asarray(world.nominal_noise.sigma, dtype=float)[column]
    return np.where(sigma > 0, sigma, np.where(nominal > 0, nominal, SIGMA_FLOOR))


def identify(
    scenario,
    mismatch: MismatchSpec | MismatchSample | None = None,
    *,
    rng: np.random.Generator,
    rollouts: int = 3,
    duration: float = 8.0,
    hold: float = 2.0,
    params: Sequence[str] | str | None = None,
    window: int = 5,
    settle: int = 10,
) -> IdentifiedModel:
    """Collect rollouts in the true world (:func:`collect_data`) and fit them (:func:`fit_model`).

    Arguments as those two functions, but ``settle`` is 10 periods here (the warm-up of
    :func:`~wf_mujoco.sim.gap.measure_gap`): the exploration holds each command ``hold``
    s, long enough for settled windows. The parameter names are checked before any
    rollout runs; the model's ``collect_seconds`` and ``fit_seconds`` time the two steps.
    """
    _choose(scenario.system, params)
    int_param("window", window, minimum=1, maximum=MAX_WINDOW)
    start = time.perf_counter()
    data = collect_data(
        scenario, mismatch, rng=rng, rollouts=rollouts, duration=duration, hold=hold
    )
    collected = time.perf_counter() - start
    model = fit_model(scenario.system, data, params, window=window, settle=settle)
    return dataclasses.replace(model, collect_seconds=collected)


def identified_scenario(scenario, model: IdentifiedModel):
    """The scenario a planner believes after identification: ``system = model.system``.

    Its actions are *effective* actions; execute a plan made on it by sending
    ``model.command(u)`` to the true world, and build that world from the original
    scenario (the MuJoCo robot is sized by the nominal system's parameters).
    """
    if type(model.system) is not type(scenario.system):
        raise ConfigError(
            f"the model identifies a {model.system.name!r}, the scenario {scenario.name!r} "
            f"has a {scenario.system.name!r}; identify this scenario's system"
        )
    return dataclasses.replace(scenario, system=model.system)
