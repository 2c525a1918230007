"""Baseline state-feedback trackers of a reference path: pure pursuit and PD.

They close the loop of eqs. (13)–(14) before the planning issues land: pure pursuit for
the cars (simple, Dubins, Reeds–Shepp, with trailers) and the differential drive, a PD
law for the double integrator and the lander (whose thrusters are on/off). Each follows
a polyline of positions ``(K, 2)`` toward the scenario's goal and is batched over worlds.
"""

from __future__ import annotations

import numpy as np

from wf_mujoco.feedback.base import Plan


class _PathProgress:
    """Per-world progress along a polyline, so that a tracker never jumps backwards."""

    def __init__(self, points: np.ndarray):
        self.points = np.asarray(points, dtype=float)
        seg = np.diff(self.points, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.length = float(self.cum[-1])
        self.s = np.zeros(1)

    def reset(self, batch: int) -> None:
        self.s = np.zeros(batch)

    def project(self, p: np.ndarray, window: float) -> np.ndarray:
        """Arc length of the closest path point to ``p`` ``(B, 2)`` within ``window`` ahead.

        The candidates are the points of the path piece [s, s + window] (s the current
        progress): each segment's parameter is clamped to its part of that piece, so the
        segment under the robot always offers a point (at s itself when ``p`` lies
        behind s). Discarding such a segment instead, as an unclamped projection would,
        leaves only later segments as candidates and moves the progress to the next
        corner ahead whenever ``p`` falls even a little behind s, as every noisy position
        reading does now and then; the progress then skips up to ``window`` in one step.
        """
        a, b = self.points[:-1], self.points[1:]
        d = b - a
        L2 = np.maximum((d * d).sum(-1), 1e-12)
        length = np.maximum(self.seg_len, 1e-12)[None]
        start = self.cum[:-1][None]
        lo, hi = self.s[:, None], self.s[:, None] + window
        # Each segment's share of [lo, hi] as parameters t ∈ [t_lo, t_hi] ⊂ [0, 1].
        t_lo = np.clip((lo - start) / length, 0.0, 1.0)
        t_hi = np.clip((hi - start) / length, 0.0, 1.0)
        overlaps = (self.cum[1:][None] >= lo - 1e-9) & (start <= hi)
        t = ((p[:, None, :] - a[None]) * d[None]).sum(-1) / L2[None]
        t = np.minimum(np.maximum(t, t_lo), t_hi)
        closest = a[None] + t[..., None] * d[None]
        dist = np.linalg.norm(p[:, None, :] - closest, axis=-1)
        dist = np.where(overlaps, dist, np.inf)
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(p))
        found = np.isfinite(dist[rows, k])
        s_new = np.where(found, start[0, k] + t[rows, k] * self.seg_len[k], self.s)
        self.s = np.maximum(self.s, s_new)
        return self.s

    def point_at(self, s: np.ndarray) -> np.ndarray:
        """Points ``(B, 2)`` at arc lengths ``s`` ``(B,)`` (clamped to the path)."""
        s = np.clip(s, 0.0, self.length)
        return np.stack([np.interp(s, self.cum, self.points[:, k]) for k in (0, 1)], -1)

    def tangent_at(self, s: np.ndarray) -> np.ndarray:
        """Unit tangents ``(B, 2)`` at arc lengths ``s``."""
        k = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.seg_len) - 1)
        d = self.points[k + 1] - self.points[k]
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)


