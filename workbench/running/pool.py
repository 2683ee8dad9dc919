"""Where a study's cells are computed: local worker processes, or a Dask cluster.

Both executors take work items (:func:`batches`: one cell, or the cells of a ``batched`` method
that differ only in their seed, computed as one batch) and yield
:class:`~workbench.store.results_io.CellOutput` objects as they finish, in any order; the result of a
cell does not depend on where it ran, nor on the batch it ran in. :func:`compute` is the one
function that turns a work item into its outputs, everywhere.

:class:`LocalPool` keeps ``workers`` long-lived processes, spawned, so each imports the project's
heavy modules (and the plugins) once when it starts. A row's time limit counts from when its
worker starts solving the row, which the worker tells the parent with a :data:`STARTED` message: a
worker's start-up and a method's one-time setup are not counted, however long the machine's load
makes them (they have a bound of their own, :data:`STARTUP_LIMIT`). A cell that runs past
the time limit has its worker killed and replaced, and becomes a ``failed`` row saying so; a
worker that dies (a crash in native code) gives a ``failed`` row too, and so does one that has not
started its work item within :data:`STARTUP_LIMIT` (a start-up that hangs).

:class:`DaskPool` runs each work item as one task on a Dask cluster (``--dask local``: a
LocalCluster of ``workers`` processes; ``--dask tcp://HOST:PORT``: a running scheduler, reached
within :data:`CONNECT_TIMEOUT` or refused in one line). The time limit means the same there: it
counts from when the item's method starts solving on a Dask worker, which the task tells the
client with an event, so an item waiting in the scheduler's queue is not counted; an item past
its limit is cancelled, so that Dask never runs it again, and its worker is restarted (which
kills the task: Dask cannot stop one), and only that item's cells become ``failed`` rows.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from workbench.running.study import Cell
from workbench.store.results_io import CellOutput

STARTED = "started"
"""What a worker sends when the method of a work item is set up and starts solving; the item's time
limit counts from it."""

STARTUP_LIMIT = 600.0
"""Seconds a work item may wait for its worker to start solving it: a freshly spawned worker's
imports of the heavy modules and the plugins, and a method's one-time setup (a first compilation
of the pseudoinverse's Newton loop takes about 20 s, more on a loaded machine). One that has not
started solving by then is taken to hang: it is killed and the item's cells become ``failed``
rows."""

_HEAVY_MODULES = (
    "numpy",
    "pinocchio",
    "casadi",
    "workbench.running.runner",
    "workbench.model.standard_tasks",
)
"""What a worker imports when it starts (then every method's module, through the registry), so
that no row's time limit pays for these imports.
Torch is not among them: the methods that use it import it in their setup (timed apart, and
before the row's time limit starts), so that a worker that runs none of them does not pay the
1.5 s of CPU its import takes."""


def _limit_threads() -> None:
    """One thread per worker for Torch, so that workers do not compete for the cores and every
    executor computes with the same settings."""
    import sys

    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def batches(cells: list[Cell], size: int = 16) -> list[tuple[Cell, ...]]:
    """Work items: cells of a ``batched`` method that differ only in the seed go together (up to
    ``size``), every other cell alone."""
    from workbench.interface.registry import get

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
        chunks = [tuple(members[i : i + size]) for i in range(0, len(members), size)]
        items[index] = chunks[0]
        items.extend(chunks[1:])
    return items


def compute(
    cells: tuple[Cell, ...], plugins: tuple[str, ...] = (), solving: Callable[[], None] | None = None
) -> list[CellOutput]:
    """Solve one work item (one cell, or cells batched over seeds) and return their rows; it
    never raises: a method's exception or breach of its contract becomes failed rows saying so
    (:func:`workbench.running.runner.run`), and so does any other error while computing them, so that a
    worker process never dies of one.

    ``plugins`` are loaded first (:func:`workbench.interface.registry.load_plugin`), so that methods a user
    registered with ``--load`` exist in worker processes too. ``solving`` is called once the
    method is set up, right before it solves (:func:`workbench.running.runner.run_many`); Torch is held to
    one thread then, since the setup may just have imported it."""
    from workbench.interface.registry import load_plugin, loaded_plugins
    from workbench.model.standard_tasks import load_task
    from workbench.running.runner import describe_exception, run, run_many

    for plugin in plugins:
        if plugin not in loaded_plugins():
            load_plugin(plugin)

    def started() -> None:  # after the method's setup, which may have imported Torch just now
        _limit_threads()
        if solving is not None:
            solving()

    first = cells[0]
    try:
        task = load_task(first.source)
        method = _instance(first)
    except Exception as error:  # cannot happen for a validated grid, but never lose the worker
        return [failed_output(cell, f"{type(error).__name__}: {error}", 0.0) for cell in cells]
    try:
        if len(cells) == 1:
            results = [run(method, task, first.seed, first.study, first.label, first.record_every, started, drift=True)]
        else:
            results = run_many(
                method,
                task,
                [cell.seed for cell in cells],
                first.study,
                first.label,
                first.record_every,
                solving=started,
                drift=True,
            )
        outputs = [_output(cell, result) for cell, result in zip(cells, results)]
    except Exception as error:  # the runner turns a method's faults into rows; anything else still is one
        return [
            failed_output(cell, f"the workbench could not compute the row: {describe_exception(error)}", 0.0)
            for cell in cells
        ]
    return outputs


_KEPT: dict[tuple[int, str, str], object] = {}
"""This process's instances of ``reusable`` methods, by thread, method and parameters (JSON)."""


def _instance(cell: Cell):
    """The method instance that computes ``cell``: a new one, or for a ``reusable`` method the
    one this thread of the process keeps for the cell's parameters (so that what it learned of
    the plant for one row serves the next; :attr:`workbench.interface.method.Method.reusable`). Per thread,
    because a Dask worker may run several work items at once, and an instance is not made to be
    shared between them."""
    from workbench.interface.registry import get, make

    if not get(cell.method).reusable:
        return make(cell.method, **cell.overrides)
    key = (threading.get_ident(), cell.method, json.dumps(cell.overrides, sort_keys=True, default=str))
    if key not in _KEPT:
        _KEPT[key] = make(cell.method, **cell.overrides)
    return _KEPT[key]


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
            trajectory = [
                {**key, "sequence": j, "step": i, "x": json.dumps(np.asarray(x).tolist())}
                for j, xs in enumerate(solution.x)
                for i, x in enumerate(xs)
            ]
    return CellOutput(row, history, trajectory)


def failed_output(cell: Cell, message: str, wall_s: float) -> CellOutput:
    """The row of a cell that could not be computed (time limit, dead worker)."""
    from workbench.interface.registry import make
    from workbench.measure.metrics import failed_metrics
    from workbench.running.runner import Result, declared_failure

    method = make(cell.method, **cell.overrides)
    result = Result(
        cell.task,
        cell.method,
        method.param_dict(),
        cell.seed,
        failed_metrics(message),
        wall_s,
        None,
        cell.study,
        cell.label,
        unit=method.unit,
        known_failure=declared_failure(method, cell.task),
    )
    return CellOutput(result.row())


def _start_up(plugins: tuple[str, ...]) -> None:
    """A worker's start-up, before its first work item: import the heavy modules and load the
    plugins (:func:`workbench.interface.registry.load_plugin`) once."""
    from workbench.interface.registry import available, load_plugin, loaded_plugins

    for name in _HEAVY_MODULES:
        importlib.import_module(name)
    available(warn=False)  # every method's module; the parent process has warned of a broken one
    for plugin in plugins:
        if plugin not in loaded_plugins():  # the parent's main module, imported again by spawn, may have loaded it
            load_plugin(plugin)
    _limit_threads()


STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
"""The signals that stop a run: Ctrl-C (SIGINT, which a terminal sends to its whole process group)
and SIGTERM (what ``timeout`` sends to the group, and a batch scheduler to every process of a job).
They are the parent's to handle; a worker ignores them (:func:`ignore_stop_signals`)."""


def ignore_stop_signals() -> None:
    """Ignore :data:`STOP_SIGNALS` in this worker process, and unblock them (a local worker starts
    with them blocked: :meth:`LocalPool._start`). The parent stops the run in order and ends its
    workers (:class:`LocalPool` kills a busy one, :class:`DaskPool` closes its LocalCluster), so a
    worker never dies of them by itself: it would die with a traceback, or fail its row with a
    "worker died" that a resume would not compute again."""
    for number in STOP_SIGNALS:
        signal.signal(number, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def dask_setup(worker) -> None:
    """Dask's preload hook, run in each worker process of the LocalCluster that ``--dask local``
    starts (:class:`DaskPool`): :func:`ignore_stop_signals` there too, so that a Ctrl-C or SIGTERM
    to the command's process group does not end Dask's workers with their own tracebacks while
    the command stops the run."""
    ignore_stop_signals()


def _worker(connection: Connection, plugins: tuple[str, ...]) -> None:
    """A worker process. It starts up (:func:`_start_up`), then answers each work item received on
    ``connection`` with two messages: :data:`STARTED` when the method is set up and starts solving,
    then the item's list of outputs; it returns when it receives ``None``.

    Ctrl-C and SIGTERM are the parent's to handle: a worker ignores them
    (:func:`ignore_stop_signals`) and is ended by the parent. A worker whose parent has died ends
    itself (:func:`_end_with_parent`)."""
    ignore_stop_signals()
    _end_with_parent(os.getppid())
    _start_up(plugins)
    try:
        while (item := connection.recv()) is not None:
            connection.send(compute(item, plugins, lambda: connection.send(STARTED)))
    except (EOFError, BrokenPipeError, ConnectionResetError):  # the parent closed its end: it is ending
        return


def _end_with_parent(parent: int, every: float = 1.0) -> None:
    """Exit this process (status 1) within ``every`` seconds of the process ``parent`` ending, even
    in the middle of a solve: a watch thread, since a killed parent cannot end its workers."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()


def stop_reason(started: float | None, time_limit: float, startup_limit: float) -> str:
    """Why a work item was stopped, the same on every executor: it had not started solving
    within ``startup_limit`` seconds (``started`` is ``None``), or it ran past ``time_limit``."""
    if started is None:
        return f"the worker process did not start within {startup_limit:g} s"
    return f"stopped at the time limit of {time_limit:g} s per row"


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


AFFINITY_WINDOW = 64
"""How far ahead in the queue :class:`LocalPool` looks for a work item its free worker has kept
the model of (:func:`_take`)."""


def _affinity(item: tuple[Cell, ...]) -> tuple | None:
    """What a ``reusable`` method's work item can reuse from an earlier one in the same worker
    (its method, parameters and seed: a model of the plant for that seed), or ``None``."""
    from workbench.interface.registry import get

    first = item[0]
    return (first.method, first.params, first.seed) if get(first.method).reusable else None


def _take(queue: list[tuple[Cell, ...]], kept: set[tuple]) -> tuple[Cell, ...]:
    """The next work item for a worker that has done the reusable work ``kept``: among the next
    :data:`AFFINITY_WINDOW` items (``queue`` is in reverse order), the first that can reuse what
    it kept, or else the next one. Only the order changes: a row does not depend on where it ran,
    and a reusable method's rows not on what its instance did before."""
    for k in range(len(queue) - 1, max(-1, len(queue) - 1 - AFFINITY_WINDOW), -1):
        key = _affinity(queue[k])
        if key is not None and key in kept:
            return queue.pop(k)
    item = queue.pop()
    key = _affinity(item)
    if key is not None:
        kept.add(key)
    return item


class LocalPool:
    """``workers`` processes on this machine, with a time limit per cell (seconds).

    The messages on a worker's pipe: the parent sends a work item (a tuple of cells), or ``None``
    to stop the worker; the worker answers an item with :data:`STARTED`, then with the item's list
    of :class:`~workbench.store.results_io.CellOutput` (see :func:`_worker`). An item's clock starts when
    :data:`STARTED` arrives, so a worker's start-up is not counted; until then the item waits at
    most ``startup_limit`` seconds. A worker that reaches either bound is killed, and its
    item's cells become ``failed`` rows. A free worker takes the next work item, or one a little
    further on of a ``reusable`` method whose model it has kept (:func:`_take`).
    """

    def __init__(
        self, workers: int, time_limit: float, plugins: tuple[str, ...] = (), startup_limit: float = STARTUP_LIMIT
    ) -> None:
        self.workers = max(1, int(workers))
        self.time_limit = float(time_limit)
        self.plugins = plugins
        self.startup_limit = float(startup_limit)
        self._context = multiprocessing.get_context("spawn")

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc_info) -> None:
        """Nothing to release: :meth:`run` ends its workers when it ends."""

    def _start(self) -> tuple[BaseProcess, Connection]:
        parent, child = self._context.Pipe()
        process = self._context.Process(target=_worker, args=(child, self.plugins), daemon=True)
        # A Ctrl-C or SIGTERM while the child still starts up (unpickling, importing, before
        # _worker ignores them) would end it, with a traceback for Ctrl-C: it starts with them
        # blocked (the mask survives exec) and unblocks them once ignored.
        masked = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, masked)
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
        kept: dict[BaseProcess, set[tuple]] = {}  # per worker, the reusable work it has done
        try:
            while queue or busy:
                while queue and len(busy) < self.workers:
                    process, connection = idle.pop() if idle else self._start()
                    item = _take(queue, kept.setdefault(process, set()))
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
                        yield from job.failed(
                            f"the worker process died (exit code {job.process.exitcode})", time.monotonic()
                        )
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
                        job.process.kill()  # it ignores SIGTERM (ignore_stop_signals)
                        job.process.join(timeout=5)
                        connection.close()
                        del busy[connection]
                        yield from job.failed(stop_reason(job.started, self.time_limit, self.startup_limit), now)
        finally:  # done, or stopped (Ctrl-C, SIGTERM, the caller closed the generator)
            for job in busy.values():  # its item's outputs are not wanted any more
                job.process.kill()
            for process, connection in idle:
                try:
                    connection.send(None)
                except (BrokenPipeError, OSError):
                    pass
            for process, connection in idle + [(job.process, connection) for connection, job in busy.items()]:
                process.join(timeout=2)
                if process.is_alive():
                    process.kill()
                    process.join(timeout=2)
                connection.close()


CONNECT_TIMEOUT = 10.0
"""Seconds :class:`DaskPool` waits for a Dask scheduler to answer at the address given; one that
has not by then is a one-line :class:`~workbench.errors.WorkbenchError`."""

RESTART_TIMEOUT = 120.0
"""Seconds :class:`DaskPool` waits for a Dask worker it restarted (to free it of a work item past
its time limit) to shut down and come back."""

_ADDRESS_FORMAT = "'local' or a Dask scheduler's address tcp://HOST:PORT (such as tcp://127.0.0.1:8786)"


def _check_address(address: str) -> None:
    """Refuse an address that is not ``tcp://HOST:PORT`` before any connection is tried."""
    from workbench.errors import WorkbenchError

    scheme, separator, location = address.partition("://")
    host, colon, port = location.rpartition(":")
    if scheme != "tcp" or not separator or not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise WorkbenchError(f"--dask expects {_ADDRESS_FORMAT}, got {address!r}")


def _dask_task(cells: tuple[Cell, ...], plugins: tuple[str, ...], topic: str) -> list[CellOutput]:
    """A work item on a Dask worker: :func:`compute`, telling the client on the event ``topic``
    when the item enters its worker (``"setup"``) and when its method starts solving
    (``"solving"``), with the task's key and the worker's address."""
    from distributed import get_worker

    worker = get_worker()
    key = worker.get_current_task()

    def tell(stage: str) -> None:
        worker.log_event(topic, {"stage": stage, "key": key, "worker": worker.address})

    tell("setup")
    return compute(cells, plugins, lambda: tell("solving"))


@dataclass
class _DaskJob:
    """A work item submitted to Dask as ``future``; ``entered`` is when the client heard that it
    entered a worker (``worker``), ``started`` when it heard that its method started solving
    (monotonic seconds, ``None`` until then). A task that Dask runs again (its worker died) tells
    both again."""

    future: object
    item: tuple[Cell, ...]
    worker: str | None = None
    entered: float | None = None
    started: float | None = None

    def deadline(self, time_limit: float, startup_limit: float) -> float:
        """As :meth:`_Job.deadline`, with no bound while the item waits for a worker."""
        if self.started is not None:
            return self.started + time_limit * len(self.item)
        if self.entered is not None:
            return self.entered + startup_limit
        return float("inf")

    def failed(self, reason: str, now: float) -> list[CellOutput]:
        """The item's cells as ``failed`` rows for ``reason``, sharing the time since it started."""
        wall_s = 0.0 if self.started is None else (now - self.started) / len(self.item)
        return [failed_output(cell, reason, wall_s) for cell in self.item]


class DaskPool:
    """A Dask distributed cluster: ``address`` (``tcp://host:port`` of a running scheduler) or
    ``local`` for a LocalCluster of ``workers`` single-threaded processes.

    A context manager: entering it checks the address and connects (within
    :data:`CONNECT_TIMEOUT` seconds) or starts the LocalCluster, raising a one-line
    :class:`~workbench.errors.WorkbenchError` when it cannot; leaving it closes the client and
    the LocalCluster. :meth:`run` uses the open client (outside ``with``, it opens and closes one
    itself).

    The time limit is the one of :class:`LocalPool`, with Dask's events for its messages: each
    work item is one Dask task (:func:`_dask_task`), which logs an event when it enters a worker
    and another when its method is set up and starts solving, and the item's clock starts when
    the client hears the second one. Items waiting in the scheduler's queue, a worker's imports
    and a method's setup are not counted; an item in setup has the bound ``startup_limit`` of its
    own, an item still waiting for a worker none. Dask cannot stop a running task, so an item past
    its limit is cancelled (the scheduler forgets it and will not run it again) and then its
    worker is restarted by its nanny, which kills the task; only that item's cells become
    ``failed`` rows, with :class:`LocalPool`'s reasons, and every other item is still computed.
    Items that the restarted worker held but had not started go back to the scheduler's queue,
    which Dask counts as one of a task's ``distributed.scheduler.allowed-failures`` (3); on a
    worker with several threads, the other items it was running start again elsewhere, their
    clocks anew. A worker without a nanny cannot be restarted: it is retired instead, and leaves
    the cluster. A task that errors on Dask (its worker died too often, its plugins do not load
    there) gives ``failed`` rows with Dask's error.
    """

    def __init__(
        self,
        address: str,
        workers: int,
        time_limit: float,
        plugins: tuple[str, ...] = (),
        startup_limit: float = STARTUP_LIMIT,
    ) -> None:
        self.address = address
        self.workers = max(1, int(workers))
        self.time_limit = float(time_limit)
        self.plugins = plugins
        self.startup_limit = float(startup_limit)
        self._client = None
        self._cluster = None

    def __enter__(self) -> DaskPool:
        from workbench.errors import WorkbenchError

        if self.address != "local":
            _check_address(self.address)
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise WorkbenchError("--dask needs the optional extra: pip install -e '.[dask]'") from None
        if self.address == "local":
            import logging

            try:
                self._cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                    preload=[__name__],  # its dask_setup: the workers leave Ctrl-C and SIGTERM to this process
                )
                self._client = Client(self._cluster, set_as_default=False)
            except Exception as error:
                self._close()
                raise WorkbenchError(
                    f"--dask local: the Dask LocalCluster did not start: {_first_line(error)}"
                ) from None
        else:
            timeout = CONNECT_TIMEOUT
            try:
                self._client = Client(self.address, timeout=timeout, set_as_default=False)
            except (OSError, TimeoutError):
                raise WorkbenchError(
                    f"--dask {self.address}: no Dask scheduler could be reached there within {timeout:g} s"
                ) from None
            except Exception as error:
                raise WorkbenchError(
                    f"--dask {self.address}: cannot connect to a Dask scheduler there: {_first_line(error)}"
                ) from None
        return self

    def __exit__(self, *exc_info) -> None:
        self._close()

    def _close(self) -> None:
        client, cluster, self._client, self._cluster = self._client, self._cluster, None, None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()

    def run(self, items: Iterable[tuple[Cell, ...]]) -> Iterator[CellOutput]:
        """Compute the work items on the cluster, yielding each cell's output as its item finishes.
        An item's time limit is the per-cell limit times its number of cells, counted from when its
        method started solving on a worker (see the class)."""
        if self._client is None:
            with self:
                yield from self.run(items)
            return
        import contextlib
        import queue
        import uuid

        client = self._client
        events: queue.Queue = queue.Queue()  # (stage, key, worker, monotonic seconds), from Dask's threads
        topic = f"workbench-{uuid.uuid4().hex}"
        client.subscribe_topic(
            topic, lambda event: events.put((event[1]["stage"], event[1]["key"], event[1]["worker"], time.monotonic()))
        )
        jobs: dict[str, _DaskJob] = {}
        try:
            for item in items:  # submitted after the subscription, so no event comes before it
                future = client.submit(_dask_task, item, self.plugins, topic, pure=False)
                jobs[future.key] = _DaskJob(future, item)
                future.add_done_callback(lambda done: events.put(("done", done.key, None, time.monotonic())))
            while jobs:
                deadline = min(job.deadline(self.time_limit, self.startup_limit) for job in jobs.values())
                try:
                    stage, key, worker, when = events.get(
                        timeout=None if deadline == float("inf") else max(0.0, deadline - time.monotonic())
                    )
                except queue.Empty:
                    pass
                else:
                    job = jobs.get(key)
                    if job is not None and stage == "done":
                        del jobs[key]
                        yield from self._outputs(job, when)
                    elif job is not None and stage == "setup":
                        job.worker, job.entered, job.started = worker, when, None
                    elif job is not None and stage == "solving":
                        job.worker, job.started = worker, when
                now = time.monotonic()
                expired = [
                    job
                    for job in jobs.values()
                    if now >= job.deadline(self.time_limit, self.startup_limit) and not job.future.done()
                ]
                if expired:
                    for job in expired:
                        del jobs[job.future.key]
                    self._forget([job.future for job in expired])
                    self._free({job.worker for job in expired})
                    for job in expired:
                        yield from job.failed(stop_reason(job.started, self.time_limit, self.startup_limit), now)
        finally:
            with contextlib.suppress(Exception):  # a client that lost its scheduler has nothing to clean
                if jobs:  # the caller stopped early: nothing more is wanted
                    client.cancel([job.future for job in jobs.values()])
                client.unsubscribe_topic(topic)

    def _outputs(self, job: _DaskJob, now: float) -> list[CellOutput]:
        """The rows of a finished task: its outputs, or ``failed`` rows with Dask's error."""
        future = job.future
        if future.status == "finished":
            return future.result()
        if future.status == "error":
            error = future.exception()
            return job.failed(f"dask: {type(error).__name__}: {_first_line(error)}", now)
        return job.failed(f"dask: the task was {future.status}", now)  # cancelled by the scheduler

    def _forget(self, futures: list) -> None:
        """Cancel these tasks and wait until the scheduler has forgotten them (at most
        :data:`CONNECT_TIMEOUT` seconds), so that restarting their workers does not make it run
        them again: a cancel is a message on the client's stream, which the restart's own
        connection to the scheduler could overtake."""
        keys = [future.key for future in futures]

        def known(dask_scheduler) -> bool:  # run on the scheduler; nested, so it is sent by value
            return any(key in dask_scheduler.tasks for key in keys)

        self._client.cancel(futures)
        give_up = time.monotonic() + CONNECT_TIMEOUT
        while self._client.run_on_scheduler(known) and time.monotonic() < give_up:
            time.sleep(0.02)

    def _free(self, workers: set[str | None]) -> None:
        """Restart these workers (their nannies kill the processes and start new ones), or retire
        those that have no nanny."""
        addresses = sorted(worker for worker in workers if worker)
        if not addresses:
            return
        try:
            self._client.restart_workers(addresses, timeout=RESTART_TIMEOUT, raise_for_error=False)
        except ValueError:  # "Restarting workers requires a nanny"
            self._client.retire_workers(addresses, close_workers=True)


def _first_line(error: BaseException) -> str:
    """An exception's message up to its first line break (the CLI prints errors on one line)."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__
