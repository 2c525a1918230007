"""Steering: closed-form solutions of the two-point BVP (Fig. 8) for cars and the double integrator.

Two families of exact connections:

- **Cars** (eq. (2), Section II-A): shortest paths of bounded curvature between poses
  (x, y, θ) [m, m, rad]; the Dubins car (forward only, six words) and the Reeds–Shepp
  car (forward and reverse, 48 words). :func:`dubins` and :func:`reeds_shepp` return a
  :class:`SteeringPath`; :func:`dubins_distance` and :func:`reeds_shepp_distance` are
  the same lengths batched over arrays of poses, for nearest-neighbour search.
- **The double integrator** q̈ = u, |u_i| ≤ a (eq. (3), Fig. 6): time-optimal
  bang-bang per axis (:func:`bang_bang`), fixed-time profiles (:func:`bang_bang_fixed_time`)
  and n-D profiles whose axes arrive together (:func:`bang_bang_synchronised`).

Reeds–Shepp conventions: a segment is a kind ('L', 'S', 'R': steering left, straight,
right) and a signed arclength (negative = reverse). The 48 words come from nine formula
families of Reeds & Shepp (1990, eqs. 8.1–8.11), each applied to the goal transformed by
the timeflip (x, y, φ) → (−x, y, −φ), the reflection (x, y, φ) → (x, −y, −φ) and, for
the asymmetric families, the backwards map (x cos φ + y sin φ, x sin φ − y cos φ, φ).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wf_mujoco.angles import wrap_angle
from wf_mujoco.errors import ConfigError, InfeasibleProblemError, InvalidStateError

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
# Slack (normalised units) on the sign of a segment length: a formula that returns
# -1e-14 for a length that is really 0 still gives a valid (and optimal) word.
_SIGN_TOL = 1e-10
_CURVATURE = {"L": 1.0, "S": 0.0, "R": -1.0}


# ----------------------------------------------------------------------- validation


def _check_radius(radius: Any) -> float:
    if (
        isinstance(radius, bool)
        or not isinstance(radius, Real)
        or not math.isfinite(radius)
        or radius <= 0
    ):
        raise ConfigError(f"radius={radius!r} is invalid; choose a finite turning radius > 0 (m)")
    return float(radius)


def _check_poses(q: ArrayLike, what: str) -> np.ndarray:
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidStateError(f"{what} must be a float array of poses (x, y, θ); {exc}") from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise InvalidStateError(f"{what} must have shape (..., 3) = (x, y, θ), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidStateError(f"{what} holds NaN or inf; poses must be finite")
    return arr


def _check_real(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise InvalidStateError(f"{what}={value!r} is invalid; it must be a finite number")
    return float(value)


def _check_positive(value: Any, what: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ConfigError(f"{what}={value!r} is invalid; choose a finite {what} > 0 ({unit})")
    if value <= 0:
        raise ConfigError(f"{what}={value!r} is invalid; choose a finite {what} > 0 ({unit})")
    return float(value)


# -------------------------------------------------------------------- pose algebra


def _mod2pi(a: np.ndarray) -> np.ndarray:
    """Angles to [0, 2π); values within 1e-12 below 2π become 0 (a full loop is never shorter)."""
    m = np.mod(a, TWO_PI)
    return np.where(m > TWO_PI - 1e-12, 0.0, m)


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.asarray(wrap_angle(a), dtype=float)


def _local(q0: np.ndarray, q1: np.ndarray, radius: float) -> tuple[np.ndarray, ...]:
    """Goal in the start frame, in units of ``radius``: flat x, y, φ ``(N,)`` and the shape."""
    shape = np.broadcast_shapes(q0.shape[:-1], q1.shape[:-1])
    q0 = np.broadcast_to(q0, (*shape, 3)).reshape(-1, 3)
    q1 = np.broadcast_to(q1, (*shape, 3)).reshape(-1, 3)
    dx, dy = q1[:, 0] - q0[:, 0], q1[:, 1] - q0[:, 1]
    c, s = np.cos(q0[:, 2]), np.sin(q0[:, 2])
    x, y = (c * dx + s * dy) / radius, (c * dy - s * dx) / radius
    return x, y, _wrap(q1[:, 2] - q0[:, 2]), shape


def _polar(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.hypot(x, y), np.arctan2(y, x)


def _advance(pose: np.ndarray, curvature: float, length: np.ndarray) -> np.ndarray:
    """Poses ``(..., 3)`` after a signed arclength ``length`` [m] at ``curvature`` [1/m].

    The displacement is the chord ``ℓ sin(Δ/2)/(Δ/2)`` along the mid-arc heading
    (Δ = κ ℓ), which holds for lines (Δ = 0) without a special case.
    """
    turn = curvature * length
    chord = length * np.sinc(turn / TWO_PI)
    mid = pose[..., 2] + 0.5 * turn
    return np.stack(
        [
            pose[..., 0] + chord * np.cos(mid),
            pose[..., 1] + chord * np.sin(mid),
            pose[..., 2] + turn,
        ],
        axis=-1,
    )


# ---------------------------------------------------------------- the steering path


@dataclass(frozen=True)
class SteeringPath:
    """A path of the simple car: arcs of radius ``radius`` and line segments.

    Attributes:
        start, goal: poses (x, y, θ) [m, m, rad] the path connects.
        radius: turning radius r [m] of every arc.
        segments: ``((kind, length), ...)``, kind in {'L', 'S', 'R'}, signed arclength [m]
            (negative = reverse).
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    radius: float
    segments: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        _check_radius(self.radius)
        _check_poses(self.start, "start")
        _check_poses(self.goal, "goal")
        if not self.segments:
            raise ConfigError("a SteeringPath needs at least one segment")
        for kind, length in self.segments:
            if kind not in _CURVATURE or not math.isfinite(length):
                raise ConfigError(
                    f"segment ({kind!r}, {length!r}) is invalid; use kind 'L', 'S' or 'R' "
                    "and a finite signed length (m)"
                )

    @property
    def word(self) -> str:
        """The word, e.g. ``"L+S+R-"``: kinds with the sign of each length."""
        return "".join(f"{k}{'-' if math.copysign(1.0, s) < 0 else '+'}" for k, s in self.segments)

    @property
    def length(self) -> float:
        """Arclength [m]: the sum of the absolute segment lengths."""
        return float(sum(abs(s) for _, s in self.segments))

    @functools.cached_property
    def _knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Arclength at each segment start ``(k+1,)`` and unwrapped poses ``(k+1, 3)``."""
        poses = [np.asarray(self.start, dtype=float)]
        for kind, s in self.segments:
            poses.append(_advance(poses[-1], _CURVATURE[kind] / self.radius, np.float64(s)))
        bounds = np.concatenate([[0.0], np.cumsum([abs(s) for _, s in self.segments])])
        return bounds, np.array(poses)

    @property
    def end(self) -> np.ndarray:
        """The pose ``(3,)`` the segments reach (equal to ``goal`` up to rounding)."""
        end = self._knots[1][-1].copy()
        end[2] = _wrap(end[2])
        return end

    def state_at(self, s: ArrayLike) -> np.ndarray:
        """Poses ``(..., 3)`` at arclengths ``s`` ``(...)`` [m], clipped to [0, length]."""
        bounds, poses = self._knots
        s = np.clip(np.asarray(s, dtype=float), 0.0, bounds[-1])
        i = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(self.segments) - 1)
        lengths = np.array([seg for _, seg in self.segments])
        curv = np.array([_CURVATURE[k] for k, _ in self.segments]) / self.radius
        out = _advance(poses[i], curv[i], np.copysign(s - bounds[i], lengths[i]))
        out[..., 2] = _wrap(out[..., 2])
        return out

    def sample(self, step: float) -> np.ndarray:
        """Poses ``(K, 3)`` every ≤ ``step`` m of arclength, both endpoints included, K ≥ 2."""
        step = _check_positive(step, "step", "m")
        count = max(2, math.ceil(self.length / step - 1e-12) + 1)
        return self.state_at(np.linspace(0.0, self.length, count))

    def actions(self, system: Any, speed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Piecewise-constant actions that drive a car-like ``system`` along the path.

        ``system`` carries the tag ``"steered"`` (so it has ``wheelbase``, ``phi_max``,
        ``speed_min``, ``speed_max``) and actions u = (u_s, u_φ) (simple-car, dubins,
        reeds-shepp; car-trailers: its tractor). Arcs use the steering angle
        atan(L / r), which needs r ≥ the system's turning radius. Forward segments run at
        ``speed`` (default ``speed_max``), reverse ones at −``speed`` (default ``speed_min``).
        Zero-length segments are dropped. Returns actions ``(K, 2)`` [m/s, rad] and
        durations ``(K,)`` [s]; ``system.step`` over them reproduces :meth:`state_at`.
        """
        if "steered" not in getattr(system, "tags", ()) or system.action_dim != 2:
            raise ConfigError(
                f"{getattr(system, 'name', system)!r} is not a car-like system; use a system "
                "tagged 'steered' with actions (u_s, u_φ), e.g. 'simple-car', 'dubins', "
                "'reeds-shepp'"
            )
        steer = math.atan(system.wheelbase / self.radius)
        if steer > system.phi_max * (1.0 + 1e-12):
            raise ConfigError(
                f"radius={self.radius!r} m is below the turning radius "
                f"{system.wheelbase / math.tan(system.phi_max)!r} m of {system.name!r}; "
                "steer with a radius at least that large"
            )
        forward, reverse = system.speed_max, system.speed_min
        if speed is not None:
            speed = _check_positive(speed, "speed", "m/s")
            forward, reverse = speed, -speed
        actions, durations = [], []
        for kind, s in self.segments:
            if s == 0.0:
                continue
            u_s = forward if s > 0 else reverse
            if (s > 0 and not 0 < u_s <= system.speed_max) or (
                s < 0 and not system.speed_min <= u_s < 0
            ):
                raise ConfigError(
                    f"segment {kind}{'+' if s > 0 else '-'} needs speed {u_s!r} m/s, outside "
                    f"[{system.speed_min!r}, {system.speed_max!r}] of {system.name!r}; "
                    "use a Dubins path for a forward-only car or pass a smaller speed"
                )
            actions.append((u_s, _CURVATURE[kind] * steer))
            durations.append(abs(s) / abs(u_s))
        return np.array(actions, dtype=float).reshape(-1, 2), np.array(durations, dtype=float)


