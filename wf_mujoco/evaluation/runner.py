"""Running a suite: tasks of batched worlds, on local processes or a Dask cluster.

A task is up to ``spec.batch`` rollouts of one cell, run together in one
:class:`~wf_mujoco.sim.batch.BatchedWorlds`. Workers return rows; the parent writes each
task's rows to the :class:`~wf_mujoco.evaluation.store.ResultStore` in one transaction
as it finishes. A rerun on the same database skips the rollouts already stored, so an
interrupted or killed run resumes without losing or repeating any. Every rollout's
world seed comes from (suite seed, cell, index): the results are the same with one
worker, several, or Dask. Tasks are made as they are submitted (:func:`iter_tasks`), a
few per worker at a time, so memory does not grow with the number of rollouts.

Each task carries its suite whole (:class:`SuitePayload`: the spec's text, every
scenario's bundle, the plugins to import and the versions to have), so a worker on
another machine reads no file. A worker checks the plugins and versions before its first
task (:mod:`.workers`); one that cannot import a plugin ends the run with one line naming
it and the plugin. On Dask, every worker is asked the same before anything is submitted,
and a run left without any worker for ``worker_timeout`` seconds stops. A LocalCluster
(``dask_local``) listens on 127.0.0.1 only, its dashboard too (:data:`DASHBOARD`): it has
no authentication.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wf_mujoco.errors import WfError
from wf_mujoco.evaluation.metrics import rollout_metrics, suite_status
from wf_mujoco.evaluation.records import ROW_KEYS
from wf_mujoco.evaluation.spec import SuiteSpec, load_suite_text
from wf_mujoco.evaluation.workers import (
    Plugins,
    WorkerError,
    check_dask_workers,
    check_shippable,
    check_worker,
    plugin_names,
)

WORKER_TIMEOUT = 60.0
"""s a Dask run waits with no worker at all (none joined yet, or every one gone) before
it stops with an error."""

DASHBOARD = "127.0.0.1:8787"
"""Where a LocalCluster's dashboard listens: loopback only, as it has no authentication
(from another machine: ``ssh -L 8787:127.0.0.1:8787 HOST``, then localhost:8787)."""

IN_FLIGHT_PER_THREAD = 2
"""Tasks kept submitted per worker thread: enough to keep every worker busy, few enough
that memory does not grow with the suite and an interrupt loses little."""


@dataclass(frozen=True)
class Task:
    """Rollouts ``indices`` of cell number ``cell`` of the suite."""

    cell: int
    indices: tuple[int, ...]


def iter_tasks(spec: SuiteSpec, done: set[tuple[str, int]]) -> Iterator[Task]:
    """The tasks of every rollout not yet in ``done`` (``(cell key, index)`` pairs), made
    as they are asked for: memory holds one task, however many rollouts the suite has."""
    for c, cell in enumerate(spec.cells()):
        task: list[int] = []
        for i in range(spec.rollouts):
            if (cell.key, i) in done:
                continue
            task.append(i)
            if len(task) == spec.batch:
                yield Task(c, tuple(task))
                task = []
        if task:
            yield Task(c, tuple(task))


def plan_tasks(spec: SuiteSpec, done: set[tuple[str, int]]) -> list[Task]:
    """:func:`iter_tasks` as a list."""
    return list(iter_tasks(spec, done))


def rollouts_left(spec: SuiteSpec, done: set[tuple[str, int]]) -> int:
    """How many rollouts of ``spec`` are not in ``done``, without listing them."""
    keys = {cell.key for cell in spec.cells()}
    stored = sum(1 for key, i in done if key in keys and 0 <= i < spec.rollouts)
    return spec.total - stored


@dataclass(frozen=True)
class SuitePayload:
    """A suite as shipped to workers with each task: everything to re-parse and run it
    without reading a file.

    Attributes:
        text, origin: the spec's TOML and where it came from (for messages).
        bundles: ``(scenarios entry, ScenarioBundle JSON)`` of every scenario.
        plugins: ``(kind, name)`` of every plan, filter and mismatch to resolve.
        versions: ``(package, version)`` the workers must have (:data:`.workers.CHECKED_PACKAGES`).
    """

    text: str
    origin: str
    bundles: tuple[tuple[str, str], ...]
    plugins: Plugins
    versions: tuple[tuple[str, str | None], ...]

    @classmethod
    def of(cls, spec: SuiteSpec) -> SuitePayload:
        """The payload of ``spec``, with this process's versions."""
        from wf_mujoco.evaluation import workers  # by module: tests replace runtime_versions

        return cls(
            spec.text,
            spec.source,
            tuple((s.ref, s.bundle.to_json()) for s in spec.sources),
            plugin_names(spec),
            tuple(sorted(workers.runtime_versions().items())),
        )


