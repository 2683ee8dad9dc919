"""Running a study: the grid, resuming, parallel execution, progress, then tables and figures.

``workbench run STUDY`` calls :func:`run_study`. Its arguments are checked before anything is
written. Rows are stored as each cell finishes (:class:`workbench.store.results_io.ResultStore`: one
run at a time per folder, a cell whole or not at all); a rerun into the same folder skips the
cells already there (key: study, task, method, parameter hash, seed) unless ``fresh``; a method
that raises, hangs past the time limit or crashes its process becomes a ``failed`` row carrying
the reason. Ctrl-C, or SIGTERM through the command line (:class:`Terminated`), keeps what is stored
(:class:`Interrupted`). The CSV exports, the summary and
the figures are then written from the store alone (:mod:`workbench.reports.summary`,
:mod:`workbench.reports.figures`), as ``workbench report`` and ``workbench plot`` do.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from workbench.errors import UnknownNameError, WorkbenchError, did_you_mean, unknown_name
from workbench.interface.registry import available, get, loaded_plugins
from workbench.model.standard_tasks import is_task_file, load_task, robot_task_names, standard_task_names
from workbench.running.pool import DaskPool, LocalPool, batches
from workbench.running.progress import Progress
from workbench.running.study import MethodSpec, Study, cells
from workbench.store.inputs import Inputs, check_resume
from workbench.store.method_records import MethodRecord, write_method_records
from workbench.store.provenance import environment
from workbench.store.results_io import ResultStore
from workbench.store.task_records import write_task_records

MAX_ROWS = 1_000_000
"""The most rows one run's grid may have (its cells are held in memory)."""
MAX_WORKERS = 1024
MAX_TIME_LIMIT = 1e6
"""The largest per-row time limit, in seconds (about 11 days)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread by the command line's handler (:mod:`workbench.cli`), so
    that a run stops as Ctrl-C stops it; ``signal`` is the signal's number."""

    signal = signal.SIGTERM


class Interrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C or SIGTERM after storing and exporting the rows it had; the message
    says how many and that a rerun resumes, ``signal`` which of the two stopped it."""

    def __init__(self, message: str, signal: int) -> None:
        super().__init__(message)
        self.signal = signal


@dataclass(frozen=True)
class StudyRun:
    """What a run did: cells in the grid, computed now, skipped as done, failed now."""

    folder: Path
    total: int
    computed: int
    skipped: int
    failed: int


def select_methods(study: Study, names: list[str] | None) -> list[MethodSpec]:
    """The study's method specs, filtered by method name (every spec of that method) or label.

    A study that lists none has every registered method (:func:`workbench.interface.registry.available`: a
    plugin that cannot be loaded is left out, with a warning), each its own spec then its variants
    (:meth:`Study.specs`); with ``names``, the methods so named and the variants so labelled, each
    method loaded here, so that an unknown name or a broken plugin is a one-line error. Two specs
    of one label are an error unless each names its tasks and no task is in two of them."""
    if study.methods:
        specs = list(study.methods)
    elif not names:
        specs = [spec for name in available() for spec in study.specs(name)]
    else:
        variants = {spec.name: spec.method for specs in study.variants.values() for spec in specs}
        methods = sorted({variants.get(name, name) for name in names})
        for method in methods:
            _load(study, method, variants)
        specs = [spec for method in methods for spec in study.specs(method)]
    _check_labels(study, specs)
    if not names:
        return specs
    known = {spec.method for spec in specs} | {spec.name for spec in specs}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UnknownNameError(
            f"study {study.name!r} has no method {unknown[0]!r}{did_you_mean(unknown[0], sorted(known))}; "
            f"it has: {', '.join(sorted(known))}"
        )
    return [spec for spec in specs if spec.method in names or spec.name in names]


def _check_labels(study: Study, specs: list[MethodSpec]) -> None:
    """One line if two specs share a label on one task (or one of them runs on every task)."""
    for label in dict.fromkeys(spec.name for spec in specs):
        same = [spec for spec in specs if spec.name == label]
        tasks = [task for spec in same for task in spec.tasks]
        if len(same) > 1 and (any(not spec.tasks for spec in same) or len(tasks) != len(set(tasks))):
            raise WorkbenchError(
                f"study {study.name!r}: two of its method specs are labelled {label!r} "
                "(one label may name several specs only on disjoint task sets)"
            )


def _load(study: Study, name: str, variants: dict[str, str]) -> None:
    """Load method ``name`` for a study that lists no methods; an unknown name is an error that
    lists the study's variants (by label) beside the registered methods."""
    try:
        get(name)
    except UnknownNameError:
        if not variants:
            raise
        error = unknown_name("method", name, available(warn=False), near=sorted(variants))
        raise UnknownNameError(f"{error}; variants of study {study.name!r}: {', '.join(sorted(variants))}") from None


