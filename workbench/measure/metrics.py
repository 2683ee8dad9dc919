"""Metrics: computed by the workbench from a Solution and its Task, one way for every method.

The result columns (docs/methods.md, "Result columns"):

- ``max_error``, ``rms_error``: each step's configurational error is the Euclidean norm of its
  masked error vector ``H (y* - c(x))`` (for a button, the distance to the nearer endpoint),
  together with the errors of the task's hard constraints on ``x``; the maximum and the root mean
  square over all steps of all sequences. Workspace units.
- ``smoothness``: ``1/2 sum_i |x_i - x_{i-1}|^2`` in articulatory space with identity weighting,
  the closing step included for cyclic sequences, summed over sequences, whatever the task's own
  ``Lambda``, so that methods and tasks compare. ``smoothness_joint``: the same in joint
  coordinates ``q``.
- Continuity: ``max_step``, the largest articulatory step ``|x_i - x_{i-1}|`` (articulatory
  units); ``path_length_joint``, ``sum_i |q_i - q_{i-1}|`` in joint coordinates (radians, and
  workspace units for prismatic joints); both with the closing step of cyclic sequences.
  ``drift``, for tasks with a cyclic sequence: the largest articulatory distance between a step's
  posture in the first performance and in the :data:`REPEATS`-th, each performance continuing
  from where the one before ended (the non-repeatability of per-step control); NaN where the
  method cannot repeat (:meth:`workbench.interface.method.Method.repeat`).
- ``objective``: the task's own temporal constraint (``Lambda``, ``G``, domain, closing step,
  canonical-posture term) plus its optimality criteria at their initial gains: what eq. (12)
  asks to minimise among the trajectories that meet the constraints.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from workbench.measure.history import ANSWERS, KINDS, HistoryRecord
from workbench.measure.solution import Solution
from workbench.model import temporal
from workbench.model.constraints import bounded_error, stacked_boxes
from workbench.model.task import Sequence, Task

BOUNDS_SLACK = 1e-9  # articulatory units a posture may leave its bounds by (round-off)

REPEATS = 10
"""The performance of a cyclic sequence that ``drift`` compares with the first: the 10th, each
continuing from where the one before ended (:meth:`workbench.interface.method.Method.repeat`)."""


def smoothness(xs: list[np.ndarray], sequences: tuple[Sequence, ...]) -> float:
    """``1/2 sum |x_i - x_{i-1}|^2`` over all sequences (identity weighting, closing steps):
    :func:`workbench.model.temporal.smoothness` of each, summed."""
    return float(sum(temporal.smoothness(np.asarray(x, dtype=float), s.cyclic) for x, s in zip(xs, sequences)))


def max_step(xs: list[np.ndarray], sequences: tuple[Sequence, ...]) -> float:
    """The largest articulatory step ``max_i |x_i - x_{i-1}|`` over every sequence (the closing
    step of a cyclic one included), articulatory units; 0 for sequences of one step."""
    return float(max((temporal.step_lengths(x, s.cyclic).max(initial=0.0) for x, s in zip(xs, sequences)), default=0.0))


def path_length(qs: list[np.ndarray], sequences: tuple[Sequence, ...]) -> float:
    """``sum_i |q_i - q_{i-1}|`` over every sequence (closing steps of cyclic ones included) for
    the trajectories ``qs``: the joint-space path length for joint coordinates (radians, and
    workspace units for prismatic joints, in one Euclidean norm per step)."""
    return float(sum(temporal.step_lengths(q, s.cyclic).sum() for q, s in zip(qs, sequences)))


def drift(task: Task, xs: list[np.ndarray], repeated: list[np.ndarray | None] | None) -> float:
    """How far a cyclic sequence's :data:`REPEATS`-th performance lies from its first:
    ``max_i |x_i^(k) - x_i^(1)|`` over the steps of every cyclic sequence, articulatory units; NaN
    when the task has no cyclic sequence or the method gave no repetition (``repeated`` None)."""
    cyclic = [j for j, s in enumerate(task.sequences) if s.cyclic]
    if not cyclic or repeated is None:
        return float("nan")
    return float(max(np.linalg.norm(np.asarray(repeated[j], dtype=float) - xs[j], axis=-1).max() for j in cyclic))


def sequence_cost(task: Task, sequence: Sequence, x: np.ndarray) -> np.ndarray:
    """One sequence's term of :func:`temporal_cost`, for ``x`` (n, dof) or stacked
    (..., n, dof): shape ``x.shape[:-2]``."""
    total = temporal.temporal_value(task, x, sequence.cyclic)
    for criterion in task.criteria:
        costs = [criterion.cost(block) for block in x.reshape(-1, *x.shape[-2:])]
        total = total + criterion.gain.initial * np.reshape(costs, x.shape[:-2])
    return total


def temporal_cost(task: Task, xs: list[np.ndarray]) -> float:
    """The task's temporal constraint and criteria: the objective of eq. (12).

    ``sum_j [1/2 sum_i (d_i - d_{i-1})^T Lambda G (d_i - d_{i-1}) + gamma sum_i |x_i - x0|^2
    + sum_criteria 1/2 g0 sum_i (k(x_i) - k*)^2]``, with ``d`` the smoothness domain and ``g0``
    each criterion's initial gain.
    """
    return float(sum(sequence_cost(task, s, np.asarray(x, dtype=float)) for x, s in zip(xs, task.sequences)))


def step_errors(task: Task, sequence: Sequence, x: np.ndarray) -> np.ndarray:
    """Each step's configurational error: the plant constraint's and the hard constraints' on
    ``x``, combined as one Euclidean norm; workspace units.

    ``x`` is one performance of ``sequence`` (n, dof), giving (n,), or stacked performances
    (..., n, dof), giving (..., n). Every posture is evaluated on its own (the plants' ``fk``
    and the constraints' errors are row by row), so a posture's error does not depend on what
    it is stacked with: a history's records and the result row agree to the last bit.
    """
    x = np.asarray(x, dtype=float)
    rows = x.reshape(-1, x.shape[-1])  # (R n, dof), record by record, step by step
    y = np.asarray(task.plant.fk(rows)).reshape(*x.shape[:-1], -1)  # (..., n, target_dim)
    lower, upper = _boxes(sequence)  # (E, n, k): every step's boxes, measured in one pass
    squared = bounded_error(y[..., None, :, :], lower, upper).min(axis=-2) ** 2
    for constraint in task.constraints:
        values = np.stack([constraint.function.value(row) for row in rows])
        squared = squared + (constraint.constraint.error(values) ** 2).reshape(x.shape[:-1])
    return np.sqrt(squared)


@functools.lru_cache(maxsize=64)
def _boxes(sequence: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """:func:`workbench.model.constraints.stacked_boxes` of a sequence's steps, made once."""
    return stacked_boxes(sequence.steps)


@dataclass(frozen=True)
class Metrics:
    """The workbench's verdict on one solution (the result columns but identifiers and time)."""

    status: str
    satisfied: bool
    max_error: float
    rms_error: float
    smoothness: float
    smoothness_joint: float
    max_step: float
    path_length_joint: float
    drift: float
    objective: float
    iterations: int
    iterations_to_tol: float
    seconds_to_tol: float
    message: str


@dataclass(frozen=True)
class EvaluatedHistory:
    """A solution's history as the workbench measures it: one entry per record, in order.

    Attributes:
        iteration, kind, start, seconds: The records' own (:class:`HistoryRecord`).
        error: The largest configurational error over every step of the record's trajectory,
            as the row's ``max_error``; workspace units; NaN while a sequence has not been
            performed yet (a learner's first trials).
        smoothness: Its smoothness metric, as the row's ``smoothness``.
        objective: Its objective of eq. (12), as the row's ``objective``.
        best_objective: The least ``objective`` so far among the records that end a start (the
            last record of each run of one ``start``, and the ``result``) whose ``error`` is
            within the task's tolerance (NaN before the first): with several starts, the best
            satisfied trajectory the method had finished so far.
    """

    iteration: np.ndarray
    kind: tuple[str, ...]
    start: np.ndarray
    seconds: np.ndarray
    error: np.ndarray
    smoothness: np.ndarray
    objective: np.ndarray
    best_objective: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)

    def rows(self) -> list[dict[str, object]]:
        """One dict per record with the columns of ``histories.csv`` but the key and unit."""
        return [
            {
                "iteration": int(self.iteration[r]),
                "kind": self.kind[r],
                "start": int(self.start[r]),
                "seconds": float(self.seconds[r]),
                "error": float(self.error[r]),
                "smoothness": float(self.smoothness[r]),
                "objective": float(self.objective[r]),
                "best_objective": float(self.best_objective[r]),
            }
            for r in range(len(self))
        ]


