"""Robot footprints: the region of the plane a robot occupies at configuration ``q``.

``q`` is the slice ``states[..., config_indices]`` chosen by the caller; ``(x, y)`` is the
reference point (m) and headings are absolute angles (rad), measured from the world x
axis. Batched methods take ``q`` of shape ``(N, c)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wf_mujoco.errors import ConfigError
from wf_mujoco.geometry.base import Footprint, FootprintParts, as_positive

__all__ = ["DiscFootprint", "RectangleChainFootprint", "RectangleFootprint"]


def _rectangles(
    centres: np.ndarray, cos: np.ndarray, sin: np.ndarray, half_l: np.ndarray, half_w: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Corners ``(N, P, 4, 2)`` (CCW) and axes ``(N, P, 2, 2)`` of oriented rectangles.

    ``centres`` ``(N, P, 2)``; ``cos``, ``sin`` ``(N, P)``; ``half_l``, ``half_w`` ``(P,)``.
    """
    # Corner k = centre + a_k·hl·u + b_k·hw·v, with u = (cos, sin) and v = (−sin, cos).
    a = np.array([-1.0, 1.0, 1.0, -1.0])[None, :] * half_l[:, None]  # (P, 4)
    b = np.array([-1.0, -1.0, 1.0, 1.0])[None, :] * half_w[:, None]
    c, s = cos[..., None], sin[..., None]
    corners = np.empty((*cos.shape, 4, 2))
    corners[..., 0] = centres[..., 0, None] + a * c - b * s
    corners[..., 1] = centres[..., 1, None] + a * s + b * c
    axes = np.empty((*cos.shape, 2, 2))
    axes[..., 0, 0], axes[..., 0, 1] = cos, sin
    axes[..., 1, 0], axes[..., 1, 1] = -sin, cos
    return corners, axes


