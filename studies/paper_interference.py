"""``paper-interference``: interspersed against blocked presentation of two sequences.

The two sequences are ``cyclic-square`` (A) and ``shifted-square`` (B, the same square moved
down by 0.2): the pair of the paper's "Generalization and Interference" section, similar enough
for learning one to generalise to the other and different enough (every button moved by 0.2,
twenty tolerances) for it to interfere. (``line-a``/``line-b`` share a button and so test
coarticulation rather than interference.)

- *Interspersed*: one network per seed learns a task holding both sequences (trial ``t`` runs
  sequence ``t mod 2``) until both are within tolerance.
- *Blocked*: the same networks (same seeds) learn A alone, then go on learning B alone
  (``warm_start``); A is then recalled again on its plan (``method.recall``) and evaluated:
  forgetting.

Both under the paper's rule (:data:`~methods.sequential_network.params.PAPER`: steepest descent,
the interspersed weights changed after each pass through both sequences); the defaults (momentum
0.9, per-trial updates, ours) beside it (ablation).

Measured per seed: trials to tolerance (interspersed: until both are within tolerance; blocked:
A's trials plus B's, counted only if both recalls are satisfied at the end, else NaN), the trials
spent, and each sequence's recall error at the end of each scheme.
"""

from __future__ import annotations

import warnings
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
    setting_params,
    trials_to_tolerance,
    with_sequences,
)
from workbench.figures import save_figure
from workbench.method import Solution
from workbench.metrics import evaluate
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

SETTINGS: dict[str, dict] = {"paper's rule": dict(PAPER), "paper's rule, twice the trials": dict(PAPER), "defaults": {}}
"""The learners run, by their overrides: the first is the reading's; the second may learn for
twice its trials (:func:`_overrides`)."""


READING, TWICE = "paper's rule", "paper's rule, twice the trials"


def _overrides(name: str, quick: bool) -> dict:
    """The overrides of setting ``name``, with twice the reading's trials for the one named so."""
    overrides = SETTINGS[name]
    if name == TWICE:
        trials = learner(quick, **SETTINGS[READING]).params.trials
        overrides = dict(overrides, trials=2 * trials)
    return overrides


def _reading(numbers) -> str:
    mixed, blocked = numbers["interspersed: share keeping both"], numbers["blocked: share keeping both"]
    if mixed >= 0.8 and mixed - blocked >= 0.5:
        return "supported"
    return "partly supported" if mixed > blocked else "not supported"


def _stricter(numbers) -> str:
    every = numbers["interspersed: share keeping both"] == 1.0 and numbers["blocked: share keeping both"] == 0.0
    forgets = numbers["blocked: median error of A after B"] >= 10 * numbers["tolerance"]
    return "supported" if every and forgets else "not supported"


def _looser(numbers) -> str:
    mixed, blocked = numbers["interspersed: share keeping both"], numbers["blocked: share keeping both"]
    fewer = numbers["interspersed: median trials"] < numbers["blocked: median trials A + B"]
    return "supported" if mixed > blocked or (mixed == blocked and fewer) else "not supported"


RULE = Rule(
    reading=Reading(
        "under the paper's rule: supported if after interspersed learning >= 80% of the seeds perform both "
        "sequences (both satisfied in recall) and after blocked learning (A, then B) the share performing both "
        "is at least 50 percentage points lower; partly supported if it is lower by less; not supported if "
        "blocked keeps both as often as interspersed",
        _reading,
    ),
    stricter=Reading(
        "every seed keeps both after interspersed learning, none after blocked, and A's recall error "
        "after B is >= 10 x the tolerance (median)",
        _stricter,
    ),
    looser=Reading("interspersed keeps both in more seeds than blocked, or as many in fewer trials (median)", _looser),
)


def _interspersed(a, b, both, seeds: list[int], quick: bool, overrides: dict) -> tuple[pd.DataFrame, dict]:
    """Interspersed learning of A and B on one network per seed (``overrides``): per seed the
    trials and each sequence's recall error, and the error curves (``interspersed``)."""
    _, mixed, metrics = learn(both, seeds, quick, **overrides)
    errors = [[float(np.max(evaluate(t, Solution(x=[s.x[j]])).max_error)) for j, t in enumerate((a, b))] for s in mixed]
    rows = pd.DataFrame(
        {
            "seed": seeds,
            "interspersed_trials_to_tolerance": [trials_to_tolerance(both, s) for s in mixed],
            "interspersed_trials": [s.info["trials"] for s in mixed],
            "interspersed_satisfied": [m.satisfied for m in metrics],
            "interspersed_error_a": [e[0] for e in errors],
            "interspersed_error_b": [e[1] for e in errors],
        }
    )
    return rows, curves_data("interspersed", [error_curve(both, s) for s in mixed])