# --------------------------------------------------------------------- Dubins words
# Each family maps the local goal (x, y, φ) (start at the origin, heading 0, r = 1) to
# segment lengths and a validity mask. Centres of the unit turning circles: left
# (x − sin φ, y + cos φ), right (x + sin φ, y − cos φ); the start's left centre is (0, 1).

Family = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[list[np.ndarray], np.ndarray]]


def _dubins_lsl(x, y, phi):
    u, theta = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    t = _mod2pi(theta)
    return [t, u, _mod2pi(phi - t)], np.ones_like(x, dtype=bool)


def _dubins_lsr(x, y, phi):
    rho, theta = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    u = np.sqrt(np.maximum(rho * rho - 4.0, 0.0))
    t = _mod2pi(theta + np.arctan2(2.0, u))
    return [t, u, _mod2pi(t - phi)], rho >= 2.0


def _dubins_lrl(long: bool) -> Family:
    # Centre to centre is 4 sin(u/2) at heading t − u/2; both roots u are valid paths.
    def family(x, y, phi):
        rho, theta = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
        u = 2.0 * np.arcsin(np.minimum(rho / 4.0, 1.0))
        if long:
            u = TWO_PI - u
        t = _mod2pi(theta + 0.5 * u)
        return [t, u, _mod2pi(phi - t + u)], rho <= 4.0

    return family


