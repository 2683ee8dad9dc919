"""``paper-fig10``: generalisation. After learning ``cyclic-square``, the same network learns
``shifted-square`` (every button moved down by 0.2), a new sequence with its own plan vector.

Measured per seed: the largest step error after 5 learning trials on the shifted sequence (the
paper: "nearly found a solution"), and the trials to tolerance, both after ``cyclic-square`` and
from scratch (a fresh network of the same seed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import (
    curves_data,
    data_curves,
    draw_error_bands,
    error_curve,
    learn,
    learner,
    optimum,
    shown_seed,
    trial_postures,
    trials_to_tolerance,
)
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

AFTER = 5
NEARLY, FOUND, LOOSELY = 3.0, 1.0, 10.0
"""'Nearly found a solution': the median over seeds of the largest step error on trial
:data:`AFTER` within this many times the task's tolerance (0.01): our reading, the stricter one
(found, within the tolerance itself) and the looser one."""
SHIFTS = (0.05, 0.1, 0.2)
"""How far every button moves down (workspace units): the paper does not say; 0.2 is
``shifted-square``."""
TOLERANCE = load_task("shifted-square").tolerance
PAIRED = 0.8
"""The stricter reading of 'learning time decreases': the share of seeds learning the shifted
sequence in fewer trials after the first than from scratch."""


def _faster(numbers, shift: float, paired: bool = False) -> bool:
    """At ``shift``: learning time decreases, the median trials to tolerance after the first
    sequence below the one from scratch (with ``paired``: fewer trials in :data:`PAIRED` of the seeds)."""
    if paired:
        return numbers[f"share faster after the first, shift {shift:g}"] >= PAIRED
    return (numbers[f"median trials to tolerance after the first, shift {shift:g}"]
            < numbers[f"median trials to tolerance from scratch, shift {shift:g}"])


def _holds(numbers, shift: float, nearly: float, paired: bool = False) -> bool:
    """At ``shift``: learning time decreases (:func:`_faster`) and the median error on trial 5
    after the first sequence is within ``nearly`` times the tolerance."""
    error = numbers[f"median error on trial {AFTER} after the first, shift {shift:g}"]
    return _faster(numbers, shift, paired) and error <= nearly * TOLERANCE


def _reading(numbers) -> str:
    """Supported if both hold at every shift; partly if both hold at one, or learning time
    decreases at every shift; not supported otherwise."""
    if all(_holds(numbers, s, NEARLY) for s in SHIFTS):
        return "supported"
    both, faster = any(_holds(numbers, s, NEARLY) for s in SHIFTS), all(_faster(numbers, s) for s in SHIFTS)
    return "partly supported" if both or faster else "not supported"


def _stricter(numbers) -> str:
    """Found (within the tolerance) and faster in most seeds at every shift; partly if our reading supports it."""
    if all(_holds(numbers, s, FOUND, paired=True) for s in SHIFTS):
        return "supported"
    return "partly supported" if _reading(numbers) == "supported" else "not supported"


def _looser(numbers) -> str:
    """Both at some shift with 'nearly' as 10 x the tolerance; partly if learning time decreases at some shift."""
    if any(_holds(numbers, s, LOOSELY) for s in SHIFTS):
        return "supported"
    return "partly supported" if any(_faster(numbers, s) for s in SHIFTS) else "not supported"


RULE = Rule(
    reading=Reading(
        "At each shift of the buttons (0.05, 0.1 and 0.2 down: the paper gives no amount), after the network has "
        "learned cyclic-square: learning time decreases (median trials to tolerance below a fresh network's of the "
        "same seed) and after 5 trials the system has nearly found a solution (median over seeds of the largest "
        "step error on trial 5 within 3 x the tolerance, 0.03). Supported if both hold at every shift; partly "
        "supported if both hold at one shift, or learning time decreases at every shift; not supported otherwise. "
        "On the paper's setting (PAPER: steepest descent, momentum 0).",
        _reading),
    stricter=Reading(
        "at every shift the system has found a solution on trial 5 (median error within the tolerance, 0.01) and "
        "at least 0.8 of the seeds learn in fewer trials than from scratch; partly supported if our reading supports",
        _stricter),
    looser=Reading(
        "at some shift learning time decreases and the median error on trial 5 is within 10 x the tolerance (0.1); "
        "partly supported if learning time decreases at some shift",
        _looser),
)
"""Written from the paper's words before the runs of issue 16: "learning time for the second
sequence should decrease ... After only 5 learning trials on the second sequence, the system has
nearly found a solution"."""


def error_after(task, solution, trial: int) -> float:
    """The learning error after ``trial`` trials (the last one if learning stopped earlier)."""
    curve = error_curve(task, solution)
    return float(curve[min(trial, len(curve)) - 1])


