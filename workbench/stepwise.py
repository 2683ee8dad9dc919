"""The frame of every per-step method: warm starts through each sequence, and the history.

Per-step methods (``pseudoinverse``, ``jacobian-transpose``, or your own) solve one step at a
time, each from the previous step's posture. :func:`solve_stepwise` runs that loop around a
method's ``solve_step(task, step, x_prev) -> [x after each iteration]`` and records history
``k`` as every step's posture after ``k`` of its own iterations (a step that stopped earlier
keeps its last posture), so the convergence curves of per-step methods compare.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from workbench.constraints import StepConstraint
from workbench.method import HistoryRecord, Solution
from workbench.metrics import smoothness, step_errors
from workbench.task import Task

StepSolver = Callable[[Task, StepConstraint, np.ndarray], list[np.ndarray]]


def start_posture(task: Task, start: str, rng: np.random.Generator) -> np.ndarray:
    """The first posture of a sequence: the centre of the articulatory bounds (``center``), or
    uniform within them (``random``); unbounded units start at 0."""
    lower, upper = task.plant.lower, task.plant.upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    low, high = np.where(bounded, lower, 0.0), np.where(bounded, upper, 0.0)
    x = rng.uniform(low, high) if start == "random" else 0.5 * (low + high)
    return np.clip(x, lower, upper)


def solve_stepwise(task: Task, seed: int, start: str, solve_step: StepSolver) -> Solution:
    """Solve every step with ``solve_step``, warm-started from the step before."""
    rng = np.random.default_rng(seed)
    paths: list[list[list[np.ndarray]]] = []  # per sequence, per step: x after each iteration
    for sequence in task.sequences:
        x = start_posture(task, start, rng)
        steps = []
        for step in sequence.steps:
            path = solve_step(task, step, x)
            steps.append(path)
            x = path[-1]
        paths.append(steps)
    return Solution(x=[np.stack([path[-1] for path in steps]) for steps in paths],
                    history=stepwise_history(task, paths))


def stepwise_history(task: Task, paths: list[list[list[np.ndarray]]]) -> list[HistoryRecord]:
    """Record ``k``: every step's posture after ``k`` of its iterations."""
    longest = max(len(path) for steps in paths for path in steps)
    history = []
    for k in range(longest):
        xs = [np.stack([path[min(k, len(path) - 1)] for path in steps]) for steps in paths]
        error = max(step_errors(task, s, x).max() for s, x in zip(task.sequences, xs))
        history.append(HistoryRecord(k + 1, float(error), smoothness(xs, task.sequences)))
    return history
