"""``paper-fig11-12``: coarticulation. Two straight lines of buttons that share their middle
button, (0.3, 0), learned by one network (the sequences of ``line-a`` and ``line-b``).

Protocol: :func:`studies._protocol.protocol` (PAPER at the calibrated alpha, the reproduction's one
learning rate, not chosen here), :data:`CAP` trials (a trial is one line; two make a pass and one
update on the mean of their gradients) with no stop on a stall, with the smoothness term
(``lambda_gain`` 3) and without it (kappa = 0: the "because of the smoothness constraint" of the
claim). "Learned" is what the claim presupposes: both lines performed in recall within tolerance
at the cap; the runs with smoothness continue to twice the cap for the share learned there (all
seeds). Measured per seed: the articulatory distance ``|x_a - x_b|`` between the two postures at
the shared button, and the swap test: how much each line's smoothness cost rises when its posture
at the shared button is replaced by the other line's (positive: its own posture fits its
neighbours better); and ``trajopt``'s optimum of the two-sequence task.

The claim is judged as typical behaviour (CLAIM_KINDS: the median over the learned seeds): "because
of the smoothness constraint, the inverse kinematic solutions found by the network are different"
states a cause, what the smoothness term does to the solutions the network finds, not that some
network can happen to find different ones (a network without the term can too); the paper presents
it as the system's behaviour ("This is an example of coarticulation"). The median learned seed must
coarticulate (at least half of the learned seeds do), by a margin over the learned seeds at
kappa = 0. The sensitivity table (alpha / 3, 3 alpha, momentum 0.9 off-paper) runs both kappas
at the cap on the first 5 seeds.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import optimum, sensitivity, setting_params, shown_seed, with_sequences
from studies._protocol import calibrate, protocol
from studies.paper_fig7 import recall_at
from workbench.interface.registry import make
from workbench.measure.metrics import Metrics, evaluate
from workbench.measure.solution import Solution
from workbench.model.plants import capabilities
from workbench.model.standard_tasks import load_task
from workbench.model.task import Task
from workbench.model.temporal import smoothness
from workbench.paper.reproduction import LEARNED_QUORUM, Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

SHARED = np.array([0.3, 0.0])
DIFFERENT = 0.1
"""Articulatory distance (units of the [-1, 1] articulatory bounds) beyond which two postures
count as different: a tenth of the largest step the learned lines take is about this size."""


MAJORITY, SOME, MARGIN = 0.5, 0.2, 0.3
"""Shares of the learned seeds: the median learned seed (half), some of them, and the margin by
which the share with smoothness must exceed the share without it (kappa = 0) for the smoothness
constraint to be the cause."""

CO, CO_FLAT, DIFF, FLAT_DISTANCE = (
    "share coarticulating, learned seeds",
    "share coarticulating, learned seeds, kappa = 0",
    "share different, learned seeds",
    "median distance, learned seeds, kappa = 0",
)


def _coarticulation(numbers) -> str:
    """The reading: supported if at least :data:`MAJORITY` of the learned seeds coarticulate and
    that share exceeds the one of the learned seeds at kappa = 0 by :data:`MARGIN`; partly if at
    least :data:`SOME` do; not supported otherwise."""
    coarticulating = numbers[CO]
    if coarticulating >= MAJORITY and coarticulating - numbers[CO_FLAT] >= MARGIN:
        return "supported"
    return "partly supported" if coarticulating >= SOME else "not supported"


def _literal(numbers) -> str:
    """The stricter reading: nearly every learned seed coarticulates and without smoothness the
    postures at the shared button are the same."""
    if numbers[CO] >= 0.8 and numbers[FLAT_DISTANCE] <= DIFFERENT:
        return "supported"
    return "partly supported" if numbers[CO] >= MAJORITY else "not supported"


def _different(numbers) -> str:
    """The looser reading: the postures differ, whatever the cause."""
    different = numbers[DIFF]
    return "supported" if different >= MAJORITY else "partly supported" if different >= SOME else "not supported"


RULE = Rule(
    reading=Reading(
        "Typical (the median over the learned seeds), on the seeds that learned (both lines performed in recall "
        "within tolerance at the cap, 12000 trials, under the protocol). A learned seed coarticulates if its "
        "postures at the shared button are more than 0.1 apart and each line's own posture fits its neighbours "
        "better than the other line's: swapping it in raises the line's smoothness cost over the two steps "
        "adjacent to the shared button, for both lines. Supported if at least half of the learned seeds "
        "coarticulate and that share is at least 0.3 above the share of the learned seeds with kappa = 0 "
        "(lambda_gain = 0, no smoothness term): the smoothness constraint makes the difference; partly supported "
        "if at least 0.2 of the learned seeds coarticulate; not supported otherwise.",
        _coarticulation,
    ),
    stricter=Reading(
        "'Because of' as a counterfactual: at least 0.8 of the learned seeds coarticulate and with kappa = 0 the "
        "postures at the shared button are the same (median distance over the learned seeds at most 0.1); partly "
        "supported if at least half coarticulate",
        _literal,
    ),
    looser=Reading(
        "The solutions are different, whatever the cause: at least half of the learned seeds have postures more "
        "than 0.1 apart at the shared button (0.2 of them: partly supported)",
        _different,
    ),
)
"""From the paper's words: "because of the smoothness constraint, the inverse kinematic solutions
found by the network are different in the two figures"; issue 28 judges it on the learned seeds."""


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


