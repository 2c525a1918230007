"""The full-history I-state of eq. (12) in the MuJoCo loop, estimated by full information.

The I-state is the history itself, η_k = (η_0, ũ_{k−1}, ỹ_k) ∈ I_hist: the prior
η_0 = (x̄_0, P_0), every action and every observation so far. The filter κ only appends
to it. What a certainty-equivalent plan consumes is the full-information estimate, the
last state of the MAP trajectory given all of η_k:

    min over x_0..x_k of ‖x_0 ⊖ x̄_0‖²_{P_0⁻¹} + Σ_j ‖x_{j+1} ⊖ f_d(x_j, u_j)‖²_{Q⁻¹}
                         + Σ_j ‖y_j ⊖ h(x_j, u_{j−1})‖²_{R⁻¹},

with ⊖ a difference whose angle components are wrapped, f_d the model's step over a
control period and h a :class:`~wf_mujoco.sensing.measurement.MeasurementModel`.
Gauss–Newton solves it on the block-tridiagonal normal equations (a banded Cholesky,
O(k n³) per iteration), warm-started from the previous trajectory plus one model
prediction; on a linear-Gaussian model one iteration is exact and x̂_k, P_k are the
Kalman filter's. With a window W the problem keeps only the last W stages and an
arrival cost at the window start (moving-horizon estimation); the full history is still
stored.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solveh_banded

from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.measurement import MeasurementModel, wrap_residual
from wf_mujoco.sensing.nonlinear import WheelOdometry, _NonlinearKalman

__all__ = ["DEFAULT_WINDOW", "HistoryFilter"]

# 40 stages = 2 s at the usual 0.05 s control period. The exact solve's work per step grows
# with k: a 60 s horizon is 1,200 stages, and at k = 1,000 a step costs 6.2 ms against the
# window's 1.9 ms (the EKF: 0.5 ms), for the Dubins car with GPS and compass. The window
# loses nothing measurable: with the default process noise and GPS at σ = 2 cm the Kalman
# gain is about √(q/r) = 0.1, so a reading's weight in x̂_k decays as 0.9^j, to 1.5 % after
# 40 stages, and only the arrival cost's linearisation error is left to decay; on a poorly
# observed car (compass σ = 1 rad, unknown start heading) W ≥ 5 already matched
# window=None to 0.1 % in RMSE over 20 seeds.
DEFAULT_WINDOW = 40


@dataclass
class _Window:
    """The data of one window's least-squares problem, stages s..K−1 (N = K − s)."""

    xbar: np.ndarray  # (B, n) arrival mean at stage s
    info: np.ndarray  # (B, n, n) arrival information P_s⁻¹
    z: np.ndarray  # (B, N, p) readings of the model's components
    v: np.ndarray  # (B, N−1, m) model inputs between the stages
    vh: np.ndarray  # (B, N, m) the input each stage's h uses (zero where there is none)
    usable: np.ndarray  # (N, p) False for rows needing an action at the first stage
    qinv: np.ndarray  # (n, n) or (B, N−1, n, n) process information Q⁻¹


@functools.lru_cache(maxsize=8)
def _band_index(n: int, count: int) -> tuple[tuple, tuple, tuple, tuple]:
    """Where the lower triangles of the diagonal blocks and the sub-diagonal blocks of a
    block-tridiagonal matrix (``count`` blocks of n × n) sit in LAPACK's lower band form."""
    a, b = np.tril_indices(n)
    j = np.arange(count)[:, None]
    diag = (np.broadcast_to(a - b, (count, len(a))), j * n + b)
    aa, bb = (i.ravel() for i in np.indices((n, n)))
    jj = np.arange(max(count - 1, 0))[:, None]
    off = (np.broadcast_to(n + aa - bb, (len(jj), n * n)), jj * n + bb)
    return diag, (a, b), off, (aa, bb)


def _grow(arr: np.ndarray, need: int) -> np.ndarray:
    """``arr`` ``(B, cap, ...)`` with a capacity of at least ``need`` stages (doubling)."""
    cap = arr.shape[1]
    if need <= cap:
        return arr
    out = np.full((arr.shape[0], max(need, 2 * cap, 16), *arr.shape[2:]), np.nan)
    out[:, :cap] = arr
    return out


