"""Benchmark a robustness suite end to end: runner backends against the bare batched executor.

One suite (``--suite``, ``quick`` by default) is run four ways, one after another, in
this process (worker processes are started by the runner where it uses them):

a. ``local-1``: :func:`wf_mujoco.evaluation.runner.run_suite` with ``workers=1`` into a
   fresh SQLite database: tasks run in this process, each task's rows written in one
   transaction as it finishes.
b. ``local-2``: ``run_suite(workers=2)``: two spawned worker processes, fresh database.
c. ``dask-2``: ``run_suite(dask_local=2)``: a 2-worker Dask ``LocalCluster`` (one thread
   per worker), fresh database; cluster start-up and shutdown are inside the timing.
d. ``baseline``: the same rollouts (same cells, tasks, seeds, mismatch, horizon and wall
   limit) run directly with :class:`~wf_mujoco.sim.batch.BatchedWorlds` and
   :func:`~wf_mujoco.sim.batch.execute_batch`, as ``run_task`` builds them, with no
   runner, no metrics, no rows, no trajectory files and no store. Plans are built once
   per (scenario, plan, parameters), as the runner caches them.

Before any timing, the modules are imported and every plan is built once, so that the
first measurement does not pay import costs alone; the runner's in-process spec and
plan caches are then cleared, so that ``local-1`` and ``baseline`` both build their plans
inside their timing (worker processes always start cold).

Figures per run (wall time around the whole call, setup of the temporary directory
excluded):

* rollouts per second: rollouts / wall time;
* physics steps per second: sum over rollouts of ``steps`` (control periods run) x the
  scenario's ``substeps`` (``build_world_model(scenario).substeps``) / wall time;
* for the runner backends, the share of the wall time spent in storage,
  ``RunStats.storage_seconds / RunStats.seconds`` (``ResultStore.write`` calls only).

Then :func:`~wf_mujoco.evaluation.reporting.report_suite` is timed on the ``local-1``
database without and with videos (the videos re-simulate and render the worst and a
typical rollout of each (scenario, plan)); its share is report / (local-1 run + report).

Ratios (of rollouts per second; the runs do the same rollouts, so these are also ratios
of physics steps per second and inverse ratios of wall time):

* ``local-1 / baseline``: what the runner, metrics and store keep of the bare batched
  executor's throughput in one process; the goal is >= 0.8.
* ``local-2 / local-1``: the speed-up of two local worker processes (at most 2 on a
  2-core machine; process start-up and cold plan caches count against it).
* ``dask-2 / local-2``: Dask LocalCluster against the process pool with as many workers.

The runs are checked to agree: every runner database holds ``spec.total`` rollouts with
the same results (``rows_equal``), and the baseline ran the same physics steps.

    PYTHONPATH=. python scripts/bench_suite.py
    PYTHONPATH=. python scripts/bench_suite.py --suite path/to/suite.toml --skip-dask --json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wf_mujoco.assembly import cells as cells_module
from wf_mujoco.assembly import make_filter, make_plan
from wf_mujoco.evaluation import runner
from wf_mujoco.evaluation.reporting import report_suite
from wf_mujoco.evaluation.runner import plan_tasks, rows_equal, run_suite
from wf_mujoco.evaluation.spec import SuiteSpec, load_suite
from wf_mujoco.evaluation.store import ResultStore
from wf_mujoco.sim.batch import BatchedWorlds, execute_batch
from wf_mujoco.sim.world import build_world_model

RUNS = ("baseline", "local_1", "local_2", "dask_2")
LABELS = {
    "baseline": "baseline (batched executor)",
    "local_1": "run_suite, 1 local worker",
    "local_2": "run_suite, 2 local workers",
    "dask_2": "run_suite, Dask LocalCluster(2)",
}


_SUBSTEPS: dict[tuple[str, str], int] = {}


def substeps_of(spec: SuiteSpec, scenario: str) -> int:
    """Physics steps per control period of a suite scenario's true world."""
    key = (spec.hash, scenario)
    if key not in _SUBSTEPS:
        _SUBSTEPS[key] = build_world_model(spec.scenario(scenario)).substeps
    return _SUBSTEPS[key]


def plan_key(cell) -> tuple[str, str, str]:
    params = json.dumps(cell.plan_entry.params, sort_keys=True)
    return cell.scenario, cell.plan_entry.name, params