@lru_cache(maxsize=8)
def _spec(payload: SuitePayload) -> SuiteSpec:
    """The suite of ``payload``, parsed once per process (from the payload alone)."""
    from wf_mujoco.scenarios.bundle import ScenarioBundle

    bundles = {ref: ScenarioBundle.from_json(b) for ref, b in payload.bundles}
    return load_suite_text(payload.text, origin=payload.origin, bundles=bundles)


def run_task(payload: SuitePayload, task: Task, trajectories: str | None = None) -> list[dict]:
    """Run one task and return its rows (one per rollout); never raises for a rollout.

    Args:
        payload: the suite (:meth:`SuitePayload.of`); workers re-parse it, reading no file.
        task: the cell and rollout indices.
        trajectories: directory for ``.npz`` records (per ``keep_trajectories``), or None.

    Raises:
        WorkerError: this process cannot import one of the suite's plugins, or has other
            versions than the suite's process: no row of the suite can be trusted here.
    """
    from wf_mujoco.assembly.cells import run_cell

    # Before the spec is parsed: parsing resolves the plugins too, and its error would
    # not say which worker lacks them.
    check_worker(payload.plugins, dict(payload.versions))
    spec = _spec(payload)
    cell = spec.cells()[task.cell]
    seeds = [spec.seed_of(cell, i) for i in task.indices]
    base = {
        "cell": cell.key,
        **cell.fields,
        "trajectory": None,
    }
    t0 = time.perf_counter()
    try:
        sc = spec.scenario(cell.scenario)
        ran = run_cell(
            sc,
            cell.plan_entry.name,
            cell.plan_entry.params,
            cell.filter,
            cell.spec,
            seeds,
            horizon=spec.horizon,
            wall_limit=spec.time_limit,
            info=[
                {"suite": spec.name, "cell": cell.key, "index": i, "seed": s}
                for i, s in zip(task.indices, seeds, strict=True)
            ],
            cache_key=spec.bundles[cell.scenario].digest,  # the text, not the name
        )
    except Exception as exc:  # a cell that cannot even start: every rollout is an error
        reason = f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:500]
        wall = (time.perf_counter() - t0) / len(task.indices)
        return [
            _error_row(base, i, s, reason, wall) for i, s in zip(task.indices, seeds, strict=True)
        ]
    wall = (time.perf_counter() - t0) / len(task.indices)
    reference = ran.reference
    rows = []
    for i, seed, r, sample in zip(task.indices, seeds, ran.rollouts, ran.samples, strict=True):
        status = suite_status(r)
        row = base | {
            "index": i,
            "seed": seed,
            "status": status,
            "outcome": r.status,
            "reason": r.reason,
            "steps": r.steps,
            "wall_time": wall,
            "mismatch_values": sample.to_dict(),
            "plan_info": row_plan_info(r.info.get("plan_info")),
        }
        # Metrics the spec does not ask for are stored as NaN (the columns always exist).
        row |= {
            k: (v if k in spec.metrics else float("nan"))
            for k, v in rollout_metrics(r, sc, reference).items()
        }
        keep = spec.keep_trajectories
        if trajectories and (keep == "all" or (keep == "failed" and status != "ok")):
            r.info["mismatch_values"] = sample.to_dict()
            row["trajectory"] = str(r.save(Path(trajectories) / f"c{task.cell:04d}_i{i:04d}.npz"))
        rows.append(row)
    return rows


