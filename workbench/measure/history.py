"""Convergence histories: the trajectories a method passes through while it solves.

A method records, at each unit of its progress (its ``unit``: an ``iteration`` of a solver, a
learning ``trial``, a training ``epoch``), a :class:`HistoryRecord` holding the trajectory of that
moment and the seconds since ``solve`` began. It records no error of its own: the workbench
evaluates every record with the functions that compute the result row
(:func:`workbench.measure.metrics.evaluate_history`), so that a convergence curve means the same for
every method and its last point is the row.

The clock and the stride are the workbench's. :func:`workbench.running.runner.run` opens a
:class:`Recording` around each ``solve``; a method calls :func:`recording` once at the start of
``solve`` to get it (outside a run it gets a fresh one, started then), stamps its records with
:meth:`Recording.record`, and asks :meth:`Recording.wants` whether an intermediate record is
wanted (``record_every``: every k-th, to bound memory on long runs). The last record of a
solution is always kept, and holds the trajectory the solution returns.

A record may be compact: a sequence given as ``None`` is the same as in the previous record of
the same ``kind`` (a learning trial performs one sequence; the others stand as they were).

With ``record_every = k`` the intermediate records kept are those whose iteration is a multiple
of ``k`` (and a method keeps the last of each start and of the solve), so ``iterations_to_tol``
is then known to within ``k``.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

UNITS = ("iteration", "trial", "epoch")
"""What one step of a method's progress is, as its histories and figures name it."""

KINDS = ("iterate", "trial", "recall", "result")
"""What a record's trajectory is (:class:`HistoryRecord`). All but ``trial`` are the method's
answers at that point; a ``trial`` is a learner's teacher-forced performance, which its recall
answers for."""

ANSWERS = ("iterate", "recall", "result")
"""The kinds of record that count for ``iterations_to_tol`` and the curves: the method's answers."""


@dataclass(frozen=True)
class HistoryRecord:
    """The trajectory of a method at one iteration (trial, epoch) of its progress.

    Attributes:
        iteration: Iterations (trials, epochs) done, in the method's ``unit``; non-decreasing
            along a history.
        x: Per sequence, the articulatory vectors of its steps ``(n_steps, dof)``, or ``None``
            for a sequence unchanged since the previous record of the same ``kind``.
        seconds: Seconds since ``solve`` began, on the workbench's clock
            (:meth:`Recording.record`).
        kind: What the trajectory is: ``iterate`` (the method's current answer), ``trial`` (a
            learner's teacher-forced trial), ``recall`` (a learner's free-running answer),
            ``result`` (the answer chosen at the end, e.g. the best of several starts).
        start: For a method that solves from several starts, which one (from 0).
    """

    iteration: int
    x: tuple[np.ndarray | None, ...]
    seconds: float = float("nan")
    kind: str = "iterate"
    start: int = 0


class Recording:
    """The clock and the stride of one ``solve``'s history.

    Args:
        every: Keep the intermediate records whose iteration is a multiple of ``every`` (>= 1);
            the method keeps its last record (and each start's) whatever this is.
    """

    def __init__(self, every: int = 1) -> None:
        if int(every) != every or every < 1:
            raise ValueError(f"record_every must be an integer >= 1, got {every}")
        self.every = int(every)
        self.began = time.perf_counter()

    def seconds(self) -> float:
        """Seconds since the solve began."""
        return time.perf_counter() - self.began

    def charge(self, seconds: float) -> None:
        """Count on this solve's clock ``seconds`` measured earlier, by a run of the same
        computation that this solve reuses instead of doing again (a model trained for an earlier
        row: :class:`methods.direct_inverse.DirectInverse`). The solve's seconds, and the stamps of
        the records after this, then read as if it had done that work itself, so that a row's
        times do not depend on which row of a study came first."""
        if not seconds >= 0:
            raise ValueError(f"a charge is a measured time >= 0 s, got {seconds}")
        self.began -= seconds

    def wants(self, iteration: int) -> bool:
        """Whether an intermediate record at ``iteration`` is kept: a multiple of ``every``."""
        return iteration % self.every == 0

    def kept(self, last: int) -> np.ndarray:
        """The iterations from 1 to ``last`` whose records are kept, as an array: those
        :meth:`wants`, and ``last``."""
        kept = np.arange(self.every, last + 1, self.every)
        return kept if kept.size and kept[-1] == last else np.append(kept, last)

    def record(
        self, iteration: int, x: Sequence[np.ndarray | None], kind: str = "iterate", start: int = 0
    ) -> HistoryRecord:
        """A record of trajectory ``x`` (per sequence, copied) stamped with the time now, seconds
        since the solve began."""
        copied = tuple(None if xj is None else np.array(xj, dtype=float) for xj in x)
        return HistoryRecord(int(iteration), copied, self.seconds(), kind, int(start))


_current: ContextVar[Recording | None] = ContextVar("workbench_recording", default=None)


@contextmanager
def recording_of_solve(every: int = 1) -> Iterator[Recording]:
    """Open the recording of one ``solve`` (the runner does, around the call), with the objects
    that existed before it out of the garbage collector's reach (:func:`gc.freeze`) until it
    closes.

    A collection of the oldest generation scans every tracked object of the process, and in a
    long-lived process (a study's worker, a test session: some 400,000 objects) it takes about
    0.3 s; one that fell inside a solve of a millisecond charged that solve three hundred times
    its cost, for objects it never made. With the process's earlier objects frozen, a collection
    during the solve scans only what the solve allocated, so the solve is charged for collecting
    its own garbage and nobody else's. Freezing and thawing move whole lists (constant time);
    where something else froze objects already (``gc.get_freeze_count()`` above 0), they are
    left as they are and nothing is frozen or thawed here."""
    freeze = gc.get_freeze_count() == 0
    if freeze:
        gc.freeze()
    opened = Recording(every)
    token = _current.set(opened)
    try:
        yield opened
    finally:
        _current.reset(token)
        if freeze:
            gc.unfreeze()


def recording() -> Recording:
    """The recording of the current ``solve``: the runner's, or, when ``solve`` is called
    directly, a fresh one that starts now (call it once, at the start of ``solve``)."""
    return _current.get() or Recording()
