"""``paper-fig10``: generalisation. After learning ``cyclic-square``, the same network learns the
square with every button moved down by a shift, a new sequence with its own plan vector.

**The shift judged.** The paper states one shift of unstated size ("each button position was
shifted downwards"). The claim is judged at ONE shift, :data:`SHIFT` = 0.2, chosen before
measuring: it is the standard task ``shifted-square`` (the interference study's second sequence),
and of the three it is the one whose drawing looks most like the paper's Figure 10 (a square
clearly below the first, not overlapping it). The shifts :data:`OTHER_SHIFTS` (0.05, 0.1) are
sensitivity: ablation rows, never part of the verdict.

**Protocol.** The reproduction's learning rule (:func:`studies._protocol.protocol`: PAPER,
steepest descent at the calibrated ``alpha``, one update per pass); no rate is chosen here. On
the shifted square learning stops once every step is within :data:`TO_TOLERANCE` of the tolerance.

**Learned.** The claim presupposes that the first sequence was learned: per seed, ``cyclic-square``
performed in recall within tolerance before the shifted one starts (cap: the learner's 1500
trials; the seeds that ran to the cap are run again with twice the cap for
:attr:`~workbench.paper.reproduction.Learned.at_twice_cap`). The claim is judged on those seeds only.

**Statistic.** A claim of typical behaviour (``kind="typical"``): the median over the learned
seeds of the error on trial :data:`AFTER` and of the trials to tolerance after ``cyclic-square``
and from scratch (a fresh network of the same seed, whose forward model is the same).

**Sensitivity.** :func:`~studies._paper.sensitivity`: the same measurement at ``alpha / 3``,
``3 alpha`` and momentum 0.9 (off-paper) on the first 5 seeds; its key figure gives the trial-5
error at every shift, which shows how far ``alpha`` moves it.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import error_curve, learner, sensitivity, setting_params, shown_seed, trial_postures, trial_records
from studies._protocol import calibrate, protocol
from workbench.measure.metrics import evaluate
from workbench.model.constraints import TargetConstraint
from workbench.model.standard_tasks import load_task
from workbench.model.task import Sequence, Task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

AFTER = 5
NEARLY, FOUND, LOOSELY = 3.0, 1.0, 10.0
"""'Nearly found a solution': the median over the learned seeds of the largest step error on
trial :data:`AFTER` within this many times the task's tolerance (0.01): our reading, the stricter
one (found, within the tolerance itself) and the looser one."""
SHIFT = 0.2
"""The shift the claim is judged at (workspace units down), chosen before measuring:
``shifted-square``, the standard task, whose figure looks most like the paper's."""
OTHER_SHIFTS = (0.05, 0.1)
"""Further shifts, reported as sensitivity (ablation rows), not part of the verdict."""
SHIFTS = (*OTHER_SHIFTS, SHIFT)
TOLERANCE = load_task("shifted-square").tolerance
PAIRED = 0.8
"""The stricter reading of 'learning time decreases': the share of learned seeds learning the
shifted sequence in fewer trials after the first than from scratch."""
NUMBERS = {
    "error": f"median error on trial {AFTER} after the first",
    "warm": "median trials to tolerance after the first",
    "scratch": "median trials to tolerance from scratch",
    "faster": "share faster after the first",
}
"""The names of the numbers the rule reads (at :data:`SHIFT`, over the learned seeds)."""


def _faster(numbers, paired: bool = False) -> bool:
    """Learning time decreases: the median trials to tolerance after the first sequence below the
    one from scratch (with ``paired``: fewer trials in :data:`PAIRED` of the learned seeds)."""
    if paired:
        return numbers[NUMBERS["faster"]] >= PAIRED
    return numbers[NUMBERS["warm"]] < numbers[NUMBERS["scratch"]]


def _nearly(numbers, times: float) -> bool:
    """The median error on trial 5 after the first sequence within ``times`` the tolerance."""
    return numbers[NUMBERS["error"]] <= times * TOLERANCE


def _reading(numbers) -> str:
    """Supported if learning time decreases and trial 5 is nearly solved; partly if one holds."""
    faster, nearly = _faster(numbers), _nearly(numbers, NEARLY)
    return "supported" if faster and nearly else "partly supported" if faster or nearly else "not supported"