CAP, QUICK_CAP = 12000, 300
"""Learning trials at which "learned" is judged (6000 passes through the two lines), no stop on a
stall; the runs with smoothness go on to twice it. Ours: the paper gives none. At 6000 trials
3 of 10 networks performed both lines, at 12000 5, at 18000 and 24000 4 (a network can drift out
of tolerance while it goes on learning): 12000 is where the share stops rising (measured once,
while writing this protocol, before the claim was judged)."""
KAPPAS = {"protocol": None, "protocol, kappa = 0": 0.0}
"""The conditions run (name: lambda_gain; None keeps the protocol's kappa, 3)."""
CONDITIONS = tuple(KAPPAS)


def cap_of(quick: bool) -> int:
    return QUICK_CAP if quick else CAP


def structural(quick: bool) -> dict:
    """The study's settings of the simulation: the cap, no stop on a stall, one recall at the cap
    (the study reads it and the final one; recalls every 25 trials took a third of the time)."""
    cap = cap_of(quick)
    return {"trials": cap, "patience": cap, "recall_every": cap}


def condition_overrides(name: str, quick: bool, base: dict | None = None) -> dict:
    """The learner's overrides in condition ``name`` on ``base`` (the protocol by default): its
    kappa, to the cap."""
    base = protocol(**structural(quick)) if base is None else base
    kappa = KAPPAS[name]
    return base | ({} if kappa is None else {"lambda_gain": kappa})


def final_metrics(task: Task, solution: Solution) -> Metrics:
    """The metrics of the final recall, ``solution.x``: its history cut to that last record
    (evaluating every trial's record per network took a quarter of the time)."""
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


