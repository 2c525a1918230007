"""Set-up of the collision checker on big polygons: memory linear in the vertices, bounded
input, and the same answers as shapely.

Memory is measured with tracemalloc (numpy's allocations are traced), never time.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from wf_mujoco import cli
from wf_mujoco.errors import MAX_TEXT_BYTES, ConfigError
from wf_mujoco.geometry import (
    MAX_VERTICES,
    Box,
    CollisionChecker,
    Disc,
    DiscFootprint,
    Polygon,
    RectangleFootprint,
    Workspace,
    shapes,
)
from wf_mujoco.geometry.shapes import MAX_PIECE_VERTICES, split_convex

# Bytes per obstacle vertex, plus a constant, that a set-up may allocate at its peak.
BYTES_PER_VERTEX = 2048
BYTES_CONSTANT = 2**20


def ring(n: int, radius: float, centre: float = 50.0, inner: float | None = None) -> np.ndarray:
    """A regular ``n``-gon ``(n, 2)``; with ``inner`` every other vertex there (a star)."""
    angles = np.arange(n) * (2.0 * np.pi / n)
    r = np.full(n, radius)
    if inner is not None:
        r[1::2] = inner
    return centre + r[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])


def boxes(count: int = 300) -> list[Box]:
    """``count`` 0.5 m boxes on a 5 m grid over the 100 m square."""
    i = np.arange(count)
    return [Box((2.5 + 5.0 * (k % 20), 2.5 + 5.0 * (k // 20)), (0.5, 0.5)) for k in i]


CASES = {
    "circle1500+300boxes": (lambda: (Polygon(ring(1500, 20.0)), *boxes()), 1500 + 4 * 300),
    "convex5000": (lambda: (Polygon(ring(5000, 40.0)),), 5000),
    "convex20000": (lambda: (Polygon(ring(20000, 40.0)),), 20000),
    "star5000": (lambda: (Polygon(ring(5000, 40.0, inner=36.0)),), 5000),
    "star20000": (lambda: (Polygon(ring(20000, 40.0, inner=36.0)),), 20000),
}


def traced_peak(fn) -> tuple[object, int]:
    """``fn()`` and the peak bytes tracemalloc saw while it ran."""
    import tracemalloc

    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        out = fn()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("name", sorted(CASES))
def test_setup_memory_is_linear_in_the_vertices(name):
    make, vertices = CASES[name]
    ws = Workspace((0.0, 0.0, 100.0, 100.0), make())  # fresh: no cached decomposition
    checker, peak = traced_peak(
        lambda: CollisionChecker(ws, RectangleFootprint(1.0, 0.5), (0, 1, 2))
    )
    assert peak < BYTES_PER_VERTEX * vertices + BYTES_CONSTANT, f"{peak:,} B for {vertices}"
    assert checker._scene.m >= 1


def _near_boundary_states(rng: np.random.Generator, n: int, r_lo: float, r_hi: float):
    """States ``(n, 3)`` whose positions lie in the annulus r_lo..r_hi about (50, 50)."""
    a = rng.uniform(-np.pi, np.pi, n)
    r = rng.uniform(r_lo, r_hi, n)
    xy = 50.0 + r[:, None] * np.column_stack([np.cos(a), np.sin(a)])
    return np.column_stack([xy, rng.uniform(-np.pi, np.pi, n)])


@pytest.mark.parametrize("name", sorted(CASES))
def test_big_polygons_agree_with_shapely(name):
    make, _ = CASES[name]
    ws = Workspace((0.0, 0.0, 100.0, 100.0), make())
    rng = np.random.default_rng(11)
    outer = 20.0 if name.startswith("circle") else 40.0
    x = np.concatenate(
        [
            _near_boundary_states(rng, 3000, outer - 5.0, outer + 1.0),
            np.column_stack([rng.uniform(0, 100, (1000, 2)), rng.uniform(-np.pi, np.pi, 1000)]),
        ]
    )
    for footprint, cfg in ((RectangleFootprint(1.0, 0.5), (0, 1, 2)), (DiscFootprint(0.3), (0, 1))):
        checker = CollisionChecker(ws, footprint, cfg)
        free = checker.is_free(x)
        np.testing.assert_array_equal(free, checker.is_free_reference(x))
        assert 0.05 < free.mean() < 0.95  # both outcomes are exercised
        np.testing.assert_array_equal(checker.clearance(x) > 0.0, free)


def test_free_clearance_near_a_fine_circle_is_the_distance():
    ws = Workspace((0.0, 0.0, 100.0, 100.0), (Polygon(ring(20000, 20.0)),))
    checker = CollisionChecker(ws, DiscFootprint(0.5), (0, 1))
    rng = np.random.default_rng(3)
    x = _near_boundary_states(rng, 500, 21.0, 25.0)[:, :2]
    expected = shapely.distance(ws.obstacles[0].shapely, shapely.points(x)) - 0.5
    np.testing.assert_allclose(checker.clearance(x), expected, atol=1e-9)


@pytest.mark.parametrize("n", [17, 31, 46, 1500])
def test_split_convex_tiles_the_ring(n):
    v = ring(n, 3.0, 0.0)
    pieces = split_convex(v)
    assert all(3 <= len(p) <= MAX_PIECE_VERTICES for p in pieces)
    assert sum(len(p) for p in pieces) < 1.2 * n + 10  # linear output
    for p in pieces:
        e = np.roll(p, -1, axis=0) - p
        turns = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        assert (turns >= -1e-12).all()
    shapes_ = [shapely.Polygon(p) for p in pieces]
    whole = shapely.Polygon(v)
    assert sum(s.area for s in shapes_) == pytest.approx(whole.area, rel=1e-12)
    assert shapely.union_all(shapes_).symmetric_difference(whole).area < 1e-9


def test_non_convex_pieces_are_bounded_and_tile():
    poly = Polygon(ring(2000, 10.0, 0.0, inner=9.0))
    pieces = poly.convex_pieces
    assert max(len(p) for p in pieces) <= MAX_PIECE_VERTICES
    shapes_ = [shapely.Polygon(p) for p in pieces]
    assert sum(s.area for s in shapes_) == pytest.approx(poly.shapely.area, rel=1e-9)


def test_a_polygon_over_the_vertex_limit_is_one_clear_error():
    v = ring(MAX_VERTICES + 1, 10.0)
    with pytest.raises(ConfigError, match=r"200,001 vertices, more than the limit of 200,000"):
        Polygon(v)


def test_a_workspace_over_the_vertex_limit_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(shapes, "MAX_VERTICES", 10)
    obstacles = (Box((2.0, 2.0), (1.0, 1.0)), Box((5.0, 5.0), (1.0, 1.0)), Disc((8, 8), 0.5))
    with pytest.raises(
        ConfigError, match=r"obstacles \(4, a disc counting 1\) hold 12 vertices"
    ) as err:
        Workspace((0, 0, 10, 10), (*obstacles, Polygon(ring(3, 1.0, 5.0))))
    assert "\n" not in str(err.value) and "limit of 10" in str(err.value)
    Workspace((0, 0, 10, 10), obstacles[:2])  # 8 vertices: within the limit


def test_scenarios_show_of_a_fine_circle_and_300_boxes_is_bounded(tmp_path, capsys):
    circle = ", ".join(f"[{x:.6f}, {y:.6f}]" for x, y in ring(1500, 20.0))
    lines = [
        'name = "fine-circle"',
        "[system]",
        'name = "double-integrator"',
        "dim = 2",
        "[robot]",
        'shape = "disc"',
        "radius = 0.3",
        "[workspace]",
        "bounds = [0.0, 0.0, 100.0, 100.0]",
        "[[obstacles]]",
        'kind = "polygon"',
        f"vertices = [{circle}]",
    ]
    for b in boxes():
        lines += ["[[obstacles]]", 'kind = "box"', f"center = [{b.center[0]}, {b.center[1]}]"]
        lines += ["size = [0.5, 0.5]"]
    lines += ["[start]", "state = [1.0, 1.0, 0.0, 0.0]"]
    lines += ["[goal]", "center = [99.0, 99.0, 0.0, 0.0]", "tolerance = [0.5, 0.5, 0.5, 0.5]"]
    path = tmp_path / "fine-circle.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    # A first run loads the modules and registries `show` imports; each run parses the
    # file and builds its obstacles and checker afresh.
    assert cli.main(["scenarios", "show", str(path)]) == 0
    capsys.readouterr()
    status, peak = traced_peak(lambda: cli.main(["scenarios", "show", str(path)]))
    assert status == 0, capsys.readouterr().err
    assert "fine-circle" in capsys.readouterr().out
    # read_text_file's read buffer of MAX_TEXT_BYTES is traced (though never touched);
    # the rest, set-up included, is about 1 MB, where the padded set-up took 10.8 GB.
    assert peak < MAX_TEXT_BYTES + 16 * 2**20, f"{peak:,} B"


def test_scenarios_show_of_a_polygon_over_the_limit_is_one_line(tmp_path, capsys):
    """The CLI's one line, on a file generated here (over 2 MB: not kept in the repo)."""
    zigzag = ", ".join(f"[{i}, {1 + i % 2}]" for i in range(MAX_VERTICES + 1))
    text = f"""name = "too-many-vertices"
[system]
name = "double-integrator"
dim = 2
[robot]
shape = "disc"
radius = 0.3
[workspace]
bounds = [-1.0, -10.0, {MAX_VERTICES + 2}.0, 10.0]
[[obstacles]]
kind = "polygon"
vertices = [{zigzag}, [{MAX_VERTICES}, -5], [0, -5]]
[start]
state = [0.0, 8.0, 0.0, 0.0]
[goal]
center = [5.0, 8.0, 0.0, 0.0]
tolerance = [0.5, 0.5, 0.5, 0.5]
"""
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    assert cli.main(["scenarios", "show", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert "Polygon.vertices holds 200,003 vertices, more than the limit of 200,000" in err