def _stricter(numbers) -> str:
    """Found (within the tolerance) on trial 5 and faster in most learned seeds; partly if our reading supports."""
    if _faster(numbers, paired=True) and _nearly(numbers, FOUND):
        return "supported"
    return "partly supported" if _reading(numbers) == "supported" else "not supported"


def _looser(numbers) -> str:
    """Faster, with 'nearly' as 10 x the tolerance; partly if one of the two holds."""
    faster, nearly = _faster(numbers), _nearly(numbers, LOOSELY)
    return "supported" if faster and nearly else "partly supported" if faster or nearly else "not supported"


RULE = Rule(
    reading=Reading(
        f"At the shift of {SHIFT:g} down (shifted-square; chosen before measuring, the paper gives no amount), on the "
        "seeds that learned cyclic-square first (performed in recall within tolerance): learning time decreases "
        "(median trials to tolerance below a fresh network's of the same seed) and after 5 trials the system has "
        "nearly found a solution (median over those seeds of the largest step error on trial 5 within 3 x the "
        "tolerance, 0.03). Supported if both hold; partly supported if one holds; not supported otherwise. Under "
        "the protocol (PAPER at the calibrated alpha).",
        _reading,
    ),
    stricter=Reading(
        "the system has found a solution on trial 5 (median error within the tolerance, 0.01) and at least 0.8 of "
        "the learned seeds learn in fewer trials than from scratch; partly supported if our reading supports",
        _stricter,
    ),
    looser=Reading(
        "learning time decreases and the median error on trial 5 is within 10 x the tolerance (0.1); partly "
        "supported if one of the two holds",
        _looser,
    ),
)
"""Written from the paper's words: "It was expected that the previous learning should generalize,
so that learning time for the second sequence should decrease. As shown in Figure 10, this was in
fact the case. After only 5 learning trials on the second sequence, the system has nearly found a
solution"; one shift, as the paper's one simulation."""


CURVE = 20
"""Trials of the error curves drawn and tabled."""
STARTS = ("after cyclic-square", "from scratch")


def shifted_task(shift: float) -> Task:
    """``cyclic-square`` with every button moved down by ``shift`` (workspace units): a new
    sequence, ``ccw-shifted``, so that a network that knows ``cyclic-square`` draws it a new plan."""
    first = load_task("cyclic-square")
    (sequence,) = first.sequences
    steps = tuple(TargetConstraint.build(step.target - np.array([0.0, shift])) for step in sequence.steps)
    return replace(
        first,
        name=f"cyclic-square down {shift:g}",
        description=f"cyclic-square moved by (0, -{shift:g})",
        sequences=(Sequence("ccw-shifted", steps, sequence.cyclic),),
    )


QUICK = {"trials": 300, "patience": 300}
"""At reduced size: fewer trials (cyclic-square may not be learned, and from scratch the shifted
square is not reached)."""
RECORDED = {"recall_every": 10_000}
"""No recall in the histories but the last: the study reads the learning trials."""
TO_TOLERANCE = {"stop_error": 0.9}
"""On the shifted square, learning stops once every step is within 0.9 of the tolerance (the
default goes on to 0.2 of it): what the study measures, the first 20 trials and the first within
the tolerance, is the same, and the runs are shorter."""


def structural(quick: bool) -> dict:
    """The study's settings of the simulation (what :func:`~studies._protocol.protocol` takes)."""
    return RECORDED | (QUICK if quick else {})


def learning_measures(task: Task, solution) -> tuple[np.ndarray, float]:
    """The learning error on trials 1 .. :data:`CURVE`, held at its last value after learning
    stopped; and the first trial within the tolerance (NaN if none)."""
    curve = error_curve(task, solution)
    reached = np.flatnonzero(curve <= task.tolerance)
    first = float(trial_records(solution)[reached[0]].iteration) if reached.size else np.nan
    return np.array([curve[min(t, len(curve)) - 1] for t in range(1, CURVE + 1)]), first


def _rows(shift: float, start: str, seeds, learned, first_trials, solutions, task) -> pd.DataFrame:
    """One row per seed: the condition, whether cyclic-square was learned first, the trials spent
    on it, the trials to tolerance (NaN: not within the trials run), the trials run and the errors
    on trials 1 .. :data:`CURVE`."""
    measured = [learning_measures(task, s) for s in solutions]
    rows = pd.DataFrame(
        {
            "shift": shift,
            "start": start,
            "seed": seeds,
            "learned_cyclic_square": learned,
            "trials_on_cyclic_square": first_trials,
            "trials_to_tolerance": [first for _, first in measured],
            "trials_run": [s.info["trials"] for s in solutions],
        }
    )
    errors = np.array([curve for curve, _ in measured])
    return pd.concat([rows, pd.DataFrame(errors, columns=[f"error_trial_{t}" for t in range(1, CURVE + 1)])], axis=1)


