"""A Kalman filter (filterpy) for the systems tagged "linear": the double integrator and
the lander.

Both are double integrators in discrete time, x_{k+1} = F x_k + G a(u_k) with the
acceleration a(u) known from the action (eq. (4) for the lander: thrusts over mass minus
gravity), so the filter is exact for the simplified model. Observations are positions
and optionally velocities, each named by the state component it measures; NaN readings
(dropouts) are left out of that step's update.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from filterpy.kalman import KalmanFilter

from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.base import Filter

LINEAR_TAG = "linear"
"""The tag (:data:`wf_mujoco.systems.base.TAGS`) of the systems the Kalman filter accepts."""


def acceleration(system, u: np.ndarray) -> np.ndarray:
    """The model's acceleration ``(B, d)`` [m/s²] for actions ``(B, m)``: the thrusts over
    the mass minus gravity for a system tagged "thrusters" (the lander), else the action."""
    u = np.atleast_2d(u)
    if "thrusters" in system.tags:
        ax = (u[:, 0] * system.thrust_left - u[:, 1] * system.thrust_right) / system.mass
        az = u[:, 2] * system.thrust_up / system.mass - system.gravity
        return np.stack([ax, az], -1)
    return u


def discrete_matrices(d: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """F ``(2d, 2d)`` and G ``(2d, d)`` of the exact double-integrator step of length dt."""
    eye = np.eye(d)
    F = np.block([[eye, dt * eye], [np.zeros((d, d)), eye]])
    G = np.vstack([0.5 * dt * dt * eye, dt * eye])
    return F, G


class LinearKalman(Filter):
    """filterpy's KalmanFilter, one per world, for the double integrator and the lander.

    Args:
        system: a system tagged "linear" (a DoubleIntegrator or the Lander).
        dt: control period [s].
        measured: observation index → measured state index (e.g. ``{0: 0, 1: 1}`` for a
            position fix).
        sigma: standard deviation of each observation ``(p,)`` or scalar, in its units.
        accel_sigma: standard deviation [m/s²] of the unmodelled acceleration, white over
            each period: the process noise Q = G G^T accel_sigma² (what the model gap
            measures).
    """

    name = "kalman"

    def __init__(
        self,
        system,
        dt: float,
        measured: Mapping[int, int],
        sigma: float | np.ndarray,
        *,
        accel_sigma: float = 0.1,
    ):
        if LINEAR_TAG not in system.tags:
            raise ConfigError(
                f"the Kalman filter needs a linear system, tagged {LINEAR_TAG!r} (such as the "
                f"double integrator and the lander), not {system.name!r} (tags "
                f"{sorted(system.tags)}); use the EKF/UKF or the perfect-state filter"
            )
        self.system = system
        self.n = system.state_dim
        self.d = self.n // 2
        self.dt = float(dt)
        self.F, self.G = discrete_matrices(self.d, self.dt)
        self.obs_index = np.array(list(measured.keys()), dtype=int)
        self.H = np.zeros((len(self.obs_index), self.n))
        self.H[np.arange(len(self.obs_index)), list(measured.values())] = 1.0
        sig = np.broadcast_to(np.asarray(sigma, dtype=float), self.obs_index.shape)
        self.R = np.diag(sig**2)
        self.Q = self.G @ self.G.T * float(accel_sigma) ** 2
        self.filters: list[KalmanFilter] = []

    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        mean = np.atleast_2d(np.asarray(prior_mean, dtype=float))
        cov = np.eye(self.n) * 1e-2 if prior_cov is None else np.asarray(prior_cov, dtype=float)
        covs = np.broadcast_to(cov, (len(mean), self.n, self.n))
        self.filters = []
        for x0, p0 in zip(mean, covs, strict=True):
            kf = KalmanFilter(dim_x=self.n, dim_z=len(self.obs_index), dim_u=self.d)
            kf.x, kf.P = x0.reshape(-1, 1).copy(), p0.copy()
            kf.F, kf.B, kf.H, kf.R, kf.Q = self.F, self.G, self.H, self.R, self.Q
            self.filters.append(kf)
        self.covariance = np.array([kf.P for kf in self.filters])
        return mean.copy()

    def update(
        self, u_prev: np.ndarray | None, y: np.ndarray, x_true: np.ndarray | None = None
    ) -> np.ndarray:
        y = np.atleast_2d(y)
        accel = None if u_prev is None else acceleration(self.system, u_prev)
        for b, kf in enumerate(self.filters):
            if accel is not None:
                kf.predict(u=accel[b].reshape(-1, 1))
            z = y[b, self.obs_index]
            ok = np.isfinite(z)
            if ok.all():
                kf.update(z.reshape(-1, 1))
            elif ok.any():  # a dropout: update with the readings that arrived
                kf.update(z[ok].reshape(-1, 1), R=self.R[np.ix_(ok, ok)], H=self.H[ok])
        self.covariance = np.array([kf.P for kf in self.filters])
        return np.array([kf.x[:, 0] for kf in self.filters])
