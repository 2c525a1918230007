"""The results store: round trip, resume, status, export, concurrent and killed writers."""

from __future__ import annotations

import csv
import importlib
import importlib.util
import json
import math
import multiprocessing
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import wf_mujoco
from wf_mujoco.errors import ConfigError
from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, ROW_KEYS, STATUSES, cell_key
from wf_mujoco.evaluation.store import EXPORT_SCHEMA_VERSION, ResultStore

HASH = "3f1a9c0e5b7d2468ace13579bdf02468ace13579bdf02468ace13579bdf02468"
OTHER_HASH = "0" * 64

# The child processes import this module, so they run the same store as the test does.
PACKAGE_ROOT = str(Path(wf_mujoco.__file__).resolve().parents[1])

WORKER_SOURCE = '''
"""Writers run in child processes by test_store.py."""

import itertools

from wf_mujoco.evaluation.records import ROW_KEYS
from wf_mujoco.evaluation.store import ResultStore


def row(cell, index):
    r = dict.fromkeys(ROW_KEYS, 0.5)
    r.update(cell=cell, scenario="s", plan="p", filter="f", mismatch="m", distribution="d")
    r.update(index=index, seed=index, status="ok", outcome="goal", reason="", steps=1)
    r.update(mismatch_values={"mass_scale": 1.0}, plan_info=None, trajectory=None)
    return r


def write_each(path, cell, count):
    with ResultStore(path) as store:
        store.open_suite("smoke", "", "0123456789abcdef", expected_total=2 * count)
        for i in range(count):
            store.write([row(cell, i)])


def write_forever(path, cell):
    with ResultStore(path) as store:
        for i in itertools.count():
            store.write([row(cell, i)])
'''


def make_row(index: int = 0, *, magnitude: float = 0.2, status: str = "ok", **values) -> dict:
    """A row of cell open-field|tracker|perfect|mass_scale|uniform|<magnitude>."""
    cell = dict(
        scenario="open-field",
        plan="tracker",
        filter="perfect",
        mismatch="mass_scale",
        distribution="uniform",
        magnitude=magnitude,
    )
    row = {
        "cell": cell_key(cell),
        **cell,
        "index": index,
        "seed": 1000 + index,
        "status": status,
        "outcome": "goal" if status == "ok" else "timeout",
        "reason": "" if status == "ok" else "horizon reached",
        "steps": 120,
        "wall_time": 0.25,
        "mismatch_values": {"mass_scale": 1.0 + 0.01 * index, "friction": 0.8},
        "plan_info": {"solves": index, "status_counts": {"Solve_Succeeded": index}},
        "trajectory": None,
        **{m: float(index) for m in METRICS},
    }
    row.update(values)
    return row


@pytest.fixture
def store(tmp_path):
    with ResultStore(tmp_path / "results.db") as s:
        s.open_suite("smoke", "name = 'smoke'\n", HASH, expected_total=10)
        yield s


@pytest.fixture
def worker(tmp_path, monkeypatch):
    """The writer module, importable here and in spawned children (they inherit sys.path)."""
    folder = tmp_path / "worker"
    folder.mkdir()
    (folder / "_store_worker.py").write_text(WORKER_SOURCE)
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.syspath_prepend(PACKAGE_ROOT)
    importlib.invalidate_caches()
    yield importlib.import_module("_store_worker")
    sys.modules.pop("_store_worker", None)


def same(a: dict, b: dict) -> bool:
    """Rows equal, NaN equal to NaN."""
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y:
            return False
    return True


def test_round_trip_keeps_nan_metrics_and_mismatch_values(store):
    written = [
        make_row(0, time_to_goal=math.nan, nees=math.nan, trajectory="traj/0.npz"),
        make_row(1, status="failed", tracking_error=math.nan),
        make_row(2, magnitude=math.nan, mismatch="none", mismatch_values={}),
    ]
    assert store.write(written) == 3
    read = store.rows()
    assert [list(r) for r in read] == [list(ROW_KEYS)] * 3
    by_index = {(r["cell"], r["index"]): r for r in read}
    for row in written:
        back = by_index[row["cell"], row["index"]]
        assert same(back, row), (back, row)
    assert math.isnan(by_index[written[0]["cell"], 0]["time_to_goal"])
    assert by_index[written[0]["cell"], 0]["mismatch_values"] == {
        "mass_scale": 1.0,
        "friction": 0.8,
    }
    assert isinstance(by_index[written[0]["cell"], 0]["index"], int)