def _no_polygons(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.empty((n, 0, 4, 2)), np.empty((n, 0, 2, 2))


@dataclass(frozen=True)
class DiscFootprint(Footprint):
    """A round robot of ``radius`` m centred at ``(x, y)``; headings are ignored.

    ``q`` may have 2 or more components; only the first two are used.
    """

    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", as_positive(self.radius, "DiscFootprint.radius"))

    @property
    def polygon_count(self) -> int:
        return 0

    @property
    def disc_count(self) -> int:
        return 1

    def check_config_dim(self, dim: int) -> None:
        if dim < 2:
            raise ConfigError(
                f"DiscFootprint needs config_indices of length >= 2 (x, y); got {dim}"
            )

    def heading_components(self, dim: int) -> tuple[int, ...]:
        return ()

    def sweep_radii(self, dim: int) -> tuple[float, ...]:
        return ()

    def parts(self, q: np.ndarray) -> FootprintParts:
        polygons, normals = _no_polygons(q.shape[0])
        return FootprintParts(polygons, normals, q[:, None, :2], np.array([self.radius]))


@dataclass(frozen=True)
class RectangleFootprint(Footprint):
    """A rectangle turned by the heading θ, for ``q = (x, y, θ)`` or ``q = (x, y)`` (θ = 0).

    Args:
        length: extent along the heading, m.
        width: extent across the heading, m.
        offset: distance along the heading from the reference point (e.g. the rear
            axle) to the rectangle's centre, m (negative: centre behind it).
    """

    length: float
    width: float
    offset: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", as_positive(self.length, "RectangleFootprint.length"))
        object.__setattr__(self, "width", as_positive(self.width, "RectangleFootprint.width"))
        offset = float(self.offset)
        if not np.isfinite(offset):
            raise ConfigError(f"RectangleFootprint.offset must be finite (m); got {self.offset!r}")
        object.__setattr__(self, "offset", offset)

    @property
    def polygon_count(self) -> int:
        return 1

    @property
    def disc_count(self) -> int:
        return 0

    @property
    def circumscribed_radius(self) -> float:
        """Largest distance from the reference point to a corner, m."""
        return float(np.hypot(abs(self.offset) + 0.5 * self.length, 0.5 * self.width))

    def check_config_dim(self, dim: int) -> None:
        if dim not in (2, 3):
            raise ConfigError(
                "RectangleFootprint needs config_indices of length 3 (x, y, θ) or 2 (x, y; "
                f"θ = 0); got {dim}"
            )

    def heading_components(self, dim: int) -> tuple[int, ...]:
        return (2,) if dim == 3 else ()

    def sweep_radii(self, dim: int) -> tuple[float, ...]:
        return (self.circumscribed_radius,) if dim == 3 else ()

    def parts(self, q: np.ndarray) -> FootprintParts:
        n = q.shape[0]
        if q.shape[1] >= 3:
            cos, sin = np.cos(q[:, 2:3]), np.sin(q[:, 2:3])
        else:
            cos, sin = np.ones((n, 1)), np.zeros((n, 1))
        centres = q[:, None, :2] + self.offset * np.stack([cos, sin], axis=-1)
        corners, axes = _rectangles(
            centres, cos, sin, np.array([0.5 * self.length]), np.array([0.5 * self.width])
        )
        return FootprintParts(corners, axes, np.empty((n, 0, 2)), np.empty(0))


def _float_tuple(values: Sequence[float], name: str, *, allow_zero: bool = False) -> tuple:
    try:
        items = list(values)
    except TypeError:
        raise ConfigError(
            f"{name} must be a sequence of lengths in metres; got {values!r}"
        ) from None
    return tuple(as_positive(v, f"{name}[{i}]", allow_zero=allow_zero) for i, v in enumerate(items))


@dataclass(frozen=True)
class RectangleChainFootprint(Footprint):
    """A car pulling ``k`` trailers, each body a rectangle; ``q = (x, y, θ0, θ1, ..., θk)``.

    Headings are absolute. Body 0's reference point is ``p0 = (x, y)`` and
    ``p_i = p_{i−1} − d_i (cos θ_i, sin θ_i)`` with ``d_i = hitch_lengths[i−1]``. Body ``i``
    is a ``lengths[i]`` × ``widths[i]`` rectangle centred ``offsets[i]`` ahead of ``p_i``
    along ``θ_i``. Bodies may overlap each other (no self-collision is checked).

    Args:
        hitch_lengths: ``k`` distances ``d_1..d_k`` ≥ 0, m.
        lengths: ``k + 1`` body lengths > 0, m.
        widths: ``k + 1`` body widths > 0, m.
        offsets: ``k + 1`` centre offsets (any sign), m; default all zero.
    """

    hitch_lengths: tuple[float, ...]
    lengths: tuple[float, ...]
    widths: tuple[float, ...]
    offsets: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        name = "RectangleChainFootprint"
        hitch = _float_tuple(self.hitch_lengths, f"{name}.hitch_lengths", allow_zero=True)
        lengths = _float_tuple(self.lengths, f"{name}.lengths")
        widths = _float_tuple(self.widths, f"{name}.widths")
        k = len(hitch)
        if len(lengths) != k + 1 or len(widths) != k + 1:
            raise ConfigError(
                f"{name}: {k} hitch_lengths mean {k + 1} bodies; give {k + 1} lengths and "
                f"widths (got {len(lengths)} and {len(widths)})"
            )
        offsets = (0.0,) * (k + 1) if self.offsets is None else tuple(self.offsets)
        off = np.asarray(offsets, dtype=float) if offsets else np.empty(0)
        if off.shape != (k + 1,) or not np.isfinite(off).all():
            raise ConfigError(
                f"{name}.offsets must be {k + 1} finite distances in metres; got {self.offsets!r}"
            )
        object.__setattr__(self, "hitch_lengths", hitch)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "widths", widths)
        object.__setattr__(self, "offsets", tuple(float(o) for o in off))

    @property
    def trailer_count(self) -> int:
        """Number ``k`` of trailers."""
        return len(self.hitch_lengths)

    @property
    def polygon_count(self) -> int:
        return self.trailer_count + 1

    @property
    def disc_count(self) -> int:
        return 0

    def check_config_dim(self, dim: int) -> None:
        need = 3 + self.trailer_count
        if dim != need:
            raise ConfigError(
                f"RectangleChainFootprint with {self.trailer_count} trailers needs "
                f"config_indices of length {need} (x, y, θ0..θ{self.trailer_count}); got {dim}"
            )

    def heading_components(self, dim: int) -> tuple[int, ...]:
        return tuple(range(2, 3 + self.trailer_count))

    def sweep_radii(self, dim: int) -> tuple[float, ...]:
        # Turning θ_i moves p_i and every later body by at most d_i per radian and turns
        # body i about p_i, whose corners are at most r_i away.
        r = [
            float(np.hypot(abs(o) + 0.5 * ln, 0.5 * w))
            for o, ln, w in zip(self.offsets, self.lengths, self.widths, strict=True)
        ]
        d = (0.0, *self.hitch_lengths)
        return tuple(di + ri for di, ri in zip(d, r, strict=True))

    def parts(self, q: np.ndarray) -> FootprintParts:
        theta = q[:, 2 : 3 + self.trailer_count]
        cos, sin = np.cos(theta), np.sin(theta)
        u = np.stack([cos, sin], axis=-1)  # (N, k+1, 2)
        d = np.array((0.0, *self.hitch_lengths))
        refs = q[:, None, :2] - np.cumsum(d[None, :, None] * u, axis=1)
        centres = refs + np.asarray(self.offsets)[None, :, None] * u
        corners, axes = _rectangles(
            centres, cos, sin, 0.5 * np.asarray(self.lengths), 0.5 * np.asarray(self.widths)
        )
        return FootprintParts(corners, axes, np.empty((q.shape[0], 0, 2)), np.empty(0))
