"""Fig. 1, Step 4: feedback that tracks a trajectory — TVLQR and Stanley — as Plans.

:func:`system_trajectory` turns Step 3's path trajectory s(t) into states and actions of
one simplified model (the cars, the car with trailers, the differential drive, the
double integrator and the lander are differentially flat in their position, heading
aside): at every period Δt the arc from s(t_k) to s(t_{k+1}) fixes the action, chosen
so that the model's own step reproduces the reference heading change (cars: speed
Δs/Δt and steering atan(L Δθ/Δs); differential drive: v = Δs/Δt, ω = Δθ/Δt) or its
velocity change (double integrator: u = Δv/Δt; lander: the thrusts of that
acceleration against gravity). The trailers' headings are integrated along the
tractor's reference. A short rest (zero speed, hover for the lander) ends it.

:class:`TVLQR` linearises the discrete model x_{k+1} = F(x_k, u_k) (CasADi Jacobians of
:meth:`System.discrete_casadi`) along such a trajectory and runs the backward Riccati
recursion; its action is u_ref(t) − K(t)(x − x_ref(t)), angle errors wrapped, clipped to
the action bounds. :class:`Stanley` is the front-axle path tracker of the cars.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError
from wf_mujoco.feedback.base import Plan
from wf_mujoco.trajectory.base import Trajectory, resample_uniform

__all__ = [
    "TRACKERS",
    "TVLQR",
    "Stanley",
    "chord_headings",
    "default_weights",
    "path_geometry",
    "system_trajectory",
    "trajectory_plan",
]

#: Tracker names of :func:`trajectory_plan`.
TRACKERS = ("tvlqr", "stanley", "pure-pursuit")
#: Tag of the systems Stanley steers (built-in: simple-car, dubins, reeds-shepp,
#: car-trailers); see :data:`wf_mujoco.systems.base.TAGS`.
STEERED_TAG = "steered"


# ----------------------------------------------------------------- flat lift


def path_geometry(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length ``(K+1,)``, positions ``(K+1, 2)`` and unwrapped headings ``(K+1,)`` [rad]
    of a path trajectory's nodes; headings from a carried angle column 2 if there is one,
    else from the chords P_{i+1} − P_{i−1} at the path's bends (end segments at the ends),
    interpolated in arc length over the nodes on straight stretches."""
    if trajectory.arclength is None:
        raise ConfigError("path_geometry needs a path trajectory (from time_scale)")
    s = trajectory.arclength
    p = trajectory.states[:, :2]
    if trajectory.state_dim > 2 and 2 in trajectory.angle_indices:
        heading = np.unwrap(trajectory.states[:, 2])
    else:
        heading = chord_headings(p)
    return s, p, heading


def chord_headings(points: ArrayLike) -> np.ndarray:
    """Unwrapped headings ``(K,)`` [rad] along a polyline ``(K, 2)``: chord tangents
    P_{i+1} − P_{i−1} at its bends (end segments at the ends), interpolated in arc length
    over the vertices on straight stretches (e.g. nodes inserted by time scaling)."""
    p = np.asarray(points, dtype=float)[:, :2]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    keep = np.r_[True, np.diff(s) > 1e-12]
    if keep.sum() > 2:
        idx = np.flatnonzero(keep)
        d = np.diff(p[idx], axis=0)
        cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
        scale = np.linalg.norm(d[:-1], axis=1) * np.linalg.norm(d[1:], axis=1)
        straight = (np.abs(cross) <= 1e-9 * scale) & ((d[:-1] * d[1:]).sum(1) > 0)
        keep[idx[1:-1][straight]] = False
    ps, ss = p[keep], s[keep]
    if len(ps) == 1:
        return np.zeros(len(p))
    t = np.empty_like(ps)
    t[0], t[-1] = ps[1] - ps[0], ps[-1] - ps[-2]
    t[1:-1] = ps[2:] - ps[:-2]
    return np.interp(s, ss, np.unwrap(np.arctan2(t[:, 1], t[:, 0])))


def _rest_action(system) -> np.ndarray:
    u = np.clip(np.zeros(system.action_dim), system.action_lower, system.action_upper)
    if "thrusters" in system.tags:
        u[2] = min(1.0, system.mass * system.gravity / system.thrust_up)
    return u


