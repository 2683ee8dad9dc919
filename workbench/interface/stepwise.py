"""The frame of every per-step method: warm starts through each sequence, and the history.

Per-step methods (``pseudoinverse``, ``jacobian-transpose``, or your own) solve one step at a
time, each from the previous step's posture. :class:`StepwiseMethod` is their base class: a
subclass writes only its ``Params`` and ``solve_step(task, step, x_prev) -> postures after each
iteration``; ``solve``, ``repeat`` (for ``drift``), the history, the start posture and the timing
come from the base. :func:`solve_stepwise` runs that loop around a method's ``solve_step`` (a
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
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from workbench.interface.method import Method
from workbench.measure.history import HistoryRecord, Recording, recording
from workbench.measure.solution import Solution
from workbench.model.constraints import StepConstraint
from workbench.model.task import Task

StepSolver = Callable[[Task, StepConstraint, np.ndarray], "list[np.ndarray] | np.ndarray"]


class StepwiseMethod(Method):
    """A method that solves one step at a time, each warm-started from the step before.

    Subclass, set ``Params`` (a frozen dataclass; a ``start`` field, ``center`` or ``random``,
    picks each sequence's first posture, the centre of the bounds without one) and write
    :meth:`solve_step`; register. :meth:`solve` runs the step loop and records the history
    (:func:`solve_stepwise`), and :meth:`repeat` runs it again for ``drift``
    (:func:`repeat_stepwise`). Bounds are the method's to keep in :meth:`solve_step`; the
    workbench rejects a posture outside them.

    Class attributes:
        failures: Exceptions that :meth:`solve` turns into a ``failed`` solution with the
            exception's text as its message (a task the method cannot take).
    """

    failures: ClassVar[tuple[type[Exception], ...]] = ()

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

    def solve(self, task: Task, seed: int) -> Solution:
        """Every step solved by :meth:`step_solver`, warm-started from the step before."""
        try:
            return solve_stepwise(task, seed, getattr(self.params, "start", "center"), self.step_solver(task, seed))
        except self.failures as error:
            return Solution(x=[], status="failed", message=str(error))

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]]:
        """The step loop again, warm-started cycle after cycle (:func:`repeat_stepwise`), with the
        step solver of seed 0 (a solver that draws from its seed overrides this)."""
        solve_step = self.step_solver(task, 0)
        return [repeat_stepwise(task, solution, cycles, solve_step) for solution in solutions]


def start_posture(task: Task, start: str, rng: np.random.Generator | None) -> np.ndarray:
    """The first posture of a sequence: the centre of the articulatory bounds (``center``), or
    uniform within them (``random``, drawn from ``rng``); unbounded units start at 0."""
    lower, upper = task.plant.lower, task.plant.upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    low, high = np.where(bounded, lower, 0.0), np.where(bounded, upper, 0.0)
    x = rng.uniform(low, high) if start == "random" else 0.5 * (low + high)
    return np.clip(x, lower, upper)


def solve_stepwise(task: Task, seed: int, start: str, solve_step: StepSolver) -> Solution:
    """Solve every step with ``solve_step``, warm-started from the step before."""
    clock = recording()
    rng = np.random.default_rng(seed) if start == "random" else None  # a centre start draws nothing
    paths: list[list[np.ndarray]] = []  # per sequence, per step: (k, dof), x after each iteration
    durations: list[list[float]] = []  # per sequence, per step: seconds of its solve
    for sequence in task.sequences:
        x = start_posture(task, start, rng)
        steps, seconds = [], []
        for step in sequence.steps:
            begin = clock.seconds()
            path = _path(solve_step, task, step, x)
            seconds.append(clock.seconds() - begin)
            steps.append(path)
            x = path[-1]
        paths.append(steps)
        durations.append(seconds)
    return Solution(
        x=[np.stack([path[-1] for path in steps]) for steps in paths], history=stepwise_history(paths, durations, clock)
    )


def repeat_stepwise(task: Task, solution: Solution, cycles: int, solve_step: StepSolver) -> list[np.ndarray | None]:
    """:meth:`~workbench.interface.method.Method.repeat` of a per-step method: each cyclic sequence solved
    again, step by step, warm-started from the last posture of the performance before, until its
    ``cycles``-th performance (the first is ``solution.x``), which is returned (``None`` for the
    sequences that are not cyclic)."""
    out: list[np.ndarray | None] = []
    for x, sequence in zip(solution.x, task.sequences):
        if not sequence.cyclic:
            out.append(None)
            continue
        performance = np.asarray(x, dtype=float)
        for _ in range(cycles - 1):
            posture, postures = performance[-1], []
            for step in sequence.steps:
                posture = _path(solve_step, task, step, posture)[-1]
                postures.append(posture)
            performance = np.stack(postures)
        out.append(performance)
    return out


def _path(solve_step: StepSolver, task: Task, step: StepConstraint, x: np.ndarray) -> np.ndarray:
    """The postures (k, dof) one step's solve passes through from ``x``, as an array."""
    return np.asarray(solve_step(task, step, x), dtype=float).reshape(-1, x.shape[0])


def stepwise_history(
    paths: list[list[np.ndarray]], durations: list[list[float]], clock: Recording
) -> list[HistoryRecord]:
    """Record ``k`` (kept as ``clock`` wants, and the last): every step's posture after ``k``
    of its iterations, with the seconds those iterations took. The records' postures are
    gathered at once from every step's path, per sequence, and their seconds are one product."""
    lengths = [np.array([len(path) for path in steps]) for steps in paths]  # per sequence (n,)
    every_length = np.concatenate(lengths)
    longest = int(every_length.max())
    kept = np.array([k for k in range(1, longest + 1) if clock.wants(k) or k == longest])  # (K,)
    gathered = []  # per sequence (K, n, dof): step i's posture after min(k, n_i) of its iterations
    for steps, n in zip(paths, lengths):
        visited = np.concatenate(steps)  # every posture of the sequence (sum of lengths, dof)
        firsts = np.cumsum(n) - n  # where each step's path begins in ``visited``
        gathered.append(visited[firsts + np.minimum(kept[:, None], n) - 1])
    per_iteration = np.concatenate([np.asarray(t) / n for t, n in zip(durations, lengths)])  # (steps,)
    seconds = np.minimum(kept[:, None], every_length) @ per_iteration  # (K,)
    return [HistoryRecord(int(k), tuple(x[r] for x in gathered), float(seconds[r])) for r, k in enumerate(kept)]