BREACH = "the method broke its contract"
"""How a failed row's message starts when the method returned something the workbench cannot take
(not a :class:`~workbench.interface.method.Solution`, wrong shapes, postures out of bounds): the method's
fault, not the task's nor the user's."""


def _check_solution(solution: Solution) -> str:
    """Why the fields of ``solution`` are not of the types a :class:`Solution` promises, or ``""``
    (a failed solution's ``x`` is not looked at)."""
    if solution.status not in ("ok", "failed"):
        return f"solution.status is {solution.status!r}, not 'ok' or 'failed'"
    if not isinstance(solution.message, str):
        return f"solution.message is a {type(solution.message).__name__}, not a string"
    if not isinstance(solution.history, (list, tuple)):
        return f"solution.history is a {type(solution.history).__name__}, not a list of HistoryRecords"
    if solution.status == "ok" and not isinstance(solution.x, (list, tuple)):
        return f"solution.x is a {type(solution.x).__name__}, not a list of one (n_steps, dof) array per sequence"
    return ""


def _check_trajectory(task: Task, xs: tuple | list, where: str, record: bool = False) -> str:
    """Why trajectory ``xs`` (per sequence ``(n_steps, dof)``) does not fit ``task``, or ``""``:
    its count, each array's shape and numbers, and (for the solution) every posture within the
    plant's bounds, by :data:`BOUNDS_SLACK`. A ``record``'s sequence may be ``None`` (unchanged)
    or hold non-finite numbers (evaluated as NaN: a diverging iterate), and its postures are
    evaluated wherever the plant can (a record the plant refuses fails the row,
    :func:`workbench.running.runner.run`)."""
    if len(xs) != len(task.sequences):
        return f"{where} has {len(xs)} sequences, task has {len(task.sequences)}"
    for x, sequence in zip(xs, task.sequences):
        if x is None and record:
            continue
        name, shape = f"{where}, sequence {sequence.name!r}", (len(sequence), task.plant.dof)
        try:
            array = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            return f"{name}: x is not an array of numbers"
        if array.shape != shape:
            return f"{name}: x has shape {array.shape}, expected {shape}"
        if not record and not np.all(np.isfinite(array)):
            return f"{name}: x contains NaN or inf"
        problem = "" if record else _outside_bounds(task, array)
        if problem:
            return f"{name}, {problem}"
    return ""


