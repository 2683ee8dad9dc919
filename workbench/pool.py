"""Where a study's cells are computed: local worker processes, or a Dask cluster.

Both executors take work items (:func:`batches`: one cell, or the cells of a ``batched`` method
that differ only in their seed, computed as one batch) and yield
:class:`~workbench.results_io.CellOutput` objects as they finish, in any order; the result of a
cell does not depend on where it ran, nor on the batch it ran in. :func:`compute` is the one
function that turns a work item into its outputs, everywhere.

:class:`LocalPool` keeps ``workers`` long-lived processes, spawned, so each imports the project's
heavy modules (and the plugins) once when it starts. A row's time limit counts from when its
worker starts solving the row, which the worker tells the parent with a :data:`STARTED` message: a
worker's start-up and a method's one-time setup are not counted, however long the machine's load
makes them (they have a bound of their own, :data:`STARTUP_LIMIT`). A cell that runs past
the time limit has its worker terminated and replaced, and becomes a ``failed`` row saying so; a
worker that dies (a crash in native code) gives a ``failed`` row too, and so does one that has not
started its work item within :data:`STARTUP_LIMIT` (a start-up that hangs).
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from workbench.results_io import CellOutput
from workbench.study import Cell

STARTED = "started"
"""What a worker sends when the method of a work item is set up and starts solving; the item's time
limit counts from it."""

STARTUP_LIMIT = 600.0
"""Seconds a work item may wait for its worker to start solving it: a freshly spawned worker's
imports of the heavy modules and the plugins, and a method's one-time setup (a first compilation
of the pseudoinverse's Newton loop takes about 20 s, more on a loaded machine). One that has not
started solving by then is taken to hang: it is terminated and the item's cells become ``failed``
rows."""

_HEAVY_MODULES = ("numpy", "pinocchio", "casadi", "torch", "methods", "workbench.runner", "workbench.standard_tasks")
"""What a worker imports when it starts, so that no row's time limit pays for these imports."""


def _limit_threads() -> None:
    """One thread per worker for Torch, so that workers do not compete for the cores and every
    executor computes with the same settings."""
    import sys

    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def batches(cells: list[Cell], size: int = 16) -> list[tuple[Cell, ...]]:
    """Work items: cells of a ``batched`` method that differ only in the seed go together (up to
    ``size``), every other cell alone."""
    from workbench.registry import get

    items: list[tuple[Cell, ...]] = []
    groups: dict[tuple, list[Cell]] = {}
    for cell in cells:
        if get(cell.method).batched:
            group = groups.setdefault((cell.task, cell.method, cell.params, cell.label), [])
            if not group:
                items.append(())  # a place in the order, filled below
                group.append(len(items) - 1)
            group.append(cell)
        else:
            items.append((cell,))
    for group in groups.values():
        index, members = group[0], group[1:]
        chunks = [tuple(members[i:i + size]) for i in range(0, len(members), size)]
        items[index] = chunks[0]
        items.extend(chunks[1:])
    return items


def compute(cells: tuple[Cell, ...], plugins: tuple[str, ...] = (),
            solving: Callable[[], None] | None = None) -> list[CellOutput]:
    """Solve one work item (one cell, or cells batched over seeds) and return their rows; it
    never raises: a method's exception or breach of its contract becomes failed rows saying so
    (:func:`workbench.runner.run`), and so does any other error while computing them, so that a
    worker process never dies of one.

    ``plugins`` are loaded first (:func:`workbench.registry.load_plugin`), so that methods a user
    registered with ``--load`` exist in worker processes too. ``solving`` is called once the
    method is set up, right before it solves (:func:`workbench.runner.run_many`)."""
    from workbench.registry import load_plugin, loaded_plugins, make
    from workbench.runner import describe_exception, run, run_many
    from workbench.standard_tasks import load_task

    for plugin in plugins:
        if plugin not in loaded_plugins():
            load_plugin(plugin)
    _limit_threads()
    first = cells[0]
    try:
        task = load_task(first.task)
        method = make(first.method, **first.param_dict)
    except Exception as error:  # cannot happen for a validated grid, but never lose the worker
        return [failed_output(cell, f"{type(error).__name__}: {error}", 0.0) for cell in cells]
    try:
        if len(cells) == 1:
            results = [run(method, task, first.seed, first.study, first.label, first.record_every, solving)]
        else:
            results = run_many(method, task, [cell.seed for cell in cells], first.study, first.label,
                               first.record_every, solving=solving)
        outputs = [_output(cell, result) for cell, result in zip(cells, results)]
    except Exception as error:  # the runner turns a method's faults into rows; anything else still is one
        return [failed_output(cell, f"the workbench could not compute the row: {describe_exception(error)}", 0.0)
                for cell in cells]
    _limit_threads()  # a method may have imported torch just now
    return outputs


