"""Benchmark value iteration (eq. (9)) on a 3-D simple-car grid of ``size³`` states.

Reports, all measured in the same run: build time, reachability time, the state-major
copy of the rows the sweep reads, the numba JIT, time per sweep and state-action
updates/s, time to convergence, memory (sparse matrices and peak RSS), the
memory-bandwidth bounds of one sweep and the sweep's ratio to each, and two baselines:
the same sweep as one plain scipy product and a plain
``scipy.interpolate.RegularGridInterpolator`` value iteration.

JIT: the kernels are warmed before anything is timed. ``jit_warm_s`` is what this
process paid (numba's start-up plus a load from its cache when ``jit_cache_hits`` > 0,
else plus a compile); ``jit_compile_s`` is a compile of the sweep's kernels measured on
fresh, uncached dispatchers (after the start-up), what a process that finds no cache
pays on top of it. ``total_time_s`` (build + the reach stage, which decides where G* is
finite as :func:`value_iteration` does, + reachability + state-major copy + sweeps to
convergence) excludes the JIT; ``total_with_jit_s`` adds ``jit_warm_s``.

Three memory-bandwidth bounds of one sweep, all measured in this run. A sweep must
stream ``bytes_per_sweep``: the matrix (weights, indices, row pointers) and the stage
costs once, G read once (its gathers counted once, the best case) and G' written.
``bandwidth_bound_sweep_s`` is those bytes at the best streaming rate measured (a large
numpy copy, read plus write traffic counted, on one and on all threads): the strict
bound. ``copy_same_bytes_s`` is the time to copy an array of ``bytes_per_sweep`` bytes
at that rate, the bound read as "a copy of an array the matrix's size" (a copy reads
and writes each byte, so it is twice the strict bound). ``read_bound_sweep_s`` is the
bytes at the rate of a read-only pass (a reduction), which a sweep, nearly all reads,
may be closer to. ``plain_scipy_sweep_s`` is the same sweep as one scipy product,
``(l + P G).reshape(k, size).min(0)``, one thread.

Timing on a shared machine: ``--rounds`` rounds each time ``--repeats`` sweeps, then
the copy and read rates, so that the sweep and its bounds see the same conditions;
``*_s`` figures and ratios use the best of all of them (the least disturbed), and the
``median_*`` figures the medians (over the sweeps, and over the rounds' rates).

The RegularGridInterpolator baseline precomputes the successors of every grid point
once (its setup, timed), then each sweep builds the interpolator on the current G and
evaluates it at the successors of every action; it is run for ``--rgi-sweeps`` sweeps
and its time to convergence extrapolated to the sparse solver's number of sweeps (the
same iteration from the same start), as the output says.

    python scripts/bench_value_iteration.py --size 40
    python scripts/bench_value_iteration.py --size 100 --json
    python scripts/bench_value_iteration.py --dtype float32 --json
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from wf_mujoco import systems
from wf_mujoco.feedback._vi_model import build_model
from wf_mujoco.feedback._vi_reach import proper_states, reachable_model
from wf_mujoco.feedback._vi_stage import default_threads
from wf_mujoco.feedback._vi_sweep import KERNELS, Sweeper, warm_up
from wf_mujoco.feedback.value_iteration import Grid, solve_value_iteration


class _Box:
    def __init__(self, lo, hi):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)

    def contains(self, x):
        return np.all((x >= self.lo) & (x <= self.hi), axis=1)


def copy_bandwidth(threads: int, nbytes: int = 400_000_000, repeats: int = 5) -> float:
    """Bytes/s of a large numpy copy split over ``threads`` threads (read + write counted)."""
    a = np.ones(nbytes // 8)
    b = np.ones_like(a)  # touched, so page faults stay out of the timing
    parts = np.array_split(np.arange(a.size), threads)
    spans = [(int(p[0]), int(p[-1]) + 1) for p in parts]
    best = np.inf
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeats):
            t = time.perf_counter()
            list(pool.map(lambda s: np.copyto(b[s[0] : s[1]], a[s[0] : s[1]]), spans))
            best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best


def read_bandwidth(threads: int, nbytes: int = 400_000_000, repeats: int = 5) -> float:
    """Bytes/s of a large read-only pass (a bitwise-or reduction) over ``threads`` threads."""
    a = np.ones(nbytes // 8, dtype=np.int64)
    spans = [(int(p[0]), int(p[-1]) + 1) for p in np.array_split(np.arange(a.size), threads)]
    best = np.inf
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeats):
            t = time.perf_counter()
            list(pool.map(lambda s: np.bitwise_or.reduce(a[s[0] : s[1]]), spans))
            best = min(best, time.perf_counter() - t)
    return a.nbytes / best


def plain_sweep_time(model, values: np.ndarray, repeats: int = 3) -> float:
    """Best wall time (s) of the same sweep as one scipy product: min_u (l + P G)."""
    v = np.ascontiguousarray(values, dtype=model.dtype)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        model.q_values(v).min(axis=0)
        best = min(best, time.perf_counter() - t)
    return best


def time_sweeps(model, values: np.ndarray, threads: int, repeats: int) -> list[float]:
    """Wall times (s) of ``repeats`` sweeps of eq. (9) with the solver's sweeper."""
    v = np.ascontiguousarray(values, dtype=model.dtype)
    out = np.empty_like(v)
    times = []
    with Sweeper(model, threads) as sweeper:
        sweeper.sweep(v, out)
        for _ in range(repeats):
            t = time.perf_counter()
            sweeper.sweep(v, out)
            times.append(time.perf_counter() - t)
    return times


