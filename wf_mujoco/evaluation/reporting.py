"""``wf-mujoco suite report``: a stored suite's report, with re-simulated videos.

For each (scenario, plan), the worst rollout (largest final error; failures first) and a
typical one (the median final error) are re-simulated from their recorded seeds alone,
checked to reproduce the stored metrics, and rendered; the report lists them.
"""

from __future__ import annotations

import math
from pathlib import Path

from wf_mujoco.evaluation.report import write_ompl_benchmark_log, write_report
from wf_mujoco.evaluation.store import ResultStore


def pick_videos(rows: list[dict]) -> dict[str, dict]:
    """Label → row of the worst and a typical rollout of each (scenario, plan)."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        if r["status"] != "error":
            groups.setdefault((r["scenario"], r["plan"]), []).append(r)
    chosen = {}
    for (scenario, plan), group in sorted(groups.items()):

        def badness(r):
            err = r["final_error"]
            return (r["status"] == "ok", -(err if math.isfinite(err) else math.inf))

        ranked = sorted(group, key=badness)
        by_error = sorted(
            group, key=lambda r: r["final_error"] if math.isfinite(r["final_error"]) else math.inf
        )
        chosen[f"{scenario} {plan} worst"] = ranked[0]
        chosen[f"{scenario} {plan} typical"] = by_error[len(by_error) // 2]
    return chosen


def report_suite(
    store: ResultStore,
    out: str | Path,
    *,
    videos: bool = True,
    ompl: str | Path | None = None,
    progress: bool = False,
) -> dict[str, Path]:
    """Write the report of the suite in ``store`` to ``out``; returns the files written.

    Raises:
        RuntimeError: a re-simulated rollout does not reproduce its stored metrics.
    """
    from wf_mujoco.assembly import render_run
    from wf_mujoco.evaluation.resim import resimulate

    info = store.suite_info()
    spec = store.suite_spec()  # from the database alone: scenario files may be gone
    rows = store.rows()
    out = Path(out)
    links: dict[str, str] = {}
    if videos:
        for label, row in pick_videos(rows).items():
            run, same = resimulate(spec, row)
            if not same:
                raise RuntimeError(
                    f"{label}: re-simulating cell {row['cell']} rollout {row['index']} "
                    f"(seed {row['seed']}) did not reproduce its stored metrics"
                )
            name = "videos/" + "_".join(label.split()) + ".mp4"
            render_run(
                run, out / name, camera="top", fps=10, width=256, height=192, progress=progress
            )
            links[f"{label}: {row['outcome']}, final error {row['final_error']:.3g}"] = name
    files = write_report(
        rows, out, suite_name=info["name"], spec_text=info["spec_text"], videos=links
    )
    for name in links.values():
        files[name] = out / name
    if ompl:
        files["ompl"] = write_ompl_benchmark_log(rows, ompl, suite_name=info["name"])
    return files