def row_plan_info(info: dict | None) -> dict | None:
    """What a suite row keeps of a rollout's ``plan_info``: all but the per-period lists
    (``statuses``; the saved trajectory keeps them), or None when the plan recorded none."""
    if not info:
        return None
    return {k: v for k, v in info.items() if not isinstance(v, list)}


def _error_row(base: dict, index: int, seed: int, reason: str, wall: float) -> dict:
    from wf_mujoco.evaluation.records import METRICS

    return (
        base
        | {
            "index": index,
            "seed": seed,
            "status": "error",
            "outcome": "error",
            "reason": reason,
            "steps": 0,
            "wall_time": wall,
            "mismatch_values": {},
            "plan_info": None,
        }
        | dict.fromkeys(METRICS, float("nan"))
    )


@dataclass
class RunStats:
    """What a run did.

    Attributes:
        ran: rollouts this run ran (and offered to the store).
        written: rows this run inserted (the sum of :meth:`ResultStore.write`); fewer than
            ``ran`` where another process stored the same rollouts first, or where a
            (cell, index) came twice in this run (two cells of the spec with one key).
        repeated: rollouts whose (cell, index) this run had already offered.
        seconds, storage_seconds: s in total and in ``ResultStore.write``.
        interrupted: stopped by Ctrl-C.
    """

    written: int = 0
    seconds: float = 0.0
    storage_seconds: float = 0.0
    interrupted: bool = False
    ran: int = 0
    repeated: int = 0

    @property
    def already_stored(self) -> int:
        """Rollouts this run ran whose rows another process had stored first (kept, not
        replaced)."""
        return self.ran - self.written - self.repeated

    def summary(self, name: str, db: str | Path) -> str:
        """One line for the end of a run, e.g. ``quick: 216 rollouts run in 80.2 s (storage
        0.3 %), 216 new rows in results.db``; rollouts another process stored first are
        named: ``..., 0 new rows in results.db (216 already stored by another process)``."""
        share = self.storage_seconds / self.seconds if self.seconds else 0.0
        line = (
            f"{name}: {self.ran} rollouts run in {self.seconds:.1f} s "
            f"(storage {100 * share:.1f} %), {self.written} new rows in {db}"
        )
        if self.already_stored:
            line += f" ({self.already_stored} already stored by another process)"
        if self.repeated:
            line += f" ({self.repeated} repeated a (cell, index) of this run, stored once)"
        return line


