"""An example wf_mujoco plugin: your own feedback plan and filter, measured in a suite.

- :class:`PotentialField`: a plan for point masses (Section III's navigation by a
  potential: attraction to the goal, repulsion from obstacles), ``factory(scenario,
  **params) -> Plan``;
- :class:`AlphaBeta`: the α–β tracker, a filter that estimates a point mass's position
  and velocity from GPS readings alone, ``factory(world, **params) -> Filter``.

Both declare the capability tags they need (``requires``); wf_mujoco checks them, and the
parameters against the constructors' signatures, before anything runs.
"""

from __future__ import annotations

import numpy as np

from wf_mujoco.feedback import Plan
from wf_mujoco.sensing import Filter

__all__ = ["AlphaBeta", "PotentialField"]


class PotentialField(Plan):
    """Go to the goal along −∇(attraction + repulsion) of a point mass (a PD on velocity).

    v* = kp (g − p), at most ``speed`` [m/s], plus a push ``repulsion`` (1/d − 1/d₀)
    along the clearance gradient within ``influence`` = d₀ [m] of an obstacle;
    a = kd (v* − v), clipped to the bounds.
    """

    requires = ("point-mass", "planar", "!thrusters")

    def __init__(self, scenario, *, kp=0.8, kd=1.5, speed=1.2, repulsion=1.0, influence=1.0):
        self.system, self.checker = scenario.system, scenario.checker
        self.goal = scenario.goal.center[:2]
        self.kp, self.kd, self.speed = kp, kd, speed
        self.repulsion, self.influence = repulsion, influence

    def action(self, eta, t):
        p, v = eta[:, :2], eta[:, 2:4]
        v_star = self.kp * (self.goal - p)
        norm = np.linalg.norm(v_star, axis=1, keepdims=True)
        v_star *= np.minimum(1.0, self.speed / np.maximum(norm, 1e-9))
        h = 1e-3  # central differences of the clearance d(p) [m]
        grad = np.stack(
            [self._clearance(p + h * e) - self._clearance(p - h * e) for e in np.eye(2)], -1
        ) / (2 * h)
        d = np.maximum(self._clearance(p), 1e-3)[:, None]
        v_star += self.repulsion * np.maximum(0.0, 1.0 / d - 1.0 / self.influence) * grad
        return self.system.clip_action(self.kd * (v_star - v))

    def _clearance(self, p):
        states = np.zeros((len(p), self.system.state_dim))
        states[:, :2] = p
        return self.checker.clearance(states)


class AlphaBeta(Filter):
    """The α–β tracker of a point mass from GPS: predict p += v Δt, then correct
    p += α r and v += (β / Δt) r with the residual r = y − p (dropped readings skip it)."""

    requires = ("point-mass", "planar")

    def __init__(self, world, *, alpha=0.6, beta=0.2):
        names = list(world.observation_names)
        wanted = ["gps_x", "gps_z" if "gps_z" in names else "gps_y"]
        missing = [w for w in wanted if w not in names]
        if missing:
            raise ValueError(f"the alpha-beta filter needs GPS readings {missing}; got {names}")
        self.columns = [names.index(w) for w in wanted]
        self.dt, self.alpha, self.beta = world.control_period, alpha, beta
        self.x = None

    def reset(self, prior_mean, prior_cov=None):
        self.x = np.array(prior_mean, dtype=float, ndmin=2)
        return self.x.copy()

    def update(self, u_prev, y, x_true=None):
        if u_prev is not None:
            self.x[:, :2] += self.dt * self.x[:, 2:4]
        r = np.atleast_2d(y)[:, self.columns] - self.x[:, :2]
        r = np.where(np.isfinite(r), r, 0.0)
        self.x[:, :2] += self.alpha * r
        self.x[:, 2:4] += (self.beta / self.dt) * r
        return self.x.copy()
