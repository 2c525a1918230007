"""A regular grid over X and its multilinear interpolation (eq. (10) in n dimensions).

The cost-to-go of value iteration is stored at the grid points only; its value at any
other state is the multilinear blend of the 2^n corners of the cell holding it, the
n-dimensional form of eq. (10) ``G(x) = α G(s_i) + (1 − α) G(s_{i+1})``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from wf_mujoco.errors import ConfigError

# Cell fractions this close to 0 or 1 are snapped, so that a successor landing on a grid
# point up to rounding (a straight Dubins step, θ unchanged) has one corner, not two.
SNAP = 1e-9


@dataclass(frozen=True)
class Grid:
    """A regular grid over the box [lower, upper] of X, periodic along flagged axes.

    Along a non-periodic axis the ``shape[d]`` points run from ``lower[d]`` to
    ``upper[d]`` inclusive; along a periodic axis (θ) they are
    ``lower[d] + i (upper[d] − lower[d]) / shape[d]`` and ``upper[d]`` is ``lower[d]``
    again. Points are stored in C order (last axis fastest).

    Args:
        lower, upper: ``(n,)`` box corners (state units), finite, lower < upper.
        shape: ``(n,)`` number of points per axis, each ≥ 2.
        periodic: ``(n,)`` bool, True for an angle axis of period upper − lower.
    """

    lower: np.ndarray
    upper: np.ndarray
    shape: tuple[int, ...]
    periodic: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float).reshape(-1)
        upper = np.array(self.upper, dtype=float).reshape(-1)
        n = lower.size
        shape = tuple(int(s) for s in np.broadcast_to(np.asarray(self.shape), (n,)))
        periodic = (
            np.zeros(n, dtype=bool)
            if self.periodic is None
            else np.array(np.broadcast_to(np.asarray(self.periodic, dtype=bool), (n,)))
        )
        if upper.shape != (n,) or not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ConfigError(
                f"Grid: lower {lower} and upper {upper} must be finite arrays of one length n; "
                "pass finite bounds (e.g. workspace bounds for x, y and (-pi, pi) for theta)"
            )
        if not np.all(lower < upper) or min(shape) < 2:
            raise ConfigError(
                f"Grid: need lower < upper and shape >= 2 on every axis, got lower={lower}, "
                f"upper={upper}, shape={shape}; widen the box or add points"
            )
        for name, arr in (("lower", lower), ("upper", upper), ("periodic", periodic)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "shape", shape)

    # ------------------------------------------------------------------ geometry

    @classmethod
    def for_system(
        cls,
        system,
        shape: ArrayLike,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> Grid:
        """A grid over ``system``'s state bounds, or ``lower``/``upper``; angle axes periodic.

        ``None`` entries of ``lower``/``upper`` on an angle axis mean (−π, π].
        """
        lo = np.array(system.state_lower if lower is None else lower, dtype=float)
        hi = np.array(system.state_upper if upper is None else upper, dtype=float)
        periodic = np.zeros(system.state_dim, dtype=bool)
        periodic[list(system.angle_indices)] = True
        for i in system.angle_indices:
            if not np.isfinite(lo[i]):
                lo[i], hi[i] = -np.pi, np.pi
        return cls(lo, hi, tuple(np.broadcast_to(np.asarray(shape), (system.state_dim,))), periodic)

    @property
    def ndim(self) -> int:
        """n, the dimension of X."""
        return len(self.shape)

    @property
    def size(self) -> int:
        """Number of grid points, ∏ shape."""
        return int(np.prod(self.shape))

    @property
    def spacing(self) -> np.ndarray:
        """``(n,)`` distance between neighbouring points along each axis (state units)."""
        cells = np.where(self.periodic, self.shape, np.array(self.shape) - 1)
        return (self.upper - self.lower) / cells

    def axes(self) -> list[np.ndarray]:
        """The 1-D point coordinates of every axis, ``[(shape[0],), ...]``."""
        return [
            self.lower[d] + self.spacing[d] * np.arange(self.shape[d]) for d in range(self.ndim)
        ]

    def points(self) -> np.ndarray:
        """All grid points ``(size, n)`` in C order."""
        mesh = np.meshgrid(*self.axes(), indexing="ij")
        return np.stack([m.reshape(-1) for m in mesh], axis=-1)

    # ------------------------------------------------------------- interpolation

    def locate(self, states: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell of each state: lower corner index ``(N, n)``, fraction ``(N, n)``, inside ``(N,)``.

        Periodic axes are wrapped; states outside the box on another axis are clamped to
        it and flagged ``inside = False``.
        """
        x = np.asarray(states, dtype=float).reshape(-1, self.ndim)
        shape = np.array(self.shape)
        s = (x - self.lower) / self.spacing
        inside = np.ones(x.shape[0], dtype=bool)
        per = self.periodic
        tol = 1e-9
        if np.any(~per):
            sn = s[:, ~per]
            top = shape[~per] - 1
            inside &= np.all((sn >= -tol) & (sn <= top + tol), axis=1)
            s[:, ~per] = np.clip(sn, 0.0, top)
        if np.any(per):
            s[:, per] = np.mod(s[:, per], shape[per])
        i0 = np.floor(s)
        frac = s - i0
        i0 = i0.astype(np.int64)
        # The top face of a non-periodic axis belongs to the last cell (fraction 1).
        top_face = (~per) & (i0 >= shape - 1)
        i0 = np.where(top_face, shape - 2, i0)
        frac = np.where(top_face, 1.0, frac)
        frac = np.where(frac < SNAP, 0.0, np.where(frac > 1.0 - SNAP, 1.0, frac))
        i0 = np.where(per, np.mod(i0, shape), i0)
        return i0, frac, inside

    def interpolation_matrix(self, states: ArrayLike) -> tuple[sp.csr_matrix, np.ndarray]:
        """Multilinear weights of ``states`` ``(N, n)``: csr ``(N, size)`` and inside ``(N,)``.

        Row i holds the (at most 2^n) positive weights of the cell corners of state i,
        summing to 1, so ``W @ G`` is the interpolated G (eq. (10)); zero weights are
        dropped, so an infinite G at a corner matters only where it has weight.
        """
        i0, frac, inside = self.locate(states)
        n_states, n = i0.shape
        shape = np.array(self.shape)
        strides = np.array([int(np.prod(self.shape[d + 1 :])) for d in range(n)], dtype=np.int64)
        hi = np.where(self.periodic, np.mod(i0 + 1, shape), i0 + 1)
        corners = list(itertools.product((0, 1), repeat=n))
        index = np.zeros((n_states, len(corners)), dtype=np.int64)
        weight = np.ones((n_states, len(corners)))
        for c, bits in enumerate(corners):
            for d, bit in enumerate(bits):
                index[:, c] += (hi[:, d] if bit else i0[:, d]) * strides[d]
                weight[:, c] *= frac[:, d] if bit else 1.0 - frac[:, d]
        idx_dtype = np.int32 if self.size < 2**31 - 1 else np.int64
        keep = weight > 0.0
        counts = keep.sum(axis=1)
        indptr = np.zeros(n_states + 1, dtype=idx_dtype)
        np.cumsum(counts, out=indptr[1:])
        matrix = sp.csr_matrix(
            (weight[keep], index[keep].astype(idx_dtype), indptr), shape=(n_states, self.size)
        )
        return matrix, inside

    def interpolate(self, values: np.ndarray, states: ArrayLike) -> np.ndarray:
        """G at ``states`` ``(N, n)`` from grid ``values`` ``(size,)``: ``(N,)``, ∞ outside."""
        matrix, inside = self.interpolation_matrix(states)
        out = matrix @ np.asarray(values, dtype=float)
        out[~inside] = np.inf
        return out
