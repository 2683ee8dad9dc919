"""A stateful test (Hypothesis's ``RuleBasedStateMachine``) of a study folder's life on a small
study (the pseudoinverse and a test method on ``toy-linear``, 3 seeds: 6 rows, about 0.2 s a run,
computed in this process): runs that finish, are interrupted (Ctrl-C) or killed after a random
number of rows; an export truncated, garbled, a digit changed or removed; the store or its journal
truncated, garbled or removed; the folder copied without its store; resumes and reports; in any
order. After every run and report the folder's rows are a clean run's (every column but the
measured times, compared exactly), none duplicated, none invented, each cell whole (its result,
history and trajectory rows together); a CSV refused in one line as not a workbench table is
moved away, as the line says; and at the end of every example one more run completes the folder
to exactly the clean run's rows. One sequence is pinned as a test of its own (a digit of an export
changed, then the store rebuilt from the exports), so that a small example count still covers
what the exports' checksums are for.

The store's own file (``results.sqlite``) is garbled a whole page at a time (damage that breaks
its structure, which SQLite's integrity check sees, after which the store is rebuilt from the
exports) or has one digit changed anywhere: in a row's text (a digit of a trajectory's JSON), which
keeps the structure and is seen by the row's checksum (its cell quarantined and computed again),
or in an index, a page's header or the schema, which SQLite's checks see.
``test_a_digit_changed_inside_the_store_file_is_seen_and_its_cell_computed_again`` pins the first
case. The exports (one checksum a line) and the journal (SQLite checksums each of its frames) take
every damage.

A kill here is a ``BaseException`` the runner does not catch, raised between two rows: the store
is not exported, as after ``kill -9`` (whose real processes ``tests/test_store.py`` and
``benchmarks/soak.py`` kill). ``tests/test_store.py`` holds the fixed corruption corpus; this
module draws sequences of damage.

Examples: ``WORKBENCH_FUZZ_EXAMPLES`` (the environment variable the suite's other fuzz tests
read too) sets how many sequences Hypothesis draws, 2 by default, each of up to 8 steps (a few
seconds); ``WORKBENCH_FUZZ_EXAMPLES=100 python -m pytest -n 0 -q tests/test_store_states.py``
takes about 3 minutes."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import pandas as pd
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, precondition, rule

from workbench.errors import WorkbenchError
from workbench.interface.registry import load_plugin
from workbench.running import study_runner
from workbench.running.pool import compute
from workbench.running.study import MethodSpec, Study
from workbench.store.columns import TIME_COLUMNS
from workbench.store.results_io import DATABASE, KEY, QUARANTINE, TABLES, read_table

load_plugin("study_methods")

EXAMPLES = int(os.environ.get("WORKBENCH_FUZZ_EXAMPLES", "2"))
"""How many sequences of steps Hypothesis draws (see the module's docstring)."""

STUDY = Study(
    "states",
    "a study small enough to run many times over",
    tasks=("toy-linear",),
    seeds=3,
    methods=(MethodSpec("pseudoinverse"), MethodSpec("test-center")),
)
ROWS = 6

STORE = (DATABASE, f"{DATABASE}-wal")
"""The store and its journal."""

PAGE = 4096
"""SQLite's page size: the store's own file is damaged a page at a time."""

DIGIT = re.compile(rb"[0-9]")

NAMES = tuple(f"{table}.csv" for table in TABLES)
"""The three tables, as :func:`read_table` names them."""

POSITION = {"results.csv": (), "histories.csv": ("unit", "record"), "trajectories.csv": ("sequence", "step")}
"""What tells a cell's lines of each table apart, beside the cell's key."""


def changed_digit(content: bytes, at: int) -> bytes:
    """``content`` with its digit at ``at`` one more (9 becomes 0)."""
    return content[:at] + str((int(content[at : at + 1]) + 1) % 10).encode() + content[at + 1 :]


class Killed(BaseException):
    """A kill between two rows: nothing of the runner catches it."""


class InProcess:
    """An executor computing the work items in this process (as :class:`LocalPool` would in its
    workers), stopping after ``stop_after`` items with Ctrl-C (``KeyboardInterrupt``) or a kill."""

    def __init__(self, stop_after: int | None, stop: type[BaseException]) -> None:
        self.stop_after, self.stop = stop_after, stop

    def __call__(self, *args, **kwargs) -> InProcess:  # the constructor run_study calls
        return self

    def __enter__(self) -> InProcess:
        return self

    def __exit__(self, *exc_info) -> None:
        pass

    def run(self, items) -> Iterator:
        for done, item in enumerate(items):
            if done == self.stop_after:
                raise self.stop
            yield from compute(item)


def comparable(folder: Path) -> dict[str, pd.DataFrame]:
    """Each table without the measured times, sorted by key and position."""
    tables = {}
    for name in NAMES:
        frame = read_table(folder, name).drop(columns=[*TIME_COLUMNS, "seconds"], errors="ignore")
        tables[name] = frame.sort_values([*KEY, *POSITION[name]]).reset_index(drop=True)
    return tables


def run(folder: Path, stop_after: int | None = None, stop: type[BaseException] = KeyboardInterrupt) -> str:
    """Run (resume) the study into ``folder`` in this process; how it ended."""
    quiet = contextlib.redirect_stderr(io.StringIO())  # the store's warnings of what it repaired
    with (
        mock.patch.object(study_runner, "LocalPool", InProcess(stop_after, stop)),
        mock.patch.object(study_runner, "_warming_up", lambda methods: contextlib.nullcontext()),
        quiet,
    ):
        try:
            study_runner.run_study(STUDY, folder, quiet=True)
        except study_runner.Interrupted:
            return "interrupted"
        except Killed:
            return "killed"
    return "finished"


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> dict[str, pd.DataFrame]:
    """The tables of an uninterrupted run."""
    folder = tmp_path_factory.mktemp("clean")
    assert run(folder) == "finished"
    return comparable(folder)


class FolderLife(RuleBasedStateMachine):
    """One study folder, run, stopped, damaged, resumed and reported on (see the module)."""

    reference: dict[str, pd.DataFrame]  # the clean run's tables, set by the test

    def __init__(self) -> None:
        super().__init__()
        self.folder = Path(tempfile.mkdtemp(prefix="states-"))

    def teardown(self) -> None:
        try:
            self._run()
            tables = comparable(self.folder)
            for name in NAMES:  # the folder completed to exactly the clean run's rows
                pd.testing.assert_frame_equal(tables[name], self.reference[name], obj=name, check_exact=True)
        finally:
            shutil.rmtree(self.folder)

    @initialize(stop_after=st.none() | st.integers(0, ROWS))
    def first_run(self, stop_after: int | None) -> None:
        """Every example starts with a run (finished or stopped), whose files the damage meets."""
        self.run_study(stop_after, kill=False)

    @rule(stop_after=st.none() | st.integers(0, ROWS), kill=st.booleans())
    def run_study(self, stop_after: int | None, kill: bool) -> None:
        self._run(stop_after, Killed if kill else KeyboardInterrupt)
        self._check_rows()

    @precondition(lambda self: any((self.folder / name).exists() for name in NAMES))
    @rule(
        data=st.data(),
        how=st.sampled_from(["truncate", "garble", "change a digit", "remove"]),
        at=st.floats(0.0, 1.0),
        garbage=st.binary(min_size=1, max_size=16),
    )
    def damage_an_export(self, data, how: str, at: float, garbage: bytes) -> None:
        path = self.folder / data.draw(st.sampled_from([n for n in NAMES if (self.folder / n).exists()]), label="file")
        content = path.read_bytes()
        where = int(at * len(content))
        if how == "truncate":
            path.write_bytes(content[:where])
        elif how == "garble":
            path.write_bytes(content[:where] + garbage + content[where + len(garbage) :])
        elif how == "change a digit":  # the first at or after ``where``: bit rot that keeps the line's shape
            digit = DIGIT.search(content, where) or DIGIT.search(content)
            if digit is not None:
                path.write_bytes(changed_digit(content, digit.start()))
        else:
            path.unlink()

    @precondition(lambda self: any((self.folder / name).exists() for name in STORE))
    @rule(
        data=st.data(),
        how=st.sampled_from(["truncate", "garble", "change a digit", "remove"]),
        at=st.floats(0.0, 1.0),
        garbage=st.binary(min_size=1, max_size=16),
        digit=st.integers(0, 2**16),
    )
    def damage_the_store(self, data, how: str, at: float, garbage: bytes, digit: int) -> None:
        """The store or its journal truncated, removed (a folder copied without them), garbled
        (the store a whole page at a time: see the module; the journal anywhere) or one of its
        digits changed (the ``digit``-th, modulo their number: ``at`` is drawn near 0 and 1 most
        often, where the store's first digit is its header's)."""
        path = self.folder / data.draw(st.sampled_from([n for n in STORE if (self.folder / n).exists()]), label="file")
        content = path.read_bytes()
        where = int(at * len(content))
        if how == "truncate":
            path.write_bytes(content[:where])
        elif how == "garble":
            start, size = (where - where % PAGE, PAGE) if path.name == DATABASE else (where, len(garbage))
            path.write_bytes(content[:start] + (garbage * size)[:size] + content[start + size :])
        elif how == "change a digit":
            digits = [found.start() for found in DIGIT.finditer(content)]
            if digits:
                path.write_bytes(changed_digit(content, digits[digit % len(digits)]))
        else:
            path.unlink()

    @precondition(lambda self: (self.folder / DATABASE).exists())
    @rule()
    def copy_without_the_store(self) -> None:
        """The folder as a user copies or commits it: the CSV exports without the store, which
        the next run or report rebuilds from them."""
        for name in STORE:
            (self.folder / name).unlink(missing_ok=True)

    @rule()
    def report(self) -> None:
        """``workbench report DIR``: the summary and the exports from what the folder holds, or one
        line (status 2) when it holds no complete row."""
        from workbench.cli import main

        for _ in NAMES:
            err = io.StringIO()
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                status = main(["report", str(self.folder)])
            if status != 2 or not self._move_refused(err.getvalue().splitlines()[-1]):
                break
        if status == 2:
            assert " has no " in err.getvalue().splitlines()[-1], err.getvalue()  # no rows yet
        else:
            assert status == 0, err.getvalue()
            self._check_rows()

    def _run(self, stop_after: int | None = None, stop: type[BaseException] = KeyboardInterrupt) -> None:
        """Run the study (:func:`run`); a CSV refused in one line as not a workbench table is moved
        away, as the line says, and the run started again."""
        for _ in NAMES:
            try:
                run(self.folder, stop_after, stop)
                return
            except WorkbenchError as error:
                assert self._move_refused(str(error)), error
        run(self.folder, stop_after, stop)

    def _move_refused(self, message: str) -> bool:
        """Move away the CSV file that ``message`` refuses as not a workbench table; whether it
        named one."""
        found = re.search(r"(\S+\.csv): its first line is not the header of a workbench table", message)
        if found is not None:
            Path(found.group(1)).rename(found.group(1) + ".moved")
        return found is not None

    def _check_rows(self) -> None:
        """The folder's rows are the clean run's for their keys: none duplicated, none invented,
        each cell whole."""
        tables = comparable(self.folder)
        cells = tables["results.csv"][list(KEY)]
        assert not cells.duplicated().any(), cells
        keys = set(map(tuple, cells.itertuples(index=False)))
        for name in NAMES:
            frame, reference = tables[name], self.reference[name]
            assert not frame.duplicated([*KEY, *POSITION[name]]).any(), name
            assert set(map(tuple, frame[list(KEY)].itertuples(index=False))) <= keys, f"{name}: lines of no cell"
            wanted = reference[[tuple(row) in keys for row in reference[list(KEY)].itertuples(index=False)]]
            if frame.empty:  # no cell yet (read without types)
                assert wanted.empty, name
            else:
                pd.testing.assert_frame_equal(frame, wanted.reset_index(drop=True), obj=name, check_exact=True)


def test_a_folder_run_stopped_damaged_resumed_and_reported_keeps_the_clean_runs_rows(clean):
    FolderLife.reference = clean
    FolderLife.TestCase.settings = settings(
        max_examples=EXAMPLES,
        stateful_step_count=8,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
    )
    FolderLife.TestCase().runTest()


def test_a_digit_changed_inside_the_store_file_is_seen_and_its_cell_computed_again(clean, tmp_path):
    """A digit of a trajectory's posture (JSON text) changed in ``results.sqlite`` itself keeps the
    file's structure (SQLite's checks pass), but not the row's checksum: the row is not read back,
    its cell's rows are quarantined with one warning line (by the first read of its table, which
    opens the store for a moment: the reads after it see none of the cell), and a resume computes
    the cell again."""
    assert run(tmp_path) == "finished"
    content = (tmp_path / DATABASE).read_bytes()
    posture = re.search(rb"\[\[?-?[0-9]\.[0-9]", content)
    (tmp_path / DATABASE).write_bytes(changed_digit(content, posture.end() - 1))
    err = io.StringIO()
    with contextlib.redirect_stderr(err):  # the read that meets the row repairs the store, then reads it
        read_table(tmp_path, "trajectories.csv")
        read = comparable(tmp_path)
    warnings = err.getvalue().splitlines()
    assert len(warnings) == 1 and "1 row of" in warnings[0] and QUARANTINE in warnings[0], warnings
    quarantined = [json.loads(line) for line in (tmp_path / QUARANTINE).read_text().splitlines()]
    assert [r["reason"] for r in quarantined].count("its checksum does not match") == 1
    (lost,) = {tuple(str(r["row"][c]) for c in KEY) for r in quarantined}  # one cell, all its rows
    for name in NAMES:  # no row of that cell is read; every other is the clean run's
        keys = read[name][list(KEY)].astype(str).apply(tuple, axis=1)
        expected = clean[name][clean[name][list(KEY)].astype(str).apply(tuple, axis=1) != lost]
        pd.testing.assert_frame_equal(read[name], expected.reset_index(drop=True), obj=name, check_exact=True)
        assert lost not in set(keys)
    assert run(tmp_path) == "finished"  # the resume computes the cell again
    for name, frame in comparable(tmp_path).items():
        pd.testing.assert_frame_equal(frame, clean[name], obj=name, check_exact=True)


def test_a_changed_digit_of_an_export_rebuilt_into_a_store_is_seen(clean, tmp_path):
    """One sequence pinned, the one the store's line checksums are for: a digit of a result
    changed in ``results.csv`` (not a measured time), the store lost, a run rebuilding it from the
    exports. Without the checksums the changed row would be read as computed."""
    FolderLife.reference = clean
    state = FolderLife()
    state.first_run(stop_after=None)
    content = (state.folder / "results.csv").read_bytes()
    max_error = content.index(b",satisfied,True,") + len(b",satisfied,True,")  # the first row's first digit of it
    (state.folder / "results.csv").write_bytes(changed_digit(content, max_error))
    state.copy_without_the_store()
    state.run_study(stop_after=0, kill=False)
    state.teardown()
