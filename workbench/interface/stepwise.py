"""The frame of every per-step method: warm starts through each sequence, and the history.

Per-step methods (``pseudoinverse``, ``jacobian-transpose``, or your own) solve one step at a
time, each from the previous step's posture. :class:`StepwiseMethod` is their base class: a
subclass writes only its ``Params`` and ``solve_step(task, step, x_prev) -> postures after each
iteration``; ``solve``, ``repeat`` (for ``drift``), the history, the start posture and the timing
come from the base; a method that performs a whole sequence in one call (the pseudoinverse's
compiled loop) overrides ``sequence_solver`` too. A sequence's performance is one
:class:`Performance` (every posture visited, each step's count of them and its seconds), and
``repeat`` stops, exactly, once a cycle of a deterministic method ends where the one before did.
:func:`solve_stepwise` runs that loop around a method's ``solve_step`` (a
list of ``(dof,)`` vectors or a ``(k, dof)`` array) and records history ``k`` as every step's posture
after ``k`` of its own iterations (a step that stopped earlier keeps its last posture), so the
convergence curves of per-step methods compare; the workbench evaluates them like any history.

Record ``k`` is a composite the method never held at one moment: each step started from the
step before's final posture. Its ``seconds`` is what that trajectory cost: each step's solve
time, split evenly over its iterations (a compiled step has no clock inside), counted for its
first ``k``; the last record's is the time of every step's solve.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable
from typing import ClassVar, NamedTuple

import numpy as np

from workbench.interface.method import Method
from workbench.measure.history import HistoryRecord, Recording, recording
from workbench.measure.solution import Solution
from workbench.model.constraints import StepConstraint
from workbench.model.task import Sequence, Task

StepSolver = Callable[[Task, StepConstraint, np.ndarray], "list[np.ndarray] | np.ndarray"]


class Performance(NamedTuple):
    """One performance of a sequence by a per-step method: every posture it passed through.

    Attributes:
        visited: ``(sum of counts, dof)``: step after step, the posture after each iteration of
            that step (a step that took none counts its start posture once).
        counts: ``(n_steps,)``, >= 1: how many rows of ``visited`` each step holds.
        seconds: ``(n_steps,)``: each step's seconds (a step solved in compiled code with its
            sequence has no clock of its own: the sequence's seconds split by iterations).
    """

    visited: np.ndarray
    counts: np.ndarray
    seconds: np.ndarray

    @property
    def ends(self) -> np.ndarray:
        """Each step's final posture ``(n_steps, dof)``: the performance's trajectory."""
        return self.visited[np.cumsum(self.counts) - 1]


SequenceSolver = Callable[[Task, Sequence, np.ndarray], Performance]
"""A performance of one sequence from its first step's start posture (:class:`Performance`)."""


class StepwiseMethod(Method):
    """A method that solves one step at a time, each warm-started from the step before.

    Subclass, set ``Params`` (a frozen dataclass; a ``start`` field, ``center`` or ``random``,
    picks each sequence's first posture, the centre of the bounds without one) and write
    :meth:`solve_step`; register. :meth:`solve` runs the step loop and records the history
    (:func:`solve_stepwise`), and :meth:`repeat` runs it again for ``drift``
    (:func:`repeated`). Bounds are the method's to keep in :meth:`solve_step`; the
    workbench rejects a posture outside them. A method that can solve a whole sequence in one call
    (compiled code) overrides :meth:`sequence_solver`.

    Class attributes:
        failures: Exceptions that :meth:`solve` turns into a ``failed`` solution with the
            exception's text as its message (a task the method cannot take).
        deterministic: Whether a step's postures depend on its arguments alone (no random draws,
            no state kept between steps): then a cycle that ends where the one before ended is
            performed the same way forever after, and :meth:`repeat` stops there.
    """

    failures: ClassVar[tuple[type[Exception], ...]] = ()
    deterministic: ClassVar[bool] = True

    @abc.abstractmethod
    def solve_step(self, task: Task, step: StepConstraint, x_prev: np.ndarray) -> list[np.ndarray] | np.ndarray:
        """The postures after each iteration on ``step`` from the previous step's ``x_prev``
        (``[x_prev]`` if it takes none): a list of ``(dof,)`` vectors or a ``(k, dof)`` array."""

    def iterate(
        self, x_prev: np.ndarray, update: Callable[[np.ndarray, int], np.ndarray | None], iterations: int | None = None
    ) -> list[np.ndarray]:
        """A :meth:`solve_step` of ``update(x, iteration) -> next posture``, or ``None`` to end
        the step (met, or stationary): the postures after each of at most ``iterations``
        (``Params.max_iterations`` by default) from ``x_prev``, ``[x_prev]`` if none."""
        x, path = x_prev.copy(), []
        for iteration in range(self.params.max_iterations if iterations is None else iterations):
            x = update(x, iteration)
            if x is None:
                break
            path.append(x)
        return path or [x_prev.copy()]

    def step_solver(self, task: Task, seed: int) -> StepSolver:
        """The step solver of :meth:`solve` and :meth:`repeat` on ``task`` for ``seed``:
        :meth:`solve_step`. Override to build once per solve what every step needs."""
        return self.solve_step

    def sequence_solver(self, task: Task, seed: int) -> SequenceSolver:
        """What performs a sequence in :meth:`solve` and :meth:`repeat`: :meth:`step_solver`'s
        steps one after the other (:func:`performer`). Override to perform a whole sequence in
        one call; it must give the postures of that loop."""
        return performer(self.step_solver(task, seed))

    def solve(self, task: Task, seed: int) -> Solution:
        """Every step solved by :meth:`step_solver`, warm-started from the step before."""
        try:
            return solved(task, seed, getattr(self.params, "start", "center"), self.sequence_solver(task, seed))
        except self.failures as error:
            return Solution(x=[], status="failed", message=str(error))

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]]:
        """The step loop again, warm-started cycle after cycle (:func:`repeated`), with the
        sequence solver of seed 0 (a solver that draws from its seed overrides this)."""
        perform = self.sequence_solver(task, 0)
        return [repeated(task, solution, cycles, perform, self.deterministic) for solution in solutions]


