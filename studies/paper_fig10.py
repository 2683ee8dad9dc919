"""``paper-fig10``: generalisation. After learning ``cyclic-square``, the same network learns the
square with every button moved down by a shift (:data:`SHIFTS`; 0.2 is ``shifted-square``), a new
sequence with its own plan vector.

On the paper's setting (``PAPER``: steepest descent) and with momentum 0.5 and 0.9 (one network per
seed for each): the error per trial over the first :data:`CURVE` trials on the shifted sequence
(the paper: after 5 trials it has "nearly found a solution"), and the trials to tolerance, after
``cyclic-square`` and from scratch (a fresh network of the same seed, whose forward model is the
same: identification comes first from the seed).
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import (
    error_curve,
    learner,
    shown_seed,
    trial_postures,
    trial_records,
)
from workbench.constraints import TargetConstraint
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task
from workbench.task import Sequence, Task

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
NUMBERS = {
    "error": f"median error on trial {AFTER} after the first, shift {{:g}}",
    "warm": "median trials to tolerance after the first, shift {:g}",
    "scratch": "median trials to tolerance from scratch, shift {:g}",
    "faster": "share faster after the first, shift {:g}",
}
"""The names of the numbers the rule reads, per shift."""


def number(numbers, name: str, shift: float) -> float:
    """The rule's number ``name`` (:data:`NUMBERS`) at ``shift``."""
    return numbers[NUMBERS[name].format(shift)]


def _faster(numbers, shift: float, paired: bool = False) -> bool:
    """At ``shift``: learning time decreases, the median trials to tolerance after the first
    sequence below the one from scratch (with ``paired``: fewer trials in :data:`PAIRED` of the seeds)."""
    if paired:
        return number(numbers, "faster", shift) >= PAIRED
    return number(numbers, "warm", shift) < number(numbers, "scratch", shift)


def _holds(numbers, shift: float, nearly: float, paired: bool = False) -> bool:
    """At ``shift``: learning time decreases (:func:`_faster`) and the median error on trial 5
    after the first sequence is within ``nearly`` times the tolerance."""
    return _faster(numbers, shift, paired) and number(numbers, "error", shift) <= nearly * TOLERANCE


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
        _reading,
    ),
    stricter=Reading(
        "at every shift the system has found a solution on trial 5 (median error within the tolerance, 0.01) and "
        "at least 0.8 of the seeds learn in fewer trials than from scratch; partly supported if our reading supports",
        _stricter,
    ),
    looser=Reading(
        "at some shift learning time decreases and the median error on trial 5 is within 10 x the tolerance (0.1); "
        "partly supported if learning time decreases at some shift",
        _looser,
    ),
)
"""Written from the paper's words before the runs of issue 16: "learning time for the second
sequence should decrease ... After only 5 learning trials on the second sequence, the system has
nearly found a solution"."""


MOMENTA = (0.0, 0.5, 0.9)
"""Momentum of the learning trials: 0 is the paper's steepest descent, 0.9 the defaults'."""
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
"""At reduced size: fewer trials (a fresh network with momentum 0 needs about 500 to reach the
tolerance, so from scratch it does not), and momentum 0 and 0.9 only."""


def momenta(quick: bool) -> tuple[float, ...]:
    """The momenta run: :data:`MOMENTA`, or its ends at reduced size."""
    return (MOMENTA[0], MOMENTA[-1]) if quick else MOMENTA


RECORDED = {"recall_every": 10_000}
"""No recall in the histories but the last: the study reads the learning trials (recalls every
25 trials took a third of the time)."""
TO_TOLERANCE = {"stop_error": 0.9}
"""On the shifted square, learning stops once every step is within 0.9 of the tolerance (the
default goes on to 0.2 of it): what the study measures, the first 20 trials and the first within
the tolerance, is the same, and the runs are shorter."""


def overrides(momentum: float, quick: bool) -> dict:
    """The learner's overrides: the paper's setting with ``momentum`` (0: the paper's own), with
    :data:`QUICK` at reduced size."""
    return dict(PAPER) | {"momentum": momentum} | RECORDED | (QUICK if quick else {})


def error_after(task, solution, trial: int) -> float:
    """The learning error on trial ``trial`` (the last one if learning stopped earlier)."""
    curve = error_curve(task, solution)
    return float(curve[min(trial, len(curve)) - 1])


