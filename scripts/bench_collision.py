"""Benchmark the collision checker: numpy fast path vs the shapely reference path.

A 40 m × 40 m workspace with 20 random polygons (non-convex stars and convex hulls), a
1.0 m × 0.5 m car footprint and N random states (x, y, θ). Prints state checks per
second of both paths, their ratio and the free fraction, then one summary line.

With ``--setup`` it measures instead the checker's set-up (convex decomposition and
compiled scene) on large polygons: wall time and tracemalloc peak (numpy allocations are
traced) per input, then the fast and shapely query rates on that scene in the same run.

    PYTHONPATH=. python scripts/bench_collision.py --n 200000 --seed 0
    PYTHONPATH=. python scripts/bench_collision.py --setup --sizes 1500,5000,20000
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from scipy.spatial import ConvexHull

from wf_mujoco.geometry import Box, CollisionChecker, Polygon, RectangleFootprint, Workspace

SIZE = 40.0


def random_obstacles(rng: np.random.Generator, count: int) -> list[Polygon]:
    """``count`` polygons, half non-convex stars and half convex hulls, 1–3.5 m across."""
    obstacles = []
    for i in range(count):
        centre = rng.uniform(3.0, SIZE - 3.0, size=2)
        if i % 2 == 0:
            k = int(rng.integers(6, 13))
            # Jittered even angles keep every gap below π, so the star stays simple.
            angles = (np.arange(k) + rng.uniform(-0.3, 0.3, size=k)) * (2.0 * np.pi / k)
            radii = rng.uniform(0.6, 3.0, size=k)
            pts = centre + radii[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        else:
            cloud = centre + rng.uniform(-2.0, 2.0, size=(12, 2))
            pts = cloud[ConvexHull(cloud).vertices]
        obstacles.append(Polygon(pts))
    return obstacles


def checks_per_second(fn, states: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(states)
        best = min(best, time.perf_counter() - t0)
    return len(states) / best, out


def ring(n: int, radius: float, centre: float, notch: float | None = None) -> np.ndarray:
    """A regular ``n``-gon ``(n, 2)``; ``notch``: every other vertex at that radius (a star)."""
    angles = np.arange(n) * (2.0 * np.pi / n)
    r = np.full(n, radius)
    if notch is not None:
        r[1::2] = notch
    return centre + r[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])


def setup_cases(sizes: list[int], seed: int) -> list[tuple[str, int, object]]:
    """(name, total vertices, workspace factory): a circle plus 300 small boxes, a convex
    ``n``-gon and a non-convex ``n``-vertex star, for each ``n`` in ``sizes``; 100 m × 100 m.
    A factory builds fresh obstacles, whose convex decompositions are not yet cached."""
    centres = np.random.default_rng(seed).uniform(2.0, 98.0, size=(300, 2))

    def scene(*obstacles) -> Workspace:
        return Workspace((0.0, 0.0, 100.0, 100.0), obstacles)

    cases = []
    for n in sizes:
        cases += [
            (
                f"circle {n} + 300 boxes",
                n + 1200,
                lambda n=n: scene(
                    Polygon(ring(n, 20.0, 50.0)), *(Box(tuple(c), (0.5, 0.5)) for c in centres)
                ),
            ),
            (f"convex {n}-gon", n, lambda n=n: scene(Polygon(ring(n, 40.0, 50.0)))),
            (f"star {n} (non-convex)", n, lambda n=n: scene(Polygon(ring(n, 40.0, 50.0, 36.0)))),
        ]
    return cases


def bench_setup(sizes: list[int], n: int, seed: int) -> None:
    """Set-up wall time (untraced) and tracemalloc peak (a second, traced build) per case,
    then the query rates of both paths on that scene, measured in the same run."""
    rng = np.random.default_rng(seed)
    footprint = RectangleFootprint(1.0, 0.5)
    print(
        f"{'case':28} {'vertices':>9} {'pieces':>7} {'set-up s':>9} {'peak MB':>8} "
        f"{'B/vertex':>8} {'fast/s':>10} {'shapely/s':>10} {'ratio':>6} {'mism':>5}"
    )
    for name, vertices, make in setup_cases(sizes, seed):
        ws = make()
        t0 = time.perf_counter()
        checker = CollisionChecker(ws, footprint, (0, 1, 2))
        elapsed = time.perf_counter() - t0
        ws = make()
        tracemalloc.start()
        CollisionChecker(ws, footprint, (0, 1, 2))
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        states = np.column_stack(
            [rng.uniform(0.0, 100.0, size=(n, 2)), rng.uniform(-np.pi, np.pi, size=n)]
        )
        fast_rate, fast = checks_per_second(checker.is_free, states, 2)
        ref_rate, ref = checks_per_second(checker.is_free_reference, states, 1)
        pieces = getattr(checker._scene, "m", 0)
        print(
            f"{name:28} {vertices:9d} {pieces:7d} {elapsed:9.3f} {peak / 2**20:8.1f} "
            f"{peak / vertices:8.0f} {fast_rate:10,.0f} {ref_rate:10,.0f} "
            f"{fast_rate / ref_rate:6.2f} {int((fast != ref).sum()):5d}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000, help="number of random states")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene and states")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats (best kept)")
    parser.add_argument("--setup", action="store_true", help="measure set-up on big polygons")
    parser.add_argument(
        "--sizes", default="1500,5000,20000", help="polygon vertex counts for --setup"
    )
    args = parser.parse_args()
    if args.setup:
        sizes = [int(v) for v in args.sizes.split(",")]
        bench_setup(sizes, min(args.n, 20_000), args.seed)
        return

    rng = np.random.default_rng(args.seed)
    obstacles = random_obstacles(rng, 20)
    workspace = Workspace((0.0, 0.0, SIZE, SIZE), tuple(obstacles))
    pieces = sum(len(o.convex_pieces) for o in obstacles)
    checker = CollisionChecker(workspace, RectangleFootprint(1.0, 0.5), (0, 1, 2))
    states = np.column_stack(
        [
            rng.uniform(0.0, SIZE, size=(args.n, 2)),
            rng.uniform(-np.pi, np.pi, size=args.n),
        ]
    )

    fast_rate, fast = checks_per_second(checker.is_free, states, args.repeats)
    ref_rate, ref = checks_per_second(checker.is_free_reference, states, args.repeats)
    clear_rate, _ = checks_per_second(checker.clearance, states[: max(1, args.n // 4)], 1)
    mismatches = int((fast != ref).sum())

    print(f"scene: {len(obstacles)} polygons -> {pieces} convex pieces, {args.n} states")
    print(f"fast (numpy)        : {fast_rate:12,.0f} checks/s")
    print(f"reference (shapely) : {ref_rate:12,.0f} checks/s")
    print(f"ratio fast/reference: {fast_rate / ref_rate:12.2f}")
    print(f"clearance (numpy)   : {clear_rate:12,.0f} states/s")
    print(f"fraction free       : {fast.mean():12.4f}  (mismatches vs reference: {mismatches})")
    print(
        f"SUMMARY n={args.n} seed={args.seed} fast={fast_rate:.0f}/s ref={ref_rate:.0f}/s "
        f"ratio={fast_rate / ref_rate:.2f} free={fast.mean():.4f} mismatches={mismatches}"
    )


if __name__ == "__main__":
    main()
