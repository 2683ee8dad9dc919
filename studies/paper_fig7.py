"""``paper-fig7``: many inverse kinematic solutions for one target, found by one network.

The paper's Figure 7 shows postures "found by the network for the same target point embedded in
different sequences". Here one network per seed learns the :data:`CONTEXTS`: four sequences of
five buttons 0.1 apart along lines through the target (0.3, 0) at 0, 45, 90 and 135 degrees (the
first and third are ``line-a`` and ``line-b``), the target the third button of each.

Protocol: :func:`studies._protocol.protocol` (PAPER at the calibrated alpha, the one learning rate
of the reproduction, not chosen here), :data:`CAP` trials (a trial is one sequence; four trials
make a pass and one update) with no stop on a stall. "Learned" is what the claim presupposes: the
network performs all four sequences in recall within the task's tolerance (the four contexts
performed; a posture at the target of a sequence the network does not perform is no solution
"found for the target embedded in" that sequence). The learned share is measured at the cap and
at twice the cap (the same runs continued, all seeds). The claim is existential (CLAIM_KINDS:
"the system ... can find different solutions that are appropriate for different temporal
contexts"), judged on the learned seeds only: the most distinct postures (greedily grouped: a
posture more than :data:`DIFFERENT` articulatory units from every one kept is a new one) that one
learned network takes at the target. Where fewer than half learned the framework makes it "not
testable under this protocol". The sensitivity table (alpha / 3, 3 alpha, momentum 0.9 off-paper)
runs the same measurement on the first 5 seeds. Beside it (ablation): the postures of separate
networks (``line-a`` and ``line-b`` learned alone under the protocol at the calibration's 1500
trials), pooled.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import sensitivity, setting_params, shown_seed
from studies._protocol import calibrate, protocol
from workbench.interface.registry import make
from workbench.measure.metrics import Metrics, evaluate
from workbench.measure.solution import Solution
from workbench.model.standard_tasks import load_task
from workbench.model.task import Task
from workbench.model.taskfile import task_from_dict
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

TARGET = np.array([0.3, 0.0])
ANGLES = (0, 45, 90, 135)
"""Degrees: the directions of the four lines through the target."""
MIDDLE = 2  # the target is the third button of every context
DIFFERENT = 0.1
"""Articulatory units (Euclidean, six units in [-1, 1]): postures further apart count as distinct."""
CAP, QUICK_CAP = 3000, 300
"""Learning trials (one sequence each; 750 passes at full size), no stop on a stall: the cap at which
the learned share is judged; the runs continue to twice the cap for the share there (ours: the paper
gives none; at 3000, 6000 and 12000 trials no network of 10 performed all four contexts, measured
once while writing this protocol)."""
SEPARATE = ("line-a", "line-b")
"""The separate-network ablation's contexts, one network each."""
SEPARATE_TRIALS = 1500
"""Their trials: the calibration's cap for one sequence learned alone."""
LEARNED = "the four contexts (sequences) performed in recall within tolerance"

MOST, MEDIAN_02, POOLED = (
    "most distinct postures at the target, one learned network",
    "median distinct postures at 0.2, learned networks",
    "distinct postures pooled over the learned networks",
)


def _reading(numbers) -> str:
    most = numbers[MOST]
    return "supported" if most >= 3 else "partly supported" if most >= 2 else "not supported"


def _stricter(numbers) -> str:
    return "supported" if numbers[MEDIAN_02] >= 3 else "not supported"


def _looser(numbers) -> str:
    pooled = numbers[POOLED]
    return "supported" if pooled >= 3 else "partly supported" if pooled >= 2 else "not supported"


RULE = Rule(
    reading=Reading(
        "existential, on the seeds that learned (all four sequences performed in recall within tolerance, "
        f"under the protocol, {CAP} trials): supported if at least one learned network takes >= 3 distinct "
        f"postures at the target (more than {DIFFERENT} articulatory units apart) across its four contexts "
        "(a wide variety); partly supported if the most is 2; not supported if every learned network takes "
        "one posture for all four",
        _reading,
    ),
    stricter=Reading(
        "typical: the median learned network takes >= 3 postures more than 0.2 apart",
        _stricter,
    ),
    looser=Reading(
        "the postures of all learned networks pooled: supported if >= 3 distinct, partly if 2",
        _looser,
    ),
)


