"""A particle filter for localisation in a known map.

Particles x^(i) carry the simplified model's state. Each period they move by the model's
step under the previous action plus Gaussian process noise (which also keeps the cloud
diverse), are weighted by the likelihood of the readings — rangefinders against the
scenario's map through a :class:`~wf_mujoco.sensing.measurement.MeasurementModel`,
with a small uniform outlier share per ray for readings the map does not explain — and
lose their weight where they collide with the map. When the effective sample size
1 / Σ w² falls below a threshold, the cloud is resampled by a scheme of
:mod:`~wf_mujoco.sensing.resampling` (systematic, stratified, residual or multinomial,
on the filter's own Generator) to the size KLD-sampling asks for (Fox 2003): many
particles while the posterior is spread out, few once it is concentrated.

Global localisation (the default) starts from particles spread uniformly over the free
space, every heading equally likely: in a symmetric room the posterior keeps one mode
per symmetric pose until the robot sees something that breaks the symmetry. Two devices
keep both modes alive while the particles are sparse: adaptive tempering (an update too
sharp for the cloud is raised to a power β < 1) and a generous range σ (0.3 m).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.sensing.base import Filter
from wf_mujoco.sensing.measurement import MeasurementModel, wrap_residual
from wf_mujoco.sensing.resampling import RESAMPLERS

__all__ = ["RESAMPLERS", "ParticleFilter"]


class ParticleFilter(Filter):
    """Sequential importance resampling over the states of the simplified model.

    Args:
        scenario: the Scenario (its map and free space; its system moves the particles).
        dt: control period [s].
        model: the measurement model of the components used.
        sigma: σ of each component ``(p,)`` or scalar, in its units.
        obs_index: ``(p,)`` positions of the model's components in y (default 0..p−1).
        particles: N per world, the smallest cloud.
        max_particles: the initial cloud of a global localisation and the largest one;
            at every resampling the cloud is sized by KLD-sampling (:meth:`kld_size`).
            None: always ``particles``.
        kld_epsilon, kld_bin: KLD-sampling's error bound and its bin sizes (m, rad).
        resample: ``"systematic"``, ``"stratified"``, ``"residual"`` or ``"multinomial"``
            (:data:`~wf_mujoco.sensing.resampling.RESAMPLERS`).
        ess_threshold: resample when N_eff < ess_threshold · N, in (0, 1].
        process_sigma: ``(n,)`` σ of the noise added to each particle per period.
        seed: seeds the filter's Generator (an int or a SeedSequence; re-seeded at every
            ``reset``). ``make_filter`` derives it from the world's seeds.
        global_init: spread the initial particles over the free space (else sample the
            Gaussian prior given to ``reset``).
        outlier: the uniform share of each rangefinder's likelihood over [0, range_max].
        min_ess: adaptive tempering: when an update would leave fewer than
            ``min_ess`` · N effective particles, its likelihood is raised to the power
            β < 1 that leaves that many (0 turns tempering off: plain SIR). Sparse
            particles cannot hold a sharp likelihood; tempering throws away part of such
            an update instead of all but the nearest particle.
        reject_collisions: particles in collision with the map get weight 0.
        recovery: ``(α_slow, α_fast)`` of augmented MCL (Thrun, Burgard & Fox 2005,
            Table 8.3): short- and long-term averages of the readings' likelihood; at
            each resampling a share max(0, 1 − w_fast / w_slow), at most
            ``max_injection``, of the cloud is drawn afresh from the free space, so a
            cloud that has lost the robot (a wrong twin in a symmetric map) recovers
            once the readings contradict it. None: plain SIR.
        max_injection: the largest fresh share per resampling; a cloud replaced wholesale
            at every step could never gather on the fresh particles that fit.

    Attributes:
        particles: ``(B, N, n)``; weights: ``(B, N)``, each row summing to 1;
        ess: ``(B,)`` effective sample sizes after the last weighting;
        temper: ``(B,)`` the last update's likelihood exponents β (1: untempered);
        resamples: ``(B,)`` how many times each world's cloud was resampled;
        injected: ``(B,)`` the share of fresh particles the last update asked for (> 0:
            the readings fit the cloud worse than they used to);
        readings: ``(B, p)`` the components of the last observation the filter used;
        covariance: ``(B, n, n)`` of the cloud (angles about their circular mean).
    """

    name = "particle"
    # Particles are far apart next to the sensors' noise: a wider likelihood keeps
    # more than the one nearest particle alive.
    SIGMA_FLOOR: ClassVar[dict[str, float]] = {"range": 0.3, "other": 0.02}

    @staticmethod
    def default_process_sigma(system, dt: float) -> np.ndarray:
        """``(n,)``: 25 mm, 25 mrad and 0.1 m/s per 0.05 s, growing as √(Δt / 0.05 s)."""
        sigma = np.full(system.state_dim, 0.1)
        sigma[list(system.config_indices)] = 0.025
        sigma[list(system.angle_indices)] = 0.025
        return sigma * np.sqrt(dt / 0.05)

    def __init__(
        self,
        scenario,
        dt: float,
        model: MeasurementModel,
        sigma: float | np.ndarray,
        *,
        obs_index: Sequence[int] | None = None,
        particles: int = 1000,
        max_particles: int | None = 10000,
        kld_epsilon: float = 0.05,
        kld_bin: tuple[float, float] = (0.25, 0.25),
        resample: str = "systematic",
        ess_threshold: float = 0.5,
        process_sigma: np.ndarray | None = None,
        seed: int = 0,
        global_init: bool = True,
        outlier: float = 0.05,
        min_ess: float = 0.5,
        reject_collisions: bool = True,
        recovery: tuple[float, float] | None = (0.001, 0.1),
        max_injection: float = 0.2,
    ):
        if resample not in RESAMPLERS:
            raise ConfigError(
                f"unknown resampling scheme {resample!r}; known: {', '.join(RESAMPLERS)}"
            )
        if isinstance(particles, bool) or not isinstance(particles, int) or particles < 2:
            raise ConfigError(f"particles={particles!r} is invalid; choose an integer ≥ 2")
        top = particles if max_particles is None else max_particles
        if isinstance(top, bool) or not isinstance(top, int) or top < particles:
            raise ConfigError(
                f"max_particles={max_particles!r} is invalid; choose an integer ≥ particles "
                f"({particles}) or None"
            )
        if not 0.0 < kld_epsilon < 1.0:
            raise ConfigError(f"kld_epsilon={kld_epsilon!r} is invalid; choose 0 < it < 1")
        if not 0.0 < ess_threshold <= 1.0:
            raise ConfigError(f"ess_threshold={ess_threshold!r} is invalid; choose 0 < it ≤ 1")
        if not 0.0 <= min_ess < 1.0:
            raise ConfigError(f"min_ess={min_ess!r} is invalid; choose 0 ≤ min_ess < 1")
        if recovery is not None and not 0.0 < recovery[0] < recovery[1] <= 1.0:
            raise ConfigError(
                f"recovery={recovery!r} is invalid; choose (α_slow, α_fast) with "
                "0 < α_slow < α_fast ≤ 1, or None"
            )
        if not 0.0 < max_injection <= 1.0:
            raise ConfigError(f"max_injection={max_injection!r} is invalid; choose 0 < it ≤ 1")
        if not 0.0 <= outlier < 1.0:
            raise ConfigError(f"outlier={outlier!r} is invalid; choose 0 ≤ outlier < 1")
        self.scenario = scenario
        self.system = scenario.system
        self.n = self.system.state_dim
        self.dt = float(dt)
        self.model = model
        p = model.dim
        self.obs_index = np.arange(p) if obs_index is None else np.asarray(obs_index, dtype=int)
        self.sigma = np.broadcast_to(np.asarray(sigma, dtype=float), (p,)).copy()
        if process_sigma is None:
            process_sigma = self.default_process_sigma(self.system, self.dt)
        self.process_sigma = np.broadcast_to(np.asarray(process_sigma, float), (self.n,)).copy()
        self.count = particles
        self.max_count = top
        self.kld_epsilon = float(kld_epsilon)
        self.kld_bin = tuple(float(b) for b in kld_bin)
        self.resample_name = resample
        self._resample = RESAMPLERS[resample]
        self.ess_threshold = float(ess_threshold)
        self.seed = seed
        self.global_init = bool(global_init)
        self.outlier = float(outlier)
        self.min_ess = float(min_ess)
        self.reject_collisions = bool(reject_collisions)
        self.recovery = None if recovery is None else tuple(float(a) for a in recovery)
        self.max_injection = float(max_injection)
        self._angles = np.zeros(self.n, dtype=bool)
        self._angles[list(self.system.angle_indices)] = True
        self.rng = np.random.default_rng(seed)

    # ------------------------------------------------------------------- prior

    def _free_states(self, count: int) -> np.ndarray:
        """``(count, n)`` states uniform over the free space, every heading alike."""
        system, ws = self.system, self.scenario.workspace
        ix, iy = system.config_indices[:2]
        x0, y0, x1, y1 = ws.bounds
        out = np.zeros((0, self.n))
        for _ in range(200):
            cand = np.zeros((2 * count, self.n))
            cand[:, ix] = self.rng.uniform(x0, x1, len(cand))
            cand[:, iy] = self.rng.uniform(y0, y1, len(cand))
            if system.heading_index is not None:
                # A rig is straight: trailer headings follow the tractor's.
                cand[:, self._angles] = self.rng.uniform(-np.pi, np.pi, (len(cand), 1))
            out = np.concatenate([out, cand[self.scenario.is_free(cand)]])
            if len(out) >= count:
                return out[:count]
        raise ConfigError(f"{self.scenario.name}: could not sample free states for particles")

    def reset(self, prior_mean: np.ndarray, prior_cov: np.ndarray | None = None) -> np.ndarray:
        mean = np.atleast_2d(np.asarray(prior_mean, dtype=float))
        batch = len(mean)
        N = self.max_count if self.global_init else self.count
        self.rng = np.random.default_rng(self.seed)
        if self.global_init:
            clouds = self._free_states(batch * N).reshape(batch, N, self.n)
        else:
            cov = np.eye(self.n) * 1e-2 if prior_cov is None else np.asarray(prior_cov, float)
            covs = np.broadcast_to(cov, (batch, self.n, self.n))
            chol = np.linalg.cholesky(covs)
            noise = self.rng.standard_normal((batch, N, self.n))
            clouds = mean[:, None] + np.einsum("bij,bkj->bki", chol, noise)
            clouds[..., self._angles] = wrap_angle(clouds[..., self._angles])
        self.particles = clouds
        self.weights = np.full((batch, N), 1.0 / N)
        self.ess = np.full(batch, float(N))
        self.resamples = np.zeros(batch, dtype=int)
        self.temper = np.ones(batch)
        # log w_slow, log w_fast of augmented MCL; NaN until the first reading.
        self._log_avg = np.full((batch, 2), np.nan)
        self.injected = np.zeros(batch)
        self.readings, self.last_action = None, None
        return self._summarise()

    # ------------------------------------------------------------------- step

    def log_likelihood(self, states: np.ndarray, b: int = 0) -> np.ndarray:
        """``(M,)`` log p(y | x) of world ``b``'s last readings for ``states`` ``(M, n)``,
        with the filter's own sensor model (its noise floor and outlier share)."""
        u = None if self.last_action is None else self.last_action[b : b + 1]
        return self._log_likelihood(self.readings[b : b + 1], np.asarray(states)[None], u)[0]

    def _log_likelihood(self, z: np.ndarray, x: np.ndarray, u: np.ndarray | None) -> np.ndarray:
        """``(B, N)`` log-likelihood of readings z ``(B, p)`` for particles ``(B, N, n)``."""
        B, N = x.shape[:2]
        ub = None if u is None else np.repeat(u, N, axis=0)
        zhat = self.model.predict(x.reshape(B * N, self.n), ub).reshape(B, N, -1)
        ok = np.isfinite(z)[:, None, :] & np.isfinite(zhat)
        r = wrap_residual(
            np.where(ok, z[:, None, :], 0.0), np.where(ok, zhat, 0.0), self.model.angle_mask
        )
        gauss = -0.5 * (r / self.sigma) ** 2 - np.log(self.sigma * np.sqrt(2 * np.pi))
        if self.outlier > 0 and self.model.range_mask.any():
            rm = self.model.range_mask
            uniform = np.log(self.outlier / self.model.range_max)
            gauss[..., rm] = np.logaddexp(np.log1p(-self.outlier) + gauss[..., rm], uniform)
        return np.where(ok, gauss, 0.0).sum(axis=-1)

    def update(
        self, u_prev: np.ndarray | None, y: np.ndarray, x_true: np.ndarray | None = None
    ) -> np.ndarray:
        y = np.atleast_2d(np.asarray(y, dtype=float))
        B, N = self.weights.shape
        u = None if u_prev is None else np.atleast_2d(np.asarray(u_prev, dtype=float))
        if u is not None:
            moved = self.system.step(
                self.particles.reshape(B * N, self.n), np.repeat(u, N, axis=0), self.dt
            ).reshape(B, N, self.n)
            moved = moved + self.process_sigma * self.rng.standard_normal(moved.shape)
            moved[..., self._angles] = wrap_angle(moved[..., self._angles])
            self.particles = moved
        with np.errstate(divide="ignore"):
            prior = np.log(self.weights)
        if self.reject_collisions:
            free = self.scenario.is_free(self.particles.reshape(B * N, self.n)).reshape(B, N)
            # A world whose every particle collides keeps its weights: better than none.
            prior = np.where(free | ~free.any(axis=1, keepdims=True), prior, -np.inf)
        self.readings, self.last_action = y[:, self.obs_index], u
        loglik = self._log_likelihood(self.readings, self.particles, u)
        self.temper = self._tempering(prior, loglik)
        with np.errstate(invalid="ignore"):  # −inf prior × finite likelihood stays −inf
            self.weights = _normalised(prior + self.temper[:, None] * loglik)
        self.ess = 1.0 / (self.weights**2).sum(axis=1)
        inject = self._injection(prior, loglik)
        if (self.ess < self.ess_threshold * N).any() or (inject > 0).any():
            self._resample_all(inject)
        return self._summarise()

    def _injection(self, prior: np.ndarray, loglik: np.ndarray) -> np.ndarray:
        """``(B,)`` share of fresh particles: max(0, 1 − w_fast / w_slow) (augmented MCL),
        at most ``max_injection``.

        w_avg = Σ w p(y | x) is the mean likelihood of the readings under the prior
        cloud; w_slow and w_fast follow it with rates α_slow ≪ α_fast, in logs.
        """
        if self.recovery is None:
            return np.zeros(len(prior))
        with np.errstate(divide="ignore"):  # particles in collision have weight 0
            log_avg = _logsumexp(np.log(_normalised(prior)) + loglik)
        first = np.isnan(self._log_avg[:, 0])
        self._log_avg[first] = log_avg[first, None]
        for j, alpha in enumerate(self.recovery):
            self._log_avg[:, j] = np.logaddexp(
                np.log1p(-alpha) + self._log_avg[:, j], np.log(alpha) + log_avg
            )
        share = 1.0 - np.exp(self._log_avg[:, 1] - self._log_avg[:, 0])
        self.injected = np.clip(share, 0.0, self.max_injection)
        return self.injected

    def _tempering(self, prior: np.ndarray, loglik: np.ndarray) -> np.ndarray:
        """``(B,)`` exponents β ∈ (0, 1] of the likelihood g: the largest whose
        conditional ESS N (Σ w g^β)² / Σ w g^{2β} (w: the prior weights) is at least
        ``min_ess`` · N, by bisection (Zhou, Johansen & Aston 2016)."""
        B, N = prior.shape
        if self.min_ess <= 0:
            return np.ones(B)
        w = _normalised(prior)
        ok_w = w > 0
        logw = np.log(np.where(ok_w, w, 1.0))
        g = loglik - np.where(ok_w, loglik, -np.inf).max(axis=1, keepdims=True)

        def cess(beta: np.ndarray) -> np.ndarray:
            a = np.where(ok_w, logw + beta[:, None] * g, -np.inf)
            b = np.where(ok_w, logw + 2.0 * beta[:, None] * g, -np.inf)
            return N * np.exp(2.0 * _logsumexp(a) - _logsumexp(b))

        target = self.min_ess * N
        done = cess(np.ones(B)) >= target
        low, high = np.zeros(B), np.ones(B)
        for _ in range(30):
            mid = 0.5 * (low + high)
            ok = cess(mid) >= target
            low, high = np.where(ok, mid, low), np.where(ok, high, mid)
        return np.where(done, 1.0, np.maximum(low, 1e-9))

    def kld_size(self) -> int:
        """The cloud size KLD-sampling asks for (Fox 2003), within [particles, max_particles].

        With k bins of ``kld_bin`` (m, rad; 0.25 for other components) holding weight,
        N = (k − 1)/(2ε) · (1 − 2/(9(k − 1)) + z √(2/(9(k − 1))))³ bounds the KL
        divergence between the cloud and the posterior by ε with 99 % probability (z =
        2.326); the largest N over the worlds is used.
        """
        if self.max_count == self.count:
            return self.count
        system = self.system
        width = np.full(self.n, 0.25)
        width[list(system.config_indices)] = self.kld_bin[0]
        width[list(system.angle_indices)] = self.kld_bin[1]
        need = self.count
        for b in range(len(self.weights)):
            keep = self.weights[b] > 1.0 / (100.0 * len(self.weights[b]))
            cells = np.floor(self.particles[b, keep] / width).astype(np.int64)
            k = len(np.unique(cells, axis=0))
            if k > 1:
                c = 2.0 / (9.0 * (k - 1))
                size = (k - 1) / (2 * self.kld_epsilon) * (1 - c + 2.326 * np.sqrt(c)) ** 3
                need = max(need, int(np.ceil(size)))
        return min(need, self.max_count)

    def _resample_all(self, inject: np.ndarray | None = None) -> None:
        """Resample every world's cloud to :meth:`kld_size` particles, weights 1/N; a
        share ``inject`` ``(B,)`` of them drawn afresh from the free space."""
        size = self.kld_size()
        out = np.empty((len(self.weights), size, self.n))
        for b, w in enumerate(self.weights):
            out[b] = self.particles[b, self._draw(w, size)]
            fresh = 0 if inject is None else int(self.rng.binomial(size, inject[b]))
            if fresh:
                out[b, self.rng.choice(size, fresh, replace=False)] = self._free_states(fresh)
        self.particles = out
        self.weights = np.full((len(out), size), 1.0 / size)
        self.resamples += 1

    def _draw(self, weights: np.ndarray, size: int) -> np.ndarray:
        """``(size,)`` indexes into ``weights`` ``(M,)`` drawn by the filter's scheme from
        its Generator; particle i is copied size · w_i times in expectation."""
        return self._resample(weights, self.rng, size)

    # ------------------------------------------------------------------- summaries

    def _summarise(self) -> np.ndarray:
        """Means ``(B, n)`` (circular for angles); sets the covariances ``(B, n, n)``."""
        w, x = self.weights, self.particles
        mean = np.einsum("bk,bki->bi", w, x)
        if self._angles.any():
            a = x[..., self._angles]
            s = np.einsum("bk,bki->bi", w, np.sin(a))
            c = np.einsum("bk,bki->bi", w, np.cos(a))
            mean[:, self._angles] = np.arctan2(s, c)
        e = wrap_residual(x, mean[:, None], self._angles)
        cov = np.einsum("bk,bki,bkj->bij", w, e, e)
        self.covariance = cov + 1e-9 * np.eye(self.n)
        return mean

    def clusters(
        self,
        b: int = 0,
        *,
        radius: float = 0.5,
        angle_radius: float = 0.5,
        min_weight: float = 0.02,
    ) -> list[tuple[float, np.ndarray]]:
        """Modes of world ``b``'s posterior: (weight, mean ``(n,)``), heaviest first.

        Greedy: the heaviest particle not yet taken seeds a cluster of every particle
        within ``radius`` m of it and ``angle_radius`` rad of its heading; clusters
        lighter than ``min_weight`` are dropped.
        """
        system = self.system
        ix, iy = system.config_indices[:2]
        h = system.heading_index
        x, w = self.particles[b], self.weights[b].copy()
        taken = np.zeros(len(w), dtype=bool)
        out = []
        while (~taken).any() and w[~taken].sum() >= min_weight:
            seed = x[np.argmax(np.where(taken, -1.0, w))]
            near = ~taken & (np.hypot(x[:, ix] - seed[ix], x[:, iy] - seed[iy]) <= radius)
            if h is not None:
                near &= np.abs(wrap_angle(x[:, h] - seed[h])) <= angle_radius
            taken |= near
            weight = float(w[near].sum())
            if weight >= min_weight:
                wn = w[near] / weight
                mean = wn @ x[near]
                if self._angles.any():
                    a = x[near][:, self._angles]
                    mean[self._angles] = np.arctan2(wn @ np.sin(a), wn @ np.cos(a))
                out.append((weight, mean))
        return sorted(out, key=lambda c: -c[0])


def _normalised(logw: np.ndarray) -> np.ndarray:
    """Weights ``(B, N)`` summing to 1 per row from log-weights (−inf: weight 0)."""
    w = np.exp(logw - logw.max(axis=1, keepdims=True))
    return w / w.sum(axis=1, keepdims=True)


def _logsumexp(a: np.ndarray) -> np.ndarray:
    """log Σ exp(a) over the last axis ``(B, N)`` → ``(B,)``; rows of −inf give −inf."""
    top = a.max(axis=1)
    safe = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return safe + np.log(np.exp(a - safe[:, None]).sum(axis=1))


def _ess(w: np.ndarray) -> np.ndarray:
    """Effective sample sizes 1 / Σ w² ``(B,)`` of normalised weights ``(B, N)``."""
    return 1.0 / (w**2).sum(axis=1)
