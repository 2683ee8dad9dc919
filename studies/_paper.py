"""What the paper studies share: learning with the sequential network, trajopt's optimum, figures.

Every reproduction learns with ``sequential-network`` under the reproduction's protocol
(:func:`studies._protocol.protocol`: ``PAPER`` at the one calibrated learning rate), one network per
seed as one batched computation, with the sensitivity variants of :func:`sensitivity` beside it;
``trajopt`` gives the optimum of the same task where the study has one.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import replace

import numpy as np

from studies._protocol import SENSITIVITY_SEEDS, protocol_label, sensitivity_settings
from workbench.interface.method import Method
from workbench.interface.registry import make
from workbench.measure.history import HistoryRecord
from workbench.measure.metrics import Metrics, evaluate, evaluate_history
from workbench.measure.solution import Solution
from workbench.model.task import Task
from workbench.paper.reproduction import ROLES, Variant
from workbench.running.runner import Result, run

QUICK_TRIALS = 600
"""Learning trials at reduced size (the tests); the full size uses the method's default."""


def learner(quick: bool, **params) -> Method:
    """``sequential-network`` with ``params`` (fewer trials when ``quick``)."""
    if quick:
        params = {"trials": QUICK_TRIALS, "patience": 300} | params
    return make("sequential-network", **params)


def learn(
    task: Task, seeds: list[int], quick: bool, method: Method | None = None, **params
) -> tuple[Method, list[Solution], list[Metrics]]:
    """Learn ``task`` with one network per seed (on ``method`` if given, e.g. to warm-start);
    returns the method (holding the learned networks), the solutions and their metrics."""
    method = method or learner(quick, **params)
    solutions = method.solve_many(task, seeds)
    return method, solutions, [evaluate(task, s) for s in solutions]


def optimum(task: Task, quick: bool) -> Result:
    """``trajopt``'s best of 20 random starts (4 when ``quick``) on ``task``, seed 0."""
    return run(make("trajopt", starts=4 if quick else 20), task, 0)


def with_sequences(task: Task, name: str, *others: Task) -> Task:
    """``task`` with the sequences of ``others`` added (same plant): one network learns them all."""
    sequences = task.sequences + tuple(s for other in others for s in other.sequences)
    return replace(task, name=name, sequences=sequences)


def metric_columns(metrics: list) -> dict[str, list]:
    """Per seed, the row's verdict and measures as the workbench judged them
    (:class:`workbench.measure.metrics.Metrics`): ``satisfied``, ``max_error`` (workspace units) and
    ``smoothness`` (articulatory units squared), columns of a per-seed table."""
    return {
        "satisfied": [m.satisfied for m in metrics],
        "max_error": [m.max_error for m in metrics],
        "smoothness": [m.smoothness for m in metrics],
    }