class HistoryFilter(_NonlinearKalman):
    """κ that appends (u_{k−1}, y_k) to η_{k−1} (I = I_hist, eq. (12)); the estimate is the
    full-information (MAP) x̂_k given η_k, batched over B worlds.

    Storage: η_k of k stages holds k observations ``(B, k, p)`` and k − 1 actions
    ``(B, k−1, m)``, at most k·(m + p) floats per world (p the full width of y):
    ``storage_bytes`` = 8 B (k p + (k−1) m) grows linearly in k, whatever the window (the
    arrays double their capacity, so about twice that is allocated). The estimator keeps
    besides the trajectory, k n floats per world with ``window=None`` or W n with a
    window, the arrival prior (n + n² floats) and, with odometry, each stage's process
    noise Q_j (n² floats a stage).

    Args:
        system, dt, model, sigma, obs_index, process_noise, odometry, prior_cov: as
            :class:`~wf_mujoco.sensing.nonlinear.ExtendedKalman`; Q and the prior
            covariance must be positive definite (the cost weighs Q⁻¹ and P_0⁻¹).
        window: W, the stages the estimator solves over: None for exact full information
            over the whole history (the work per step grows with k); an integer ≥ 1 for
            moving-horizon estimation over the last W stages, the older ones summarised by
            an arrival cost (x̄_s, P_s) that an EKF update and prediction, linearised at
            the MAP estimate of x_s, carries forward as the window slides (W = 1 is an
            iterated EKF; on a linear-Gaussian model every W gives the Kalman filter).
        iterations: at most this many Gauss–Newton iterations per step.
        tol: stop iterating once a step's squared length δᵀAδ in the metric of the normal
            matrix A (a χ² change, free of units) is below this, or once a full step
            changed the cost as the Gauss–Newton model predicted to within it: 1e-4 is a
            hundredth of a standard deviation.

    Attributes:
        covariance: ``(B, n, n)`` the last n × n block of the inverse Gauss–Newton normal
            matrix, the covariance of x̂_k.
        costs: ``(B, i + 1)`` the cost at the warm start and after each of the i
            Gauss–Newton iterations of the last update (non-increasing, unless a
            rangefinder ray saturated or came free between iterations).
        nis, nis_dof: ``(B,)`` normalised innovation squared of the newest readings
            against the one-step prediction, and its degrees of freedom.
    """

    name = "history"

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
        window: int | None = DEFAULT_WINDOW,
        iterations: int = 3,
        tol: float = 1e-4,
    ):
        super().__init__(
            system,
            dt,
            model,
            sigma,
            obs_index=obs_index,
            process_noise=process_noise,
            odometry=odometry,
            prior_cov=prior_cov,
        )
        if window is not None and (int(window) != window or window < 1):
            raise ConfigError(f"window must be None or an integer ≥ 1, got {window!r}")
        if int(iterations) != iterations or iterations < 1:
            raise ConfigError(f"iterations must be an integer ≥ 1, got {iterations!r}")
        if not tol > 0:
            raise ConfigError(f"tol must be > 0, got {tol!r}")
        sig2 = np.diag(self.R)
        if not (np.isfinite(sig2).all() and (sig2 > 0).all()):
            raise ConfigError(f"sigma must be finite and > 0 for every reading, got {sig2**0.5}")
        _check_spd(self.Q, "process_noise")
        self.window = None if window is None else int(window)
        self.iterations = int(iterations)
        self.tol = float(tol)
        self._rinv = 1.0 / sig2
        self._qinv = np.linalg.inv(self.Q)
        self._needs_u = model.needs_action
        self._ready = False
        self._B = self._k = self._s = 0
        self._u = self._v = np.zeros((0, 0, system.action_dim))
        self._y = np.zeros((0, 0, 0))
        self._traj = np.zeros((0, 0, self.n))
        self.costs = np.zeros((0, 0))

    # ------------------------------------------------------------------ the I-state

    @property
    def stages(self) -> int:
        """k, the stages (observations) in the history η_k."""
        return self._k if self._ready else 0

    @property
    def actions(self) -> np.ndarray:
        """ũ: the actions ``(B, k−1, m)`` of the history, as applied."""
        return self._u[:, : max(self.stages - 1, 0)]

    @property
    def observations(self) -> np.ndarray:
        """ỹ: the observations ``(B, k, p)`` of the history (NaN: dropped)."""
        return self._y[:, : self.stages]

    @property
    def storage_bytes(self) -> int:
        """Bytes of the history's actions and observations, at most 8 B k (m + p)."""
        return self.actions.nbytes + self.observations.nbytes if self._ready else 0

    @property
    def window_start(self) -> int:
        """s, the first stage the estimate is solved over (0 without a window)."""
        return self._s if self._ready else 0

    @property
    def trajectory(self) -> np.ndarray:
        """The MAP trajectory ``(B, k − s, n)`` x̂_{s|k}..x̂_{k|k} over the window."""
        return self._traj.copy()

    @property
    def arrival(self) -> tuple[np.ndarray, np.ndarray]:
        """The arrival prior at the window start: mean ``(B, n)``, covariance ``(B, n, n)``."""
        return self._arr_mean.copy(), self._arr_cov.copy()

    # ------------------------------------------------------------------ κ

    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        """η_0 = (x̄_0 ``(B, n)``, P_0 ``(B, n, n)`` or ``(n, n)``) → x̄_0 ``(B, n)``."""
        raw = np.asarray(prior_mean, dtype=float)
        if raw.ndim not in (1, 2) or raw.shape[-1] != self.n:
            raise ConfigError(f"prior_mean must be (B, {self.n}), got shape {raw.shape}")
        if not np.isfinite(raw).all():
            raise ConfigError("prior_mean holds NaN or inf; give a finite prior state")
        cov = prior_cov if prior_cov is not None else self.prior_cov
        if cov is not None:
            c = np.asarray(cov, dtype=float)
            if c.shape not in ((self.n, self.n), (len(np.atleast_2d(raw)), self.n, self.n)):
                raise ConfigError(
                    f"prior_cov must be ({self.n}, {self.n}) or (B, {self.n}, {self.n}), "
                    f"got shape {c.shape}"
                )
        mean, covs = self._prior(raw, prior_cov)
        for c in covs:
            _check_spd(c, "prior_cov")
        B, n, m = len(mean), self.n, self.system.action_dim
        self._B = B
        self._k = 0
        self._s = 0
        self._u = np.full((B, 0, m), np.nan)
        self._v = self._u  # model inputs: the actions, or odometry's wheel speeds
        self._qs = np.full((B, 0, n, n), np.nan)  # per-stage Q, only with odometry
        self._y = np.full((B, 0, 0), np.nan)
        self._arr_mean = self.system.wrap(mean)
        self._arr_cov = covs.copy()
        self._traj = np.zeros((B, 0, n))
        self.covariance = covs.copy()
        self.costs = np.zeros((B, 0))
        self._ready = True
        return mean.copy()

    def update(
        self, u_prev: np.ndarray | None, y: np.ndarray, x_true: np.ndarray | None = None
    ) -> np.ndarray:
        """Append (u_{k−1} ``(B, m)``, y_k ``(B, p)``) to η and return x̂_k ``(B, n)``.

        ``u_prev`` is None only at the first update; given there, the prior is taken at
        a stage without readings before y. ``x_true`` is not read.
        """
        if not self._ready:
            raise ConfigError("the history filter has no prior: call reset(prior_mean) first")
        y, u = self._check_inputs(u_prev, y)
        v = u if self.odometry is None or u is None else self.odometry.inputs(u, y)
        if self.odometry is not None and u is None:
            self.odometry.inputs(None, y)
        if u is not None and self._k == 0:
            # The prior belongs to a stage before the first reading: give it an empty y.
            self._push(None, None, np.full_like(y, np.nan))
            self._traj = self._arr_mean[:, None].copy()
        if u is None:
            self._push(None, None, y)
            prior_x, prior_p = self._arr_mean, self._arr_cov
            xnew = self._arr_mean
        else:
            last = self._traj[:, -1]
            F, G = self._jac(last, v, with_g=True)
            Q = self.Q if self.odometry is None else self.Q + G @ self.odometry.input_cov @ _t(G)
            self._push(u, v, y, None if self.odometry is None else Q)
            xnew = self.system.step(last, v, self.dt)
            prior_x, prior_p = xnew, F @ self.covariance @ _t(F) + Q
        self._innovation_stats(prior_x, prior_p)
        self._traj = np.concatenate([self._traj, xnew[:, None]], axis=1)
        while self.window is not None and self._k - self._s > self.window:
            self._slide()
        self._traj, self.covariance, self.costs = self._solve(self._traj)
        return self._traj[:, -1].copy()

    # ------------------------------------------------------------------ the problem

    def cost(self, trajectory: np.ndarray | None = None) -> np.ndarray:
        """The window's cost ``(B,)`` (the full-information cost with ``window=None``) of
        a trajectory ``(B, k − s, n)`` of stages s..k (default the estimate)."""
        x = self._traj if trajectory is None else np.asarray(trajectory, dtype=float)
        if x.shape != self._traj.shape:
            raise ConfigError(f"trajectory must be {self._traj.shape}, got shape {x.shape}")
        return self._residuals(x, self._problem())[-1]

    def _problem(self) -> _Window:
        s, K, m = self._s, self._k, self.system.action_dim
        N = K - s
        v = self._v[:, s : K - 1]
        vh = np.zeros((self._B, N, m))
        lo = max(s - 1, 0)
        vh[:, N - (K - 1 - lo) :] = self._v[:, lo : K - 1]
        usable = np.ones((N, self.model.dim), dtype=bool)
        if s == 0:
            usable[0] = ~self._needs_u
        qinv = self._qinv if self.odometry is None else np.linalg.inv(self._qs[:, s : K - 1])
        return _Window(
            xbar=self._arr_mean,
            info=np.linalg.inv(self._arr_cov),
            z=self._y[:, s:K][..., self.obs_index],
            v=v,
            vh=vh,
            usable=usable,
            qinv=qinv,
        )

    def _residuals(self, x: np.ndarray, w: _Window, rows: np.ndarray | None = None):
        """Residuals (arrival, dynamics, readings), the rows used and the cost ``(B,)``."""
        B, N, n = x.shape
        r0 = wrap_residual(x[:, 0], w.xbar, self._angles)
        if N > 1:
            rd = wrap_residual(x[:, 1:], self.system.step(x[:, :-1], w.v, self.dt), self._angles)
        else:
            rd = np.zeros((B, 0, n))
        zhat = self.model.predict(x.reshape(-1, n), w.vh.reshape(B * N, -1)).reshape(w.z.shape)
        if rows is None:
            rows = self._rows(w.z, zhat) & w.usable
        rm = wrap_residual(zhat, np.where(rows, w.z, zhat), self.model.angle_mask)
        rm = np.where(rows, rm, 0.0)
        cost = np.einsum("bi,bij,bj->b", r0, w.info, r0)
        cost += np.einsum("bki,bki->b", rd, (_blocks(w.qinv) @ rd[..., None])[..., 0])
        cost += np.einsum("bkp,p->b", rm * rm, self._rinv)
        return r0, rd, rm, rows, cost

    def _normal(self, x: np.ndarray, w: _Window, res) -> tuple[np.ndarray, np.ndarray]:
        """The Gauss–Newton normal matrix in band form ``(B, 2n, N n)`` and gradient g."""
        r0, rd, rm, rows, _ = res
        B, N, n = x.shape
        H = self.model.jacobian(x.reshape(-1, n), w.vh.reshape(B * N, -1))
        H = np.where(rows[..., None], H.reshape(B, N, -1, n), 0.0)
        HtW = _t(H) * (rows * self._rinv)[:, :, None, :]
        D = HtW @ H
        g = (HtW @ rm[..., None])[..., 0]
        D[:, 0] += w.info
        g[:, 0] += (w.info @ r0[..., None])[..., 0]
        band = np.zeros((B, 2 * n, N * n))
        diag, (a, b), off, (aa, bb) = _band_index(n, N)
        if N > 1:
            F = self._jac(x[:, :-1].reshape(-1, n), w.v.reshape(B * (N - 1), -1))
            F = F.reshape(B, N - 1, n, n)
            QF = _blocks(w.qinv) @ F
            D[:, 1:] += w.qinv
            D[:, :-1] += _t(F) @ QF
            Qr = (_blocks(w.qinv) @ rd[..., None])[..., 0]
            g[:, 1:] += Qr
            g[:, :-1] -= (_t(F) @ Qr[..., None])[..., 0]
            band[:, off[0], off[1]] = -QF[:, :, aa, bb]
        band[:, diag[0], diag[1]] = D[:, :, a, b]
        return band, g.reshape(B, N * n)

    def _solve(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gauss–Newton from ``x`` ``(B, N, n)``: the trajectory, cov of its last state, costs."""
        w = self._problem()
        B, N, n = x.shape
        res = self._residuals(x, w)
        costs = [res[-1]]
        cov = self.covariance.copy()
        rhs = np.zeros((N * n, 1 + n))
        rhs[-n:, 1:] = np.eye(n)
        ranges = bool(self.model.range_mask.any())
        active = np.ones(B, dtype=bool)  # each world iterates until it has converged
        for _ in range(self.iterations):
            band, g = self._normal(x, w, res)
            delta = np.zeros((B, N * n))
            for b in np.flatnonzero(active):
                rhs[:, 0] = -g[b]
                sol = solveh_banded(band[b], rhs, lower=True, check_finite=False)
                delta[b], cov[b] = sol[:, 0], sol[-n:, 1:]
            # λ² = δᵀ A δ = −gᵀδ: the step's squared length in the posterior's own metric.
            decrement = -np.einsum("bi,bi->b", g, delta)
            predicted = res[-1] - decrement
            x, res, t = self._line_search(x, delta.reshape(B, N, n), w, res, active)
            if ranges:  # a ray may have saturated or come free: choose the rows again
                res = self._residuals(x, w)
            costs.append(res[-1])
            # Converged: the step was tiny against the estimate's spread, or the full step
            # landed where the quadratic model said, to within tol (the residuals are
            # linear along it, so the next step is tiny: on a linear model, exactly 0).
            exact = (t == 1.0) & (np.abs(res[-1] - predicted) <= self.tol)
            active &= ~((t * t * decrement <= self.tol) | exact)
            if not active.any():
                break
        return x, 0.5 * (cov + _t(cov)), np.stack(costs, axis=1)

    def _line_search(self, x, delta, w, res, active):
        """The full step, halved (up to 10 times) in a world where it raises the cost;
        returns the new point, its residuals and the step fraction taken ``(B,)``."""
        cost0 = res[-1]
        t = np.ones(len(x))
        pending = active.copy()
        out, out_res = x.copy(), [r.copy() for r in res]
        for _ in range(10):
            trial = self.system.wrap(x + t[:, None, None] * delta)
            trial_res = self._residuals(trial, w, res[3])
            ok = pending & (trial_res[-1] <= cost0)
            out[ok] = trial[ok]
            for i, r in enumerate(trial_res):
                out_res[i][ok] = r[ok]
            pending &= ~ok
            if not pending.any():
                break
            t = np.where(pending, 0.5 * t, t)
        return out, tuple(out_res), np.where(pending | ~active, 0.0, t)

    def _slide(self) -> None:
        """Move the window start s → s + 1: an EKF update of the arrival prior with y_s and
        its prediction with u_s, both linearised at the MAP estimate x̂_s."""
        s = self._s
        x0 = self._traj[:, 0]
        vh = self._v[:, s - 1] if s >= 1 else np.zeros((self._B, self.system.action_dim))
        z = self._y[:, s, self.obs_index]
        zhat = self.model.predict(x0, vh)
        rows = self._rows(z, zhat) & (~self._needs_u if s == 0 else True)
        H = np.where(rows[..., None], self.model.jacobian(x0, vh), 0.0)
        dx = wrap_residual(self._arr_mean, x0, self._angles)
        innov = wrap_residual(np.where(rows, z, zhat), zhat, self.model.angle_mask)
        innov = np.where(rows, innov, 0.0) - (H @ dx[..., None])[..., 0]
        HtW = _t(H) * (rows * self._rinv)[:, None, :]
        post_cov = np.linalg.inv(np.linalg.inv(self._arr_cov) + HtW @ H)
        post = dx + (post_cov @ HtW @ innov[..., None])[..., 0]  # relative to x0
        v = self._v[:, s]
        F = self._jac(x0, v)
        Q = self.Q if self.odometry is None else self._qs[:, s]
        self._arr_mean = self.system.wrap(
            self.system.step(x0, v, self.dt) + (F @ post[..., None])[..., 0]
        )
        cov = F @ post_cov @ _t(F) + Q
        self._arr_cov = 0.5 * (cov + _t(cov))
        self._traj = self._traj[:, 1:]
        self._s = s + 1

    # ------------------------------------------------------------------ bookkeeping

    def _check_inputs(self, u_prev, y) -> tuple[np.ndarray, np.ndarray | None]:
        B, m = self._B, self.system.action_dim
        y = np.asarray(y, dtype=float)
        y = y[None] if y.ndim == 1 and B == 1 else y
        p = self._y.shape[2] if self._k else int(self.obs_index.max(initial=-1)) + 1
        if y.ndim != 2 or y.shape[0] != B or (y.shape[1] != p if self._k else y.shape[1] < p):
            want = f"({B}, {p})" if self._k else f"({B}, ≥{p})"
            raise ConfigError(f"y must be {want} (NaN for a dropped reading), got {y.shape}")
        if u_prev is None:
            if self._k:
                raise ConfigError(
                    f"u_prev is None at stage {self._k}; only the first update has no action"
                )
            return y, None
        u = np.asarray(u_prev, dtype=float)
        u = u[None] if u.ndim == 1 and B == 1 else u
        if u.shape != (B, m):
            raise ConfigError(f"u_prev must be ({B}, {m}), got shape {u.shape}")
        if not np.isfinite(u).all():
            raise ConfigError("u_prev holds NaN or inf; the history needs the actions applied")
        return y, u

    def _push(self, u, v, y, Q=None) -> None:
        """Append a stage: its observation y ``(B, p)`` and the action u before it."""
        k = self._k
        if k == 0:
            self._y = np.full((self._B, 16, y.shape[1]), np.nan)
        self._y = _grow(self._y, k + 1)
        self._y[:, k] = y
        if u is not None:
            self._u = _grow(self._u, k)
            self._u[:, k - 1] = u
            if self.odometry is None:
                self._v = self._u
            else:
                self._v = _grow(self._v, k)
                self._v[:, k - 1] = v
                self._qs = _grow(self._qs, k)
                self._qs[:, k - 1] = Q
        self._k = k + 1

    def _innovation_stats(self, x_pred: np.ndarray, p_pred: np.ndarray) -> None:
        """NIS of the newest readings against the prediction (x⁻ ``(B, n)``, P⁻)."""
        k = self._k - 1
        vh = self._v[:, k - 1] if k >= 1 else np.zeros((self._B, self.system.action_dim))
        z = self._y[:, k, self.obs_index]
        zhat = self.model.predict(x_pred, vh)
        rows = self._rows(z, zhat) & (~self._needs_u if k == 0 else True)
        H = self.model.jacobian(x_pred, vh)
        self.nis = np.full(self._B, np.nan)
        self.nis_dof = rows.sum(axis=1)
        for b in np.flatnonzero(self.nis_dof):
            r = rows[b]
            nu = self.model.residual(z[b, r], zhat[b, r], r)
            S = H[b, r] @ p_pred[b] @ H[b, r].T + self.R[np.ix_(r, r)]
            self.nis[b] = float(nu @ np.linalg.solve(S, nu))


def _t(a: np.ndarray) -> np.ndarray:
    """Transpose of the last two axes."""
    return np.swapaxes(a, -1, -2)


def _blocks(q: np.ndarray) -> np.ndarray:
    """Q⁻¹ as ``(1, 1, n, n)`` when shared by every stage, else ``(B, N−1, n, n)``."""
    return q[None, None] if q.ndim == 2 else q


def _check_spd(a: np.ndarray, what: str) -> None:
    if not np.isfinite(a).all() or not np.allclose(a, a.T, rtol=1e-9, atol=1e-12):
        raise ConfigError(f"{what} must be a finite symmetric matrix")
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        raise ConfigError(
            f"{what} must be positive definite: the full-information cost weighs its "
            f"inverse; add a small floor to its diagonal"
        ) from None
