"""``paper-fig9``: learning the cyclic sequence of Figure 8, postures during learning as Figure 9.

Manipulator I learns ``cyclic-square`` (four buttons, counterclockwise) with the paper's rule.
Measured per seed: the learning trial at which every step's error first lies within the task's
tolerance (the paper: trial 77), whether the recall (the network running freely on its plan)
satisfies the task, and the smoothness of the recalled trajectory beside ``trajopt``'s optimum.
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
    optimum,
    shown_seed,
    trial_postures,
    trials_to_tolerance,
)
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy
from workbench.standard_tasks import load_task

PAPER_TRIAL = 77


def panel_trials(solved_at: int) -> list[int]:
    """Four trials to draw, as Figure 9's panels: the first, two on the way, the solving one."""
    return sorted({1, max(1, solved_at // 4), max(1, solved_at // 2), solved_at})


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    _, solutions, metrics = learn(task, seeds, quick)
    best = optimum(task, quick)
    trials = np.array([trials_to_tolerance(task, s) for s in solutions], dtype=float)
    rows = pd.DataFrame({
        "seed": seeds, "trials_to_tolerance": trials,
        "satisfied": [m.satisfied for m in metrics], "max_error": [m.max_error for m in metrics],
        "smoothness": [m.smoothness for m in metrics], "trials": [s.info["trials"] for s in solutions],
    })
    measures = [
        Measure.of("trials to tolerance", trials, paper=PAPER_TRIAL),
        Measure.share("satisfied in recall", [m.satisfied for m in metrics]),
        Measure.of("smoothness of the recall (articulatory units^2)", [m.smoothness for m in metrics],
                   optimum=best.metrics.smoothness),
    ]
    median = float(np.nanmedian(trials)) if np.isfinite(trials).any() else np.nan
    share = float(np.mean([m.satisfied for m in metrics]))
    supported = bool(np.isfinite(median) and median <= 2 * PAPER_TRIAL and share >= 0.8)
    verdict = (f"Median {median:.0f} trials to tolerance (paper: by trial {PAPER_TRIAL}); "
               f"{share:.0%} of seeds satisfied in recall; smoothness {np.median(rows.smoothness):.3f} "
               f"against trajopt's optimum {best.metrics.smoothness:.3f}.")
    headline = (f"{median:.0f} trials to tolerance (median; paper {PAPER_TRIAL}); {share:.0%} satisfied; "
                f"smoothness {np.median(rows.smoothness):.3f}, trajopt {best.metrics.smoothness:.3f}")
    return Finding(measures, verdict, headline, rows, _figure_data(task, solutions, trials, seeds), supported=supported)


def _figure_data(task, solutions, trials, seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figure 9 draws: the postures (``postures``, panels x steps x dof) on the chosen
    ``trials`` of the seed whose trials to tolerance are the median (``which``), the largest step
    error on those trials (``errors``), and every seed's error curve (``curves``)."""
    k, which = shown_seed(trials, seeds, "trials to tolerance")
    shown = solutions[k]
    solved_at = int(trials[k]) if np.isfinite(trials[k]) else shown.info["trials"]
    recorded, curve = trial_postures(shown), error_curve(task, shown)
    chosen = panel_trials(solved_at)
    return {"which": np.array(which), "trials": np.array(chosen), "postures": np.array([recorded[t] for t in chosen]),
            "errors": np.array([curve[t - 1] for t in chosen]),
            **curves_data("curves", [error_curve(task, s) for s in solutions])}


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 9: one seed's postures on chosen learning trials; and the error against trial."""
    task = load_task("cyclic-square")
    chosen = data["trials"]
    figure = Figure(figsize=(3.3 * len(chosen), 3.6), layout="constrained")
    for ax, trial, x, error in zip(figure.subplots(1, len(chosen), squeeze=False).ravel(), chosen, data["postures"],
                                   data["errors"]):
        draw_sequence(ax, task, task.sequences[0], x, f"trial {trial}: max error {error:.3f}")
    figure.suptitle(f"Figure 9: epochs in the learning of the sequence ({data['which']})", fontsize=10)
    paths = save_figure(figure, figures / "fig9_postures")
    figure = Figure(figsize=(5.5, 3.6), layout="constrained")
    ax = figure.subplots()
    draw_error_bands(ax, {"cyclic-square": data_curves(data, "curves")}, task.tolerance,
                     mark=(PAPER_TRIAL, f"paper: solved by trial {PAPER_TRIAL}"))
    ax.set_title("cyclic-square: error during learning", fontsize=9)
    return paths + save_figure(figure, figures / "fig9_error")


STUDY = PaperStudy(
    name="paper-fig9",
    figure="Figs. 8-9",
    claim="As can be seen in the last panel, by trial 77 the system has found a solution for the "
          "sequential imitation problem.",
    short_claim="By trial 77 the network has solved the cyclic sequence.",
    measured="trials to tolerance, recall satisfied, smoothness beside trajopt; postures at chosen trials",
    reproduce=reproduce,
    draw=draw,
)