def _outside_bounds(task: Task, x: np.ndarray) -> str:
    """Where the first posture of ``x`` (n, dof) that leaves the plant's bounds by more than
    :data:`BOUNDS_SLACK` does (``step 2: unit 0 is 1.5, outside its bounds [-1, 1]``), or ``""``.
    Non-finite numbers are not compared."""
    lower, upper = task.plant.lower, task.plant.upper
    with np.errstate(invalid="ignore"):
        outside = np.isfinite(x) & ((x < lower - BOUNDS_SLACK) | (x > upper + BOUNDS_SLACK))
    if not outside.any():
        return ""
    step, unit = np.argwhere(outside)[0]
    return f"step {step}: unit {unit} is {x[step, unit]:.6g}, outside its bounds [{lower[unit]:.6g}, {upper[unit]:.6g}]"


def _check_history(task: Task, solution: Solution) -> str:
    """Why ``solution.history`` does not fit ``task``, or ``""``."""
    previous = -np.inf
    for k, record in enumerate(solution.history):
        if not isinstance(record, HistoryRecord):
            return f"history record {k} is a {type(record).__name__}, not a HistoryRecord"
        if not isinstance(record.x, (tuple, list)):
            return f"history record {k}: x is a {type(record.x).__name__}, not a sequence per task sequence"
        problem = _check_trajectory(task, record.x, f"history record {k}", record=True)
        if problem:
            return problem
        if record.iteration < previous:
            return f"history record {k}: iteration {record.iteration} after {previous}"
        if record.kind not in KINDS:
            return f"history record {k}: kind {record.kind!r} is not one of {', '.join(KINDS)}"
        previous = record.iteration
    return ""


