"""Typed exports: pandas, pyarrow and DuckDB read the CSV and the Parquet file alike.

The oracle is SQLite itself: ``avg`` and ``count`` of every column of the results database
(nulls skipped), which each reader of each export must reproduce; a bool column must read
as bool in all three, an int64 as int64; the schema version must be in the Parquet
metadata and in the CSV's ``.schema.json``.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3

import pytest

from wf_mujoco.errors import ConfigError
from wf_mujoco.evaluation.records import CELL_KEYS, METRICS, ROW_KEYS, cell_key
from wf_mujoco.evaluation.runner import run_suite
from wf_mujoco.evaluation.spec import load_suite_text
from wf_mujoco.evaluation.store import (
    BOOLEAN_METRICS,
    EXPORT_COLUMNS,
    EXPORT_SCHEMA_VERSION,
    ResultStore,
    csv_schema_path,
    export_schema,
)

duckdb = pytest.importorskip("duckdb")
pd = pytest.importorskip("pandas")
pa = pytest.importorskip("pyarrow")
pacsv = pytest.importorskip("pyarrow.csv")
pc = pytest.importorskip("pyarrow.compute")
pq = pytest.importorskip("pyarrow.parquet")

# bug-trap's tracker reaches the goal in about 23 s (success, a time to goal), open-field's
# needs about 45 s (a time-out: no time to goal); one RRT iteration cannot solve bug-trap
# (error rows: no metric at all); open-field's auto filter is the perfect one: no
# covariance, no NEES.
SUITE = """\
name = "exports"
seed = 3
rollouts = 2
batch = 2
horizon = 26.0
scenarios = ["bug-trap", "open-field"]
filters = ["auto"]

[[plans]]
name = "tracker"

[[plans]]
name = "planner"
label = "rrt-1"
params = { planner = "rrt", iterations = 1 }

[[sweeps]]
mismatch = "initial_state_error"
distribution = "normal"
magnitudes = [0.0, 0.5]
"""

TYPES = {c.name: c.type for c in EXPORT_COLUMNS}
NUMERIC = [k for k, t in TYPES.items() if t != "string"]
ARROW = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64(), "bool": pa.bool_()}
DUCKDB = {"string": "VARCHAR", "int64": "BIGINT", "float64": "DOUBLE", "bool": "BOOLEAN"}


def extra_row(index: int, **values) -> dict:
    """A row written directly: a cell without mismatch, and what a suite rarely shows."""
    cell = dict(
        scenario="bug-trap",
        plan="tracker",
        filter="NA",  # pandas' default NA strings would read this name as null
        mismatch="none",
        distribution="fixed",
        magnitude=math.nan,  # null: no mismatch
    )
    row = {
        "cell": cell_key(cell),
        **cell,
        "index": index,
        "seed": 2**62 + index,
        "status": "failed",
        "outcome": "collision",
        "reason": 'hit "wall 3", at x = 1.5\nthen stopped',  # comma, quotes, newline
        "steps": 37,
        "wall_time": 0.125,
        "mismatch_values": {},
        "trajectory": f"traj/{index}.npz",
        **dict.fromkeys(METRICS, math.nan),
    }
    row |= {"success": 0.0, "collided": 1.0, "path_length": 2.5, "constraint_violations": 3.0}
    return row | values


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A real suite's results plus two direct rows, exported as CSV and Parquet."""
    folder = tmp_path_factory.mktemp("exports")
    db = folder / "results.db"
    spec = load_suite_text(SUITE, origin="exports.toml")
    run_suite(spec, db, progress=False)
    with ResultStore(db) as store:
        assert store.write([extra_row(0), extra_row(1, final_error=1e-300, reason="")]) == 2
        assert store.export_csv(folder / "results.csv") == spec.total + 2
        assert store.export_parquet(folder / "results.parquet") == spec.total + 2
        rows = store.rows()
    # the data exercise every kind of value, or the checks below would prove little
    assert {r["success"] for r in rows} >= {0.0, 1.0}
    assert {r["collided"] for r in rows} >= {0.0, 1.0}
    assert {r["status"] for r in rows} == {"ok", "failed", "error"}
    for key in ("time_to_goal", "nees", "magnitude", "success", "trajectory"):
        values = [r[key] for r in rows]
        assert any(v is None or v != v for v in values), f"{key}: no null to export"
        assert any(v is not None and v == v for v in values), f"{key}: only nulls"
    return folder


