"""Running a study: the grid, resuming, parallel execution, progress, then tables and figures.

``workbench run STUDY`` calls :func:`run_study`. Rows are written as each cell finishes; a rerun
into the same folder skips the cells already there (key: study, task, method, parameter hash,
seed) unless ``fresh``; a method that raises, hangs past the time limit or crashes its process
becomes a ``failed`` row carrying the reason. The summary and figures are then rebuilt from the
CSV files alone (:mod:`workbench.report`, :mod:`workbench.figures`), as ``workbench report`` and
``workbench plot`` do.
"""

from __future__ import annotations

import sys
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

from workbench.errors import UnknownNameError, WorkbenchError
from workbench.pool import DaskPool, LocalPool, batches
from workbench.progress import Progress
from workbench.provenance import append_run
from workbench.registry import available, get, loaded_plugins
from workbench.results_io import ResultStore
from workbench.standard_tasks import load_task
from workbench.study import MethodSpec, Study, cells


@dataclass(frozen=True)
class StudyRun:
    """What a run did: cells in the grid, computed now, skipped as done, failed now."""

    folder: Path
    total: int
    computed: int
    skipped: int
    failed: int


def select_methods(study: Study, names: list[str] | None) -> list[MethodSpec]:
    """The study's method specs, filtered by method name or label.

    A study that lists none has every registered method (:func:`workbench.registry.available`: a
    plugin that cannot be loaded is left out, with a warning); with ``names``, the methods so named,
    each loaded here, so that an unknown name or a broken plugin is a one-line error."""
    if not study.methods:
        if not names:
            return [MethodSpec(name) for name in available()]
        for name in names:
            get(name)
        return [MethodSpec(name) for name in sorted(set(names))]
    specs = list(study.methods)
    if not names:
        return specs
    known = {spec.method for spec in specs} | {spec.name for spec in specs}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UnknownNameError(f"study {study.name!r} has no method {unknown[0]!r}; it has: {', '.join(sorted(known))}")
    return [spec for spec in specs if spec.method in names or spec.name in names]


def select_tasks(study: Study, names: list[str] | None) -> list[str]:
    """The study's tasks, filtered by name; each is loaded once here so a bad one fails early."""
    tasks = list(study.tasks)
    if names:
        unknown = [n for n in names if n not in tasks]
        if unknown:
            raise UnknownNameError(f"study {study.name!r} has no task {unknown[0]!r}; it has: {', '.join(tasks)}")
        tasks = [t for t in tasks if t in names]
    for name in tasks:
        load_task(name)
    return tasks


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
    outputs: bool = True,
    record_every: int | None = None,
) -> StudyRun:
    """Run (or resume) ``study`` into ``folder``; then write the summary and figures.

    Args:
        seeds: Seeds ``0 .. seeds - 1`` (the study's own number by default).
        methods, tasks: Restrict the grid to these method names (or labels) and task names.
        workers: Local worker processes (or Dask LocalCluster workers).
        dask: ``tcp://host:port`` of a Dask scheduler, or ``local``; ``None`` for local processes.
        fresh: Discard the folder's earlier rows instead of resuming.
        quiet: No progress on stderr (:class:`workbench.progress.Progress`: a bar on a terminal,
            a line every few seconds otherwise).
        time_limit: Seconds per cell (the study's own limit by default).
        outputs: Write ``summary.md`` and ``figures/`` after the rows.
        record_every: Keep every k-th intermediate history record (the study's own by default).
    """
    if seeds is not None and seeds < 1:
        raise WorkbenchError(f"--seeds must be >= 1, got {seeds}")
    if workers < 1:
        raise WorkbenchError(f"--workers must be >= 1, got {workers}")
    if record_every is not None and record_every < 1:
        raise WorkbenchError(f"--record-every must be >= 1, got {record_every}")
    grid = cells(study, select_methods(study, methods), select_tasks(study, tasks), seeds or study.seeds,
                 record_every)
    limit = time_limit or study.time_limit
    plugins = loaded_plugins()
    executor = DaskPool(dask, workers, limit, plugins) if dask else LocalPool(workers, limit, plugins)
    with executor if dask else nullcontext():  # a Dask address that does not answer writes nothing
        store = ResultStore(Path(folder), fresh=fresh)
        try:
            todo = [cell for cell in grid if cell.key not in store.done]
            if todo:
                append_run(store.folder, len(todo))
            with Progress(len(grid), study.name, "rows", done=len(grid) - len(todo), quiet=quiet) as progress:
                for output in executor.run(batches(todo)):
                    store.append(output)
                    progress.advance(failed=output.row["status"] == "failed")
            store.finish()
        finally:
            store.close()
    if outputs:
        from workbench.figures import draw_figures
        from workbench.report import write_summary

        if not quiet:
            print(f"{study.name}: writing summary.md and figures/ ...", file=sys.stderr, flush=True)
        write_summary(store.folder)
        draw_figures(store.folder, study.figures)
    return StudyRun(store.folder, len(grid), len(todo), len(grid) - len(todo), progress.failed)