def condition_rows(task: Task, name: str, seeds: list[int], solutions, cap: int, twice: bool) -> pd.DataFrame:
    """One row per seed of condition ``name`` at ``cap`` trials (:func:`recall_at`): learned (both
    lines performed), the distance at the shared button, the two swap raises and whether the seed
    coarticulates (learned, more than :data:`DIFFERENT` apart, both raises positive); with
    ``twice``, whether it performs both lines at the run's end, twice the cap."""
    at_cap = [recall_at(task, s, cap) for s in solutions]
    raises = np.array([swap_raises(task, x) for x, _ in at_cap]).reshape(len(seeds), 2)
    rows = pd.DataFrame(
        {
            "condition": name,
            "seed": seeds,
            "learned": [m.satisfied for _, m in at_cap],
            "shared_distance": [shared_distance(task, x) for x, _ in at_cap],
            "swap_raise_a": raises[:, 0],
            "swap_raise_b": raises[:, 1],
            "max_error": [m.max_error for _, m in at_cap],
            "smoothness": [m.smoothness for _, m in at_cap],
            "learned_at_twice_cap": [final_metrics(task, s).satisfied for s in solutions] if twice else np.nan,
        }
    )
    rows["different"] = rows.learned & (rows.shared_distance > DIFFERENT)
    rows["coarticulates"] = rows.different & (rows.swap_raise_a > 0) & (rows.swap_raise_b > 0)
    return rows


def _share(values: pd.Series) -> float:
    return float(values.mean()) if len(values) else np.nan


def rule_numbers(rows: pd.DataFrame) -> dict[str, float]:
    """What :data:`RULE` reads, over the learned seeds of each condition."""
    smooth, flat = (rows[(rows.condition == name) & rows.learned] for name in CONDITIONS)
    return {
        CO: _share(smooth.coarticulates),
        CO_FLAT: _share(flat.coarticulates),
        DIFF: _share(smooth.different),
        FLAT_DISTANCE: float(np.median(flat.shared_distance)) if len(flat) else np.nan,
    }


def run_conditions(task: Task, seeds: list[int], quick: bool, base: dict, twice: bool, judged_only: bool = False):
    """Both conditions on ``base`` (the protocol or a sensitivity variant's overrides) for
    ``seeds``: the per-seed table and, per condition, the solutions; with ``twice`` the run with
    smoothness goes on to twice the cap. With ``judged_only`` kappa = 0 is not run where fewer
    than half the seeds learned with smoothness (the claim is then not judged: not testable)."""
    cap, frames, runs = cap_of(quick), [], {}
    for name in CONDITIONS:
        overrides = condition_overrides(name, quick, base)
        longer = twice and KAPPAS[name] is None
        if longer:
            overrides = overrides | {"trials": 2 * cap, "patience": 2 * cap}
        runs[name] = make("sequential-network", **overrides).solve_many(task, seeds)
        frames.append(condition_rows(task, name, seeds, runs[name], cap, longer))
        if judged_only and frames[0].learned.mean() < LEARNED_QUORUM:
            break
    return pd.concat(frames, ignore_index=True), runs


def key_figure(rows: pd.DataFrame) -> str:
    """The key figure in words: learned and coarticulating with and without smoothness."""
    smooth, flat = (rows[rows.condition == name] for name in CONDITIONS)
    without = (
        f"kappa = 0: {int(flat.coarticulates.sum())} of {int(flat.learned.sum())}"
        if len(flat)
        else "kappa = 0 not run: fewer than half learned"
    )
    learned = f"{int(smooth.coarticulates.sum())} of {int(smooth.learned.sum())} learned coarticulate"
    return f"{learned} ({without}) of {len(smooth)} seeds"


def _distances_text(group: pd.DataFrame) -> str:
    """Every seed's distance in seed order, an unlearned seed's in parentheses."""
    return " ".join(f"{d:.3f}" if ok else f"({d:.3f})" for d, ok in zip(group.shared_distance, group.learned))


