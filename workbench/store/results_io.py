"""A study folder's rows: kept in SQLite, exported as CSV, written by one run at a time.

A study folder holds three long tables:

- ``results``: one row per cell, the result columns (:data:`workbench.store.columns.RESULT_COLUMNS`),
  then how many history and trajectory rows the cell has (:data:`CELL_COLUMNS`);
- ``histories``: the histories as the workbench evaluated them
  (:class:`workbench.measure.metrics.EvaluatedHistory`), one row per (cell, record), in the method's
  ``unit``;
- ``trajectories``: the returned postures, one row per (cell, sequence, step), ``x`` as a JSON
  list, so that figures can be rebuilt from the tables alone;

and ``runs``, the machine and software of each run that computed rows
(:func:`workbench.store.provenance.environment`).

**The store** is ``results.sqlite`` (SQLite from the standard library, in WAL mode, each commit
synced to disk). A cell's rows go in one transaction, so a cell is in the store whole or not at
all, whenever the process is killed; the key (study, task, method, parameter hash, seed) is the
results table's primary key, so no cell can be there twice. Every row of the three tables carries
a checksum of its fields (``crc32``, the rule of the CSV lines': :func:`workbench.store.csv_tables.checksum`
over the text of its stored fields), verified whenever it is read: SQLite checks its pages' structure,
not what a row's text says, so a digit changed inside the file (bit rot, an edit, a damaged copy)
would otherwise be read as stored. A row that does not match is never returned: it and the other rows
of its cell are moved to ``results.sqlite.quarantine`` (one JSON line each), with one warning line,
and the cell is computed again by the next run (:func:`_quarantine_damaged`). Each row also records what computed it
(its task's content hash, its method's version, the code: :mod:`workbench.store.inputs`), which a
resume checks. Readers (``workbench report`` and
``plot``, even while a run writes) see only committed cells.

**One run at a time** writes a folder: :class:`ResultStore` holds an exclusive lock on
``.lock`` (``fcntl.flock``, which the operating system releases however the process ends); a
second run is refused in one line, or waits for the folder with ``wait``.

**The CSV files** ``results.csv``, ``histories.csv``, ``trajectories.csv`` and ``runs.jsonl``
are exports of the store (:mod:`workbench.store.csv_tables`: one line per row, each with a checksum),
written atomically when a run ends, is interrupted, or ``workbench report`` runs. They are what
a user reads, commits or copies. A folder that has the CSVs but no store (copied without it, or
written by an earlier version), or whose store is damaged, is rebuilt from them: only whole,
verified lines of complete cells are taken; every other line is moved to ``NAME.csv.quarantine``
beside the file, with one warning line naming it, and its cell is computed again.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import json
import operator
import os
import sqlite3
import sys
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.errors import WorkbenchError
from workbench.files import TEMPORARY_SUFFIX, atomic_path, remove_stale_temporaries, write_bytes
from workbench.store.columns import IDENTITY_COLUMNS, RESULT_COLUMNS
from workbench.store.csv_tables import (
    CHECKSUM,
    SEPARATOR,
    BadLine,
    TableError,
    checksum,
    csv_text,
    joined_checksum,
    parse_table,
    render,
)
from workbench.store.inputs import Inputs

KEY = ("study", "task", "method", "param_hash", "seed")
CELL_COLUMNS = ("history_rows", "trajectory_rows")
"""How many rows of ``histories`` and ``trajectories`` a cell has: a cell rebuilt from CSV files
counts only when all of them are there."""
HISTORY_COLUMNS = (
    *KEY,
    "record",
    "iteration",
    "unit",
    "kind",
    "start",
    "seconds",
    "error",
    "smoothness",
    "objective",
    "best_objective",
)
TRAJECTORY_COLUMNS = (*KEY, "sequence", "step", "x")
TABLES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "results": ((*RESULT_COLUMNS, *CELL_COLUMNS), KEY),
    "histories": (HISTORY_COLUMNS, (*KEY, "record")),
    "trajectories": (TRAJECTORY_COLUMNS, (*KEY, "sequence", "step")),
}
"""Per table, its columns and its primary key."""
INTEGER_COLUMNS = ("seed", "record", "sequence", "step")
"""Columns stored as SQLite integers (they order the rows); every other field is stored as the
text its CSV export shows (:func:`workbench.store.csv_tables.render`)."""
TEXT_COLUMNS = ("message", "known_failure", "info", *IDENTITY_COLUMNS)
"""Result columns that are text: an empty cell reads as ``""``, not NaN (and a task hash of digits
alone, or a method version ``2``, as text)."""
DATABASE = "results.sqlite"
LOCK = ".lock"
RUNS = "runs.jsonl"
FORMAT = 7
"""The store's layout version (``PRAGMA user_version``)."""
ADDED_IN_3 = ("max_step", "path_length_joint", "drift")
"""Result columns added in layout 3 (the continuity metrics): NaN in the rows of an earlier layout,
measured before they existed (``--fresh`` measures them)."""
ADDED_IN_4 = ("info",)
"""Result columns added in layout 4 (the solution's ``info``): empty in the rows of an earlier
layout, computed before it was kept (``--fresh`` computes them again)."""
ADDED_IN_5 = ("repeat_s",)
"""Result columns added in layout 5 (the seconds of the cycles repeated for ``drift``): NaN in the
rows of an earlier layout, which did not time them."""
ADDED_IN_6 = IDENTITY_COLUMNS
"""Result columns added in layout 6 (what computed a row: its task's content hash, its method's
version, the code's version and commit; :mod:`workbench.store.inputs`): empty in the rows of an
earlier layout, which a resume keeps unchecked, with a warning."""
ADDED_IN_7 = (CHECKSUM,)
"""The column added to every table in layout 7: each row's checksum (:func:`_stored`). The rows of an
earlier layout hold ``""`` there and are read unchecked (the upgrade's warning says so): their
fields were never summed when written, and summing them now would vouch for whatever the file holds."""
QUARANTINE = f"{DATABASE}.quarantine"
"""Where the rows whose checksum does not match go, with the other rows of their cells."""