def median_seed(values) -> int | None:
    """Index of the seed to draw: the one whose value is the median of the finite ``values``
    (one per seed, NaN where a seed has none); for an even count the lower-middle one, ties to the
    lowest index; None if no value is finite."""
    values = np.asarray(values, dtype=float)
    finite = np.flatnonzero(np.isfinite(values))
    if finite.size == 0:
        return None
    middle = np.sort(values[finite])[(finite.size - 1) // 2]
    return int(finite[values[finite] == middle][0])


def shown_seed(values, seeds: list[int], measure: str) -> tuple[int, str]:
    """The index of the seed a figure draws (:func:`median_seed` of ``values``, the first seed if
    none is finite) and the words its title gives for it."""
    k = median_seed(values)
    if k is None:
        return 0, f"seed {seeds[0]}: no seed has a value of {measure}"
    values = np.asarray(values, dtype=float)
    median = float(np.median(values[np.isfinite(values)]))
    return k, f"seed {seeds[k]}, nearest the median of {measure} ({values[k]:.3g}; median {median:.3g})"


def curves_data(name: str, curves: list[np.ndarray]) -> dict[str, np.ndarray]:
    """Curves of different lengths as figure data: ``name`` (curves, longest), NaN after each
    ends, and ``name_lengths``."""
    lengths = np.array([len(c) for c in curves])
    stacked = np.full((len(curves), lengths.max()), np.nan)
    for row, curve in zip(stacked, curves):
        row[: len(curve)] = curve
    return {name: stacked, f"{name}_lengths": lengths}


def data_curves(data: dict[str, np.ndarray], name: str) -> list[np.ndarray]:
    """The curves :func:`curves_data` stored as ``name``."""
    return [row[:length] for row, length in zip(data[name], data[f"{name}_lengths"])]


def median_band(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median and inter-quartile band of curves of different lengths, each held at its last
    value after it ends."""
    longest = max(len(c) for c in curves)
    padded = np.array([np.concatenate([c, np.full(longest - len(c), c[-1])]) for c in curves])
    with warnings.catch_warnings():  # a trial no curve has a value for is a gap (NaN) in the band, as meant
        warnings.filterwarnings("ignore", "All-NaN slice encountered", RuntimeWarning)
        q1, median, q3 = np.nanpercentile(padded, [25, 50, 75], axis=0)
    return median, q1, q3


def trial_records(solution: Solution) -> list[HistoryRecord]:
    """The history's teacher-forced learning trials (not its recalls), one per trial."""
    return [record for record in solution.history if record.kind == "trial"]


def error_curve(task: Task, solution: Solution) -> np.ndarray:
    """The learning error per trial, as the workbench evaluates it: the largest step error over
    the latest trial of every sequence (NaN until each has had one)."""
    return evaluate_history(task, trial_records(solution)).error


def trials_to_tolerance(task: Task, solution: Solution, tolerance: float | None = None) -> float:
    """The first learning trial whose error (:func:`error_curve`) is within ``tolerance``
    (workspace units; the task's by default), NaN if none is: the paper's measure ("by trial 77
    the system has found a solution", Fig. 9), on the teacher-forced trials, where the row's
    ``iterations_to_tol`` counts the recalls."""
    tolerance = task.tolerance if tolerance is None else tolerance
    reached = np.flatnonzero(error_curve(task, solution) <= tolerance)
    return float(trial_records(solution)[reached[0]].iteration) if reached.size else float("nan")


def trial_postures(solution: Solution, sequence: int = 0) -> dict[int, np.ndarray]:
    """Trial -> the postures (n, dof) with which the network performed ``sequence`` then."""
    return {r.iteration: r.x[sequence] for r in trial_records(solution) if r.x[sequence] is not None}


def draw_error_bands(
    ax,
    curves: dict[str, list[np.ndarray]],
    tolerance: float,
    xlabel: str = "learning trial",
    mark: tuple[int, str] | None = None,
) -> None:
    """Per label, the median over seeds of learning-error curves with their inter-quartile band
    (:func:`median_band`), on log axes, with the task's tolerance and an optional marked trial
    ``(trial, label)``."""
    for label, group in curves.items():
        median, q1, q3 = median_band(group)
        steps = np.arange(1, len(median) + 1)
        (line,) = ax.plot(steps, median, label=f"{label} (median, IQR of {len(group)} seeds)")
        ax.fill_between(steps, q1, q3, alpha=0.25, color=line.get_color(), lw=0)
    ax.axhline(tolerance, color="k", ls=":", label="tolerance")
    if mark is not None:
        ax.axvline(mark[0], color="crimson", ls="--", label=mark[1])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("largest step error (workspace units)")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)


def setting_params(reading: dict, ablations: dict[str, dict] | None = None) -> dict[str, dict]:
    """A finding's ``params``: the learner's full parameters for the reading's overrides
    (``learner``) and, per ablation, the parameters in which its setting differs from them."""
    full = make("sequential-network", **reading).param_dict()
    params = {"learner": full}
    for name, overrides in (ablations or {}).items():
        other = make("sequential-network", **overrides).param_dict()
        params[f"ablation {name}"] = {k: v for k, v in other.items() if v != full[k]}
    return params


Measured = tuple[Mapping[str, float], float, str]
"""What a study's key measurement gives under one learning rule: the numbers its rule reads
(on the seeds that learned), the share of seeds that learned, and the key figure in words."""


def sensitivity(
    measure: Callable[[dict, list[int]], Measured], at_protocol: Measured, seeds: list[int], **structural
) -> list[Variant]:
    """A finding's sensitivity table (:class:`~workbench.paper.reproduction.Variant` rows): the
    protocol's own measurement ``at_protocol`` on all ``seeds``, and ``measure(overrides, seeds)``
    under each of :func:`studies._protocol.sensitivity_settings` on the first
    :data:`~studies._protocol.SENSITIVITY_SEEDS` of them, ``structural`` being the study's
    settings of the simulation (what :func:`studies._protocol.protocol` takes)."""
    few = seeds[:SENSITIVITY_SEEDS]
    measured = {
        role: (setting, few, measure(params, few))
        for role, (setting, params) in sensitivity_settings(**structural).items()
    }
    measured["alpha"] = (protocol_label(), seeds, at_protocol)
    return [
        Variant(role, setting, len(used), learned, figure, numbers)
        for role in ROLES
        for setting, used, (numbers, learned, figure) in [measured[role]]
    ]
