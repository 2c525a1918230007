"""The results store of a suite: one SQLite file holding the suite and one row per rollout.

The file is written in WAL mode, one short transaction per :meth:`ResultStore.write`, so
several processes may write the same file at once, and a process killed mid-write leaves
every committed rollout in place and nothing half written. A rollout stored twice (redone
after a crash) keeps its first row. Rows follow :data:`~.records.ROW_KEYS`::

    with ResultStore("results.db") as store:
        store.open_suite(
            spec.name, spec.text, spec.hash, expected_total=spec.total, scenarios=spec.sources
        )
        skip = store.done()  # (cell, index) of the rollouts already run
        store.write(rows)  # the rows of one finished task, in one transaction → rows new
        store.export_csv("results.csv")  # and results.schema.json: EXPORT_COLUMNS
        spec = store.suite_spec()  # the suite again, from the file alone

    with ResultStore("results.db", readonly=True) as store:  # status, report, export
        store.status()  # creates and writes nothing; an empty or foreign file is refused

Besides the suite (table ``suite``) and the rows (``rollouts``), the table ``scenarios``
holds each scenario of the suite whole (:class:`~wf_mujoco.scenarios.bundle.ScenarioBundle`
JSON: its TOML and every file it references), so a report or a worker never needs the
scenario files, and a resumed run whose scenario changed is refused. A file written
before that table existed gets it when opened; its suites named built-in scenarios only.
"""

from __future__ import annotations

import csv
import json
import math
import operator
import os
import platform
import socket
import sqlite3
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from wf_mujoco.errors import ConfigError, unknown_keys
from wf_mujoco.evaluation.records import (
    CELL_KEYS,
    METRICS,
    ROW_KEYS,
    SCENARIO_KINDS,
    STATUSES,
    SuiteScenario,
)

if TYPE_CHECKING:
    from wf_mujoco.evaluation.spec import SuiteSpec
    from wf_mujoco.scenarios.bundle import ScenarioBundle

SCHEMA_VERSION = 1
"""Written to ``PRAGMA user_version``; a file with tables but another version is refused.
(The ``scenarios`` table was added without a new version: a file lacking it gets it, and
older wf_mujoco versions read the file as before, ignoring it.)"""

BUSY_TIMEOUT = 30.0
"""s a writer waits for another process's transaction before giving up."""

VERSIONED_PACKAGES = ("wf_mujoco", "mujoco", "numpy", "scipy", "casadi", "filterpy")

_REAL = frozenset({"magnitude", "wall_time", *METRICS})
_INTEGER = frozenset({"index", "seed", "steps"})
_JSON = frozenset({"mismatch_values", "plan_info"})
_ADDED = ("plan_info",)
"""Columns added to the rollouts table without a new schema version: a writer adds them
to a file that lacks them, a reader of such a file reads them as null, and a row written
without them stores null."""
_FILTER_KEYS = ("cell", *CELL_KEYS, "status")
_INT64_MAX = 2**63 - 1

_COLUMNS = ", ".join(f'"{k}"' for k in ROW_KEYS)

EXPORT_SCHEMA_VERSION = 2
"""Version of the exports' column schema (:data:`EXPORT_COLUMNS`), written as
``wf_mujoco.schema_version`` in a Parquet file's metadata and as ``schema_version`` in a
CSV file's ``.schema.json``. It changes when a column is added, removed or retyped
(2 added ``plan_info``). (Exports without it predate the typed schema: nulls as NaN,
booleans as floats.)"""

BOOLEAN_METRICS = ("success", "collided")
"""The metrics that are 0 or 1 (:data:`~.records.METRICS`), exported as bool."""

COUNT_METRICS = ("constraint_violations",)
"""The metrics that count something, exported as int64."""

EXPORT_TYPES = ("string", "int64", "float64", "bool")

_NOT_NULL = frozenset({"cell", "index", "status"})