@dataclass(frozen=True)
class Added:
    """Result columns a layout added: what the rows of an earlier layout hold in them (the text of
    a field) and how the upgrade's warning names them."""

    columns: tuple[str, ...]
    fill: str
    named: str


EARLIEST = 2
"""The earliest layout a store is upgraded from, and its ``results.csv`` read in (with checksums;
an earlier version's files, without them, are read too: :func:`_parse`)."""
ADDED = {
    3: Added(ADDED_IN_3, render(float("nan")), "the continuity columns as NaN"),
    4: Added(ADDED_IN_4, "", "an empty info column"),
    5: Added(ADDED_IN_5, render(float("nan")), "repeat_s as NaN"),
    6: Added(ADDED_IN_6, "", "no record of their task's content, method version or code"),
    7: Added((), "", "an empty checksum, so that they are read unchecked"),
}
"""Per layout after :data:`EARLIEST`, the result columns it added (layout 7 added none, but a
checksum to every table: :data:`ADDED_IN_7`). A store of an earlier layout is
upgraded in place (:func:`_upgrade`) and its ``results.csv`` read (:func:`_parse`), the columns
added since holding their :attr:`Added.fill`."""


@dataclass
class CellOutput:
    """What one cell produced: its result row, its history rows and its trajectory rows."""

    row: dict[str, Any]
    history: list[dict[str, Any]] = field(default_factory=list)
    trajectory: list[dict[str, Any]] = field(default_factory=list)


class FolderBusyError(WorkbenchError):
    """Another run is writing the study folder."""


class StoreError(WorkbenchError):
    """A study folder cannot be opened: not writable, or its files cannot be read."""


def _warn(message: str) -> None:
    print(f"workbench: warning: {message}", file=sys.stderr, flush=True)


def _counted(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _key(values: dict[str, Any]) -> tuple:
    return (
        str(values["study"]),
        str(values["task"]),
        str(values["method"]),
        str(values["param_hash"]),
        int(values["seed"]),
    )


def _sql_value(column: str, value: Any) -> Any:
    return int(value) if column in INTEGER_COLUMNS else render(value)


def _stored(table: str, field: Any) -> list[Any]:
    """A row of ``table`` as the store keeps it: its fields (``field(column)`` each, as
    :func:`_sql_value` stores it), then their checksum."""
    values = [_sql_value(c, field(c)) for c in TABLES[table][0]]
    return [*values, checksum(_texts(values))]


def _texts(values: Iterable[Any]) -> list[str]:
    """The text of stored fields, as :func:`render` gives it for what SQLite holds and returns
    (text, an integer, or NULL for none): what a row's checksum sums."""
    return ["" if v is None else str(v) for v in values]


def _matches(table: str) -> str:
    """SQL for whether a row of ``table`` matches its checksum (:func:`_stored`): its fields' text
    (:func:`_texts`: SQLite writes an integer as its digits, NULL here as ``''``) joined in SQL and
    summed by :func:`joined_checksum`, one call a row. A row of an earlier layout (``''``:
    :data:`ADDED_IN_7`) is taken unchecked."""
    joined = f" || char({ord(SEPARATOR)}) || ".join(f"ifnull(\"{c}\", '')" for c in TABLES[table][0])
    return f'("{CHECKSUM}" = \'\' OR "{CHECKSUM}" = {CHECKSUM_SQL}({joined}))'


CHECKSUM_SQL = "workbench_checksum"
"""The SQL function (:func:`joined_checksum`) that every connection to a store has (:func:`_connect`)."""


def _insert(table: str) -> str:
    """The SQL that adds a row of ``table`` (as :func:`_stored` gives it)."""
    return f"INSERT INTO {table} VALUES ({', '.join('?' * (len(TABLES[table][0]) + 1))})"


def _order(table: str) -> str:
    """The table's key columns, quoted for SQL: its primary key and its order."""
    return ", ".join(f'"{c}"' for c in TABLES[table][1])


def _names(table: str) -> str:
    """The table's columns, then its checksum, quoted for SQL."""
    return ", ".join(f'"{c}"' for c in (*TABLES[table][0], CHECKSUM))


def _schema(connection: sqlite3.Connection) -> None:
    for table, (columns, key) in TABLES.items():
        declared = ", ".join(
            f'"{c}" INTEGER NOT NULL' if c in INTEGER_COLUMNS else f'"{c}" TEXT NOT NULL' if c in key else f'"{c}"'
            for c in columns
        )
        connection.execute(
            f"CREATE TABLE IF NOT EXISTS {table} ({declared}, \"{CHECKSUM}\" TEXT NOT NULL DEFAULT '', "
            f"PRIMARY KEY ({_order(table)}))"
        )
    connection.execute("CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY, record TEXT NOT NULL)")
    connection.execute("CREATE TABLE IF NOT EXISTS exports (name TEXT PRIMARY KEY, sha256 TEXT NOT NULL)")
    connection.execute(f"PRAGMA user_version = {FORMAT}")


def _connect(path: Path, read_only: bool = False) -> sqlite3.Connection:
    """A connection in autocommit mode (transactions are explicit), WAL journal, synced commits."""
    if read_only:
        connection = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, isolation_level=None, timeout=60)
    else:
        connection = sqlite3.connect(path, isolation_level=None, timeout=60)
        connection.execute("PRAGMA journal_mode = WAL")
        connection.execute("PRAGMA synchronous = FULL")
    connection.create_function(CHECKSUM_SQL, 1, joined_checksum, deterministic=True)
    return connection