def test_rows_are_ordered_and_filtered_on_cell_keys(store):
    store.write([make_row(i, magnitude=m) for m in (0.4, 0.2) for i in (2, 0, 1)])
    read = store.rows()
    assert [(r["cell"], r["index"]) for r in read] == sorted((r["cell"], r["index"]) for r in read)
    assert [r["index"] for r in store.rows(magnitude=0.2)] == [0, 1, 2]
    assert {r["magnitude"] for r in store.rows(plan="tracker", magnitude=0.4)} == {0.4}
    assert store.rows(plan="nonexistent") == []
    with pytest.raises(ConfigError, match="unknown key 'seed'"):
        store.rows(seed=3)


def test_duplicate_cell_index_is_stored_once_first_write_wins(store):
    assert store.write([make_row(0, steps=1)]) == 1
    assert store.write([make_row(0, steps=2), make_row(1)]) == 1
    assert store.write([make_row(1, steps=3)]) == 0
    rows = store.rows()
    assert [(r["index"], r["steps"]) for r in rows] == [(0, 1), (1, 120)]
    assert store.done() == {(rows[0]["cell"], 0), (rows[0]["cell"], 1)}


def test_write_counts_only_the_rows_it_inserted_when_another_writer_was_first(tmp_path, store):
    with ResultStore(tmp_path / "results.db") as other:  # another process's connection
        assert other.write([make_row(0), make_row(2)]) == 2
    assert store.write([make_row(i, steps=7) for i in range(4)]) == 2
    assert store.write([make_row(i) for i in range(4)]) == 0
    assert [(r["index"], r["steps"]) for r in store.rows()] == [(0, 120), (1, 7), (2, 120), (3, 7)]


def test_rows_with_missing_or_unknown_keys_or_bad_status_are_refused(store):
    missing = make_row(0)
    del missing["nees"]
    with pytest.raises(ConfigError, match="'nees'"):
        store.write([missing])
    with pytest.raises(ConfigError, match="unknown key 'color'"):
        store.write([make_row(0, color="red")])
    with pytest.raises(ConfigError, match="status 'crashed'"):
        store.write([make_row(0, status="crashed")])
    # a batch with one bad row stores none of its rows
    with pytest.raises(ConfigError):
        store.write([make_row(1), make_row(2, status="crashed")])
    assert store.rows() == []


def test_another_spec_is_refused_with_the_fix(tmp_path, store):
    with pytest.raises(ConfigError) as info:
        store.open_suite("other", "name = 'other'\n", OTHER_HASH, expected_total=3)
    assert str(info.value) == (
        f"{tmp_path / 'results.db'} holds results of suite 'smoke' (spec {HASH[:12]}), whose "
        "spec differs in name ('smoke' → 'other'); a different spec cannot be added: use "
        "another --db file or delete it"
    )


def test_a_spec_differing_in_comments_or_layout_only_resumes(tmp_path, store):
    """Identity is the parsed spec: a file written with the text's own hash (or any other)
    resumes with a text that parses alike."""
    store.write([make_row(0)])
    store.close()
    with ResultStore(tmp_path / "results.db") as again:
        again.open_suite(
            "smoke", "# a comment\nname   = 'smoke'  # same\n", OTHER_HASH, expected_total=4
        )
        assert again.status()["total"] == 4 and len(again.rows()) == 1
        assert again.suite_info()["spec_text"] == "name = 'smoke'\n"  # the first, for the record
        with pytest.raises(ConfigError, match=r"differs in rollouts \(\(none\) → 3\)"):
            again.open_suite(
                "smoke", "name = 'smoke'\nrollouts = 3\n", OTHER_HASH, expected_total=4
            )


