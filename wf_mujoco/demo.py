"""The demo: the built-in ``quick`` suite, run and reported.

It runs every rollout of the suite in MuJoCo (the baseline tracker of a grid path and
the open-loop replay of its actions, on a point mass, the lander and a car, under a
growing start-state error and mass mismatch), stores them in ``OUT/quick.db``, and
writes the report to ``OUT/report/``: robustness curves, box plots, ``summary.md`` and
``summary.html``, and videos of the worst and a typical rollout of each plan,
re-simulated from their seeds and checked to reproduce. Rerunning resumes.
"""

from __future__ import annotations

from pathlib import Path

from wf_mujoco.evaluation.reporting import report_suite
from wf_mujoco.evaluation.runner import run_suite
from wf_mujoco.evaluation.spec import load_suite
from wf_mujoco.evaluation.stats import summarize
from wf_mujoco.evaluation.store import ResultStore
from wf_mujoco.paths import inside, safe_name
from wf_mujoco.textable import format_table


def run_demo(
    out: str | Path,
    *,
    suite: str = "quick",
    workers: int = 2,
    videos: bool = True,
    progress: bool = True,
) -> tuple[dict[str, Path], str]:
    """Run ``suite`` into ``out/<suite>.db`` and report it into ``out/report``.

    Returns:
        (the main files written, a text table of success rates by cell).
    """
    spec = load_suite(suite)
    out = Path(out)
    db = inside(out, f"{safe_name(spec.name)}.db")  # the name is the spec's: untrusted
    run_suite(spec, db, workers=workers, progress=progress)
    with ResultStore(db) as store:
        report = report_suite(store, out / "report", videos=videos, progress=False)
        rows = store.rows()
    files = {"database": db, "report": report["summary.md"], "html": report["summary.html"]}
    return files, success_table(rows)


def success_table(rows: list[dict]) -> str:
    """Success rate [Wilson 95 %] of every cell, one line per (scenario, plan, mismatch)."""
    lines: dict[tuple, list[str]] = {}
    for s in summarize(rows):
        key = (s["scenario"], s["plan"], s["filter"], s["mismatch"])
        cell = f"ε={s['magnitude']:g}: {s['success_rate']:.2f} [{s['success_low']:.2f}, "
        lines.setdefault(key, []).append(cell + f"{s['success_high']:.2f}]")
    header = ["scenario", "plan", "filter", "mismatch", "success rate [Wilson 95 %] by ε"]
    return format_table(header, [[*k, "  ".join(v)] for k, v in lines.items()])