def run(overrides: dict, seeds: list[int]) -> tuple[pd.DataFrame, dict, list[bool]]:
    """Under ``overrides``: one network per seed learns ``cyclic-square`` (whether each performs it
        in recall: learned), then each shift (from a copy of it) up to :data:`TO_TOLERANCE`; fresh
        networks learn the shift :data:`SHIFT` likewise. The other shifts (sensitivity) run the first
    :data:`CURVE` trials only. The rows, the solutions after cyclic-square
        per shift and the learned flags. If fewer than half learned, the shifted squares are not run
        (no rows): the claim is not testable."""
    first_task = load_task("cyclic-square")
    method = learner(False, **overrides, warm_start=True)
    first = method.solve_many(first_task, seeds)
    learned = [evaluate(first_task, s).satisfied for s in first]
    trials = [s.info["trials"] for s in first]
    if np.mean(learned) < 0.5:
        return pd.DataFrame(), {}, learned
    method.params = replace(method.params, **TO_TOLERANCE)
    frames, warm = [], {}
    for shift in SHIFTS:
        task = shifted_task(shift)
        other = copy.deepcopy(method)
        if shift != SHIFT:  # sensitivity: the first CURVE trials only
            other.params = replace(other.params, trials=CURVE)
        warm[shift] = other.solve_many(task, seeds)
        frames.append(_rows(shift, STARTS[0], seeds, learned, trials, warm[shift], task))
    task = shifted_task(SHIFT)
    cold = learner(False, **overrides, **TO_TOLERANCE).solve_many(task, seeds)
    frames.append(_rows(SHIFT, STARTS[1], seeds, learned, np.nan, cold, task))
    return pd.concat(frames, ignore_index=True), warm, learned


def _reached(values) -> np.ndarray:
    """Trials to tolerance with a seed that never got there counted as infinitely many."""
    return np.nan_to_num(np.asarray(values, dtype=float), nan=np.inf)


def _count(trials: float) -> str:
    """A median of trials to tolerance in words: ``never`` where over half never reached it."""
    return "never" if np.isinf(trials) else f"{trials:.0f}"


def solved_medians(rows: pd.DataFrame) -> dict[str, str]:
    """Where some learned seeds never reached tolerance at :data:`SHIFT`: the medians over the
    seeds that did reach it (what the measures table gives), in words for the verdict (``words``)
    and the headline (``short``); empty strings where every seed reached it."""
    here = rows[(rows["shift"] == SHIFT) & rows.learned_cyclic_square]
    words, medians = [], []
    for start in STARTS:
        values = here[here.start == start].trials_to_tolerance.to_numpy(dtype=float)
        reached = values[np.isfinite(values)]
        median = f"{np.median(reached):.0f}" if reached.size else "none"
        medians.append(median)
        if reached.size < values.size:
            words.append(f"{median} {start} over the {reached.size} of {values.size} seeds that reached it")
    return {
        "words": (": " + ", ".join(words) + ", as in the measures table") if words else "",
        "short": f" (solved seeds only: {' vs '.join(medians)})" if words else "",
    }


NAN_NUMBERS = {name: float("nan") for name in NUMBERS.values()}


def rule_numbers(rows: pd.DataFrame) -> dict[str, float]:
    """What :data:`RULE` reads, at :data:`SHIFT` over the seeds that learned cyclic-square: the
    median error on trial 5 after it, the median trials to tolerance after it and from scratch,
    and the share faster after it (a seed that never reaches tolerance takes infinitely many)."""
    if rows.empty or not rows.learned_cyclic_square.any():
        return dict(NAN_NUMBERS)
    here = rows[(rows["shift"] == SHIFT) & rows.learned_cyclic_square]
    warm, cold = here[here.start == STARTS[0]], here[here.start == STARTS[1]]
    warm_t, cold_t = _reached(warm.trials_to_tolerance), _reached(cold.trials_to_tolerance)
    measured = {
        "error": warm[f"error_trial_{AFTER}"].median(),
        "warm": np.median(warm_t),
        "scratch": np.median(cold_t),
        "faster": np.mean(warm_t < cold_t),
    }
    return {NUMBERS[name]: float(value) for name, value in measured.items()}