def run_suite(
    spec: SuiteSpec,
    db: str | Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    dask_local: int | None = None,
    dashboard: str | None = DASHBOARD,
    progress: bool = True,
    worker_timeout: float = WORKER_TIMEOUT,
) -> RunStats:
    """Run every rollout of ``spec`` not yet in the database ``db``; resume-safe.

    Args:
        spec: the suite.
        db: the SQLite results file (created if absent; a different suite, or a scenario
            changed since the run started, is refused).
        workers: local worker processes (1: run in this process).
        scheduler: address of a running Dask scheduler (``tcp://host:8786``).
        dask_local: start a Dask LocalCluster with this many worker processes (≥ 1).
        dashboard: ``host:port`` the LocalCluster's dashboard listens on (default
            :data:`DASHBOARD`, loopback only; another port is taken if it is busy), or
            None for no dashboard; where it listens is printed to stderr.
        progress: show a progress bar with rate and ETA.
        worker_timeout: s a Dask run waits with no worker (default :data:`WORKER_TIMEOUT`,
            60 s) before it stops with an error.

    Raises:
        ConfigError: workers or dask_local below 1, both a scheduler and dask_local; a
            plan, filter or mismatch registered only in this process while the run uses
            other processes (workers > 1 or Dask).
        WfError: a worker cannot import a plugin or has other versions (one line naming
            the worker); a worker died; a Dask run without workers for ``worker_timeout``.

    Ctrl-C stops cleanly: what finished is kept, the rest is redone by the next run.
    """
    from tqdm import tqdm

    from wf_mujoco.evaluation.store import ResultStore

    t0 = time.perf_counter()
    stats = RunStats()
    db = Path(db)
    _check_backend(workers, scheduler, dask_local)
    if scheduler or dask_local:
        check_shippable(plugin_names(spec), "Dask")
    elif workers > 1:
        check_shippable(plugin_names(spec), "spawned")
    traj_dir = None if spec.keep_trajectories == "none" else str(db.with_suffix(".trajectories"))
    with ResultStore(db) as store:
        store.open_suite(
            spec.name, spec.text, spec.hash, expected_total=spec.total, scenarios=spec.sources
        )
        done = store.done()
        todo = rollouts_left(spec, done)
        tasks = iter_tasks(spec, done)
        bar = tqdm(total=todo, desc=spec.name, unit="rollout", disable=not progress, smoothing=0.1)
        results = _results(
            SuitePayload.of(spec),
            tasks,
            traj_dir,
            workers,
            scheduler,
            dask_local,
            worker_timeout,
            dashboard,
        )
        offered: set[tuple[str, int]] = set()
        try:
            for rows in results:
                ts = time.perf_counter()
                stats.written += store.write(rows)  # rows new: another process may race
                stats.storage_seconds += time.perf_counter() - ts
                stats.ran += len(rows)
                keys = [(r["cell"], r["index"]) for r in rows]
                stats.repeated += sum(k in offered for k in keys)
                offered.update(keys)
                bar.update(len(rows))
        except KeyboardInterrupt:
            stats.interrupted = True
        except WorkerError as exc:  # rerunning does not help: the worker must be fixed
            raise WfError(" ".join(str(exc).split())) from None
        except Exception as exc:  # a worker died (killed, out of memory, a crash in C)
            from concurrent.futures.process import BrokenProcessPool

            what = "a worker process died" if isinstance(exc, BrokenProcessPool) else str(exc)
            raise WfError(
                f"{spec.name}: {what}; {stats.written} rollouts of this run are stored, the "
                "ones in flight are not: run the same command again to redo them"
            ) from None
        finally:
            results.close()
            bar.close()
    stats.seconds = time.perf_counter() - t0
    return stats


def _check_backend(workers: int, scheduler: str | None, dask_local: int | None) -> None:
    """ConfigError (one line) for a worker count below 1 or two backends at once."""
    from wf_mujoco.errors import ConfigError

    for name, value in (("workers", workers), ("dask_local", dask_local)):
        if value is not None and (isinstance(value, bool) or int(value) != value or value < 1):
            raise ConfigError(f"{name} must be a whole number ≥ 1, got {value!r}")
    if scheduler and dask_local is not None:
        raise ConfigError("give a Dask scheduler or dask_local, not both")


def _results(
    payload: SuitePayload,
    tasks: Iterable[Task],
    traj_dir: str | None,
    workers: int,
    scheduler: str | None,
    dask_local: int | None,
    worker_timeout: float = WORKER_TIMEOUT,
    dashboard: str | None = None,
) -> Iterator[list[dict]]:
    """Rows of each task as it completes, from the chosen backend."""
    if scheduler or dask_local:
        yield from _dask(payload, tasks, traj_dir, scheduler, dask_local, worker_timeout, dashboard)
    elif workers <= 1:
        for task in tasks:
            yield run_task(payload, task, traj_dir)
    else:
        yield from _pool(payload, tasks, traj_dir, workers)