@dataclass(frozen=True)
class ExportColumn:
    """A column of the exports: its name (a key of ROW_KEYS), type (one of
    :data:`EXPORT_TYPES`) and whether it may hold nulls."""

    name: str
    type: str
    nullable: bool

    def __post_init__(self) -> None:
        if self.type not in EXPORT_TYPES:
            raise ValueError(f"column {self.name!r}: type {self.type!r} not in {EXPORT_TYPES}")


def _export_type(key: str) -> str:
    if key in BOOLEAN_METRICS:
        return "bool"
    if key in _INTEGER or key in COUNT_METRICS:
        return "int64"
    if key in _REAL:
        return "float64"
    return "string"  # text, and mismatch_values and plan_info as JSON


EXPORT_COLUMNS = tuple(ExportColumn(k, _export_type(k), k not in _NOT_NULL) for k in ROW_KEYS)
"""The columns of the CSV and Parquet exports, in ROW_KEYS order. Nullable are all but
``cell``, ``index`` and ``status``: a metric that does not apply (or that the suite did
not ask for), a rollout without mismatch (``magnitude``), a trajectory not kept, an empty
``reason``."""

_PANDAS = {"string": "string", "int64": "Int64", "float64": "float64", "bool": "boolean"}
_DUCKDB = {"string": "VARCHAR", "int64": "BIGINT", "float64": "DOUBLE", "bool": "BOOLEAN"}


def export_schema() -> dict[str, Any]:
    """The exports' schema as JSON data: ``schema_version`` and ``columns``, each with its
    ``name``, ``type``, ``nullable`` and the matching ``pandas`` dtype and ``duckdb`` type
    (what a CSV file's ``.schema.json`` holds, with provenance and the row count)."""
    return {
        "schema_version": EXPORT_SCHEMA_VERSION,
        "columns": [
            {
                "name": c.name,
                "type": c.type,
                "nullable": c.nullable,
                "pandas": _PANDAS[c.type] if c.nullable else c.type,
                "duckdb": _DUCKDB[c.type],
            }
            for c in EXPORT_COLUMNS
        ],
    }


def csv_schema_path(path: str | os.PathLike[str]) -> Path:
    """Where :meth:`ResultStore.export_csv` writes the schema of the CSV file ``path``:
    beside it, ``<stem>.schema.json`` (``results.csv`` → ``results.schema.json``)."""
    path = Path(path)
    return path.with_name(f"{path.stem if path.suffix else path.name}.schema.json")


def _export_value(column: ExportColumn, value: Any, row: Mapping[str, Any]) -> Any:
    """One stored SQL value as the export's Python value (None for null)."""
    if value is None or (value == "" and column.nullable):
        return None
    kind = column.type
    if kind == "string":
        return str(value)
    if kind == "float64":
        return float(value)
    if kind == "bool" and value in (0, 1):
        return bool(value)
    if kind == "int64" and float(value).is_integer():
        return int(value)
    raise ConfigError(
        f"row {row['cell']!r} #{row['index']}: {column.name} = {value!r} cannot be exported as "
        f"{kind} ({'0 or 1' if kind == 'bool' else 'a whole number'}, or NaN where it does "
        "not apply)"
    )


