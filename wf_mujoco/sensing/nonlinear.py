"""Extended and unscented Kalman filters (filterpy) for the nonlinear systems.

Both predict with the simplified model's own step, x⁻ = step(x, u_prev, Δt), and
update with a :class:`~wf_mujoco.sensing.measurement.MeasurementModel` h(x, u). One
filterpy filter runs per world. Every step uses only the readings that can be used:

- a NaN reading (a dropout) is left out;
- components that need the action (gyro, velocimeter) are left out at the first step;
- a rangefinder reading at ``range_max`` (nothing hit), or one whose prediction is
  ``range_max``, is left out: a saturated ray has no Gaussian error.

Angles are handled as angles: heading and hitch-angle residuals are wrapped, the state's
angles are wrapped after every step, and the UKF averages angles with the circular mean
and draws sigma points with a wrapping ``subtract``.

Differential drive and wheel encoders: encoder increments over a period measure the
wheel speeds actually turned, which the state x = (x, y, θ) does not hold. So they are
used as the motion input (odometry): ``u = Δφ / Δt`` replaces the commanded wheel speeds
in the prediction (the command is used when a reading is missing), and the encoder noise
enters the process noise as G Σ_u Gᵀ with G = ∂step/∂u. This makes the prediction blind
to actuator lag and gain errors, not to wheel slip.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np
from filterpy.kalman import ExtendedKalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter

from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.base import Filter
from wf_mujoco.sensing.measurement import MeasurementModel, wrap_residual

__all__ = [
    "ExtendedKalman",
    "UnscentedKalman",
    "WheelOdometry",
    "default_process_sigma",
]

# Default process noise per control period of 0.05 s: position [m], angle [rad], velocity [m/s].
_REF_PERIOD = 0.05
_REF_SIGMA = {"position": 0.002, "angle": 0.002, "velocity": 0.05}


def default_process_sigma(system, dt: float) -> np.ndarray:
    """Per-component process-noise σ ``(n,)`` for a period of ``dt`` s.

    2 mm per position, 2 mrad per angle and 0.05 m/s per velocity component over
    0.05 s, growing as √(Δt / 0.05 s) (white noise). ``wf-mujoco gap`` measures about
    0.5 mm and 0.2–0.8 mrad per period for the cars and the differential drive in
    steady motion; the margin covers starts and turns.
    """
    sigma = np.full(system.state_dim, _REF_SIGMA["velocity"])
    sigma[list(system.config_indices)] = _REF_SIGMA["position"]
    sigma[list(system.angle_indices)] = _REF_SIGMA["angle"]
    return sigma * math.sqrt(dt / _REF_PERIOD)


class _StepJacobians:
    """F = ∂f_d/∂x ``(N, n, n)`` (and G = ∂f_d/∂u ``(N, n, m)``) of the RK4 step, batched."""

    def __init__(self, system, dt: float):
        step = system.discrete_casadi(dt)
        x = ca.SX.sym("x", system.state_dim)
        u = ca.SX.sym("u", system.action_dim)
        out = step(x, u)
        jx, ju = ca.jacobian(out, x), ca.jacobian(out, u)
        # F alone is a quarter of the work of F and G: the normal equations need only F.
        self._fns = {
            False: ca.Function("F", [x, u], [jx]),
            True: ca.Function("FG", [x, u], [jx, ju]),
        }
        self._maps: dict[tuple[bool, int], ca.Function] = {}
        self.n, self.m = system.state_dim, system.action_dim

    def __call__(self, x: np.ndarray, u: np.ndarray, *, with_g: bool = False):
        """F ``(N, n, n)`` at states ``(N, n)`` and inputs ``(N, m)``; (F, G) with ``with_g``."""
        count = len(x)
        if count == 0:
            f, g = np.zeros((0, self.n, self.n)), np.zeros((0, self.n, self.m))
            return (f, g) if with_g else f
        fn = self._maps.get((with_g, count))
        if fn is None:
            if len(self._maps) > 8:  # window=None asks for a new size every step
                self._maps.clear()
            fn = self._maps[with_g, count] = self._fns[with_g].map(count)
        out = fn(x.T, u.T)
        # map() concatenates the per-sample matrices horizontally: (n, count * cols).
        f = (out[0] if with_g else out).full().reshape(self.n, count, self.n).transpose(1, 0, 2)
        if not with_g:
            return f
        return f, out[1].full().reshape(self.n, count, self.m).transpose(1, 0, 2)


class WheelOdometry:
    """Wheel speeds (ω_l, ω_r) of a differential drive from encoder increments, rad/s.

    Args:
        columns: positions of ``enc_wheel_l`` and ``enc_wheel_r`` in y.
        dt: control period [s].
        sigma: encoder noise σ [rad]; an increment over Δt has σ √2 / Δt [rad/s].
    """

    def __init__(self, columns: Sequence[int], dt: float, sigma: np.ndarray | float):
        self.columns = np.asarray(columns, dtype=int)
        self.dt = float(dt)
        self.input_cov = np.diag(np.broadcast_to(2.0 * np.asarray(sigma) ** 2 / dt**2, (2,)))
        self._last = np.full((0, 2), np.nan)
        self._age = np.zeros((0, 2))

    def reset(self, batch: int) -> None:
        self._last = np.full((batch, 2), np.nan)
        self._age = np.zeros((batch, 2))

    def inputs(self, u_prev: np.ndarray | None, y: np.ndarray) -> np.ndarray | None:
        """The wheel speeds ``(B, 2)`` turned over the last period (the command where a
        reading is missing); None at the first step."""
        enc = y[:, self.columns]
        arrived = np.isfinite(enc)
        out = None
        if u_prev is not None:
            self._age += 1
            ok = arrived & np.isfinite(self._last)
            span = np.where(ok, self._age, 1.0) * self.dt
            speed = (enc - np.where(ok, self._last, 0.0)) / span
            out = np.where(ok, speed, np.atleast_2d(u_prev))
        self._last = np.where(arrived, enc, self._last)
        self._age = np.where(arrived, 0.0, self._age)
        return out


class _NonlinearKalman(Filter):
    """What the EKF and UKF share: inputs, the choice of readings, angles, NIS."""

    def __init__(
        self,
        system,
        dt: float,
        model: MeasurementModel,
        sigma: float | np.ndarray,
        *,
        obs_index: Sequence[int] | None = None,
        process_noise: np.ndarray | None = None,
        odometry: WheelOdometry | None = None,
        prior_cov: np.ndarray | None = None,
    ):
        self.system = system
        self.n = system.state_dim
        self.dt = float(dt)
        self.model = model
        p = model.dim
        self.obs_index = np.arange(p) if obs_index is None else np.asarray(obs_index, dtype=int)
        if len(self.obs_index) != p:
            raise ConfigError(f"obs_index has {len(self.obs_index)} entries for {p} components")
        self.R = np.diag(np.broadcast_to(np.asarray(sigma, dtype=float), (p,)) ** 2)
        if process_noise is None:
            process_noise = np.diag(default_process_sigma(system, self.dt) ** 2)
        self.Q = np.asarray(process_noise, dtype=float)
        if self.Q.shape != (self.n, self.n):
            raise ConfigError(f"process_noise must be ({self.n}, {self.n}), got {self.Q.shape}")
        self.odometry = odometry
        self.prior_cov = prior_cov
        self._angles = np.zeros(self.n, dtype=bool)
        self._angles[list(system.angle_indices)] = True
        self._jac = _StepJacobians(system, self.dt)
        self.filters: list = []
        self.nis = np.zeros(0)
        self.nis_dof = np.zeros(0, dtype=int)

    # ------------------------------------------------------------- shared pieces

    def _step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.system.step(x, u, self.dt)

    def _process_cov(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F at (x, u) and the period's process noise Q (+ G Σ_u Gᵀ with odometry)."""
        F, G = self._jac(x[None], u[None], with_g=True)
        F, G = F[0], G[0]
        if self.odometry is None:
            return F, self.Q
        return F, self.Q + G @ self.odometry.input_cov @ G.T

    def _rows(self, z: np.ndarray, zhat: np.ndarray) -> np.ndarray:
        """Which components of z to use this step (see the module docstring)."""
        ok = np.isfinite(z) & np.isfinite(zhat)
        m = self.model
        if m.range_mask.any():
            top = m.range_max * (1.0 - 1e-9)
            ok &= ~(m.range_mask & ((z >= top) | (zhat >= top)))
        return ok

    def _residual_x(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return wrap_residual(a, b, self._angles)

    def _prior(self, prior_mean, prior_cov) -> tuple[np.ndarray, np.ndarray]:
        mean = np.atleast_2d(np.asarray(prior_mean, dtype=float))
        if mean.shape[1] != self.n:
            raise ConfigError(f"prior_mean must be (B, {self.n}), got {mean.shape}")
        cov = prior_cov if prior_cov is not None else self.prior_cov
        cov = np.eye(self.n) * 1e-2 if cov is None else np.asarray(cov, dtype=float)
        covs = np.broadcast_to(cov, (len(mean), self.n, self.n)).copy()
        if self.odometry is not None:
            self.odometry.reset(len(mean))
        self.nis = np.full(len(mean), np.nan)
        self.nis_dof = np.zeros(len(mean), dtype=int)
        return mean, covs

    def update(
        self, u_prev: np.ndarray | None, y: np.ndarray, x_true: np.ndarray | None = None
    ) -> np.ndarray:
        y = np.atleast_2d(np.asarray(y, dtype=float))
        u = None if u_prev is None else np.atleast_2d(np.asarray(u_prev, dtype=float))
        if self.odometry is not None:
            u = self.odometry.inputs(u, y)
        for b in range(len(self.filters)):
            ub = None if u is None else u[b]
            if ub is not None:
                self._predict(b, ub)
            z = y[b, self.obs_index]
            self.nis[b], self.nis_dof[b] = np.nan, 0
            zhat = self.model.predict(self._mean(b)[None], None if ub is None else ub[None])[0]
            rows = self._rows(z, zhat)
            if rows.any():
                self._update(b, z, rows, ub)
                innov, S = self._innovation(b)
                self.nis[b] = float(innov @ np.linalg.solve(S, innov))
                self.nis_dof[b] = int(rows.sum())
        self.covariance = np.array([self._cov(b) for b in range(len(self.filters))])
        return np.array([self._mean(b) for b in range(len(self.filters))])


class ExtendedKalman(_NonlinearKalman):
    """filterpy's ExtendedKalmanFilter, one per world, predicting with ``system.step``.

    F = ∂step/∂x is the CasADi Jacobian of the RK4 step of f at the prior mean; H is the
    measurement model's Jacobian at the predicted mean.

    Args:
        system: the simplified model.
        dt: control period [s].
        model: the measurement model of the components used.
        sigma: σ of each component ``(p,)`` or scalar, in its units.
        obs_index: ``(p,)`` positions of the model's components in y (default 0..p−1).
        process_noise: Q ``(n, n)`` per period (default :func:`default_process_sigma`²).
        odometry: wheel odometry replacing the commanded action (differential drive).
        prior_cov: the prior covariance used when ``reset`` gets none (default 0.01 I).

    Attributes:
        covariance: ``(B, n, n)``; nis, nis_dof: ``(B,)`` the last update's normalised
        innovation squared and its degrees of freedom (NaN, 0 without an update).
    """

    name = "ekf"

    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        mean, covs = self._prior(prior_mean, prior_cov)
        self.filters = []
        for x0, p0 in zip(mean, covs, strict=True):
            ekf = _ModelEKF(self.n, self.model.dim, self._step)
            ekf.x, ekf.P, ekf.Q = x0.reshape(-1, 1).copy(), p0, self.Q
            self.filters.append(ekf)
        self.covariance = covs
        return mean.copy()

    def _mean(self, b: int) -> np.ndarray:
        return self.filters[b].x[:, 0]

    def _cov(self, b: int) -> np.ndarray:
        return self.filters[b].P

    def _predict(self, b: int, u: np.ndarray) -> None:
        ekf = self.filters[b]
        ekf.F, ekf.Q = self._process_cov(ekf.x[:, 0], u)
        ekf.predict(u=u)

    def _update(self, b: int, z: np.ndarray, rows: np.ndarray, u: np.ndarray | None) -> None:
        ekf, model = self.filters[b], self.model
        u2 = None if u is None else u[None]
        mask = model.angle_mask[rows]

        def hx(x: np.ndarray) -> np.ndarray:
            return model.predict(x.T, u2)[0, rows][:, None]

        def jac(x: np.ndarray) -> np.ndarray:
            return model.jacobian(x.T, u2)[0][rows]

        def residual(a: np.ndarray, b_: np.ndarray) -> np.ndarray:
            return wrap_residual(a.ravel(), b_.ravel(), mask)[:, None]

        ekf.update(z[rows][:, None], jac, hx, R=self.R[np.ix_(rows, rows)], residual=residual)
        ekf.x = self.system.wrap(ekf.x[:, 0])[:, None]

    def _innovation(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        ekf = self.filters[b]
        return ekf.y[:, 0], ekf.S


class _ModelEKF(ExtendedKalmanFilter):
    """An ExtendedKalmanFilter whose mean prediction is the model's step, not F x + B u."""

    def __init__(self, dim_x: int, dim_z: int, step):
        super().__init__(dim_x, max(dim_z, 1))
        self._model_step = step

    def predict_x(self, u=0) -> None:
        self.x = self._model_step(self.x[:, 0], u)[:, None]


class UnscentedKalman(_NonlinearKalman):
    """filterpy's UnscentedKalmanFilter with MerweScaledSigmaPoints, one per world.

    Sigma points go through ``system.step`` (predict) and the measurement model
    (update); angles use wrapped residuals and circular means. filterpy redraws the
    sigma points from (x⁻, P⁻) after its predict; every update here draws them from the
    current (x, P), so the first update (no predict) and an update after a skipped one
    are the same computation. Exact on linear systems.

    Args:
        as :class:`ExtendedKalman`, and ``alpha``, ``beta``, ``kappa``: the sigma points'
        spread and weights (Van der Merwe's scaled points).
    """

    name = "ukf"

    def __init__(
        self,
        system,
        dt: float,
        model: MeasurementModel,
        sigma: float | np.ndarray,
        *,
        alpha: float = 0.3,
        beta: float = 2.0,
        kappa: float = 0.0,
        **kwargs,
    ):
        super().__init__(system, dt, model, sigma, **kwargs)
        if not alpha > 0:
            raise ConfigError(f"alpha={alpha!r} is invalid; choose 0 < alpha ≤ 1")
        self.alpha, self.beta, self.kappa = float(alpha), float(beta), float(kappa)
        self._drawn = False

    def _state_mean(self, sigmas: np.ndarray, weights: np.ndarray) -> np.ndarray:
        return _circular_mean(sigmas, weights, self._angles)

    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        mean, covs = self._prior(prior_mean, prior_cov)
        self.filters = []
        for x0, p0 in zip(mean, covs, strict=True):
            points = MerweScaledSigmaPoints(
                self.n, self.alpha, self.beta, self.kappa, subtract=self._residual_x
            )
            ukf = _ModelUKF(
                self.system,
                dim_x=self.n,
                dim_z=max(self.model.dim, 1),
                dt=self.dt,
                hx=None,
                fx=None,
                points=points,
                x_mean_fn=self._state_mean,
                residual_x=self._residual_x,
            )
            ukf.x, ukf.P, ukf.Q = x0.copy(), p0, self.Q
            self.filters.append(ukf)
        self.covariance = covs
        return mean.copy()

    def _mean(self, b: int) -> np.ndarray:
        return self.filters[b].x

    def _cov(self, b: int) -> np.ndarray:
        return self.filters[b].P

    def _predict(self, b: int, u: np.ndarray) -> None:
        ukf = self.filters[b]
        if self.odometry is not None:
            _, ukf.Q = self._process_cov(ukf.x, u)
        ukf.predict(u=u)
        ukf.x = self.system.wrap(ukf.x)
        self._drawn = True  # filterpy redrew the sigma points from (x⁻, P⁻)

    def _update(self, b: int, z: np.ndarray, rows: np.ndarray, u: np.ndarray | None) -> None:
        ukf, model = self.filters[b], self.model
        u2 = None if u is None else u[None]
        mask = model.angle_mask[rows]
        if not self._drawn:
            ukf.sigmas_f = ukf.points_fn.sigma_points(ukf.x, ukf.P)
        self._drawn = False
        ukf.z_mean = lambda s, w: _circular_mean(s, w, mask)
        ukf.residual_z = lambda a, c: wrap_residual(a, c, mask)

        def hx(x: np.ndarray) -> np.ndarray:
            return model.predict(x[None], u2)[0, rows]

        ukf.update(z[rows], R=self.R[np.ix_(rows, rows)], hx=hx)
        ukf.x = self.system.wrap(ukf.x)
        ukf.P = 0.5 * (ukf.P + ukf.P.T)

    def _innovation(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        ukf = self.filters[b]
        return ukf.y, ukf.S


class _ModelUKF(UnscentedKalmanFilter):
    """An UnscentedKalmanFilter whose sigma points go through ``system.step`` at once."""

    def __init__(self, system, **kwargs):
        super().__init__(**kwargs)
        self._system = system

    def compute_process_sigmas(self, dt, fx=None, **fx_args) -> None:
        sigmas = self.points_fn.sigma_points(self.x, self.P)
        self.sigmas_f = self._system.step(sigmas, fx_args["u"], dt)


def _circular_mean(sigmas: np.ndarray, weights: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Weighted mean ``(d,)`` of points ``(k, d)``; components in ``angles`` circularly."""
    mean = weights @ sigmas
    if angles.any():
        a = sigmas[:, angles]
        mean[angles] = np.arctan2(weights @ np.sin(a), weights @ np.cos(a))
    return mean