def learning_measures(task: Task, solution) -> tuple[np.ndarray, float]:
    """The learning error on trials 1 .. :data:`CURVE`, held at its last value after learning
    stopped; and the first trial within the tolerance (:func:`~studies._paper.trials_to_tolerance`,
    NaN if none), from one evaluation of the learning trials."""
    curve = error_curve(task, solution)
    reached = np.flatnonzero(curve <= task.tolerance)
    first = float(trial_records(solution)[reached[0]].iteration) if reached.size else np.nan
    return np.array([curve[min(t, len(curve)) - 1] for t in range(1, CURVE + 1)]), first


def condition_rows(
    task: Task, shift: float, momentum: float, start: str, seeds: list[int], solutions, first_trials
) -> pd.DataFrame:
    """One row per seed: the condition, the trials the network spent on cyclic-square before
    (``first_trials``, NaN from scratch), the trials to tolerance (NaN: not within the trials
    run), the trials run and the errors on trials 1 .. :data:`CURVE`."""
    measured = [learning_measures(task, s) for s in solutions]
    errors = np.array([curve for curve, _ in measured])
    rows = pd.DataFrame(
        {
            "shift": shift,
            "momentum": momentum,
            "start": start,
            "seed": seeds,
            "trials_on_cyclic_square": first_trials,
            "trials_to_tolerance": [first for _, first in measured],
            "trials_run": [s.info["trials"] for s in solutions],
        }
    )
    return pd.concat([rows, pd.DataFrame(errors, columns=[f"error_trial_{t}" for t in range(1, CURVE + 1)])], axis=1)


def run_momentum(momentum: float, seeds: list[int], quick: bool) -> tuple[pd.DataFrame, dict]:
    """At ``momentum``: one network per seed learns ``cyclic-square``, then each shifted square
    (from a copy of it) up to :data:`TO_TOLERANCE`; fresh networks learn each shifted square
    likewise. The rows of both, and per shift the solutions after cyclic-square."""
    method = learner(quick, **overrides(momentum, quick), warm_start=True)
    first_trials = [s.info["trials"] for s in method.solve_many(load_task("cyclic-square"), seeds)]
    method.params = replace(method.params, **TO_TOLERANCE)
    frames, warm = [], {}
    for shift in SHIFTS:
        task = shifted_task(shift)
        warm[shift] = copy.deepcopy(method).solve_many(task, seeds)
        cold = learner(quick, **overrides(momentum, quick), **TO_TOLERANCE).solve_many(task, seeds)
        frames += [
            condition_rows(task, shift, momentum, STARTS[0], seeds, warm[shift], first_trials),
            condition_rows(task, shift, momentum, STARTS[1], seeds, cold, np.nan),
        ]
    return pd.concat(frames, ignore_index=True), warm


def _reached(values) -> np.ndarray:
    """Trials to tolerance with a seed that never got there counted as infinitely many."""
    return np.nan_to_num(np.asarray(values, dtype=float), nan=np.inf)


def rule_numbers(rows: pd.DataFrame, momentum: float = 0.0) -> dict[str, float]:
    """What :data:`RULE` reads, at ``momentum``: per shift the median error on trial 5 after
    cyclic-square, the median trials to tolerance after it and from scratch, and the share of
    seeds faster after it (fewer trials; a seed that never reaches tolerance takes infinitely many)."""
    numbers = {}
    for shift in SHIFTS:
        here = rows[(rows["shift"] == shift) & (rows.momentum == momentum)]
        warm, cold = here[here.start == STARTS[0]], here[here.start == STARTS[1]]
        warm_t, cold_t = _reached(warm.trials_to_tolerance), _reached(cold.trials_to_tolerance)
        measured = {
            "error": warm[f"error_trial_{AFTER}"].median(),
            "warm": np.median(warm_t),
            "scratch": np.median(cold_t),
            "faster": np.mean(warm_t < cold_t),
        }
        numbers |= {NUMBERS[name].format(shift): float(value) for name, value in measured.items()}
    return numbers


TABLED = (1, 2, 3, 4, 5, 10, 20)
"""The trials whose median error the ablation table gives (the rows give all 20)."""


