"""Benchmark the collision checker: numpy fast path vs the shapely reference path.

A 40 m × 40 m workspace with 20 random polygons (non-convex stars and convex hulls), a
1.0 m × 0.5 m car footprint and N random states (x, y, θ). Prints state checks per
second of both paths, their ratio and the free fraction, then one summary line.

    PYTHONPATH=. python scripts/bench_collision.py --n 200000 --seed 0
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import ConvexHull

from wf_mujoco.geometry import CollisionChecker, Polygon, RectangleFootprint, Workspace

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000, help="number of random states")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene and states")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats (best kept)")
    args = parser.parse_args()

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
