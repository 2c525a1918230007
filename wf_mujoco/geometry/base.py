"""Protocols of the geometry subpackage: obstacles and robot footprints, plus array helpers.

An :class:`Obstacle` is a closed set in the plane that the robot may not touch; it
describes itself as convex polygon pieces and exact discs for the fast collision path.
A :class:`Footprint` is the set of the plane the robot occupies at a configuration
``q``; it describes itself, for a batch of configurations, as convex polygon parts and
disc parts (:class:`FootprintParts`). Lengths are in metres, angles in radians.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import shapely

from wf_mujoco.errors import ConfigError, InvalidStateError

__all__ = ["Footprint", "FootprintParts", "Obstacle"]


class Obstacle(ABC):
    """A closed obstacle region of the plane (touching it counts as collision)."""

    @property
    @abstractmethod
    def shapely(self) -> shapely.Geometry:
        """The region as a shapely geometry (discs approximated by polygons, for drawing)."""

    @property
    @abstractmethod
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box ``(xmin, ymin, xmax, ymax)`` in metres."""

    @property
    @abstractmethod
    def convex_pieces(self) -> tuple[np.ndarray, ...]:
        """Convex polygons ``(V, 2)``, counter-clockwise, whose union is the polygonal region."""

    @property
    @abstractmethod
    def circles(self) -> tuple[tuple[float, float, float], ...]:
        """Exact discs ``(cx, cy, r)`` of the region (empty for polygonal obstacles)."""

    @property
    def vertex_count(self) -> int:
        """Vertices the obstacle holds (one per disc): the size counted against the
        workspace's limit. Subclasses override it when counting is cheaper than the pieces."""
        return sum(len(p) for p in self.convex_pieces) + len(self.circles)


@dataclass(frozen=True, eq=False)
class FootprintParts:
    """A footprint at ``N`` configurations, as convex polygons and discs (world frame).

    Attributes:
        polygons: ``(N, P, V, 2)`` vertices of the ``P`` convex polygon parts, CCW, m.
        normals: ``(N, P, A, 2)`` unit vectors containing every edge-normal direction of
            each polygon part (up to sign), the separating axes the part contributes.
        disc_centres: ``(N, D, 2)`` centres of the ``D`` disc parts, m.
        disc_radii: ``(D,)`` radii of the disc parts, m.
    """

    polygons: np.ndarray
    normals: np.ndarray
    disc_centres: np.ndarray
    disc_radii: np.ndarray


class Footprint(ABC):
    """The region a robot occupies at configuration ``q = (x, y, headings...)``.

    ``(x, y)`` is the reference point (m); heading components are absolute angles (rad).
    """

    @property
    @abstractmethod
    def polygon_count(self) -> int:
        """Number ``P`` of convex polygon parts."""

    @property
    @abstractmethod
    def disc_count(self) -> int:
        """Number ``D`` of disc parts."""

    @abstractmethod
    def check_config_dim(self, dim: int) -> None:
        """Raise :class:`ConfigError` unless ``q`` may have ``dim`` components."""

    @abstractmethod
    def heading_components(self, dim: int) -> tuple[int, ...]:
        """Indices into ``q`` (of ``dim`` components) of the headings that turn the body."""

    @abstractmethod
    def sweep_radii(self, dim: int) -> tuple[float, ...]:
        """Per heading component, a bound (m/rad) on how far any footprint point moves per
        radian of that heading (the Lipschitz constant used by trajectory checking)."""

    @abstractmethod
    def parts(self, q: np.ndarray) -> FootprintParts:
        """The footprint at configurations ``q`` of shape ``(N, c)``."""

    def shapely_at(self, q: np.ndarray) -> shapely.Geometry:
        """The footprint at one configuration ``q`` ``(c,)`` as one shapely geometry."""
        q = as_array(q, "q")
        if q.ndim != 1:
            raise InvalidStateError(f"shapely_at takes one configuration (c,); got {q.shape}")
        self.check_config_dim(q.shape[0])
        parts = self.parts(q[None, :])
        geoms = list(shapely.polygons(parts.polygons[0])) if self.polygon_count else []
        geoms += [
            shapely.Point(c).buffer(r, quad_segs=32)
            for c, r in zip(parts.disc_centres[0], parts.disc_radii, strict=True)
        ]
        return geoms[0] if len(geoms) == 1 else shapely.union_all(geoms)


def as_array(values: object, name: str) -> np.ndarray:
    """``values`` as a float64 array; InvalidStateError if it is not numeric."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidStateError(f"{name} must be a numeric array; got {values!r:.60}") from exc


def as_states(states: object, min_dim: int, name: str = "states") -> np.ndarray:
    """Validate a ``(..., n)`` state array with ``n ≥ min_dim`` and finite entries."""
    arr = as_array(states, name)
    if arr.ndim == 0 or arr.shape[-1] < min_dim:
        raise InvalidStateError(
            f"{name} must have shape (..., n) with n >= {min_dim}; got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr).all(axis=-1)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidStateError(
            f"{name} hold NaN or infinite values in {int(bad.sum())} row(s), first at index "
            f"{first}; check the integrator or filter that produced them"
        )
    return arr


MAX_COORDINATE = 1e6
"""The largest coordinate or length [m] of the geometry: 1,000 km, far beyond any robot's
world, and small enough that the checks' squares and products cannot overflow."""


MAX_GRID_CELLS = 20_000_000
"""The most cells of a planar grid over a workspace (occupancy grids, fast marching): a
few hundred MB per array, whatever the resolution asked."""


def grid_axis_cells(bounds: tuple[float, float, float, float], resolution: float) -> int:
    """Cells of a grid of side ``resolution`` [m] over ``bounds``, or ConfigError if more
    than MAX_GRID_CELLS (checked before anything is allocated)."""
    xmin, ymin, xmax, ymax = bounds
    if not (np.isfinite(resolution) and resolution > 0):
        raise ConfigError(f"resolution must be a finite number > 0 (metres); got {resolution}")
    cells = math.ceil((xmax - xmin) / resolution) * math.ceil((ymax - ymin) / resolution)
    if cells > MAX_GRID_CELLS:
        raise ConfigError(
            f"a grid of {resolution:g} m cells over the workspace has {cells:,} cells, more "
            f"than {MAX_GRID_CELLS:,}; choose a coarser resolution"
        )
    return cells


def check_coordinates(arr: np.ndarray, name: str) -> None:
    """ConfigError naming ``name`` unless every entry of ``arr`` is within ±MAX_COORDINATE."""
    if arr.size and float(np.abs(arr).max()) > MAX_COORDINATE:
        raise ConfigError(
            f"{name} holds {float(np.abs(arr).max()):g} m, beyond the geometry's range of "
            f"±{MAX_COORDINATE:g} m; give coordinates and sizes in metres within it"
        )


def as_point(value: object, name: str) -> tuple[float, float]:
    """A finite 2-vector within ±MAX_COORDINATE as a tuple, or ConfigError naming ``name``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise ConfigError(f"{name} must be two finite numbers (x, y) in metres; got {value!r}")
    check_coordinates(arr, name)
    return float(arr[0]), float(arr[1])


def as_positive(value: object, name: str, *, allow_zero: bool = False) -> float:
    """A finite positive (or non-negative) float within MAX_COORDINATE, or ConfigError."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        v = float("nan")
    ok = np.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        need = "a finite number >= 0" if allow_zero else "a finite number > 0"
        raise ConfigError(f"{name} must be {need} (metres); got {value!r}")
    check_coordinates(np.array([v]), name)
    return v