def system_trajectory(
    system,
    trajectory: Trajectory,
    dt: float,
    *,
    x0: ArrayLike | None = None,
    rest: float = 1.0,
) -> Trajectory:
    """States and actions of ``system`` following a path trajectory, every ``dt`` s.

    Args:
        system: a planar system tagged "steered" (the cars, car-trailers), "differential"
            (diff-drive) or "point-mass" (double-integrator in 2-D; with "thrusters": the
            lander); see :data:`wf_mujoco.systems.base.TAGS`.
        trajectory: a path trajectory of :func:`~wf_mujoco.trajectory.time_scale`
            (forward along the path).
        dt: Δt [s] between nodes (use the control period).
        x0: ``(n,)`` start state; only its trailer headings are used (default: aligned).
        rest: seconds [s] appended at the final state with the rest action.

    Returns:
        A system Trajectory: ``times (K+1,)`` = k Δt, ``states (K+1, n)``, ``actions (K, m)``.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt={dt!r} is invalid; choose a time step > 0 s")
    name, tags = system.name, system.tags
    lifts = ("steered", "differential", "point-mass")
    if "planar" not in tags or not any(tag in tags for tag in lifts):
        raise ConfigError(
            f"system_trajectory has no flat lift for {name!r} (tags {sorted(tags)}); it needs "
            "the tag 'planar' and one of 'steered', 'differential', 'point-mass' (built-in: "
            "simple-car, dubins, reeds-shepp, car-trailers, diff-drive, lander, the "
            "double-integrator in 2-D)"
        )
    s_nodes, p_nodes, h_nodes = path_geometry(trajectory)
    steps = max(1, math.ceil(trajectory.duration / dt - 1e-9))
    hold = max(1, math.ceil(rest / dt - 1e-9))
    t = dt * np.arange(steps + 1)
    s = trajectory.arclength_at(t)
    v = trajectory.speed_at(t)
    px = np.interp(s, s_nodes, p_nodes[:, 0])
    py = np.interp(s, s_nodes, p_nodes[:, 1])
    th = np.interp(s, s_nodes, h_nodes)
    ds, dth = np.diff(s), np.diff(th)
    n, m = system.state_dim, system.action_dim
    states = np.zeros((steps + 1, n))
    actions = np.zeros((steps, m))
    if "steered" in tags:
        speed = ds / dt
        kappa = np.divide(dth, ds, out=np.zeros_like(ds), where=ds > 1e-12)
        actions[:, 0], actions[:, 1] = speed, np.arctan(system.wheelbase * kappa)
        states[:, 0], states[:, 1], states[:, 2] = px, py, th
        if "trailers" in tags:
            states[:, 3:] = _trailer_headings(system, states, actions, dt, x0)
    elif "differential" in tags:
        vel, omega = ds / dt, dth / dt
        r, b = system.wheel_radius, system.axle_length
        actions[:, 0] = (vel - 0.5 * b * omega) / r
        actions[:, 1] = (vel + 0.5 * b * omega) / r
        states[:, 0], states[:, 1], states[:, 2] = px, py, th
    else:
        vel = v[:, None] * np.stack([np.cos(th), np.sin(th)], -1)
        acc = np.diff(vel, axis=0) / dt
        states[:, :2], states[:, 2:] = np.stack([px, py], -1), vel
        if "thrusters" not in tags:
            actions[:] = acc
        else:
            mass = system.mass
            actions[:, 0] = np.maximum(mass * acc[:, 0], 0.0) / system.thrust_left
            actions[:, 1] = np.maximum(-mass * acc[:, 0], 0.0) / system.thrust_right
            actions[:, 2] = mass * (acc[:, 1] + system.gravity) / system.thrust_up
    actions = np.clip(actions, system.action_lower, system.action_upper)
    final = states[-1].copy()
    if "point-mass" in tags:
        final[2:] = 0.0
    states = np.vstack([states, np.tile(final, (hold, 1))])
    actions = np.vstack([actions, np.tile(_rest_action(system), (hold, 1))])
    times = dt * np.arange(len(states))
    states = system.wrap(states)
    return Trajectory(times, states, actions, tuple(system.angle_indices), system=name)


def _trailer_headings(system, states, actions, dt, x0) -> np.ndarray:
    """Trailer headings ``(K+1, k)`` integrated along the tractor's reference states."""
    x = states[0].copy()
    x[3:] = x[2] if x0 is None else np.asarray(x0, dtype=float)[3:]
    out = [x[3:].copy()]
    for k in range(len(actions)):
        x = system.step(x, actions[k], dt)
        out.append(x[3:].copy())
        x[:3] = states[k + 1, :3]
    return np.unwrap(np.array(out), axis=0)


# ---------------------------------------------------------------------- TVLQR


