"""``paper-fig11-12``: coarticulation. Two straight lines of buttons that share their middle
button, (0.3, 0), learned by one network (the sequences of ``line-a`` and ``line-b``).

Learning runs to the stop condition or :data:`TRIALS` trials (no stop on a stall), on the paper's
setting (``PAPER``) and on the defaults, each with the smoothness term (``lambda_gain`` 3) and
without it (kappa = 0). Measured per seed: whether both lines are satisfied, the trials run, the
articulatory distance ``|x_a - x_b|`` between the two postures at the shared button, and the swap
test: how much each line's smoothness cost rises when its posture at the shared button is
replaced by the other line's (positive: its own posture fits its neighbours better); and
``trajopt``'s optimum of the two-sequence task (its lines are independent, each at one of many
local optima).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import learner, optimum, shown_seed, with_sequences
from workbench.figures import save_figure
from workbench.method import Solution
from workbench.metrics import Metrics, evaluate
from workbench.plants import capabilities
from workbench.plotting import draw_sequence
from workbench.registry import make
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task
from workbench.task import Task
from workbench.temporal import smoothness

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
        _coarticulation,
    ),
    stricter=Reading(
        "'Because of' as a counterfactual: at least 0.8 of the seeds coarticulate and with kappa = 0 the postures "
        "at the shared button are the same (median distance over the seeds satisfying both at most 0.1); partly "
        "supported if at least half coarticulate",
        _literal,
    ),
    looser=Reading(
        "The solutions are different, whatever the cause: at least half of the seeds satisfy both lines with "
        "postures more than 0.1 apart at the shared button (0.2 of them: partly supported)",
        _different,
    ),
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


TRIALS = 6000
"""Most learning trials at full size (the issue's: at 1500, 9 of 10 networks hit the cap)."""
SETTINGS = {"paper": dict(PAPER), "defaults": {}}
"""The learner's overrides: what the paper states (steepest descent, per-pass updates, one-posture
identification trials; the learning rate 1 and the rest ours), and the defaults."""
CONDITIONS = {  # name: (setting, lambda_gain; None keeps the setting's kappa, 3)
    "paper": ("paper", None),
    "paper, kappa = 0": ("paper", 0.0),
    "defaults": ("defaults", None),
    "defaults, kappa = 0": ("defaults", 0.0),
}
"""The conditions run: the reading's (``paper``) first, each setting with and without smoothness."""


def condition_overrides(name: str, quick: bool) -> dict:
    """The learner's overrides in condition ``name``: its setting, its kappa, at full size
    :data:`TRIALS` trials without a stop on a stall, and no recall recorded but the last (the
    study reads the final recall only; recalls every 25 trials took a third of the time)."""
    setting, kappa = CONDITIONS[name]
    size = {} if quick else {"trials": TRIALS, "patience": TRIALS}
    return SETTINGS[setting] | size | {"recall_every": TRIALS} | ({} if kappa is None else {"lambda_gain": kappa})


def final_metrics(task: Task, solution: Solution) -> Metrics:
    """The metrics of the final recall, ``solution.x``: its history cut to that last record (the
    study reads nothing else; evaluating 6000 trials per network took a quarter of the time)."""
    return evaluate(task, replace(solution, history=solution.history[-1:]))


def kappa_of(name: str) -> float:
    """``kappa`` (``lambda_gain``) in condition ``name``."""
    return float(make("sequential-network", **condition_overrides(name, quick=True)).params.lambda_gain)


def swap_raises(task: Task, xs: list[np.ndarray]) -> tuple[float, float]:
    """Per line, how much its smoothness ``1/2 sum_i |x_i - x_{i-1}|^2`` (articulatory units
    squared) rises when its posture at the shared button is replaced by the other line's: only the
    two steps adjacent to the shared button change. Positive: its own posture fits its
    neighbours better than the other line's does. With ``d`` the move from its own posture
    ``x_i`` to the other's, the rise is ``|d|^2 + d . (2 x_i - x_{i-1} - x_{i+1})``: positive for
    almost any ``d`` much longer than the line's bend at the button, so between postures far
    apart the test says little that the distance does not; the comparison with kappa = 0 does."""
    steps = shared_steps(task)
    raises = []
    for k, (sequence, step) in enumerate(zip(task.sequences, steps)):
        own = np.asarray(xs[k], dtype=float)
        swapped = own.copy()
        swapped[step] = np.asarray(xs[1 - k])[steps[1 - k]]
        raises.append(float(smoothness(swapped, sequence.cyclic) - smoothness(own, sequence.cyclic)))
    return raises[0], raises[1]


def condition_rows(task: Task, name: str, seeds: list[int], solutions, metrics) -> pd.DataFrame:
    """One row per seed of condition ``name``: satisfied, trials run, the distance at the shared
    button, the two swap raises and whether the seed coarticulates (satisfied, more than
    :data:`DIFFERENT` apart, both raises positive)."""
    raises = np.array([swap_raises(task, s.x) for s in solutions]).reshape(len(seeds), 2)
    rows = pd.DataFrame(
        {
            "condition": name,
            "seed": seeds,
            "satisfied": [m.satisfied for m in metrics],
            "trials_run": [s.info["trials"] for s in solutions],
            "shared_distance": [shared_distance(task, s.x) for s in solutions],
            "swap_raise_a": raises[:, 0],
            "swap_raise_b": raises[:, 1],
            "max_error": [m.max_error for m in metrics],
            "smoothness": [m.smoothness for m in metrics],
        }
    )
    rows["different"] = rows.satisfied & (rows.shared_distance > DIFFERENT)
    rows["coarticulates"] = rows.different & (rows.swap_raise_a > 0) & (rows.swap_raise_b > 0)
    return rows


def rule_numbers(rows: pd.DataFrame, setting: str) -> dict[str, float]:
    """What :data:`RULE` reads, for ``setting`` (its condition with smoothness and its kappa = 0)."""
    smooth, flat = rows[rows.condition == setting], rows[rows.condition == f"{setting}, kappa = 0"]
    flat_distance = flat.shared_distance[flat.satisfied]
    return {
        "share coarticulating": float(smooth.coarticulates.mean()),
        "share coarticulating, kappa = 0": float(flat.coarticulates.mean()),
        "share different": float(smooth.different.mean()),
        "median distance, kappa = 0": float(np.median(flat_distance)) if len(flat_distance) else np.nan,
    }


def _distances_text(group: pd.DataFrame) -> str:
    """Every seed's distance in seed order, an unsatisfied seed's in parentheses."""
    return " ".join(f"{d:.3f}" if ok else f"({d:.3f})" for d, ok in zip(group.shared_distance, group.satisfied))


def ablation_table(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per condition: its settings, the trials run, how many seeds satisfy both lines,
    differ and coarticulate, the distances (median over the satisfied, and every seed's), the
    swap raises, and the reading's verdict on that setting beside its kappa = 0."""
    table = []
    for name, group in rows.groupby("condition", sort=False):
        setting, kappa = CONDITIONS[name]
        satisfied = group[group.satisfied]
        table.append(
            {
                "condition": name,
                "setting": setting,
                "kappa": kappa_of(name),
                "trials run (median)": float(group.trials_run.median()),
                "satisfied": int(group.satisfied.sum()),
                "different (> 0.1)": int(group.different.sum()),
                "coarticulating": int(group.coarticulates.sum()),
                "median distance, satisfied": float(satisfied.shared_distance.median()) if len(satisfied) else np.nan,
                "distance per seed ((unsatisfied))": _distances_text(group),
                "median smaller swap raise, satisfied": float(
                    np.minimum(satisfied.swap_raise_a, satisfied.swap_raise_b).median()
                )
                if len(satisfied)
                else np.nan,
                "verdict by the reading": RULE.reading.judge(rule_numbers(rows, setting)) if kappa is None else "",
            }
        )
    return pd.DataFrame(table)


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = lines_task()
    runs, frames = {}, []
    for name in CONDITIONS:
        solutions = learner(quick, **condition_overrides(name, quick)).solve_many(task, seeds)
        metrics = [final_metrics(task, s) for s in solutions]
        runs[name] = solutions
        frames.append(condition_rows(task, name, seeds, solutions, metrics))
    rows = pd.concat(frames, ignore_index=True)
    best = optimum(task, quick)
    trajopt_distance = shared_distance(task, best.solution.x)
    paper = rows[rows.condition == "paper"].reset_index(drop=True)
    numbers = rule_numbers(rows, "paper")
    ablations = ablation_table(rows)
    measures = [
        Measure.share("both lines satisfied (paper's setting)", paper.satisfied),
        Measure.of("trials run (paper's setting)", paper.trials_run),
        Measure.of(
            "articulatory distance between the postures at (0.3, 0), seeds satisfying both",
            paper.shared_distance.where(paper.satisfied),
            optimum=trajopt_distance,
        ),
        Measure.of(
            "smaller swap raise of the two lines (articulatory units squared), seeds satisfying both",
            np.minimum(paper.swap_raise_a, paper.swap_raise_b).where(paper.satisfied),
        ),
        Measure.share("coarticulating (satisfied, > 0.1 apart, own postures fit better)", paper.coarticulates),
        Measure.share("coarticulating with kappa = 0", rows[rows.condition == "paper, kappa = 0"].coarticulates),
        Measure.of("smoothness of the recall", paper.smoothness, optimum=best.metrics.smoothness),
    ]
    table = ablations.set_index("condition")
    verdict = (
        f"On the paper's setting {int(paper.satisfied.sum())} of {len(seeds)} seeds satisfy both lines in "
        f"{paper.trials_run.median():.0f} trials (median), {int(paper.coarticulates.sum())} coarticulate "
        f"(postures more than {DIFFERENT} apart, each fitting its own line better), "
        f"{table.loc['paper, kappa = 0', 'coarticulating']} with kappa = 0. On the defaults "
        f"{table.loc['defaults', 'satisfied']} satisfy, {table.loc['defaults', 'coarticulating']} coarticulate "
        f"and {table.loc['defaults, kappa = 0', 'coarticulating']} with kappa = 0, whose postures are "
        f"{table.loc['defaults, kappa = 0', 'median distance, satisfied']:.3f} apart against "
        f"{table.loc['defaults', 'median distance, satisfied']:.3f} (medians over the satisfied; the "
        f"reading's verdict there: {table.loc['defaults', 'verdict by the reading']}). Trajopt's "
        f"optimum: {trajopt_distance:.3f} apart."
    )
    headline = (
        f"{int(paper.coarticulates.sum())}/{len(seeds)} coarticulate, {int(paper.satisfied.sum())} satisfied "
        f"(paper's setting); defaults {table.loc['defaults', 'coarticulating']}, kappa = 0 "
        f"{table.loc['defaults, kappa = 0', 'coarticulating']}"
    )
    params = {
        "paper": SETTINGS["paper"],
        "defaults": {},
        "kappa = 0": {"lambda_gain": 0.0},
        "learner, paper's setting": learner(quick, **condition_overrides("paper", quick)).param_dict(),
    }
    data = figure_data(task, seeds, rows, runs["paper"], best)
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


def figure_data(task: Task, seeds: list[int], rows: pd.DataFrame, solutions, best) -> dict[str, np.ndarray]:
    """What Figures 11-12 draw: the postures of the seed of median distance among the paper's
    setting's satisfied seeds (``learner_k``, all seeds if none is), trajopt's (``trajopt_k``),
    and every condition's per-seed distances, satisfaction, coarticulation and smaller swap raise
    (conditions x seeds, in the order of ``conditions``)."""
    paper = rows[rows.condition == "paper"]
    if paper.satisfied.any():
        shown, which = shown_seed(
            paper.shared_distance.where(paper.satisfied), seeds, "the distance over the seeds satisfying both"
        )
    else:
        shown, which = shown_seed(paper.shared_distance, seeds, "the distance over all seeds (none satisfies both)")
    grid = {
        column: np.stack([rows[rows.condition == name][column].to_numpy() for name in CONDITIONS])
        for column in ("shared_distance", "satisfied", "coarticulates")
    }
    smaller = np.stack(
        [
            np.minimum(*(rows[rows.condition == name][c].to_numpy() for c in ("swap_raise_a", "swap_raise_b")))
            for name in CONDITIONS
        ]
    )
    return {
        "which": np.array(which),
        "distance": np.array(paper.shared_distance.iloc[shown]),
        "trajopt_distance": np.array(shared_distance(task, best.solution.x)),
        "conditions": np.array(list(CONDITIONS)),
        "distances": grid["shared_distance"],
        "satisfied": grid["satisfied"].astype(bool),
        "coarticulates": grid["coarticulates"].astype(bool),
        "smaller_swap_raise": smaller,
        **{f"learner_{k}": np.asarray(x) for k, x in enumerate(solutions[shown].x)},
        **{f"trajopt_{k}": np.asarray(x) for k, x in enumerate(best.solution.x)},
    }


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figures 11 and 12: each line's recalled postures on the paper's setting (``learner_k``,
    steps x dof, of the seed ``which`` names) beside trajopt's (``trajopt_k``), the postures at the
    shared button in red; below, every seed's distance at the shared button and its smaller swap
    raise per condition (filled: satisfied; ringed: coarticulating)."""
    task = lines_task()
    figure = Figure(figsize=(13, 7.6), layout="constrained")
    top, bottom = figure.subfigures(2, 1)
    axes = top.subplots(1, 4).ravel()
    for k, (sequence, steps) in enumerate(zip(task.sequences, shared_steps(task))):
        learned, best = data[f"learner_{k}"], data[f"trajopt_{k}"]
        draw_sequence(axes[k], task, sequence, learned, f"learner (paper's setting), {sequence.name}")
        draw_sequence(axes[2 + k], task, sequence, best, f"trajopt, {sequence.name}")
        for ax, x in ((axes[k], learned), (axes[2 + k], best)):
            for line in capabilities(task.plant).link_points(x[steps]):
                ax.plot(line[:, 0], line[:, 1], "-", color="crimson", lw=2.4, alpha=0.8)
    top.suptitle(
        f"Figures 11-12: the shared button (0.3, 0), in red, reached with postures {data['distance']:.3f} "
        f"apart by the learner, {data['trajopt_distance']:.3f} by trajopt\nlearner: {data['which']}",
        fontsize=10,
    )
    left, right = bottom.subplots(1, 2)
    _draw_per_seed(left, data, data["distances"], "distance |x_a - x_b| at the shared button", log=True)
    left.axhline(DIFFERENT, color="k", ls=":", label=f"different: > {DIFFERENT}")
    left.legend(fontsize=7, loc="lower right")
    _draw_per_seed(right, data, data["smaller_swap_raise"], "smaller swap raise of the two lines (units²)")
    right.axhline(0, color="k", ls=":")
    bottom.suptitle(
        "Every seed per condition: filled, both lines satisfied; ringed, coarticulating (satisfied, "
        "> 0.1 apart, each line's own posture fits its neighbours better)",
        fontsize=9,
    )
    return save_figure(figure, figures / "fig11_12_lines")


def _draw_per_seed(ax, data: dict[str, np.ndarray], values: np.ndarray, label: str, log: bool = False) -> None:
    """``values`` (conditions x seeds) as one column of points per condition, spread sideways by
    seed: filled where the seed satisfies both lines, ringed where it coarticulates."""
    conditions = [str(c) for c in data["conditions"]]
    for c, (row, satisfied, ringed) in enumerate(zip(values, data["satisfied"], data["coarticulates"])):
        x = c + np.linspace(-0.25, 0.25, len(row))
        ax.scatter(x[satisfied], row[satisfied], s=22, color=f"C{c}")
        ax.scatter(x[~satisfied], row[~satisfied], s=22, facecolors="none", edgecolors=f"C{c}")
        ax.scatter(x[ringed], row[ringed], s=90, facecolors="none", edgecolors="k", lw=0.8)
    ax.set_xticks(range(len(conditions)), conditions, fontsize=8)
    if log:
        ax.set_yscale("log")
    else:
        ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_ylabel(label, fontsize=8)
    ax.grid(alpha=0.3)


STUDY = PaperStudy(
    name="paper-fig11-12",
    figure="Figs. 11-12",
    claim="the button at the medial position is at the same position in Cartesian space. However, "
    "because of the smoothness constraint, the inverse kinematic solutions found by the network "
    "are different in the two figures. This is an example of coarticulation",
    short_claim="One button in two contexts: smoothness gives different postures, coarticulation.",
    measured="per seed, to the stop condition or 6000 trials: both lines satisfied, the articulatory distance "
    "between the two postures at the shared button, and the swap test (does each line's posture there fit "
    "its own neighbours better than the other line's?); with and without the smoothness term",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "kappa = 0 (lambda_gain = 0: no smoothness term), on the paper's setting and on the defaults",
        "the defaults (momentum 0.9, per-trial updates, ten-posture identification trials)",
    ),
    rule=RULE,
)