def _csv_field(value: Any) -> Any:
    """A CSV field: empty for null, true/false for a bool, repr for a float."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return value


def _column_sql(key: str) -> str:
    if key in _REAL:
        kind = "REAL"
    elif key in _INTEGER:
        kind = "INTEGER"
    else:
        kind = "TEXT"
    if key in ("cell", "index"):
        kind += " NOT NULL"
    if key == "status":
        kind += f" NOT NULL CHECK (status IN ({', '.join(repr(s) for s in STATUSES)}))"
    return f'"{key}" {kind}'


_SCHEMA = f"""
CREATE TABLE suite (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    name TEXT NOT NULL,
    spec_text TEXT NOT NULL,
    spec_hash TEXT NOT NULL,
    created TEXT NOT NULL,
    versions TEXT NOT NULL,
    machine TEXT NOT NULL,
    expected_total INTEGER NOT NULL
);
CREATE TABLE rollouts (
    {", ".join(_column_sql(k) for k in ROW_KEYS)},
    UNIQUE (cell, "index")
);
PRAGMA user_version = {SCHEMA_VERSION};
"""

_SCENARIOS_SCHEMA = f"""
CREATE TABLE scenarios (
    position INTEGER NOT NULL,
    ref TEXT PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL CHECK (kind IN ({", ".join(repr(k) for k in SCENARIO_KINDS)})),
    origin TEXT NOT NULL,
    digest TEXT NOT NULL,
    bundle TEXT NOT NULL
)
"""


def package_versions(names: Iterable[str] = VERSIONED_PACKAGES) -> dict[str, str | None]:
    """Installed versions of ``names`` (default: wf_mujoco and its numerical dependencies;
    None where one is missing)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def machine_info() -> dict[str, Any]:
    """The machine a suite runs on: platform, python version, cpu count, hostname."""
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "hostname": socket.gethostname(),
    }


def _what_changed(held: ScenarioBundle, now: ScenarioBundle) -> str:
    """Which part of a scenario differs: its text, or a file it references (by name)."""
    if held.text != now.text:
        return "changed"
    for name in sorted(set(held.files) | set(now.files)):
        if held.files.get(name) != now.files.get(name):
            return f"changed (its file {name!r})"
    return "changed"


def _reason(exc: BaseException | None) -> str:
    """An OS or SQLite error as a phrase, with the fix where one is known."""
    text = " ".join(str(exc).split())
    name = getattr(exc, "sqlite_errorname", "")
    if name.startswith("SQLITE_READONLY") or isinstance(exc, PermissionError):
        return f"{text} (a read-only file, directory or mount: pass a --db file you can write)"
    if name.startswith("SQLITE_CANTOPEN"):
        return f"{text} (check that the directory exists and may be read and written)"
    return text


def _is_wal(path: Path) -> bool:
    """Whether an SQLite file's header says WAL mode (its read and write versions are 2)."""
    try:
        with open(path, "rb") as f:
            header = f.read(20)
    except OSError:
        return False
    return header.startswith(b"SQLite format 3\x00") and header[18:20] == b"\x02\x02"


def _json_default(value: Any) -> Any:
    # numpy scalars and arrays (sampled mismatch values) have no JSON encoding of their own
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