def default_weights(system) -> tuple[np.ndarray, np.ndarray]:
    """Bryson-rule weights: Q = diag(1/x_s²), R = diag(1/u_s²), with scales x_s = 0.1 m
    for positions, 0.2 rad for angles, 0.5 for the other components (velocities) and
    u_s = the larger magnitude of each action bound."""
    n = system.state_dim
    scale = np.full(n, 0.5)
    scale[list(system.config_indices[:2])] = 0.1
    scale[list(system.angle_indices)] = 0.2
    u_s = np.maximum(np.abs(system.action_lower), np.abs(system.action_upper))
    u_s = np.where(np.isfinite(u_s) & (u_s > 0), u_s, 1.0)
    return np.diag(1.0 / scale**2), np.diag(1.0 / u_s**2)


def _matrix(value, size: int, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim <= 1:
        a = np.diag(np.broadcast_to(a, (size,)))
    if a.shape != (size, size) or not np.isfinite(a).all():
        raise ConfigError(f"{name} must be ({size}, {size}), a ({size},) diagonal or a scalar")
    if not np.allclose(a, a.T):
        raise ConfigError(f"{name} must be symmetric")
    return 0.5 * (a + a.T)


class TVLQR(Plan):
    """Time-varying LQR tracking of a system trajectory (Fig. 1, Step 4).

    On x_{k+1} = F(x_k, u_k), the model's RK4 step over Δt (or its exact step: same
    Jacobians up to the RK4 error), linearised along the reference: A_k = ∂F/∂x,
    B_k = ∂F/∂u at (x_ref_k, u_ref_k). Backward Riccati from P_K = Q_f:
    K_k = (R + B_kᵀ P_{k+1} B_k)⁻¹ B_kᵀ P_{k+1} A_k,
    P_k = Q + A_kᵀ P_{k+1} (A_k − B_k K_k). Action at t in [t_k, t_{k+1}):
    clip(u_ref_k − K_k (x − x_ref(t))) with angle errors wrapped; after the end, the
    last node, action and gain are held.

    Args:
        system: the simplified model.
        trajectory: a system Trajectory (states ``(K+1, n)``, actions ``(K, m)``), e.g.
            from :func:`system_trajectory` or a trajectory optimiser; resampled at ``dt``
            if given or if its steps are not uniform.
        Q, R, Qf: state, action and final weights (matrices, diagonals or scalars);
            default :func:`default_weights`, Qf = Q.
        dt: Δt [s]; default the trajectory's (uniform) step.
        substeps: RK4 substeps of the linearised model (default the system's).

    Attributes:
        gains: ``(K, m, n)`` K_k; ``cost_to_go``: ``(K+1, n, n)`` P_k.
        trajectory: the (uniform) reference; ``reference`` its states.
    """

    name = "tvlqr"

    def __init__(
        self,
        system,
        trajectory: Trajectory,
        Q: ArrayLike | None = None,
        R: ArrayLike | None = None,
        Qf: ArrayLike | None = None,
        *,
        dt: float | None = None,
        substeps: int | None = None,
    ):
        n, m = system.state_dim, system.action_dim
        if trajectory.state_dim != n or trajectory.actions.shape[1] != m:
            raise ConfigError(
                f"TVLQR needs a trajectory of {system.name!r} states (K+1, {n}) and actions "
                f"(K, {m}); got {trajectory.states.shape} and {trajectory.actions.shape}; "
                "lift a path trajectory with system_trajectory first"
            )
        if trajectory.intervals < 1:
            raise ConfigError("TVLQR needs a trajectory with at least one interval")
        steps = trajectory.durations
        uniform = np.allclose(steps, steps[0], rtol=1e-9, atol=1e-12)
        if dt is not None or not uniform:
            dt = float(dt if dt is not None else np.median(steps))
            if not np.allclose(steps, dt, rtol=1e-9, atol=1e-12):
                trajectory = resample_uniform(trajectory, dt)
        self.dt = float(steps[0] if dt is None else dt)
        d_Q, d_R = default_weights(system)
        self.Q = d_Q if Q is None else _matrix(Q, n, "Q")
        self.R = d_R if R is None else _matrix(R, m, "R")
        self.Qf = self.Q if Qf is None else _matrix(Qf, n, "Qf")
        if np.linalg.eigvalsh(self.R).min() <= 0:
            raise ConfigError("R must be positive definite")
        self.system = system
        self.trajectory = trajectory
        self.reference = trajectory.states
        self._ang = list(system.angle_indices)
        a, b = self._linearise(substeps)
        self.A, self.B = a, b
        self.gains, self.cost_to_go = self._riccati(a, b)

    def _linearise(self, substeps: int | None) -> tuple[np.ndarray, np.ndarray]:
        sys_, traj = self.system, self.trajectory
        n, m, k = sys_.state_dim, sys_.action_dim, traj.intervals
        step = sys_.discrete_casadi(self.dt, substeps)
        x, u = ca.SX.sym("x", n), ca.SX.sym("u", m)
        nxt = step(x, u)
        jac = ca.Function("linearised", [x, u], [ca.jacobian(nxt, x), ca.jacobian(nxt, u)])
        a, b = jac.map(k)(traj.states[:-1].T, traj.actions.T)
        a = a.full().reshape(n, k, n).transpose(1, 0, 2)
        b = b.full().reshape(n, k, m).transpose(1, 0, 2)
        return a, b

    def _riccati(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = len(a)
        n, m = a.shape[1], b.shape[2]
        gains = np.zeros((k, m, n))
        cost = np.zeros((k + 1, n, n))
        p = self.Qf
        cost[k] = p
        for i in range(k - 1, -1, -1):
            ai, bi = a[i], b[i]
            bp = bi.T @ p
            gain = np.linalg.solve(self.R + bp @ bi, bp @ ai)
            p = self.Q + ai.T @ p @ (ai - bi @ gain)
            p = 0.5 * (p + p.T)
            gains[i], cost[i] = gain, p
        return gains, cost

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        traj = self.trajectory
        k = math.floor((t - traj.times[0]) / self.dt + 1e-9)
        k = min(max(k, 0), traj.intervals - 1)
        x_ref = traj.state_at(t)
        err = eta - x_ref
        if self._ang:
            err[:, self._ang] = wrap_angle(err[:, self._ang])
        u = traj.actions[k] - err @ self.gains[k].T
        return np.clip(u, self.system.action_lower, self.system.action_upper)


# -------------------------------------------------------------------- Stanley


class Stanley(Plan):
    """Stanley path tracking for the cars: steer the front axle onto the path.

    The reference is the path of the rear-axle midpoint (the state's (x, y)); the front
    axle of a car whose rear axle follows it exactly traces f(s) = p(s) + L (cos θ(s),
    sin θ(s)), θ(s) the path's heading, and that is the curve the front axle tracks (so
    the rear axle does not cut corners by the off-tracking R − √(R² − L²), and on a
    circle the heading error term alone is the exact steering). With the front axle
    p_f = p + L (cos θ, sin θ) projected onto f (progress monotone, searched ``window``
    metres ahead), heading error ψ = wrap(θ_f − θ) (θ_f the tangent of f) and signed
    cross-track error e (> 0 left of f): δ = ψ − atan(k e / (k_s + v)), clipped to
    ±φ_max. Speed: the path trajectory's speed profile at the progress (at least
    ``min_speed``), or ``speed``; zero within ``goal_tolerance`` of the path's end or
    once the progress reaches it.

    Args:
        system: a system tagged "steered" (built-in: simple-car, dubins, reeds-shepp,
            car-trailers: the tractor).
        path: ``(K, 2)`` rear-axle positions [m], or a path Trajectory (its headings and
            speeds are used).
        gain: k [1/s]; softening: k_s [m/s].
        speed: constant cruise speed [m/s] when ``path`` has no speed profile.
        min_speed: floor of the profile's speed [m/s] (so the car never stalls early).
        goal_tolerance: distance [m] to the end at which the car stops.
        window: projection search distance ahead of the progress [m].
    """

    name = "stanley"

    def __init__(
        self,
        system,
        path: ArrayLike | Trajectory,
        *,
        gain: float = 1.5,
        softening: float = 0.5,
        speed: float = 1.0,
        min_speed: float = 0.2,
        goal_tolerance: float = 0.2,
        window: float = 2.0,
    ):
        if STEERED_TAG not in system.tags:
            raise ConfigError(
                f"Stanley steers cars: systems tagged {STEERED_TAG!r} (built-in: simple-car, "
                f"dubins, reeds-shepp, car-trailers); {system.name!r} has tags "
                f"{sorted(system.tags)}"
            )
        if not (gain > 0 and softening > 0 and speed > 0 and window > 0):
            raise ConfigError("gain, softening, speed and window must be > 0")
        self.system = system
        profile = None
        if isinstance(path, Trajectory):
            s_rear, points, heading = path_geometry(path)
            if path.speeds is not None:
                profile = path.speeds
        else:
            points = np.asarray(path, dtype=float)[:, :2]
            s_rear = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
            heading = chord_headings(points)
        keep = np.r_[True, np.diff(s_rear) > 1e-12]
        if keep.sum() < 2:
            raise ConfigError("Stanley needs a path of at least two distinct points")
        points, heading, s_rear = points[keep], heading[keep], s_rear[keep]
        self.goal = points[-1].copy()
        front = points + system.wheelbase * np.stack([np.cos(heading), np.sin(heading)], -1)
        seg = np.diff(front, axis=0)
        self.seg_len = np.maximum(np.linalg.norm(seg, axis=1), 1e-12)
        self.seg_dir = seg / self.seg_len[:, None]
        self.points = front
        self.cum = np.r_[0.0, np.cumsum(self.seg_len)]
        self.profile = None if profile is None else (self.cum, profile[keep])
        self.gain, self.softening = float(gain), float(softening)
        self.speed, self.min_speed = float(speed), float(min_speed)
        self.goal_tolerance, self.window = float(goal_tolerance), float(window)
        self.reference = points  # the rear-axle path (K, 2), for drawing
        self.progress = np.zeros(1)

    def reset(self, batch: int = 1) -> None:
        self.progress = np.zeros(batch)

    def _project(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, d = self.points[:-1], self.seg_dir
        rel = p[:, None, :] - a[None]
        along = np.clip((rel * d[None]).sum(-1), 0.0, self.seg_len[None])
        closest = a[None] + along[..., None] * d[None]
        dist = np.linalg.norm(p[:, None, :] - closest, axis=-1)
        s_all = self.cum[:-1][None] + along
        near = (s_all >= self.progress[:, None] - 0.5) & (
            s_all <= self.progress[:, None] + self.window
        )
        dist = np.where(near, dist, np.inf)
        seg = np.argmin(dist, axis=1)
        rows = np.arange(len(p))
        found = np.isfinite(dist[rows, seg])
        s_new = np.where(found, s_all[rows, seg], self.progress)
        self.progress = np.maximum(self.progress, s_new)
        return seg, closest[rows, seg]

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(np.asarray(eta, dtype=float))
        if len(self.progress) != len(eta):
            self.reset(len(eta))
        sys_ = self.system
        theta = eta[:, sys_.heading_index]
        heading = np.stack([np.cos(theta), np.sin(theta)], -1)
        front = eta[:, :2] + sys_.wheelbase * heading
        seg, closest = self._project(front)
        d = self.seg_dir[seg]
        rel = front - closest
        cross = d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0]
        psi = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - theta)
        if self.profile is not None:
            v = np.maximum(np.interp(self.progress, *self.profile), self.min_speed)
        else:
            v = np.full(len(eta), self.speed)
        to_goal = np.linalg.norm(self.goal - eta[:, :2], axis=1)
        done = (to_goal <= self.goal_tolerance) | (self.progress >= self.cum[-1] - 1e-9)
        v = np.where(done, 0.0, v)
        steer = psi - np.arctan(self.gain * cross / (self.softening + v))
        u = np.stack([v, steer], -1)
        return np.clip(u, sys_.action_lower, sys_.action_upper)


# ----------------------------------------------------------------- one helper


def trajectory_plan(
    system,
    trajectory: Trajectory,
    *,
    tracker: str = "tvlqr",
    dt: float = 0.05,
    x0: ArrayLike | None = None,
    **params,
) -> Plan:
    """A Plan that tracks ``trajectory`` with ``tracker`` (see :data:`TRACKERS`).

    Args:
        system: the simplified model.
        trajectory: a path trajectory (from :func:`~wf_mujoco.trajectory.time_scale`;
            lifted with :func:`system_trajectory` at ``dt`` for TVLQR) or a system
            trajectory (TVLQR only).
        tracker: "tvlqr" (every system), "stanley" or "pure-pursuit" (the cars; pure
            pursuit also the differential drive) along the path's positions.
        dt: Δt [s] of the lift and of TVLQR: the control period.
        x0: start state of the lift (trailer headings).
        params: passed to the tracker (``Q``, ``R``, ``Qf`` for TVLQR; gains, speeds ...).
    """
    if tracker not in TRACKERS:
        raise ConfigError(f"unknown tracker {tracker!r}; choose one of {', '.join(TRACKERS)}")
    is_path = trajectory.speeds is not None
    if tracker == "tvlqr":
        reference = system_trajectory(system, trajectory, dt, x0=x0) if is_path else trajectory
        return TVLQR(system, reference, dt=dt, **params)
    if not is_path:
        raise ConfigError(f"{tracker} follows a path trajectory (from time_scale)")
    if tracker == "stanley":
        plan = Stanley(system, trajectory, **params)
    else:
        from wf_mujoco.feedback.trackers import PurePursuit

        moving = trajectory.speeds[trajectory.speeds > 0]
        speed = float(np.median(moving)) if len(moving) else 0.5
        plan = PurePursuit(system, path_geometry(trajectory)[1], **({"speed": speed} | params))
    plan.reference = trajectory.states
    return plan