def trial5_errors(rows: pd.DataFrame) -> dict[float, float]:
    """Per shift, the median error on trial 5 after cyclic-square over the learned seeds."""
    if rows.empty:
        return {s: float("nan") for s in SHIFTS}
    warm = rows[(rows.start == STARTS[0]) & rows.learned_cyclic_square]
    return {s: float(warm[warm["shift"] == s][f"error_trial_{AFTER}"].median()) for s in SHIFTS}


def key_figure(rows: pd.DataFrame, numbers: dict) -> str:
    """The sensitivity table's key figure: the trial-5 error at every shift, and the trials to
    tolerance at :data:`SHIFT` after cyclic-square against from scratch."""
    if rows.empty:
        return "cyclic-square not learned: shifted squares not run"
    errors = trial5_errors(rows)
    at = ", ".join(f"{errors[s]:.3f} at {s:g}" for s in OTHER_SHIFTS)
    return (
        f"median trial-5 error {errors[SHIFT]:.3f} at shift {SHIFT:g} ({at}); trials to tolerance "
        f"{_count(numbers[NUMBERS['warm']])} vs {_count(numbers[NUMBERS['scratch']])} from scratch"
    )


def measure(overrides: dict, seeds: list[int]):
    """The key measurement under ``overrides``: (numbers, share learned, key figure)."""
    rows, _, learned = run(overrides, seeds)
    numbers = rule_numbers(rows)
    return numbers, float(np.mean(learned)), key_figure(rows, numbers)


TABLED = (1, 2, 3, 4, 5, 10, 20)
"""The trials whose median error the ablation table gives (the rows give all 20)."""


