"""``paper-interference``: the paper's ADVICE on presentation, tested as forgetting under equal
trial budgets.

The paper reports no simulation here; it advises: "In general, the ability of the system to find
good solutions for each of several different sequences depends on the relationships between the
sequences. The presentation scheme is also important—trials should be interspersed, rather than
blocked." This study tests that advice; its verdict is about the advice, not a reported result.

The two sequences are ``cyclic-square`` (A) and ``shifted-square`` (B, the same square moved down
by 0.2): the pair of the paper's "Generalization and Interference" section, similar enough for
learning one to generalise to the other and different enough (every button moved by 0.2, twenty
tolerances) for it to interfere.

**Equal trial budgets.** Each scheme may spend :data:`CAP` trials per sequence, ``2 CAP`` in all:

- *Blocked*: one network per seed learns A alone (at most :data:`CAP` trials), then goes on learning
  B alone (``warm_start``, at most :data:`CAP`); A is then recalled again on its plan: forgetting.
- *Interspersed*: one network per seed learns a task holding both (trial ``t`` runs sequence
  ``t mod 2``, one update per pass; at most ``2 CAP`` trials), recalled every
  :data:`RECALL_EVERY` trials.

Both stop early by the learner's own rule once performed (learning error within 0.2 of the
tolerance) or stalled (``patience``): the budget is the cap, the trials spent are reported.

**Protocol.** :func:`studies._protocol.protocol`: PAPER (steepest descent, one update per pass,
the pass's gradient the MEAN over its two sequences) at the calibrated ``alpha``, not a rate
chosen here; with the mean, an interspersed pass moves each sequence half as far as a blocked
trial does.

**Learned.** What the advice presupposes: the network can learn each sequence. Per seed, A
performed in recall within tolerance at the end of its block (before B starts) and B at the end of
its own. The advice is judged on those seeds only. Whether interspersed learning performs both (in
one of the recalls every :data:`RECALL_EVERY` trials, or the last) is the advice's outcome, so it
is measured, never a filter: counting as learned only the seeds that interspersing served would
support the advice by construction. At twice the cap: the blocks that ran to the cap unlearned are
run again with twice the cap.

**Statistic.** Typical behaviour (``kind="typical"``): medians over the learned seeds of A's
recall error at the end against its error when learned, and of the worse sequence's at the end.

**Sensitivity.** :func:`~studies._paper.sensitivity`: the same measurement at ``alpha / 3``,
``3 alpha`` and momentum 0.9 (off-paper) on the first 5 seeds.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import (
    curves_data,
    data_curves,
    draw_error_bands,
    error_curve,
    learner,
    sensitivity,
    setting_params,
    trials_to_tolerance,
    with_sequences,
)
from studies._protocol import calibrate, protocol
from workbench.measure.metrics import evaluate, evaluate_history
from workbench.measure.solution import Solution
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure

CAP = 1500
"""Trials per sequence in each scheme (the learner's default cap): A alone needs up to about 1200
under the protocol."""
QUICK_CAP = 300
"""At reduced size."""
RECALL_EVERY = 100
"""Interspersed: a recall every this many trials, to see whether both were ever performed."""
TOLERANCE = load_task("cyclic-square").tolerance
FORGETS = 10.0
"""The stricter reading: A's recall error after B at least this many tolerances."""

N = {
    "blocked_learned": "blocked: median recall error of A when learned",
    "blocked_after": "blocked: median recall error of A after B",
    "mixed_a": "interspersed: median recall error of A at the end",
    "mixed_worse": "interspersed: median recall error of the worse sequence at the end",
    "blocked_both": "blocked: share performing both at the end",
    "mixed_both": "interspersed: share performing both at the end",
    "tolerance": "tolerance",
}
"""The names of the numbers the rule reads (over the learned seeds)."""


def _forgets(numbers) -> bool:
    """Blocked learning forgets A: its median recall error after B is beyond the tolerance."""
    return numbers[N["blocked_after"]] > numbers[N["tolerance"]]


def _keeps(numbers) -> bool:
    """Interspersed learning keeps both: the worse sequence's median recall error at the end within tolerance."""
    return numbers[N["mixed_worse"]] <= numbers[N["tolerance"]]


def _reading(numbers) -> str:
    forgets, keeps = _forgets(numbers), _keeps(numbers)
    if forgets and keeps:
        return "supported"
    worse = numbers[N["blocked_after"]] > numbers[N["mixed_a"]]
    return "partly supported" if forgets and worse else "not supported"


def _stricter(numbers) -> str:
    every = numbers[N["mixed_both"]] == 1.0 and numbers[N["blocked_both"]] == 0.0
    far = numbers[N["blocked_after"]] >= FORGETS * numbers[N["tolerance"]]
    return "supported" if every and far else "not supported"


def _looser(numbers) -> str:
    return "supported" if numbers[N["mixed_worse"]] < numbers[N["blocked_after"]] else "not supported"


RULE = Rule(
    reading=Reading(
        "the paper's advice (no reported simulation), as forgetting under equal trial budgets (1500 trials per "
        "sequence in each scheme), on the seeds that learned each sequence in its block: supported if blocked "
        "learning (A, then B) forgets A (median recall error of A after B beyond the tolerance, 0.01) while "
        "interspersed learning performs both at the end (median recall error of the worse sequence within the "
        "tolerance); partly supported if blocked forgets A and interspersed misses the tolerance but A ends worse "
        "blocked than interspersed (median); not supported otherwise (blocked keeps A: blocking did no harm). "
        "Under the protocol (PAPER at the calibrated alpha).",
        _reading,
    ),
    stricter=Reading(
        "every learned seed performs both at the end interspersed and none blocked, and A's median recall error "
        "after B is >= 10 x the tolerance",
        _stricter,
    ),
    looser=Reading(
        "the worse sequence's median recall error at the end is lower interspersed than A's after B blocked",
        _looser,
    ),
)


def _recall_error(task, x) -> float:
    return float(evaluate(task, Solution(x=[x])).max_error)


def _interspersed(a, b, both, seeds: list[int], overrides: dict, cap: int):
    """Interspersed learning of A and B (at most ``2 cap`` trials): per seed, the trials, whether
    both were ever performed in one recall, A's recall error then, and each sequence's at the end;
    and the solutions."""
    solutions = learner(False, **overrides, trials=2 * cap, recall_every=RECALL_EVERY).solve_many(both, seeds)
    rows = []
    for s in solutions:
        recalls = [r for r in s.history if r.kind == "recall"]
        ended = [_recall_error(t, s.x[j]) for j, t in enumerate((a, b))]
        errors = evaluate_history(both, recalls).error if recalls else np.array([])
        performed = np.flatnonzero(errors <= both.tolerance)
        learned = bool(performed.size) or max(ended) <= both.tolerance
        when = (
            _recall_error(a, recalls[performed[0]].x[0])
            if performed.size and recalls[performed[0]].x[0] is not None
            else ended[0]
            if learned
            else np.nan
        )
        rows.append(
            {
                "interspersed_trials": s.info["trials"],
                "interspersed_trials_to_tolerance": trials_to_tolerance(both, s),
                "interspersed_learned": learned,
                "interspersed_error_a_when_learned": when,
                "interspersed_error_a": ended[0],
                "interspersed_error_b": ended[1],
            }
        )
    return pd.DataFrame(rows), solutions


def _blocked(a, b, seeds: list[int], overrides: dict, cap: int):
    """Blocked learning, A then B on the same networks (each at most ``cap`` trials), A recalled
    again at the end: per seed the trials, whether each block learned its sequence, and the recall
    errors; the solutions of both blocks."""
    method = learner(False, **overrides, trials=cap, warm_start=True)
    first = method.solve_many(a, seeds)
    second = method.solve_many(b, seeds)
    recalled = method.recall(a)[0]
    rows = []
    for k in range(len(seeds)):
        before, after = evaluate(a, first[k]), evaluate(a, Solution(x=[recalled[k]]))
        then = evaluate(b, second[k])
        rows.append(
            {
                "blocked_trials_a": first[k].info["trials"],
                "blocked_trials_b": second[k].info["trials"],
                "blocked_learned_a": before.satisfied,
                "blocked_learned_b": then.satisfied,
                "blocked_error_a_before_b": before.max_error,
                "blocked_error_a_after_b": after.max_error,
                "blocked_error_b": then.max_error,
                "blocked_both_at_end": bool(after.satisfied and then.satisfied),
            }
        )
    return pd.DataFrame(rows), first, second


def tasks():
    a, b = load_task("cyclic-square"), load_task("shifted-square")
    return a, b, with_sequences(a, "cyclic-square+shifted-square", b)


def run(overrides: dict, seeds: list[int], cap: int):
    """Both schemes under ``overrides``: the per-seed table (with ``learned``), and what the
    figure needs."""
    a, b, both = tasks()
    mixed, mixed_solutions = _interspersed(a, b, both, seeds, overrides, cap)
    blocked, first, second = _blocked(a, b, seeds, overrides, cap)
    rows = pd.concat([pd.DataFrame({"seed": seeds}), mixed, blocked], axis=1)
    rows["interspersed_both_at_end"] = np.maximum(rows.interspersed_error_a, rows.interspersed_error_b) <= TOLERANCE
    rows["learned"] = rows.blocked_learned_a & rows.blocked_learned_b
    return rows, (mixed_solutions, first, second)


def rule_numbers(rows: pd.DataFrame) -> dict[str, float]:
    """What :data:`RULE` reads: medians (shares) over the learned seeds; NaN if none learned."""
    here = rows[rows.learned]
    if here.empty:
        return {name: float("nan") for name in N.values()} | {N["tolerance"]: TOLERANCE}
    measured = {
        "blocked_learned": here.blocked_error_a_before_b.median(),
        "blocked_after": here.blocked_error_a_after_b.median(),
        "mixed_a": here.interspersed_error_a.median(),
        "mixed_worse": np.maximum(here.interspersed_error_a, here.interspersed_error_b).median(),
        "blocked_both": here.blocked_both_at_end.mean(),
        "mixed_both": here.interspersed_both_at_end.mean(),
        "tolerance": TOLERANCE,
    }
    return {N[name]: float(value) for name, value in measured.items()}


def key_figure(rows: pd.DataFrame, numbers: dict) -> str:
    """The sensitivity table's key figure: A's median recall error after B (blocked) and the worse
    sequence's at the end (interspersed), on the learned seeds, with the shares learned per scheme."""
    shares = (
        f"learned interspersed {rows.interspersed_learned.mean():.0%}, blocked "
        f"{(rows.blocked_learned_a & rows.blocked_learned_b).mean():.0%}"
    )
    if not rows.learned.any():
        return f"no seed learned A and B in their blocks ({shares})"
    return (
        f"A's recall error after B {numbers[N['blocked_after']]:.3f} (blocked), worse sequence at the end "
        f"{numbers[N['mixed_worse']]:.3f} (interspersed); {shares}"
    )


def measure(overrides: dict, seeds: list[int], cap: int = CAP):
    rows, _ = run(overrides, seeds, cap)
    numbers = rule_numbers(rows)
    return numbers, float(rows.learned.mean()), key_figure(rows, numbers)


def twice_cap(rows: pd.DataFrame, overrides: dict, seeds: list[int], cap: int) -> pd.Series:
    """Per seed, whether it learned each sequence in its block with twice the cap: the seeds whose
    A or B block ran to the cap unlearned are run again with twice the cap (networks of different
    seeds are independent)."""
    a, b, _ = tasks()
    blocked = rows.blocked_learned_a & rows.blocked_learned_b
    again = [
        k
        for k in range(len(seeds))
        if not blocked[k] and (rows.blocked_trials_a[k] >= cap or rows.blocked_trials_b[k] >= cap)
    ]
    if again:
        longer, _, _ = _blocked(a, b, [seeds[k] for k in again], overrides, 2 * cap)
        for k, (_, row) in zip(again, longer.iterrows()):
            blocked[k] = bool(row.blocked_learned_a and row.blocked_learned_b)
    return blocked


def reproduce(seeds: list[int], quick: bool) -> Finding:
    cap = QUICK_CAP if quick else CAP
    structural = {"patience": 300} if quick else {}
    overrides = protocol(**structural)
    a, b, both = tasks()
    rows, runs = run(overrides, seeds, cap)
    numbers = rule_numbers(rows)
    figure = key_figure(rows, numbers)
    at_twice = twice_cap(rows, overrides, seeds, cap)
    variants = sensitivity(
        lambda o, s: measure(o, s, cap), (numbers, float(rows.learned.mean()), figure), seeds, **structural
    )
    alpha = calibrate().alpha
    learned = rows[rows.learned]
    measures = [
        Measure.share("learned: each sequence in its block", rows.learned),
        Measure.share("interspersed: both performed in one recall (the outcome)", rows.interspersed_learned),
        Measure.of("interspersed: trials spent (cap 2 x per-sequence cap)", rows.interspersed_trials),
        Measure.of("blocked: trials spent, A + B", rows.blocked_trials_a + rows.blocked_trials_b),
        Measure.of("learned seeds: blocked, recall error of A when learned", learned.blocked_error_a_before_b),
        Measure.of("learned seeds: blocked, recall error of A after B (forgetting)", learned.blocked_error_a_after_b),
        Measure.of(
            "learned seeds: interspersed, recall error of A when both performed",
            learned.interspersed_error_a_when_learned,
        ),
        Measure.of("learned seeds: interspersed, recall error of A at the end", learned.interspersed_error_a),
        Measure.of("learned seeds: interspersed, recall error of B at the end", learned.interspersed_error_b),
        Measure.of("all seeds: blocked, recall error of A after B", rows.blocked_error_a_after_b),
        Measure.of(
            "all seeds: interspersed, worse recall error at the end",
            np.maximum(rows.interspersed_error_a, rows.interspersed_error_b),
        ),
    ]
    count, share = int(rows.learned.sum()), float(rows.learned.mean())
    said = (
        f"Testing the paper's advice (no reported simulation), under equal budgets of {cap} trials per sequence "
        f"(PAPER, alpha = {alpha:g}, the pass's gradient the mean): {count} of {len(seeds)} seeds learned each "
        f"sequence in its block (A before B, B after; with twice the cap {at_twice.mean():.0%}), what the advice "
        f"presupposes. Interspersed, both performed in one recall on {rows.interspersed_learned.mean():.0%} of the "
        "seeds (the advice's outcome, not a filter)."
    )
    everyone = (
        f" Over all seeds, blocked moves A's recall error from {rows.blocked_error_a_before_b.median():.3f} to "
        f"{rows.blocked_error_a_after_b.median():.3f} after B; interspersed, the worse sequence ends at "
        f"{np.maximum(rows.interspersed_error_a, rows.interspersed_error_b).median():.3f} after a median "
        f"{rows.interspersed_trials.median():.0f} trials (tolerance {TOLERANCE:g}; medians)."
    )
    if share < 0.5:
        verdict = (
            f"{said} Fewer than half: the advice is not testable under this protocol, because the network does not "
            f"learn each sequence within its block's budget.{everyone}"
        )
        headline = f"advice not testable: {count}/{len(seeds)} seeds learned A and B in their blocks (alpha {alpha:g})"
    else:
        verdict = (
            said + f" On them: blocked, A's recall error is {numbers[N['blocked_learned']]:.3f} when learned and "
            f"{numbers[N['blocked_after']]:.3f} after B; {numbers[N['blocked_both']]:.0%} perform both at the end; "
            f"interspersed, A ends at {numbers[N['mixed_a']]:.3f} and the worse sequence at "
            f"{numbers[N['mixed_worse']]:.3f} ({numbers[N['mixed_both']]:.0%} perform both; tolerance {TOLERANCE:g})."
        )
        headline = (
            f"advice: {count}/{len(seeds)} learned; A after B {numbers[N['blocked_after']]:.3f} blocked, worse "
            f"{numbers[N['mixed_worse']]:.3f} interspersed"
        )
    mixed_solutions, first, second = runs
    curves = curves_data("interspersed", [error_curve(both, s) for s in mixed_solutions]) | curves_data(
        "blocked", [np.concatenate([error_curve(a, f), error_curve(b, s)]) for f, s in zip(first, second)]
    )
    data = curves | {
        "ends": np.array([f.info["trials"] + s.info["trials"] for f, s in zip(first, second)]),
        "forgotten": rows.blocked_error_a_after_b.to_numpy(),
        "learned": rows.learned.to_numpy(),
    }
    reading = protocol(**structural, trials=2 * cap, recall_every=RECALL_EVERY)
    params = setting_params(reading, {"blocked (each block)": protocol(**structural, trials=cap)})
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        params=params,
        learned=Learned.of(
            "each sequence learned in its own block: A performed in recall before B starts, B after its block",
            rows.learned,
            f"{cap} trials per sequence ({2 * cap} in all) in each scheme",
            float(at_twice.mean()),
        ),
        variants=variants,
        protocol=calibrate().record(),
    )


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Error against trial for both schemes (median and inter-quartile band over seeds of the
    curves ``interspersed`` and ``blocked``), A's recall error after B (``forgotten``, workspace
    units) marked at the end of each seed's blocked run (``ends``, trials), filled for the seeds
    that learned (``learned``)."""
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
            TOLERANCE,
        )
    learned = data["learned"].astype(bool)
    ax.plot(data["ends"][learned], data["forgotten"][learned], "o", color="crimson", ms=5, label="A after B (learned)")
    ax.plot(data["ends"][~learned], data["forgotten"][~learned], "x", color="crimson", ms=6, label="A after B (not)")
    ax.legend(fontsize=7)
    ax.set_title(
        f"cyclic-square (A) and shifted-square (B), equal budgets: {len(interspersed)} seeds (protocol)", fontsize=9
    )
    return save_figure(figure, figures / "interference_error")


STUDY = PaperStudy(
    name="paper-interference",
    figure="Generalization and Interference",
    claim="The presentation scheme is also important—trials should be interspersed, rather than blocked.",
    short_claim="Advice: trials should be interspersed rather than blocked.",
    measured="the paper's advice, not a reported result: forgetting under equal trial budgets, A's recall error "
    "after blocked learning of B against its error when learned, and whether interspersed learning performs "
    "both at the end, on the seeds that learned each sequence in its block",
    reproduce=reproduce,
    draw=draw,
    rule=RULE,
    kind="typical",
)