_DUBINS = (
    ("LSL", _dubins_lsl),
    ("LSR", _dubins_lsr),
    ("LRL", _dubins_lrl(True)),
    ("LRL", _dubins_lrl(False)),
)


def _swap(kinds: str) -> str:
    return kinds.translate(str.maketrans("LR", "RL"))


def _dubins_candidates(x, y, phi) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
    """Kinds, lengths ``(3, N)`` and validity ``(N,)`` of the six words (eight formulas)."""
    for kinds, family in _DUBINS:
        for reflect in (False, True):
            lengths, valid = family(x, -y, -phi) if reflect else family(x, y, phi)
            yield (_swap(kinds) if reflect else kinds), np.stack(lengths), valid


# --------------------------------------------------------------- Reeds–Shepp words
# Signed lengths in the paper's base form; t, u, v ≥ 0 unless noted.


def _rs_lsl(x, y, phi):  # 8.1  L+ S+ L+
    u, t = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    v = _wrap(phi - t)
    return [t, u, v], (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)


def _rs_lsr(x, y, phi):  # 8.2  L+ S+ R+
    rho, theta = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    u = np.sqrt(np.maximum(rho * rho - 4.0, 0.0))
    t = _wrap(theta + np.arctan2(2.0, u))
    v = _wrap(t - phi)
    return [t, u, v], (rho >= 2.0) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)


def _rs_lrl(x, y, phi):  # 8.3/8.4  L+ R- L±  (C|C|C and C|CC)
    rho, theta = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    u = 2.0 * np.arcsin(np.minimum(rho / 4.0, 1.0))
    t = _wrap(theta - 0.5 * u + math.pi)
    v = _wrap(phi - t - u)
    return [t, -u, v], (rho <= 4.0) & (t >= -_SIGN_TOL)


def _rs_lrlr_cusp_mid(x, y, phi):  # 8.7  L+ R+ L- R-  (CCu|CuC), v ≤ 0
    rho, theta = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    u = np.arccos(np.minimum((2.0 + rho) / 4.0, 1.0))
    t = _wrap(theta + HALF_PI + u)
    v = _wrap(t - 2.0 * u - phi)
    return [t, u, -u, v], (rho <= 2.0) & (t >= -_SIGN_TOL) & (v <= _SIGN_TOL)


def _rs_lrlr_cusps_out(x, y, phi):  # 8.8  L+ R- L- R+  (C|CuCu|C), u ≤ π/2
    rho, theta = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    cos_u = (20.0 - rho * rho) / 16.0
    u = np.arccos(np.clip(cos_u, 0.0, 1.0))
    t = _wrap(theta - np.arctan2(2.0 * cos_u - 4.0, -2.0 * np.sin(u)))
    v = _wrap(t - phi)
    ok = (cos_u >= 0.0) & (cos_u <= 1.0) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    return [t, -u, -u, v], ok


