"""Metrics: computed by the workbench from a Solution and its Task, one way for every method.

The result columns of DESIGN.md:

- ``max_error``, ``rms_error``: each step's configurational error is the Euclidean norm of its
  masked error vector ``H (y* - c(x))`` (for a button, the distance to the nearer endpoint),
  together with the errors of the task's hard constraints on ``x``; the maximum and the root mean
  square over all steps of all sequences. Workspace units.
- ``smoothness``: ``1/2 sum_i |x_i - x_{i-1}|^2`` in articulatory space with identity weighting,
  the closing step included for cyclic sequences, summed over sequences, whatever the task's own
  ``Lambda``, so that methods and tasks compare. ``smoothness_joint``: the same in joint
  coordinates ``q``.
- ``objective``: the task's own temporal constraint (``Lambda``, ``G``, domain, closing step,
  canonical-posture term) plus its optimality criteria at their initial gains: what eq. (12)
  asks to minimise among the trajectories that meet the constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.constraints import TargetConstraint
from workbench.method import Solution
from workbench.task import Sequence, Task

BOUNDS_SLACK = 1e-9  # articulatory units a posture may leave its bounds by (round-off)


def differences(x: np.ndarray, cyclic: bool) -> np.ndarray:
    """Successive differences ``x_i - x_{i-1}`` of ``x`` (n, d), with ``x_1 - x_n`` if cyclic;
    of each (n, d) block for stacked ``x`` (..., n, d)."""
    steps = np.diff(x, axis=-2)
    if cyclic and x.shape[-2] > 1:
        steps = np.concatenate([steps, x[..., :1, :] - x[..., -1:, :]], axis=-2)
    return steps


def smoothness(xs: list[np.ndarray], sequences: tuple[Sequence, ...]) -> float:
    """``1/2 sum |x_i - x_{i-1}|^2`` over all sequences (identity weighting, closing steps)."""
    return float(sum(0.5 * np.sum(differences(x, s.cyclic) ** 2) for x, s in zip(xs, sequences)))


def temporal_cost(task: Task, xs: list[np.ndarray]) -> float:
    """The task's temporal constraint and criteria: the objective of eq. (12).

    ``sum_j [1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1}) + gamma sum_i |x_i - x0|^2
    + sum_criteria 1/2 g0 sum_i (k(x_i) - k*)^2]``, with ``d`` the smoothness domain and ``g0``
    each criterion's initial gain.
    """
    spec = task.smoothness
    W = spec.matrix(task.plant.dof)
    total = 0.0
    for x, sequence in zip(xs, task.sequences):
        d = task.plant.to_joint(x) if spec.domain == "joint" else x
        steps = differences(d, sequence.cyclic)
        total += 0.5 * float(np.einsum("ni,ij,nj->", steps, W, steps))
        if spec.posture_weight > 0:
            total += spec.posture_weight * float(np.sum((x - spec.posture) ** 2))
        for criterion in task.criteria:
            total += criterion.gain.initial * criterion.cost(x)
    return total


def step_errors(task: Task, sequence: Sequence, x: np.ndarray, repeats: np.ndarray | None = None) -> np.ndarray:
    """Each step's configurational error (n,): the plant constraint's and the hard constraints'
    on ``x``, combined as one Euclidean norm.

    With ``repeats`` (one count per step), step ``i``'s constraint applies to ``repeats[i]``
    consecutive rows of ``x`` (a per-step method's iterates); a target constraint's rows are then
    evaluated at once, to the same values.
    """
    y = task.plant.fk(x)
    if repeats is None:
        squared = sequence.errors(y) ** 2
    else:
        ends = np.cumsum(repeats)
        squared = np.concatenate([
            step.error(y[end - n:end]) if isinstance(step, TargetConstraint)
            else np.array([float(step.error(row)) for row in y[end - n:end]])
            for step, n, end in zip(sequence.steps, repeats, ends)]) ** 2
    for constraint in task.constraints:
        values = np.stack([constraint.function.value(row) for row in x])
        squared = squared + constraint.constraint.error(values) ** 2
    return np.sqrt(squared)


@dataclass(frozen=True)
class Metrics:
    """The workbench's verdict on one solution (the result columns but identifiers and time)."""

    status: str
    satisfied: bool
    max_error: float
    rms_error: float
    smoothness: float
    smoothness_joint: float
    objective: float
    iterations: int
    iterations_to_tol: float
    message: str


def _check_shapes(task: Task, solution: Solution) -> str:
    """Why ``solution.x`` does not fit ``task``, or ``""``."""
    if len(solution.x) != len(task.sequences):
        return f"solution has {len(solution.x)} sequences, task has {len(task.sequences)}"
    for x, sequence in zip(solution.x, task.sequences):
        shape = (len(sequence), task.plant.dof)
        if np.shape(x) != shape:
            return f"sequence {sequence.name!r}: x has shape {np.shape(x)}, expected {shape}"
        if not np.all(np.isfinite(x)):
            return f"sequence {sequence.name!r}: x contains NaN or inf"
    return ""


def failed_metrics(message: str, iterations: int = 0) -> Metrics:
    """The metrics of a solution that is not there (the method failed or raised)."""
    nan = float("nan")
    return Metrics("failed", False, nan, nan, nan, nan, nan, iterations, nan, message)


def evaluate(task: Task, solution: Solution) -> Metrics:
    """Judge ``solution`` on ``task``: errors, smoothness, objective, iterations, status.

    The status is ``failed`` if the method said so or returned no usable trajectory,
    ``satisfied`` if every step's error is within ``task.tolerance`` and every posture within the
    articulatory bounds, and ``not_satisfied`` otherwise.
    """
    iterations = solution.history[-1].iteration if solution.history else 0
    if solution.status == "failed":
        return failed_metrics(solution.message or "the method reported failure", iterations)
    problem = _check_shapes(task, solution)
    if problem:
        return failed_metrics(problem, iterations)
    xs = [np.asarray(x, dtype=float) for x in solution.x]
    errors = np.concatenate([step_errors(task, s, x) for s, x in zip(task.sequences, xs)])
    stacked = np.vstack(xs)
    outside = np.maximum(task.plant.lower - stacked, stacked - task.plant.upper).max()
    messages = [solution.message] if solution.message else []
    if outside > BOUNDS_SLACK:
        messages.append(f"a posture leaves the articulatory bounds by {outside:.3g}")
    max_error = float(errors.max())
    satisfied = max_error <= task.tolerance and outside <= BOUNDS_SLACK
    to_tol = next((r.iteration for r in solution.history if r.error <= task.tolerance), float("nan"))
    return Metrics(
        status="satisfied" if satisfied else "not_satisfied",
        satisfied=satisfied,
        max_error=max_error,
        rms_error=float(np.sqrt(np.mean(errors**2))),
        smoothness=smoothness(xs, task.sequences),
        smoothness_joint=smoothness([task.plant.to_joint(x) for x in xs], task.sequences),
        objective=temporal_cost(task, xs),
        iterations=iterations,
        iterations_to_tol=float(to_tol),
        message="; ".join(messages),
    )
