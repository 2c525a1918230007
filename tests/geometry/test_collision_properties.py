"""Hypothesis properties of collision checking: symmetries and invariances."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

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

# Bounds far away, so that only obstacles matter when the scene is rotated.
FAR = (-1e3, -1e3, 1e3, 1e3)
OBSTACLES = (
    Polygon([(-3, -3), (0, -3), (0, -2), (-2, -2), (-2, 1), (-3, 1)]),  # an L
    Polygon([(1, 1), (3, 0.5), (3.5, 2), (2, 3)]),
    Box((0.0, 3.0), (2.0, 0.5), angle=0.4),
    Disc((2.5, -2.0), 0.8),
)
RECT = RectangleFootprint(1.0, 0.5, offset=0.3)
CHAIN = RectangleChainFootprint((1.0, 0.9), (1.0, 0.8, 0.8), (0.5, 0.4, 0.4), (0.3, 0.0, 0.1))

coord = st.floats(-4.0, 4.0, allow_nan=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False)


def rotated(obstacles, theta: float, pivot: np.ndarray) -> tuple:
    """The obstacles rotated by ``theta`` about ``pivot``."""
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s], [s, c]])

    def turn(p):
        return (np.asarray(p) - pivot) @ rot.T + pivot

    out = []
    for ob in obstacles:
        if isinstance(ob, Polygon):
            out.append(Polygon(turn(ob.vertex_array)))
        elif isinstance(ob, Box):
            out.append(Box(turn(ob.center), ob.size, ob.angle + theta))
        else:
            out.append(Disc(turn(ob.center), ob.radius))
    return tuple(out)


@settings(max_examples=60, deadline=None)
@given(x=coord, y=coord, theta=angle, trailers=st.tuples(angle, angle))
def test_rotating_the_robot_equals_rotating_the_scene_back(x, y, theta, trailers):
    pivot = np.array([x, y])
    scene = Workspace(FAR, OBSTACLES)
    turned = Workspace(FAR, rotated(OBSTACLES, -theta, pivot))
    for fp, q, q0 in (
        (RECT, [x, y, theta], [x, y, 0.0]),
        (CHAIN, [x, y, theta, *trailers], [x, y, 0.0, *(t - theta for t in trailers)]),
    ):
        a = CollisionChecker(scene, fp, range(len(q)))
        b = CollisionChecker(turned, fp, range(len(q)))
        ca, cb = a.clearance(np.array(q)), b.clearance(np.array(q0))
        assume(abs(ca) > 1e-9)
        assert a.is_free(np.array(q)) == b.is_free(np.array(q0)) == (ca > 0)
        assert abs(ca - cb) < 1e-9


@settings(max_examples=60, deadline=None)
@given(x=coord, y=coord, theta=angle, turns=st.integers(-3, 3))
def test_headings_are_angles(x, y, theta, turns):
    checker = CollisionChecker(Workspace(FAR, OBSTACLES), RECT, (0, 1, 2))
    q = np.array([x, y, theta])
    c = checker.clearance(q)
    assume(abs(c) > 1e-9)
    assert checker.is_free(q + np.array([0.0, 0.0, 2.0 * np.pi * turns])) == checker.is_free(q)


@settings(max_examples=60, deadline=None)
@given(x=coord, y=coord, v=st.tuples(*[st.floats(-1e3, 1e3)] * 2), heading=angle)
def test_velocities_and_unused_components_are_ignored(x, y, v, heading):
    """Fig. 4: obstacles in C lifted into X; a disc ignores even its heading."""
    checker = CollisionChecker(Workspace(FAR, OBSTACLES), DiscFootprint(0.5), (0, 1))
    state = np.array([x, y, *v])
    assert checker.is_free(state) == checker.is_free(np.array([x, y, 0.0, 0.0]))
    car = CollisionChecker(Workspace(FAR, OBSTACLES), RECT, (0, 1, 3))
    full = np.array([x, y, v[0], heading, v[1]])
    assert car.is_free(full) == car.is_free(np.array([x, y, 0.0, heading, 0.0]))


@settings(max_examples=40, deadline=None)
@given(x=coord, y=coord, theta=angle)
def test_mirror_symmetric_scene(x, y, theta):
    """A scene symmetric about the y axis gives the same answer for the mirrored state."""
    half = (Polygon([(0.5, 0), (3, 0), (3, 3), (2, 1)]), Disc((1.5, -2.0), 0.7))
    mirror = tuple(
        Polygon(ob.vertex_array * [-1, 1]) if isinstance(ob, Polygon) else Disc((-1.5, -2.0), 0.7)
        for ob in half
    )
    checker = CollisionChecker(Workspace((-5, -5, 5, 5), half + mirror), RECT, (0, 1, 2))
    q, qm = np.array([x, y, theta]), np.array([-x, y, np.pi - theta])
    c = checker.clearance(q)
    assume(abs(c) > 1e-9)
    assert checker.is_free(q) == checker.is_free(qm)
    assert abs(checker.clearance(qm) - c) < 1e-9