def warm_up(spec: SuiteSpec) -> None:
    """Import everything and build each plan once (untimed); then empty the runner caches."""
    import tqdm  # noqa: F401  (run_suite imports it lazily)

    for cell in spec.cells():
        substeps_of(spec, cell.scenario)
    seen = set()
    for cell in spec.cells():
        if plan_key(cell) not in seen:
            seen.add(plan_key(cell))
            make_plan(cell.plan_entry.name, spec.scenario(cell.scenario), **cell.plan_entry.params)
    runner._spec.cache_clear()
    cells_module._plans.clear()


def figures(wall: float, rollouts: int, physics_steps: int) -> dict[str, Any]:
    return {
        "wall_s": wall,
        "rollouts": rollouts,
        "physics_steps": physics_steps,
        "rollouts_per_s": rollouts / wall,
        "steps_per_s": physics_steps / wall,
    }


def bench_baseline(spec: SuiteSpec) -> tuple[dict[str, Any], list[str]]:
    """Every rollout of ``spec`` through BatchedWorlds + execute_batch; nothing kept."""
    t0 = time.perf_counter()
    cells = spec.cells()
    plans: dict[tuple[str, str, str], Any] = {}
    rollouts = steps = 0
    statuses: set[str] = set()
    for task in plan_tasks(spec, set()):
        cell = cells[task.cell]
        sc = spec.scenario(cell.scenario)
        key = plan_key(cell)
        if key not in plans:
            plans[key] = make_plan(cell.plan_entry.name, sc, **cell.plan_entry.params)
        seeds = [spec.seed_of(cell, i) for i in task.indices]
        worlds = BatchedWorlds(sc, seeds, mismatch=cell.spec, nthread=1)
        results = execute_batch(
            worlds,
            plans[key],
            make_filter(cell.filter, worlds),
            horizon=spec.horizon,
            wall_limit=spec.time_limit,
        )
        rollouts += len(results)
        steps += sum(r.steps for r in results) * substeps_of(spec, cell.scenario)
        statuses.update(r.status for r in results)
    wall = time.perf_counter() - t0
    return figures(wall, rollouts, steps), sorted(statuses)


def bench_runner(spec: SuiteSpec, db: Path, **backend: Any) -> tuple[dict[str, Any], list[dict]]:
    """One ``run_suite`` call into the fresh database ``db``; its figures and rows."""
    t0 = time.perf_counter()
    stats = run_suite(spec, db, progress=False, **backend)
    wall = time.perf_counter() - t0
    if stats.interrupted or stats.written != spec.total:
        raise RuntimeError(f"{db.name}: wrote {stats.written} of {spec.total} rollouts")
    with ResultStore(db) as store:
        rows = store.rows()
    steps = sum(r["steps"] * substeps_of(spec, r["scenario"]) for r in rows)
    out = figures(wall, len(rows), steps)
    out |= {
        "run_suite_s": stats.seconds,
        "storage_s": stats.storage_seconds,
        "storage_share": stats.storage_seconds / stats.seconds,
        "errors": sum(r["status"] == "error" for r in rows),
    }
    return out, rows


def bench_report(db: Path, out: Path, run_s: float) -> dict[str, Any]:
    """``report_suite`` on ``db`` without and with videos."""
    result: dict[str, Any] = {}
    for videos in (False, True):
        key = "with_videos" if videos else "no_videos"
        try:
            with ResultStore(db) as store:
                t0 = time.perf_counter()
                files = report_suite(store, out / key, videos=videos)
                wall = time.perf_counter() - t0
        except Exception as exc:  # rendering needs an OpenGL backend; report, go on
            result[key] = {"error": f"{type(exc).__name__}: {exc}"[:300]}
            continue
        result[key] = {
            "wall_s": wall,
            "share_of_run_plus_report": wall / (run_s + wall),
            "files": len(files),
            "videos": sum(str(name).startswith("videos/") for name in files),
        }
    return result


