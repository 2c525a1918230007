"""Benchmark the full-history filter (eq. (12)) against the EKF, in one process.

A Dubins car with GPS and a compass drives a sinuous path; every filter sees the same
readings. Printed for each filter: the median time of an update once the history holds
``--stages`` stages, its ratio to the EKF's, the position RMSE, and the history's
memory. ``window=None`` solves over the whole history (its cost grows with k); the
default window (40 stages) bounds it.

    python scripts/bench_history.py
    python scripts/bench_history.py --stages 2000 --json
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from wf_mujoco import systems
from wf_mujoco.sensing.history import DEFAULT_WINDOW, HistoryFilter
from wf_mujoco.sensing.measurement import MeasurementModel
from wf_mujoco.sensing.nonlinear import ExtendedKalman, default_process_sigma


def run(make, car, dt: float, stages: int, tail: int, seed: int) -> dict:
    """Median update time over the last ``tail`` of ``stages`` updates, RMSE, memory."""
    sigma = np.array([0.02, 0.02, 0.01])
    qs = default_process_sigma(car, dt)
    filt = make(sigma, np.diag(qs**2))
    rng = np.random.default_rng(seed)
    x, u = np.zeros(3), None
    filt.reset(x[None], np.eye(3) * 1e-4)
    times, errors = [], []
    for k in range(stages):
        y = x + rng.normal(size=3) * sigma
        t0 = time.perf_counter()
        est = filt.update(None if u is None else u[None], y[None])
        times.append(time.perf_counter() - t0)
        errors.append(np.hypot(*(est[0, :2] - x[:2])))
        u = np.array([1.0, 0.4 * np.sin(0.05 * k)])
        x = car.step(x, u, dt) + rng.normal(size=3) * qs
    return {
        "update_s": float(np.median(times[-tail:])),
        "rmse_m": float(np.sqrt(np.mean(np.square(errors)))),
        "history_bytes": int(getattr(filt, "storage_bytes", 0)),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--stages", type=int, default=1050, help="updates per filter")
    parser.add_argument("--tail", type=int, default=50, help="updates timed at the end")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    car, dt = systems.make("dubins"), 0.05
    model = MeasurementModel(car, ["gps_x", "gps_y", "heading"])
    makers = {
        "ekf": lambda s, q: ExtendedKalman(car, dt, model, s, process_noise=q),
        f"history (window={DEFAULT_WINDOW})": lambda s, q: HistoryFilter(
            car, dt, model, s, process_noise=q
        ),
        "history (window=None)": lambda s, q: HistoryFilter(
            car, dt, model, s, process_noise=q, window=None
        ),
    }
    rows = {
        name: run(make, car, dt, args.stages, args.tail, args.seed) for name, make in makers.items()
    }
    base = rows["ekf"]["update_s"]
    for r in rows.values():
        r["update_over_ekf"] = r["update_s"] / base
    if args.json:
        print(json.dumps({"stages": args.stages, "filters": rows}, indent=2))
        return rows
    print(f"Dubins car, GPS + compass, update time at k ≈ {args.stages} (median of {args.tail})")
    print(f"{'filter':<24} {'update [ms]':>11} {'÷ EKF':>7} {'RMSE [m]':>9} {'history [kB]':>13}")
    for name, r in rows.items():
        print(
            f"{name:<24} {1e3 * r['update_s']:11.2f} {r['update_over_ekf']:7.2f} "
            f"{r['rmse_m']:9.4f} {r['history_bytes'] / 1e3:13.1f}"
        )
    return rows


if __name__ == "__main__":
    main()
