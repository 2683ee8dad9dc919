"""``paper-fig9``: learning the cyclic sequence of Figure 8, postures during learning as Figure 9.

Manipulator I learns ``cyclic-square`` (four buttons, counterclockwise) under the reproduction's
protocol (:func:`studies._protocol.protocol`: the paper's steepest descent at the learning rate
calibrated on ``line-a`` before any claim; the paper gives none). A network has *learned* when a
learning trial's every step lies within the task's tolerance (0.01, ours: the paper states none)
within :data:`CAP` trials. Measured per seed: that trial (the paper: trial 77, one run judged by
eye), the trials to the looser tolerances of :data:`TOLERANCES` (the curve of trials against
tolerance), whether the recall (the network running freely on its plan) satisfies the task, and
the smoothness of the recalled trajectory beside ``trajopt``'s optimum. The claim is one of
typical behaviour (:data:`~workbench.paper.reproduction.CLAIM_KINDS`): judged by the median over the
seeds that learned. Beside it, the sensitivity table (``alpha / 3``, ``3 alpha`` and momentum 0.9,
off-paper) on the first five seeds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import (
    QUICK_TRIALS,
    curves_data,
    data_curves,
    draw_error_bands,
    error_curve,
    learn,
    metric_columns,
    optimum,
    sensitivity,
    setting_params,
    shown_seed,
    trial_postures,
    trials_to_tolerance,
)
from studies._protocol import calibrate, protocol, sensitivity_settings
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

PAPER_TRIAL = 77
CAP = 1500
"""Most learning trials (the learner's default; ours, the paper gives no cap), no stop on a stall."""
TOLERANCES = (0.01, 0.02, 0.05)
"""Tolerances (workspace units) of the curve of trials against tolerance: the task's (the
reading's), twice and five times it."""
REIMPLEMENTATION = {
    "the issue's NumPy prototype": "118 [107, 140]",
    "ours, as the issue describes it (kappa 3)": "326 [271, 444]",
    "the learner with no decay, beta 1, the closing step and kappa 0.3": "76 [56, 139]",
}
"""Median [IQR] trials to tolerance at alpha 3 over seeds 0-19 beside ours, as
``benchmarks/fig9_reimplementation.py`` measured them on 2026-12-23
(``benchmarks/fig9_reimplementation.md``: an independent eq. 13 checked against the learner piece by
piece, and the learner with one component changed at a time); quoted, not re-run by the study."""


def _judge(numbers, median: float, tolerance: float = TOLERANCES[0]) -> str:
    """``supported`` if the median over the learned seeds of the trials to ``tolerance`` is at most
    ``median`` x 77, ``partly supported`` if at most twice that, ``not supported`` otherwise."""
    trials = numbers[f"median trials to {tolerance:g}"]
    if trials <= median * PAPER_TRIAL:
        return "supported"
    return "partly supported" if trials <= 2 * median * PAPER_TRIAL else "not supported"


def _stricter(numbers) -> str:
    return "supported" if numbers["max trials to 0.01"] <= 1.5 * PAPER_TRIAL else _judge(numbers, 1.0)


RULE = Rule(
    reading=Reading(
        f"on the seeds that learned (every step within the tolerance 0.01 on a learning trial, within the cap, {CAP} "
        "trials at full size): supported if the median trials to that tolerance is <= 77, partly supported if "
        "<= 2 x 77 = 154, otherwise not supported",
        lambda n: _judge(n, 1.0),
    ),
    stricter=Reading(
        "supported only if every learned seed reaches the tolerance 0.01 by 1.5 x 77 = 115.5 trials; otherwise "
        "the reading's verdict",
        _stricter,
    ),
    looser=Reading(
        "the reading at the tolerance 0.05 (the paper judges 'a solution' by eye, with no tolerance)",
        lambda n: _judge(n, 1.0, 0.05),
    ),
)


def _median(values: np.ndarray) -> float:
    """The median of the finite ``values``, NaN if none is."""
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else float("nan")


def _measured(task, solutions) -> tuple[dict[str, float], np.ndarray, np.ndarray]:
    """What the rule reads of one setting's solutions, on the seeds that learned (NaN where none
    did): the median trials to each of :data:`TOLERANCES` and the largest to the task's; and per
    seed whether it learned and its trials to each tolerance (seeds x tolerances)."""
    trials = np.array([[trials_to_tolerance(task, s, tol) for tol in TOLERANCES] for s in solutions], dtype=float)
    learned = np.isfinite(trials[:, 0])
    numbers = {f"median trials to {tol:g}": _median(trials[learned, k]) for k, tol in enumerate(TOLERANCES)}
    numbers["max trials to 0.01"] = float(trials[learned, 0].max()) if learned.any() else float("nan")
    return numbers, learned, trials


def _figure_text(numbers: dict[str, float]) -> str:
    median = numbers["median trials to 0.01"]
    return f"median {median:.0f} trials to 0.01" if np.isfinite(median) else "no seed reaches 0.01"


def panel_trials(solved_at: int) -> list[int]:
    """Four trials to draw, as Figure 9's panels: the first, two on the way, the solving one."""
    return sorted({1, max(1, solved_at // 4), max(1, solved_at // 2), solved_at})


def _setting(quick: bool) -> dict:
    """The study's settings of the simulation (beside the protocol's rule): the cap, no stop on a stall."""
    cap = QUICK_TRIALS if quick else CAP
    return {"trials": cap, "patience": cap}


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    setting = _setting(quick)
    best = optimum(task, quick)
    _, solutions, metrics = learn(task, seeds, quick, **protocol(**setting))
    numbers, learned, trials = _measured(task, solutions)

    curves = {}  # the error curves of each variant, by its (learning rate, momentum)

    def measure(overrides: dict, few: list[int]):
        solved = learn(task, few, quick, **overrides)[1]
        curves[overrides["learning_rate"], overrides["momentum"]] = [error_curve(task, s) for s in solved]
        numbers, learned, _ = _measured(task, solved)
        return numbers, float(learned.mean()), _figure_text(numbers)

    variants = sensitivity(measure, (numbers, float(learned.mean()), _figure_text(numbers)), seeds, **setting)
    rows = pd.DataFrame(
        {
            "seed": seeds,
            "learned": learned,
            **{f"trials_to_{tol:g}": trials[:, k] for k, tol in enumerate(TOLERANCES)},
            **metric_columns(metrics),
            "trials": [s.info["trials"] for s in solutions],
        }
    )
    share = Learned.of(
        f"every step within {task.tolerance:g} on a learning trial", learned, f"{setting['trials']} trials"
    )
    satisfied = rows.satisfied[learned]
    measures = [
        *(
            Measure.of(
                f"trials to tolerance {tol:g} (learned seeds)",
                trials[learned, k],
                paper=PAPER_TRIAL if k == 0 else None,
            )
            for k, tol in enumerate(TOLERANCES)
        ),
        Measure.share("satisfied in recall (learned seeds)", satisfied),
        Measure.of(
            "smoothness of the recall (articulatory units^2, learned seeds)",
            rows.smoothness[learned],
            optimum=best.metrics.smoothness,
        ),
    ]
    alpha = calibrate().alpha
    at = " / ".join(f"{numbers[f'median trials to {tol:g}']:.0f}" for tol in TOLERANCES)
    verdict = (
        f"{int(learned.sum())} of {len(seeds)} seeds learned within {setting['trials']} trials (the protocol: steepest "
        f"descent, alpha {alpha:g}). On them the median trials to the tolerance 0.01 is "
        f"{numbers['median trials to 0.01']:.0f} (paper: by trial {PAPER_TRIAL}, one run, no tolerance stated); to "
        f"0.01 / 0.02 / 0.05: {at}; {satisfied.mean():.0%} satisfied in recall; smoothness "
        f"{rows.smoothness[learned].median():.3f} against trajopt's optimum {best.metrics.smoothness:.3f}. "
        "Why slower than 77, from benchmarks/fig9_reimplementation.md (20 seeds, alpha 3; quoted, not re-run): "
        + "; ".join(f"{name}: {trials}" for name, trials in REIMPLEMENTATION.items())
        + ". The smoothness gain kappa (ours, 3) and the state units' decay (r 0.9, ours) explain most of the "
        "gap; they are kept, since choosing them to meet this claim would fit the protocol to its verdict."
    )
    headline = (
        f"{int(learned.sum())}/{len(seeds)} learned; median {numbers['median trials to 0.01']:.0f} trials to "
        f"0.01, {numbers['median trials to 0.05']:.0f} to 0.05 (paper {PAPER_TRIAL})"
    )
    settings = sensitivity_settings(**setting)
    params = setting_params(protocol(**setting), {label: o for label, o in settings.values()})
    data = _figure_data(task, solutions, trials[:, 0], seeds) | {
        "tolerances": np.array(TOLERANCES),
        "trials_by_tolerance": trials,
        "protocol": np.array(f"the protocol, alpha {alpha:g}"),
    }
    for role, (label, o) in settings.items():
        key = role.replace(" ", "_").replace("/", "over")
        data |= {f"{key}_label": np.array(label)} | curves_data(
            f"{key}_curves", curves[o["learning_rate"], o["momentum"]]
        )
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        params=params,
        learned=share,
        variants=variants,
        protocol=calibrate().record(),
    )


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


VARIANT_KEYS = ("alpha_over_3", "3_alpha", "off-paper")
"""The figure data's names of the sensitivity variants' curves (``<key>_curves``, ``<key>_label``)."""


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 9: one seed's postures on chosen learning trials (the protocol); the error against
    trial under the protocol (``curves``) beside the sensitivity variants; and the trials to each
    tolerance per seed (``trials_by_tolerance``, seeds x ``tolerances``)."""
    task = load_task("cyclic-square")
    chosen = data["trials"]
    figure = Figure(figsize=(3.3 * len(chosen), 3.6), layout="constrained")
    for ax, trial, x, error in zip(
        figure.subplots(1, len(chosen), squeeze=False).ravel(), chosen, data["postures"], data["errors"]
    ):
        draw_sequence(ax, task, task.sequences[0], x, f"trial {trial}: max error {error:.3f}")
    figure.suptitle(f"Figure 9: epochs in the learning of the sequence ({data['which']})", fontsize=10)
    paths = save_figure(figure, figures / "fig9_postures")
    figure = Figure(figsize=(8.8, 3.8), layout="constrained")
    ax = figure.subplots()
    bands = {str(data["protocol"]): data_curves(data, "curves")}
    bands |= {str(data[f"{key}_label"]): data_curves(data, f"{key}_curves") for key in VARIANT_KEYS}
    draw_error_bands(ax, bands, task.tolerance, mark=(PAPER_TRIAL, f"paper: solved by trial {PAPER_TRIAL}"))
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the curves, hiding none
    ax.set_title("cyclic-square: error during learning", fontsize=9)
    paths += save_figure(figure, figures / "fig9_error")
    figure = Figure(figsize=(5.0, 3.6), layout="constrained")
    ax = figure.subplots()
    tolerances, trials = data["tolerances"], data["trials_by_tolerance"]
    for seed_trials in trials:
        ax.plot(tolerances, seed_trials, color="0.7", lw=0.8, marker=".")
    medians = [np.median(t[np.isfinite(t)]) if np.isfinite(t).any() else np.nan for t in trials.T]
    reached = [int(np.isfinite(t).sum()) for t in trials.T]
    ax.plot(
        tolerances,
        medians,
        color="tab:blue",
        lw=2,
        marker="o",
        label=f"median over the seeds reaching it (of {len(trials)})",
    )
    for tol, median, count in zip(tolerances, medians, reached):
        ax.annotate(f"{count}/{len(trials)}", (tol, median), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.axhline(PAPER_TRIAL, color="crimson", ls="--", label=f"paper: trial {PAPER_TRIAL} (no tolerance stated)")
    ax.set_xscale("log")
    ax.set_xticks(tolerances, [f"{t:g}" for t in tolerances])
    ax.set_xticks([], minor=True)
    ax.set_xlabel("tolerance on every step's error (workspace units)")
    ax.set_ylabel("first learning trial within it")
    ax.set_title(f"cyclic-square: trials to tolerance ({data['protocol']}; grey: one seed)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return paths + save_figure(figure, figures / "fig9_tolerance")


STUDY = PaperStudy(
    name="paper-fig9",
    figure="Figs. 8-9",
    claim="As can be seen in the last panel, by trial 77 the system has found a solution for the "
    "sequential imitation problem.",
    short_claim="By trial 77 the network has solved the cyclic sequence.",
    measured="under the protocol, the seeds that learned and their trials to the tolerance 0.01 (and 0.02, 0.05), "
    "recall satisfied, smoothness beside trajopt; postures at chosen trials; the sensitivity to the learning rule",
    reproduce=reproduce,
    draw=draw,
    rule=RULE,
    kind="typical",
)
