"""``paper-fig11-12``: coarticulation. Two straight lines of buttons that share their middle
button, (0.3, 0), learned by one network (the sequences of ``line-a`` and ``line-b``).

Measured per seed: the articulatory distance ``|x_a - x_b|`` between the two postures at the
shared button, and whether both sequences are satisfied; the same with one network per line
(two independent networks, so their postures differ for reasons other than context too);
``trajopt``'s optimum of the two-sequence task (its lines are independent, each at one of many
local optima).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, optimum, shown_seed, with_sequences
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task
from workbench.task import Task

SHARED = np.array([0.3, 0.0])
DIFFERENT = 0.1
"""Articulatory distance (units of the [-1, 1] articulatory bounds) beyond which two postures
count as different: a tenth of the largest step the learned lines take is about this size."""


MAJORITY, SOME, MARGIN = 0.5, 0.2, 0.3
"""Shares of the seeds: a typical network (half), some networks, and the margin by which the
share with smoothness must exceed the share without it (kappa = 0) for the smoothness constraint
to be the cause."""


def _coarticulation(numbers) -> str:
    """The reading: supported if at least :data:`MAJORITY` of the seeds coarticulate and that share
    exceeds the one at kappa = 0 by :data:`MARGIN`; partly if at least :data:`SOME` do; not
    supported otherwise."""
    coarticulating = numbers["share coarticulating"]
    if coarticulating >= MAJORITY and coarticulating - numbers["share coarticulating, kappa = 0"] >= MARGIN:
        return "supported"
    return "partly supported" if coarticulating >= SOME else "not supported"


def _literal(numbers) -> str:
    """The stricter reading: nearly every seed coarticulates and without smoothness the postures
    at the shared button are the same."""
    if numbers["share coarticulating"] >= 0.8 and numbers["median distance, kappa = 0"] <= DIFFERENT:
        return "supported"
    return "partly supported" if numbers["share coarticulating"] >= MAJORITY else "not supported"


def _different(numbers) -> str:
    """The looser reading: the postures differ, whatever the cause."""
    different = numbers["share different"]
    return "supported" if different >= MAJORITY else "partly supported" if different >= SOME else "not supported"


RULE = Rule(
    reading=Reading(
        "A seed coarticulates if its network satisfies both lines (learning runs to the stop condition or 6000 "
        "trials), its postures at the shared button are more than 0.1 apart, and each line's own posture fits its "
        "neighbours better than the other line's: swapping it in raises the line's smoothness cost over the two "
        "steps adjacent to the shared button, for both lines. Supported if at least half of the seeds coarticulate "
        "and that share is at least 0.3 above the share with kappa = 0 (lambda_gain = 0, no smoothness term): "
        "the smoothness constraint makes the difference; partly supported if at least 0.2 of the seeds coarticulate "
        "or half do without the margin over kappa = 0; not supported otherwise. On the paper's setting (PAPER: "
        "steepest descent, per-pass updates).",
        _coarticulation),
    stricter=Reading(
        "'Because of' as a counterfactual: at least 0.8 of the seeds coarticulate and with kappa = 0 the postures "
        "at the shared button are the same (median distance over the seeds satisfying both at most 0.1); partly "
        "supported if at least half coarticulate",
        _literal),
    looser=Reading(
        "The solutions are different, whatever the cause: at least half of the seeds satisfy both lines with "
        "postures more than 0.1 apart at the shared button (0.2 of them: partly supported)",
        _different),
)
"""Written from the paper's words before the runs of issue 16: "because of the smoothness
constraint, the inverse kinematic solutions found by the network are different in the two
figures"."""


def lines_task() -> Task:
    """One task holding both lines, so one network learns both (interspersed trials)."""
    return with_sequences(load_task("line-a"), "line-a+line-b", load_task("line-b"))


def shared_steps(task: Task) -> list[int]:
    """Per sequence, the index of the step whose target is the shared button."""
    return [next(i for i, step in enumerate(s.steps) if np.allclose(step.target, SHARED)) for s in task.sequences]


