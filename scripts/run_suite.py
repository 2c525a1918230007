"""Run a robustness suite headless and write its report: the whole job in one command.

    python scripts/run_suite.py quick --db results/quick.db --report results/report
    python scripts/run_suite.py my_suite.toml --db my.db --dask-local 4 --no-videos
    python scripts/run_suite.py full --db full.db --scheduler tcp://head:8786

Rerunning the same command resumes an interrupted run; the report is rebuilt from the
whole database.
"""

from __future__ import annotations

import argparse
import os
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite", help="a built-in suite name or a .toml path")
    parser.add_argument("--db", required=True, help="the SQLite results file")
    parser.add_argument("--report", help="report directory (default: next to the db)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    where.add_argument("--scheduler", help="a Dask scheduler address")
    where.add_argument("--dask-local", type=int, metavar="N")
    parser.add_argument("--no-videos", action="store_true")
    parser.add_argument("--ompl", help="also write OMPL's benchmark log")
    args = parser.parse_args(argv)

    from wf_mujoco.errors import WfError
    from wf_mujoco.evaluation import ResultStore, load_suite, run_suite
    from wf_mujoco.evaluation.reporting import report_suite

    try:
        spec = load_suite(args.suite)
        stats = run_suite(
            spec,
            args.db,
            workers=args.workers,
            scheduler=args.scheduler,
            dask_local=args.dask_local,
        )
        print(f"{stats.written} rollouts in {stats.seconds:.1f} s", end="")
        print(f" (storage {stats.storage_seconds:.2f} s)")
        if stats.interrupted:
            print("interrupted: run the same command again to resume", file=sys.stderr)
            return 130
        out = args.report or os.path.splitext(args.db)[0] + "_report"
        with ResultStore(args.db) as store:
            files = report_suite(store, out, videos=not args.no_videos, ompl=args.ompl)
            print(store.status())
    except WfError as exc:
        print(f"run_suite: error: {exc}", file=sys.stderr)
        return 2
    print(f"report: {files['summary.html']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