def _rs_lrsl(x, y, phi):  # 8.9  L+ R-(π/2) S- L-
    rho, theta = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    u = np.sqrt(np.maximum(rho * rho - 4.0, 0.0)) - 2.0
    t = _wrap(theta - np.arctan2(-2.0 - u, -2.0))
    v = _wrap(t + HALF_PI - phi)
    ok = (rho >= 2.0) & (u >= -_SIGN_TOL) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    return [t, np.full_like(t, -HALF_PI), -u, -v], ok


def _rs_lrsr(x, y, phi):  # 8.10  L+ R-(π/2) S- R-
    rho, theta = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    u = rho - 2.0
    t = _wrap(theta + HALF_PI)
    v = _wrap(phi - t - HALF_PI)
    ok = (u >= -_SIGN_TOL) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    return [t, np.full_like(t, -HALF_PI), -u, -v], ok


def _rs_lrslr(x, y, phi):  # 8.11  L+ R-(π/2) S- L-(π/2) R+
    rho, theta = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    u = np.sqrt(np.maximum(rho * rho - 4.0, 0.0)) - 4.0
    t = _wrap(theta - np.arctan2(-4.0 - u, -2.0))
    v = _wrap(t - phi)
    ok = (rho >= 2.0) & (u >= -_SIGN_TOL) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    quarter = np.full_like(t, -HALF_PI)
    return [t, quarter, -u, quarter, v], ok


# (kinds, family, whether the backwards map gives new words)
_REEDS_SHEPP: tuple[tuple[str, Family, bool], ...] = (
    ("LSL", _rs_lsl, False),
    ("LSR", _rs_lsr, False),
    ("LRL", _rs_lrl, True),
    ("LRLR", _rs_lrlr_cusp_mid, False),
    ("LRLR", _rs_lrlr_cusps_out, False),
    ("LRSL", _rs_lrsl, True),
    ("LRSR", _rs_lrsr, True),
    ("LRSLR", _rs_lrslr, False),
)


def _rs_candidates(x, y, phi) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
    """Kinds, signed lengths ``(k, N)`` and validity ``(N,)`` of the 48 words (44 formulas)."""
    c, s = np.cos(phi), np.sin(phi)
    backwards = (x * c + y * s, x * s - y * c, phi)
    for kinds, family, has_backwards in _REEDS_SHEPP:
        for back in (False, True) if has_backwards else (False,):
            bx, by, bphi = backwards if back else (x, y, phi)
            for flip in (False, True):
                for reflect in (False, True):
                    fx = -bx if flip else bx
                    fy = -by if reflect else by
                    fphi = -bphi if flip != reflect else bphi
                    lengths, valid = family(fx, fy, fphi)
                    word = _swap(kinds) if reflect else kinds
                    arr = -np.stack(lengths) if flip else np.stack(lengths)
                    if back:
                        word, arr = word[::-1], arr[::-1]
                    yield word, arr, valid


# ------------------------------------------------------------------ public: cars


def _shortest(candidates: Iterator[tuple[str, np.ndarray, np.ndarray]]) -> np.ndarray:
    best = None
    for _, lengths, valid in candidates:
        total = np.where(valid, np.abs(lengths).sum(axis=0), np.inf)
        best = total if best is None else np.minimum(best, total)
    return best


def _best_path(q0, q1, radius: float, candidates) -> SteeringPath:
    radius = _check_radius(radius)
    q0 = _check_poses(q0, "start").reshape(-1)
    q1 = _check_poses(q1, "goal").reshape(-1)
    if q0.shape != (3,) or q1.shape != (3,):
        raise InvalidStateError("start and goal must each be one pose (x, y, θ) of shape (3,)")
    x, y, phi, _ = _local(q0, q1, radius)
    best, best_total = None, math.inf
    for kinds, lengths, valid in candidates(x, y, phi):
        total = float(np.abs(lengths[:, 0]).sum())
        if valid[0] and total < best_total:
            best, best_total = (kinds, lengths[:, 0]), total
    if best is None:
        raise InfeasibleProblemError(f"no path found from {tuple(q0)} to {tuple(q1)}")
    # Formulas leave rounding-sized arcs (1e-16) where a segment vanishes; drop their size.
    lengths = np.where(np.abs(best[1]) < 1e-12, np.copysign(0.0, best[1]), best[1])
    segments = tuple((k, float(s) * radius) for k, s in zip(best[0], lengths, strict=True))
    start = (float(q0[0]), float(q0[1]), float(_wrap(q0[2])))
    goal = (float(q1[0]), float(q1[1]), float(_wrap(q1[2])))
    return SteeringPath(start, goal, radius, segments)


def dubins(q0: ArrayLike, q1: ArrayLike, radius: float) -> SteeringPath:
    """Shortest forward path of curvature ≤ 1/``radius`` from pose ``q0`` to ``q1``.

    Poses (x, y, θ) [m, m, rad]; ``radius`` [m] > 0. The least of the six words LSL, RSR,
    LSR, RSL, RLR, LRL (Dubins 1957), every segment ≤ 2π r.
    """
    return _best_path(q0, q1, radius, _dubins_candidates)