def sqlite_oracle(db) -> dict[str, tuple[float | None, int]]:
    """(mean, count of non-null) of every column, by SQLite; an empty string counts as
    null (the exports write it so) and a bool's mean is its share of true."""
    conn = sqlite3.connect(db)
    try:
        out = {}
        for key in ROW_KEYS:
            if TYPES[key] == "string":
                (count,) = conn.execute(
                    f"SELECT count(NULLIF(\"{key}\", '')) FROM rollouts"
                ).fetchone()
                out[key] = (None, count)
            else:
                out[key] = conn.execute(
                    f'SELECT avg("{key}"), count("{key}") FROM rollouts'
                ).fetchone()
        return out
    finally:
        conn.close()


def sidecar(folder) -> dict:
    return json.loads(csv_schema_path(folder / "results.csv").read_text())


# -- the readers, each giving {column: (mean or None, count, type)} -------------------------


def _none_if_nan(value) -> float | None:
    return None if value is None or value is pd.NA or math.isnan(value) else float(value)


def _pandas_stats(frame) -> dict:
    def kind(series) -> str:
        if pd.api.types.is_bool_dtype(series.dtype):
            return "bool"
        if pd.api.types.is_integer_dtype(series.dtype):
            return "int64" if series.dtype.itemsize == 8 else str(series.dtype)
        if pd.api.types.is_float_dtype(series.dtype):
            return "float64" if series.dtype.itemsize == 8 else str(series.dtype)
        return "string" if pd.api.types.is_string_dtype(series.dtype) else str(series.dtype)

    return {
        k: (
            None if TYPES[k] == "string" else _none_if_nan(frame[k].mean()),
            int(frame[k].count()),
            kind(frame[k]),
        )
        for k in frame.columns
    }


def pandas_csv(folder) -> dict:
    dtype = {c["name"]: c["pandas"] for c in sidecar(folder)["columns"]}
    frame = pd.read_csv(folder / "results.csv", dtype=dtype, keep_default_na=False, na_values=[""])
    return _pandas_stats(frame)


def pandas_parquet(folder) -> dict:
    return _pandas_stats(
        pd.read_parquet(folder / "results.parquet", dtype_backend="numpy_nullable")
    )


def _arrow_stats(table) -> dict:
    names = {pa.string(): "string", pa.int64(): "int64", pa.float64(): "float64"}
    names[pa.bool_()] = "bool"
    out = {}
    for k in table.column_names:
        column = table[k]
        mean = None if TYPES[k] == "string" else _none_if_nan(pc.mean(column).as_py())
        out[k] = (mean, pc.count(column).as_py(), names.get(column.type, str(column.type)))
    return out


def arrow_csv_table(folder):
    types = {c["name"]: ARROW[c["type"]] for c in sidecar(folder)["columns"]}
    options = pacsv.ConvertOptions(column_types=types, null_values=[""], strings_can_be_null=True)
    return pacsv.read_csv(folder / "results.csv", convert_options=options)


def arrow_csv(folder) -> dict:
    return _arrow_stats(arrow_csv_table(folder))


def arrow_parquet(folder) -> dict:
    return _arrow_stats(pq.read_table(folder / "results.parquet"))


def _duckdb_stats(source: str) -> dict:
    con = duckdb.connect()
    try:
        described = dict(
            (name, kind)
            for name, kind, *_ in con.sql(f"DESCRIBE SELECT * FROM {source}").fetchall()
        )
        names = {v: k for k, v in DUCKDB.items()}
        out = {}
        for k, kind in described.items():
            if TYPES[k] == "string":
                (count,) = con.sql(f'SELECT count("{k}") FROM {source}').fetchall()[0]
                mean = None
            else:
                # avg takes no BOOLEAN: its mean is the share of true, as in pandas
                cast = f'"{k}"::INTEGER' if kind == "BOOLEAN" else f'"{k}"'
                mean, count = con.sql(f'SELECT avg({cast}), count("{k}") FROM {source}').fetchall()[
                    0
                ]
            out[k] = (_none_if_nan(mean), count, names.get(kind, kind))
        return out
    finally:
        con.close()


