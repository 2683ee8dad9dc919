"""``paper-fig7``: many inverse kinematic solutions for one target, found by one network.

The paper's Figure 7 shows postures "found by the network for the same target point embedded in
different sequences". Here one network per seed learns, under the paper's rule
(:data:`~methods.sequential_network.params.PAPER`), the :data:`CONTEXTS`: four sequences of five
buttons 0.1 apart along lines through the target (0.3, 0) at 0, 45, 90 and 135 degrees (the
first and third are ``line-a`` and ``line-b``), the target the third button of each. Measured
per network: in how many contexts its recall reaches the target (within the task's tolerance),
and how many distinct postures it takes there across those contexts (greedily grouped: a
posture more than :data:`DIFFERENT` articulatory units from every one kept is a new one).
Beside it (ablations): the same at the learner's defaults (momentum 0.9, ours), and the previous
measure, the postures of 20 separate networks (``line-a`` and ``line-b`` learned alone at the
defaults, one network per line and seed) pooled.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import learn, setting_params, shown_seed
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task
from workbench.task import Task
from workbench.taskfile import task_from_dict

TARGET = np.array([0.3, 0.0])
ANGLES = (0, 45, 90, 135)
"""Degrees: the directions of the four lines through the target."""
MIDDLE = 2  # the target is the third button of every context
DIFFERENT = 0.1
"""Articulatory units (Euclidean, six units in [-1, 1]): postures further apart count as distinct."""
TRIALS = 3000
"""Learning trials (ours: the paper gives none; four sequences under steepest descent learn slowly),
with no early stop on stalling before them."""
SEPARATE = ("line-a", "line-b")
"""The previous protocol's contexts, one network each."""


def _reading(numbers) -> str:
    if (
        numbers["share of networks reaching the target in every context"] >= 0.8
        and numbers["median distinct postures among reached contexts"] >= 3
    ):
        return "supported"
    return "partly supported" if numbers["median distinct postures among reached contexts"] >= 2 else "not supported"


def _stricter(numbers) -> str:
    every = numbers["share of networks reaching the target in every context"] == 1.0
    return (
        "supported"
        if every and numbers["median distinct postures at 0.2 among reached contexts"] >= 4
        else "not supported"
    )


def _looser(numbers) -> str:
    distinct = numbers["median distinct postures among contexts within 5 tolerances"]
    if distinct >= 2:
        return "supported"
    return (
        "partly supported"
        if numbers["most distinct postures among contexts within 5 tolerances"] >= 2
        else "not supported"
    )