def reeds_shepp(q0: ArrayLike, q1: ArrayLike, radius: float) -> SteeringPath:
    """Shortest forward-and-reverse path of curvature ≤ 1/``radius`` from ``q0`` to ``q1``.

    Poses (x, y, θ) [m, m, rad]; ``radius`` [m] > 0. The least of the 48 Reeds–Shepp
    words (Reeds & Shepp 1990).
    """
    return _best_path(q0, q1, radius, _rs_candidates)


def _distance(q0s, q1s, radius, candidates) -> np.ndarray:
    radius = _check_radius(radius)
    x, y, phi, shape = _local(_check_poses(q0s, "q0s"), _check_poses(q1s, "q1s"), radius)
    return (_shortest(candidates(x, y, phi)) * radius).reshape(shape)


def dubins_distance(q0s: ArrayLike, q1s: ArrayLike, radius: float) -> np.ndarray:
    """Dubins path lengths [m] from poses ``q0s`` ``(..., 3)`` to ``q1s`` ``(..., 3)``.

    Leading axes broadcast (``(N, 3)`` with ``(3,)`` gives ``(N,)``); equal to
    ``dubins(q0, q1, radius).length`` pair by pair. Not symmetric.
    """
    return _distance(q0s, q1s, radius, _dubins_candidates)


def reeds_shepp_distance(q0s: ArrayLike, q1s: ArrayLike, radius: float) -> np.ndarray:
    """Reeds–Shepp path lengths [m] between poses ``(..., 3)``, leading axes broadcast.

    Equal to ``reeds_shepp(q0, q1, radius).length`` pair by pair; symmetric.
    """
    return _distance(q0s, q1s, radius, _rs_candidates)


def dubins_length(start: ArrayLike, end: ArrayLike, radius: float) -> float:
    """Length [m] of the shortest Dubins path from pose ``start`` to pose ``end``."""
    return float(dubins_distance(start, end, radius))


# ------------------------------------------------------- double integrator, one axis


def _min_time(dx, v0, v1, a):
    """Minimum time [s] from (0, v0) to (dx, v1) under |q̈| ≤ a; also σ, t1, t2 (arrays).

    σ = +1 accelerates for t1, then brakes for t2 (σ = −1 the reverse), with switch speed
    σ sqrt(σ a dx + (v0² + v1²)/2). σ = +1 is feasible iff dx is at least the distance of
    the single bang from v0 to v1, (v0 + v1)|v1 − v0| / 2a, σ = −1 iff at most; when dx
    equals it both are, and the single bang (the shorter) is taken.
    """
    excess = 2.0 * a * dx - (v0 + v1) * np.abs(v1 - v0)
    half_sq = 0.5 * (v0 * v0 + v1 * v1)

    def profile(sigma: float):
        vs = sigma * np.sqrt(np.maximum(sigma * a * dx + half_sq, 0.0))
        t1 = np.maximum(sigma * (vs - v0) / a, 0.0)
        t2 = np.maximum(sigma * (vs - v1) / a, 0.0)
        return np.where(sigma * excess >= 0.0, t1 + t2, np.inf), t1, t2

    (up, t1_up, t2_up), (down, t1_down, t2_down) = profile(1.0), profile(-1.0)
    pick = up <= down
    return (
        np.where(pick, up, down),
        np.where(pick, 1.0, -1.0),
        np.where(pick, t1_up, t1_down),
        np.where(pick, t2_up, t2_down),
    )


def _blocked(dx, v0, v1, a, t_min, sigma):
    """The blocked interval (lo, hi) [s] above ``t_min``; (t_min, t_min) when there is none.

    The fixed-time problem at T is feasible iff dx lies between the positions reached by
    the two full-bang profiles of duration T, i.e. iff g₊(T) ≥ 0 and g₋(T) ≥ 0 with
    g±(T) = aT²/4 ± S T/2 − (v1 − v0)²/4a ∓ dx, S = v0 + v1. With Q = 2(v0² + v1²), g₊ < 0
    only between the roots (−S ± sqrt(Q + 4a dx))/a and g₋ between (S ± sqrt(Q − 4a dx))/a.
    t_min is the larger root of g₊ (σ = +1) or g₋ (σ = −1); the other's root interval,
    where it lies above t_min, is blocked.
    """
    s, q = v0 + v1, 2.0 * (v0 * v0 + v1 * v1)
    # The other parabola: g₋ when σ = +1, g₊ when σ = −1.
    disc = q - 4.0 * a * dx * sigma
    root = np.sqrt(np.maximum(disc, 0.0))
    lo, hi = (sigma * s - root) / a, (sigma * s + root) / a
    has = (disc > 0.0) & (hi > t_min)
    return np.where(has, np.maximum(lo, t_min), t_min), np.where(has, hi, t_min)