def duckdb_csv_auto(folder) -> dict:
    return _duckdb_stats(f"read_csv_auto('{folder / 'results.csv'}')")


def duckdb_csv_typed(folder) -> dict:
    types = ", ".join(f"'{c['name']}': '{c['duckdb']}'" for c in sidecar(folder)["columns"])
    return _duckdb_stats(f"read_csv('{folder / 'results.csv'}', types={{{types}}})")


def duckdb_parquet(folder) -> dict:
    return _duckdb_stats(f"read_parquet('{folder / 'results.parquet'}')")


READERS = [
    pandas_csv,
    pandas_parquet,
    arrow_csv,
    arrow_parquet,
    duckdb_csv_auto,
    duckdb_csv_typed,
    duckdb_parquet,
]


@pytest.mark.parametrize("reader", READERS, ids=lambda r: r.__name__)
def test_every_reader_gets_every_columns_mean_count_and_type(exported, reader):
    expected = sqlite_oracle(exported / "results.db")
    stats = reader(exported)
    assert list(stats) == list(ROW_KEYS)
    for key in ROW_KEYS:
        mean, count, kind = stats[key]
        want_mean, want_count = expected[key]
        assert (kind, count) == (TYPES[key], want_count), key
        if want_mean is None:
            assert mean is None, key
        else:
            assert mean == pytest.approx(want_mean, rel=1e-12, abs=0.0), key


def test_bool_int_and_nullable_columns_are_declared_from_the_metrics():
    assert {c.name for c in EXPORT_COLUMNS if c.type == "bool"} == {"success", "collided"}
    assert set(BOOLEAN_METRICS) <= set(METRICS)
    assert {c.name for c in EXPORT_COLUMNS if c.type == "int64"} == {
        "index",
        "seed",
        "steps",
        "constraint_violations",
    }
    assert TYPES["magnitude"] == TYPES["nees"] == TYPES["time_to_goal"] == "float64"
    assert TYPES["mismatch_values"] == "string"
    assert {c.name for c in EXPORT_COLUMNS if not c.nullable} == {"cell", "index", "status"}
    assert [c.name for c in EXPORT_COLUMNS] == list(ROW_KEYS)
    assert all(TYPES[k] == "string" for k in CELL_KEYS if k != "magnitude")


def test_the_parquet_file_holds_the_schema_version_types_and_nulls_not_nan(exported):
    schema = pq.read_schema(exported / "results.parquet")
    assert schema.metadata[b"wf_mujoco.schema_version"] == str(EXPORT_SCHEMA_VERSION).encode()
    assert schema.metadata[b"wf_mujoco.suite"] == b"exports"
    assert b"wf_mujoco.version" in schema.metadata and b"wf_mujoco.spec_hash" in schema.metadata
    for column in EXPORT_COLUMNS:
        field = schema.field(column.name)
        assert (field.type, field.nullable) == (ARROW[column.type], column.nullable)
    table = pq.read_table(exported / "results.parquet")
    for name in (c.name for c in EXPORT_COLUMNS if c.type == "float64"):
        assert pc.sum(pc.is_nan(table[name])).as_py() in (0, None), f"{name} holds NaN"
    kv = duckdb.sql(
        f"SELECT value FROM parquet_kv_metadata('{exported / 'results.parquet'}') "
        "WHERE key = 'wf_mujoco.schema_version'"
    ).fetchall()
    assert kv == [(str(EXPORT_SCHEMA_VERSION).encode(),)]


def test_the_csv_has_empty_fields_for_null_true_false_and_a_schema_beside_it(exported):
    text = (exported / "results.csv").read_text(encoding="utf-8")
    with open(exported / "results.csv", newline="", encoding="utf-8") as f:
        records = list(csv.DictReader(f))
    assert all(v.lower() != "nan" for r in records for v in r.values())
    for key in BOOLEAN_METRICS:
        assert {r[key] for r in records} == {"true", "false", ""}
    assert {r["index"] for r in records} <= {str(i) for i in range(4)}  # no "0.0"
    assert {r["constraint_violations"] for r in records} >= {"0", "3"}
    assert text.count("\n") > len(records) + 1  # the quoted newline of a reason kept inside it
    held = sidecar(exported)
    assert held["schema_version"] == EXPORT_SCHEMA_VERSION
    assert held["columns"] == export_schema()["columns"]
    assert held["rows"] == len(records)
    assert held["suite"] == "exports" and held["wf_mujoco_version"]
    assert held["csv"] == {"delimiter": ",", "header": True, "null": "", "true": "true",
                           "false": "false"}  # fmt: skip