class ResultStore:
    """The SQLite results database of one suite at ``path`` (created if missing).

    A context manager; the connection is closed on exit. Open one store per process
    (a store is not shared across processes or threads); several processes may open
    the same file.

    With ``readonly`` (``suite status``, ``report``, ``export``) the file must already be
    a results database: nothing is created or written, not the file, its directory, nor
    SQLite's ``-wal``/``-shm`` files (a WAL file no writer has open is read as immutable;
    so is one on a read-only mount, where rows still in a ``-wal`` left by a killed writer
    are not seen). A missing path, a directory, a device, an empty or foreign file and a
    corrupted one each raise one ConfigError line.
    """

    def __init__(self, path: str | os.PathLike[str], *, readonly: bool = False):
        self.path = Path(path)
        self.readonly = readonly
        if self.path.is_dir():
            raise ConfigError(f"{self.path} is a directory, not a results database file")
        if self.path.exists() and not self.path.is_file():
            raise ConfigError(
                f"{self.path} is not a regular file (a device, a pipe or a socket), not a "
                "results database: pass a database file"
            )
        if readonly:
            self._conn = self._connect_readonly()
        else:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._conn = sqlite3.connect(
                    self.path, timeout=BUSY_TIMEOUT, isolation_level="IMMEDIATE"
                )
            except (OSError, sqlite3.Error) as exc:
                raise ConfigError(f"{self.path} cannot be opened: {_reason(exc)}") from None
        try:
            self._prepare()
        except sqlite3.DatabaseError as exc:
            self._conn.close()
            if getattr(exc, "sqlite_errorname", "") in ("SQLITE_NOTADB", "SQLITE_CORRUPT"):
                raise ConfigError(
                    f"{self.path} is not a results database ({exc}): pass another --db file"
                ) from None
            what = "read" if readonly else "written"
            raise ConfigError(f"{self.path} cannot be {what}: {_reason(exc)}") from None
        except BaseException:
            self._conn.close()
            raise

    def _connect_readonly(self) -> sqlite3.Connection:
        """A connection that cannot write, nor create the file or SQLite's side files."""
        if not self.path.is_file():
            raise ConfigError(
                f"{self.path}: no results database here; run `wf-mujoco suite run` first"
            )
        uri = self.path.resolve().as_uri()
        # A WAL database read in mode=ro creates -wal and -shm files beside it unless
        # they exist (a writer has it open). Without them no writer is there and every
        # row is in the file itself: read it as immutable, which writes nothing.
        wal = self.path.with_name(self.path.name + "-wal").exists()
        modes = ["mode=ro", "mode=ro&immutable=1"] if wal else ["mode=ro&immutable=1"]
        if not wal and not _is_wal(self.path):
            modes = ["mode=ro"]  # a rollback-journal or empty file: ro writes nothing
        error: sqlite3.Error | None = None
        for mode in modes:
            try:
                conn = sqlite3.connect(f"{uri}?{mode}", uri=True, timeout=BUSY_TIMEOUT)
                conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
                return conn
            except sqlite3.DatabaseError as exc:
                if getattr(exc, "sqlite_errorname", "") in ("SQLITE_NOTADB", "SQLITE_CORRUPT"):
                    raise ConfigError(
                        f"{self.path} is not a results database ({exc}): pass another file"
                    ) from None
                error = exc  # a read-only mount: the -shm cannot be made; try immutable
        raise ConfigError(f"{self.path} cannot be read: {_reason(error)}") from None

    def _prepare(self) -> None:
        conn = self._conn
        if self.readonly:
            tables = {
                r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
            }
            version = conn.execute("PRAGMA user_version").fetchone()[0]
            if not tables:
                raise ConfigError(
                    f"{self.path} is empty, not a results database; run `wf-mujoco suite run` first"
                )
            if version != SCHEMA_VERSION or not {"suite", "rollouts"} <= tables:
                raise ConfigError(
                    f"{self.path} is not a results database (an SQLite file with tables "
                    f"{', '.join(sorted(tables))}): pass another file"
                )
            self._has_scenarios = "scenarios" in tables
            self._select = self._select_list()
            return
        self._has_scenarios = True
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=NORMAL")
        # one immediate transaction so that two processes creating the file do not race
        with self._immediate():
            tables = {
                r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
            }
            version = conn.execute("PRAGMA user_version").fetchone()[0]
            if not tables:
                # not executescript: it would commit the transaction before running
                for statement in _SCHEMA.split(";"):
                    if statement.strip():
                        conn.execute(statement)
                conn.execute(_SCENARIOS_SCHEMA)
            elif version != SCHEMA_VERSION or not {"suite", "rollouts"} <= tables:
                raise ConfigError(
                    f"{self.path} is not a results database (an SQLite file with tables "
                    f"{', '.join(sorted(tables))}): pass another --db file"
                )
            elif "scenarios" not in tables:  # written before scenarios were stored
                conn.execute(_SCENARIOS_SCHEMA)
            else:
                # a write, so that a file SQLite could open for reading only (read-only,
                # immutable, on a read-only mount) is refused now, not at its first row
                conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            have = self._rollout_columns()
            for key in _ADDED:
                if key not in have:  # a file written before the column existed
                    conn.execute(f"ALTER TABLE rollouts ADD COLUMN {_column_sql(key)}")
        self._select = self._select_list()

    def _rollout_columns(self) -> set[str]:
        return {r[1] for r in self._conn.execute("PRAGMA table_info(rollouts)")}

    def _select_list(self) -> str:
        """The SELECT list of ROW_KEYS; a column the file lacks reads as null."""
        have = self._rollout_columns()
        return ", ".join(f'"{k}"' if k in have else f'NULL AS "{k}"' for k in ROW_KEYS)

    @contextmanager
    def _immediate(self) -> Iterator[None]:
        """A transaction holding the write lock from its start, so a read in it stays true."""
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._conn.rollback()
            raise
        self._conn.commit()

    def close(self) -> None:
        """Close the connection (idempotent)."""
        self._conn.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ResultStore({str(self.path)!r})"

    # -- the suite ------------------------------------------------------------------------

    def open_suite(
        self,
        name: str,
        spec_text: str,
        spec_hash: str,
        *,
        expected_total: int,
        scenarios: Iterable[SuiteScenario] = (),
    ) -> None:
        """Record the suite in an empty store, or accept (resume) one with the same spec_hash.

        A suite is the same if its hash is, or if the stored text and ``spec_text`` parse
        alike (:func:`~.spec.spec_difference`: comments and layout aside); so a file
        written when the hash was the text's own resumes too. ``expected_total`` is the
        number of rollouts the suite will run, for :meth:`status`.
        ``scenarios`` (:attr:`SuiteSpec.sources`) are stored whole; on resume each must
        have the digest stored. A store already holding another spec, or a scenario that
        changed since, raises ConfigError naming it.
        """
        expected_total = operator.index(expected_total)
        scenarios = list(scenarios)
        with self._immediate():
            held = self._conn.execute("SELECT name, spec_hash FROM suite").fetchone()
            if held is None:
                self._conn.execute(
                    "INSERT INTO suite (id, name, spec_text, spec_hash, created, versions,"
                    " machine, expected_total) VALUES (1, ?, ?, ?, ?, ?, ?, ?)",
                    (
                        name,
                        spec_text,
                        spec_hash,
                        datetime.now(UTC).isoformat(timespec="seconds"),
                        json.dumps(package_versions()),
                        json.dumps(machine_info()),
                        expected_total,
                    ),
                )
            elif held[1] != spec_hash and (changed := self._spec_change(spec_text)):
                raise ConfigError(
                    f"{self.path} holds results of suite {held[0]!r} (spec {held[1][:12]}), "
                    f"whose spec differs in {changed}; a different spec cannot be added: use "
                    "another --db file or delete it"
                )
            else:
                self._conn.execute("UPDATE suite SET expected_total = ?", (expected_total,))
            self._check_scenarios(scenarios)

    def _spec_change(self, spec_text: str) -> str | None:
        """What differs between the stored spec and ``spec_text`` once both are parsed
        (None: one suite). A file written before specs were compared parsed holds the
        text's own hash; its text is compared the same way."""
        from wf_mujoco.evaluation.spec import spec_difference

        (held,) = self._conn.execute("SELECT spec_text FROM suite").fetchone()
        return spec_difference(held, spec_text)

    def _check_scenarios(self, scenarios: list[SuiteScenario]) -> None:
        """Store the scenarios not stored yet; refuse one whose text differs from the stored."""
        stored = {s.ref: s for s in self.scenario_sources()}
        for position, source in enumerate(scenarios):
            held = stored.get(source.ref)
            if held is None:
                bundle = source.bundle
                self._conn.execute(
                    "INSERT INTO scenarios (position, ref, name, kind, origin, digest, bundle)"
                    " VALUES (?, ?, ?, ?, ?, ?, ?)",
                    (
                        position,
                        source.ref,
                        source.name,
                        source.kind,
                        bundle.origin,
                        bundle.digest,
                        bundle.to_json(),
                    ),
                )
            elif held.bundle.digest != source.bundle.digest or held.name != source.name:
                fix = (
                    "run it with the wf_mujoco it started with"
                    if source.kind == "built-in"
                    else "restore it"
                )
                raise ConfigError(
                    f"{self.path}: {source.describe()} {_what_changed(held.bundle, source.bundle)}"
                    f" since this run started; {fix}, or use another --db file for the new "
                    "scenario"
                )

    def suite_info(self) -> dict[str, Any]:
        """The recorded suite: name, spec_text, spec_hash, versions, machine, created."""
        row = self._conn.execute(
            "SELECT name, spec_text, spec_hash, versions, machine, created, expected_total"
            " FROM suite"
        ).fetchone()
        if row is None:
            raise ConfigError(f"{self.path} holds no suite yet: call open_suite first")
        name, spec_text, spec_hash, versions, machine, created, expected_total = row
        return {
            "name": name,
            "spec_text": spec_text,
            "spec_hash": spec_hash,
            "versions": json.loads(versions),
            "machine": json.loads(machine),
            "created": created,
            "expected_total": expected_total,
        }

    def scenario_sources(self) -> list[SuiteScenario]:
        """The stored scenarios of the suite, in the spec's order (none in an older file)."""
        from wf_mujoco.scenarios.bundle import ScenarioBundle

        if not self._has_scenarios:  # read-only, a file written before they were stored
            return []
        return [
            SuiteScenario(ref, name, kind, ScenarioBundle.from_json(bundle))
            for ref, name, kind, bundle in self._conn.execute(
                "SELECT ref, name, kind, bundle FROM scenarios ORDER BY position"
            )
        ]

    def scenario_bundles(self) -> dict[str, ScenarioBundle]:
        """Cell scenario name (the rows' ``scenario``) → its stored bundle; load one with
        ``bundle.load()``, which reads no file. Empty for a file written before scenarios
        were stored (its scenarios are built-in: ``wf_mujoco.scenarios.load(name)``)."""
        return {s.name: s.bundle for s in self.scenario_sources()}

    def suite_spec(self) -> SuiteSpec:
        """The stored suite, parsed again from the stored spec and scenario texts alone:
        it holds even where the scenario files are gone (``spec.scenario(name)``)."""
        from wf_mujoco.evaluation.spec import load_suite_text

        info = self.suite_info()
        sources = self.scenario_sources()
        return load_suite_text(
            info["spec_text"],
            origin=f"{info['name']} (stored in {self.path.name})",
            default_name=info["name"],
            bundles={s.ref: s.bundle for s in sources} if sources else None,
        )

    # -- rollouts -------------------------------------------------------------------------

    def done(self) -> set[tuple[str, int]]:
        """The (cell, index) of every stored rollout, whatever its status."""
        return {(c, i) for c, i in self._conn.execute('SELECT cell, "index" FROM rollouts')}

    def write(self, rows: Iterable[dict[str, Any]]) -> int:
        """Store rows in one transaction; a (cell, index) already stored is skipped.

        Every row is checked before any is written. Returns the number of rows this call
        inserted: a row whose (cell, index) was already stored, by this process or another
        one, is not counted.
        """
        values = [self._encode(row) for row in rows]
        if not values:
            return 0
        placeholders = ", ".join("?" * len(ROW_KEYS))
        with self._conn:
            before = self._conn.total_changes
            self._conn.executemany(
                f"INSERT OR IGNORE INTO rollouts ({_COLUMNS}) VALUES ({placeholders})", values
            )
            return self._conn.total_changes - before

    def rows(self, **filters: Any) -> list[dict[str, Any]]:
        """Stored rows ordered by (cell, index), optionally where columns equal ``filters``.

        Filters may name ``cell``, a key of CELL_KEYS or ``status``; a NaN or None
        ``magnitude`` matches the rows stored without one. NULL metrics read as NaN.
        """
        unknown_keys(filters, _FILTER_KEYS, source=str(self.path), section="rows")
        clauses, params = [], []
        for key, value in filters.items():
            value = self._encode_value(key, value, "rows filter")
            if value is None:
                clauses.append(f'"{key}" IS NULL')
            else:
                clauses.append(f'"{key}" = ?')
                params.append(value)
        return list(self._iter_rows(clauses, params))

    def _iter_rows(
        self, clauses: list[str] | None = None, params: list[Any] | None = None
    ) -> Iterator[dict[str, Any]]:
        where = f" WHERE {' AND '.join(clauses)}" if clauses else ""
        cursor = self._conn.execute(
            f'SELECT {self._select} FROM rollouts{where} ORDER BY cell, "index"', params or []
        )
        for values in cursor:
            yield self._decode(values)

    def status(self) -> dict[str, Any]:
        """Progress: suite name, total (expected), done, failed (status not ok), left, by_status."""
        suite = self._conn.execute("SELECT name, expected_total FROM suite").fetchone()
        name, total = suite if suite is not None else (None, 0)
        by_status = dict.fromkeys(STATUSES, 0)
        for status, count in self._conn.execute(
            "SELECT status, COUNT(*) FROM rollouts GROUP BY status"
        ):
            by_status[status] = count
        done = sum(by_status.values())
        return {
            "suite": name,
            "total": total,
            "done": done,
            "failed": done - by_status["ok"],
            "left": total - done,
            "by_status": by_status,
        }

    # -- export ---------------------------------------------------------------------------

    def export_csv(self, path: str | os.PathLike[str]) -> int:
        """Write every row to a CSV file typed by :data:`EXPORT_COLUMNS`; return the row count.

        One header line of the column names, then one line per rollout ordered by
        (cell, index). A null (a metric that does not apply, a missing magnitude, an empty
        string) is an empty field, never ``nan``; a bool is ``true`` or ``false``; an int64
        is written without a decimal point; ``mismatch_values`` is JSON. Beside the file,
        :func:`csv_schema_path` (``results.csv`` → ``results.schema.json``) holds the
        schema version and every column's type (:func:`export_schema`), with the
        matching pandas dtype and DuckDB type, so each reader types the columns alike::

            schema = json.loads(csv_schema_path("results.csv").read_text())
            dtype = {c["name"]: c["pandas"] for c in schema["columns"]}
            pd.read_csv("results.csv", dtype=dtype, keep_default_na=False, na_values=[""])
            duckdb.read_csv("results.csv")  # types auto-detected; or columns=, from "duckdb"
            pyarrow.csv.read_csv(  # strings_can_be_null: an empty string field is null
                "results.csv",
                convert_options=pyarrow.csv.ConvertOptions(
                    null_values=[""], strings_can_be_null=True, column_types=...
                ),
            )

        (pandas' default NA strings would also read a plan named ``NA`` as null, hence
        ``keep_default_na=False``.)
        """
        path = Path(path)
        count = 0
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(ROW_KEYS)
            for row in self._export_rows():
                writer.writerow(_csv_field(row[k]) for k in ROW_KEYS)
                count += 1
        provenance = self._export_provenance()
        schema = {
            "schema_version": EXPORT_SCHEMA_VERSION,
            "wf_mujoco_version": provenance["version"],
            "suite": provenance["suite"],
            "spec_hash": provenance["spec_hash"],
            "rows": count,
            "csv": {"delimiter": ",", "header": True, "null": "", "true": "true", "false": "false"},
            "columns": export_schema()["columns"],
        }
        csv_schema_path(path).write_text(json.dumps(schema, indent=2) + "\n", encoding="utf-8")
        return count

    def export_parquet(self, path: str | os.PathLike[str]) -> int:
        """Write every row to a Parquet file typed by :data:`EXPORT_COLUMNS`; return the
        row count.

        Written through pyarrow with an explicit schema: string, int64, float64 and bool
        columns, nulls as nulls (never NaN) where a metric does not apply or a field is
        empty, ``mismatch_values`` as JSON. The file's key-value metadata holds
        ``wf_mujoco.schema_version`` (:data:`EXPORT_SCHEMA_VERSION`), ``wf_mujoco.version``
        and the suite's ``wf_mujoco.suite`` and ``wf_mujoco.spec_hash``.

        Needs the optional dependency pyarrow.
        """
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            raise ConfigError(
                "parquet export needs pyarrow: pip install 'wf_mujoco[parquet]'"
            ) from exc
        arrow = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64()}
        arrow["bool"] = pa.bool_()
        fields = [pa.field(c.name, arrow[c.type], nullable=c.nullable) for c in EXPORT_COLUMNS]
        metadata = {"wf_mujoco.schema_version": str(EXPORT_SCHEMA_VERSION)}
        for key, value in self._export_provenance().items():
            if value is not None:
                metadata[f"wf_mujoco.{key}"] = str(value)
        schema = pa.schema(fields, metadata=metadata)
        columns: dict[str, list[Any]] = {k: [] for k in ROW_KEYS}
        for row in self._export_rows():
            for k in ROW_KEYS:
                columns[k].append(row[k])
        pq.write_table(pa.table(columns, schema=schema), path)
        return len(columns["cell"])

    def _export_provenance(self) -> dict[str, str | None]:
        """This wf_mujoco's version and the suite's name and spec hash (None before one)."""
        suite = self._conn.execute("SELECT name, spec_hash FROM suite").fetchone()
        name, spec_hash = suite if suite is not None else (None, None)
        return {
            "version": package_versions(["wf_mujoco"])["wf_mujoco"],
            "suite": name,
            "spec_hash": spec_hash,
        }

    def _export_rows(self) -> Iterator[dict[str, Any]]:
        """Stored rows ordered by (cell, index) as the exports' Python values: None for
        null, bool, int, float, str (:data:`EXPORT_COLUMNS`)."""
        cursor = self._conn.execute(f'SELECT {self._select} FROM rollouts ORDER BY cell, "index"')
        for values in cursor:
            row = dict(zip(ROW_KEYS, values, strict=True))
            yield {c.name: _export_value(c, row[c.name], row) for c in EXPORT_COLUMNS}

    # -- row encoding ---------------------------------------------------------------------

    def _encode(self, row: Mapping[str, Any]) -> tuple[Any, ...]:
        """The SQL values of one row, checked against ROW_KEYS and STATUSES."""
        where = f"row {row.get('cell')!r} #{row.get('index')!r}"
        missing = [k for k in ROW_KEYS if k not in row and k not in _ADDED]
        if missing:
            raise ConfigError(
                f"{where} lacks the key {missing[0]!r}; a row has exactly the keys of ROW_KEYS"
            )
        unknown_keys(row, ROW_KEYS, source=where)
        if row["status"] not in STATUSES:
            raise ConfigError(
                f"{where} has status {row['status']!r}; statuses are {', '.join(STATUSES)}"
            )
        return tuple(self._encode_value(k, row.get(k), where) for k in ROW_KEYS)

    @staticmethod
    def _encode_value(key: str, value: Any, where: str) -> Any:
        if value is None:
            return None
        try:
            if key in _REAL:
                value = float(value)
                return None if math.isnan(value) else value
            if key in _INTEGER:
                value = operator.index(value)
                if not -_INT64_MAX - 1 <= value <= _INT64_MAX:
                    raise ValueError("outside the 64-bit integers SQLite stores")
                return value
            if key in _JSON:
                return json.dumps(dict(value), default=_json_default, sort_keys=True)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: {key} = {value!r} cannot be stored: {exc}") from exc
        return str(value)

    @staticmethod
    def _decode(values: tuple[Any, ...]) -> dict[str, Any]:
        row = dict(zip(ROW_KEYS, values, strict=True))
        for key in _REAL:
            if row[key] is None:
                row[key] = math.nan
        for key in _JSON:
            if row[key] is not None:
                row[key] = json.loads(row[key])
        return row
