"""Receding-horizon feedback (Section III-C, "dynamic replanning as feedback"): the parts
that nonlinear MPC on f (:mod:`wf_mujoco.trajectory.mpc`) and predictive sampling on a
MuJoCo model (:mod:`wf_mujoco.feedback.sampling_mpc`) share, so that both optimise the
same cost toward the same reference and report alike.

- :class:`HorizonCost`: the cost of a plan over N intervals of Δt,
  J = Σ_{k<N} Δt [e_kᵀ Q e_k + (u_k / s)ᵀ R (u_k / s)] + e_Nᵀ Q_f e_N with e_k = e(x_k, r_k),
  where e is the state error with angles measured as 2 sin(Δθ / 2) (so its square,
  2 (1 − cos Δθ) ≈ Δθ², is smooth and 2π-periodic) and s the action scales.
- :func:`reference_states`: the scenario's grid path (the trackers' reference) as states
  ``(K, n)`` one Δt apart at the cruise speed, with the heading along the path for
  systems that have one and the velocity along it (slowing to rest at the goal) for
  point masses; it ends at the goal's centre.
- :class:`RecedingHorizonPlan`: a Plan that each control period finds, per world, the
  reference point nearest its estimate (never going back along the path), takes the
  next N + 1 points as the horizon's reference and asks its subclass for the action;
  it keeps per-world counts of solves and fallbacks and the solver status of every
  period, reported in the rollout's info (:meth:`Plan.rollout_info`).
"""

from __future__ import annotations

from abc import abstractmethod
from collections import Counter
from typing import Any

import numpy as np

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan

POSITION_SCALE = 1.0
"""m: a position error of this size costs as much as ..."""
ANGLE_SCALE = 0.5
"""rad: ... a heading error of this size ..."""
VELOCITY_SCALE = 1.0
"""m/s: ... and a velocity error of this size."""

REFERENCES = ("path", "goal")


def state_scales(system) -> np.ndarray:
    """Error scales ``(n,)``: :data:`POSITION_SCALE` for configuration components,
    :data:`ANGLE_SCALE` for angles, :data:`VELOCITY_SCALE` for the rest."""
    scale = np.full(system.state_dim, VELOCITY_SCALE)
    scale[list(system.config_indices)] = POSITION_SCALE
    scale[list(system.angle_indices)] = ANGLE_SCALE
    return scale


def action_scales(system) -> np.ndarray:
    """Action scales ``(m,)``: the larger bound's magnitude (1 where unbounded or zero)."""
    scale = np.maximum(np.abs(system.action_lower), np.abs(system.action_upper))
    return np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)


def _weights(value, size: int, name: str) -> np.ndarray:
    w = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    if not np.isfinite(w).all() or (w < 0).any():
        raise ConfigError(f"{name}={value!r} is invalid; give weights >= 0 (one or {size})")
    return w