def _fixed_time_phases(dx: float, v0: float, v1: float, a: float, duration: float):
    """Bang (to v_c), coast (at v_c), bang (to v1) of total ``duration``, or None if infeasible.

    The position reached, P(v_c) = v_c T − [(v_c − v0)|v_c − v0| + (v_c − v1)|v_c − v1|]/2a,
    increases with v_c on [(v0 + v1 − aT)/2, (v0 + v1 + aT)/2] (dP/dv_c is the coast
    time), so the v_c that reaches dx is unique, piecewise quadratic or linear.
    """
    scale = 1.0 + abs(dx) + (abs(v0) + abs(v1) + a * duration) * duration
    lo_v, hi_v = 0.5 * (v0 + v1 - a * duration), 0.5 * (v0 + v1 + a * duration)
    m1, m2 = min(v0, v1), max(v0, v1)
    if m2 - m1 > a * duration + 1e-12 * scale:
        return None
    m1, m2 = max(m1, lo_v), min(m2, hi_v)

    def pos(v: float) -> float:
        return v * duration - ((v - v0) * abs(v - v0) + (v - v1) * abs(v - v1)) / (2.0 * a)

    p_lo, p1, p2, p_hi = pos(lo_v), pos(m1), pos(m2), pos(hi_v)
    if dx < p_lo - 1e-10 * scale or dx > p_hi + 1e-10 * scale:
        return None
    if dx >= p2:
        vc = min(max(hi_v - math.sqrt(max(a * (p_hi - dx), 0.0)), m2), hi_v)
    elif dx <= p1:
        vc = max(min(lo_v + math.sqrt(max(a * (dx - p_lo), 0.0)), m1), lo_v)
    else:
        vc = m1 + (dx - p1) * (m2 - m1) / (p2 - p1)
    t1, t3 = abs(vc - v0) / a, abs(v1 - vc) / a
    coast = max(duration - t1 - t3, 0.0)
    return ((math.copysign(a, vc - v0), t1), (0.0, coast), (math.copysign(a, v1 - vc), t3))


@dataclass(frozen=True)
class BangBang:
    """A 1-D acceleration profile bang–coast–bang from (x0, v0) to (x1, v1), |u| ≤ a_max.

    Attributes:
        x0, v0, x1, v1: start and goal position [m] and velocity [m/s].
        a_max: acceleration bound [m/s²].
        phases: three (acceleration [m/s²], duration [s]) pairs; the time-optimal profile
            has no coast (middle duration 0).
    """

    x0: float
    v0: float
    x1: float
    v1: float
    a_max: float
    phases: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        for name in ("x0", "v0", "x1", "v1"):
            _check_real(getattr(self, name), name)
        _check_positive(self.a_max, "a_max", "m/s²")
        if len(self.phases) != 3:
            raise ConfigError("a BangBang has exactly three phases (bang, coast, bang)")
        for acc, dt in self.phases:
            if not (abs(acc) <= self.a_max * (1.0 + 1e-12) and dt >= 0 and math.isfinite(dt)):
                raise ConfigError(
                    f"phase ({acc!r}, {dt!r}) is invalid; need |acceleration| <= a_max and "
                    "a finite duration >= 0 (s)"
                )

    @property
    def duration(self) -> float:
        """Total time T [s]."""
        return float(sum(dt for _, dt in self.phases))

    @property
    def switch_time(self) -> float:
        """Time [s] of the first switch (end of the first bang)."""
        return float(self.phases[0][1])

    @property
    def coast_time(self) -> float:
        """Duration [s] of the coast at constant velocity (0 for the time-optimal profile)."""
        return float(self.phases[1][1])

    @functools.cached_property
    def _knots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        times, states = [0.0], [(self.x0, self.v0)]
        for acc, dt in self.phases:
            q, v = states[-1]
            states.append((q + v * dt + 0.5 * acc * dt * dt, v + acc * dt))
            times.append(times[-1] + dt)
        return np.array(times), np.array(states), np.array([acc for acc, _ in self.phases])

    def state_at(self, t: ArrayLike) -> np.ndarray:
        """States (q, v) ``(..., 2)`` at times ``t`` ``(...)`` [s], clipped to [0, duration]."""
        times, states, accs = self._knots
        t = np.clip(np.asarray(t, dtype=float), 0.0, times[-1])
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, 2)
        dt, acc = t - times[i], accs[i]
        q, v = states[i, 0], states[i, 1]
        return np.stack([q + v * dt + 0.5 * acc * dt * dt, v + acc * dt], axis=-1)

    def actions(self) -> tuple[np.ndarray, np.ndarray]:
        """Actions ``(K, 1)`` [m/s²] and durations ``(K,)`` [s] for a 1-D double integrator."""
        kept = [(acc, dt) for acc, dt in self.phases if dt > 0]
        acts = np.array([acc for acc, _ in kept], dtype=float).reshape(-1, 1)
        return acts, np.array([dt for _, dt in kept], dtype=float)


def _axis_inputs(x0, v0, x1, v1, a_max) -> tuple[float, float, float, float, float]:
    return (
        _check_real(x0, "x0"),
        _check_real(v0, "v0"),
        _check_real(x1, "x1"),
        _check_real(v1, "v1"),
        _check_positive(a_max, "a_max", "m/s²"),
    )


