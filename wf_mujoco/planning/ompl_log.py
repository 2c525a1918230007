"""OMPL benchmark logs: the text format, and planner runs written in it.

The format is the one OMPL's ``Benchmark::saveResultsToStream`` writes and
``ompl.tools.readBenchmarkLog`` (``ompl_benchmark_statistics.py``, hence Planner Arena)
reads. The format helpers here — value formatting, SQL names and types, the header and
the planner blocks — are shared with
:func:`wf_mujoco.evaluation.report.write_ompl_benchmark_log`, which writes suites (each
cell a planner). :func:`write_planning_log` writes planner runs: each planner is a
planner and each run one ``solve`` call, with :data:`RUN_PROPERTIES`; ``status`` is an
enum over the Solution statuses.

Planner Arena's views (``computeViews``: ``bestPlannerConfigsPerExperiment`` and
``bestPlannerConfigs``) average the run properties ``solved`` and ``time``, so both
writers give every run both. ``time`` is the time the run used, as OMPL records it (for
a run its budget stopped, about the header's time limit); it is empty only where a
caller gives the suite writer neither a control period nor a horizon.
"""

from __future__ import annotations

import datetime
import math
import os
import platform
import re
import socket
import sqlite3
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from wf_mujoco import __version__
from wf_mujoco.planning.base import STATUSES, Solution

__all__ = [
    "OMPL_EXPERIMENT_COLUMNS",
    "PLANNER_ARENA_TABLES",
    "RUN_PROPERTIES",
    "cpu_info",
    "experiment_properties",
    "log_header",
    "ompl_value",
    "planner_block",
    "property_value",
    "read_with_ompl",
    "run_record",
    "save_log",
    "sql_name",
    "sql_type",
    "token",
    "write_planning_log",
]

OMPL_EXPERIMENT_COLUMNS = frozenset(
    {
        "id",
        "name",
        "totaltime",
        "timelimit",
        "memorylimit",
        "runcount",
        "version",
        "hostname",
        "cpuinfo",
        "date",
        "seed",
        "setup",
    }
)
"""Columns ``ompl_benchmark_statistics.py`` puts in its experiments table itself, so
experiment properties may not use these names."""