class PurePursuit(Plan):
    """Pure pursuit of a path for car-like systems and the differential drive.

    Each period the tracker steers toward the path point ``lookahead`` metres ahead of
    its progress: curvature κ = 2 sin α / ℓ with α the bearing of that point in the body
    frame; cars steer u_φ = atan(L κ), the differential drive turns at ω = v κ. Speed
    is ``speed`` until ``slow_radius`` from the goal, then proportional to the distance,
    and zero inside the goal's position tolerance.

    Args:
        system: a car-like system (``wheelbase``) or the differential drive.
        path: ``(K, 2)`` positions [m], ending at the goal position.
        lookahead: ℓ [m], > 0.
        speed: cruise speed [m/s], within the system's bounds.
        goal_tolerance: distance [m] from the path's end at which to stop.
        max_bearing: the differential drive turns on the spot while the target's bearing
            exceeds this [rad]; cars ignore it.
    """

    name = "pure-pursuit"

    def __init__(
        self,
        system,
        path: np.ndarray,
        *,
        lookahead: float = 1.0,
        speed: float = 0.5,
        slow_radius: float | None = None,
        goal_tolerance: float = 0.1,
        max_bearing: float = np.pi / 4,
    ):
        if lookahead <= 0 or speed <= 0:
            raise ValueError("lookahead and speed must be positive")
        self.system = system
        self.path = _PathProgress(path)
        self.lookahead = float(lookahead)
        self.speed = float(speed)
        self.slow_radius = float(slow_radius if slow_radius is not None else 2 * lookahead)
        self.goal_tolerance = float(goal_tolerance)
        self.max_bearing = float(max_bearing)
        self.reference = None
        self.is_diff_drive = "differential" in system.tags

    def reset(self, batch: int = 1) -> None:
        self.path.reset(batch)

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(eta)
        if len(self.path.s) != len(eta):
            self.path.reset(len(eta))
        p, theta = eta[:, :2], eta[:, self.system.heading_index]
        s = self.path.project(p, window=3.0 * self.lookahead)
        target = self.path.point_at(s + self.lookahead)
        d = target - p
        alpha = np.arctan2(d[:, 1], d[:, 0]) - theta
        dist_target = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        curvature = 2.0 * np.sin(alpha) / np.maximum(dist_target, self.lookahead)
        to_goal = np.linalg.norm(self.path.points[-1] - p, axis=1)
        v = self.speed * np.clip(to_goal / self.slow_radius, 0.0, 1.0)
        v = np.where(to_goal <= self.goal_tolerance, 0.0, np.maximum(v, 0.2 * self.speed))
        if self.is_diff_drive:
            r, b = self.system.wheel_radius, self.system.axle_length
            omega = v * curvature
            # A differential drive can turn on the spot: face the target before driving.
            bearing = np.arctan2(np.sin(alpha), np.cos(alpha))
            spin = np.abs(bearing) > self.max_bearing
            omega = np.where(spin, np.sign(bearing) * 2.0 * self.speed / b, omega)
            v = np.where(spin, 0.0, v)
            u = np.stack([(v - 0.5 * b * omega) / r, (v + 0.5 * b * omega) / r], -1)
            # Scale both wheels together, so the curvature survives the speed limit.
            over = np.max(np.abs(u), axis=1, keepdims=True) / self.system.wheel_speed_max
            return u / np.maximum(over, 1.0)
        steer = np.arctan(self.system.wheelbase * curvature)
        u = np.stack([v, steer], -1)
        return np.clip(u, self.system.action_lower, self.system.action_upper)


class PDTracker(Plan):
    """PD tracking of a path for the double integrator and the lander.

    The desired acceleration is a = k_p (p* − p) + k_d (v* − v), with p* the path point
    ``lookahead`` ahead and v* the path tangent times ``speed`` (zero near the goal).
    The double integrator applies a clipped to its bounds; the lander turns a into
    on/off thrusters: left (pushes +x) or right (−x) when |a_x| exceeds half a thruster's
    acceleration, up when the needed upward thrust m (a_z + g) exceeds half of f_u.

    Args:
        system: the double integrator (dim 2) or the lander.
        path: ``(K, 2)`` positions [m], ending at the goal position.
        kp, kd: gains [1/s², 1/s].
        speed: cruise speed along the path [m/s].
        lookahead: distance [m] of the tracked point ahead of the progress.
    """

    name = "pd"

    def __init__(
        self,
        system,
        path: np.ndarray,
        *,
        kp: float = 1.0,
        kd: float = 1.8,
        speed: float = 0.8,
        lookahead: float = 0.5,
    ):
        self.system = system
        self.path = _PathProgress(path)
        self.kp, self.kd = float(kp), float(kd)
        self.speed, self.lookahead = float(speed), float(lookahead)
        self.is_lander = "thrusters" in system.tags
        self.reference = None

    def reset(self, batch: int = 1) -> None:
        self.path.reset(batch)

    def desired_acceleration(self, eta: np.ndarray) -> np.ndarray:
        """The PD law's acceleration ``(B, 2)`` [m/s²] for states ``(B, 4)``."""
        p, v = eta[:, :2], eta[:, 2:4]
        if len(self.path.s) != len(eta):
            self.path.reset(len(eta))
        s = self.path.project(p, window=4.0 * self.lookahead + 1.0)
        s_target = s + self.lookahead
        target = self.path.point_at(s_target)
        remaining = self.path.length - s
        # Slow down over the last few metres: v* follows a braking profile.
        v_ref = np.minimum(self.speed, np.sqrt(np.maximum(remaining, 0.0) * 0.5))
        v_star = self.path.tangent_at(np.minimum(s_target, self.path.length - 1e-9))
        v_star = v_star * v_ref[:, None]
        return self.kp * (target - p) + self.kd * (v_star - v)

    def action(self, eta: np.ndarray, t: float) -> np.ndarray:
        eta = np.atleast_2d(eta)
        a = self.desired_acceleration(eta)
        if not self.is_lander:
            return np.clip(a, self.system.action_lower, self.system.action_upper)
        sys_ = self.system
        m, g = sys_.mass, sys_.gravity
        left = a[:, 0] > 0.5 * sys_.thrust_left / m
        right = a[:, 0] < -0.5 * sys_.thrust_right / m
        up = m * (a[:, 1] + g) > 0.5 * sys_.thrust_up
        return np.stack([left, right, up], -1).astype(float)