def test_resume_with_the_same_spec_keeps_rows(tmp_path, store):
    store.write([make_row(0), make_row(1)])
    store.close()
    with ResultStore(tmp_path / "results.db") as again:
        again.open_suite("smoke", "name = 'smoke'\n", HASH, expected_total=10)
        assert [r["index"] for r in again.rows()] == [0, 1]
        assert again.done() == {(make_row()["cell"], 0), (make_row()["cell"], 1)}


def test_status_counts(store):
    statuses = ["ok", "ok", "failed", "diverged", "error", "ok"]
    store.write([make_row(i, status=s) for i, s in enumerate(statuses)])
    status = store.status()
    assert status["suite"] == "smoke"
    assert (status["total"], status["done"], status["failed"], status["left"]) == (10, 6, 3, 4)
    assert status["by_status"] == {"ok": 3, "failed": 1, "diverged": 1, "error": 1}
    assert set(status["by_status"]) == set(STATUSES)


def test_suite_info_records_spec_versions_and_machine(store):
    info = store.suite_info()
    assert (info["name"], info["spec_text"], info["spec_hash"]) == (
        "smoke",
        "name = 'smoke'\n",
        HASH,
    )
    assert set(info["versions"]) == {"wf_mujoco", "mujoco", "numpy", "scipy", "casadi", "filterpy"}
    assert info["versions"]["wf_mujoco"] is not None
    assert {"platform", "python", "cpu_count", "hostname"} <= set(info["machine"])
    assert info["created"]


def test_the_database_is_in_wal_mode(tmp_path, store):
    conn = sqlite3.connect(tmp_path / "results.db")
    try:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    finally:
        conn.close()


def test_export_csv_has_the_row_keys_header(tmp_path, store):
    store.write([make_row(0, nees=math.nan), make_row(1)])
    store.export_csv(tmp_path / "results.csv")
    with open(tmp_path / "results.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == ROW_KEYS
        read = list(reader)
    assert [int(r["index"]) for r in read] == [0, 1]
    assert json.loads(read[1]["mismatch_values"]) == make_row(1)["mismatch_values"]
    assert read[0]["nees"] == ""  # null: the metric does not apply (never "nan")
    assert float(read[1]["path_length"]) == 1.0
    assert (read[0]["success"], read[1]["success"]) == ("false", "true")
    assert read[0]["trajectory"] == ""
    schema = json.loads((tmp_path / "results.schema.json").read_text())
    assert [c["name"] for c in schema["columns"]] == list(ROW_KEYS)
    assert schema["schema_version"] == EXPORT_SCHEMA_VERSION and schema["rows"] == 2


@pytest.mark.skipif(
    importlib.util.find_spec("pyarrow") is None, reason="parquet export needs pyarrow"
)
def test_export_parquet_has_the_row_keys_columns(tmp_path, store):
    import pyarrow.parquet as pq

    store.write([make_row(0, nees=math.nan), make_row(1)])
    store.export_parquet(tmp_path / "results.parquet")
    table = pq.read_table(tmp_path / "results.parquet")
    assert tuple(table.column_names) == ROW_KEYS
    read = table.to_pylist()
    assert [r["index"] for r in read] == [0, 1]
    assert json.loads(read[0]["mismatch_values"]) == make_row(0)["mismatch_values"]
    assert read[0]["nees"] is None  # null, not NaN
    assert (read[0]["success"], read[1]["success"]) == (False, True)
    assert table.schema.metadata[b"wf_mujoco.schema_version"] == str(EXPORT_SCHEMA_VERSION).encode()


def test_export_parquet_without_pyarrow_says_how_to_install(store, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(ConfigError, match=r"pip install 'wf_mujoco\[parquet\]'"):
        store.export_parquet(tmp_path / "results.parquet")


def test_a_file_that_is_not_a_database_is_refused(tmp_path):
    path = tmp_path / "notes.db"
    path.write_text("these are my notes, not a database\n" * 10)
    with pytest.raises(ConfigError, match=r"notes\.db is not a results database"):
        ResultStore(path)
    other = tmp_path / "other.db"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE measurements (x REAL)")
    conn.commit()
    conn.close()
    with pytest.raises(ConfigError, match=r"other\.db is not a results database"):
        ResultStore(other)


def test_processes_writing_disjoint_rows_concurrently_store_all(tmp_path, worker):
    # both create the file and open the suite too, at the same time
    path = str(tmp_path / "results.db")
    spawn = multiprocessing.get_context("spawn")
    procs = [spawn.Process(target=worker.write_each, args=(path, c, 200)) for c in "ab"]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=120)
    assert [p.exitcode for p in procs] == [0, 0]
    with ResultStore(path) as store:
        assert store.done() == {(c, i) for c in "ab" for i in range(200)}
        assert store.status()["left"] == 0
        assert store.suite_info()["spec_hash"] == "0123456789abcdef"


def test_a_killed_writer_leaves_a_consistent_prefix(tmp_path, worker):
    path = tmp_path / "results.db"
    with ResultStore(path) as store:
        store.open_suite("smoke", "", HASH, expected_total=10**9)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path / "worker"), PACKAGE_ROOT])}
    code = f"import _store_worker; _store_worker.write_forever({str(path)!r}, 'a')"
    child = subprocess.Popen([sys.executable, "-c", code], env=env)
    try:
        poll = sqlite3.connect(path, timeout=30)
        try:
            deadline = time.monotonic() + 60
            while poll.execute("SELECT COUNT(*) FROM rollouts").fetchone()[0] < 300:
                assert child.poll() is None, "the writer exited on its own"
                assert time.monotonic() < deadline, "the writer wrote too slowly"
                time.sleep(0.01)
        finally:
            poll.close()
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    with ResultStore(path) as store:
        indices = [r["index"] for r in store.rows()]
        assert len(indices) >= 300
        assert indices == list(range(len(indices)))
        assert store.status()["done"] == len(indices)
    conn = sqlite3.connect(path)
    try:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    finally:
        conn.close()