def _per_sequence(task: Task, trajectories: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Per trajectory and sequence (R, m): the largest step error, the smoothness and the
    objective term, NaN where a trajectory leaves the sequence out (``None``) or is not finite;
    and per sequence its step errors (R, n), NaN there too."""
    shape = (len(trajectories), len(task.sequences))
    error, smooth, cost = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    steps = []
    for j, sequence in enumerate(task.sequences):
        steps.append(np.full((len(trajectories), len(sequence)), np.nan))
        given = [r for r, xs in enumerate(trajectories) if xs[j] is not None and np.all(np.isfinite(xs[j]))]
        if given:
            X = np.stack([np.asarray(trajectories[r][j], dtype=float) for r in given])  # (G, n, dof)
            steps[j][given] = step_errors(task, sequence, X)
            error[given, j] = steps[j][given].max(axis=-1)
            smooth[given, j] = temporal.smoothness(X, sequence.cyclic)
            cost[given, j] = sequence_cost(task, sequence, X)
    return error, smooth, cost, steps


def evaluate_history(task: Task, history: list[HistoryRecord], share: int = 1) -> EvaluatedHistory:
    """Evaluate every record of ``history`` (checked by :func:`evaluate`) on ``task`` with the
    functions of the result row. A sequence a record leaves out (``None``) stands as in the
    previous record of the same kind. The records' seconds are divided by ``share``: the number
    of seeds whose batch shared the clock, as their ``wall_s`` is."""
    return _evaluated(task, history, share, *_per_sequence(task, [record.x for record in history])[:3])


def _evaluated(
    task: Task, history: list[HistoryRecord], share: int, error: np.ndarray, smooth: np.ndarray, cost: np.ndarray
) -> EvaluatedHistory:
    """:func:`evaluate_history` from its records' figures per sequence (:func:`_per_sequence`)."""
    kinds = tuple(record.kind for record in history)
    for kind in set(kinds):
        rows = [r for r, k in enumerate(kinds) if k == kind]
        for j in range(len(task.sequences)):
            for before, row in zip(rows, rows[1:]):
                if history[row].x[j] is None:
                    error[row, j], smooth[row, j], cost[row, j] = error[before, j], smooth[before, j], cost[before, j]
    worst, total_smooth, total_cost = error.max(axis=1), smooth.sum(axis=1), cost.sum(axis=1)
    starts = [record.start for record in history]
    ends = np.array(
        [kind == "result" or r + 1 == len(history) or starts[r + 1] != starts[r] for r, kind in enumerate(kinds)],
        dtype=bool,
    )
    feasible_cost = np.where(ends & (worst <= task.tolerance), total_cost, np.inf)
    best = np.minimum.accumulate(feasible_cost) if len(history) else feasible_cost
    return EvaluatedHistory(
        iteration=np.array([record.iteration for record in history], dtype=int),
        kind=kinds,
        start=np.array([record.start for record in history], dtype=int),
        seconds=np.array([record.seconds for record in history], dtype=float) / share,
        error=worst,
        smoothness=total_smooth,
        objective=total_cost,
        best_objective=np.where(np.isfinite(best), best, np.nan),
    )


def failed_metrics(message: str, iterations: int = 0) -> Metrics:
    """The metrics of a solution that is not there (the method failed or raised)."""
    nan = float("nan")
    return Metrics("failed", False, nan, nan, nan, nan, nan, nan, nan, nan, iterations, nan, nan, message)


def judge(
    task: Task, solution: Solution, share: int = 1, repeated: list[np.ndarray | None] | None = None
) -> tuple[Metrics, EvaluatedHistory | None]:
    """Judge ``solution`` on ``task``: the row's metrics and the evaluated history (its seconds
    shared by ``share`` seeds of one batch, :func:`evaluate_history`). ``repeated`` is the method's
    :data:`REPEATS`-th performance of each cyclic sequence (:meth:`Method.repeat`), for ``drift``.

    The status is ``failed`` if the method said so, or if what it returned breaks its contract
    (:data:`BREACH`: fields of the wrong type, a trajectory or history record of the wrong shape,
    a posture outside the articulatory bounds), ``satisfied`` if every step's error is within
    ``task.tolerance``, and ``not_satisfied`` otherwise. ``iterations`` is the last
    record's iteration; ``iterations_to_tol`` and ``seconds_to_tol`` are those of the first of
    the method's answers (:data:`workbench.measure.history.ANSWERS`: not a learner's teacher-forced
    trials) whose evaluated error is within the tolerance (NaN if none is).
    """
    problem = _check_solution(solution)
    if problem:
        return failed_metrics(f"{BREACH}: {problem}"), None
    problem = _check_history(task, solution)
    iterations = solution.history[-1].iteration if solution.history and not problem else 0
    if solution.status == "failed":
        history = evaluate_history(task, solution.history, share) if not problem else None
        return failed_metrics(solution.message or "the method reported failure", iterations), history
    problem = problem or _check_trajectory(task, solution.x, "solution")
    if problem:
        return failed_metrics(f"{BREACH}: {problem}", iterations), None
    xs = [np.asarray(x, dtype=float) for x in solution.x]
    joint = [task.plant.to_joint(x) for x in xs]
    # the records and the answer in one pass (a posture's figures do not depend on what it is stacked with)
    error, smooth, cost, steps = _per_sequence(task, [*(record.x for record in solution.history), xs])
    history = _evaluated(task, solution.history, share, error[:-1], smooth[:-1], cost[:-1])
    worst, smooth, cost, steps = error[-1:], smooth[-1:], cost[-1:], [each[-1:] for each in steps]
    errors = np.concatenate([each[0] for each in steps])
    max_error = float(worst.max())
    satisfied = max_error <= task.tolerance
    answers = np.array([kind in ANSWERS for kind in history.kind], dtype=bool)
    reached = np.flatnonzero(answers & (history.error <= task.tolerance))
    first = reached[0] if reached.size else None
    return Metrics(
        status="satisfied" if satisfied else "not_satisfied",
        satisfied=satisfied,
        max_error=max_error,
        rms_error=float(np.sqrt(np.mean(errors**2))),
        smoothness=float(smooth.sum(axis=1)[0]),
        smoothness_joint=smoothness(joint, task.sequences),
        max_step=max_step(xs, task.sequences),
        path_length_joint=path_length(joint, task.sequences),
        drift=drift(task, xs, repeated),
        objective=float(cost.sum(axis=1)[0]),
        iterations=iterations,
        iterations_to_tol=float(history.iteration[first]) if first is not None else float("nan"),
        seconds_to_tol=float(history.seconds[first]) if first is not None else float("nan"),
        message=solution.message if satisfied else missed(task, steps, solution),
    ), history


MODEL_ERROR = "model_value_rms_task"
"""The ``Solution.info`` key in which a method that learns a model of the plant reports that model's
error where it answered: the RMS distance, in workspace units, between the endpoints its model
predicts and the plant's at the postures it returned (the sequential network's forward model,
:mod:`methods.sequential_network.model_check`). A row that misses its targets names it."""


def missed(task: Task, steps: list[np.ndarray], solution: Solution) -> str:
    """The message of a row that is not satisfied, composed here for every method: where it missed
    worst (the sequence, the step counted from 1, its error and by how much it exceeds the
    tolerance), how many steps missed in how many sequences, the method's model error if it
    reports one (:data:`MODEL_ERROR`), then the method's own message. ``steps`` is per sequence
    the answer's step errors ``(1, n)`` (:func:`_per_sequence`)."""
    errors = [np.asarray(each[0], dtype=float) for each in steps]
    j = int(np.argmax([each.max() for each in errors]))
    i = int(np.argmax(errors[j]))
    worst = float(errors[j][i])
    over = [int(np.count_nonzero(each > task.tolerance)) for each in errors]
    total = sum(len(each) for each in errors)
    where = f"sequence {task.sequences[j].name!r} step {i + 1} of {len(errors[j])}"
    spread = f", in {sum(1 for n in over if n)} of {len(errors)} sequences" if len(errors) > 1 else ""
    parts = [
        f"missed the tolerance {task.tolerance:.3g}: worst at {where}, error {worst:.3g} "
        f"({worst - task.tolerance:.3g} over); {sum(over)} of {total} steps over{spread}"
    ]
    model_error = solution.info.get(MODEL_ERROR) if isinstance(solution.info, dict) else None
    if isinstance(model_error, (int, float)) and not isinstance(model_error, bool):
        parts.append(f"its model of the plant errs by {float(model_error):.3g} RMS at the postures it returned")
    if solution.message:
        parts.append(solution.message)
    return "; ".join(parts)


def evaluate(task: Task, solution: Solution) -> Metrics:
    """The row's metrics of ``solution`` on ``task`` (:func:`judge`)."""
    return judge(task, solution)[0]