def shared_distance(task: Task, xs: list[np.ndarray]) -> float:
    """``|x_a - x_b|`` at the shared button."""
    (i, j), (a, b) = shared_steps(task), xs
    return float(np.linalg.norm(np.asarray(a)[i] - np.asarray(b)[j]))


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = lines_task()
    _, solutions, metrics = learn(task, seeds, quick)
    best = optimum(task, quick)
    distances = np.array([shared_distance(task, s.x) for s in solutions])
    satisfied = [m.satisfied for m in metrics]
    trajopt_distance = shared_distance(task, best.solution.x)
    _, alone_a, metrics_a = learn(load_task("line-a"), seeds, quick)
    _, alone_b, metrics_b = learn(load_task("line-b"), seeds, quick)
    alone = np.array([shared_distance(task, [a.x[0], b.x[0]]) for a, b in zip(alone_a, alone_b)])
    rows = pd.DataFrame({"seed": seeds, "shared_distance": distances, "satisfied": satisfied,
                         "separate_networks_distance": alone,
                         "separate_satisfied": [a.satisfied and b.satisfied for a, b in zip(metrics_a, metrics_b)],
                         "max_error": [m.max_error for m in metrics], "smoothness": [m.smoothness for m in metrics]})
    measures = [
        Measure.of("articulatory distance between the postures at (0.3, 0), seeds satisfying both",
                   np.where(satisfied, distances, np.nan), optimum=trajopt_distance),
        Measure.share("both lines satisfied", satisfied),
        Measure.of("the same distance with one network per line", alone),
        Measure.of("smoothness of the recall", [m.smoothness for m in metrics], optimum=best.metrics.smoothness),
    ]
    both = distances[np.array(satisfied, dtype=bool)]
    supported = bool(len(both) >= 0.8 * len(seeds) and np.median(both) > DIFFERENT)
    verdict = (f"On the {len(both)} of {len(seeds)} seeds that satisfy both lines the postures at the shared "
               f"button differ by {np.median(both) if len(both) else np.nan:.3f} (median; more than "
               f"{DIFFERENT} counts as different); with one network per line {np.median(alone):.3f}; trajopt's "
               f"optimum: {trajopt_distance:.3f}.")
    if len(both):
        shown, which = shown_seed(measures[0].values, seeds, "the distance over the seeds satisfying both")
    else:
        shown, which = shown_seed(distances, seeds, "the distance over all seeds (none satisfies both)")
    headline = (f"postures at the shared button {np.median(both) if len(both) else np.nan:.3f} apart (median, "
                f"{len(both)}/{len(seeds)} satisfied); separate networks {np.median(alone):.3f}; trajopt "
                f"{trajopt_distance:.3f}")
    data = {"which": np.array(which), "distance": np.array(distances[shown]),
            "trajopt_distance": np.array(trajopt_distance),
            **{f"learner_{k}": np.asarray(x) for k, x in enumerate(solutions[shown].x)},
            **{f"trajopt_{k}": np.asarray(x) for k, x in enumerate(best.solution.x)}}
    return Finding(measures, verdict, headline, rows, data, supported=supported)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figures 11 and 12: each line's recalled postures (``learner_k``, steps x dof, of the seed
    ``which`` names, the median distance ``|x_a - x_b|``) beside trajopt's (``trajopt_k``), the
    postures at the shared button in red."""
    task = lines_task()
    figure = Figure(figsize=(13, 3.8), layout="constrained")
    axes = figure.subplots(1, 4).ravel()
    for k, (sequence, steps) in enumerate(zip(task.sequences, shared_steps(task))):
        learned, best = data[f"learner_{k}"], data[f"trajopt_{k}"]
        draw_sequence(axes[k], task, sequence, learned, f"learner, {sequence.name}")
        draw_sequence(axes[2 + k], task, sequence, best, f"trajopt, {sequence.name}")
        for ax, x in ((axes[k], learned), (axes[2 + k], best)):
            for line in task.plant.link_points(x[steps]):
                ax.plot(line[:, 0], line[:, 1], "-", color="crimson", lw=2.4, alpha=0.8)
    figure.suptitle(f"Figures 11-12: the shared button (0.3, 0), in red, reached with postures {data['distance']:.3f} "
                    f"apart (learner; {data['which']}) and {data['trajopt_distance']:.3f} (trajopt)", fontsize=10)
    return save_figure(figure, figures / "fig11_12_lines")


STUDY = PaperStudy(
    name="paper-fig11-12",
    figure="Figs. 11-12",
    claim="the button at the medial position is at the same position in Cartesian space. However, "
          "because of the smoothness constraint, the inverse kinematic solutions found by the network "
          "are different in the two figures. This is an example of coarticulation",
    short_claim="One button in two contexts: smoothness gives different postures, coarticulation.",
    measured="articulatory distance between the two postures at the shared button; both lines satisfied",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "one network per line (two independent networks)",
    ),
)
