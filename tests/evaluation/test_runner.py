"""Runners: the same results with 1 worker, 2 workers and Dask; resume after SIGKILL."""

from __future__ import annotations

import inspect
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from wf_mujoco import cli
from wf_mujoco.errors import ConfigError, WfError
from wf_mujoco.evaluation import runner
from wf_mujoco.evaluation.runner import RunStats, plan_tasks, rows_equal, run_suite
from wf_mujoco.evaluation.spec import load_suite_text
from wf_mujoco.evaluation.store import ResultStore

SUITE = """\
name = "tiny"
seed = 5
rollouts = 3
batch = 2
horizon = {horizon}
keep_trajectories = "failed"
scenarios = ["bug-trap", "open-field"]
filters = ["auto"]

[[plans]]
name = "tracker"

[[sweeps]]
mismatch = "initial_state_error"
distribution = "normal"
magnitudes = [0.0, 0.3]
"""


def spec(horizon=2.0):
    return load_suite_text(SUITE.format(horizon=horizon), origin="tiny.toml")


def test_same_results_with_one_worker_two_workers_and_dask(tmp_path, capsys):
    s = spec()
    stats = run_suite(s, tmp_path / "w1.db", workers=1, progress=False)
    assert stats.written == s.total == 12
    run_suite(s, tmp_path / "w2.db", workers=2, progress=False)
    run_suite(s, tmp_path / "dask.db", dask_local=2, progress=False)
    assert "Dask dashboard: http://127.0.0.1:" in capsys.readouterr().err
    with (
        ResultStore(tmp_path / "w1.db") as a,
        ResultStore(tmp_path / "w2.db") as b,
        ResultStore(tmp_path / "dask.db") as c,
    ):
        rows = a.rows()
        assert len(rows) == 12
        assert rows_equal(rows, b.rows()) and rows_equal(rows, c.rows())
        assert a.status()["left"] == 0
    failed = [r for r in rows if r["status"] != "ok"]
    assert all(r["trajectory"] and os.path.exists(r["trajectory"]) for r in failed)


def test_only_the_metrics_asked_for_are_recorded(tmp_path):
    s = load_suite_text(
        SUITE.format(horizon=2.0).replace(
            "seed = 5", 'seed = 5\nmetrics = ["success", "path_length"]'
        ),
        origin="m.toml",
    )
    run_suite(s, tmp_path / "m.db", progress=False)
    with ResultStore(tmp_path / "m.db") as store:
        row = store.rows()[0]
    assert row["path_length"] > 0 and row["success"] in (0.0, 1.0)
    assert row["final_error"] != row["final_error"]  # NaN: not asked for


def test_rerun_skips_finished_and_a_different_spec_is_refused(tmp_path):
    db = tmp_path / "r.db"
    run_suite(spec(), db, progress=False)
    again = run_suite(spec(), db, progress=False)
    assert again.written == 0
    with pytest.raises(ConfigError, match=r"differs in horizon \(2.0 → 3.0\); a different spec"):
        run_suite(spec(horizon=3.0), db, progress=False)
    commented = "# the same suite, commented\n" + SUITE.format(horizon=2.0).replace("\n", "  \n")
    assert run_suite(load_suite_text(commented, origin="c"), db, progress=False).written == 0


def racing_writer(monkeypatch, db, reference, tasks_first: int | None) -> None:
    """Make another writer store the rows of the first ``tasks_first`` tasks (all: None)
    of the next run into ``db`` just before the run does, as a second process running the
    same suite would, with the rows that process computed (from ``reference``)."""
    with ResultStore(reference) as store:
        theirs = {(r["cell"], r["index"]): r for r in store.rows()}
    original = runner._results

    def racing(*args, **kwargs):
        for n, rows in enumerate(original(*args, **kwargs)):
            if tasks_first is None or n < tasks_first:
                with ResultStore(db) as other:
                    assert other.write([theirs[r["cell"], r["index"]] for r in rows]) == len(rows)
            yield rows

    monkeypatch.setattr(runner, "_results", racing)


@pytest.mark.parametrize("tasks_first", [1, None])
def test_rows_another_process_stored_first_are_not_counted_as_written(
    tmp_path, monkeypatch, tasks_first
):
    s = spec()
    reference = tmp_path / "ref.db"
    run_suite(s, reference, progress=False)
    db = tmp_path / "race.db"
    racing_writer(monkeypatch, db, reference, tasks_first)
    stats = run_suite(s, db, progress=False)
    theirs = s.batch if tasks_first == 1 else s.total
    assert (stats.ran, stats.written, stats.already_stored) == (12, 12 - theirs, theirs)
    with ResultStore(db) as store, ResultStore(reference) as ref:
        assert store.status()["done"] == 12 and rows_equal(store.rows(), ref.rows())