def ablation_table(rows: pd.DataFrame) -> pd.DataFrame:
    """One row per condition: its kappa, how many seeds learned both lines, differ and
    coarticulate, the distances (median over the learned, and every seed's), the swap raises."""
    table = []
    for name, group in rows.groupby("condition", sort=False):
        learned = group[group.learned]
        table.append(
            {
                "condition": name,
                "kappa": kappa_of(name),
                "learned": int(group.learned.sum()),
                "different (> 0.1)": int(group.different.sum()),
                "coarticulating": int(group.coarticulates.sum()),
                "median distance, learned": float(learned.shared_distance.median()) if len(learned) else np.nan,
                "distance per seed ((unlearned))": _distances_text(group),
                "median smaller swap raise, learned": float(
                    np.minimum(learned.swap_raise_a, learned.swap_raise_b).median()
                )
                if len(learned)
                else np.nan,
            }
        )
    return pd.DataFrame(table)


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = lines_task()
    cap = cap_of(quick)
    base = protocol(**structural(quick))
    rows, runs = run_conditions(task, seeds, quick, base, twice=True)
    best = optimum(task, quick)
    trajopt_distance = shared_distance(task, best.solution.x)
    smooth = rows[rows.condition == "protocol"].reset_index(drop=True)
    flat = rows[rows.condition == "protocol, kappa = 0"].reset_index(drop=True)
    numbers = rule_numbers(rows)
    learned = Learned.of(
        "both lines performed in recall within tolerance (with smoothness, kappa = 3)",
        smooth.learned,
        f"{cap} trials",
        at_twice_cap=float(smooth.learned_at_twice_cap.astype(float).mean()),
    )

    def measure(variant: dict, few: list[int]):
        variant_rows, _ = run_conditions(task, few, quick, variant, twice=False, judged_only=True)
        share = float(variant_rows[variant_rows.condition == "protocol"].learned.mean())
        return rule_numbers(variant_rows), share, key_figure(variant_rows)

    variants = sensitivity(measure, (numbers, learned.share, key_figure(rows)), seeds, **structural(quick))
    ablations = ablation_table(rows)
    measures = [
        Measure.share(f"both lines performed at {cap} trials (learned)", smooth.learned),
        Measure.share(f"both lines performed at {2 * cap} trials", smooth.learned_at_twice_cap.astype(bool)),
        Measure.of(
            "articulatory distance between the postures at (0.3, 0), learned seeds",
            smooth.shared_distance.where(smooth.learned),
            optimum=trajopt_distance,
        ),
        Measure.of(
            "smaller swap raise of the two lines (articulatory units squared), learned seeds",
            np.minimum(smooth.swap_raise_a, smooth.swap_raise_b).where(smooth.learned),
        ),
        Measure.share(
            "coarticulating (learned, > 0.1 apart, own postures fit better), all seeds", smooth.coarticulates
        ),
        Measure.share("coarticulating with kappa = 0, all seeds", flat.coarticulates),
        Measure.of("smoothness of the recall", smooth.smoothness, optimum=best.metrics.smoothness),
    ]
    k, n = int(smooth.learned.sum()), len(seeds)
    judged = (
        f"of them {int(smooth.coarticulates.sum())} coarticulate (share {numbers[CO]:.2f}: postures more than "
        f"{DIFFERENT} apart at the shared button, each fitting its own line better; the learned seeds' distances "
        f"{_distances_text(smooth[smooth.learned])}), against {int(flat.coarticulates.sum())} of the "
        f"{int(flat.learned.sum())} learned with kappa = 0 (share {numbers[CO_FLAT]:.2f})"
        if k
        else "none can be judged"
    )
    testable = (
        ""
        if learned.testable
        else " Fewer than half learned both lines, so the claim is not testable under this protocol."
    )
    on = smooth[smooth.learned]
    plainly = ""
    if k:
        median_co = bool(on.coarticulates.mean() >= 0.5)
        co = int(on.coarticulates.sum())
        plainly = (
            f" The median learned network {'does' if median_co else 'does not'} coarticulate (median distance "
            f"{on.shared_distance.median():.3f} among the learned); "
            + (
                f"the coarticulation found rests on {co} seed{'' if co == 1 else 's'}; "
                if 0 < co and not median_co
                else ""
            )
            + "kappa = 0 is compared on "
            f"{int(flat.learned.sum())} learned seed{'' if int(flat.learned.sum()) == 1 else 's'}."
        )
    verdict = (
        f"Learned: {k} of {n} networks perform both lines in recall at {cap} trials (the protocol, alpha = "
        f"{calibrate().alpha:g}), {int(smooth.learned_at_twice_cap.astype(bool).sum())} at {2 * cap}; {judged}."
        f"{plainly}{testable} Trajopt's optimum: {trajopt_distance:.3f} apart."
    )
    headline = (
        f"{k}/{n} learn both lines; {int(smooth.coarticulates.sum())} of them coarticulate; kappa = 0: "
        f"{int(flat.coarticulates.sum())} of {int(flat.learned.sum())}"
    )
    params = setting_params(
        base | {"trials": 2 * cap, "patience": 2 * cap},
        {"kappa = 0": condition_overrides("protocol, kappa = 0", quick, base)},
    )
    data = figure_data(task, seeds, rows, runs["protocol"], cap, best)
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        ablations=ablations,
        params=params,
        learned=learned,
        variants=variants,
        protocol=calibrate().record(),
    )