def _blocked(a, b, seeds: list[int], quick: bool, overrides: dict) -> tuple[pd.DataFrame, dict]:
    """Blocked learning, A then B on the same networks (``overrides``), A recalled again at the
    end: per seed the trials and recall errors, and the error curves (``blocked``) with the end
    of each run (``ends``)."""
    method = learner(quick, **overrides, warm_start=True)
    _, first, first_metrics = learn(a, seeds, quick, method=method)
    _, second, second_metrics = learn(b, seeds, quick, method=method)
    recalled = method.recall(a)[0]
    forgotten = [evaluate(a, Solution(x=[recalled[k]])) for k in range(len(seeds))]
    rows = []
    for k, seed in enumerate(seeds):
        blocked_both = bool(forgotten[k].satisfied and second_metrics[k].satisfied)
        trials_a, trials_b = trials_to_tolerance(a, first[k]), trials_to_tolerance(b, second[k])
        rows.append(
            {
                "blocked_trials_a": trials_a,
                "blocked_trials_b": trials_b,
                "blocked_trials_to_tolerance": trials_a + trials_b if blocked_both else np.nan,
                "blocked_trials": first[k].info["trials"] + second[k].info["trials"],
                "blocked_error_a_before_b": first_metrics[k].max_error,
                "blocked_error_a_after_b": forgotten[k].max_error,
                "blocked_error_b": second_metrics[k].max_error,
                "blocked_satisfied": blocked_both,
            }
        )
    curves = {
        **curves_data(
            "blocked", [np.concatenate([error_curve(a, f), error_curve(b, s)]) for f, s in zip(first, second)]
        ),
        "ends": np.array([f.info["trials"] + s.info["trials"] for f, s in zip(first, second)]),
    }
    return pd.DataFrame(rows), curves


def _schemes(a, b, both, seeds: list[int], quick: bool, overrides: dict) -> tuple[pd.DataFrame, dict]:
    """Both presentation schemes with one learner (``overrides``): the per-seed table and the
    error curves."""
    mixed, mixed_curves = _interspersed(a, b, both, seeds, quick, overrides)
    blocked, blocked_curves = _blocked(a, b, seeds, quick, overrides)
    return pd.concat([mixed, blocked], axis=1), mixed_curves | blocked_curves


def _numbers(rows: pd.DataFrame, tolerance: float) -> dict[str, float]:
    """What the rule reads of one learner's table."""
    mixed = rows.interspersed_trials_to_tolerance
    return {
        "interspersed: share keeping both": float(rows.interspersed_satisfied.mean()),
        "interspersed: median error of the worse sequence": float(
            np.maximum(rows.interspersed_error_a, rows.interspersed_error_b).median()
        ),
        "blocked: share keeping both": float(rows.blocked_satisfied.mean()),
        "blocked: median error of A after B": float(rows.blocked_error_a_after_b.median()),
        "interspersed: median trials": float(np.nanmedian(mixed)) if mixed.notna().any() else np.inf,
        "blocked: median trials A + B": float(np.nanmedian(rows.blocked_trials_a + rows.blocked_trials_b))
        if (rows.blocked_trials_a + rows.blocked_trials_b).notna().any()
        else np.inf,
        "tolerance": tolerance,
    }