def _check(connection: sqlite3.Connection, thorough: bool = False) -> str:
    """Why the store cannot be used (damaged, another layout), or ``""``. ``thorough`` (a run
    opening the store) also checks that each index holds what its table does (``integrity_check``,
    not ``quick_check``): the runs look up and add cells by their key's index, while the readers
    read the tables alone (:func:`_rows`)."""
    try:
        verdict = connection.execute(f"PRAGMA {'integrity_check' if thorough else 'quick_check'}").fetchone()[0]
        version = connection.execute("PRAGMA user_version").fetchone()[0]
        tables = {row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.DatabaseError as error:
        return str(error)
    if verdict != "ok":
        return f"integrity check: {verdict}"
    if version != FORMAT or not {*TABLES, "runs", "exports"} <= tables:
        return f"layout {version} with tables {sorted(tables)}, expected layout {FORMAT}"
    return ""


def _earlier_files(folder: Path) -> list[Path]:
    """What ``fresh`` discards: the store, its exports, and what earlier rebuilds and exports set
    aside (quarantined lines, a damaged store, changed exports)."""
    names = [DATABASE, *(f"{t}.csv" for t in TABLES), RUNS]
    aside = [p for name in names for p in folder.glob(f"{name}.*") if p.suffix != TEMPORARY_SUFFIX]
    return [*_database_files(folder), *(folder / name for name in names), *aside]


def _database_files(folder: Path) -> list[Path]:
    return [folder / (DATABASE + suffix) for suffix in ("", "-wal", "-shm")]


class ResultStore:
    """The store of one study folder, opened for resuming (or afresh), held by one run at a time.

    Args:
        folder: The study folder (created if missing).
        fresh: Discard the folder's rows and exports first.
        wait: When another run holds the folder, wait for it instead of raising
            :class:`FolderBusyError`.
    """

    def __init__(self, folder: Path, fresh: bool = False, wait: bool = False) -> None:
        self.folder = Path(folder)
        self._lock = _acquire(self.folder, wait)
        try:
            if fresh:
                for path in _earlier_files(self.folder):
                    path.unlink(missing_ok=True)
            remove_stale_temporaries(self.folder, [*(f"{t}.csv" for t in TABLES), RUNS, DATABASE])
            with _sqlite_errors(self.folder):
                self.connection = _open(self.folder)
            self.done: set[tuple] = {
                tuple(row) for row in self.connection.execute(f"SELECT {_order('results')} FROM results")
            }
        except BaseException:
            self.close()
            raise
        self.inputs: Inputs | None = None
        """What this run computes from (:func:`workbench.store.inputs.check_resume` sets it): each
        row appended is stamped with it."""

    def identities(self) -> list[tuple[tuple, str, str]]:
        """Per stored cell, its key, task hash and method version (``""`` where not recorded)."""
        rows = self.connection.execute(f'SELECT {_order("results")}, "task_hash", "method_version" FROM results')
        return [(tuple(row[: len(KEY)]), row[len(KEY)] or "", row[len(KEY) + 1] or "") for row in rows]

    def discard(self, keys: Iterable[tuple]) -> None:
        """Remove the cells ``keys`` (their rows of every table) in one transaction."""
        keys = list(keys)
        where = " AND ".join(f'"{c}" = ?' for c in KEY)
        with self._transaction():
            for table in TABLES:
                self.connection.executemany(f"DELETE FROM {table} WHERE {where}", keys)
        self.done.difference_update(keys)

    def append(self, output: CellOutput) -> None:
        """Add one cell (its result, history and trajectory rows) in one transaction."""
        stamped = output.row if self.inputs is None else self.inputs.stamped(output.row)
        row = {**stamped, "history_rows": len(output.history), "trajectory_rows": len(output.trajectory)}
        history = [{**record, "record": index} for index, record in enumerate(output.history)]
        with self._transaction():
            for table, rows in (("histories", history), ("trajectories", output.trajectory), ("results", [row])):
                self.connection.executemany(_insert(table), [_stored(table, r.get) for r in rows])
        self.done.add(_key(output.row))

    def add_run(self, record: dict[str, Any]) -> None:
        """Record a run's machine and software (:func:`workbench.store.provenance.environment`)."""
        with self._transaction():
            self.connection.execute("INSERT INTO runs (record) VALUES (?)", (json.dumps(record, sort_keys=True),))

    @contextlib.contextmanager
    def _transaction(self):
        with _sqlite_errors(self.folder), _immediate(self.connection):
            yield

    def export(self) -> None:
        """Write the CSV files and ``runs.jsonl`` from the store, each atomically."""
        with _sqlite_errors(self.folder):
            export(self.connection, self.folder)

    def close(self) -> None:
        """Close the store and let another run have the folder."""
        connection = getattr(self, "connection", None)
        if connection is not None:
            with contextlib.suppress(sqlite3.Error):  # at rest one file; a reader still open keeps WAL
                connection.execute("PRAGMA journal_mode = DELETE")
            connection.close()
            self.connection = None
        if not self._lock.closed:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def finish(self) -> None:
        """:meth:`export`, then :meth:`close` (also when the export fails)."""
        try:
            self.export()
        finally:
            self.close()


@contextlib.contextmanager
def _immediate(connection: sqlite3.Connection):
    """A write transaction on ``connection`` for the block (``BEGIN IMMEDIATE``: the write lock at
    once), committed at its end, rolled back if it raises."""
    connection.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        connection.execute("ROLLBACK")
        raise
    connection.execute("COMMIT")


@contextlib.contextmanager
def _sqlite_errors(folder: Path):
    """SQLite's operational errors (a full disk, a file it cannot open) as one-line
    :class:`StoreError`; what was committed before stays."""
    try:
        yield
    except sqlite3.OperationalError as error:
        raise StoreError(f"cannot write the store {folder / DATABASE}: {error}") from None


def _acquire(folder: Path, wait: bool):
    """Create ``folder`` if needed and take its lock; a one-line error if it cannot be written."""
    if folder.exists() and not folder.is_dir():
        raise StoreError(f"{folder} is a file, not a folder: give --out a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = open(folder / LOCK, "a+", encoding="utf-8")  # held until close()
    except OSError as error:
        raise StoreError(f"cannot write to {folder}: {error.strerror or error}") from None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        if wait:
            print(f"workbench: waiting for the run that is writing {folder} to end ...", file=sys.stderr, flush=True)
            fcntl.flock(lock, fcntl.LOCK_EX)
            return lock
        lock.close()
        raise FolderBusyError(
            f"{folder} is being written by another run: wait for it to end (or rerun with --wait), "
            "or give this one another --out"
        ) from None
    return lock


def _open(folder: Path) -> sqlite3.Connection:
    """The folder's store, made if missing (from the CSV exports, if there are any) and remade
    from them if it is damaged; call with the folder's lock held."""
    path = folder / DATABASE
    if path.exists():
        try:
            connection = _connect(path)
        except sqlite3.DatabaseError as error:
            connection, reason = None, str(error)
        else:
            reason = (
                _upgrade(connection) or _check(connection, thorough=True) or _quarantine_damaged(connection, folder)
            )
        if not reason:
            return connection
        if connection is not None:
            connection.close()
        aside = _set_aside(folder)
        reason = " ".join(reason.split())  # SQLite's integrity report may hold newlines
        _warn(f"{path} is damaged ({reason}); it is moved to {aside.name}, and the store is rebuilt from the CSV files")
    with atomic_path(path) as temporary:  # made whole, then renamed: a rebuild cut short leaves no store
        connection = sqlite3.connect(temporary, isolation_level=None)
        try:
            connection.execute("PRAGMA journal_mode = MEMORY")  # no side files beside the temporary one
            _schema(connection)
            if (folder / "results.csv").exists():
                _rebuild(connection, folder)
        finally:
            connection.close()
    return _connect(path)


def _upgrade(connection: sqlite3.Connection) -> str:
    """Bring a store of layout :data:`EARLIEST` to :data:`FORMAT` - 1 to :data:`FORMAT` in one
    transaction: the results table remade with the columns added since (:data:`ADDED`), each row
    holding their fill. ``""`` when done or not needed; why it failed otherwise (the store is then
    rebuilt from its exports, as a damaged one)."""
    try:
        version = connection.execute("PRAGMA user_version").fetchone()[0]
    except sqlite3.DatabaseError as error:
        return str(error)
    if version not in range(EARLIEST, FORMAT):
        return ""
    held = _layout_columns("results", version)
    columns = (*TABLES["results"][0], CHECKSUM)
    kept = ", ".join(f'"{c}"' if c in held else "?" for c in columns)
    fills = [_fill(c) for c in columns if c not in held]
    earlier = f"results_layout_{version}"
    try:
        with _immediate(connection):
            for table in ("histories", "trajectories"):  # their rows gain an empty checksum: read unchecked
                if CHECKSUM not in {row[1] for row in connection.execute(f"PRAGMA table_info({table})")}:
                    connection.execute(f"ALTER TABLE {table} ADD COLUMN \"{CHECKSUM}\" TEXT NOT NULL DEFAULT ''")
            connection.execute(f"ALTER TABLE results RENAME TO {earlier}")
            _schema(connection)
            connection.execute(f"INSERT INTO results SELECT {kept} FROM {earlier}", fills)
            connection.execute(f"DROP TABLE {earlier}")
    except sqlite3.DatabaseError as error:
        return f"upgrading layout {version}: {error}"
    gained = " and ".join(added.named for layout, added in ADDED.items() if layout > version)
    _warn(f"the store was written by an earlier version (layout {version}): its rows gain {gained} (--fresh computes)")
    return ""


def _layout_columns(table: str, layout: int) -> tuple[str, ...]:
    """The columns ``table`` had in store layout ``layout`` (:data:`EARLIEST` to :data:`FORMAT`):
    today's, less those added after it."""
    later = {c for version, added in ADDED.items() if version > layout for c in added.columns}
    return tuple(c for c in TABLES[table][0] if c not in later)


def _fill(column: str) -> str:
    """What a row of an earlier layout holds in ``column``, which it lacks: the fill of a layout's
    added column (:data:`ADDED`), else ``""`` (a rebuild numbers the records and counts the rows)."""
    return next((added.fill for added in ADDED.values() if column in added.columns), "")


def _set_aside(folder: Path) -> Path:
    """Rename a damaged store (and its journal files) to ``results.sqlite.damaged[-N]``."""
    aside = _free_name(folder, f"{DATABASE}.damaged")
    for path, suffix in zip(_database_files(folder), ("", "-wal", "-shm")):
        if path.exists():
            os.replace(path, aside.with_name(aside.name + suffix))
    return aside


def _rebuild(connection: sqlite3.Connection, folder: Path) -> None:
    """Fill an empty store from the folder's CSV files: whole, verified rows of complete cells,
    each once. Every other line (not whole, a second line with a key already seen, a line of a
    cell whose other lines are missing or damaged) is quarantined, with one warning per file."""
    tables, bad = {}, {}
    for table in TABLES:
        rows, bad[table] = _parse(folder, table)
        tables[table] = _unique(table, rows, bad[table])
    counts = {table: Counter(_row_key(table, row) for row in tables[table]) for table in ("histories", "trajectories")}
    for row in tables["results"]:
        if row[HISTORY_AT] == row[TRAJECTORY_AT] == "":  # an earlier version's file has no counts
            key = _row_key("results", row)
            row[HISTORY_AT], row[TRAJECTORY_AT] = str(counts["histories"][key]), str(counts["trajectories"][key])
    complete = _complete(
        ((_row_key("results", row), row[HISTORY_AT], row[TRAJECTORY_AT]) for row in tables["results"]), counts
    )
    with contextlib.closing(connection.cursor()) as cursor:
        cursor.execute("BEGIN IMMEDIATE")
        for table, rows in tables.items():
            columns = TABLES[table][0]
            kept = [row for row in rows if _row_key(table, row) in complete]
            bad[table] += [
                BadLine(0, "a line of a cell whose other lines are missing or damaged", _line(columns, row))
                for row in rows
                if _row_key(table, row) not in complete
            ]
            cursor.executemany(_insert(table), [_stored(table, dict(zip(columns, row)).get) for row in kept])
        for record in _read_runs_file(folder):
            cursor.execute("INSERT INTO runs (record) VALUES (?)", (json.dumps(record, sort_keys=True),))
        for name in (*(f"{table}.csv" for table in TABLES), RUNS):  # read: their next export replaces them
            if (folder / name).is_file():
                cursor.execute("INSERT INTO exports VALUES (?, ?)", (name, _sha256((folder / name).read_bytes())))
        cursor.execute("COMMIT")
    for table, lines in bad.items():
        _quarantine(folder / f"{table}.csv", lines)


HISTORY_AT, TRAJECTORY_AT = (TABLES["results"][0].index(c) for c in CELL_COLUMNS)
"""Where a result row holds its counts of history and trajectory rows."""


def _complete(results: Iterable[tuple[tuple, Any, Any]], counts: dict[str, Counter]) -> set[tuple]:
    """The cells whose result row (``results``: per row, its cell's key and its counts of history
    and trajectory rows) counts exactly the rows ``counts`` found of the cell (by table, then key)."""
    return {
        key
        for key, histories, trajectories in results
        if (str(histories), str(trajectories)) == (str(counts["histories"][key]), str(counts["trajectories"][key]))
    }


def _quarantine_damaged(connection: sqlite3.Connection, folder: Path) -> str:
    """Move the rows that do not match their checksum, with the other rows of their cells (and of
    any cell without all its rows), to :data:`QUARANTINE` (a JSON line each: table, reason, fields,
    checksum), then out of the store in one transaction, with one warning line; call with the
    folder's lock held, after the store's ``integrity_check`` (the indexes that find a cell's rows
    are then their tables'). ``""``, or why the rows cannot be read (the store is then set aside
    and rebuilt, as a damaged one)."""
    keys = ", ".join(f'"{c}"' for c in KEY)
    where = " AND ".join(f'"{c}" = ?' for c in KEY)
    try:
        damaged = {
            key
            for table in TABLES
            for key in connection.execute(f"SELECT {keys} FROM {table} WHERE NOT {_matches(table)}")
        }
        counts = {
            table: Counter(
                {
                    tuple(row[:-1]): row[-1]
                    for row in connection.execute(f"SELECT {keys}, count(*) FROM {table} GROUP BY {keys}")
                }
            )
            for table in ("histories", "trajectories")
        }
        results = [
            (tuple(row[:-2]), *row[-2:])
            for row in connection.execute(f"SELECT {keys}, history_rows, trajectory_rows FROM results")
        ]
        cells = {key for key, _, _ in results} | set(counts["histories"]) | set(counts["trajectories"])
        out = sorted(cells - _complete(results, counts) | damaged)
        if not out:
            return ""
        reasons: Counter = Counter()
        with open(folder / QUARANTINE, "a", encoding="utf-8") as handle:  # kept before the rows leave the store
            for table in TABLES:
                for key in out:
                    query = f"SELECT {_names(table)}, {_matches(table)} FROM {table} WHERE {where}"
                    for *values, stored, matches in connection.execute(query, key):
                        reasons[bool(matches)] += 1
                        reason = (
                            "a row of a cell whose other rows are missing or damaged"
                            if matches
                            else "its checksum does not match"
                        )
                        record = {
                            "table": table,
                            "reason": reason,
                            "row": dict(zip(TABLES[table][0], values)),
                            CHECKSUM: stored,
                        }
                        handle.write(json.dumps(record, ensure_ascii=False) + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        with _immediate(connection):
            for table in TABLES:
                connection.executemany(f"DELETE FROM {table} WHERE {where}", out)
    except sqlite3.DatabaseError as error:
        return f"reading its rows: {error}"
    one = reasons[False] == 1
    _warn(
        f"{_counted(reasons[False], 'row')} of {folder / DATABASE} {'does' if one else 'do'} not match a checksum "
        "(a field changed since it was written: bit rot, an edit, a damaged copy); with the "
        f"{_counted(reasons[True], 'other row')} of {_counted(len(out), 'cell')} {'it is' if one else 'they are'} "
        f"moved to {QUARANTINE}, "
        "and the next run computes the cells again"
    )
    return ""


def _read(connection: sqlite3.Connection, table: str) -> tuple[list[tuple], list[tuple]]:
    """The rows of ``table`` (fields, checksum, whether they match) in key order, read from the
    table alone, not through its index (which the readers' quick check does not compare with it),
    and sorted here (faster than SQLite's sorter, which moves whole rows): those that match their
    checksum, and those that do not."""
    kept, damaged = [], []
    for row in connection.execute(f"SELECT {_names(table)}, {_matches(table)} FROM {table}"):
        (kept if row[-1] else damaged).append(row)
    kept.sort(key=operator.itemgetter(*(TABLES[table][0].index(c) for c in TABLES[table][1])))
    return kept, damaged


def _parse(folder: Path, table: str) -> tuple[list[list[str]], list[BadLine]]:
    """The verified rows of ``table``'s CSV file (none if it is missing) and its bad lines."""
    path = folder / f"{table}.csv"
    if not path.exists():
        return [], []
    columns = TABLES[table][0]
    layouts = [_layout_columns(table, layout) for layout in range(FORMAT, EARLIEST - 1, -1)]
    legacy = tuple(c for c in layouts[-1] if c not in ("record", *CELL_COLUMNS))  # before the store: no checksums
    *tried, last = dict.fromkeys((*layouts, legacy))  # the distinct layouts, newest first
    data = path.read_bytes()
    for earlier in tried:
        try:
            result = parse_table(data, earlier, str(path))
            break
        except TableError:
            continue
    else:
        earlier, result = last, parse_table(data, last, str(path))  # refused in one line if not a table
    result.rows = [_widen(row, earlier, columns) for row in result.rows]
    if not result.checked:
        _warn(f"{path} was written by an earlier version without checksums: its lines are checked by field count only")
    if table == "histories" and not result.checked:  # an earlier version's histories have no record numbers
        result.rows = _numbered(result.rows, result.bad)
    return result.rows, result.bad


def _numbered(rows: list[list[str]], bad: list[BadLine]) -> list[list[str]]:
    """An earlier version's history rows numbered within their cell in file order; a line equal
    to one before it in the same cell (a doubled line: real records differ at least in their
    seconds) goes to ``bad``."""
    columns = TABLES["histories"][0]
    record_at = columns.index("record")
    numbers: Counter = Counter()
    seen: set[tuple] = set()
    kept = []
    for row in rows:
        if tuple(row) in seen:
            bad.append(BadLine(0, "a second line with a key already seen", _line(columns, row)))
            continue
        seen.add(tuple(row))
        key = _row_key("histories", row)
        row[record_at], numbers[key] = str(numbers[key]), numbers[key] + 1
        kept.append(row)
    return kept


def _row_key(table: str, row: list[str]) -> tuple[str, ...]:
    """The cell key of a row of ``table`` (fields as text)."""
    columns = TABLES[table][0]
    return tuple(row[columns.index(c)] for c in KEY)


def _widen(row: list[str], earlier: tuple[str, ...], columns: tuple[str, ...]) -> list[str]:
    """A row of an earlier layout's ``earlier`` columns in ``columns``, each missing field holding
    its :func:`_fill`."""
    values = dict(zip(earlier, row))
    return [values.get(c, _fill(c)) for c in columns]


def _line(columns: tuple[str, ...], row: list[str]) -> bytes:
    """A verified row as its CSV line (with its checksum), to quarantine it."""
    return csv_text(columns, [row]).split("\n", 1)[1].encode("utf-8")


def _unique(table: str, rows: list[list[str]], bad: list[BadLine]) -> list[list[str]]:
    """``rows`` with each key once (the first); the others added to ``bad``."""
    columns, key = TABLES[table]
    positions = [columns.index(c) for c in key]
    seen: set[tuple] = set()
    unique = []
    for row in rows:
        value = tuple(row[p] for p in positions)
        if value in seen:
            bad.append(BadLine(0, "a second line with a key already seen", _line(columns, row)))
        else:
            seen.add(value)
            unique.append(row)
    return unique


def _quarantine(path: Path, bad: list[BadLine]) -> None:
    """Append ``bad`` lines to ``PATH.quarantine`` and warn once, naming it."""
    if not bad:
        return
    side = path.with_name(path.name + ".quarantine")
    with open(side, "ab") as handle:
        for line in bad:
            handle.write(line.raw.rstrip(b"\n") + b"\n")
        handle.flush()
        os.fsync(handle.fileno())
    reasons = Counter(f"line {b.number}: {b.reason}" if b.number else b.reason for b in bad)
    where = "; ".join(f"{reason}" + (f" ({n} lines)" if n > 1 else "") for reason, n in list(reasons.items())[:3])
    more = f"; and {len(reasons) - 3} more" if len(reasons) > 3 else ""
    _warn(
        f"{len(bad)} lines of {path} are not taken ({where}{more}); they are moved to {side.name}, and a cell "
        "left without all its lines is computed again by the next run"
    )


def _read_runs_file(folder: Path) -> list[dict[str, Any]]:
    """The complete lines of ``runs.jsonl`` (a line cut short is left out)."""
    path = folder / RUNS
    if not path.exists():
        return []
    runs, left_out = [], 0
    for line in path.read_bytes().decode("utf-8", "replace").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            record = None
        if isinstance(record, dict):
            runs.append(record)
        else:
            left_out += 1
    if left_out:
        _warn(f"{left_out} lines of {path} are not a run's record (cut short, or edited); the summary leaves them out")
    return runs


def export(connection: sqlite3.Connection, folder: Path) -> None:
    """Write the tables as CSV files and the runs as ``runs.jsonl``, each atomically, from one
    snapshot of the store. A file that is not what the store last exported (edited by hand, or
    copied in from elsewhere) is first moved aside, with a warning: the store is the truth, and
    nothing in the folder is overwritten unseen."""
    connection.execute("BEGIN")
    try:
        tables = {table: _read(connection, table) for table in TABLES}
        runs = "".join(record + "\n" for (record,) in connection.execute("SELECT record FROM runs ORDER BY id"))
        exported = dict(connection.execute("SELECT name, sha256 FROM exports"))
    finally:
        connection.execute("COMMIT")
    if any(damaged for _, damaged in tables.values()):  # changed since the store was opened: out, then export
        reason = _quarantine_damaged(connection, folder)
        if reason:
            raise StoreError(f"cannot read the store {folder / DATABASE}: {reason}")
        return export(connection, folder)
    texts = {
        f"{table}.csv": csv_text(TABLES[table][0], (_texts(row[:-2]) for row in rows))
        for table, (rows, _) in tables.items()
    }
    texts[RUNS] = runs
    for name, text in texts.items():
        path, data = folder / name, text.encode("utf-8")
        if path.exists() and _sha256(path.read_bytes()) not in (exported.get(name), _sha256(data)):
            aside = _free_name(folder, f"{name}.changed")
            os.replace(path, aside)
            _warn(
                f"{path} is not what the store last exported (edited, or copied in from elsewhere); it is moved to "
                f"{aside.name} and written again from {DATABASE} (to take rows from it instead, remove {DATABASE})"
            )
        write_bytes(path, data)
        connection.execute("INSERT OR REPLACE INTO exports VALUES (?, ?)", (name, _sha256(data)))


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _free_name(folder: Path, name: str) -> Path:
    """``folder / name``, or ``name-2``, ``name-3`` ... whichever does not exist yet."""
    number, path = 1, folder / name
    while path.exists():
        number += 1
        path = folder / f"{name}-{number}"
    return path


@contextlib.contextmanager
def reading(folder: str | Path):
    """A read-only connection to ``folder``'s store, for one consistent snapshot. A folder with
    CSV files but no store (or a damaged one) has its store rebuilt first, under the folder's lock
    (waiting for a rebuild in progress)."""
    folder = Path(folder)
    path = folder / DATABASE
    if not path.exists() or _check_read_only(path):
        if not (folder / "results.csv").exists() and not path.exists():
            raise StoreError(f"{folder} has no results (no {DATABASE} nor results.csv): run the study first")
        ResultStore(folder, wait=True).close()  # rebuilds it under the lock (or waits for one in progress)
    connection = _connect(path, read_only=True)
    try:
        connection.execute("BEGIN")
        yield connection
        connection.execute("COMMIT")
    finally:
        connection.close()


def _check_read_only(path: Path) -> str:
    connection = _connect(path, read_only=True)
    try:
        return _check(connection)
    finally:
        connection.close()


def read_table(folder: str | Path, name: str) -> pd.DataFrame:
    """One of the tables (``results.csv``, ``histories.csv``, ``trajectories.csv``) as a
    DataFrame of its committed rows, typed as pandas reads its CSV export: keys typed
    (``param_hash`` as text), the :data:`TEXT_COLUMNS` as text."""
    table = name.removesuffix(".csv")
    if table not in TABLES:
        raise KeyError(f"no table {name!r}; the tables are {', '.join(f'{t}.csv' for t in TABLES)}")
    with reading(folder) as connection:
        rows, damaged = _read(connection, table)
    if damaged and _repaired(Path(folder)):
        with reading(folder) as connection:
            rows, damaged = _read(connection, table)
    if damaged:  # the folder cannot be repaired now: the damaged rows' cells are left out of this read
        cells = {_row_key(table, list(row)) for row in damaged}
        rows = [row for row in rows if _row_key(table, list(row)) not in cells]
        _warn(
            f"{_counted(len(damaged), 'row')} of {Path(folder) / DATABASE} not matching a checksum, while a run "
            f"holds the folder: {_counted(len(cells), 'cell')} left out of {name} (the next run moves them to "
            f"{QUARANTINE} and computes them again)"
        )
    buffer = io.StringIO()  # the rows as CSV text (the export without its checksums), then typed as pandas types it
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(TABLES[table][0])
    writer.writerows(row[:-2] for row in rows)
    buffer.seek(0)
    frame = pd.read_csv(
        buffer, dtype={"param_hash": str, "study": str, **dict.fromkeys(TEXT_COLUMNS, str)}, keep_default_na=True
    )
    for column in TEXT_COLUMNS:
        if column in frame:
            frame[column] = frame[column].fillna("")
    return frame


def _repaired(folder: Path) -> bool:
    """Open ``folder``'s store for a moment, which moves its damaged rows to :data:`QUARANTINE`
    (:func:`_quarantine_damaged`); whether it could (not while a run holds the folder, nor when
    it cannot be written)."""
    try:
        ResultStore(folder).close()
    except (FolderBusyError, StoreError):
        return False
    return True


def stored_rows(folder: str | Path) -> int:
    """How many cells ``folder``'s store has committed, read without waiting for anything (0 when
    it has no store yet, or one that cannot be read): to watch a run from outside."""
    try:
        connection = _connect(Path(folder) / DATABASE, read_only=True)
    except sqlite3.Error:
        return 0
    try:
        return connection.execute("SELECT count(*) FROM results").fetchone()[0]
    except sqlite3.Error:
        return 0
    finally:
        connection.close()


def read_runs(folder: str | Path) -> list[dict[str, Any]]:
    """The runs recorded in ``folder``'s store, oldest first."""
    with reading(folder) as connection:
        return [json.loads(record) for (record,) in connection.execute("SELECT record FROM runs ORDER BY id")]


def export_folder(folder: str | Path) -> bool:
    """Write ``folder``'s CSV exports from its store, unless a run holds the folder (it exports
    them itself when it ends); whether they were written."""
    try:
        store = ResultStore(Path(folder))
    except FolderBusyError:
        return False
    store.finish()
    return True


def trajectories(frame: pd.DataFrame) -> list:
    """Per sequence, the (n_steps, dof) postures of one cell's trajectory rows."""
    import numpy as np

    out = []
    for _, group in frame.sort_values(["sequence", "step"]).groupby("sequence", sort=True):
        out.append(np.array([json.loads(x) for x in group["x"]]))
    return out