def measure(args: argparse.Namespace) -> dict[str, Any]:
    spec = load_suite(args.suite)
    cells = spec.cells()
    result: dict[str, Any] = {
        "suite": spec.name,
        "source": spec.source,
        "cells": len(cells),
        "rollouts": spec.total,
        "tasks": len(plan_tasks(spec, set())),
        "batch": spec.batch,
        "horizon_s": spec.horizon,
        "keep_trajectories": spec.keep_trajectories,
        "substeps": {name: substeps_of(spec, name) for name in spec.scenarios},
        "cpus": os.cpu_count(),
    }
    warm_up(spec)
    runs: dict[str, Any] = {}
    runs["baseline"], statuses = bench_baseline(spec)
    runs["baseline"]["statuses"] = statuses
    rows: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_suite_") as tmp:
        tmp = Path(tmp)
        backends: dict[str, dict[str, Any]] = {
            "local_1": {"workers": 1},
            "local_2": {"workers": 2},
        }
        if not args.skip_dask:
            backends["dask_2"] = {"dask_local": 2}
        for name, backend in backends.items():
            runs[name], rows[name] = bench_runner(spec, tmp / f"{name}.db", **backend)
        if not args.skip_report:
            result["report"] = bench_report(
                tmp / "local_1.db", tmp / "report", runs["local_1"]["wall_s"]
            )
    result["runs"] = runs
    first = rows["local_1"]
    result["same_results"] = all(rows_equal(first, other) for other in rows.values()) and all(
        r["physics_steps"] == runs["baseline"]["physics_steps"] for r in runs.values()
    )

    def ratio(a: str, b: str) -> float | None:
        if a not in runs or b not in runs:
            return None
        return runs[a]["rollouts_per_s"] / runs[b]["rollouts_per_s"]

    result["ratios"] = {
        "local_1_over_baseline": ratio("local_1", "baseline"),
        "local_2_over_local_1": ratio("local_2", "local_1"),
        "dask_2_over_local_2": ratio("dask_2", "local_2"),
    }
    result["goal_local_1_over_baseline"] = 0.8
    return result


def print_table(r: dict[str, Any]) -> None:
    subs = ", ".join(f"{k} {v}" for k, v in r["substeps"].items())
    horizon = "each scenario's" if r["horizon_s"] is None else f"{r['horizon_s']:g} s"
    print(
        f"suite {r['suite']} ({r['source']}): {r['cells']} cells, {r['rollouts']} rollouts in "
        f"{r['tasks']} tasks of up to {r['batch']}, horizon {horizon}, "
        f"keep_trajectories {r['keep_trajectories']}; substeps: {subs}; {r['cpus']} cpus"
    )
    head = f"{'run':<32} {'wall s':>8} {'rollouts/s':>11} {'physics steps/s':>16} {'storage':>8}"
    print(head)
    print("-" * len(head))
    for key in RUNS:
        if key not in r["runs"]:
            continue
        f = r["runs"][key]
        storage = f"{f['storage_share']:8.2%}" if "storage_share" in f else f"{'-':>8}"
        print(
            f"{LABELS[key]:<32} {f['wall_s']:8.2f} {f['rollouts_per_s']:11.2f} "
            f"{f['steps_per_s']:16,.0f} {storage}"
        )
    if "report" in r:
        for key, label in (("no_videos", "without videos"), ("with_videos", "with videos")):
            f = r["report"][key]
            if "error" in f:
                print(f"report_suite {label:<15}: failed: {f['error']}")
            else:
                print(
                    f"report_suite {label:<15}: {f['wall_s']:7.2f} s, "
                    f"{f['share_of_run_plus_report']:6.2%} of (1-worker run + report), "
                    f"{f['videos']} videos"
                )
    q = r["ratios"]
    names = {
        "local_1_over_baseline": "1 local worker / baseline",
        "local_2_over_local_1": "2 local workers / 1 worker",
        "dask_2_over_local_2": "Dask(2) / 2 local workers",
    }
    for key, label in names.items():
        if q[key] is not None:
            goal = ""
            if key == "local_1_over_baseline":
                met = "met" if q[key] >= r["goal_local_1_over_baseline"] else "NOT met"
                goal = f"  (goal >= {r['goal_local_1_over_baseline']:g}: {met})"
            print(f"{label:<27}: {q[key]:6.3f}{goal}")
    print(f"same results across runs: {r['same_results']}")


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="quick", help="built-in suite name or .toml path")
    parser.add_argument("--skip-dask", action="store_true", help="skip the Dask LocalCluster run")
    parser.add_argument("--skip-report", action="store_true", help="skip timing report_suite")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    args = parser.parse_args(argv)
    result = measure(args)
    if args.json:
        json.dump(result, sys.stdout)
        sys.stdout.write("\n")
    else:
        print_table(result)
    return result


if __name__ == "__main__":
    main()
