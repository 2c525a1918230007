"""Benchmark value iteration (eq. (9)) on a 3-D simple-car grid of ``size³`` states.

Reports build time, sweep time, state-action updates/s, time to convergence, memory of
the sparse matrices, the memory-bandwidth bound of one sweep (bytes moved / bandwidth of
a large numpy copy measured in the same run), and the time of a plain
RegularGridInterpolator sweep for the ratio.

    python scripts/bench_value_iteration.py --size 40
    python scripts/bench_value_iteration.py --size 100 --json
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from wf_mujoco import systems
from wf_mujoco.feedback._vi_model import build_model, proper_states
from wf_mujoco.feedback.value_iteration import Grid, solve_value_iteration


class _Box:
    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def contains(self, x):
        return np.all((x >= self.lo) & (x <= self.hi), axis=1)


def copy_bandwidth(nbytes: int = 400_000_000, repeats: int = 3) -> float:
    """Bytes/s of a large numpy copy (read + write counted)."""
    a = np.ones(nbytes // 8)
    b = np.empty_like(a)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best


def regular_grid_sweep(system, grid, model, values) -> float:
    """Time (s) of one sweep of eq. (9) done with RegularGridInterpolator per action."""
    axes = grid.axes()
    axes[2] = np.append(axes[2], grid.upper[2])
    table = values.reshape(grid.shape)
    table = np.concatenate([table, table[:, :, :1]], axis=2)
    finite_table = np.where(np.isfinite(table), table, 1e30)
    interp = RegularGridInterpolator(axes, finite_table, bounds_error=False, fill_value=np.inf)
    points = grid.points()
    t = time.perf_counter()
    best = np.full(grid.size, np.inf)
    for u in model.actions:
        x = system.step(points, np.broadcast_to(u, (grid.size, u.size)), model.dt)
        x[:, 2] = grid.lower[2] + np.mod(x[:, 2] - grid.lower[2], 2 * np.pi)
        best = np.minimum(best, model.dt + interp(x))
    return time.perf_counter() - t


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--size", type=int, default=100, help="points per axis (size³ states)")
    parser.add_argument("--extent", type=float, default=10.0, help="x, y in [-extent, extent] m")
    parser.add_argument("--dt-cells", type=float, default=2.0, help="Δt in θ cells per turn")
    parser.add_argument("--max-iterations", type=int, default=400)
    parser.add_argument("--tol", type=float, default=1e-6)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)

    system = systems.make("simple-car", wheelbase=1.0, phi_max=0.5)  # 6 actions
    n, e = args.size, args.extent
    grid = Grid.for_system(system, (n, n, n), lower=(-e, -e, None), upper=(e, e, None))
    dt = args.dt_cells * grid.spacing[2] * system.turning_radius
    goal = _Box([-1.0, -1.0, -0.3], [1.0, 1.0, 0.3])
    model = build_model(system, grid, dt=dt, goal=goal)
    t = time.perf_counter()
    proper, _ = proper_states(model)
    proper_time = time.perf_counter() - t
    values = model.initial_values(proper)
    t = time.perf_counter()
    sweeps = 3
    for _ in range(sweeps):
        model.backup(values)
    sweep_time = (time.perf_counter() - t) / sweeps
    _, stats = solve_value_iteration(model, max_iterations=args.max_iterations, tol=args.tol)
    bandwidth = copy_bandwidth()
    mat = model.matrix
    # Per sweep: the matrix once, the cost vector, the k·size products written and read
    # for the min, and G gathered (counted once: the best case of a cached gather).
    moved = (
        mat.data.nbytes
        + mat.indices.nbytes
        + mat.indptr.nbytes
        + 3 * model.cost.nbytes
        + 2 * grid.size * 8
    )
    rgi_time = regular_grid_sweep(system, grid, model, values)
    result = {
        "states": grid.size,
        "actions": model.n_actions,
        "dt": dt,
        "nnz": int(mat.nnz),
        "build_time_s": model.build_time,
        "proper_states_time_s": proper_time,
        "sweep_time_s": sweep_time,
        "state_action_updates_per_s": grid.size * model.n_actions / sweep_time,
        "iterations": stats["iterations"],
        "converged": stats["converged"],
        "final_residual": stats["residuals"][-1],
        "solve_time_s": stats["solve_time"],
        "total_time_s": model.build_time + stats["solve_time"],
        "matrix_bytes": model.matrix_bytes,
        "bytes_per_sweep": moved,
        "copy_bandwidth_GBps": bandwidth / 1e9,
        "bandwidth_bound_sweep_s": moved / bandwidth,
        "regular_grid_interpolator_sweep_s": rgi_time,
        "rgi_over_sparse": rgi_time / sweep_time,
    }
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:36s} {value:.4g}" if isinstance(value, float) else f"{key:36s} {value}")
    return result


if __name__ == "__main__":
    main()