def test_suite_run_says_how_many_rows_are_new_and_how_many_were_already_stored(
    tmp_path, monkeypatch, capsys
):
    path = tmp_path / "tiny.toml"
    path.write_text(SUITE.format(horizon=2.0))
    reference = tmp_path / "ref.db"
    run_suite(spec(), reference, progress=False)
    db = tmp_path / "race.db"
    racing_writer(monkeypatch, db, reference, None)  # a second process ran it all first
    args = ["suite", "run", str(path), "--db", str(db), "--workers", "1", "--no-progress"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out.strip()
    assert out.startswith("tiny: 12 rollouts run in ")
    assert out.endswith(f", 0 new rows in {db} (12 already stored by another process)")
    monkeypatch.undo()
    assert cli.main(args) == 0  # nothing left: nothing run, nothing stored
    out = capsys.readouterr().out.strip()
    assert out.startswith("tiny: 0 rollouts run in ") and out.endswith(f", 0 new rows in {db}")


def test_a_spec_whose_cells_collide_is_refused_before_anything_runs(tmp_path):
    # open-field's "auto" filter is "perfect": the two filters would give one cell key, and
    # the suite would never finish (its status "left" stuck above 0)
    text = SUITE.format(horizon=1.0).replace('filters = ["auto"]', 'filters = ["perfect", "auto"]')
    with pytest.raises(ConfigError, match="'perfect' and 'auto' are both 'perfect' on scenario"):
        load_suite_text(text.replace('["bug-trap", "open-field"]', '["open-field"]'), origin="t")


def test_tasks_are_made_as_they_are_asked_for():
    text = SUITE.format(horizon=1.0).replace("rollouts = 3", "rollouts = 250000")
    s = load_suite_text(text, origin="t")  # 4 cells: a million rollouts
    assert s.total == 1_000_000
    tasks = runner.iter_tasks(s, {(s.cells()[0].key, 0)})
    assert inspect.isgenerator(tasks)
    assert next(tasks) == runner.Task(0, (1, 2)) and next(tasks) == runner.Task(0, (3, 4))
    done = {(s.cells()[0].key, 0), (s.cells()[1].key, 7), ("a cell of no spec", 1)}
    assert runner.rollouts_left(s, done) == 1_000_000 - 2
    small = spec()
    assert plan_tasks(small, set()) == list(runner.iter_tasks(small, set()))


@pytest.mark.parametrize(
    ("backend", "message"),
    [
        ({"workers": 0}, "workers must be a whole number ≥ 1, got 0"),
        ({"dask_local": 0}, "dask_local must be a whole number ≥ 1, got 0"),
        ({"dask_local": -1}, "dask_local must be a whole number ≥ 1, got -1"),
        ({"scheduler": "tcp://127.0.0.1:1", "dask_local": 1}, "not both"),
    ],
)
def test_a_backend_without_workers_is_refused_before_the_database(tmp_path, backend, message):
    with pytest.raises(ConfigError, match=message):
        run_suite(spec(), tmp_path / "r.db", progress=False, **backend)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("dashboard", "printed"), [("127.0.0.1:8787", True), (None, False)])
def test_the_local_cluster_listens_on_loopback_only(
    tmp_path, monkeypatch, capsys, dashboard, printed
):
    import dask.distributed

    seen = {}

    class Cluster:
        dashboard_link = "http://127.0.0.1:8787/status"

        def __init__(self, **kwargs):
            seen.update(kwargs)

        def close(self):
            seen["closed"] = True

    class Client:
        def __init__(self, cluster):
            raise RuntimeError("no cluster in this test")

    monkeypatch.setattr(dask.distributed, "LocalCluster", Cluster)
    monkeypatch.setattr(dask.distributed, "Client", Client)
    with pytest.raises(WfError, match="no cluster in this test"):
        run_suite(spec(), tmp_path / "r.db", dask_local=1, dashboard=dashboard, progress=False)
    assert seen["host"] == "127.0.0.1" and seen["dashboard_address"] == dashboard
    assert seen["worker_dashboard_address"] is None
    assert runner.DASHBOARD == "127.0.0.1:8787"