def reproduce(seeds: list[int], quick: bool) -> Finding:
    a, b = load_task("cyclic-square"), load_task("shifted-square")
    both = with_sequences(a, "cyclic-square+shifted-square", b)
    runs = {}
    for name in SETTINGS:  # the reading's first: twice the trials reuse its blocked runs
        if name == TWICE:  # blocked learning stops at tolerance: the interspersed scheme only
            twice = _interspersed(a, b, both, seeds, quick, _overrides(name, quick))[0]
            runs[name] = (pd.concat([twice, runs[READING][0].filter(like="blocked_")], axis=1), {})
        else:
            runs[name] = _schemes(a, b, both, seeds, quick, _overrides(name, quick))
    rows, curves = runs[READING]
    numbers = _numbers(rows, a.tolerance)
    ablations = pd.DataFrame(
        [
            {
                "learner": name + (" (interspersed; blocked as the reading's)" if name == TWICE else ""),
                **_numbers(r, a.tolerance),
                "verdict_of_the_reading": _reading(_numbers(r, a.tolerance)),
            }
            for name, (r, _) in runs.items()
        ]
    ).drop(columns="tolerance")
    tol = a.tolerance
    measures = [
        Measure.of("interspersed: trials until both are within tolerance", rows.interspersed_trials_to_tolerance),
        Measure.of(
            "blocked: trials until both are within tolerance (A's + B's; NaN if A is forgotten)",
            rows.blocked_trials_to_tolerance,
        ),
        Measure.of(
            "blocked: A's trials + B's trials to tolerance, forgetting aside",
            rows.blocked_trials_a + rows.blocked_trials_b,
        ),
        Measure.share("interspersed: both satisfied in recall", rows.interspersed_satisfied),
        Measure.share("blocked: both satisfied in recall at the end", rows.blocked_satisfied),
        Measure.of("interspersed: recall error of A (workspace units)", rows.interspersed_error_a),
        Measure.of("interspersed: recall error of B", rows.interspersed_error_b),
        Measure.of("blocked: recall error of A before learning B", rows.blocked_error_a_before_b),
        Measure.of("blocked: recall error of A after learning B (forgetting)", rows.blocked_error_a_after_b),
        Measure.of("blocked: recall error of B", rows.blocked_error_b),
    ]
    mixed_sat, blocked_sat = float(rows.interspersed_satisfied.mean()), float(rows.blocked_satisfied.mean())
    after = float(rows.blocked_error_a_after_b.median())
    mixed_trials = (
        float(np.nanmedian(rows.interspersed_trials_to_tolerance))
        if rows.interspersed_trials_to_tolerance.notna().any()
        else np.nan
    )
    sum_trials = float(np.nanmedian(rows.blocked_trials_a + rows.blocked_trials_b))
    default = runs["defaults"][0]
    cap = learner(quick, **SETTINGS[READING]).params.trials
    capped = int((rows.interspersed_trials >= cap).sum())
    mixed_text = f"{mixed_trials:.0f} trials" if np.isfinite(mixed_trials) else "never"
    verdict = (
        f"Under the paper's rule, interspersed: {mixed_sat:.0%} of seeds perform both sequences, "
        f"{'median ' + mixed_text if np.isfinite(mixed_trials) else 'never'} until both are within tolerance "
        f"({capped} of {len(seeds)} seeds ran to the "
        f"{cap}-trial cap, ours). Blocked: A then B take a median {sum_trials:.0f} trials "
        f"(A {np.nanmedian(rows.blocked_trials_a):.0f}, then B {np.nanmedian(rows.blocked_trials_b):.0f}), "
        f"but learning B moves A's recall error from {rows.blocked_error_a_before_b.median():.3f} to "
        f"{after:.3f} (tolerance {tol}): {blocked_sat:.0%} of seeds perform both at the end; interspersed, the "
        f"worse sequence's recall error is {numbers['interspersed: median error of the worse sequence']:.3f}."
        + (
            " Interspersing costs more trials than the two blocks together, but only it keeps both."
            if mixed_trials > sum_trials and blocked_sat < mixed_sat
            else ""
        )
        + f" With twice the trials: interspersed {twice.interspersed_satisfied.mean():.0%} keep both (worse "
        f"sequence's error {np.maximum(twice.interspersed_error_a, twice.interspersed_error_b).median():.3f})."
        + f" At the defaults (momentum 0.9, ours): interspersed {default.interspersed_satisfied.mean():.0%}, "
        f"blocked {default.blocked_satisfied.mean():.0%} keep both."
    )
    headline = (
        f"paper's rule: interspersed {mixed_sat:.0%} keep both, {mixed_text} within tolerance; "
        f"blocked: {blocked_sat:.0%}, "
        f"A's error {rows.blocked_error_a_before_b.median():.3f} to {after:.3f} after B"
    )
    data = {**curves, "forgotten": rows.blocked_error_a_after_b.to_numpy()}
    params = setting_params(SETTINGS[READING], {name: _overrides(name, quick) for name in list(SETTINGS)[1:]})
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Error against trial for both schemes (median and inter-quartile band over seeds of the
    curves ``interspersed`` and ``blocked``), A's recall error after B (``forgotten``, workspace
    units) marked at the end of each seed's blocked run (``ends``, trials)."""
    figure = Figure(figsize=(6.5, 4.0), layout="constrained")
    ax = figure.subplots()
    interspersed = data_curves(data, "interspersed")
    with warnings.catch_warnings():  # the first trial has no error for B yet: NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        draw_error_bands(
            ax,
            {
                "interspersed (largest error of A and B)": interspersed,
                "blocked: A, then B (error of the block's sequence)": data_curves(data, "blocked"),
            },
            load_task("cyclic-square").tolerance,
        )
    ax.plot(data["ends"], data["forgotten"], "x", color="crimson", ms=7, label="blocked: A recalled after B")
    ax.legend(fontsize=7)
    ax.set_title(f"cyclic-square (A) and shifted-square (B): median of {len(interspersed)} seeds", fontsize=9)
    return save_figure(figure, figures / "interference_error")


STUDY = PaperStudy(
    name="paper-interference",
    figure="Generalization and Interference",
    claim="The presentation scheme is also important—trials should be interspersed, rather than blocked.",
    short_claim="Trials should be interspersed rather than blocked.",
    measured="trials to tolerance for both presentation schemes (interspersed, blocked); each sequence's "
    "recall error at the end (forgetting of the first block)",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "the paper's rule with twice the trials",
        "both schemes with the learner's defaults (momentum 0.9, per-trial updates)",
    ),
    rule=RULE,
)