def ompl_value(value: object) -> str:
    """One value of a run line: booleans as 0/1, NaN/inf/None empty (the parser's NULL)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def sql_name(name: str) -> str:
    """``name`` as an SQL column name (what the parser's ``ALTER TABLE ... ADD`` needs)."""
    ident = re.sub(r"\W+", "_", str(name)).strip("_") or "property"
    return f"p_{ident}" if ident[0].isdigit() else ident


def sql_type(value: object) -> str:
    """The SQL type of an experiment property's value."""
    if isinstance(value, bool):
        return "BOOLEAN"
    if isinstance(value, int | np.integer):
        return "INTEGER"
    if isinstance(value, float | np.floating):
        return "REAL"
    return "TEXT"


def property_value(value: object) -> str:
    """A property's value on one line (the parser splits on the first `` = ``)."""
    if isinstance(value, bool):
        return str(int(value))
    # an empty value would leave no " = " on the line, which the parser needs
    return " ".join(str(value).split()).replace(" = ", "=") or "none"


def token(text: str) -> str:
    """``text`` as one whitespace-free token (the parser keeps a line's last token only)."""
    return "_".join(str(text).split()) or "NO_NAME"


def experiment_properties(
    experiment_info: Mapping[str, object] | None, *, hint: str = ""
) -> dict[str, object]:
    """Experiment properties keyed by :func:`sql_name`, checked against
    :data:`OMPL_EXPERIMENT_COLUMNS`.

    Args:
        experiment_info: name → bool/int/float/str, or None for none.
        hint: appended to the error message, e.g. `` (e.g. suite_seed)``.

    Raises:
        ValueError: a name clashes with a column the parser writes itself.
    """
    info = {sql_name(k): v for k, v in (experiment_info or {}).items()}
    clashes = sorted(set(info) & OMPL_EXPERIMENT_COLUMNS)
    if clashes:
        raise ValueError(
            f"experiment_info keys {', '.join(clashes)} clash with the columns OMPL's parser "
            f"writes itself; rename them{hint}"
        )
    return info


def cpu_info(machine: Mapping[str, object] | None = None) -> str:
    """The text of a log's CPU block (the experiments table's ``cpuinfo``): ``name = value``
    lines of ``machine``, or of this machine (CPU model, cores, platform) when None."""
    if machine is None:
        machine = {
            "cpu": _cpu_model() or platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
        }
    return "".join(f"{k} = {' '.join(str(v).split())}\n" for k, v in machine.items())


def _cpu_model() -> str | None:
    """The CPU's model name from ``/proc/cpuinfo`` (Linux), or None."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            lines = [line for line in f if line.startswith("model name")]
    except OSError:  # not Linux, or no /proc: the log just omits the model
        return None
    if not lines:
        return None
    return lines[0].partition(":")[2].strip() or None


def log_header(
    experiment: str,
    properties: Mapping[str, object],
    *,
    statuses: Sequence[str],
    planners: int,
    runs_per_planner: int,
    time_limit: float,
    total_time: float,
    seed: int = 0,
    setup: str | None = None,
    host: str | None = None,
    start_time: datetime.datetime | None = None,
    cpu: str | None = None,
    memory_limit: float = 0.0,
) -> list[str]:
    """The lines of a log before its planner blocks.

    Args:
        experiment: the experiment's name (made one token).
        properties: experiment properties from :func:`experiment_properties`.
        statuses: the values of the one enum, ``status``.
        planners: how many planner blocks follow.
        runs_per_planner: the largest number of runs of a planner.
        time_limit: seconds allowed per run (the budget).
        total_time: seconds spent collecting the data.
        seed: the benchmark's random seed.
        setup: text of the setup block; ``properties`` as ``name = value`` lines when None.
        host, start_time: where and when it ran; this machine and now by default.
        cpu: text of the CPU block (the optional one after the setup block, e.g.
            :func:`cpu_info`); none when None.
        memory_limit: MB allowed per run; 0 for none.
    """
    start = start_time or datetime.datetime.now()
    setup_text = (
        setup if setup is not None else "".join(f"{k} = {v}\n" for k, v in properties.items())
    )
    return [
        f"wf_mujoco version {__version__}",
        f"Experiment {token(experiment)}",
        f"{len(properties)} experiment properties",
        *(f"{k} {sql_type(v)} = {property_value(v)}" for k, v in properties.items()),
        f"Running on {token(host or socket.gethostname())}",
        f"Starting at {start.strftime('%Y-%m-%d %H:%M:%S')}",
        "<<<|",
        *setup_text.rstrip("\n").splitlines(),
        "|>>>",
        *(["<<<|", *cpu.rstrip("\n").splitlines(), "|>>>"] if cpu is not None else []),
        f"{int(seed)} is the random seed",
        f"{float(time_limit)!r} seconds per run",
        f"{float(memory_limit)!r} MB per run",
        f"{int(runs_per_planner)} runs per planner",
        f"{float(total_time)!r} seconds spent to collect the data",
        "1 enum type",
        "status|" + "|".join(statuses),
        f"{int(planners)} planners",
    ]


def planner_block(
    name: str,
    common: Mapping[str, object],
    properties: Sequence[tuple[str, str]],
    runs: Sequence[Sequence[object]],
) -> list[str]:
    """The lines of one planner: its name, common properties, run properties and runs.

    Args:
        name: the planner's name, on one line (callers normalise whitespace).
        common: the planner's common properties, name → value.
        properties: the run properties as ``(name, SQL type)``.
        runs: per run, its values in the order of ``properties`` (None for no value).
    """
    return [
        name,
        f"{len(common)} common properties",
        *(f"{k} = {property_value(v)}" for k, v in common.items()),
        f"{len(properties)} properties for each run",
        *(f"{p} {t}" for p, t in properties),
        f"{len(runs)} runs",
        *("".join(f"{ompl_value(v)}; " for v in run) for run in runs),
        ".",
    ]


def save_log(path: str | Path, lines: Sequence[str]) -> Path:
    """Write ``lines`` as a log file (UTF-8, parent directories created); returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


RUN_PROPERTIES = (
    ("time", "REAL"),
    ("solved", "BOOLEAN"),
    ("status", "ENUM"),
    ("seed", "INTEGER"),
    ("time to first solution", "REAL"),
    ("solution cost", "REAL"),
    ("solution segments", "INTEGER"),
    ("graph states", "INTEGER"),
    ("iterations", "INTEGER"),
    ("collision checks", "INTEGER"),
)
"""Properties of each run, as ``(name, SQL type)``: ``time`` is the wall time of the
run [s], ``seed`` the seed of its random generator, ``solution cost`` its duration [s]
(empty when unsolved)."""


def run_record(
    solution: Solution, *, time: float | None = None, seed: int | None = None
) -> dict[str, object]:
    """The :data:`RUN_PROPERTIES` of one run from its Solution (``time`` defaults to the
    planner's own ``stats.time``; ``seed`` is the seed the run's generator was made from)."""
    s = solution.stats
    return {
        "time": float(s.time if time is None else time),
        "solved": solution.solved,
        "status": solution.status,
        "seed": seed,
        "time to first solution": s.time_to_first,
        "solution cost": solution.cost if solution.solved else None,
        "solution segments": len(solution.durations) if solution.solved else None,
        "graph states": s.nodes,
        "iterations": s.iterations,
        "collision checks": s.collision_checks,
    }


def write_planning_log(
    path: str | Path,
    experiment: str,
    runs: Mapping[str, Sequence[Mapping[str, object]]],
    *,
    time_limit: float,
    seed: int = 0,
    experiment_info: Mapping[str, object] | None = None,
    setup: str | None = None,
    host: str | None = None,
    start_time: datetime.datetime | None = None,
    cpu: str | None = None,
) -> Path:
    """Write ``runs`` (planner name → run records with :data:`RUN_PROPERTIES` keys,
    missing keys empty) as one OMPL benchmark log; returns its path.

    A run without a ``time`` is charged ``time_limit``, the whole budget, so Planner
    Arena's mean times count it; ``solved`` missing is false.

    Args:
        experiment: the experiment's name (the problem).
        time_limit: seconds allowed per run (the planners' budget).
        seed: the benchmark's seed (each run's own is its ``seed`` property).
        experiment_info: experiment properties (name → bool/int/float/str).
        setup: text of the setup block; ``experiment_info`` as lines when omitted.
        host, start_time, cpu: see :func:`log_header`.
    """
    if not runs or not any(runs.values()):
        raise ValueError("no runs to write; OMPL logs need at least one run")
    info = experiment_properties(experiment_info)
    runs = {
        name: [
            {**r, "time": _time(r.get("time"), time_limit), "solved": bool(r.get("solved"))}
            for r in records
        ]
        for name, records in runs.items()
    }
    total = sum(float(r["time"]) for rs in runs.values() for r in rs)
    out = log_header(
        experiment,
        info,
        statuses=STATUSES,
        planners=sum(1 for v in runs.values() if v),
        runs_per_planner=max(len(v) for v in runs.values()),
        time_limit=time_limit,
        total_time=total,
        seed=seed,
        setup=setup,
        host=host,
        start_time=start_time,
        cpu=cpu,
    )
    for name, records in runs.items():
        if records:
            values = [[_value(rec, p) for p, _ in RUN_PROPERTIES] for rec in records]
            out += planner_block(" ".join(str(name).split()), {}, RUN_PROPERTIES, values)
    return save_log(path, out)


def _time(value: object, time_limit: float) -> float:
    """A run's time [s]: ``value``, or ``time_limit`` where it is missing or not finite."""
    try:
        t = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float(time_limit)
    return t if math.isfinite(t) else float(time_limit)


def _value(record: Mapping[str, object], prop: str) -> object:
    """A run property's value for the log: statuses as enum indices, floats as floats."""
    v = record.get(prop)
    if prop == "status":
        return STATUSES.index(v) if v in STATUSES else None
    if v is None:
        return None
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


PLANNER_ARENA_TABLES = ("experiments", "plannerConfigs", "enums", "runs", "progress")
"""The tables Planner Arena's ``load_database`` reads whole."""


def read_with_ompl(
    log: str | Path, db: str | Path | None = None
) -> tuple[sqlite3.Connection, dict[str, list[sqlite3.Row]]]:
    """Read ``log`` with OMPL's own parser (``ompl.tools.readBenchmarkLog``, what
    ``ompl_benchmark_statistics.py`` runs) into the sqlite file ``db`` (default: the log's
    name with ``.db``; an existing one is added to, as OMPL does), compute OMPL's views
    (``computeViews``), and return the database
    and the rows of every view and of :data:`PLANNER_ARENA_TABLES`: the check that a log
    works in Planner Arena. Needs ompl (``pip install ompl``; ImportError without it).
    """
    from ompl import tools

    db = Path(log).with_suffix(".db") if db is None else Path(db)
    tools.readBenchmarkLog(str(db), [str(log)], False)
    tools.computeViews(str(db), False)
    conn = sqlite3.connect(db)
    conn.row_factory = sqlite3.Row
    views = [n for (n,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'view'")]
    return conn, {
        name: conn.execute(f"SELECT * FROM {name}").fetchall()
        for name in (*views, *PLANNER_ARENA_TABLES)
    }