def reproduce(seeds: list[int], quick: bool) -> Finding:
    first, shifted = load_task("cyclic-square"), load_task("shifted-square")
    method = learner(quick, warm_start=True)
    learn(first, seeds, quick, method)
    _, warm, warm_metrics = learn(shifted, seeds, quick, method)
    _, cold, cold_metrics = learn(shifted, seeds, quick)
    best = optimum(shifted, quick)
    rows = pd.DataFrame({
        "seed": seeds,
        "error_after_5_warm": [error_after(shifted, s, AFTER) for s in warm],
        "error_after_5_scratch": [error_after(shifted, s, AFTER) for s in cold],
        "trials_to_tolerance_warm": [trials_to_tolerance(shifted, s) for s in warm],
        "trials_to_tolerance_scratch": [trials_to_tolerance(shifted, s) for s in cold],
        "satisfied_warm": [m.satisfied for m in warm_metrics],
        "satisfied_scratch": [m.satisfied for m in cold_metrics],
        "smoothness_warm": [m.smoothness for m in warm_metrics],
    })
    measures = [
        Measure.of(f"error after {AFTER} trials, after cyclic-square", rows.error_after_5_warm),
        Measure.of(f"error after {AFTER} trials, from scratch", rows.error_after_5_scratch),
        Measure.of("trials to tolerance, after cyclic-square", rows.trials_to_tolerance_warm),
        Measure.of("trials to tolerance, from scratch", rows.trials_to_tolerance_scratch),
        Measure.share("satisfied in recall, after cyclic-square", rows.satisfied_warm),
        Measure.of("smoothness, after cyclic-square", rows.smoothness_warm, optimum=best.metrics.smoothness),
    ]
    warm5, cold5 = np.median(rows.error_after_5_warm), np.median(rows.error_after_5_scratch)
    warm_t, cold_t = np.nanmedian(rows.trials_to_tolerance_warm), np.nanmedian(rows.trials_to_tolerance_scratch)
    nearly = NEARLY * shifted.tolerance
    supported = bool(warm5 <= nearly and warm_t < cold_t)
    verdict = (f"Learning time decreases ({warm_t:.0f} trials to tolerance after cyclic-square against {cold_t:.0f} "
               f"from scratch, medians), and after {AFTER} trials the error is {warm5:.3f} against {cold5:.3f} from "
               f"scratch; {'within' if warm5 <= nearly else 'not within'} {NEARLY:g} times the tolerance "
               f"({nearly:g}), our reading of 'nearly found a solution'.")
    k, which = shown_seed(rows.error_after_5_warm, seeds, f"the error after {AFTER} trials after cyclic-square")
    headline = (f"error after {AFTER} trials {warm5:.3f} (scratch {cold5:.3f}; 'nearly': {nearly:g}); "
                f"{warm_t:.0f} trials to tolerance (scratch {cold_t:.0f})")
    return Finding(measures, verdict, headline, rows, _figure_data(shifted, warm, cold, k, which), supported=supported)


def _figure_data(task, warm, cold, k: int, which: str) -> dict[str, np.ndarray]:
    """What Figure 10 draws: seed ``k``'s postures (``which`` names it) on trial 5 of the shifted
    sequence (or its last trial if it stopped earlier) after cyclic-square (``warm_*``) and from
    scratch (``scratch_*``), the trial and its error; every seed's error curves for both."""
    data = {"which": np.array(which), **curves_data("warm_curves", [error_curve(task, s) for s in warm]),
            **curves_data("scratch_curves", [error_curve(task, s) for s in cold])}
    for name, solution in (("warm", warm[k]), ("scratch", cold[k])):
        recorded = trial_postures(solution)
        trial = min(AFTER, max(recorded))
        data |= {f"{name}_trial": np.array(trial), f"{name}_postures": recorded[trial],
                 f"{name}_error": np.array(error_after(task, solution, trial))}
    return data


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 10: one seed's postures on trial 5 of the shifted sequence, after cyclic-square and
    from scratch; and the error against trial for both."""
    task = load_task("shifted-square")
    figure = Figure(figsize=(11, 3.8), layout="constrained")
    axes = figure.subplots(1, 3)
    for ax, name, label in ((axes[0], "warm", "after cyclic-square"), (axes[1], "scratch", "from scratch")):
        draw_sequence(ax, task, task.sequences[0], data[f"{name}_postures"],
                      f"{label}: trial {data[f'{name}_trial']}, error {data[f'{name}_error']:.3f}")
    ax = axes[2]
    draw_error_bands(ax, {"after cyclic-square": data_curves(data, "warm_curves"),
                          "from scratch": data_curves(data, "scratch_curves")},
                     task.tolerance, "learning trial on shifted-square", (AFTER, f"trial {AFTER}"))
    figure.suptitle(f"Figure 10: learning a shifted sequence ({data['which']})", fontsize=10)
    return save_figure(figure, figures / "fig10_shifted")


STUDY = PaperStudy(
    name="paper-fig10",
    figure="Fig. 10",
    claim="It was expected that the previous learning should generalize, so that learning time for the "
          "second sequence should decrease ... After only 5 learning trials on the second sequence, the "
          "system has nearly found a solution.",
    short_claim="Earlier learning generalises: after 5 trials a shifted sequence is nearly solved.",
    measured="error after 5 trials and trials to tolerance on shifted-square, after cyclic-square and from scratch",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "from scratch: a fresh network of the same seed learns shifted-square alone",
    ),
)
