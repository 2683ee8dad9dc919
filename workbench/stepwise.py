"""The frame of every per-step method: warm starts through each sequence, and the history.

Per-step methods (``pseudoinverse``, ``jacobian-transpose``, or your own) solve one step at a
time, each from the previous step's posture. :func:`solve_stepwise` runs that loop around a
method's ``solve_step(task, step, x_prev) -> [x after each iteration]`` and records history
``k`` as every step's posture after ``k`` of its own iterations (a step that stopped earlier
keeps its last posture), so the convergence curves of per-step methods compare. A solver that
has each iterate's error at hand may return a :class:`StepPath` instead of the list, and the
history takes the errors from it rather than evaluating them again.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from workbench.constraints import StepConstraint
from workbench.method import HistoryRecord, Solution
from workbench.metrics import differences, step_errors
from workbench.task import Task


class StepPath(NamedTuple):
    """A step's iterates with their errors, as a per-step solver may return them.

    Attributes:
        x: The postures after each iteration (k, dof), k >= 1 (the start if there were none).
        error: The step's configurational error at each (k,), workspace units, as
            :func:`workbench.metrics.step_errors` evaluates it (to rounding).
    """

    x: np.ndarray
    error: np.ndarray


StepSolver = Callable[[Task, StepConstraint, np.ndarray], "list[np.ndarray] | StepPath"]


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
    rng = np.random.default_rng(seed) if start == "random" else None  # a centre start draws nothing
    paths: list[list[list[np.ndarray] | StepPath]] = []  # per sequence, per step: x after each iteration
    for sequence in task.sequences:
        x = start_posture(task, start, rng)
        steps = []
        for step in sequence.steps:
            path = solve_step(task, step, x)
            steps.append(path)
            x = _postures(path)[-1]
        paths.append(steps)
    return Solution(x=[np.stack([_postures(path)[-1] for path in steps]) for steps in paths],
                    history=stepwise_history(task, paths))


def _postures(path: list[np.ndarray] | StepPath) -> list[np.ndarray] | np.ndarray:
    """The postures of a step's path, a list or (k, dof)."""
    return path.x if isinstance(path, StepPath) else path


def stepwise_history(task: Task, paths: list[list[list[np.ndarray] | StepPath]]) -> list[HistoryRecord]:
    """Record ``k``: every step's posture after ``k`` of its iterations.

    The records' figures are those of :func:`workbench.metrics.step_errors` and
    :func:`workbench.metrics.smoothness` at each record's postures, to the same values: each
    posture's error is evaluated once (or taken from the paths, where every step of a sequence
    is a :class:`StepPath`), and the smoothness of every record at once.
    """
    longest = max(len(_postures(path)) for steps in paths for path in steps)
    k = np.arange(longest)[:, None]
    errors, smooth = np.zeros(longest), 0
    for sequence, steps in zip(task.sequences, paths):
        lengths = np.array([len(_postures(path)) for path in steps])
        visited = np.concatenate([_postures(path) for path in steps])  # every posture, step by step
        at = np.cumsum(lengths) - lengths + np.minimum(k, lengths - 1)  # (longest, steps): record k's
        if all(isinstance(path, StepPath) for path in steps):
            each = np.concatenate([path.error for path in steps])
        else:
            each = step_errors(task, sequence, visited, lengths)
        errors = np.maximum(errors, each[at].max(axis=1))
        smooth = smooth + 0.5 * np.sum(differences(visited[at], sequence.cyclic) ** 2, axis=(1, 2))
    return [HistoryRecord(r + 1, float(errors[r]), float(smooth[r])) for r in range(longest)]