def test_cell_keys_are_columns(store):
    store.write([make_row(0)])
    (row,) = store.rows()
    assert {k: row[k] for k in CELL_KEYS} == {k: make_row(0)[k] for k in CELL_KEYS}


# -- reading commands: read-only, nothing created or written -------------------------------


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_reading_a_missing_path_creates_nothing(tmp_path):
    path = tmp_path / "no" / "such" / "results.db"
    with pytest.raises(ConfigError, match="no results database here") as info:
        ResultStore(path, readonly=True)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def _foreign_sqlite(path: Path) -> None:
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE measurements (x REAL)")
    conn.commit()
    conn.close()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p.write_bytes(b""), "is empty, not a results database"),
        (lambda p: p.write_text("my notes\n" * 50), "is not a results database .file is not a"),
        (_foreign_sqlite, r"is not a results database \(an SQLite file with tables measurements"),
        (lambda p: p.write_bytes(b"SQLite format 3\x00\x10\x00"), "is not a results database"),
    ],
    ids=["empty", "text", "foreign-sqlite", "truncated-header"],
)
def test_reading_an_empty_foreign_or_corrupted_file_leaves_it_as_it_was(tmp_path, make, message):
    folder = tmp_path / "d"
    folder.mkdir()
    path = folder / "results.db"
    make(path)
    before = _files(folder)
    with pytest.raises(ConfigError, match=message) as info:
        ResultStore(path, readonly=True)
    assert "\n" not in str(info.value)
    assert _files(folder) == before  # byte-identical, and no -wal, -shm or -journal


def test_a_truncated_results_database_is_one_line_for_readers_and_writers(tmp_path, store):
    store.write([make_row(0)])
    store.close()
    path = tmp_path / "results.db"
    path.write_bytes(path.read_bytes()[:50])
    for readonly in (True, False):
        with pytest.raises(ConfigError, match="is not a results database") as info:
            ResultStore(path, readonly=readonly)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize("readonly", [True, False])
