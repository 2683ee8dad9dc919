"""``paper-toy``: the linear example of "A smoothness constraint".

Three output units, two steps: ``x1 + x2 = 1.6`` then ``x2 + x3 = 0.4``, each ``x`` in
``[0, 1]^3`` (task ``toy-linear``). Among the infinitely many pairs that meet the constraints the
paper names the smoothest, ``[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]``, and runs no network: the claim is
about the task's optimum (:data:`~workbench.paper.reproduction.CLAIM_KINDS`), judged by ``trajopt``'s
best-known solution. The network's answer is reported beside it, not required: the learner
under the reproduction's protocol (:func:`studies._protocol.protocol`, steepest descent at the
calibrated learning rate), per seed the largest component-wise distance of its recall to the
pair, and the sensitivity table (``alpha / 3``, ``3 alpha``, momentum 0.9 off-paper; five seeds).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, metric_columns, optimum, sensitivity, setting_params
from studies._protocol import calibrate, protocol, sensitivity_settings
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure

PAPER_ANSWER = np.array([[1.0, 0.6, 0.0], [1.0, 0.4, 0.0]])
TOLERANCE = 0.01
"""The task's tolerance (``toy-linear``)."""


def _judge(numbers, within: float) -> str:
    """``supported`` if trajopt's optimum lies within ``within`` of the paper's pair (largest
    component), ``not supported`` otherwise."""
    return "supported" if numbers["trajopt's distance"] <= within else "not supported"


RULE = Rule(
    reading=Reading(
        "supported if trajopt's optimum (best of 20 starts) lies within 1e-3 of the paper's pair (largest "
        "component), otherwise not supported; the network's answer is reported beside it, not required",
        lambda n: _judge(n, 1e-3),
    ),
    stricter=Reading("trajopt within 1e-6", lambda n: _judge(n, 1e-6)),
    looser=Reading(f"trajopt within the task's tolerance ({TOLERANCE})", lambda n: _judge(n, TOLERANCE)),
)


def _distances(solutions) -> tuple[np.ndarray, np.ndarray]:
    """The recalls (seeds, steps, units) and their largest distance to the paper's pair per seed."""
    learned = np.array([s.x[0] for s in solutions])
    return learned, np.abs(learned - PAPER_ANSWER).max(axis=(1, 2))


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("toy-linear")
    best = optimum(task, quick)
    trajopt_distance = float(np.abs(best.solution.x[0] - PAPER_ANSWER).max())
    _, solutions, metrics = learn(task, seeds, quick, **protocol())
    learned, distance = _distances(solutions)
    satisfied = np.array([m.satisfied for m in metrics])
    numbers = {"trajopt's distance": trajopt_distance, "median network distance": float(np.median(distance))}

    def figure(distance: np.ndarray, satisfied: np.ndarray) -> str:
        share = f"{int(satisfied.sum())}/{len(satisfied)} satisfied"
        return f"network {np.median(distance):.4f} from the pair (median), {share}"

    def measure(overrides: dict, few: list[int]):
        _, solved, measured = learn(task, few, quick, **overrides)
        d = _distances(solved)[1]
        return (
            numbers | {"median network distance": float(np.median(d))},
            1.0,
            figure(d, np.array([m.satisfied for m in measured])),
        )

    variants = sensitivity(measure, (numbers, 1.0, figure(distance, satisfied)), seeds)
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
        Measure.share("satisfied", satisfied),
        Measure.of(
            "smoothness (1/2 |x_2 - x_1|^2)",
            [m.smoothness for m in metrics],
            optimum=best.metrics.smoothness,
            paper=0.02,
        ),
    ]
    verdict = (
        f"trajopt's optimum lies within {trajopt_distance:.1e} of the paper's pair (smoothness "
        f"{best.metrics.smoothness:.4f}; the paper's pair: 0.02). Beside it (not required), the network under the "
        f"protocol (alpha {calibrate().alpha:g}): its recall lies within {np.median(distance):.4f} of the pair "
        f"(median; worst {distance.max():.4f}) on {len(seeds)} seeds, {int(satisfied.sum())} satisfied."
    )
    headline = (
        f"trajopt {trajopt_distance:.1e} from the pair; the network (beside it) {np.median(distance):.4f} "
        f"(median, {int(satisfied.sum())}/{len(seeds)} satisfied)"
    )
    data = {"learned": learned, "trajopt": np.asarray(best.solution.x[0])}
    params = setting_params(protocol(), {label: o for label, o in sensitivity_settings().values()})
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        params=params,
        variants=variants,
        protocol=calibrate().record(),
    )


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Per step, each unit's value: the paper's answer, trajopt's (``trajopt``, steps x units),
    the learner's seeds (``learned``, seeds x steps x units: median and inter-quartile range)."""
    learned, trajopt_x = data["learned"], data["trajopt"]
    figure = Figure(figsize=(7.5, 3.8), layout="constrained")
    units = np.arange(1, 4)
    axes = figure.subplots(1, 2, sharey=True)
    axes[0].set_ylabel("unit activation")
    for step, ax in enumerate(axes):
        ax.bar(units - 0.25, PAPER_ANSWER[step], 0.25, color="0.75", label="the paper's answer")
        ax.bar(units, trajopt_x[step], 0.25, color="tab:orange", label="trajopt")
        spread = np.percentile(learned[:, step], [25, 50, 75], axis=0)
        ax.bar(
            units + 0.25,
            spread[1],
            0.25,
            yerr=[spread[1] - spread[0], spread[2] - spread[1]],
            color="tab:blue",
            label=f"network, the protocol (median, IQR of {len(learned)} seeds)",
        )
        ax.set_xticks(units, [f"x{u}" for u in units])
        ax.set_title(f"step {step + 1}: " + ("x1 + x2 = 1.6" if step == 0 else "x2 + x3 = 0.4"), fontsize=9)
        ax.set_ylim(0, 1.15)
        ax.grid(alpha=0.3, axis="y")
    handles, labels = axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, fontsize=7, loc="outside lower center", ncols=3)
    figure.suptitle("A smoothness constraint: the smoothest solution of the linear example", fontsize=10)
    return save_figure(figure, figures / "toy_solutions")


STUDY = PaperStudy(
    name="paper-toy",
    figure="A smoothness constraint",
    claim="Of the infinite number of solution sequences, the following solution is 'best,' if it is "
    "desired to perform the sequence smoothly and quickly: [1.0, 0.6, 0.0], [1.0, 0.4, 0.0].",
    short_claim="The smoothest of the infinitely many solutions is [1, 0.6, 0], [1, 0.4, 0].",
    measured="distance of trajopt's optimum to the paper's pair; the network's answer beside it",
    reproduce=reproduce,
    draw=draw,
    rule=RULE,
    kind="optimum",
)
