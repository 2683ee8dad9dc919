"""``paper-fig9``: learning the cyclic sequence of Figure 8, postures during learning as Figure 9.

Manipulator I learns ``cyclic-square`` (four buttons, counterclockwise) with the paper's rule:
:data:`~methods.sequential_network.params.PAPER` (steepest descent, eq. 4), with our learning
rate ``alpha = 1`` (the paper gives none). Measured per seed: the learning trial at which every
step's error first lies within the task's tolerance (the paper: trial 77), whether the recall
(the network running freely on its plan) satisfies the task, and the smoothness of the recalled
trajectory beside ``trajopt``'s optimum. Beside it (the ablations): steepest descent at
``alpha = 3`` and ``10``, and the learner's defaults (momentum 0.9, ours).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import (
    curves_data,
    data_curves,
    draw_error_bands,
    error_curve,
    learn,
    learner,
    metric_columns,
    optimum,
    setting_params,
    shown_seed,
    trial_postures,
    trials_to_tolerance,
)
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

PAPER_TRIAL = 77
SATISFIED = 0.8
"""The share of seeds whose recall must satisfy the task."""

SETTINGS: dict[str, dict] = {
    "paper's rule, alpha 1": dict(PAPER),
    "paper's rule, alpha 3": dict(PAPER, learning_rate=3.0),
    "paper's rule, alpha 10": dict(PAPER, learning_rate=10.0),
    "defaults (momentum 0.9)": {},
}
"""The settings run, by name: the first is the reading's (the paper's rule with our alpha = 1),
the others its ablations (alpha is not the paper's; momentum is not the paper's)."""
READING = next(iter(SETTINGS))


def _by_77(numbers, median: float, q3: float, share: float = SATISFIED) -> bool:
    """Whether a setting solves the sequence by trial 77: median trials to tolerance within
    ``median`` x 77, 75th percentile within ``q3`` x 77, and at least ``share`` of the seeds
    satisfied in recall."""
    return (
        numbers["median trials"] <= median * PAPER_TRIAL
        and numbers["q3 trials"] <= q3 * PAPER_TRIAL
        and numbers["share satisfied"] >= share
    )


def _reading(numbers) -> str:
    if _by_77(numbers, 1.0, 1.5):
        return "supported"
    return "partly supported" if _by_77(numbers, 2.0, np.inf) else "not supported"


def _stricter(numbers) -> str:
    return (
        "supported"
        if _by_77(numbers, 1.0, 1.0, share=1.0) and numbers["max trials"] <= 1.5 * PAPER_TRIAL
        else "not supported"
    )


def _looser(numbers) -> str:
    """The reading's verdict on the best of the settings run (any unstated alpha, or momentum)."""
    verdicts = [
        _reading({k[len(f"{name}: ") :]: v for k, v in numbers.items() if k.startswith(f"{name}: ")})
        for name in SETTINGS
    ]
    return min(verdicts, key=("supported", "partly supported", "not supported").index)


RULE = Rule(
    reading=Reading(
        "under the paper's rule (steepest descent) at alpha = 1: supported if the median trials to tolerance "
        f"over seeds is <= 77 and the 75th percentile <= 1.5 x 77 = 115.5, with >= {SATISFIED:.0%} of seeds "
        "satisfied in recall; partly supported if the median is <= 2 x 77 = 154 with as many satisfied; "
        "otherwise not supported",
        _reading,
    ),
    stricter=Reading("every seed satisfied, median <= 77 and every seed's trials to tolerance <= 115.5", _stricter),
    looser=Reading(
        "the reading applied to the best of the settings run (steepest descent at alpha = 1, 3 or 10, "
        "or the defaults' momentum 0.9): the paper's alpha is not stated",
        _looser,
    ),
)