def ablation_table(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per (momentum, shift): the median trials spent on cyclic-square first, the median
    error after it on the trials :data:`TABLED` and from scratch on trial 5, the median trials to
    tolerance of both (inf: most seeds never reached it), how many seeds reached it, and the share
    faster after cyclic-square."""
    table = []
    for (momentum, shift), group in rows.groupby(["momentum", "shift"], sort=False):
        warm, cold = group[group.start == STARTS[0]], group[group.start == STARTS[1]]
        row = {
            "momentum": momentum,
            "shift": shift,
            "trials on cyclic-square (median)": float(warm.trials_on_cyclic_square.median()),
        }
        row |= {f"error, trial {t}": float(warm[f"error_trial_{t}"].median()) for t in TABLED}
        row |= {f"from scratch: error, trial {AFTER}": float(cold[f"error_trial_{AFTER}"].median())}
        for name, runs in (("", warm), ("from scratch: ", cold)):
            row |= {
                f"{name}trials to tolerance": float(np.median(_reached(runs.trials_to_tolerance))),
                f"{name}seeds reaching it": int(runs.trials_to_tolerance.notna().sum()),
            }
        row["share faster"] = number(rule_numbers(rows, momentum), "faster", shift)
        table.append(row)
    return pd.DataFrame(table)


def reproduce(seeds: list[int], quick: bool) -> Finding:
    frames, warm = [], {}
    for momentum in momenta(quick):
        rows, warm[momentum] = run_momentum(momentum, seeds, quick)
        frames.append(rows)
    rows = pd.concat(frames, ignore_index=True)
    numbers = rule_numbers(rows)
    paper = rows[rows.momentum == 0.0]
    measures = []
    for shift in SHIFTS:
        here = paper[paper["shift"] == shift]
        warm_rows, cold_rows = here[here.start == STARTS[0]], here[here.start == STARTS[1]]
        measures += [
            Measure.of(
                f"error on trial {AFTER}, shift {shift:g}, after cyclic-square", warm_rows[f"error_trial_{AFTER}"]
            ),
            Measure.of(f"error on trial {AFTER}, shift {shift:g}, from scratch", cold_rows[f"error_trial_{AFTER}"]),
            Measure.of(f"trials to tolerance, shift {shift:g}, after cyclic-square", warm_rows.trials_to_tolerance),
            Measure.of(f"trials to tolerance, shift {shift:g}, from scratch", cold_rows.trials_to_tolerance),
        ]
    errors = ", ".join(f"{number(numbers, 'error', s):.3f}" for s in SHIFTS)
    trials = ", ".join(f"{number(numbers, 'warm', s):.0f} against {number(numbers, 'scratch', s):.0f}" for s in SHIFTS)
    table = ablation_table(rows)
    furthest = table[table["shift"] == max(SHIFTS)].set_index("momentum")
    by_momentum = ", ".join(f"{furthest.loc[m, f'error, trial {AFTER}']:.3f} at momentum {m:g}" for m in momenta(quick))
    readings = "; ".join(f"momentum {m:g}: {RULE.reading.judge(rule_numbers(rows, m))}" for m in momenta(quick)[1:])
    verdict = (
        f"On the paper's setting (steepest descent), after cyclic-square, the median error on trial {AFTER} "
        f"of the square shifted down by {', '.join(f'{s:g}' for s in SHIFTS)} is {errors} ('nearly': within "
        f"{NEARLY * TOLERANCE:g}); trials to tolerance {trials} from scratch (medians). At shift "
        f"{max(SHIFTS):g} the error on trial {AFTER} is {by_momentum} (the reading's verdict with {readings})."
    )
    faster = sum(_faster(numbers, s) for s in SHIFTS)
    headline = (
        f"trial-{AFTER} error {errors} at shifts {', '.join(f'{s:g}' for s in SHIFTS)} ('nearly' "
        f"{NEARLY * TOLERANCE:g}); faster than scratch at {faster}/{len(SHIFTS)}"
    )
    params = {
        "learner, paper's setting": learner(quick, **overrides(0.0, quick)).param_dict(),
        "on the shifted squares": TO_TOLERANCE,
        "momentum ablations": {"momentum": list(momenta(quick)[1:])},
    }
    data = figure_data(rows, warm[0.0], seeds, momenta(quick))
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=table, params=params)


def figure_data(rows: pd.DataFrame, warm: dict, seeds: list[int], run: tuple[float, ...]) -> dict[str, np.ndarray]:
    """What Figure 10 draws: per shift, the postures (n, dof) on trial 5 after cyclic-square of the
    seed of median error on that trial (paper's setting; ``which`` names it, its trial and error);
    and the errors on trials 1 .. :data:`CURVE`, ``curves`` (momenta ``run`` x shifts x starts x
    seeds x trials)."""
    postures, which, trial, error = [], [], [], []
    for shift in SHIFTS:
        task = shifted_task(shift)
        here = rows[(rows.momentum == 0.0) & (rows["shift"] == shift) & (rows.start == STARTS[0])]
        k, words = shown_seed(here[f"error_trial_{AFTER}"], seeds, f"the error on trial {AFTER}")
        recorded = trial_postures(warm[shift][k])
        trial.append(min(AFTER, max(recorded)))
        postures.append(recorded[trial[-1]])
        which.append(words)
        error.append(error_after(task, warm[shift][k], trial[-1]))
    columns = [f"error_trial_{t}" for t in range(1, CURVE + 1)]
    curves = np.array(
        [
            [
                [
                    rows[(rows.momentum == m) & (rows["shift"] == s) & (rows.start == start)][columns].to_numpy()
                    for start in STARTS
                ]
                for s in SHIFTS
            ]
            for m in run
        ]
    )
    return {
        "shifts": np.array(SHIFTS),
        "momenta": np.array(run),
        "starts": np.array(STARTS),
        "postures": np.array(postures),
        "which": np.array(which),
        "trial": np.array(trial),
        "error": np.array(error),
        "curves": curves,
    }


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 10: per shift, one seed's postures on trial 5 after cyclic-square (paper's setting),
    and below it the median error over seeds on trials 1 .. 20 per momentum, after cyclic-square
    (solid) and from scratch (dashed), with 'nearly' (3 x the tolerance) and the tolerance."""
    shifts = [float(s) for s in data["shifts"]]
    figure = Figure(figsize=(13, 8), layout="constrained")
    axes = figure.subplots(2, len(shifts))
    for c, shift in enumerate(shifts):
        task = shifted_task(shift)
        draw_sequence(
            axes[0, c],
            task,
            task.sequences[0],
            data["postures"][c],
            f"shift {shift:g}, trial {data['trial'][c]}: error {data['error'][c]:.3f}",
        )
        axes[0, c].text(0.02, 0.02, str(data["which"][c]), transform=axes[0, c].transAxes, fontsize=6, wrap=True)
        ax = axes[1, c]
        trials = np.arange(1, data["curves"].shape[-1] + 1)
        for m, momentum in enumerate(data["momenta"]):
            for start, style in zip(range(len(data["starts"])), ("-", "--")):
                ax.plot(
                    trials,
                    np.median(data["curves"][m, c, start], axis=0),
                    style,
                    color=f"C{m}",
                    label=f"momentum {momentum:g}, {data['starts'][start]}",
                )
        ax.axhline(NEARLY * TOLERANCE, color="crimson", ls=":", label=f"'nearly': {NEARLY:g} x tolerance")
        ax.axhline(TOLERANCE, color="k", ls=":", label="tolerance")
        ax.axvline(AFTER, color="grey", lw=0.8)
        ax.set_yscale("log")
        ax.set_xticks([1, 5, 10, 15, 20])
        ax.set_xlabel(f"learning trial on the square shifted down by {shift:g}", fontsize=8)
        ax.set_ylabel("largest step error, median over seeds", fontsize=8)
        ax.grid(alpha=0.3)
    handles, labels = axes[1, 0].get_legend_handles_labels()
    figure.legend(handles, labels, fontsize=7, loc="outside lower center", ncol=4)
    figure.suptitle(
        "Figure 10: learning a shifted sequence after cyclic-square (top: paper's setting, the seed of "
        "median error on trial 5)",
        fontsize=10,
    )
    return save_figure(figure, figures / "fig10_shifted")


STUDY = PaperStudy(
    name="paper-fig10",
    figure="Fig. 10",
    claim="It was expected that the previous learning should generalize, so that learning time for the "
    "second sequence should decrease ... After only 5 learning trials on the second sequence, the "
    "system has nearly found a solution.",
    short_claim="Earlier learning generalises: after 5 trials a shifted sequence is nearly solved.",
    measured="error on trials 1-20 and trials to tolerance on the square shifted down by 0.05, 0.1 and 0.2, after "
    "cyclic-square and from scratch, with momentum 0 (the paper's steepest descent), 0.5 and 0.9",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "from scratch: a fresh network of the same seed learns the shifted square alone",
        "shifts of 0.05, 0.1 and 0.2 (the paper gives no amount)",
        "momentum 0.5 and 0.9 (the defaults')",
    ),
    rule=RULE,
)