def method_records(specs: list[MethodSpec]) -> dict[str, MethodRecord]:
    """What the reports need of each label of ``specs`` (:mod:`workbench.store.method_records`):
    its methods and whether one is a control (:attr:`workbench.interface.method.Method.control`,
    the first that declares one)."""
    records = {}
    for label in dict.fromkeys(spec.name for spec in specs):
        names = tuple(dict.fromkeys(spec.method for spec in specs if spec.name == label))
        control = next((get(name).control for name in names if get(name).control), "")
        records[label] = MethodRecord(names, control)
    return records


def select_tasks(study: Study, names: list[str] | None) -> tuple[list[str], dict[str, str]]:
    """The study's tasks, filtered by ``names``, and the tasks of the task files among ``names``:
    the task names (the study's in its order, then the files' in the order given) and, per task
    given by file, its file (absolute). Each task is loaded once here so that a bad one fails
    early. A file's task is keyed by its own name, which may be neither another task's of the run
    nor a registered task's (rows, ``tasks.json`` and declared failures are keyed by task name): a
    clash is one line."""
    names = names or []
    files = {name: str(Path(name).resolve()) for name in names if name not in study.tasks and is_task_file(name)}
    unknown = [n for n in names if n not in study.tasks and n not in files]
    if unknown:
        raise UnknownNameError(
            f"study {study.name!r} has no task {unknown[0]!r}{did_you_mean(unknown[0], list(study.tasks))}; "
            f"it has: {', '.join(study.tasks)} (or give a task file, .toml)"
        )
    tasks = [name for name in study.tasks if not names or name in names]
    for name in tasks:
        load_task(name)
    taken = {name: "a registered task" for name in standard_task_names() + robot_task_names()}
    taken.update({name: f"a task of study {study.name!r}" for name in study.tasks})
    by_file: dict[str, str] = {}
    for name in dict.fromkeys(n for n in names if n in files):
        task = load_task(files[name])
        if task.name in taken:
            raise WorkbenchError(
                f"task file {name} names its task {task.name!r}, as {taken[task.name]} is named: "
                "rows are keyed by task name, so give the file's task a name of its own"
            )
        taken[task.name] = f"the task of {name}"
        by_file[task.name] = files[name]
    return tasks + list(by_file), by_file


