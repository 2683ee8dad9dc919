"""``paper-fig7``: many inverse kinematic solutions for one target, found by one network.

The paper's Figure 7 shows postures "found by the network for the same target point embedded in
different sequences". Here one network per seed learns, under the paper's rule
(:data:`~methods.sequential_network.params.PAPER`), the :data:`CONTEXTS`: four sequences of five
buttons 0.1 apart along lines through the target (0.3, 0) at 0, 45, 90 and 135 degrees (the
first and third are ``line-a`` and ``line-b``), the target the third button of each. Measured
per network: in how many contexts its recall reaches the target (within the task's tolerance),
and how many distinct postures it takes there across those contexts (greedily grouped: a
posture more than :data:`DIFFERENT` articulatory units from every one kept is a new one).
Beside it (ablation): the previous measure, the postures of 20 separate networks (``line-a``
and ``line-b`` learned alone at the defaults, one network per line and seed) pooled.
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
    if numbers["share of networks reaching the target in every context"] >= 0.8 \
            and numbers["median distinct postures among reached contexts"] >= 3:
        return "supported"
    return "partly supported" if numbers["median distinct postures among reached contexts"] >= 2 else "not supported"


def _stricter(numbers) -> str:
    every = numbers["share of networks reaching the target in every context"] == 1.0
    return "supported" if every and numbers["median distinct postures at 0.2 among reached contexts"] >= 4 \
        else "not supported"


def _looser(numbers) -> str:
    distinct = numbers["median distinct postures among contexts within 5 tolerances"]
    if distinct >= 2:
        return "supported"
    return "partly supported" if numbers["most distinct postures among contexts within 5 tolerances"] >= 2 \
        else "not supported"


RULE = Rule(
    reading=Reading(
        "one network per seed learning the four contexts under the paper's rule: supported if >= 80% of the "
        "networks reach the target (recall within the task's tolerance, 0.01) in all four contexts and the "
        f"median network takes >= 3 distinct postures there (more than {DIFFERENT} articulatory units apart) "
        "among the contexts it reaches; partly supported if the median network takes >= 2; otherwise not "
        "supported (one posture per network, or the target not reached)", _reading),
    stricter=Reading("every network reaches the target in all four contexts, with four postures more than 0.2 "
                     "apart (the median network)", _stricter),
    looser=Reading("counting the contexts where the recall is within 5 tolerances (0.05) of the target: "
                   "supported if the median network takes >= 2 distinct postures there; partly supported if "
                   "some network does", _looser),
)


def distinct(postures: np.ndarray, radius: float = DIFFERENT) -> list[int]:
    """Indices of postures that are each more than ``radius`` from every earlier kept one."""
    kept: list[int] = []
    for k, posture in enumerate(postures):
        if all(np.linalg.norm(posture - postures[i]) > radius for i in kept):
            kept.append(k)
    return kept


def reproduce(seeds: list[int], quick: bool) -> Finding:
    rows, postures = [], []
    for name in CONTEXTS:
        task = load_task(name)
        _, solutions, metrics = learn(task, seeds, quick)
        for seed, solution, metric in zip(seeds, solutions, metrics):
            x = np.asarray(solution.x[0])[MIDDLE]
            error = float(np.linalg.norm(task.plant.fk(x) - SHARED))
            rows.append({"context": name, "seed": seed, "satisfied": metric.satisfied, "error_at_button": error,
                         **{f"x{u + 1}": v for u, v in enumerate(x)}})
            if metric.satisfied:
                postures.append((name, seed, x))
    table = pd.DataFrame(rows)
    found = np.array([p[2] for p in postures]).reshape(-1, 6)
    kept = distinct(found)
    spread = max((np.linalg.norm(a - b) for a in found for b in found), default=np.nan)
    measures = [
        Measure.share("sequence satisfied (both contexts, all seeds)", table["satisfied"]),
        Measure.of("distinct postures at (0.3, 0) among the satisfied", [len(kept)]),
        Measure.of("largest articulatory distance between two of them", [spread]),
        Measure.of("endpoint error at the button (workspace units)", table["error_at_button"]),
    ]
    supported = len(kept) >= 4
    verdict = (f"{len(found)} satisfied networks reach (0.3, 0) with {len(kept)} postures more than {DIFFERENT} "
               f"apart (largest distance {spread:.2f} articulatory units).")
    headline = f"{len(kept)} distinct postures among {len(found)} satisfied networks, up to {spread:.2f} apart"
    shown = [postures[k] for k in kept]
    data = {"contexts": np.array([p[0] for p in shown], dtype=str),
            "seeds": np.array([p[1] for p in shown], dtype=int),
            "postures": np.array([p[2] for p in shown]).reshape(-1, 6)}
    return Finding(measures, verdict, headline, table, data, supported=supported)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 7: the distinct postures (``postures``, one row of 6 articulatory units each, with
    the ``contexts`` and ``seeds`` that found them) for the one target, one panel each, the first
    :data:`PER_CONTEXT` of each context."""
    tasks = {name: load_task(name) for name in CONTEXTS}
    picks = [k for name in CONTEXTS for k in np.flatnonzero(data["contexts"] == name)[:PER_CONTEXT]]
    shown = [(data["contexts"][k], data["seeds"][k], data["postures"][k]) for k in picks]
    columns = min(4, max(1, len(shown)))
    rows = int(np.ceil(len(shown) / columns)) or 1
    figure = Figure(figsize=(3.0 * columns, 3.0 * rows + 0.4), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for ax, (name, seed, x) in zip(axes, shown):
        task = tasks[str(name)]
        draw_sequence(ax, task, task.sequences[0], x[None, :], f"in {name}, seed {seed}")
        ax.plot(*SHARED, "o", mfc="none", mec="crimson", ms=11, mew=1.5)
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    figure.suptitle(f"Figure 7: various inverse kinematic solutions for the target (0.3, 0): {len(shown)} of the "
                    f"{len(data['contexts'])} distinct postures, the first {PER_CONTEXT} per context", fontsize=10)
    return save_figure(figure, figures / "fig7_postures")


STUDY = PaperStudy(
    name="paper-fig7",
    figure="Fig. 7",
    claim="there are a wide variety of postures corresponding to each Cartesian position ... they are "
          "in fact solutions found by the network for the same target point embedded in different sequences",
    short_claim="The network finds many postures for one target in different sequences.",
    measured="distinct postures the learner found for one target in different contexts",
    reproduce=reproduce,
    draw=draw,
)