def test_the_csv_and_the_parquet_file_hold_the_same_table(exported):
    parquet = pq.read_table(exported / "results.parquet")
    assert arrow_csv_table(exported).to_pylist() == parquet.to_pylist()
    rows = parquet.to_pylist()
    direct = [r for r in rows if r["mismatch"] == "none"]
    assert [r["index"] for r in direct] == [0, 1] and direct[1]["final_error"] == 1e-300
    assert direct[0]["magnitude"] is None and direct[0]["time_to_goal"] is None
    assert direct[0]["collided"] is True and direct[0]["filter"] == "NA"
    assert direct[0]["reason"] == extra_row(0)["reason"]
    assert direct[1]["reason"] is None  # an empty string is null: a CSV cannot tell them apart
    assert json.loads(direct[0]["mismatch_values"]) == {}
    ok = next(r for r in rows if r["status"] == "ok")
    assert ok["success"] is True and ok["reason"] == "reached the goal region"
    assert isinstance(ok["time_to_goal"], float) and ok["time_to_goal"] > 0


@pytest.fixture
def store(tmp_path):
    with ResultStore(tmp_path / "results.db") as s:
        s.open_suite("smoke", "name = 'smoke'\n", "0" * 64, expected_total=4)
        yield s


def test_infinities_and_columns_of_nulls_read_alike_with_the_sidecar_types(tmp_path, store):
    # a diverged rollout: an infinite control effort; no rollout has a NEES
    rows = [extra_row(0, control_effort=math.inf), extra_row(1, control_effort=2.0)]
    rows += [extra_row(2, control_effort=-1.0, success=1.0, collided=0.0)]
    assert store.write(rows) == 3
    store.export_csv(tmp_path / "results.csv")
    store.export_parquet(tmp_path / "results.parquet")
    for reader in (pandas_csv, arrow_csv, duckdb_csv_typed, pandas_parquet, duckdb_parquet):
        stats = reader(tmp_path)
        assert stats["nees"] == (None, 0, "float64"), reader.__name__
        assert stats["control_effort"] == (math.inf, 3, "float64"), reader.__name__
        assert stats["success"] == (pytest.approx(1 / 3), 3, "bool"), reader.__name__
    parquet = pq.read_table(tmp_path / "results.parquet")
    assert parquet["control_effort"].to_pylist() == [math.inf, 2.0, -1.0]
    assert arrow_csv_table(tmp_path)["control_effort"].to_pylist() == [math.inf, 2.0, -1.0]


def test_an_empty_store_exports_the_header_and_the_schema(tmp_path, store):
    assert store.export_csv(tmp_path / "empty.csv") == 0
    assert (tmp_path / "empty.csv").read_text() == ",".join(ROW_KEYS) + "\n"
    assert json.loads((tmp_path / "empty.schema.json").read_text())["rows"] == 0
    assert store.export_parquet(tmp_path / "empty.parquet") == 0
    table = pq.read_table(tmp_path / "empty.parquet")
    assert table.num_rows == 0 and table.schema.field("success").type == pa.bool_()


def test_the_schema_file_sits_beside_the_csv():
    assert csv_schema_path("out/results.csv").as_posix() == "out/results.schema.json"
    assert csv_schema_path("results").as_posix() == "results.schema.json"
    assert csv_schema_path("a.b.csv").as_posix() == "a.b.schema.json"


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"success": 0.5}, r"success = 0\.5 cannot be exported as bool \(0 or 1"),
        (
            {"constraint_violations": 2.5},
            r"constraint_violations = 2\.5 cannot be exported as int64 \(a whole number",
        ),
    ],
)
def test_a_value_that_does_not_fit_its_column_is_refused_naming_the_row(
    tmp_path, store, values, message
):
    store.write([extra_row(0), extra_row(1, **values)])
    with pytest.raises(ConfigError, match=message) as info:
        store.export_csv(tmp_path / "results.csv")
    assert "#1" in str(info.value)
    with pytest.raises(ConfigError, match=message):
        store.export_parquet(tmp_path / "results.parquet")