def jit_compile_time(dtype) -> float:
    """Seconds to compile the sweep's kernels for ``dtype`` on fresh dispatchers, no cache
    (what a process that finds no numba cache pays)."""
    t = time.perf_counter()
    fresh = [numba.njit(nogil=True)(f.py_func) for f in KERNELS]
    warm_up(dtype, dispatchers=fresh)
    return time.perf_counter() - t


class RegularGridVI:
    """Eq. (9) with scipy's RegularGridInterpolator, the plain way (periodic θ padded)."""

    def __init__(self, system, grid: Grid, model):
        start = time.perf_counter()
        self.grid, self.model = grid, model
        self.axes = grid.axes()
        self.axes[2] = np.append(self.axes[2], grid.upper[2])
        points = grid.points()
        self.successors = []
        for a, u in enumerate(model.actions):
            x = system.step(points, np.broadcast_to(u, (grid.size, u.size)), model.dt)
            x[:, 2] = grid.lower[2] + np.mod(x[:, 2] - grid.lower[2], 2 * np.pi)
            cost = model.cost[a * grid.size : (a + 1) * grid.size].astype(float)
            self.successors.append((x, cost))
        self.setup_time = time.perf_counter() - start

    def sweep(self, values: np.ndarray) -> np.ndarray:
        """One sweep: G' = min_u l + G(f(x, u)); ∞ kept as a large number for scipy."""
        table = values.reshape(self.grid.shape)
        table = np.concatenate([table, table[:, :, :1]], axis=2)
        table = np.where(np.isfinite(table), table, 1e30)
        interp = RegularGridInterpolator(self.axes, table, bounds_error=False, fill_value=1e30)
        best = np.full(self.grid.size, np.inf)
        for x, cost in self.successors:
            best = np.minimum(best, cost + interp(x))
        best[best >= 1e10] = np.inf  # a sentinel corner with weight (G* is far below)
        best[~np.isfinite(values)] = np.inf
        best[self.model.goal] = self.model.terminal[self.model.goal]
        return best


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--size", type=int, default=100, help="points per axis (size³ states)")
    parser.add_argument("--extent", type=float, default=10.0, help="x, y in [-extent, extent] m")
    parser.add_argument("--dt-cells", type=float, default=2.0, help="Δt in θ cells per turn")
    parser.add_argument("--max-iterations", type=int, default=400)
    parser.add_argument("--tol", type=float, default=1e-6)
    parser.add_argument(
        "--reach-threshold", type=float, default=0.5, help="value_iteration's rule (1: strict)"
    )
    parser.add_argument("--dtype", default="float64", choices=["float64", "float32"])
    parser.add_argument("--threads", type=int, default=None, help="default: the usable CPUs")
    parser.add_argument("--rgi-sweeps", type=int, default=3, help="RGI sweeps timed")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of sweeps and rates")
    parser.add_argument("--repeats", type=int, default=10, help="sweeps timed per round")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    threads = args.threads or default_threads()

    system = systems.make("simple-car", wheelbase=1.0, phi_max=0.5)  # 6 actions
    n, e = args.size, args.extent
    grid = Grid.for_system(system, (n, n, n), lower=(-e, -e, None), upper=(e, e, None))
    dt = args.dt_cells * grid.spacing[2] * system.turning_radius
    goal = _Box([-1.0, -1.0, -0.3], [1.0, 1.0, 0.3])
    jit_warm = warm_up(args.dtype)  # the kernels' JIT (or cache load), outside the total
    jit_hits = sum(sum(f.stats.cache_hits.values()) for f in KERNELS)
    jit_compile = jit_compile_time(args.dtype)
    wall = time.perf_counter()
    full = build_model(system, grid, dt=dt, goal=goal, dtype=args.dtype, threads=threads)
    # The reach stage decides where G* is finite and restricts the rows to it, as
    # value_iteration does (skipped with --reach-threshold 1, the strict rule).
    t = time.perf_counter()
    model, _, reach_stats = reachable_model(full, args.reach_threshold, threads=threads)
    reach_time = time.perf_counter() - t
    t = time.perf_counter()
    proper, _ = proper_states(model)
    proper_time = time.perf_counter() - t
    t = time.perf_counter()
    rows = model.state_major()  # made here, so that it is timed on its own (it is kept)
    layout_bytes = sum(a.nbytes for a in (rows.indptr, rows.indices, rows.data, rows.cost))
    layout_time = time.perf_counter() - t
    values0 = model.initial_values(proper)
    values, stats = solve_value_iteration(
        model, max_iterations=args.max_iterations, tol=args.tol, initial=values0, threads=threads
    )
    total = time.perf_counter() - wall
    rss_solver = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

    sweeps, copy_rates, read_rates = [], [], []
    for _ in range(args.rounds):
        sweeps += time_sweeps(model, values0, threads, args.repeats)
        copy_rates.append({k: copy_bandwidth(k) for k in sorted({1, threads})})
        read_rates.append({k: read_bandwidth(k) for k in sorted({1, threads})})
    sweep_time, sweep_median = min(sweeps), float(np.median(sweeps))
    bandwidth = {k: max(r[k] for r in copy_rates) for k in copy_rates[0]}
    reading = {k: max(r[k] for r in read_rates) for k in read_rates[0]}
    peak, peak_read = max(bandwidth.values()), max(reading.values())
    median_peak = float(np.median([max(r.values()) for r in copy_rates]))
    median_read = float(np.median([max(r.values()) for r in read_rates]))
    mat = model.matrix
    value_bytes = grid.size * model.dtype.itemsize
    moved = (
        mat.data.nbytes + mat.indices.nbytes + mat.indptr.nbytes + model.cost.nbytes
    ) + 2 * value_bytes
    bound = moved / peak
    copy_same = 2 * moved / peak
    plain = plain_sweep_time(model, values0)

    rgi = RegularGridVI(system, grid, full)
    g = values0.copy()
    t = time.perf_counter()
    for _ in range(args.rgi_sweeps):
        g = rgi.sweep(g)
    rgi_sweep = (time.perf_counter() - t) / args.rgi_sweeps
    rgi_total = rgi.setup_time + proper_time + stats["iterations"] * rgi_sweep
    # Both sweeps from the converged G with ∞ replaced by a finite value, so that RGI's
    # stand-in for ∞ cannot leak through the tiny weights the sparse build snaps to 0:
    # the two must then agree to rounding wherever a step is valid.
    probe = np.where(np.isfinite(values), values, 100.0)
    ours, theirs = full.backup(probe, threads=threads), rgi.sweep(probe)
    clean = np.isfinite(ours) & ~full.goal
    rgi_gap = float(np.max(np.abs(ours[clean] - theirs[clean]))) if clean.any() else 0.0

    result = {
        "states": grid.size,
        "actions": model.n_actions,
        "dt": dt,
        "dtype": model.dtype.name,
        "threads": threads,
        "nnz": int(mat.nnz),
        "jit_warm_s": jit_warm,
        "jit_cache_hits": jit_hits,
        "jit_compile_s": jit_compile,
        "build_time_s": full.build_time,
        "reach_threshold": reach_stats["reach_threshold"],
        "reach_stage_time_s": reach_time,
        "reach_iterations": reach_stats.get("reach_iterations", 0),
        "proper_states_time_s": proper_time,
        "state_major_time_s": layout_time,
        "iterations": stats["iterations"],
        "converged": stats["converged"],
        "final_residual": stats["residuals"][-1],
        "sweeps_time_s": stats["sweep_time"],
        "total_time_s": total,
        "total_includes_jit": False,
        "total_with_jit_s": total + jit_warm,
        "sweep_time_s": sweep_time,
        "median_sweep_time_s": sweep_median,
        "sweeps_timed": len(sweeps),
        "state_action_updates_per_s": grid.size * model.n_actions / sweep_time,
        "matrix_bytes": model.matrix_bytes,
        "state_major_bytes": layout_bytes,
        "peak_rss_solver_bytes": rss_solver,
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "bytes_per_sweep": moved,
        "copy_bandwidth_GBps": {str(k): v / 1e9 for k, v in bandwidth.items()},
        "bandwidth_bound_sweep_s": bound,
        "sweep_over_bound": sweep_time / bound,
        "median_sweep_over_median_bound": sweep_median * median_peak / moved,
        "sweep_within_2x_bound": sweep_time <= 2 * bound,
        "read_bandwidth_GBps": {str(k): v / 1e9 for k, v in reading.items()},
        "read_bound_sweep_s": moved / peak_read,
        "sweep_over_read_bound": sweep_time * peak_read / moved,
        "median_sweep_over_median_read_bound": sweep_median * median_read / moved,
        "copy_same_bytes_s": copy_same,
        "sweep_over_copy_same_bytes": sweep_time / copy_same,
        "plain_scipy_sweep_s": plain,
        "plain_scipy_sweep_over_sweep": plain / sweep_time,
        "rgi_sweep_s": rgi_sweep,
        "rgi_sweeps_timed": args.rgi_sweeps,
        "rgi_total_time_s": rgi_total,
        "rgi_total_is": (
            f"extrapolated: setup + reachability + {stats['iterations']} sweeps at the time "
            f"of {args.rgi_sweeps} measured"
        ),
        "rgi_total_over_sparse_total": rgi_total / total,
        "rgi_sweep_over_sparse_sweep": rgi_sweep / sweep_time,
        "rgi_sweep_max_abs_gap": rgi_gap,
        "rgi_sweep_states_compared": int(clean.sum()),
    }
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:36s} {value:.4g}" if isinstance(value, float) else f"{key:36s} {value}")
    return result


if __name__ == "__main__":
    main()
