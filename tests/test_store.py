"""The results store: rows whole or not at all, corrupt CSV lines quarantined, no row lost or
doubled by kills, concurrent runs or Ctrl-C."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from shared import default_signals, group_processes, wait_for_rows

from workbench.errors import WorkbenchError
from workbench.interface.registry import load_plugin, make
from workbench.model.standard_tasks import load_task
from workbench.running.runner import INFO_LIMIT, info_json, run
from workbench.running.study_runner import run_study
from workbench.store.columns import TIME_COLUMNS
from workbench.store.csv_tables import CHECKSUM, csv_text, parse_table
from workbench.store.method_records import METHODS
from workbench.store.results_io import (
    ADDED,
    ADDED_IN_3,
    ADDED_IN_6,
    DATABASE,
    FORMAT,
    KEY,
    QUARANTINE,
    TABLES,
    CellOutput,
    FolderBusyError,
    ResultStore,
    read_table,
    stored_rows,
)
from workbench.store.task_records import TASKS

load_plugin("study_methods")
TESTS = os.path.dirname(__file__)
NAMES = tuple(f"{table}.csv" for table in TABLES)


def comparable(folder: Path) -> dict[str, pd.DataFrame]:
    """Each table without the measured times (which differ from run to run)."""
    drop = [*TIME_COLUMNS, "seconds"]
    return {name: read_table(folder, name).drop(columns=drop, errors="ignore").reset_index(drop=True) for name in NAMES}


def assert_same_rows(folder: Path, reference: Path) -> None:
    for name, frame in comparable(folder).items():
        pd.testing.assert_frame_equal(frame, comparable(reference)[name], obj=name)


@pytest.fixture(scope="session")
def reference(tmp_path_factory) -> Path:
    """A finished SLOW study (12 rows: two tasks, a test method and the pseudoinverse, 3 seeds),
    once per process (its tests are not all run one after the other: conftest's ``FIRST``)."""
    from study_methods import SLOW

    folder = tmp_path_factory.mktemp("reference")
    run_study(SLOW, folder, quiet=True)
    return folder


def cells_of(folder: Path) -> set[tuple]:
    """The keys of the cells in ``folder``'s store."""
    store = ResultStore(folder)
    store.close()
    return store.done


def csv_copy(reference: Path, target: Path) -> Path:
    """The reference's CSV exports alone (no store): what a user copies or commits."""
    target.mkdir()
    for name in (*NAMES, "runs.jsonl"):
        shutil.copy(reference / name, target / name)
    return target


# --- the CSV corruption corpus: every case recovers with a warning or refuses in one line --------


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _middle(data: bytes, change) -> bytes:
    lines = _lines(data)
    index = len(lines) // 2
    lines[index] = change(lines[index])
    return b"\n".join(lines)


CORRUPTIONS = {
    # name: (how the file's bytes change, lines whose cells are lost: None = whatever the file loses)
    "a truncated last line": lambda d: d[:-7],
    "a missing final newline": lambda d: d[:-1],
    "a middle line cut short": lambda d: _middle(d, lambda line: line[: len(line) // 2]),
    "a digit changed": lambda d: _middle(d, lambda line: line.replace(b"1", b"2", 1) if b"1" in line else line + b"2"),
    "a garbage line": lambda d: _middle(d, lambda line: line + b"\n#%&!garbage,,,\x00\x01"),
    "a duplicated line": lambda d: _middle(d, lambda line: line + b"\n" + line),
    "an extra field": lambda d: _middle(d, lambda line: line.replace(b",", b",extra,", 1)),
    "a quote opening a field": lambda d: _middle(d, lambda line: line.replace(b",", b',"', 1)),
    "a quote inside a field": lambda d: _middle(d, lambda line: line[:5] + b'"' + line[5:]),
    "invalid UTF-8": lambda d: _middle(d, lambda line: line[:3] + b"\xff\xfe" + line[3:]),
    "an empty middle line": lambda d: _middle(d, lambda line: line + b"\n"),
    "CRLF line ends": lambda d: d.replace(b"\n", b"\r\n"),
    "header only": lambda d: _lines(d)[0] + b"\n",
    "empty": lambda d: b"",
    "lines swapped": lambda d: b"\n".join([_lines(d)[0], *reversed(_lines(d)[1:-1]), b""]),
}
"""Damage done to one CSV file of a folder that has no store, before a run rebuilds it."""

REFUSED = {
    "garbage": lambda d: b"\x89PNG not a table at all\n\x00\x01\x02",
    "another header": lambda d: d.replace(b"study,", b"studie,", 1),
}
"""Damage after which the file is not a table the workbench wrote: refused in one line."""


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("corruption", sorted(CORRUPTIONS))
def test_a_damaged_csv_is_rebuilt_from_its_whole_rows_and_the_rest_quarantined(
    reference, tmp_path, capsys, name, corruption
):
    folder = csv_copy(reference, tmp_path / "copy")
    original = (folder / name).read_bytes()
    (folder / name).write_bytes(CORRUPTIONS[corruption](original))
    store = ResultStore(folder)
    kept = set(store.done)
    store.finish()
    warnings = capsys.readouterr().err.splitlines()
    assert all(line.startswith("workbench: warning: ") for line in warnings)
    all_cells = cells_of(reference)
    assert kept <= all_cells
    lost = all_cells - kept
    quarantine = folder / f"{name}.quarantine"
    if lost and corruption not in ("empty", "header only"):
        assert any(name in w and "quarantine" in w for w in warnings), warnings
    damaged = set(_lines(CORRUPTIONS[corruption](original)))
    for other in NAMES:  # every whole line is in the new export or in a quarantine file: none is lost
        now = set(_lines((folder / other).read_bytes()))
        aside = folder / f"{other}.quarantine"
        now |= set(_lines(aside.read_bytes())) if aside.exists() else set()
        whole = set(_lines((reference / other).read_bytes()))
        if other == name:
            whole &= damaged
        assert whole <= now, (other, len(whole - now))
    if corruption in ("a missing final newline", "CRLF line ends", "lines swapped"):
        assert kept == all_cells and not quarantine.exists()  # nothing of a whole row is lost
    elif corruption == "a duplicated line":
        assert kept == all_cells and len(quarantine.read_bytes().splitlines()) == 1
    elif corruption not in ("empty", "header only"):
        assert len(lost) <= 2  # only the cells of the damaged lines (a stray quote may touch two)
    for table, frame in comparable(folder).items():  # the kept cells' rows, exactly as computed
        expected = comparable(reference)[table]
        keys = expected[list(KEY)].apply(tuple, axis=1).map(lambda k: (k[0], k[1], k[2], k[3], int(k[4])))
        expected = expected[keys.isin(kept)].reset_index(drop=True)
        pd.testing.assert_frame_equal(frame, expected, obj=table, check_dtype=not expected.empty)
    assert _parse_back(folder)  # the exports were rewritten whole


def _parse_back(folder: Path) -> bool:
    return all(not parse_table((folder / n).read_bytes(), TABLES[n[:-4]][0], n).bad for n in NAMES)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("damage", sorted(REFUSED))
def test_a_csv_that_is_not_a_workbench_table_is_refused_in_one_line(reference, tmp_path, name, damage):
    folder = csv_copy(reference, tmp_path / "copy")
    (folder / name).write_bytes(REFUSED[damage]((folder / name).read_bytes()))
    with pytest.raises(WorkbenchError, match="not the header of a workbench table") as error:
        ResultStore(folder)
    assert "\n" not in str(error.value) and name in str(error.value)
    ResultStore(folder, fresh=True).close()  # and --fresh starts afresh


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty", "another database"])
def test_a_damaged_store_is_set_aside_and_rebuilt_from_the_exports(reference, tmp_path, capsys, damage):
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    path = folder / DATABASE
    data = path.read_bytes()
    if damage == "another database":
        path.unlink()
        sqlite3.connect(path).execute("CREATE TABLE other (x)").connection.close()
    else:
        path.write_bytes({"truncated": data[: len(data) // 3], "garbage": os.urandom(4096), "empty": b""}[damage])
    store = ResultStore(folder)
    assert len(store.done) == 12
    store.close()
    warning = capsys.readouterr().err
    assert warning.count("\n") == 1 and "is damaged" in warning and f"{DATABASE}.damaged" in warning
    assert (folder / f"{DATABASE}.damaged").exists()
    assert_same_rows(folder, reference)


def test_damaged_exports_beside_a_sound_store_are_rewritten_from_it(reference, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    for name in NAMES:
        (folder / name).write_bytes(b"garbage\n")
    store = ResultStore(folder)  # the store is the truth: the exports are not read
    assert len(store.done) == 12
    store.finish()
    assert _parse_back(folder)
    assert_same_rows(folder, reference)


def before_the_store(folder: Path) -> Path:
    """``folder``'s CSV files rewritten in the layout before the store: no checksums, record
    numbers, row counts or columns added since layout 2."""
    for name in NAMES:
        frame = pd.read_csv(folder / name, dtype=str, keep_default_na=False)
        dropped = [CHECKSUM, "record", "history_rows", "trajectory_rows", *added_since(2)]
        frame.drop(columns=dropped, errors="ignore").to_csv(folder / name, index=False, lineterminator="\n")
    return folder


def added_since(layout: int) -> list[str]:
    """The result columns added after store layout ``layout``."""
    return [c for version, added in ADDED.items() if version > layout for c in added.columns]


def assert_same_rows_but_added(folder: Path, reference: Path, layout: int) -> None:
    """The rows of ``folder`` are those of ``reference``, with the columns added after ``layout``
    as an earlier version's rows hold them once read: the continuity columns (layout 3) NaN, the
    info (layout 4) empty, the task hash, method version and code (layout 6) empty."""
    results = read_table(folder, "results.csv")
    since = added_since(layout)
    if "drift" in since:
        assert results[list(ADDED_IN_3)].isna().all().all()
    if "info" in since:
        assert (results["info"] == "").all() and (read_table(reference, "results.csv")["info"] != "").all()
    if "task_hash" in since:  # layout 6: what computed a row, unrecorded before
        assert (results[list(ADDED_IN_6)] == "").all().all()
        assert (read_table(reference, "results.csv")[list(ADDED_IN_6)] != "").all().all()
    expected = read_table(reference, "results.csv").drop(columns=since)
    pd.testing.assert_frame_equal(results.drop(columns=since), expected)
    for name in ("histories.csv", "trajectories.csv"):
        pd.testing.assert_frame_equal(comparable(folder)[name], comparable(reference)[name], obj=name)


def test_an_earlier_versions_csvs_without_checksums_are_taken_with_a_warning(reference, tmp_path, capsys):
    folder = before_the_store(csv_copy(reference, tmp_path / "copy"))
    store = ResultStore(folder)
    assert len(store.done) == 12
    store.finish()
    assert "without checksums" in capsys.readouterr().err
    assert_same_rows_but_added(folder, reference, 2)


@pytest.mark.parametrize("layout", [2, 3, 5, 6])
def test_an_earlier_layouts_folder_is_read_with_the_columns_added_since_filled(reference, tmp_path, capsys, layout):
    """A store of layout 2, 3, 5 or 6 (before the rows' checksums) is upgraded in place, its rows
    read unchecked; that layout's checked CSVs (no store) are read."""
    since = added_since(layout)
    upgraded = tmp_path / "store"
    shutil.copytree(reference, upgraded)
    with contextlib.closing(sqlite3.connect(upgraded / DATABASE)) as connection:
        for table, (columns, _) in TABLES.items():
            kept = ", ".join(f'"{c}"' for c in columns if c not in since)
            connection.executescript(
                f"CREATE TABLE old AS SELECT {kept} FROM {table}; DROP TABLE {table}; "
                f"ALTER TABLE old RENAME TO {table};"
            )
        connection.execute(f"PRAGMA user_version = {layout}")
    ResultStore(upgraded).finish()
    err = capsys.readouterr().err
    assert f"earlier version (layout {layout})" in err, err
    assert "an empty checksum, so that they are read unchecked" in err, err
    assert_same_rows_but_added(upgraded, reference, layout)
    with contextlib.closing(sqlite3.connect(upgraded / DATABASE)) as connection:
        assert connection.execute("PRAGMA user_version").fetchone()[0] == FORMAT

    rebuilt = csv_copy(reference, tmp_path / "csv")
    frame = pd.read_csv(rebuilt / "results.csv", dtype=str, keep_default_na=False)
    frame = frame.drop(columns=[*since, CHECKSUM])
    fields = frame.columns.tolist()
    rows = frame.to_numpy().tolist()
    (rebuilt / "results.csv").write_text(csv_text(fields, rows))  # that layout, checksums and all
    ResultStore(rebuilt).finish()
    assert_same_rows_but_added(rebuilt, reference, layout)


def changed_field(folder: Path, table: str) -> tuple:
    """One stored field of ``table``'s middle row changed, its checksum not: what a changed digit
    inside the file does to a row; the row's cell key."""
    with contextlib.closing(sqlite3.connect(folder / DATABASE)) as connection:
        rowid, *key = connection.execute(
            f"SELECT rowid, {', '.join(KEY)} FROM {table} LIMIT 1 OFFSET (SELECT count(*) / 2 FROM {table})"
        ).fetchone()
        field = {"results": "max_error", "histories": "error", "trajectories": "x"}[table]
        connection.execute(f"UPDATE {table} SET {field} = {field} || '1' WHERE rowid = ?", (rowid,))
        connection.commit()
    return tuple(key)


@pytest.mark.parametrize("table", TABLES)
def test_a_stored_row_that_does_not_match_its_checksum_is_quarantined_with_its_cell(reference, tmp_path, capsys, table):
    """The run that opens the store moves the row and the other rows of its cell to the store's
    quarantine file, with one warning line naming the file and the rows, and computes the cell
    again (``test_store_states.py`` resumes such a folder); the export too finds a row changed
    after the store was opened."""
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    key = changed_field(folder, table)
    where = " AND ".join(f'"{c}" = ?' for c in KEY)
    with contextlib.closing(sqlite3.connect(reference / DATABASE)) as connection:
        sizes = {t: connection.execute(f"SELECT count(*) FROM {t} WHERE {where}", key).fetchone()[0] for t in TABLES}
    store = ResultStore(folder)
    assert store.done == cells_of(reference) - {key}
    (warning,) = capsys.readouterr().err.splitlines()
    assert f"1 row of {folder / DATABASE} does not match a checksum" in warning and QUARANTINE in warning
    quarantined = [json.loads(line) for line in (folder / QUARANTINE).read_text().splitlines()]
    assert Counter(r["table"] for r in quarantined) == Counter({t: n for t, n in sizes.items() if n})
    assert [r["table"] for r in quarantined if r["reason"] == "its checksum does not match"] == [table]
    later = changed_field(folder, "trajectories")  # changed while the run holds the store: its export sees it
    store.finish()
    assert "1 row of" in capsys.readouterr().err
    assert cells_of(folder) == cells_of(reference) - {key, later}
    assert _parse_back(folder) and len(read_table(folder, "results.csv")) == len(cells_of(reference)) - 2


def test_a_reader_leaves_out_the_cell_of_a_damaged_row_while_a_run_holds_the_folder(reference, tmp_path, capsys):
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    holder = ResultStore(folder)  # a run holds the folder: the reader cannot quarantine the row
    try:
        key = changed_field(folder, "histories")
        histories = read_table(folder, "histories.csv")
    finally:
        holder.close()
    keys = set(histories[list(KEY)].astype(str).apply(tuple, axis=1))
    assert tuple(map(str, key)) not in keys and len(keys) == len(cells_of(reference)) - 1
    (warning,) = capsys.readouterr().err.splitlines()
    assert "1 row of" in warning and "1 cell left out of histories.csv" in warning, warning
    assert not (folder / QUARANTINE).exists()


def test_report_and_plot_read_only_committed_rows_while_a_run_writes(reference, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    holder = ResultStore(folder)  # a run holds the folder, with a cell written but not committed
    holder.connection.execute("BEGIN IMMEDIATE")
    try:
        columns = (*TABLES["results"][0], CHECKSUM)
        values = ["x"] * len(columns)
        values[columns.index("seed")] = 99
        holder.connection.execute(f"INSERT INTO results VALUES ({', '.join('?' * len(columns))})", values)
        assert holder.connection.execute("SELECT count(*) FROM results").fetchone()[0] == 13  # the writer sees it
        assert len(read_table(folder, "results.csv")) == 12
    finally:
        holder.connection.execute("ROLLBACK")
        holder.close()


# --- kills, concurrent runs, Ctrl-C -------------------------------------------------------------

RUNNER = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from workbench.interface.registry import load_plugin
    from workbench.running.study_runner import run_study
    load_plugin("study_methods")

    from study_methods import SLOW
    if __name__ == "__main__":  # worker processes are spawned: they import this file too
        run_study(SLOW, sys.argv[1], quiet=True)
""")


@pytest.mark.slow  # about 8 s quiet: three runs started (an interpreter and a worker each) and killed
def test_a_killed_run_resumes_to_the_same_rows(reference, tmp_path):
    script = tmp_path / "runner.py"
    script.write_text(RUNNER.format(tests=TESTS))
    resumed = tmp_path / "resumed"
    kills = 0
    thresholds = sorted(np.random.default_rng(7).choice(np.arange(1, 11), size=3, replace=False))
    for threshold in thresholds:  # SIGKILL the runner and its workers at random points
        process = subprocess.Popen([sys.executable, str(script), str(resumed)], start_new_session=True)
        wait_for_rows(resumed, process, threshold)
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            kills += 1
        process.wait()
        assert len(read_table(resumed, "results.csv")) == stored_rows(resumed)  # whole rows only
    assert kills == 3 and 0 < stored_rows(resumed) < 12
    run_study(__import__("study_methods").SLOW, resumed, quiet=True)
    assert_same_rows(resumed, reference)


def _cli(*words: str) -> list[str]:
    return [sys.executable, "-m", "workbench", "--load", os.path.join(TESTS, "study_methods.py"), *words]


def _pseudoinverse_grid(folder: Path, tasks: str, seeds: str) -> list[str]:
    """``workbench run compare`` of the pseudoinverse on ``tasks`` into ``folder``, one worker."""
    options = f"--tasks {tasks} --methods pseudoinverse --seeds {seeds} --workers 1 --quiet"
    return ["run", "compare", "--out", str(folder), *options.split()]


@pytest.mark.slow  # about 30 s quiet: four real commands, each an interpreter and a worker
def test_three_runs_at_once_on_one_folder_lose_and_double_nothing(reference, tmp_path):
    """Three overlapping grids started together with --wait run one after the other; without
    --wait a run on a busy folder is refused in one line."""
    folder = tmp_path / "shared"
    grids = [("line-a", "1"), ("line-a,cyclic-square", "3"), ("cyclic-square", "2")]
    processes = [
        subprocess.Popen(
            _cli(*_pseudoinverse_grid(folder, tasks, seeds), "--wait"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for tasks, seeds in grids
    ]
    wait_for_rows(folder, processes[0], 1)
    refused = subprocess.run(
        _cli(*_pseudoinverse_grid(folder, "line-a", "1")), capture_output=True, text=True, timeout=300
    )
    outputs = [process.communicate(timeout=600) for process in processes]
    assert [p.returncode for p in processes] == [0, 0, 0], outputs
    results = read_table(folder, "results.csv")
    assert len(results) == 6 and not results.duplicated(list(KEY)).any()  # line-a x 3 + cyclic-square x 3
    assert sorted(results["seed"][results["task"] == "line-a"]) == [0, 1, 2]
    assert len(read_table(folder, "histories.csv")) == results["history_rows"].sum()
    assert len(read_table(folder, "trajectories.csv")) == results["trajectory_rows"].sum()
    if refused.returncode != 0:  # unless the three had finished already
        assert refused.returncode == 2 and refused.stderr.count("\n") == 1
        assert "being written by another run" in refused.stderr and "--wait" in refused.stderr


def test_a_second_store_on_a_busy_folder_is_refused_and_a_waiting_one_gets_it(tmp_path):
    holder = ResultStore(tmp_path)
    with pytest.raises(FolderBusyError, match="being written by another run"):
        ResultStore(tmp_path)
    holder.close()
    ResultStore(tmp_path, wait=True).close()


@pytest.mark.slow  # about 17 s quiet: a real command interrupted, then run again
def test_ctrl_c_keeps_the_rows_in_one_line_ends_the_workers_and_a_rerun_resumes(reference, tmp_path):
    folder = tmp_path / "interrupted"
    grid = (
        "run",
        "compare",
        "--out",
        str(folder),
        "--tasks",
        "line-a,cyclic-square",
        "--methods",
        "test-slow,pseudoinverse",
        "--seeds",
        "3",
        "--workers",
        "2",
        "--quiet",
    )
    process = subprocess.Popen(
        _cli(*grid),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_signals,
    )
    wait_for_rows(folder, process, 3)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert "Traceback" not in err and last.startswith("workbench: interrupted; ") and "rerun to resume" in last
    kept = int(last.split("interrupted; ")[1].split(" of ")[0])
    assert kept == stored_rows(folder) >= 3 and len(pd.read_csv(folder / "results.csv")) == kept
    deadline = time.monotonic() + 30
    while group_processes(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not group_processes(process.pid)  # no worker left behind
    resumed = subprocess.run(_cli(*grid), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0 and f"({12 - kept} computed, {kept} already there, 0 failed)" in resumed.stdout
    results = read_table(folder, "results.csv")
    assert len(results) == 12 and not results.duplicated(list(KEY)).any()


def test_workers_end_when_their_parent_is_killed(tmp_path):
    script = tmp_path / "runner.py"
    script.write_text(RUNNER.format(tests=TESTS))
    process = subprocess.Popen([sys.executable, str(script), str(tmp_path / "orphans")], start_new_session=True)
    wait_for_rows(tmp_path / "orphans", process, 1)
    assert len(group_processes(process.pid)) >= 2  # the runner and its worker
    os.kill(process.pid, signal.SIGKILL)  # the parent alone: its workers are orphaned
    process.wait()
    deadline = time.monotonic() + 30
    while group_processes(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not group_processes(process.pid)


# --- what a run refuses before it writes anything -----------------------------------------------


@pytest.mark.parametrize(
    "words, message",
    [
        (["--time-limit", "0"], "--time-limit must be a number of seconds above 0"),
        (["--time-limit", "-5"], "--time-limit must be a number of seconds above 0"),
        (["--time-limit", "nan"], "--time-limit must be a number of seconds above 0"),
        (["--time-limit", "inf"], "--time-limit must be a number of seconds above 0"),
        (["--time-limit", "1e300"], "at most 1e+06"),
        (["--seeds", "0"], "--seeds must be >= 1"),
        (["--seeds", "-3"], "--seeds must be >= 1"),
        (["--seeds", "100000000"], "one study folder holds at most 1000000"),
        (["--workers", "0"], "--workers must be between 1 and 1024"),
        (["--workers", "100000"], "--workers must be between 1 and 1024"),
        (["--record-every", "0"], "--record-every must be >= 1"),
    ],
)
def test_numbers_a_run_cannot_use_are_one_line_and_nothing_is_written(tmp_path, capsys, words, message):
    from workbench.cli import main

    out = tmp_path / "out"
    status = main(
        ["run", "compare", "--out", str(out), "--tasks", "line-a", "--methods", "pseudoinverse", "--quiet", *words]
    )
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and message in err, err
    assert not out.exists()


@pytest.mark.parametrize("where", ["a file", "under a file"])
def test_an_out_path_that_cannot_be_a_folder_is_one_line(tmp_path, capsys, where):
    from workbench.cli import main

    (tmp_path / "file").write_text("not a folder")
    out = tmp_path / "file" if where == "a file" else tmp_path / "file" / "sub"
    status = main(["run", "compare", "--out", str(out), "--tasks", "line-a", "--methods", "pseudoinverse", "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and str(out) in err and "Traceback" not in err, err
    assert (tmp_path / "file").read_text() == "not a folder"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_out_folder_is_one_line(tmp_path, capsys):
    from workbench.cli import main

    out = tmp_path / "read-only"
    out.mkdir(mode=0o555)
    status = main(["run", "compare", "--out", str(out), "--tasks", "line-a", "--methods", "pseudoinverse", "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "cannot write to" in err, err


def _cell(seed: int) -> CellOutput:
    return CellOutput(
        {
            **dict.fromkeys(TABLES["results"][0], ""),
            "study": "s",
            "task": "t",
            "method": "m",
            "param_hash": "h",
            "seed": seed,
        }
    )


def test_a_full_disk_while_storing_is_one_line_and_keeps_the_rows_before(tmp_path, monkeypatch):
    """SQLite reports a full disk as an OperationalError; the store says it in one line."""
    store = ResultStore(tmp_path)
    store.append(_cell(0))
    real = store.connection

    class FullDisk:
        def execute(self, sql, *args):
            if sql == "COMMIT":
                raise sqlite3.OperationalError("database or disk is full")
            return real.execute(sql, *args)

        def executemany(self, sql, rows):
            return real.executemany(sql, rows)

    monkeypatch.setattr(store, "connection", FullDisk())
    with pytest.raises(WorkbenchError, match=r"cannot write the store .*results.sqlite: database or disk is full"):
        store.append(_cell(1))
    monkeypatch.setattr(store, "connection", real)
    store.close()
    assert cells_of(tmp_path) == {("s", "t", "m", "h", 0)}


# --- what a review found: rebuilds cut short, exports changed by hand, outputs under the lock -------


def test_a_rebuild_cut_short_leaves_no_store_so_the_csvs_are_read_again(reference, tmp_path, monkeypatch):
    import workbench.store.results_io as results_io

    folder = csv_copy(reference, tmp_path / "copy")

    def interrupted(connection, folder):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(results_io, "_rebuild", interrupted)
        with pytest.raises(KeyboardInterrupt):
            ResultStore(folder)
    assert not (folder / DATABASE).exists() and not list(folder.glob(".*.tmp"))
    assert len(cells_of(folder)) == 12


@pytest.mark.parametrize("damage", sorted(REFUSED))
def test_a_refused_csv_once_put_right_is_read(reference, tmp_path, damage):
    folder = csv_copy(reference, tmp_path / "copy")
    original = (folder / "results.csv").read_bytes()
    (folder / "results.csv").write_bytes(REFUSED[damage](original))
    with pytest.raises(WorkbenchError):
        ResultStore(folder)
    (folder / "results.csv").write_bytes(original)
    assert len(cells_of(folder)) == 12


def test_an_export_changed_beside_the_store_is_moved_aside_not_overwritten(reference, tmp_path, capsys):
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    edited = (folder / "results.csv").read_bytes().replace(b",satisfied,True,", b",failed,False,", 1)
    (folder / "results.csv").write_bytes(edited)
    ResultStore(folder).finish()
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not what the store last exported" in err and "results.csv.changed" in err
    assert (folder / "results.csv.changed").read_bytes() == edited
    assert (folder / "results.csv").read_bytes() == (reference / "results.csv").read_bytes()
    ResultStore(folder).finish()  # its own export is not moved again
    assert capsys.readouterr().err == "" and not (folder / "results.csv.changed-2").exists()


def test_a_message_of_many_lines_and_a_lone_surrogate_survive_a_rebuild(tmp_path):
    store = ResultStore(tmp_path / "messages")
    long = _cell(0)
    long.row["message"] = "\n".join(f'line {i} with a "quote"' for i in range(200))
    odd = _cell(1)
    odd.row["message"] = "a file name \udcff that is not UTF-8"
    store.append(long)
    store.append(odd)
    store.finish()
    (tmp_path / "messages" / DATABASE).unlink()
    messages = read_table(tmp_path / "messages", "results.csv")["message"].tolist()
    assert messages == [long.row["message"], "a file name \\udcff that is not UTF-8"]
    assert not list((tmp_path / "messages").glob("*.quarantine"))


# --- a solution's info (layout 4) -----------------------------------------------------------------

INFO = {
    "model_curve": [0.5, 0.25, 0.125, 1e-300],
    "plant_evaluations": 1200,
    "held_out": {"rms": 0.01, "max": 0.03, "per_output": [[0.1, 0.2], [0.3, 0.4]]},
    "refine_start": [8, None],
    "converged": False,
    "note": 'a "quoted", multi-line\nnote \u00b5',
}
"""Info of the kinds the learner reports, JSON-native: it reads back equal."""


def _row_with_info(info: object, seed: int = 0) -> dict:
    """A real result row (the pseudoinverse on line-a) whose solution carries ``info``."""
    result = run(make("pseudoinverse"), load_task("line-a"), seed=0)
    solution = dataclasses.replace(result.solution, info=info)
    return dataclasses.replace(result, seed=seed, solution=solution).row()


def test_a_rows_info_round_trips_through_the_store_its_export_and_a_rebuild(tmp_path):
    folder = tmp_path / "info"
    store = ResultStore(folder)
    store.append(CellOutput(_row_with_info(INFO)))
    store.append(CellOutput(run(make("test-raiser"), load_task("line-a"), seed=1).row()))  # failed before solving
    store.finish()
    assert json.loads(read_table(folder, "results.csv")["info"][0]) == INFO
    exported = pd.read_csv(folder / "results.csv", dtype=str, keep_default_na=False)["info"].tolist()
    assert json.loads(exported[0]) == INFO and exported[1] == ""
    (folder / DATABASE).unlink()
    rebuilt = read_table(folder, "results.csv")["info"].tolist()  # the store rebuilt from results.csv
    assert json.loads(rebuilt[0]) == INFO and rebuilt[1] == ""
    assert not list(folder.glob("*.quarantine"))


def test_info_is_sorted_compact_strict_json_whatever_a_method_put_there():
    class Broken:
        def __repr__(self) -> str:
            raise RuntimeError("no repr")

    loop: list = []
    loop.append(loop)
    info = {
        "nan": float("nan"),
        "inf": [float("inf"), -np.inf],
        "array": np.array([[1.5, np.nan]]),
        "numpy": [np.int64(3), np.float32(0.5), np.bool_(True)],
        "tuple": (1, "a"),
        "set": {1},
        "object": object,
        "broken": Broken(),
        "loop": loop,
        2: "a number as a key",
    }
    text = info_json(info)
    assert json.loads(text) == {
        "nan": None,
        "inf": [None, None],
        "array": [[1.5, None]],
        "numpy": [3, 0.5, True],
        "tuple": [1, "a"],
        "set": "{1}",
        "object": "<class 'object'>",
        "broken": "<a Broken whose repr raised>",
        "loop": ["[[...]]"],
        "2": "a number as a key",
    }
    assert text == json.dumps(json.loads(text), sort_keys=True, separators=(",", ":"))
    assert info_json({}) == "{}" and info_json(None) == "null"


def test_an_info_above_64_kib_is_stored_as_its_keys():
    fits = {"s": "x" * (INFO_LIMIT - len('{"s":""}'))}
    assert info_json(fits) == json.dumps(fits, separators=(",", ":"))  # exactly at the cap: kept
    assert json.loads(info_json({"samples": list(range(20000)), "trials": 3})) == {
        "keys": ["samples", "trials"],
        "truncated": True,
    }
    many = {f"{k:05d}" + "k" * 100: k for k in range(1000)}  # its keys alone are over the cap
    kept = json.loads(info_json(many))
    assert len(info_json(many)) <= INFO_LIMIT and kept["truncated"] and 0 < len(kept["keys"]) < len(many)
    assert kept["keys"] == sorted(many)[: len(kept["keys"])]
    deep: list = []
    inner = deep
    for _ in range(100_000):  # too deep to encode
        inner.append([])
        inner = inner[0]
    assert json.loads(info_json({"deep": deep})) == {"keys": ["deep"], "truncated": True}


def test_an_earlier_versions_doubled_history_line_is_quarantined(reference, tmp_path, capsys):
    folder = before_the_store(csv_copy(reference, tmp_path / "copy"))
    lines = (folder / "histories.csv").read_bytes().split(b"\n")
    (folder / "histories.csv").write_bytes(b"\n".join([*lines[:3], lines[2], *lines[3:]]))
    assert len(cells_of(folder)) == 12
    assert "second line with a key already seen" in capsys.readouterr().err
    assert len(read_table(folder, "histories.csv")) == len(read_table(reference, "histories.csv"))


def test_a_run_hands_its_folder_to_the_reports_while_it_holds_it(tmp_path):
    """The reports (``workbench run`` passes summary.md and figures/) are written from a folder no
    other run can change meanwhile."""
    from study_methods import SLOW

    held = []

    def reports(folder):
        with pytest.raises(FolderBusyError):
            ResultStore(folder)
        held.append(folder)

    run_study(SLOW, tmp_path, quiet=True, tasks=["line-a"], seeds=1, reports=reports)
    assert held == [tmp_path]


def test_fresh_discards_the_earlier_rows_and_all_they_left(reference, tmp_path, capsys):
    folder = tmp_path / "copy"
    shutil.copytree(reference, folder)
    for name in ("results.csv.quarantine", "histories.csv.changed", "results.sqlite.damaged", "summary.md"):
        (folder / name).write_text("earlier")
    (folder / "figures").mkdir()
    (folder / "figures" / "old.png").write_text("earlier")
    from study_methods import SLOW

    run_study(SLOW, folder, quiet=True, tasks=["line-a"], seeds=1, fresh=True)
    assert sorted(p.name for p in folder.iterdir()) == sorted([".lock", *NAMES, DATABASE, "runs.jsonl", TASKS, METHODS])


def test_a_waiting_run_says_it_waits(tmp_path, capsys):
    import fcntl
    import threading

    held = open(tmp_path / ".lock", "a+")  # what a run holds
    fcntl.flock(held, fcntl.LOCK_EX)
    threading.Timer(1.0, held.close).start()  # closing the file lets the lock go
    ResultStore(tmp_path, wait=True).close()
    assert capsys.readouterr().err == f"workbench: waiting for the run that is writing {tmp_path} to end ...\n"
