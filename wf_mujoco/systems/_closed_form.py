"""Closed-form motion under a constant action: unicycle arcs, constant-acceleration parabolas."""

from __future__ import annotations

import numpy as np


def unicycle_step(
    x: np.ndarray, y: np.ndarray, theta: np.ndarray, v: np.ndarray, omega: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact pose after holding speed ``v`` (m/s) and turn rate ``omega`` (rad/s) for ``dt`` s.

    The path is a circular arc, or a line segment when ``omega = 0``. The displacement is
    the chord of the arc, ``v dt · sin(Δ/2) / (Δ/2)`` along the mid-arc heading
    ``θ + Δ/2`` (Δ = ω dt), which needs no division by ω. Arrays broadcast.
    """
    turn = omega * dt
    # np.sinc(t) = sin(πt) / (πt), well defined (and warning-free) at t = 0.
    chord = v * dt * np.sinc(turn / (2.0 * np.pi))
    mid = theta + 0.5 * turn
    return x + chord * np.cos(mid), y + chord * np.sin(mid), theta + turn


def parabola_step(x: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
    """Exact step of ``q̈ = a`` for constant ``a``: ``(q + v dt + ½ a dt², v + a dt)``.

    ``x`` ``(..., 2d)`` holds positions then velocities; ``accel`` ``(..., d)``.
    """
    d = accel.shape[-1]
    q, v = x[..., :d], x[..., d:]
    q, v, accel = np.broadcast_arrays(q, v, accel)
    return np.concatenate([q + v * dt + 0.5 * accel * dt * dt, v + accel * dt], axis=-1)
