"""``paper-toy``: the linear example of "A smoothness constraint".

Three output units, two steps: ``x1 + x2 = 1.6`` then ``x2 + x3 = 0.4``, each ``x`` in
``[0, 1]^3`` (task ``toy-linear``). Among the infinitely many pairs that meet the constraints the
paper names the smoothest, ``[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]``. The learner runs under the
paper's rule (:data:`~methods.sequential_network.params.PAPER`). Measured per seed: the largest
component-wise distance of the learner's recall to that pair, and of ``trajopt``'s optimum.
Beside it (ablation): the learner at its defaults (momentum 0.9, ours).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import learn, metric_columns, optimum, setting_params
from workbench.figures import save_figure
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

PAPER_ANSWER = np.array([[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]])
TOLERANCE = 0.01
"""The task's tolerance (``toy-linear``), the reading's distance to the pair."""


def _judge(numbers, optimum: float, learner: float, share: float, statistic: str = "share") -> str:
    """``supported`` if trajopt's optimum lies within ``optimum`` of the paper's pair and the
    learner's recall within ``learner`` of it (``share``: in at least that share of the seeds,
    each satisfied; ``median``: in the median seed); ``partly supported`` if one of the two holds."""
    best = numbers["trajopt's distance"] <= optimum
    if statistic == "share":
        found = numbers[f"share satisfied within {learner:g}"] >= share
    else:
        found = numbers["median distance"] <= learner
    return "supported" if best and found else "partly supported" if best or found else "not supported"


RULE = Rule(
    reading=Reading(
        "supported if trajopt's optimum lies within 1e-3 of the paper's pair (largest component) and >= 80% of "
        f"the learner's seeds (the paper's rule) satisfy the task with a recall within its tolerance ({TOLERANCE}) "
        "of the pair; partly supported if one of the two holds; otherwise not supported",
        lambda n: _judge(n, 1e-3, TOLERANCE, 0.8),
    ),
    stricter=Reading(
        "trajopt within 1e-6 and every seed satisfied within 0.1 x the tolerance (0.001)",
        lambda n: _judge(n, 1e-6, 0.1 * TOLERANCE, 1.0),
    ),
    looser=Reading(
        "trajopt within 0.01 and the median seed within 5 x the tolerance (0.05)",
        lambda n: _judge(n, 1e-2, 5 * TOLERANCE, 0.5, statistic="median"),
    ),
)


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("toy-linear")
    _, solutions, metrics = learn(task, seeds, quick, **PAPER)
    best = optimum(task, quick)
    learned = np.array([s.x[0] for s in solutions])  # (seeds, 2, 3)
    distance = np.abs(learned - PAPER_ANSWER).max(axis=(1, 2))
    trajopt_distance = float(np.abs(best.solution.x[0] - PAPER_ANSWER).max())
    rows = pd.DataFrame(
        {
            "seed": seeds,
            "distance_to_paper": distance,
            **metric_columns(metrics),
            **{f"x{i + 1}_{j + 1}": learned[:, i, j] for i in range(2) for j in range(3)},
        }
    )
    measures = [
        Measure.of("largest distance to [1, 0.6, 0], [1, 0.4, 0]", distance, optimum=trajopt_distance, paper=0.0),
        Measure.share("satisfied", [m.satisfied for m in metrics]),
        Measure.of(
            "smoothness (1/2 |x_2 - x_1|^2)",
            [m.smoothness for m in metrics],
            optimum=best.metrics.smoothness,
            paper=0.02,
        ),
    ]
    _, default_solutions, default_metrics = learn(task, seeds, quick)
    default_distance = np.abs(np.array([s.x[0] for s in default_solutions]) - PAPER_ANSWER).max(axis=(1, 2))
    ablations = pd.DataFrame(
        [
            {
                "learner": name,
                "median_distance_to_paper": float(np.median(d)),
                "worst_distance": float(d.max()),
                "seeds_satisfied": int(sum(m.satisfied for m in ms)),
                "median_smoothness": float(np.median([m.smoothness for m in ms])),
            }
            for name, d, ms in (
                ("paper's rule (the reading's)", distance, metrics),
                ("defaults (momentum 0.9)", default_distance, default_metrics),
            )
        ]
    )
    satisfied = np.array([m.satisfied for m in metrics])
    numbers = {
        "trajopt's distance": trajopt_distance,
        "median distance": float(np.median(distance)),
        **{
            f"share satisfied within {d:g}": float(np.mean(satisfied & (distance <= d)))
            for d in (TOLERANCE, 0.1 * TOLERANCE)
        },
    }
    verdict = (
        f"The learner's recall (the paper's rule) lies within {np.median(distance):.4f} (median; worst "
        f"{distance.max():.4f}) of the paper's pair on {len(seeds)} seeds, {int(satisfied.sum())} satisfied; "
        f"trajopt's optimum within {trajopt_distance:.1e}. At the defaults (momentum 0.9, ours) the recall "
        f"lies within {np.median(default_distance):.4f} (median)."
    )
    headline = (
        f"paper's rule: recall {np.median(distance):.4f} from the pair (median, "
        f"{sum(m.satisfied for m in metrics)}/{len(seeds)} satisfied); momentum 0.9 "
        f"{np.median(default_distance):.4f}; trajopt {trajopt_distance:.1e}"
    )
    data = {"learned": learned, "trajopt": np.asarray(best.solution.x[0])}
    params = setting_params(PAPER, {"defaults": {}})
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Per step, each unit's value: the paper's answer, trajopt's (``trajopt``, steps x units),
    the learner's seeds (``learned``, seeds x steps x units: median and inter-quartile range)."""
    learned, trajopt_x = data["learned"], data["trajopt"]
    figure = Figure(figsize=(7.5, 3.4), layout="constrained")
    units = np.arange(1, 4)
    for step, ax in enumerate(figure.subplots(1, 2, sharey=True)):
        ax.bar(units - 0.25, PAPER_ANSWER[step], 0.25, color="0.75", label="the paper's answer")
        ax.bar(units, trajopt_x[step], 0.25, color="tab:orange", label="trajopt")
        spread = np.percentile(learned[:, step], [25, 50, 75], axis=0)
        ax.bar(
            units + 0.25,
            spread[1],
            0.25,
            yerr=[spread[1] - spread[0], spread[2] - spread[1]],
            color="tab:blue",
            label=f"learner (median, IQR of {len(learned)} seeds)",
        )
        ax.set_xticks(units, [f"x{u}" for u in units])
        ax.set_title(f"step {step + 1}: " + ("x1 + x2 = 1.6" if step == 0 else "x2 + x3 = 0.4"), fontsize=9)
        ax.set_ylim(0, 1.15)
        ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="upper right")
    figure.suptitle("A smoothness constraint: the smoothest solution of the linear example", fontsize=10)
    return save_figure(figure, figures / "toy_solutions")


STUDY = PaperStudy(
    name="paper-toy",
    figure="A smoothness constraint",
    claim="Of the infinite number of solution sequences, the following solution is 'best,' if it is "
    "desired to perform the sequence smoothly and quickly: [1.0, 0.6, 0.0], [1.0, 0.4, 0.0].",
    short_claim="The smoothest of the infinitely many solutions is [1, 0.6, 0], [1, 0.4, 0].",
    measured="distance of the learner's and trajopt's solutions to the paper's pair",
    reproduce=reproduce,
    draw=draw,
    ablations=("the learner at its defaults (momentum 0.9)",),
    rule=RULE,
)