def contexts() -> Task:
    """The four contexts as one task: five buttons 0.1 apart along each line of :data:`ANGLES`
    through :data:`TARGET`, the target the third."""

    def line(degrees: float) -> list[list[float]]:
        direction = np.array([np.cos(np.radians(degrees)), np.sin(np.radians(degrees))])
        return [[float(v) for v in TARGET + (k - MIDDLE) * 0.1 * direction] for k in range(5)]

    return task_from_dict(
        {
            "name": "fig7-contexts",
            "plant": "manipulator-1",
            "sequences": [{"name": f"line {a} deg", "targets": line(a)} for a in ANGLES],
        }
    )


def distinct(postures: np.ndarray, radius: float = DIFFERENT) -> list[int]:
    """Indices of postures that are each more than ``radius`` from every earlier kept one."""
    kept: list[int] = []
    for k, posture in enumerate(postures):
        if all(np.linalg.norm(posture - postures[i]) > radius for i in kept):
            kept.append(k)
    return kept


def _network_row(task: Task, seed: int, x: np.ndarray) -> dict:
    """One network's postures at the target across the contexts (``x``: contexts x dof) and what
    the rule counts of them."""
    error = np.linalg.norm(task.plant.fk(x) - TARGET, axis=1)
    reached, near = error <= task.tolerance, error <= 5 * task.tolerance
    pairs = [np.linalg.norm(a - b) for i, a in enumerate(x) for b in x[:i]]
    return {
        "seed": seed,
        "contexts_reached": int(reached.sum()),
        "largest_error_at_target": float(error.max()),
        "distinct_reached": len(distinct(x[reached])),
        "distinct_reached_0.2": len(distinct(x[reached], 0.2)),
        "distinct_within_5_tolerances": len(distinct(x[near])),
        "distinct_all": len(distinct(x)),
        "distinct_all_0.2": len(distinct(x, 0.2)),
        "largest_distance": float(max(pairs)),
        "smallest_distance": float(min(pairs)),
        **{f"error_{a}deg": float(e) for a, e in zip(ANGLES, error)},
    }


def recall_at(task: Task, solution: Solution, trials: int) -> tuple[list[np.ndarray], Metrics]:
    """The network's recall after ``trials`` trials (its last recall record by then, or its
    final recall if it stopped by then) and its metrics: the answer at a cap when the run went on
    past it (``recall_every`` the cap)."""
    if solution.info["trials"] <= trials:
        record = solution.history[-1]
    else:
        record = [r for r in solution.history if r.kind == "recall" and r.iteration <= trials][-1]
    x = [np.asarray(v) for v in record.x]
    return x, evaluate(task, replace(solution, x=tuple(x), history=[record]))


def runs(task: Task, seeds: list[int], overrides: dict, cap: int, twice: bool) -> tuple[list, list, list[bool]]:
    """One network per seed learning ``task`` under ``overrides`` to ``cap`` trials (to twice it if
    ``twice``, with a recall at the cap): per seed its recall and metrics at the cap, and whether
    it performs the task at twice the cap (at the cap if not ``twice``)."""
    end = 2 * cap if twice else cap
    method = make("sequential-network", **overrides | {"trials": end, "patience": end, "recall_every": cap})
    solutions = method.solve_many(task, seeds)
    at_cap = [recall_at(task, s, cap) for s in solutions]
    later = [evaluate(task, replace(s, history=s.history[-1:])).satisfied for s in solutions]
    return [x for x, _ in at_cap], [m for _, m in at_cap], later


def _separate(seeds: list[int], quick: bool) -> dict:
    """The separate-network ablation: ``line-a`` and ``line-b`` learned by separate networks under the
    protocol, one per line and seed (:data:`SEPARATE_TRIALS`); distinct postures at the target
    among those performing their line, pooled over the networks."""
    trials = QUICK_CAP if quick else SEPARATE_TRIALS
    found = []
    for name in SEPARATE:
        task = load_task(name)
        xs, metrics, _ = runs(task, seeds, protocol(), trials, twice=False)
        found += [x[0][MIDDLE] for x, m in zip(xs, metrics) if m.satisfied]
    found = np.array(found).reshape(-1, 6)
    return {
        "protocol": f"separate networks ({' and '.join(SEPARATE)} alone, protocol, {trials} trials)",
        "networks": 2 * len(seeds),
        "postures_reaching_target": len(found),
        "distinct_pooled": len(distinct(found)),
        "distinct_pooled_0.2": len(distinct(found, 0.2)),
    }


