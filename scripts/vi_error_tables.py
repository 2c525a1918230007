"""Value iteration against its oracles as the grid is refined (Section III-B).

Prints two tables:

- the 1-D double integrator (q̈ = u, |u| ≤ 1, to the origin): under the strict rule
  (``reach_threshold=1``, ∞ as soon as a corner is ∞) and the default reach rule, the
  share of grid points wrongly ∞ (G* = ∞ where T* is finite, i.e. the bang-bang path
  stays in the grid: |q + v|v|/2| ≤ 2), of the interior ones (path 0.5 inside the
  grid) and wrongly finite, and the error of G* against the analytic bang-bang minimum
  time T*(q, v) away from the switching curve (∞ if any such point is wrongly ∞: no
  point is masked out for being ∞);
- the Dubins car (L = 1 m, φmax = 0.6): G* from four starts against the exact shortest
  Dubins length into the goal box (the least over its poses) and to its centre pose.

    python scripts/vi_error_tables.py [--json] [--sizes 21 41 81 161] [--dubins 31 61]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time

import numpy as np

from wf_mujoco import systems
from wf_mujoco.feedback.value_iteration import Grid, value_iteration
from wf_mujoco.planning.steering import dubins_length


class Box:
    """A goal region [lo, hi] in X."""

    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def contains(self, x):
        return np.all((x >= self.lo) & (x <= self.hi), axis=1)


def path_extent(q, v):
    """Largest |q| and |v| along the bang-bang path from (q, v) to the origin."""
    s = q + v * np.abs(v) / 2.0
    qq, vv = np.where(s > 0, q, -q), np.where(s > 0, v, -v)
    q_max = np.maximum(np.abs(qq), np.where(vv > 0, qq + vv * vv / 2.0, qq))
    v_max = np.maximum(np.abs(vv), np.sqrt(np.maximum(qq + vv * vv / 2.0, 0.0)))
    return q_max, v_max


def min_time_double_integrator(q, v):
    """Bang-bang minimum time to (0, 0) for q̈ = u, |u| ≤ 1."""
    s = q + v * np.abs(v) / 2.0
    above = v + 2.0 * np.sqrt(np.maximum(q + v * v / 2.0, 0.0))
    below = -v + 2.0 * np.sqrt(np.maximum(-q + v * v / 2.0, 0.0))
    return np.where(s > 0, above, below)


RULES = {"strict": 1.0, "reach": 0.5}
"""The ∞ rules compared: ``reach_threshold`` of value_iteration."""


def double_integrator_rows(sizes):
    system = systems.make("double-integrator", dim=1)
    rows = []
    for n in sizes:
        grid = Grid([-2.0, -2.0], [2.0, 2.0], (n, n))
        h = grid.spacing[1]
        goal = Box([-2.01 * h] * 2, [2.01 * h] * 2)
        p = grid.points()
        exact = min_time_double_integrator(p[:, 0], p[:, 1])
        s = p[:, 0] + p[:, 1] * np.abs(p[:, 1]) / 2.0
        reachable = np.abs(s) <= 2.0
        q_max, v_max = path_extent(p[:, 0], p[:, 1])
        interior = (q_max <= 1.5) & (v_max <= 1.5)
        mask = (np.abs(s) > 0.3) & (exact < 2.5) & interior
        for rule, threshold in RULES.items():
            t0 = time.perf_counter()
            vf = value_iteration(
                system, grid, dt=h, actions=[[-1.0], [0.0], [1.0]], goal=goal,
                reach_threshold=threshold,
            )  # fmt: skip
            seconds = time.perf_counter() - t0
            finite = np.isfinite(vf.values)
            err = np.abs(vf.values[mask] - exact[mask])
            rows.append({"grid": f"{n}x{n}", "cell": h, "rule": rule, "points": int(mask.sum()),
                         "wrong_inf": float(np.mean(~finite & reachable)),
                         "wrong_inf_interior": float(np.mean(~finite[interior])),
                         "wrong_finite": float(np.mean(finite & ~reachable)),
                         "max_error_s": float(err.max()), "mean_error_s": float(err.mean()),
                         "seconds": seconds})  # fmt: skip
    return rows


DUBINS_STARTS = [(-3.0, 0.0, 0.0), (-2.5, 1.5, 0.0), (-2.0, -2.0, 1.0), (0.0, 2.5, math.pi / 2)]


def dubins_rows(shapes, goal=(0.4, 0.3)):
    system = systems.make("dubins", wheelbase=1.0, phi_max=0.6)
    r = system.turning_radius
    p, hh = goal
    poses = list(itertools.product(*(np.linspace(-w, w, 5) for w in (p, p, hh))))
    rows = []
    for shape in shapes:
        grid = Grid.for_system(system, shape, lower=(-6, -6, None), upper=(6, 6, None))
        dt = grid.spacing[2] * r
        t0 = time.perf_counter()
        vf = value_iteration(system, grid, dt=dt, goal=Box([-p, -p, -hh], [p, p, hh]), tol=1e-6)
        seconds = time.perf_counter() - t0
        for start in DUBINS_STARTS:
            g = float(vf(np.array([start]))[0])
            box = min(dubins_length(start, pose, r) for pose in poses)
            rows.append({"grid": "x".join(map(str, shape)), "start": start, "G": g,
                         "into_box": box, "to_centre": dubins_length(start, (0, 0, 0), r),
                         "seconds": seconds})  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> dict[str, list[dict]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=[21, 41, 81, 161], help="double-integrator n"
    )
    parser.add_argument("--dubins", type=int, nargs="+", default=[31, 61], help="Dubins grids n")
    args = parser.parse_args(argv)
    di = double_integrator_rows(args.sizes)
    du = dubins_rows([(n, n, 18 * max(1, round(n / 31))) for n in args.dubins])  # 18 θ per 31
    tables = {"double_integrator": di, "dubins": du}
    if args.json:
        print(json.dumps(tables))
        return tables
    print(
        "double integrator: share of the grid wrongly ∞ (T* finite), of the interior "
        "points, wrongly finite; |G* − T*| [s] away from the switching curve"
    )
    for row in di:
        print(
            f"  {row['grid']:>8}  cell {row['cell']:.4f}  {row['rule']:>6}  "
            f"wrong ∞ {100 * row['wrong_inf']:5.2f} %  "
            f"interior {100 * row['wrong_inf_interior']:5.2f} %  "
            f"wrong finite {100 * row['wrong_finite']:4.2f} %  max {row['max_error_s']:.3f}  "
            f"mean {row['mean_error_s']:.3f}  ({row['points']} points, {row['seconds']:.2f} s)"
        )
    print("Dubins car: G* against the exact lengths into the goal box and to its centre [m]")
    for row in du:
        print(
            f"  {row['grid']:>9}  start {tuple(round(v, 2) for v in row['start'])}  "
            f"G* {row['G']:.2f}  into box {row['into_box']:.2f}  to centre "
            f"{row['to_centre']:.2f}"
        )
    return tables


if __name__ == "__main__":
    main()