class HorizonCost:
    """The receding-horizon cost of the module's docstring, for one system.

    Args:
        system: the simplified model (its angle indices and action bounds).
        state_weight: Q's diagonal ``(n,)`` or a scalar; default 1 / scale² per component
            (:func:`state_scales`).
        action_weight: R's diagonal ``(m,)`` or a scalar, on actions divided by their
            scales (:func:`action_scales`); default 0.1.
        terminal_weight: Q_f's diagonal, or a scalar factor of Q (default 5 × Q).

    Attributes:
        q, r, qf: the diagonals ``(n,)``, ``(m,)``, ``(n,)``.
        u_scale: ``(m,)``.
        angles: ``(n,)`` bool, the angle components.
    """

    def __init__(
        self,
        system,
        *,
        state_weight=None,
        action_weight=0.1,
        terminal_weight=5.0,
    ):
        n, m = system.state_dim, system.action_dim
        base = 1.0 / state_scales(system) ** 2
        self.q = base if state_weight is None else _weights(state_weight, n, "state_weight")
        self.r = _weights(action_weight, m, "action_weight")
        tw = np.asarray(terminal_weight, dtype=float)
        self.qf = (
            _weights(tw, 1, "terminal_weight")[0] * self.q
            if tw.ndim == 0
            else _weights(tw, n, "terminal_weight")
        )
        self.u_scale = action_scales(system)
        self.angles = np.zeros(n, dtype=bool)
        self.angles[list(system.angle_indices)] = True

    def error(self, x: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """The state error ``(..., n)``: x − r, angles as 2 sin((x − r) / 2)."""
        d = np.asarray(x, dtype=float) - ref
        return np.where(self.angles, 2.0 * np.sin(0.5 * d), d)

    def stage(self, x: np.ndarray, u: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """e ᵀ Q e + (u / s)ᵀ R (u / s) ``(...)`` (not yet multiplied by Δt)."""
        e = self.error(x, ref)
        v = np.asarray(u, dtype=float) / self.u_scale
        return (self.q * e**2).sum(-1) + (self.r * v**2).sum(-1)

    def terminal(self, x: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """e ᵀ Q_f e ``(...)``."""
        return (self.qf * self.error(x, ref) ** 2).sum(-1)

    def total(self, xs: np.ndarray, us: np.ndarray, refs: np.ndarray, dt: float) -> np.ndarray:
        """J ``(...)`` of states ``(..., N + 1, n)``, actions ``(..., N, m)`` and references
        ``(N + 1, n)`` or ``(..., N + 1, n)``, intervals of ``dt`` [s]."""
        refs = np.asarray(refs, dtype=float)
        run = self.stage(xs[..., :-1, :], us, refs[..., :-1, :]).sum(-1)
        return dt * run + self.terminal(xs[..., -1, :], refs[..., -1, :])


def _path_speeds(system, length: np.ndarray, cruise: float) -> np.ndarray:
    """Speeds [m/s] at arc lengths ``length`` (K,): cruise, braking to 0 at the end for
    point masses at half their acceleration bound."""
    if "point-mass" not in system.tags:
        return np.full(len(length), cruise)
    accel = getattr(system, "accel_max", None)
    if "thrusters" in system.tags:
        accel = 0.2  # the trackers' lander acceleration (trajectory.plans.speed_limits)
    accel = 0.5 * float(accel) if accel is not None and np.isfinite(accel) else 0.5
    left = np.maximum(length[-1] - length, 0.0)
    return np.minimum(cruise, np.sqrt(2.0 * accel * left))


def reference_states(
    scenario, dt: float, *, speed: float | None = None, path: np.ndarray | None = None
) -> np.ndarray:
    """The reference ``(K, n)``: points of ``path`` (default the trackers' grid path,
    :func:`~wf_mujoco.feedback.reference.reference_path`) one ``dt`` [s] apart at
    ``speed`` (default the cruise speed), ending at the goal's centre.

    Configuration positions follow the path; a heading points along it (the goal's
    heading at the end, when the goal constrains it); velocities (point masses) point
    along it with the speed, which brakes to rest at the goal.
    """
    from wf_mujoco.feedback.reference import cruise_speed, reference_path, turning_radius

    system, goal = scenario.system, scenario.goal
    ix, iy = system.config_indices[:2]
    h = system.heading_index
    if path is None:
        approach = 0.0
        if "steered" in system.tags:
            approach = 2.0 * turning_radius(system)
        elif "differential" in system.tags:
            approach = 4.0 * system.axle_length
        path = reference_path(scenario, approach=approach)
    path = np.asarray(path, dtype=float)
    end = goal.center[[ix, iy]]
    if np.linalg.norm(path[-1] - end) > 1e-9:
        path = np.vstack([path, end])
    if len(path) == 1:
        path = np.vstack([path, path])
    cruise = float(speed if speed is not None else cruise_speed(system))
    if not (np.isfinite(cruise) and cruise > 0):
        raise ConfigError(f"speed={speed!r} is invalid; choose a reference speed > 0 [m/s]")
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    fine = np.linspace(0.0, arc[-1], max(2, int(np.ceil(arc[-1] / (0.25 * cruise * dt))) + 1))
    v_fine = _path_speeds(system, fine, cruise)
    # s_{k+1} = s_k + v(s_k) dt until the end; a floor keeps the last approach finite.
    s, out = 0.0, [0.0]
    floor = 0.05 * cruise
    while s < arc[-1] and len(out) < 1_000_000:
        s = min(arc[-1], s + max(float(np.interp(s, fine, v_fine)), floor) * dt)
        out.append(s)
    s_k = np.array(out)
    xy = np.stack([np.interp(s_k, arc, path[:, 0]), np.interp(s_k, arc, path[:, 1])], -1)
    states = np.tile(np.asarray(goal.center, dtype=float), (len(s_k), 1))
    states[:, ix], states[:, iy] = xy[:, 0], xy[:, 1]
    tangent_seg = np.arctan2(np.diff(path[:, 1]), np.diff(path[:, 0]))
    which = np.clip(np.searchsorted(arc, s_k, side="right") - 1, 0, len(tangent_seg) - 1)
    heading = tangent_seg[which]
    if h is not None:
        states[:, h] = heading
        if np.isfinite(goal.tolerance[h]):
            states[-1, h] = goal.center[h]
        for a in system.angle_indices:  # trailers: aligned behind the tractor
            if a != h:
                states[:, a] = states[:, h]
    vel = [i for i in range(system.state_dim) if i not in system.config_indices]
    if "point-mass" in system.tags and len(vel) >= 2:
        v = _path_speeds(system, s_k, cruise)
        v[-1] = 0.0
        states[:, vel[0]] = v * np.cos(heading)
        states[:, vel[1]] = v * np.sin(heading)
    states[:, list(system.angle_indices)] = wrap_angle(states[:, list(system.angle_indices)])
    return states


class RecedingHorizonPlan(Plan):
    """A plan that re-optimises over a horizon every control period (subclass it).

    Each period, per world b: the reference index i_b is the point of the reference
    nearest η_b's position among the next ``search`` points from the last one (so the
    plan never goes back along its path); the horizon's reference is points
    i_b, i_b + 1, ..., i_b + N (the last point repeated past the end). The subclass
    solves for world b in :meth:`_solve` and says whether it succeeded.

    Args:
        scenario: the Scenario (its system, goal, reference path).
        horizon: N, intervals of the horizon.
        dt: Δt [s] of an interval.
        reference: "path" (the grid path at the cruise speed, :func:`reference_states`)
            or "goal" (the goal's centre at every stage: regulation).
        speed: the reference's speed [m/s] (default the cruise speed).
        cost: the :class:`HorizonCost` (default the system's).

    Attributes:
        reference: ``(K, n)`` the reference states (the goal alone for "goal").
        name: the plan's registry name.
    """

    name = "receding-horizon"

    def __init__(
        self,
        scenario,
        *,
        horizon: int = 20,
        dt: float = 0.1,
        reference: str = "path",
        speed: float | None = None,
        cost: HorizonCost | None = None,
    ):
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ConfigError(f"horizon={horizon!r} is invalid; choose an integer N >= 1")
        if not (isinstance(dt, int | float) and np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt={dt!r} is invalid; choose an interval Δt > 0 [s]")
        if reference not in REFERENCES:
            raise ConfigError(f"reference={reference!r} is unknown; choose one of {REFERENCES}")
        self.scenario, self.system = scenario, scenario.system
        self.horizon, self.dt = int(horizon), float(dt)
        self.reference_kind = reference
        self.cost = cost if cost is not None else HorizonCost(self.system)
        goal = np.asarray(scenario.goal.center, dtype=float)
        if reference == "goal":
            self.reference = goal[None].copy()
        else:
            self.reference = reference_states(scenario, self.dt, speed=speed)
        ix, iy = self.system.config_indices[:2]
        self._xy = self.reference[:, [ix, iy]]
        self._ixy = [ix, iy]
        # Far enough ahead to skip a stretch the robot cut, never so far that a path
        # that folds back on itself (a bug trap) is taken a lap early.
        self.search = max(2 * self.horizon, 10)
        self.reset(1)

    # ------------------------------------------------------------ Plan protocol

    def reset(self, batch: int = 1) -> None:
        self._progress = np.zeros(batch, dtype=int)
        self._active = np.ones(batch, dtype=bool)
        self._last = [None] * batch  # the subclass's per-world warm start
        self._u = np.tile(_rest(self.system), (batch, 1))
        self._statuses: list[list[str]] = [[] for _ in range(batch)]
        self._fallbacks = np.zeros(batch, dtype=int)

    def set_active(self, active: np.ndarray) -> None:
        self._active = np.asarray(active, dtype=bool).copy()

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        if len(eta) != len(self._progress):
            self.reset(len(eta))
        out = self._u.copy()
        for b in np.flatnonzero(self._active[: len(eta)]):
            refs = self.horizon_reference(b, eta[b])
            u, status, ok = self._solve(b, eta[b], refs, t)
            self._statuses[b].append(status)
            if not ok:
                self._fallbacks[b] += 1
            out[b] = self._u[b] = u
        return out

    def rollout_info(self, i: int) -> dict[str, Any]:
        statuses = self._statuses[i]
        return {
            "solves": len(statuses),
            "fallbacks": int(self._fallbacks[i]),
            "status_counts": dict(sorted(Counter(statuses).items())),
            "statuses": list(statuses),
        }

    # ---------------------------------------------------------------- helpers

    def horizon_reference(self, b: int, x: np.ndarray) -> np.ndarray:
        """The reference ``(N + 1, n)`` of world ``b`` from its estimate ``x`` ``(n,)``;
        advances its progress along the reference."""
        k = len(self.reference)
        lo = int(self._progress[b])
        hi = min(k, lo + self.search + 1)
        d = np.linalg.norm(self._xy[lo:hi] - x[self._ixy], axis=1)
        i = lo + int(np.argmin(d))
        self._progress[b] = i
        idx = np.minimum(np.arange(i, i + self.horizon + 1), k - 1)
        return self.reference[idx]

    @abstractmethod
    def _solve(
        self, b: int, x: np.ndarray, refs: np.ndarray, t: float
    ) -> tuple[np.ndarray, str, bool]:
        """The action ``(m,)`` of world ``b`` from estimate ``x`` toward ``refs``
        ``(N + 1, n)``, the solver's status, and whether it succeeded (else the action
        is the fallback: the previous plan shifted)."""


def _rest(system) -> np.ndarray:
    return np.clip(np.zeros(system.action_dim), system.action_lower, system.action_upper)
