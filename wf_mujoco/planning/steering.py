"""Steering between poses: exact shortest paths of the Dubins car (Section II-D).

So far the length of the shortest Dubins path, an oracle for the cost-to-go of
planners and value iteration; sampled paths and Reeds–Shepp curves are still to come.
"""

from __future__ import annotations

import math


def _mod(a: float) -> float:
    return a % (2.0 * math.pi)


def dubins_length(start, end, radius: float) -> float:
    """Length [m] of the shortest Dubins path from pose ``start`` to pose ``end``.

    Poses are (x, y, θ) [m, m, rad]; ``radius`` is the minimum turning radius [m]. The
    least over the six words LSL, RSR, LSR, RSL, RLR, LRL (closed forms after Shkel and
    Lumelsky).
    """
    dx, dy = end[0] - start[0], end[1] - start[1]
    d = math.hypot(dx, dy) / radius
    phi = math.atan2(dy, dx)
    a, b = _mod(start[2] - phi), _mod(end[2] - phi)
    sa, sb, ca, cb, cab = math.sin(a), math.sin(b), math.cos(a), math.cos(b), math.cos(a - b)
    best = math.inf
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)  # LSL
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        best = min(best, _mod(-a + tmp) + math.sqrt(p2) + _mod(b - tmp))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)  # RSR
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        best = min(best, _mod(a - tmp) + math.sqrt(p2) + _mod(-b + tmp))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)  # LSR
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        best = min(best, _mod(-a + tmp) + p + _mod(-b + tmp))
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)  # RSL
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        best = min(best, _mod(a - tmp) + p + _mod(b - tmp))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8  # RLR
    if abs(tmp) <= 1:
        p = _mod(2 * math.pi - math.acos(tmp))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        best = min(best, t + p + _mod(a - b - t + p))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8  # LRL
    if abs(tmp) <= 1:
        p = _mod(2 * math.pi - math.acos(tmp))
        t = _mod(-a - math.atan2(ca - cb, d + sa - sb) + p / 2)
        best = min(best, t + p + _mod(b - a - t + p))
    return best * radius