def bang_bang(x0: float, v0: float, x1: float, v1: float, a_max: float) -> BangBang:
    """Time-optimal profile of q̈ = u, |u| ≤ ``a_max`` from (x0, v0) to (x1, v1).

    Closed form: one switch, at :attr:`BangBang.switch_time`; e.g. rest to rest over d
    takes 2 sqrt(d / a). Positions [m], velocities [m/s], ``a_max`` [m/s²].
    """
    x0, v0, x1, v1, a = _axis_inputs(x0, v0, x1, v1, a_max)
    _, sigma, t1, t2 = _min_time(np.float64(x1 - x0), v0, v1, a)
    phases = ((float(sigma) * a, float(t1)), (0.0, 0.0), (-float(sigma) * a, float(t2)))
    return BangBang(x0, v0, x1, v1, a, phases)


def bang_bang_fixed_time(
    x0: float, v0: float, x1: float, v1: float, a_max: float, duration: float
) -> BangBang:
    """A bang–coast–bang profile from (x0, v0) to (x1, v1) taking exactly ``duration`` s.

    Both bangs use the full ``a_max`` (each with its own sign). Raises
    InfeasibleProblemError when ``duration`` is below the minimum time or inside the
    blocked interval (see :func:`bang_bang_synchronised`).
    """
    x0, v0, x1, v1, a = _axis_inputs(x0, v0, x1, v1, a_max)
    duration = _check_real(duration, "duration")
    phases = _fixed_time_phases(x1 - x0, v0, v1, a, duration) if duration >= 0 else None
    if phases is None:
        raise InfeasibleProblemError(
            f"no profile from ({x0}, {v0}) to ({x1}, {v1}) takes exactly {duration} s "
            f"under |u| <= {a}; choose a duration the axis can meet (see bang_bang_window)"
        )
    return BangBang(x0, v0, x1, v1, a, phases)


def bang_bang_window(
    x0: float, v0: float, x1: float, v1: float, a_max: float
) -> tuple[float, float, float]:
    """Feasible durations of the fixed-time problem: [t_min, lo] ∪ [hi, ∞) [s].

    Returns (t_min, lo, hi); lo = hi = t_min when no interval is blocked.
    """
    x0, v0, x1, v1, a = _axis_inputs(x0, v0, x1, v1, a_max)
    t_min, sigma, _, _ = _min_time(np.float64(x1 - x0), v0, v1, a)
    lo, hi = _blocked(np.float64(x1 - x0), v0, v1, a, t_min, sigma)
    return float(t_min), float(lo), float(hi)


def double_integrator_min_time(x: ArrayLike, v: ArrayLike, a_max: float = 1.0) -> np.ndarray:
    """Minimum time [s] from (x, v) to the origin at rest under |q̈| ≤ ``a_max``, elementwise.

    Above the switching curve x = −v|v|/2a it is (v + 2 sqrt(a x + v²/2)) / a.
    """
    x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    return _min_time(-x, v, np.zeros_like(v), _check_positive(a_max, "a_max", "m/s²"))[0]


# ------------------------------------------------------- double integrator, n axes


def _synchronised_time(dx, v0, v1, a):
    """Least common duration ``(...)`` [s] feasible for every axis of ``(..., n)`` arrays."""
    t_min, sigma, _, _ = _min_time(dx, v0, v1, a)
    lo, hi = _blocked(dx, v0, v1, a, t_min, sigma)
    start = t_min.max(axis=-1, keepdims=True)
    # The answer is the common lower bound or the right end of some blocked interval.
    cand = np.concatenate([start, np.where(hi > start, hi, np.inf)], axis=-1)
    tol = 1e-12 * (1.0 + cand[..., :, None])
    inside = (lo[..., None, :] + tol < cand[..., :, None]) & (
        cand[..., :, None] < hi[..., None, :] - tol
    )
    return np.where(inside.any(axis=-1), np.inf, cand).min(axis=-1)


def bang_bang_time(
    p0: ArrayLike,
    v0: ArrayLike,
    p1: ArrayLike,
    v1: ArrayLike,
    a_max: ArrayLike,
    *,
    blocked_intervals: bool = True,
) -> np.ndarray:
    """Time [s] for all axes of q̈ = u, |u_i| ≤ a_i, to reach (p1, v1) from (p0, v0) together.

    Arrays ``(..., n)`` broadcast, ``a_max`` scalar or ``(n,)``; result ``(...)``. With
    ``blocked_intervals`` it is :func:`bang_bang_synchronised`'s duration, else the lower
    bound max_i T_i (the per-axis minimum times).
    """
    p0, v0, p1, v1 = (np.asarray(z, dtype=float) for z in (p0, v0, p1, v1))
    a = np.asarray(a_max, dtype=float)
    if not (np.all(np.isfinite(a)) and np.all(a > 0)):
        raise ConfigError(f"a_max={a_max!r} is invalid; choose finite accelerations > 0 (m/s²)")
    dx = p1 - p0
    if blocked_intervals:
        return _synchronised_time(*np.broadcast_arrays(dx, v0, v1, a))
    return _min_time(*np.broadcast_arrays(dx, v0, v1, a))[0].max(axis=-1)