def test_a_directory_or_a_device_is_refused(tmp_path, readonly):
    with pytest.raises(ConfigError, match="is a directory"):
        ResultStore(tmp_path, readonly=readonly)
    with pytest.raises(ConfigError, match="is not a regular file"):
        ResultStore("/dev/null", readonly=readonly)
    assert list(tmp_path.iterdir()) == []


def test_reading_a_closed_wal_database_writes_nothing_beside_it(tmp_path, store):
    store.write([make_row(0), make_row(1)])
    store.close()
    before = _files(tmp_path)
    assert set(before) == {"results.db"}  # the writer checkpointed and removed its files
    with ResultStore(tmp_path / "results.db", readonly=True) as reader:
        assert reader.status()["done"] == 2
        assert [r["index"] for r in reader.rows()] == [0, 1]
        assert reader.suite_info()["name"] == "smoke"
        reader.export_csv(tmp_path / "out.csv")
        with pytest.raises(sqlite3.Error):
            reader.write([make_row(2)])
    after = _files(tmp_path)
    assert {k: after[k] for k in before} == before
    assert set(after) == {"results.db", "out.csv", "out.schema.json"}


def test_a_reader_sees_the_rows_of_a_writer_still_running(tmp_path, store):
    store.write([make_row(0)])
    assert (tmp_path / "results.db-wal").exists()  # the writer holds it open
    with ResultStore(tmp_path / "results.db", readonly=True) as reader:
        store.write([make_row(1)])
        assert reader.status()["done"] == 2


def test_a_reader_on_a_read_only_mount_falls_back_to_immutable(tmp_path, store, monkeypatch):
    """On a read-only mount SQLite cannot make the -shm of a WAL file: mode=ro fails with
    'unable to open database file' (as root, permissions cannot make one here, so the
    refusal is simulated), and the file is read as immutable."""
    store.write([make_row(0)])
    store.close()
    (tmp_path / "results.db-wal").write_bytes(b"")  # as a writer killed before its end leaves
    real = sqlite3.connect
    tried = []

    def connect(database, *args, **kwargs):
        tried.append(str(database).rsplit("?", 1)[-1])
        if str(database).endswith("?mode=ro"):
            raise sqlite3.OperationalError("unable to open database file")
        return real(database, *args, **kwargs)

    monkeypatch.setattr(sqlite3, "connect", connect)
    with ResultStore(tmp_path / "results.db", readonly=True) as reader:
        assert (reader.status()["suite"], reader.status()["done"]) == ("smoke", 1)
    assert tried == ["mode=ro", "mode=ro&immutable=1"]


def test_a_database_that_cannot_be_written_is_one_line_for_a_writer(tmp_path, store, monkeypatch):
    store.close()
    real = sqlite3.connect
    # what SQLite does with a file it may only read (immutable, read-only mount, 0444)
    monkeypatch.setattr(
        sqlite3,
        "connect",
        lambda path, *a, **k: real(f"{Path(path).as_uri()}?mode=ro", *a, uri=True, **k),
    )
    with pytest.raises(ConfigError, match="cannot be written: attempt to write a readonly") as info:
        ResultStore(tmp_path / "results.db")
    assert "\n" not in str(info.value)


def test_a_file_without_plan_info_reads_it_as_null_and_gets_it_on_writing(tmp_path):
    """A results file written before the plan_info column existed: a reader sees null, a
    writer adds the column and keeps the old rows."""
    db = tmp_path / "old.db"
    with ResultStore(db) as store:
        store.write([make_row(0)])
    conn = sqlite3.connect(db)
    conn.execute("ALTER TABLE rollouts DROP COLUMN plan_info")
    conn.commit()
    conn.close()
    with ResultStore(db, readonly=True) as store:
        (old,) = store.rows()
    assert old["plan_info"] is None and old["index"] == 0
    with ResultStore(db) as store:
        row = make_row(1)
        store.write([row])
        rows = {r["index"]: r for r in store.rows()}
    assert rows[0]["plan_info"] is None
    assert rows[1]["plan_info"] == row["plan_info"]