def measured(task: Task, seeds: list[int], overrides: dict, cap: int, twice: bool):
    """The key measurement under ``overrides``: the per-seed table (:func:`_network_row`, with
    ``learned`` and, if ``twice``, ``learned_at_twice_cap``), the postures at the target
    (contexts x dof) per seed, and the rule's numbers over the learned seeds."""
    xs, metrics, later = runs(task, seeds, overrides, cap, twice)
    postures = [np.array([np.asarray(x[j])[MIDDLE] for j in range(len(ANGLES))]) for x in xs]
    rows = pd.DataFrame(
        [
            _network_row(task, seed, x) | {"sequences_error": m.max_error, "learned": m.satisfied}
            for seed, x, m in zip(seeds, postures, metrics)
        ]
    )
    if twice:
        rows["learned_at_twice_cap"] = later
    learned = [p for p, ok in zip(postures, rows.learned) if ok]
    numbers = {
        MOST: float(rows.distinct_all[rows.learned].max()) if learned else np.nan,
        MEDIAN_02: float(rows["distinct_all_0.2"][rows.learned].median()) if learned else np.nan,
        POOLED: float(len(distinct(np.concatenate(learned)))) if learned else np.nan,
    }
    return rows, postures, numbers


def _figure(rows: pd.DataFrame) -> str:
    """The key figure in words: the learned share and the most distinct postures among them."""
    learned = rows[rows.learned]
    most = f"{learned.distinct_all.max():.0f}" if len(learned) else "none learned"
    return (
        f"{int(rows.learned.sum())}/{len(rows)} perform all four; most distinct postures, learned: {most}; "
        f"median largest step error {rows.sequences_error.median():.3f}"
    )


