"""The frame of every per-step method: warm starts through each sequence, and the history.

Per-step methods (``pseudoinverse``, ``jacobian-transpose``, or your own) solve one step at a
time, each from the previous step's posture. :func:`solve_stepwise` runs that loop around a
method's ``solve_step(task, step, x_prev) -> [x after each iteration]`` and records history
``k`` as every step's posture after ``k`` of its own iterations (a step that stopped earlier
keeps its last posture), so the convergence curves of per-step methods compare.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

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
    """Record ``k``: every step's posture after ``k`` of its iterations.

    Each posture's step error is evaluated once (:func:`workbench.metrics.step_errors` over every
    posture a sequence visits, each with its own step's constraint), then gathered per record.
    """
    longest = max(len(path) for steps in paths for path in steps)
    k = np.arange(longest)[:, None]
    visited, errors = [], np.zeros(longest)  # per sequence: every posture it visits
    for sequence, steps in zip(task.sequences, paths):
        lengths = np.array([len(path) for path in steps])
        X = np.concatenate(steps)
        owners = replace(sequence, steps=tuple(step for step, n in zip(sequence.steps, lengths) for _ in range(n)))
        at = np.cumsum(lengths) - lengths + np.minimum(k, lengths - 1)  # (longest, n_steps) rows of X
        errors = np.maximum(errors, step_errors(task, owners, X)[at].max(axis=1))
        visited.append((X, at))
    return [HistoryRecord(r + 1, float(errors[r]), smoothness([X[at[r]] for X, at in visited], task.sequences))
            for r in range(longest)]