def run_study(
    study: Study,
    folder: str | Path,
    *,
    seeds: int | None = None,
    methods: list[str] | None = None,
    tasks: list[str] | None = None,
    workers: int = 1,
    dask: str | None = None,
    fresh: bool = False,
    quiet: bool = False,
    time_limit: float | None = None,
    reports: Callable[[Path], object] | None = None,
    record_every: int | None = None,
    wait: bool = False,
    recompute_changed: bool = False,
) -> StudyRun:
    """Run (or resume) ``study`` into ``folder``; then, with ``reports``, write its reports.

    Args:
        seeds: Seeds ``0 .. seeds - 1`` (the study's own number by default).
        methods, tasks: Restrict the grid to these method names (or labels) and task names.
        workers: Local worker processes (or Dask LocalCluster workers).
        dask: ``tcp://host:port`` of a Dask scheduler, or ``local``; ``None`` for local processes.
        fresh: Discard the folder's earlier rows instead of resuming.
        quiet: No progress on stderr (:class:`workbench.running.progress.Progress`: a bar on a terminal,
            a line every few seconds otherwise).
        time_limit: Seconds per cell (the study's own limit by default).
        reports: Called with the folder once its rows are stored and exported, while this run
            still holds it, to write what it shows (the command line passes
            :func:`workbench.reports.summary.write_reports`: ``summary.md`` and ``figures/``).
            The reports sit a floor above running (docs/design.md, "Floors"), so the caller
            hands them in; without it the folder holds rows and records only.
        record_every: Keep every k-th intermediate history record (the study's own by default).
        wait: If another run is writing ``folder``, wait for it to end instead of refusing.
        recompute_changed: Discard and compute again the folder's rows of this grid whose task
            content or method version differs from the current one (without it, a resume over
            such rows is refused in one line: :func:`workbench.store.inputs.check_resume`).

    Raises:
        Interrupted: On Ctrl-C (or :class:`Terminated`), once the rows computed so far are
            stored and exported and the workers ended.
    """
    limit = study.time_limit if time_limit is None else time_limit
    method_specs, (task_names, task_files) = select_methods(study, methods), select_tasks(study, tasks)
    _check_arguments(seeds, workers, limit, record_every, len(method_specs) * len(task_names) * (seeds or study.seeds))
    grid = cells(study, method_specs, task_names, seeds or study.seeds, record_every, task_files)
    plugins = loaded_plugins()
    executor = DaskPool(dask, workers, limit, plugins) if dask else LocalPool(workers, limit, plugins)
    with executor:  # a Dask scheduler that cannot be reached is an error before anything is written
        store = ResultStore(Path(folder), fresh=fresh, wait=wait)
        try:
            inputs = Inputs.of(
                {t: task_files.get(t, t) for t in task_names}, {s.method: get(s.method).version for s in method_specs}
            )
            check_resume(store, inputs, (cell.key for cell in grid), recompute_changed)  # no row of other inputs kept
            write_task_records(store.folder, task_names, fresh, task_files)  # what the reports need of each task
            write_method_records(store.folder, method_records(method_specs), fresh=fresh)  # and of each label
            todo = [cell for cell in grid if cell.key not in store.done]
            if todo:
                _remove_outputs(store.folder)  # they describe other rows than the folder will hold
                # the limit these rows ran under: the reports charge unsatisfied rows at it
                store.add_run({**environment(), "rows": len(todo), "time_limit": limit})
            with (
                _warming_up({cell.method for cell in todo} if not dask else set()),
                Progress(len(grid), study.name, "rows", done=len(grid) - len(todo), quiet=quiet) as progress,
                contextlib.closing(executor.run(batches(todo))) as finished,
            ):
                try:
                    for output in finished:
                        store.append(output)
                        progress.advance(failed=output.row["status"] == "failed")
                except KeyboardInterrupt as stop:  # Ctrl-C, or Terminated
                    store.export()
                    kept = sum(cell.key in store.done for cell in grid)
                    raise Interrupted(
                        f"interrupted; {kept} of {len(grid)} rows kept in {store.folder}; rerun to resume",
                        getattr(stop, "signal", signal.SIGINT),
                    ) from None
            store.export()
            if reports is not None:  # with the folder still held, so that no other run changes it meanwhile
                reports(store.folder)
        finally:
            store.close()
    return StudyRun(store.folder, len(grid), len(todo), len(grid) - len(todo), progress.failed)


@contextlib.contextmanager
def _warming_up(methods: set[str]) -> Iterator[None]:
    """Run each method's :meth:`~workbench.interface.method.Method.warm_up` in a thread of this process
    while the block runs (the local workers start and compute meanwhile), and wait for it at the
    end (not when the block raises: Ctrl-C does not wait for a compilation). A warm-up that fails
    is ignored: each worker's setup does what it needs anyway, and fails its rows saying why."""

    def warm() -> None:
        for name in sorted(methods):
            try:
                get(name).warm_up()
            except Exception:  # the worker's setup will meet it again, and fail that row saying so
                pass

    thread = threading.Thread(target=warm, name="warm-up", daemon=True)
    thread.start()
    yield
    thread.join()


def _remove_outputs(folder: Path) -> None:
    """Remove ``summary.md`` and ``figures/`` of earlier rows."""
    (folder / "summary.md").unlink(missing_ok=True)
    shutil.rmtree(folder / "figures", ignore_errors=True)


def _check_arguments(seeds: int | None, workers: int, time_limit: float, record_every: int | None, rows: int) -> None:
    """One-line errors for numbers a run cannot use, before anything is written."""
    if seeds is not None and seeds < 1:
        raise WorkbenchError(f"--seeds must be >= 1, got {seeds}")
    if rows > MAX_ROWS:
        raise WorkbenchError(
            f"the grid has {rows} rows (tasks x methods x seeds); one study folder holds at most "
            f"{MAX_ROWS}: use fewer --seeds, --tasks or --methods"
        )
    if not 1 <= workers <= MAX_WORKERS:
        raise WorkbenchError(f"--workers must be between 1 and {MAX_WORKERS}, got {workers}")
    if not (math.isfinite(time_limit) and 0 < time_limit <= MAX_TIME_LIMIT):
        raise WorkbenchError(
            f"--time-limit must be a number of seconds above 0 and at most {MAX_TIME_LIMIT:g}, got {time_limit}"
        )
    if record_every is not None and record_every < 1:
        raise WorkbenchError(f"--record-every must be >= 1, got {record_every}")
