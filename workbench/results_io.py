"""A study's CSV files, written so that nothing computed is lost and no half row survives.

A study folder holds three long tables, appended one row (cell) at a time:

- ``results.csv``: one line per cell, the result columns (:data:`workbench.runner.RESULT_COLUMNS`);
- ``histories.csv``: the histories as the workbench evaluated them
  (:class:`workbench.metrics.EvaluatedHistory`), one line per (cell, record), in the method's
  ``unit``;
- ``trajectories.csv``: the returned postures, one line per (cell, sequence, step), ``x`` as a
  JSON list, so that figures can be rebuilt from the CSVs alone.

A cell's history and trajectory lines are written before its result line, each block with one
``write`` on a file opened for appending, then flushed to disk. When a run is killed, the next
one cuts any partial last line, keeps the history and trajectory lines only of cells whose result
line exists (the others are recomputed), and skips those cells. :meth:`ResultStore.finish` sorts
the tables and replaces them atomically.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.errors import WorkbenchError
from workbench.provenance import RUNS
from workbench.runner import RESULT_COLUMNS

KEY = ("study", "task", "method", "param_hash", "seed")
HISTORY_COLUMNS = (*KEY, "iteration", "unit", "kind", "start", "seconds", "error", "smoothness", "objective",
                   "best_objective")
TRAJECTORY_COLUMNS = (*KEY, "sequence", "step", "x")
TEXT_COLUMNS = ("message", "known_failure")
"""Result columns that are free text: an empty cell reads as ``""``, not NaN."""
FILES = {"results.csv": RESULT_COLUMNS, "histories.csv": HISTORY_COLUMNS,
         "trajectories.csv": TRAJECTORY_COLUMNS}


@dataclass
class CellOutput:
    """What one cell produced: its result row, its history rows and its trajectory rows."""

    row: dict[str, Any]
    history: list[dict[str, Any]] = field(default_factory=list)
    trajectory: list[dict[str, Any]] = field(default_factory=list)


def _key(values: dict[str, Any]) -> tuple:
    return (str(values["study"]), str(values["task"]), str(values["method"]), str(values["param_hash"]),
            int(values["seed"]))


def _csv_text(rows: list[dict[str, Any]], columns: tuple[str, ...], header: bool) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    if header:
        writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _cut_partial_line(path: Path) -> None:
    """Remove a trailing line without its newline (a write interrupted by a kill)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        path.write_bytes(data[: data.rfind(b"\n") + 1])


def _replace(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a temporary file, then a rename)."""
    temporary = path.with_suffix(path.suffix + ".tmp")
    with open(temporary, "w", encoding="utf-8", newline="") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def _read(path: Path, columns: tuple[str, ...]) -> list[dict[str, str]]:
    """Complete rows of a table (rows with a wrong field count are dropped)."""
    with open(path, encoding="utf-8", newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != columns:
            raise OSError(f"{path} does not have the expected columns; remove it or use --fresh")
        return [row for row in reader if None not in row.values() and None not in row]


LOCK = ".lock"
"""The file a run holds an exclusive lock on while it writes a folder (``fcntl.flock``: the
operating system releases it when the process ends, however it ends)."""


class FolderBusyError(WorkbenchError):
    """Another run is writing the study folder."""


class ResultStore:
    """The CSV tables of one study folder, opened for resuming (or afresh), held by one run at a
    time: a second run on the same folder is refused, so that neither loses the other's rows.
    :meth:`close` (or :meth:`finish`) lets it go."""

    def __init__(self, folder: Path, fresh: bool = False) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.folder / LOCK, "a+", encoding="utf-8")  # held until close()
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise FolderBusyError(f"{self.folder} is being written by another run: wait for it to end, "
                                  "or give this one another --out") from None
        if fresh:
            for name in (*FILES, RUNS):
                (self.folder / name).unlink(missing_ok=True)
        self.done: set[tuple] = set()
        self._recover()

    def path(self, name: str) -> Path:
        return self.folder / name

    def _recover(self) -> None:
        """Cut partial lines, load the finished keys, drop the lines of unfinished cells."""
        tables = {}
        for name, columns in FILES.items():
            path = self.path(name)
            if path.exists() and path.stat().st_size:
                _cut_partial_line(path)
                tables[name] = _read(path, columns)
            else:
                tables[name] = []
                _replace(path, _csv_text([], columns, header=True))
        self.done = {_key(row) for row in tables["results.csv"]}
        for name in ("histories.csv", "trajectories.csv"):
            kept = [row for row in tables[name] if _key(row) in self.done]
            if len(kept) != len(tables[name]):
                _replace(self.path(name), _csv_text(kept, FILES[name], header=True))

    def append(self, output: CellOutput) -> None:
        """Add one cell: history and trajectory lines first, the result line last."""
        for name, rows in (("histories.csv", output.history), ("trajectories.csv", output.trajectory),
                           ("results.csv", [output.row])):
            if rows:
                self._append_text(self.path(name), _csv_text(rows, FILES[name], header=False))
        self.done.add(_key(output.row))

    @staticmethod
    def _append_text(path: Path, text: str) -> None:
        descriptor = os.open(path, os.O_WRONLY | os.O_APPEND)
        try:
            os.write(descriptor, text.encode("utf-8"))
            os.fsync(descriptor)
        finally:
            os.close(descriptor)

    def close(self) -> None:
        """Let another run have the folder."""
        if not self._lock.closed:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def finish(self) -> None:
        """Sort every table by its key (and iteration or step) and replace it atomically, then
        :meth:`close`."""
        orders = {"results.csv": list(KEY), "histories.csv": [*KEY, "iteration"],
                  "trajectories.csv": [*KEY, "sequence", "step"]}
        for name, columns in FILES.items():
            frame = read_table(self.folder, name)
            frame = frame.sort_values(orders[name], kind="stable")
            _replace(self.path(name), frame.to_csv(index=False, columns=list(columns), lineterminator="\n"))
        self.close()


def read_table(folder: Path, name: str) -> pd.DataFrame:
    """One of the tables as a DataFrame, with keys typed (``param_hash`` as text) and the
    :data:`TEXT_COLUMNS` as text."""
    path = Path(folder) / name
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: run the study first")
    frame = pd.read_csv(path, dtype={"param_hash": str, "study": str, **dict.fromkeys(TEXT_COLUMNS, str)},
                        keep_default_na=True)
    for column in TEXT_COLUMNS:
        if column in frame:
            frame[column] = frame[column].fillna("")
    return frame


def trajectories(frame: pd.DataFrame) -> list:
    """Per sequence, the (n_steps, dof) postures of one cell's trajectory rows."""
    import numpy as np

    out = []
    for _, group in frame.sort_values(["sequence", "step"]).groupby("sequence", sort=True):
        out.append(np.array([json.loads(x) for x in group["x"]]))
    return out