def _output(cell: Cell, result) -> CellOutput:
    """A result's rows for the three tables."""
    import numpy as np

    row = result.row()
    row["task"] = cell.task
    key = {k: row[k] for k in ("study", "task", "method", "param_hash", "seed")}
    solution = result.solution
    history, trajectory = [], []
    if result.history is not None:
        history = [{**key, "unit": result.unit, **record} for record in result.history.rows()]
    if solution is not None:
        if row["status"] != "failed":
            trajectory = [{**key, "sequence": j, "step": i, "x": json.dumps(np.asarray(x).tolist())}
                          for j, xs in enumerate(solution.x) for i, x in enumerate(xs)]
    return CellOutput(row, history, trajectory)


def failed_output(cell: Cell, message: str, wall_s: float) -> CellOutput:
    """The row of a cell that could not be computed (time limit, dead worker)."""
    from workbench.metrics import failed_metrics
    from workbench.registry import make
    from workbench.runner import Result, declared_failure

    method = make(cell.method, **cell.param_dict)
    result = Result(cell.task, cell.method, method.param_dict(), cell.seed, failed_metrics(message), wall_s,
                    None, cell.study, cell.label, unit=method.unit, known_failure=declared_failure(method, cell.task))
    return CellOutput(result.row())


def _start_up(plugins: tuple[str, ...]) -> None:
    """A worker's start-up, before its first work item: import the heavy modules and load the
    plugins (:func:`workbench.registry.load_plugin`) once."""
    from workbench.registry import load_plugin, loaded_plugins

    for name in _HEAVY_MODULES:
        importlib.import_module(name)
    for plugin in plugins:
        if plugin not in loaded_plugins():  # the parent's main module, imported again by spawn, may have loaded it
            load_plugin(plugin)
    _limit_threads()


def _worker(connection: Connection, plugins: tuple[str, ...]) -> None:
    """A worker process. It starts up (:func:`_start_up`), then answers each work item received on
    ``connection`` with two messages: :data:`STARTED` when the method is set up and starts solving,
    then the item's list of outputs; it returns when it receives ``None``."""
    _start_up(plugins)
    while (item := connection.recv()) is not None:
        connection.send(compute(item, plugins, lambda: connection.send(STARTED)))


@dataclass
class _Job:
    """A work item sent to the worker ``process`` at ``sent`` (monotonic seconds); ``started`` is
    when the parent received the worker's :data:`STARTED`, ``None`` until then."""

    process: BaseProcess
    item: tuple[Cell, ...]
    sent: float
    started: float | None = None

    def deadline(self, time_limit: float, startup_limit: float) -> float:
        """When the job is stopped: ``startup_limit`` after it was sent while the worker has not
        started it, then the per-cell ``time_limit`` times its cells after it started."""
        if self.started is None:
            return self.sent + startup_limit
        return self.started + time_limit * len(self.item)

    def failed(self, reason: str, now: float) -> list[CellOutput]:
        """The job's cells as ``failed`` rows for ``reason``, sharing the time since it started."""
        wall_s = 0.0 if self.started is None else (now - self.started) / len(self.item)
        return [failed_output(cell, reason, wall_s) for cell in self.item]