def _pool(payload, tasks, traj_dir, workers) -> Iterator[list[dict]]:
    import multiprocessing

    # spawn: MuJoCo's and numpy's thread pools do not survive fork safely.
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    pending: set[Future] = set()
    queue = iter(tasks)

    def submit(task: Task) -> Future:
        return pool.submit(run_task, payload, task, traj_dir)

    try:
        _fill(pending, queue, submit, 2 * workers)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            _fill(pending, queue, submit, 2 * workers)
            for future in finished:
                yield future.result()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _fill(pending: set, queue: Iterator[Task], submit: Callable[[Task], Any], size: int) -> None:
    """Keep ``size`` tasks in flight, so an interrupt loses little."""
    while len(pending) < size:
        task = next(queue, None)
        if task is None:
            return
        pending.add(submit(task))


def _dask(
    payload, tasks, traj_dir, scheduler, dask_local, worker_timeout, dashboard=None
) -> Iterator[list[dict]]:
    import sys

    from dask.distributed import Client, LocalCluster
    from dask.distributed import wait as dask_wait

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout=worker_timeout)
        where = f"the scheduler {scheduler}"
    else:
        cluster = LocalCluster(
            n_workers=int(dask_local),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # the scheduler too: its workers are on this machine
            dashboard_address=dashboard,
            worker_dashboard_address=None,
        )
        client = Client(cluster)
        where = "the local cluster"
        if dashboard is not None:
            print(f"Dask dashboard: {cluster.dashboard_link} (this machine only)", file=sys.stderr)
    try:
        check_dask_workers(
            client, payload.plugins, dict(payload.versions), timeout=worker_timeout, where=where
        )
        queue = iter(tasks)

        def submit(task: Task):
            return client.submit(run_task, payload, task, traj_dir, pure=False)

        def in_flight() -> int:
            threads = sum(client.nthreads().values())
            return IN_FLIGHT_PER_THREAD * max(1, threads)

        pending: set = set()
        _fill(pending, queue, submit, in_flight())
        poll = min(1.0, worker_timeout / 4)
        last_seen = time.monotonic()  # when a worker was last known to be there

        def check_alive() -> None:
            nonlocal last_seen
            if client.nthreads():
                last_seen = time.monotonic()
            elif time.monotonic() - last_seen > worker_timeout:
                # A scheduler keeps the tasks of lost workers for new ones, for ever.
                raise WfError(
                    f"no Dask worker left on {where} for {worker_timeout:g} s "
                    f"(worker_timeout), {len(pending)} tasks waiting"
                )

        while pending:
            try:
                done, pending = dask_wait(pending, timeout=poll, return_when="FIRST_COMPLETED")
                pending = set(pending)
            except TimeoutError:
                done = set()
                check_alive()
            for future in done:
                while True:
                    # A finished task's rows live on its worker until fetched: if the
                    # worker vanishes first, the task is run again, so wait as above.
                    try:
                        rows = future.result(timeout=poll)
                        break
                    except TimeoutError:
                        check_alive()
                last_seen = time.monotonic()
                _fill(pending, queue, submit, in_flight())
                yield rows
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _without_seconds(info: dict) -> dict:
    return {
        k: (_without_seconds(v) if isinstance(v, dict) else v)
        for k, v in info.items()
        if k != "seconds"
    }


def rows_equal(a: Iterable[dict], b: Iterable[dict], *, ignore=("wall_time", "trajectory")) -> bool:
    """Whether two sets of rows hold the same results (NaN equal to NaN; the wall-clock
    ``seconds`` of a ``plan_info`` aside)."""

    def key(rows):
        return sorted(((r["cell"], r["index"]), r) for r in rows)

    for (ka, ra), (kb, rb) in zip(key(a), key(b), strict=True):
        if ka != kb:
            return False
        for k in ROW_KEYS:
            if k in ignore:
                continue
            va, vb = ra[k], rb[k]
            if k == "plan_info" and isinstance(va, dict) and isinstance(vb, dict):
                # wall-clock seconds a plan spent (identifying a model) differ run to run
                va, vb = (_without_seconds(v) for v in (va, vb))
            if isinstance(va, float) and isinstance(vb, float) and np.isnan(va) and np.isnan(vb):
                continue
            if va != vb:
                return False
    return True