RULE = Rule(
    reading=Reading(
        "one network per seed learning the four contexts under the paper's rule: supported if >= 80% of the "
        "networks reach the target (recall within the task's tolerance, 0.01) in all four contexts and the "
        f"median network takes >= 3 distinct postures there (more than {DIFFERENT} articulatory units apart) "
        "among the contexts it reaches; partly supported if the median network takes >= 2; otherwise not "
        "supported (one posture per network, or the target not reached)",
        _reading,
    ),
    stricter=Reading(
        "every network reaches the target in all four contexts, with four postures more than 0.2 "
        "apart (the median network)",
        _stricter,
    ),
    looser=Reading(
        "counting the contexts where the recall is within 5 tolerances (0.05) of the target: "
        "supported if the median network takes >= 2 distinct postures there; partly supported if "
        "some network does",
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
        "largest_distance": float(max(pairs)),
        "smallest_distance": float(min(pairs)),
        **{f"error_{a}deg": float(e) for a, e in zip(ANGLES, error)},
    }


def _separate(seeds: list[int], quick: bool) -> dict:
    """The previous protocol: ``line-a`` and ``line-b`` learned by separate networks at the
    defaults, one per line and seed; distinct postures at the target among those satisfied,
    pooled over the networks."""
    found = []
    for name in SEPARATE:
        task = load_task(name)
        _, solutions, metrics = learn(task, seeds, quick)
        found += [np.asarray(s.x[0])[MIDDLE] for s, m in zip(solutions, metrics) if m.satisfied]
    found = np.array(found).reshape(-1, 6)
    return {
        "protocol": f"separate networks ({' and '.join(SEPARATE)} alone, defaults)",
        "networks": 2 * len(seeds),
        "postures_reaching_target": len(found),
        "distinct_pooled": len(distinct(found)),
        "distinct_pooled_0.2": len(distinct(found, 0.2)),
    }


def _one_network(task: Task, seeds: list[int], quick: bool, overrides: dict) -> tuple[pd.DataFrame, list]:
    """One network per seed learning the four contexts with ``overrides``: per network the
    table of :func:`_network_row` with its recall's largest step error, and its postures at the
    target (contexts x dof)."""
    _, solutions, metrics = learn(task, seeds, quick, **overrides)
    postures = [np.array([np.asarray(s.x[j])[MIDDLE] for j in range(len(ANGLES))]) for s in solutions]
    rows = pd.DataFrame(
        [
            _network_row(task, seed, x) | {"sequences_error": m.max_error, "satisfied": m.satisfied}
            for seed, x, m in zip(seeds, postures, metrics)
        ]
    )
    return rows, postures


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
        "networks_performing_all_four": int(rows.satisfied.sum()),
    }


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = contexts()
    length = {} if quick else {"trials": TRIALS, "patience": TRIALS}  # quick: the tests' size
    overrides = dict(PAPER) | length
    rows, postures = _one_network(task, seeds, quick, overrides)
    default_rows, default_postures = _one_network(task, seeds, quick, length)
    numbers = {
        "share of networks reaching the target in every context": float((rows.contexts_reached == len(ANGLES)).mean()),
        "median distinct postures among reached contexts": float(rows.distinct_reached.median()),
        "median distinct postures at 0.2 among reached contexts": float(rows["distinct_reached_0.2"].median()),
        "median distinct postures among contexts within 5 tolerances": float(
            rows.distinct_within_5_tolerances.median()
        ),
        "most distinct postures among contexts within 5 tolerances": float(rows.distinct_within_5_tolerances.max()),
    }
    separate = _separate(seeds, quick)
    ablations = pd.DataFrame(
        [
            _pooled(task, rows, postures, "one network per seed, four contexts, paper's rule (the reading's)"),
            _pooled(
                task, default_rows, default_postures, "one network per seed, four contexts, defaults (momentum 0.9)"
            ),
            separate | {"median_distinct_per_network": np.nan, "networks_performing_all_four": np.nan},
        ]
    )
    measures = [
        Measure.of("contexts (of 4) in which the recall reaches the target", rows.contexts_reached),
        Measure.of(f"distinct postures (> {DIFFERENT} apart) among the reached contexts", rows.distinct_reached),
        Measure.of("distinct postures among the contexts within 5 tolerances", rows.distinct_within_5_tolerances),
        Measure.of("largest articulatory distance between two contexts' postures", rows.largest_distance),
        Measure.of("largest endpoint error at the target (workspace units)", rows.largest_error_at_target),
        Measure.of("largest step error over the four sequences (recall)", rows.sequences_error),
    ]
    median = numbers["median distinct postures among reached contexts"]
    verdict = (
        f"One network per seed learning the four lines: {int((rows.contexts_reached == 4).sum())} of "
        f"{len(seeds)} reach (0.3, 0) in all four (median {rows.contexts_reached.median():.0f} contexts "
        f"reached; largest error at the target {rows.largest_error_at_target.median():.3f}; "
        f"{int(rows.satisfied.sum())} perform all four sequences, largest step error "
        f"{rows.sequences_error.median():.3f}); among the reached "
        f"contexts the median network takes {median:.0f} distinct postures (more than {DIFFERENT} apart); its "
        f"four contexts' postures are at most {rows.largest_distance.median():.2f} apart (median). Separate "
        f"networks (the previous protocol): {separate['distinct_pooled']} distinct among "
        f"{separate['postures_reaching_target']} satisfied networks. At the defaults (momentum 0.9, ours) one "
        f"network reaches the target in a median {default_rows.contexts_reached.median():.0f} contexts with "
        f"{default_rows.distinct_reached.median():.0f} distinct postures; "
        f"{int(default_rows.satisfied.sum())} perform all four sequences."
    )
    headline = (
        f"one network: {median:.0f} distinct postures (median) over the reached contexts of four; "
        f"{2 * len(seeds)} separate networks: {separate['distinct_pooled']}"
    )
    k, which = shown_seed(rows.largest_distance, seeds, "the largest distance between two contexts' postures")
    data = {
        "which": np.array(which),
        "postures": postures[k],
        "errors": rows.loc[k, [f"error_{a}deg" for a in ANGLES]].to_numpy(dtype=float),
    }
    params = setting_params(overrides, {"defaults": length, "separate networks": {}})
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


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
    figure.suptitle(
        f"Figure 7: one network's inverse kinematic solutions for (0.3, 0) in four sequences ({data['which']})",
        fontsize=10,
    )
    return save_figure(figure, figures / "fig7_postures")


STUDY = PaperStudy(
    name="paper-fig7",
    figure="Fig. 7",
    claim="there are a wide variety of postures corresponding to each Cartesian position ... they are "
    "in fact solutions found by the network for the same target point embedded in different sequences",
    short_claim="The network finds many postures for one target in different sequences.",
    measured="distinct postures one network takes at one target in four sequences through it",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "one network per seed at the defaults (momentum 0.9)",
        "the previous protocol: 20 separate networks (line-a and line-b alone, defaults), pooled",
    ),
    rule=RULE,
)