def figure_data(task: Task, seeds: list[int], rows: pd.DataFrame, solutions, cap: int, best) -> dict[str, np.ndarray]:
    """What Figures 11-12 draw: the postures at the cap of the seed of median distance among the
    protocol's learned seeds (``learner_k``, all seeds if none learned), trajopt's (``trajopt_k``),
    and every condition's per-seed distances, learned flags (``satisfied``), coarticulation and
    smaller swap raise (conditions x seeds, in the order of ``conditions``)."""
    paper = rows[rows.condition == "protocol"]
    if paper.learned.any():
        shown, which = shown_seed(
            paper.shared_distance.where(paper.learned), seeds, "the distance over the seeds that learned both"
        )
    else:
        shown, which = shown_seed(paper.shared_distance, seeds, "the distance over all seeds (none learned both)")
    grid = {
        column: np.stack([rows[rows.condition == name][column].to_numpy() for name in CONDITIONS])
        for column in ("shared_distance", "learned", "coarticulates")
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
        "satisfied": grid["learned"].astype(bool),
        "coarticulates": grid["coarticulates"].astype(bool),
        "smaller_swap_raise": smaller,
        **{f"learner_{k}": np.asarray(x) for k, x in enumerate(recall_at(task, solutions[shown], cap)[0])},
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
        draw_sequence(axes[k], task, sequence, learned, f"learner (protocol), {sequence.name}")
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
    _draw_per_seed(right, data, data["smaller_swap_raise"], "smaller swap raise of the two lines (articulatory units²)")
    right.axhline(0, color="k", ls=":")
    bottom.suptitle(
        "Every seed per condition: filled, both lines learned; ringed, coarticulating (learned, "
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
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size:  # room beyond the extreme points, so none is clipped at the frame
        low, high = finite.min(), finite.max()
        if log:
            ax.set_ylim(low / 1.6, high * 1.6)
        else:
            ax.set_ylim(low * 2.5 if low < 0 else -1e-3, high * 2.5 if high > 0 else 1e-3)
    ax.set_ylabel(label, fontsize=8)
    ax.grid(alpha=0.3)


STUDY = PaperStudy(
    name="paper-fig11-12",
    figure="Figs. 11-12",
    claim="the button at the medial position is at the same position in Cartesian space. However, "
    "because of the smoothness constraint, the inverse kinematic solutions found by the network "
    "are different in the two figures. This is an example of coarticulation",
    short_claim="One button in two contexts: smoothness gives different postures, coarticulation.",
    measured="per seed, at 12000 trials under the protocol: both lines learned, the articulatory distance "
    "between the two postures at the shared button, and the swap test (does each line's posture there fit "
    "its own neighbours better than the other line's?); with and without the smoothness term",
    reproduce=reproduce,
    draw=draw,
    ablations=("kappa = 0 (lambda_gain = 0: no smoothness term), under the protocol",),
    rule=RULE,
    kind="typical",
)