def test_run_stats_summary():
    stats = RunStats(written=216, seconds=80.24, storage_seconds=0.2406, ran=216)
    assert stats.summary("quick", "results.db") == (
        "quick: 216 rollouts run in 80.2 s (storage 0.3 %), 216 new rows in results.db"
    )
    stats = RunStats(written=0, seconds=80.24, storage_seconds=0.2406, ran=216)
    assert stats.summary("quick", "r.db").endswith(
        ", 0 new rows in r.db (216 already stored by another process)"
    )
    stats = RunStats(written=24, seconds=1.0, ran=32, repeated=8)
    assert stats.already_stored == 0
    assert stats.summary("s", "r.db").endswith(
        ", 24 new rows in r.db (8 repeated a (cell, index) of this run, stored once)"
    )
    assert RunStats().summary("s", "r.db") == (
        "s: 0 rollouts run in 0.0 s (storage 0.0 %), 0 new rows in r.db"
    )


def test_tasks_cover_what_is_left():
    s = spec()
    done = {(s.cells()[0].key, 0), (s.cells()[0].key, 2)}
    tasks = plan_tasks(s, done)
    assert sum(len(t.indices) for t in tasks) == s.total - 2
    assert tasks[0].cell == 0 and tasks[0].indices == (1,)


def _count(db) -> int:
    try:
        with sqlite3.connect(db, timeout=5) as conn:
            return conn.execute("SELECT COUNT(*) FROM rollouts").fetchone()[0]
    except sqlite3.Error:
        return 0


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_a_killed_run_resumes_with_every_rollout_exactly_once(tmp_path, sig):
    path = tmp_path / "tiny.toml"
    path.write_text(SUITE.format(horizon=6.0).replace("batch = 2", "batch = 1"))
    db = tmp_path / "k.db"
    cmd = [sys.executable, "-m", "wf_mujoco.cli", "suite", "run", str(path), "--db", str(db)]
    cmd += ["--workers", "1", "--no-progress"]
    # SIGINT as a terminal sends it: a test run started in the background (`cmd &` in a
    # script) ignores SIGINT, a child would inherit that, and Python then installs no
    # KeyboardInterrupt handler at all.
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 120
    while _count(db) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, sig)
    out, _ = proc.communicate(timeout=60)
    kept = _count(db)
    assert 3 <= kept < 12, kept
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and b"resume" in out
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    with ResultStore(db) as store:
        rows = store.rows()
        assert len(rows) == 12 and len({(r["cell"], r["index"]) for r in rows}) == 12
        assert store.status()["left"] == 0
    reference = tmp_path / "ref.db"
    run_suite(load_suite_text(path.read_text(), origin=str(path)), reference, progress=False)
    with ResultStore(reference) as ref:
        assert rows_equal(rows, ref.rows())


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def test_a_dead_worker_loses_only_its_rollouts_in_flight(tmp_path):
    """A worker process killed mid-run: one clear error, finished rows kept, a rerun completes."""
    path = tmp_path / "tiny.toml"
    path.write_text(SUITE.format(horizon=6.0).replace("batch = 2", "batch = 1"))
    db = tmp_path / "d.db"
    cmd = [sys.executable, "-m", "wf_mujoco.cli", "suite", "run", str(path), "--db", str(db)]
    cmd += ["--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while _count(db) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    workers = _children(proc.pid)
    assert proc.poll() is None and workers, "the run finished before a worker could be killed"
    for child in workers:  # the pool's processes (and its resource tracker)
        os.kill(child, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and b"run the same command again" in err
    kept = _count(db)
    assert 2 <= kept < 12
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    with ResultStore(db) as store:
        rows = store.rows()
        assert len(rows) == 12 and len({(r["cell"], r["index"]) for r in rows}) == 12


def test_a_rollout_that_raises_is_stored_as_an_error_and_the_suite_goes_on(tmp_path):
    text = SUITE.format(horizon=2.0).replace(
        '[[plans]]\nname = "tracker"',
        '[[plans]]\nname = "tracker"\n\n[[plans]]\nname = "planner"\nlabel = "bad-pd"\n'
        'params = { planner = "rrt", iterations = 1 }',  # one RRT iteration cannot solve it
    )
    text = text.replace('["bug-trap", "open-field"]', '["bug-trap"]')
    s = load_suite_text(text, origin="t.toml")
    run_suite(s, tmp_path / "e.db", progress=False)
    with ResultStore(tmp_path / "e.db") as store:
        rows = store.rows()
    bad = [r for r in rows if r["plan"] == "bad-pd"]
    good = [r for r in rows if r["plan"] == "tracker"]
    assert len(bad) == len(good) == 6
    assert {r["status"] for r in bad} == {"error"}
    assert bad[0]["reason"].startswith("InfeasibleProblemError")
    assert all(r["status"] in ("ok", "failed") for r in good)