@dataclass(frozen=True)
class SynchronisedBangBang:
    """An n-D double-integrator profile whose axes all arrive at ``duration``.

    Attributes:
        axes: one :class:`BangBang` per axis, each of duration ``duration``.
        duration: the common arrival time T [s].
        lower_bound: max over axes of the per-axis minimum time [s]; T > lower_bound when
            T had to leave a blocked interval.
    """

    axes: tuple[BangBang, ...]
    duration: float
    lower_bound: float

    def __post_init__(self) -> None:
        if not self.axes:
            raise ConfigError("a SynchronisedBangBang needs at least one axis")
        for i, axis in enumerate(self.axes):
            if abs(axis.duration - self.duration) > 1e-9 * (1.0 + self.duration):
                raise ConfigError(
                    f"axis {i} lasts {axis.duration} s, not the common duration {self.duration} s"
                )

    @property
    def dim(self) -> int:
        """Number of axes n."""
        return len(self.axes)

    def state_at(self, t: ArrayLike) -> np.ndarray:
        """States ``(..., 2n)`` (positions, then velocities) at times ``t`` ``(...)`` [s]."""
        per_axis = [axis.state_at(t) for axis in self.axes]
        return np.concatenate(
            [
                np.stack([s[..., 0] for s in per_axis], -1),
                np.stack([s[..., 1] for s in per_axis], -1),
            ],
            axis=-1,
        )

    def actions(self) -> tuple[np.ndarray, np.ndarray]:
        """Actions ``(K, n)`` [m/s²] and durations ``(K,)`` [s] for ``double-integrator(dim=n)``.

        The pieces are the union of all axes' switch times.
        """
        cuts = {0.0, self.duration}
        for axis in self.axes:
            times = axis._knots[0]
            cuts.update(float(c) for c in times[1:-1] if 0.0 < c < self.duration)
        edges = np.array(sorted(cuts))
        durations = np.diff(edges)
        keep = durations > 0
        mids = 0.5 * (edges[:-1] + edges[1:])[keep]
        acts = []
        for axis in self.axes:
            times, _, accs = axis._knots
            acts.append(accs[np.clip(np.searchsorted(times, mids, side="right") - 1, 0, 2)])
        return np.stack(acts, axis=-1).reshape(-1, self.dim), durations[keep]


def bang_bang_synchronised(
    p0: ArrayLike, v0: ArrayLike, p1: ArrayLike, v1: ArrayLike, a_max: ArrayLike
) -> SynchronisedBangBang:
    """Least-time profile of q̈ = u, |u_i| ≤ a_i, in which every axis arrives at once.

    ``p0, v0, p1, v1`` ``(n,)`` [m, m/s]; ``a_max`` scalar or ``(n,)`` [m/s²]. T starts at
    the largest per-axis minimum time; every other axis then solves the fixed-time problem
    with a bang–coast–bang profile at its full a_i (always solvable where the problem is
    feasible). The fixed-time problem of one axis is infeasible on a *blocked interval*
    of durations when v0 and v1 point the same way (an axis too fast to stop and come
    back in time); if T falls inside one, T is raised to the interval's right end and
    checked again, so T is the least common feasible duration.
    """
    arrays = [np.atleast_1d(np.asarray(z, dtype=float)) for z in (p0, v0, p1, v1)]
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1 or arrays[0].ndim != 1:
        raise InvalidStateError(f"p0, v0, p1, v1 must share one shape (n,), got {sorted(shapes)}")
    if not all(np.all(np.isfinite(z)) for z in arrays):
        raise InvalidStateError("p0, v0, p1, v1 must be finite")
    p0, v0, p1, v1 = arrays
    n = p0.shape[0]
    a = np.asarray(a_max, dtype=float)
    if a.shape not in ((), (n,)) or not (np.all(np.isfinite(a)) and np.all(a > 0)):
        raise ConfigError(f"a_max={a_max!r} is invalid; choose finite accelerations > 0 (m/s²)")
    a, dx = np.broadcast_to(a, (n,)), p1 - p0
    lower = float(_min_time(dx, v0, v1, a)[0].max())
    duration = float(_synchronised_time(dx, v0, v1, a))
    axes = []
    for i in range(n):
        phases = _fixed_time_phases(float(dx[i]), float(v0[i]), float(v1[i]), float(a[i]), duration)
        if phases is None:  # only reachable through rounding at an interval's end
            raise InfeasibleProblemError(f"axis {i} cannot meet the common duration {duration} s")
        axes.append(
            BangBang(float(p0[i]), float(v0[i]), float(p1[i]), float(v1[i]), float(a[i]), phases)
        )
    return SynchronisedBangBang(tuple(axes), duration, lower)