def _pooled(task: Task, rows: pd.DataFrame, postures: list, protocol: str) -> dict:
    """The ablation row of a one-network protocol: postures reaching the target, the distinct
    ones pooled over the networks, and the median per network."""
    reached = np.array(
        [
            p
            for x in postures
            for p, e in zip(x, np.linalg.norm(task.plant.fk(x) - TARGET, axis=1))
            if e <= task.tolerance
        ]
    ).reshape(-1, 6)
    return {
        "protocol": protocol,
        "networks": len(rows),
        "postures_reaching_target": len(reached),
        "distinct_pooled": len(distinct(reached)),
        "distinct_pooled_0.2": len(distinct(reached, 0.2)),
        "median_distinct_per_network": float(rows.distinct_reached.median()),
        "networks_performing_all_four": int(rows.learned.sum()),
    }


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = contexts()
    cap = QUICK_CAP if quick else CAP
    overrides = protocol()
    rows, postures, numbers = measured(task, seeds, overrides, cap, twice=True)
    learned = Learned.of(LEARNED, rows.learned, f"{cap} trials", at_twice_cap=float(rows.learned_at_twice_cap.mean()))

    def measure(variant: dict, few: list[int]):
        variant_rows, _, variant_numbers = measured(task, few, variant, cap, twice=False)
        return variant_numbers, float(variant_rows.learned.mean()), _figure(variant_rows)

    variants = sensitivity(measure, (numbers, learned.share, _figure(rows)), seeds)
    separate = _separate(seeds, quick)
    ablations = pd.DataFrame(
        [
            _pooled(
                task, rows, postures, f"one network per seed, four contexts, protocol, {cap} trials (the reading's)"
            ),
            separate | {"median_distinct_per_network": np.nan, "networks_performing_all_four": np.nan},
        ]
    )
    measures = [
        Measure.share(f"networks performing all four contexts at {cap} trials (learned)", rows.learned),
        Measure.share(f"networks performing all four contexts at {2 * cap} trials", rows.learned_at_twice_cap),
        Measure.of("contexts (of 4) in which the recall reaches the target", rows.contexts_reached),
        Measure.of(
            f"distinct postures (> {DIFFERENT} apart) at the target, learned networks",
            rows.distinct_all.where(rows.learned),
        ),
        Measure.of(f"distinct postures (> {DIFFERENT} apart) at the target's step, all networks", rows.distinct_all),
        Measure.of("largest articulatory distance between two contexts' postures", rows.largest_distance),
        Measure.of("largest step error over the four sequences (recall)", rows.sequences_error),
    ]
    n, k = len(seeds), int(rows.learned.sum())
    judged = (
        f"on them the most distinct postures one network takes at (0.3, 0) is {numbers[MOST]:.0f} (more than "
        f"{DIFFERENT} apart; pooled over them {numbers[POOLED]:.0f})"
        if k
        else "so no network's postures can be judged"
    )
    testable = (
        ""
        if learned.testable
        else (
            " Fewer than half learned, so the claim is not testable under this protocol: the networks do not "
            "learn the four contexts, which says nothing of their postures."
        )
    )
    verdict = (
        f"Learned: {k} of {n} networks perform all four contexts in recall within tolerance at {cap} trials "
        f"(the protocol, alpha = {calibrate().alpha:g}), {int(rows.learned_at_twice_cap.sum())} at {2 * cap}; "
        f"{judged}.{testable} Unlearned networks reach the target in a median {rows.contexts_reached.median():.0f} "
        f"of 4 contexts (largest step error {rows.sequences_error.median():.3f}, median) with "
        f"{rows.distinct_all.median():.0f} distinct postures at the target's step across the four (median). "
        f"Separate networks, each learning one line (the separate-network ablation): "
        f"{separate['distinct_pooled']} distinct among {separate['postures_reaching_target']} performing their line."
    )
    headline = (
        f"{k}/{n} networks learn the four contexts in {cap} trials; separate networks, one per line "
        f"(an ablation): {separate['distinct_pooled']} distinct postures"
    )
    shown, which = shown_seed(rows.largest_distance, seeds, "the largest distance between two contexts' postures")
    data = {
        "which": np.array(which),
        "learned": np.array([k, n]),
        "postures": postures[shown],
        "errors": rows.loc[shown, [f"error_{a}deg" for a in ANGLES]].to_numpy(dtype=float),
    }
    params = setting_params(
        overrides | {"trials": 2 * cap, "patience": 2 * cap, "recall_every": cap},
        {"separate networks": protocol(trials=SEPARATE_TRIALS)},
    )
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


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 7 for the network ``which`` names: its posture at the target in each context
    (``postures``, contexts x 6 articulatory units; ``errors``, its endpoint's distance to the
    target), one panel per context, then all overlaid."""
    task = contexts()
    figure = Figure(figsize=(3.0 * (len(ANGLES) + 1), 3.4), layout="constrained")
    axes = figure.subplots(1, len(ANGLES) + 1, squeeze=False).ravel()
    for ax, sequence, x, error in zip(axes, task.sequences, data["postures"], data["errors"]):
        draw_sequence(ax, task, sequence, x[None, :], f"{sequence.name}: error {error:.3f}")
        ax.plot(*TARGET, "o", mfc="none", mec="crimson", ms=11, mew=1.5)
    draw_sequence(axes[-1], task, task.sequences[0], data["postures"], "all four overlaid")
    k, n = (int(v) for v in data["learned"])
    figure.suptitle(
        "Figure 7: one network's inverse kinematic solutions for (0.3, 0) in four sequences"
        + (f"; not learned (0 of {n} networks learned)" if k == 0 else "")
        + f"\n({data['which']})",
        fontsize=10,
    )
    return save_figure(figure, figures / "fig7_postures")


STUDY = PaperStudy(
    name="paper-fig7",
    figure="Fig. 7",
    claim="The system appears to have access to a wide variety of possible inverse kinematic solutions and "
    "can find different solutions that are appropriate for different temporal contexts. This is demonstrated "
    "by the postures shown earlier in Figure 7; they are in fact solutions found by the network for the same "
    "target point embedded in different sequences",
    short_claim="The network finds many postures for one target in different sequences.",
    measured="distinct postures one network takes at one target in four sequences through it",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "the separate-network ablation: 20 separate networks (line-a and line-b alone, protocol, 1500 trials), pooled",
    ),
    rule=RULE,
    kind="existential",
)
