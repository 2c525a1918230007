"""Scenes and checkers shared by the geometry tests (session-scoped, built once)."""

from __future__ import annotations

import numpy as np
import pytest

from wf_mujoco.geometry import (
    Box,
    CollisionChecker,
    Disc,
    DiscFootprint,
    Polygon,
    RectangleChainFootprint,
    RectangleFootprint,
    Workspace,
)

# A non-convex U, a non-convex star, a convex hexagon, a rotated box, two discs.
U_SHAPE = Polygon([(-8, -8), (-3, -8), (-3, -3), (-4, -3), (-4, -7), (-7, -7), (-7, -3), (-8, -3)])
STAR = Polygon(
    [
        (3 + r * np.cos(a), -5 + r * np.sin(a))
        for a, r in zip(np.linspace(0, 2 * np.pi, 10, endpoint=False), [2.5, 1.0] * 5, strict=True)
    ]
)
HEXAGON = Polygon(
    [
        (5 + 1.5 * np.cos(a), 4 + 1.5 * np.sin(a))
        for a in np.linspace(0, 2 * np.pi, 6, endpoint=False)
    ]
)
BOX = Box((-4.0, 4.0), (3.0, 1.0), angle=0.6)
DISCS = (Disc((0.5, 0.0), 1.2), Disc((8.5, -8.5), 2.0))
MIXED = Workspace((-10.0, -10.0, 10.0, 10.0), (U_SHAPE, STAR, HEXAGON, BOX, *DISCS))

FOOTPRINTS = {
    "disc": (DiscFootprint(0.4), (0, 1)),
    "rectangle": (RectangleFootprint(1.0, 0.5, offset=0.3), (0, 1, 2)),
    "rectangle_xy": (RectangleFootprint(0.8, 0.6), (0, 1)),
    "chain2": (
        RectangleChainFootprint((1.2, 1.0), (1.0, 0.8, 0.7), (0.5, 0.45, 0.4), (0.3, -0.1, 0.0)),
        (0, 1, 2, 3, 4),
    ),
}


def random_states(rng: np.random.Generator, n: int, dim: int, margin: float = 1.0) -> np.ndarray:
    """``n`` states ``(n, dim)``: positions over the MIXED bounds grown by ``margin``, then
    headings in (−π, π]."""
    xy = rng.uniform(-10.0 - margin, 10.0 + margin, size=(n, 2))
    return np.column_stack([xy, rng.uniform(-np.pi, np.pi, size=(n, dim - 2))])


@pytest.fixture(scope="session")
def mixed() -> Workspace:
    """A 20 m × 20 m workspace with non-convex and convex polygons, a box and discs."""
    return MIXED


@pytest.fixture(scope="session")
def footprints() -> dict:
    """Footprint name → (footprint, config_indices)."""
    return FOOTPRINTS


@pytest.fixture(scope="session")
def make_states():
    """``make_states(rng, n, dim, margin=1.0)``: see :func:`random_states`."""
    return random_states


@pytest.fixture(scope="session", params=sorted(FOOTPRINTS))
def footprint_case(request: pytest.FixtureRequest) -> tuple[str, CollisionChecker]:
    footprint, cfg = FOOTPRINTS[request.param]
    return request.param, CollisionChecker(MIXED, footprint, cfg)
