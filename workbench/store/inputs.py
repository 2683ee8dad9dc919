"""What a row was computed from, checked when a study resumes: its task's content and its
method's version.

A row's key (study, task, method, parameter hash, seed) names a task and a method, not what they
were when the row was computed. So each row also holds (:data:`workbench.store.columns.IDENTITY_COLUMNS`)
the hash of its task's content (:func:`task_hash`) and its method's ``version``
(:attr:`workbench.interface.method.Method.version`, which a change to the method's rows must bump),
and a resume (:func:`check_resume`) compares them with the current ones before it skips a cell as
done: rows of another content or version are refused in one line naming them, or with
``recompute`` discarded and computed again, every other row kept. The code's package version and
commit are kept per row too, as provenance, not checked: a commit changes with every edit.

**The task hash** is the SHA-256 of the task file's document as TOML parses it, written as
canonical JSON (keys sorted), with a URDF the plant entry names replaced by the SHA-256 of the
URDF's bytes: what the workbench builds the task from, so that the same task hashes the same on
any machine and under any path (a URDF's path is not in it, its content is), while comments,
spacing and key order do not count. Not the ``tasks.json`` record: that holds only what the
reports need (not the weights, bounds or constraints) and an absolute URDF path. A registered
robot (``plant = "panda"``) is its name: its definition is the workbench's code, named by each
row's ``code``.

**Rows of an earlier layout** (before these columns) have no recorded content or version: a
resume keeps them, with one warning line, rather than refusing every folder an upgrade meets
(refusing would make each upgrade recompute whole studies, hours for the paper's); ``recompute``
computes them again too.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tomllib
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from workbench.errors import WorkbenchError

if TYPE_CHECKING:
    from workbench.store.results_io import ResultStore

RECOMPUTE = "--recompute-changed"
"""The command line's option for ``recompute`` (:func:`check_resume`)."""


def task_hash(source: str | Path) -> str:
    """The hash of the content of the task ``source`` names (a registered task's name or a task
    file's path), 16 hex digits (see the module's docstring)."""
    from workbench.store.task_records import _task_path

    path = _task_path(str(source))
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8-sig"))
        plant = document.get("plant")
        if isinstance(plant, dict) and "urdf" in plant:
            urdf = path.parent / str(plant["urdf"])
            plant = {**plant, "urdf": {"sha256": hashlib.sha256(urdf.read_bytes()).hexdigest()}}
            document = {**document, "plant": plant}
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise WorkbenchError(f"task {str(source)!r}: cannot read it to hash its content: {error}") from None
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class Inputs:
    """What a run computes its rows from: by task name, its content's hash (:func:`task_hash`);
    by method name, its ``version``."""

    tasks: Mapping[str, str]
    methods: Mapping[str, str]

    @classmethod
    def of(cls, tasks: Mapping[str, str | Path], methods: Mapping[str, Any]) -> Inputs:
        """The inputs of tasks given as task name -> source (name or file) and methods as method
        name -> ``version``."""
        return cls({name: task_hash(source) for name, source in tasks.items()}, {m: str(v) for m, v in methods.items()})

    def stamped(self, row: dict[str, Any]) -> dict[str, Any]:
        """``row`` with its task's hash, and its method's version where the row lacks one (a row
        its worker did not compute: a time limit, a lost worker)."""
        version = row.get("method_version") or self.methods.get(str(row["method"]), "")
        return {**row, "task_hash": self.tasks.get(str(row["task"]), ""), "method_version": version}


@dataclass(frozen=True)
class Stale:
    """The rows of a resumed grid that its inputs do not vouch for, by cause."""

    changed_tasks: Counter  # task name -> rows computed from other content
    changed_methods: Counter  # (method, stored version) -> rows of another version
    unrecorded: int  # rows of an earlier layout, with no content or version recorded
    keys: tuple[tuple, ...]  # the cells of rows with another content or version
    unknown: tuple[tuple, ...]  # the cells of the unrecorded rows