def panel_trials(solved_at: int) -> list[int]:
    """Four trials to draw, as Figure 9's panels: the first, two on the way, the solving one."""
    return sorted({1, max(1, solved_at // 4), max(1, solved_at // 2), solved_at})


def _run(task, seeds: list[int], quick: bool, overrides: dict) -> tuple[list, np.ndarray, pd.DataFrame]:
    """Learn ``task`` with ``overrides``, one network per seed: the solutions, the trials to
    tolerance and the per-seed table."""
    _, solutions, metrics = learn(task, seeds, quick, **overrides)
    trials = np.array([trials_to_tolerance(task, s) for s in solutions], dtype=float)
    rows = pd.DataFrame(
        {
            "seed": seeds,
            "trials_to_tolerance": trials,
            **metric_columns(metrics),
            "trials": [s.info["trials"] for s in solutions],
        }
    )
    return solutions, trials, rows


def _never(value: float, trials: np.ndarray) -> float:
    """``value``, a percentile of ``trials``, or inf where it lies beyond every finite one."""
    finite = trials[np.isfinite(trials)]
    return float(value) if finite.size and value <= finite.max() else np.inf


def _numbers(rows: pd.DataFrame) -> dict[str, float]:
    """What the rule reads of one setting: the median, 75th percentile and largest trials to
    tolerance over seeds (a seed that never reaches tolerance counts as infinitely many) and
    the share satisfied in recall."""
    trials = rows.trials_to_tolerance.fillna(np.inf).to_numpy()
    never = np.finfo(float).max  # np.percentile would subtract inf from inf
    median, q3 = np.percentile(np.minimum(trials, never), [50, 75])
    return {
        "median trials": _never(median, trials),
        "q3 trials": _never(q3, trials),
        "max trials": float(trials.max()),
        "share satisfied": float(rows.satisfied.mean()),
    }


def _trials_text(median: float) -> str:
    """A median trial count in words: ``never`` where most seeds do not reach tolerance."""
    return f"{median:.0f}" if np.isfinite(median) else "never (most seeds do not reach tolerance)"


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    best = optimum(task, quick)
    runs = {name: _run(task, seeds, quick, overrides) for name, overrides in SETTINGS.items()}
    solutions, trials, rows = runs[READING]
    numbers = _numbers(rows) | {
        f"{name}: {key}": value for name, (_, _, r) in runs.items() for key, value in _numbers(r).items()
    }
    ablations = pd.DataFrame(
        [
            {
                "setting": name,
                "alpha": learner(quick, **SETTINGS[name]).params.learning_rate,
                "momentum": learner(quick, **SETTINGS[name]).params.momentum,
                "median_trials_to_tolerance": numbers[f"{name}: median trials"],
                "q3_trials_to_tolerance": numbers[f"{name}: q3 trials"],
                "seeds_reaching_tolerance": int(np.isfinite(t).sum()),
                "share_satisfied": float(r.satisfied.mean()),
                "median_smoothness": float(r.smoothness.median()),
                "verdict_of_the_reading": _reading(_numbers(r)),
            }
            for name, (_, t, r) in runs.items()
        ]
    )
    measures = [
        Measure.of("trials to tolerance", trials, paper=PAPER_TRIAL),
        Measure.share("satisfied in recall", rows.satisfied),
        Measure.of("smoothness of the recall (articulatory units^2)", rows.smoothness, optimum=best.metrics.smoothness),
    ]
    median, q3, share = numbers["median trials"], numbers["q3 trials"], numbers["share satisfied"]
    alpha3, alpha10, defaults = (_trials_text(numbers[f"{name}: median trials"]) for name in list(SETTINGS)[1:])
    verdict = (
        f"Under the paper's rule (steepest descent, alpha 1): median {median:.0f} trials to tolerance, 75th "
        f"percentile {q3:.0f} (paper: by trial {PAPER_TRIAL}); {share:.0%} of seeds satisfied in recall; "
        f"smoothness {rows.smoothness.median():.3f} against trajopt's optimum {best.metrics.smoothness:.3f}. "
        f"Steepest descent at alpha 3 and 10: medians {alpha3} and {alpha10}; the defaults' momentum 0.9 "
        f"(ours): {defaults}."
    )
    headline = (
        f"paper's rule: {median:.0f} trials to tolerance (median; paper {PAPER_TRIAL}), {share:.0%} satisfied; "
        f"momentum 0.9: {defaults}"
    )
    params = setting_params(SETTINGS[READING], {name: o for name, o in SETTINGS.items() if name != READING})
    data = _figure_data(task, solutions, trials, seeds) | curves_data(
        "defaults_curves", [error_curve(task, s) for s in runs["defaults (momentum 0.9)"][0]]
    )
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


def _figure_data(task, solutions, trials, seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figure 9 draws: the postures (``postures``, panels x steps x dof) on the chosen
    ``trials`` of the seed whose trials to tolerance are the median (``which``), the largest step
    error on those trials (``errors``), and every seed's error curve (``curves``)."""
    k, which = shown_seed(trials, seeds, "trials to tolerance")
    shown = solutions[k]
    solved_at = int(trials[k]) if np.isfinite(trials[k]) else shown.info["trials"]
    recorded, curve = trial_postures(shown), error_curve(task, shown)
    chosen = panel_trials(solved_at)
    return {
        "which": np.array(which),
        "trials": np.array(chosen),
        "postures": np.array([recorded[t] for t in chosen]),
        "errors": np.array([curve[t - 1] for t in chosen]),
        **curves_data("curves", [error_curve(task, s) for s in solutions]),
    }


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 9: one seed's postures on chosen learning trials (the paper's rule); and the error
    against trial, the paper's rule (``curves``) beside the defaults (``defaults_curves``)."""
    task = load_task("cyclic-square")
    chosen = data["trials"]
    figure = Figure(figsize=(3.3 * len(chosen), 3.6), layout="constrained")
    for ax, trial, x, error in zip(
        figure.subplots(1, len(chosen), squeeze=False).ravel(), chosen, data["postures"], data["errors"]
    ):
        draw_sequence(ax, task, task.sequences[0], x, f"trial {trial}: max error {error:.3f}")
    figure.suptitle(f"Figure 9: epochs in the learning of the sequence ({data['which']})", fontsize=10)
    paths = save_figure(figure, figures / "fig9_postures")
    figure = Figure(figsize=(5.5, 3.6), layout="constrained")
    ax = figure.subplots()
    draw_error_bands(
        ax,
        {
            "paper's rule (steepest descent, alpha 1)": data_curves(data, "curves"),
            "defaults (momentum 0.9, ours)": data_curves(data, "defaults_curves"),
        },
        task.tolerance,
        mark=(PAPER_TRIAL, f"paper: solved by trial {PAPER_TRIAL}"),
    )
    ax.set_title("cyclic-square: error during learning", fontsize=9)
    return paths + save_figure(figure, figures / "fig9_error")


STUDY = PaperStudy(
    name="paper-fig9",
    figure="Figs. 8-9",
    claim="As can be seen in the last panel, by trial 77 the system has found a solution for the "
    "sequential imitation problem.",
    short_claim="By trial 77 the network has solved the cyclic sequence.",
    measured="trials to tolerance under the paper's rule, recall satisfied, smoothness beside trajopt; postures at "
    "chosen trials; other learning rates and momentum beside it",
    reproduce=reproduce,
    draw=draw,
    ablations=tuple(name for name in SETTINGS if name != READING),
    rule=RULE,
)
