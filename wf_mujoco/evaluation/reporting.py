"""``wf-mujoco suite report``: a stored suite's report, with re-simulated videos.

For each (scenario, plan), the worst rollout (largest final error; failures first) and a
typical one (the median final error) are re-simulated from their recorded seeds alone,
checked to reproduce the stored metrics, and rendered; the report lists them. With
``ompl``, the suite is also written as an OMPL benchmark log (:func:`write_suite_ompl_log`).
"""

from __future__ import annotations

import datetime
import math
from pathlib import Path

from wf_mujoco.evaluation.report import write_ompl_benchmark_log, write_report
from wf_mujoco.evaluation.store import ResultStore
from wf_mujoco.paths import inside, safe_name
from wf_mujoco.planning.ompl_log import cpu_info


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


def video_name(label: str) -> str:
    """The file of a video, relative to the report's directory: ``videos/<name>.mp4``.

    ``label`` holds the scenario and plan names of a suite spec (from a database that
    may have been mailed in), so it is made one safe file-name component
    (:func:`wf_mujoco.paths.safe_name`): ``bug-trap open-loop worst`` gives
    ``videos/bug-trap_open-loop_worst.mp4``, and no label leaves ``videos/``. Words with
    other characters (``_`` included, so ``a b`` and ``a_b`` stay apart) get a hash.
    """
    words = label.split(" ")
    if all(w and safe_name(w) == w and "_" not in w for w in words):
        return f"videos/{'_'.join(words)}.mp4"
    return f"videos/{safe_name(label)}.mp4"


def report_suite(
    store: ResultStore,
    out: str | Path,
    *,
    videos: bool = True,
    ompl: str | Path | None = None,
    progress: bool = False,
) -> dict[str, Path]:
    """Write the report of the suite in ``store`` to ``out``; returns the files written.

    Every file name made from the stored spec's names is sanitised and checked to land
    inside ``out`` (see :func:`video_name` and :func:`~wf_mujoco.evaluation.report.write_report`).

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
            name = video_name(label)
            render_run(
                run,
                inside(out, name),
                camera="top",
                fps=10,
                width=256,
                height=192,
                progress=progress,
            )
            links[f"{label}: {row['outcome']}, final error {row['final_error']:.3g}"] = name
    files = write_report(
        rows, out, suite_name=info["name"], spec_text=info["spec_text"], videos=links
    )
    for name in links.values():
        files[name] = out / name
    if ompl:
        files["ompl"] = write_suite_ompl_log(store, ompl, rows=rows)
    return files


def write_suite_ompl_log(
    store: ResultStore, path: str | Path, *, rows: list[dict] | None = None
) -> Path:
    """Write the suite in ``store`` as an OMPL benchmark log at ``path``; returns it.

    From the database alone: the time limit is the suite's horizon (each scenario's own
    where the suite sets none; the largest of them), a rollout's time is charged in its
    scenario's control periods, the seed is the suite's seed and each run's ``seed`` its
    world seed; the setup block is the suite's specification, and the host, CPU block
    and date are the machine and time the suite was started on.
    """
    info = store.suite_info()
    spec = store.suite_spec()
    rows = store.rows() if rows is None else rows
    worlds = {name: spec.scenario(name).true_world for name in {r["scenario"] for r in rows}}
    machine = info.get("machine") or {}
    return write_ompl_benchmark_log(
        rows,
        path,
        suite_name=info["name"],
        setup=info["spec_text"],
        control_period={name: w.control_period for name, w in worlds.items()},
        horizon={name: spec.horizon or w.horizon for name, w in worlds.items()},
        seed=spec.seed,
        runs_per_planner=spec.rollouts,
        host=machine.get("hostname"),
        start_time=_started(info.get("created")),
        cpu=cpu_info(machine) if machine else None,
    )


def _started(created: str | None) -> datetime.datetime | None:
    """When the suite was started (the store's ISO time, UTC), or None if unknown."""
    try:
        return datetime.datetime.fromisoformat(created) if created else None
    except ValueError:
        return None