def stale_rows(identities: Iterable[tuple[tuple, str, str]], inputs: Inputs) -> Stale:
    """Which of the stored cells ``identities`` (key, task hash, method version) differ from
    ``inputs``; keys are (study, task, method, parameter hash, seed)."""
    tasks: Counter = Counter()
    methods: Counter = Counter()
    keys, unknown = [], []
    for key, stored_hash, stored_version in identities:
        task, method = key[1], key[2]
        if not stored_hash or not stored_version:
            unknown.append(key)
            continue
        differs = False
        if stored_hash != inputs.tasks.get(task, stored_hash):
            tasks[task] += 1
            differs = True
        if stored_version != inputs.methods.get(method, stored_version):
            methods[(method, stored_version)] += 1
            differs = True
        if differs:
            keys.append(key)
    return Stale(tasks, methods, len(unknown), tuple(keys), tuple(unknown))


def _rows(n: int) -> str:
    return f"{n} row{'s' if n != 1 else ''}"


def _causes(stale: Stale, inputs: Inputs) -> str:
    """What differs, with how many rows: the first three causes, and how many more."""
    causes = [f"task {task!r} changed since ({_rows(n)})" for task, n in stale.changed_tasks.most_common()]
    causes += [
        f"method {method!r} is at version {inputs.methods[method]}, its rows at {version} ({_rows(n)})"
        for (method, version), n in stale.changed_methods.most_common()
    ]
    if stale.unrecorded:
        causes.append(f"{_rows(stale.unrecorded)} of an earlier layout, unrecorded")
    return "; ".join(causes[:3]) + (f"; and {len(causes) - 3} more" if len(causes) > 3 else "")


def refusal(folder: Path, stale: Stale, inputs: Inputs, kept: int) -> str:
    """The one line that refuses to resume ``folder`` over ``stale`` rows (``kept``: the others)."""
    changed = Stale(stale.changed_tasks, stale.changed_methods, 0, stale.keys, ())
    return (
        f"{folder} holds {_rows(len(stale.keys))} computed from other inputs than this run's: "
        f"{_causes(changed, inputs)}; rerun with {RECOMPUTE} to discard and compute exactly those rows again "
        f"(the other {_rows(kept)} are kept), or into another --out"
    )


def _say(line: str) -> None:
    print(f"workbench: {line}", file=sys.stderr, flush=True)


def check_resume(store: ResultStore, inputs: Inputs, grid: Iterable[tuple], recompute: bool = False) -> int:
    """Check the rows ``store`` holds of the cells ``grid`` (keys) against ``inputs`` before a run
    resumes them, and have the store stamp its new rows with them (:meth:`Inputs.stamped`).

    Rows of another task content or method version raise a one-line :class:`WorkbenchError`
    naming them (:func:`refusal`), or with ``recompute`` are discarded (all their tables' rows, in
    one transaction) so that the run computes them again; the tasks whose content changed get
    their ``tasks.json`` records anew. Rows with no record (an earlier layout) are kept with a
    warning, or discarded too with ``recompute``. Rows outside ``grid`` are not looked at. Returns
    how many rows were discarded."""
    from workbench.store.task_records import forget_task_records

    store.inputs = inputs
    cells = set(grid)
    stale = stale_rows((row for row in store.identities() if row[0] in cells), inputs)
    held = len(cells & store.done)
    if stale.keys and not recompute:
        raise WorkbenchError(refusal(store.folder, stale, inputs, held - len(stale.keys)))
    if stale.unknown and not recompute:
        _say(
            f"warning: {_rows(stale.unrecorded)} of {store.folder} were computed before rows recorded their "
            f"task's content and method version (an earlier layout): they are kept unchecked ({RECOMPUTE} "
            "computes them again)"
        )
    discarded = (*stale.keys, *stale.unknown)
    if not recompute or not discarded:
        return 0
    _say(
        f"{store.folder}: computing {_rows(len(discarded))} again ({_causes(stale, inputs)}); the other "
        f"{_rows(held - len(discarded))} are kept"
    )
    store.discard(discarded)
    forget_task_records(store.folder, {*stale.changed_tasks, *(key[1] for key in stale.unknown)})
    return len(discarded)