class LocalPool:
    """``workers`` processes on this machine, with a time limit per cell (seconds).

    The messages on a worker's pipe: the parent sends a work item (a tuple of cells), or ``None``
    to stop the worker; the worker answers an item with :data:`STARTED`, then with the item's list
    of :class:`~workbench.results_io.CellOutput` (see :func:`_worker`). An item's clock starts when
    :data:`STARTED` arrives, so a worker's start-up is not counted; until then the item waits at
    most ``startup_limit`` seconds. A worker that reaches either bound is terminated, and its
    item's cells become ``failed`` rows.
    """

    def __init__(self, workers: int, time_limit: float, plugins: tuple[str, ...] = (),
                 startup_limit: float = STARTUP_LIMIT) -> None:
        self.workers = max(1, int(workers))
        self.time_limit = float(time_limit)
        self.plugins = plugins
        self.startup_limit = float(startup_limit)
        self._context = multiprocessing.get_context("spawn")

    def _start(self) -> tuple[BaseProcess, Connection]:
        parent, child = self._context.Pipe()
        process = self._context.Process(target=_worker, args=(child, self.plugins), daemon=True)
        process.start()
        child.close()
        return process, parent

    def run(self, items: Iterable[tuple[Cell, ...]]) -> Iterator[CellOutput]:
        """Compute the work items, yielding each cell's output as its item finishes. An item's
        time limit is the per-cell limit times its number of cells, counted from when its worker
        started it. A worker is spawned when an item needs one (at most ``workers`` at a time) and
        sent the item at once, so the item waits in the pipe while the worker starts up."""
        queue = list(items)[::-1]
        idle: list[tuple[BaseProcess, Connection]] = []
        busy: dict[Connection, _Job] = {}
        try:
            while queue or busy:
                while queue and len(busy) < self.workers:
                    process, connection = idle.pop() if idle else self._start()
                    item = queue.pop()
                    connection.send(item)
                    busy[connection] = _Job(process, item, time.monotonic())
                deadline = min(job.deadline(self.time_limit, self.startup_limit) for job in busy.values())
                for connection in wait(list(busy), timeout=max(0.0, deadline - time.monotonic())):
                    job = busy[connection]
                    try:
                        message = connection.recv()
                    except (EOFError, OSError):
                        del busy[connection]
                        job.process.join(timeout=5)
                        connection.close()
                        yield from job.failed(f"the worker process died (exit code {job.process.exitcode})",
                                              time.monotonic())
                        continue
                    if message == STARTED:
                        job.started = time.monotonic()
                    else:
                        del busy[connection]
                        idle.append((job.process, connection))
                        yield from message
                now = time.monotonic()
                for connection, job in list(busy.items()):
                    if now >= job.deadline(self.time_limit, self.startup_limit):
                        job.process.terminate()
                        job.process.join(timeout=5)
                        connection.close()
                        del busy[connection]
                        if job.started is None:
                            reason = f"the worker process did not start within {self.startup_limit:g} s"
                        else:
                            reason = f"stopped at the time limit of {self.time_limit:g} s per row"
                        yield from job.failed(reason, now)
        finally:
            for process, connection in idle + [(job.process, connection) for connection, job in busy.items()]:
                try:
                    connection.send(None)
                except (BrokenPipeError, OSError):
                    pass
                process.join(timeout=2)
                if process.is_alive():
                    process.terminate()
                connection.close()


class DaskPool:
    """A Dask distributed cluster: ``address`` (``tcp://host:port``) or ``local`` for a
    LocalCluster of ``workers`` single-threaded processes.

    Dask cannot stop one running task, so the time limit is applied to the whole grid's progress:
    when no work item finishes for ``time_limit`` seconds times the largest item's cells, the
    cells still running become ``failed`` rows and are cancelled.
    """

    def __init__(self, address: str, workers: int, time_limit: float, plugins: tuple[str, ...] = ()) -> None:
        self.address = address
        self.workers = max(1, int(workers))
        self.time_limit = float(time_limit)
        self.plugins = plugins

    def run(self, items: Iterable[tuple[Cell, ...]]) -> Iterator[CellOutput]:
        try:
            from distributed import Client, LocalCluster, as_completed
        except ImportError:
            from workbench.errors import WorkbenchError

            raise WorkbenchError("--dask needs the optional extra: pip install -e '.[dask]'") from None
        cluster = None
        if self.address == "local":
            cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(self.address)
        try:
            futures = {client.submit(compute, item, self.plugins, pure=False): item for item in items}
            largest = max((len(item) for item in futures.values()), default=1)
            pending = as_completed(futures, timeout=self.time_limit * largest)
            started = time.monotonic()
            try:
                for future in pending:
                    item = futures.pop(future)
                    if future.status == "error":
                        for cell in item:
                            yield failed_output(cell, f"dask: {future.exception()}", time.monotonic() - started)
                    else:
                        yield from future.result()
                    started = time.monotonic()
            except TimeoutError:
                for future, item in futures.items():
                    future.cancel()
                    for cell in item:
                        yield failed_output(cell, f"no work finished within the time limit of {self.time_limit:g} s",
                                            time.monotonic() - started)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