def ablation_table(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per shift (the protocol, learned seeds): whether it is the judged shift, the median
    error after cyclic-square on the trials :data:`TABLED`, the median trials to tolerance after it
    (within the first :data:`CURVE` trials at the other shifts; and from scratch, at :data:`SHIFT`
    only), and whether 'nearly found' holds at that shift."""
    table = []
    learned = rows[rows.learned_cyclic_square]
    for shift in SHIFTS:
        warm = learned[(learned["shift"] == shift) & (learned.start == STARTS[0])]
        cold = learned[(learned["shift"] == shift) & (learned.start == STARTS[1])]
        row = {"shift": shift, "role": "judged" if shift == SHIFT else "sensitivity (not in the verdict)"}
        row |= {f"error, trial {t}": float(warm[f"error_trial_{t}"].median()) for t in TABLED}
        row["trials to tolerance (median, unsolved counted as never)"] = float(
            np.median(_reached(warm.trials_to_tolerance))
        )
        row["from scratch: trials to tolerance (median, unsolved counted as never)"] = (
            float(np.median(_reached(cold.trials_to_tolerance))) if len(cold) else float("nan")
        )
        row["nearly found on trial 5 (within 0.03)"] = bool(row[f"error, trial {AFTER}"] <= NEARLY * TOLERANCE)
        table.append(row)
    return pd.DataFrame(table)


def twice_cap_share(overrides: dict, seeds: list[int], rows_trials: list[int], learned: list[bool]) -> float:
    """The share of ``seeds`` that learn cyclic-square with twice the trial cap: the seeds that
    stopped before the cap (learned, or stalled) run the same trials either way; those that ran to
    it are run again with twice the cap (networks of different seeds are independent)."""
    cap = learner(False, **overrides).params.trials
    again = [k for k, t in enumerate(rows_trials) if t >= cap and not learned[k]]
    flags = list(learned)
    if again:
        task = load_task("cyclic-square")
        longer = learner(False, **overrides | {"trials": 2 * cap}).solve_many(task, [seeds[k] for k in again])
        for k, solution in zip(again, longer):
            flags[k] = evaluate(task, solution).satisfied
    return float(np.mean(flags))


def reproduce(seeds: list[int], quick: bool) -> Finding:
    overrides = protocol(**structural(quick))
    rows, warm, learned = run(overrides, seeds)
    cap = learner(False, **overrides).params.trials
    first_trials = (
        rows[(rows["shift"] == SHIFT) & (rows.start == STARTS[0])].trials_on_cyclic_square.tolist()
        if not rows.empty
        else [cap] * len(seeds)
    )
    at_twice = twice_cap_share(overrides, seeds, first_trials, learned)
    numbers = rule_numbers(rows)
    figure = key_figure(rows, numbers)
    variants = sensitivity(measure, (numbers, float(np.mean(learned)), figure), seeds, **structural(quick))
    alpha = calibrate().alpha
    count = int(sum(learned))
    learned_text = (
        f"{count} of {len(seeds)} seeds learned cyclic-square first (performed in recall within tolerance, "
        f"cap {cap} trials; with twice the cap {at_twice:.0%})"
    )
    measures = [Measure.share("cyclic-square performed in recall before the shift (learned)", learned)]
    if rows.empty:
        table = pd.DataFrame()
        verdict = (
            f"{learned_text}: fewer than half, so the claim is not testable under this protocol (PAPER at alpha = "
            f"{alpha:g}); the shifted squares were not run."
        )
        headline = f"not testable: {count}/{len(seeds)} seeds learned cyclic-square first (alpha {alpha:g})"
        data = {"shifts": np.array(SHIFTS), "empty": np.array(True)}
    else:
        judged = rows[rows.learned_cyclic_square]
        for shift in SHIFTS:
            for start in STARTS:
                here = judged[(judged["shift"] == shift) & (judged.start == start)]
                if here.empty:
                    continue
                role = "" if shift == SHIFT else " (sensitivity)"
                measures += [
                    Measure.of(f"error on trial {AFTER}, shift {shift:g}, {start}{role}", here[f"error_trial_{AFTER}"]),
                    Measure.of(
                        f"trials to tolerance, shift {shift:g}, {start}{role or ''}"
                        + (
                            " (median over the seeds that reached it)"
                            if shift == SHIFT
                            else f" (within {CURVE} trials; median over the seeds that reached it)"
                        ),
                        here.trials_to_tolerance,
                    ),
                ]
        table = ablation_table(rows)
        errors = trial5_errors(rows)
        others = ", ".join(f"{errors[s]:.3f} at {s:g}" for s in OTHER_SHIFTS)
        solved = solved_medians(rows)
        verdict = (
            f"{learned_text}; judged on them, at shift {SHIFT:g} (PAPER, alpha = {alpha:g}): the median error on "
            f"trial {AFTER} is {numbers[NUMBERS['error']]:.3f} ('nearly': within {NEARLY * TOLERANCE:g}), "
            f"trials to tolerance {_count(numbers[NUMBERS['warm']])} after cyclic-square against "
            f"{_count(numbers[NUMBERS['scratch']])} from scratch (medians counting a seed that never reached tolerance "
            f"as never reaching it, which the rule reads{solved['words']}; {numbers[NUMBERS['faster']]:.0%} of them "
            f"faster). Sensitivity, not judged: trial-{AFTER} error {others}."
        )
        headline = (
            f"{count}/{len(seeds)} learned; shift {SHIFT:g}: trial-{AFTER} error {numbers[NUMBERS['error']]:.3f} "
            f"('nearly' {NEARLY * TOLERANCE:g}), {_count(numbers[NUMBERS['warm']])} vs "
            f"{_count(numbers[NUMBERS['scratch']])} trials{solved['short']}"
        )
        data = figure_data(rows, warm, seeds)
    params = setting_params(overrides) | {"on the shifted squares": TO_TOLERANCE}
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        ablations=table,
        params=params,
        learned=Learned.of(
            "cyclic-square performed in recall within tolerance before the shifted square starts",
            learned,
            f"{cap} trials",
            at_twice,
        ),
        variants=variants,
        protocol=calibrate().record(),
    )


def figure_data(rows: pd.DataFrame, warm: dict, seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figure 10 draws: per shift, the postures (n, dof) on trial 5 after cyclic-square of the
    learned seed of median error on that trial (``which`` names it, its trial and error); and the
    errors on trials 1 .. :data:`CURVE` of the learned seeds, after cyclic-square per shift
    (``curves``, shifts x seeds x trials) and from scratch at :data:`SHIFT` (``scratch``)."""
    postures, which, trial, error = [], [], [], []
    learned = rows[rows.learned_cyclic_square]
    columns = [f"error_trial_{t}" for t in range(1, CURVE + 1)]
    for shift in SHIFTS:
        task = shifted_task(shift)
        here = rows[(rows["shift"] == shift) & (rows.start == STARTS[0])]
        values = here[f"error_trial_{AFTER}"].where(here.learned_cyclic_square)
        k, words = shown_seed(values.to_numpy(), seeds, f"the error on trial {AFTER}, learned seeds")
        recorded = trial_postures(warm[shift][k])
        trial.append(min(AFTER, max(recorded)))
        postures.append(recorded[trial[-1]])
        which.append(words)
        error.append(float(error_curve(task, warm[shift][k])[trial[-1] - 1]))
    curves = np.array(
        [learned[(learned["shift"] == s) & (learned.start == STARTS[0])][columns].to_numpy() for s in SHIFTS]
    )
    scratch = learned[(learned["shift"] == SHIFT) & (learned.start == STARTS[1])][columns].to_numpy()
    return {
        "shifts": np.array(SHIFTS),
        "postures": np.array(postures),
        "which": np.array(which),
        "trial": np.array(trial),
        "error": np.array(error),
        "curves": curves,
        "scratch": scratch,
    }


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 10: per shift, one learned seed's postures on trial 5 after cyclic-square, and below
    it the median error over the learned seeds on trials 1 .. 20 after cyclic-square (solid) and,
    at the judged shift, from scratch (dashed), with 'nearly' (3 x the tolerance) and the tolerance."""
    shifts = [float(s) for s in data["shifts"]]
    figure = Figure(figsize=(13, 8), layout="constrained")
    axes = figure.subplots(2, len(shifts))
    if "empty" in data:
        for ax in axes.ravel():
            ax.text(0.5, 0.5, "fewer than half of the seeds learned cyclic-square", ha="center", transform=ax.transAxes)
        return save_figure(figure, figures / "fig10_shifted")
    trials = np.arange(1, data["curves"].shape[-1] + 1)
    for c, shift in enumerate(shifts):
        task = shifted_task(shift)
        judged = "judged" if shift == SHIFT else "sensitivity"
        draw_sequence(
            axes[0, c],
            task,
            task.sequences[0],
            data["postures"][c],
            f"shift {shift:g} ({judged}), trial {data['trial'][c]}: error {data['error'][c]:.3f}",
        )
        axes[0, c].text(0.02, 0.02, str(data["which"][c]), transform=axes[0, c].transAxes, fontsize=6, wrap=True)
        ax = axes[1, c]
        ax.plot(trials, np.median(data["curves"][c], axis=0), "-", color="C0", label=STARTS[0])
        if shift == SHIFT:
            ax.plot(trials, np.median(data["scratch"], axis=0), "--", color="C1", label=STARTS[1])
        ax.axhline(NEARLY * TOLERANCE, color="crimson", ls=":", label=f"'nearly': {NEARLY:g} x tolerance")
        ax.axhline(TOLERANCE, color="k", ls=":", label="tolerance")
        ax.axvline(AFTER, color="grey", lw=0.8)
        ax.set_yscale("log")
        ax.set_xticks([1, 5, 10, 15, 20])
        ax.set_xlabel(f"learning trial on the square shifted down by {shift:g}", fontsize=8)
        ax.set_ylabel("largest step error, median over learned seeds", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    figure.suptitle(
        f"Figure 10: learning a shifted sequence after cyclic-square (protocol; judged at shift {SHIFT:g}; top: "
        "the learned seed of median error on trial 5)",
        fontsize=10,
    )
    return save_figure(figure, figures / "fig10_shifted")


STUDY = PaperStudy(
    name="paper-fig10",
    figure="Fig. 10",
    claim="It was expected that the previous learning should generalize, so that learning time for the "
    "second sequence should decrease. As shown in Figure 10, this was in fact the case. After only 5 learning "
    "trials on the second sequence, the system has nearly found a solution.",
    short_claim="Earlier learning generalises: after 5 trials a shifted sequence is nearly solved.",
    measured=f"on the seeds that learned cyclic-square first, the error on trials 1-20 and the trials to tolerance on "
    f"the square shifted down by {SHIFT:g} (shifted-square), after cyclic-square and from scratch, under the protocol; "
    f"shifts {', '.join(f'{s:g}' for s in OTHER_SHIFTS)} as sensitivity",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "from scratch: a fresh network of the same seed learns the shifted square alone",
        f"shifts of {' and '.join(f'{s:g}' for s in OTHER_SHIFTS)} (sensitivity; the paper gives no amount)",
    ),
    rule=RULE,
    kind="typical",
)