def start_posture(task: Task, start: str, rng: np.random.Generator | None) -> np.ndarray:
    """The first posture of a sequence: the centre of the articulatory bounds (``center``), or
    uniform within them (``random``, drawn from ``rng``); unbounded units start at 0."""
    lower, upper = task.plant.lower, task.plant.upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    if bounded.all():  # the common case, and the same numbers as below: no clipping needed
        return rng.uniform(lower, upper) if start == "random" else 0.5 * (lower + upper)
    low, high = np.where(bounded, lower, 0.0), np.where(bounded, upper, 0.0)
    x = rng.uniform(low, high) if start == "random" else 0.5 * (low + high)
    return np.clip(x, lower, upper)


def performer(solve_step: StepSolver) -> SequenceSolver:
    """The performance of a sequence by ``solve_step``: its steps in order, each from the final
    posture of the one before, each timed."""

    def perform(task: Task, sequence: Sequence, x: np.ndarray) -> Performance:
        paths, seconds = [], np.empty(len(sequence.steps))
        for i, step in enumerate(sequence.steps):
            begin = time.perf_counter()
            path = np.asarray(solve_step(task, step, x), dtype=float).reshape(-1, x.shape[0])
            seconds[i] = time.perf_counter() - begin
            paths.append(path)
            x = path[-1]
        counts = np.array([len(path) for path in paths])
        return Performance(np.concatenate(paths), counts, seconds)

    return perform


def solved(task: Task, seed: int, start: str, perform: SequenceSolver) -> Solution:
    """Every sequence of ``task`` performed by ``perform`` from its start posture, and the
    history of those performances (:func:`performances_history`)."""
    clock = recording()
    rng = np.random.default_rng(seed) if start == "random" else None  # a centre start draws nothing
    performances = [perform(task, sequence, start_posture(task, start, rng)) for sequence in task.sequences]
    return Solution(x=[p.ends for p in performances], history=performances_history(performances, clock))


def solve_stepwise(task: Task, seed: int, start: str, solve_step: StepSolver) -> Solution:
    """Solve every step with ``solve_step``, warm-started from the step before."""
    return solved(task, seed, start, performer(solve_step))


def repeated(
    task: Task, solution: Solution, cycles: int, perform: SequenceSolver, deterministic: bool = True
) -> list[np.ndarray | None]:
    """:meth:`~workbench.interface.method.Method.repeat` of a per-step method: each cyclic sequence
    performed again, warm-started from the last posture of the performance before, until its
    ``cycles``-th performance (the first is ``solution.x``), which is returned (``None`` for the
    sequences that are not cyclic). For a ``deterministic`` method the repetition stops as soon as
    a performance ends on exactly the posture the one before ended on: the next starts where it
    started, so it and every later one are the same."""
    out: list[np.ndarray | None] = []
    for x, sequence in zip(solution.x, task.sequences):
        if not sequence.cyclic:
            out.append(None)
            continue
        performance = np.asarray(x, dtype=float)
        for _ in range(cycles - 1):
            before = performance[-1]
            performance = perform(task, sequence, before).ends
            if deterministic and np.array_equal(performance[-1], before):
                break
        out.append(performance)
    return out


def performances_history(performances: list[Performance], clock: Recording) -> list[HistoryRecord]:
    """Record ``k`` (kept as ``clock`` wants, and the last): every step's posture after ``k``
    of its iterations, with the seconds those iterations took. The records' postures are
    gathered at once from every step's path, per sequence, and their seconds are one product."""
    every_count = performances[0].counts if len(performances) == 1 else np.concatenate([p.counts for p in performances])
    longest = int(every_count.max())
    kept = clock.kept(longest)  # (K,)
    gathered = []  # per sequence (K, n, dof): step i's posture after min(k, n_i) of its iterations
    for p in performances:
        ends = np.cumsum(p.counts)  # where each step's path ends in ``visited``
        gathered.append(p.visited[np.minimum(kept[:, None], p.counts) + (ends - p.counts - 1)])
    per_iteration = np.concatenate([p.seconds / p.counts for p in performances])  # (steps,)
    seconds = (np.minimum(kept[:, None], every_count) @ per_iteration).tolist()  # (K,)
    return [HistoryRecord(k, tuple(x[r] for x in gathered), seconds[r]) for r, k in enumerate(kept.tolist())]
