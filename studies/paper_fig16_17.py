"""``paper-fig16-17``: learned distributed plans for four sequences (Figs. 16-17).

One network per seed learns ``four-squares`` with modifiable plans (``plans="learned"``: one
local plan unit per sequence feeding four distributed plan units, logistic with asymptotes -1
and 1, footnote 20) and feedback from the articulatory units to six extra state units (first-
order filters, footnote 21). Three settings:

- the paper's rule for the paper's 650 trials;
- the paper's rule for up to 3000 trials (stopping when no 1 % progress in 500);
- beyond the paper: Adam, one update per pass through the four sequences, step 0.1, 3000
  trials (the setting the method's ``known_failures`` names for this task).

Measured per seed: trials until all four sequences are within tolerance (NaN when never),
whether the recall satisfies each sequence, and the distributed plan activations
``tanh(w_j / 2)`` per sequence (``plan.weight`` of :mod:`methods.sequential_network.network`).
Their summary: over the four sequences, the largest ``|correlation|`` of any plan unit with the
sequences' vertical centre (the paper: unit 1 encodes the vertical dimension), horizontal
centre and direction (counterclockwise or clockwise), beside chance: the same statistic for
random plan vectors (uniform in [-1, 1]^4 per sequence).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, shown_seed, trials_to_tolerance
from workbench.figures import save_figure
from workbench.metrics import step_errors
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

PAPER_TRIALS = 650
PLAN_UNITS = 4  # "a set of four distributed plan units"
COMMON = dict(plans="learned", articulatory_feedback=True, plan_units=PLAN_UNITS)
SETTINGS = {
    "paper's rule, 650 trials": dict(trials=PAPER_TRIALS),
    "paper's rule, 3000 trials": dict(trials=3000),
    "Adam per pass, 3000 trials": dict(optimizer="adam", update="pass", learning_rate=0.1, trials=3000),
}
PRIMARY_RATE = 0.3
"""The learning rate the verdict rests on (ours: the paper gives no alpha; the issue's value, named
before these runs); the sweep beside it is an ablation."""
SWEEP_RATES = (0.1, 0.3, 1.0)
ERROR_BOUND = 0.05
"""A quarter of a square's side (0.2): a recall within it traces each square recognisably."""


def _has_vertical_unit(numbers) -> bool:
    return numbers["vertical_unit_share"] >= 0.5


RULE = Rule(
    reading=Reading(
        "PAPER (steepest descent, one update per pass through the four sequences; learned plans, four "
        "distributed plan units, articulatory feedback; ours: learning rate 0.3), 650 trials, no early "
        "stop: supported if (i) in at least half of the seeds some distributed plan unit encodes the "
        "vertical dimension (its |correlation| with the sequences' vertical centre exceeds the 95th "
        "percentile of the largest |correlation| of four random plan units, uniform in [-1, 1]) and "
        "(ii) the network performs the four sequences recognisably (median over seeds of the largest "
        "recall error, target feedback, below 0.05, a quarter of a square's side); partly supported "
        "if one of (i), (ii) holds; not supported if neither",
        lambda n: ("supported" if _has_vertical_unit(n) and n["median_error"] < ERROR_BOUND else
                   "partly supported" if _has_vertical_unit(n) or n["median_error"] < ERROR_BOUND else
                   "not supported")),
    stricter=Reading(
        "as the reading, but (i) in at least 8 of 10 seeds and the median share of the plans' variance "
        "along the vertical contrast above its chance 95th percentile, and (ii) all four sequences "
        "within tolerance in recall for at least half of the seeds: supported if both; partly "
        "supported if the plan part alone; not supported otherwise",
        lambda n: ("supported" if n["vertical_unit_share"] >= 0.8
                   and n["vertical_variance_share"] > n["vertical_variance_chance95"]
                   and n["satisfied_share"] >= 0.5 else
                   "partly supported" if n["vertical_unit_share"] >= 0.8
                   and n["vertical_variance_share"] > n["vertical_variance_chance95"] else
                   "not supported")),
    looser=Reading(
        "the plan part alone: supported if (i) holds in at least half of the seeds at 650 trials at any "
        "learning rate of the sweep (0.1, 0.3, 1), whatever the recall error; not supported otherwise",
        lambda n: "supported" if n["vertical_unit_share_any_rate"] >= 0.5 else "not supported"),
)
"""How the claim is judged, written before the runs from the paper's words ("The results after 650
learning trials ... The first such unit clearly encodes the vertical dimension")."""


QUICK_TRIALS = {"paper's rule, 650 trials": PAPER_TRIALS, "paper's rule, 3000 trials": 1000,
                "Adam per pass, 3000 trials": 1200}


def features(task) -> dict[str, np.ndarray]:
    """Per sequence: the vertical and horizontal centre of its buttons and its direction (+1
    counterclockwise, -1 clockwise, the sign of the polygon's area)."""
    centres, direction = [], []
    for sequence in task.sequences:
        points = np.array([step.target for step in sequence.steps])
        centres.append(points.mean(axis=0))
        x, y = points[:, 0], points[:, 1]
        direction.append(np.sign(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))
    centres = np.array(centres)
    return {"vertical": centres[:, 1], "horizontal": centres[:, 0], "direction": np.array(direction)}


def best_correlation(plans: np.ndarray, feature: np.ndarray) -> float:
    """Largest |correlation| over plan units (columns of ``plans``, sequences x units) with
    ``feature`` over the sequences (a constant unit counts 0)."""
    values = []
    for unit in plans.T:
        if np.std(unit) < 1e-12:
            values.append(0.0)
        else:
            values.append(abs(float(np.corrcoef(unit, feature)[0, 1])))
    return max(values)


def variance_share(plans: np.ndarray, feature: np.ndarray) -> float:
    """Share of the plan vectors' variance across sequences (``plans`` sequences x units) that
    lies along ``feature`` over the sequences. For the four squares the sign contrasts of the
    vertical centre, the horizontal centre and the direction are orthogonal and span every
    contrast of four sequences, so their three shares add up to 1 (1/3 each on average for
    random plans)."""
    centred = plans - plans.mean(axis=0)
    contrast = feature - feature.mean()
    total = float(np.sum(centred**2))
    if total < 1e-24:
        return float("nan")
    return float(np.sum((contrast @ centred) ** 2) / (contrast @ contrast) / total)


def chance(statistic, feature: np.ndarray, draws: int = 4000) -> tuple[float, float]:
    """Median and 95th percentile of ``statistic(plans, feature)`` for random plans."""
    rng = np.random.default_rng(17)
    values = [statistic(rng.uniform(-1, 1, (len(feature), PLAN_UNITS)), feature) for _ in range(draws)]
    return float(np.median(values)), float(np.percentile(values, 95))


def reproduce(seeds: list[int], quick: bool) -> Finding:
    import torch

    task = load_task("four-squares")
    feats = features(task)
    found, rows = {}, []
    for label, params in SETTINGS.items():
        params = params | ({"trials": QUICK_TRIALS[label]} if quick else {})
        method, solutions, metrics = learn(task, seeds, quick, **COMMON, **params)
        net = method.learned_.net
        plans = torch.stack([net.plan(j) for j in range(len(task.sequences))], 1).numpy()  # (B, m, P)
        each = np.array([[step_errors(task, s, x).max() <= task.tolerance
                          for s, x in zip(task.sequences, solution.x)] for solution in solutions])
        corr = {name: np.array([best_correlation(plans[b], f) for b in range(len(seeds))])
                for name, f in feats.items()}
        shares = {name: np.array([variance_share(plans[b], np.sign(f - f.mean())) for b in range(len(seeds))])
                  for name, f in feats.items()}
        found[label] = dict(solutions=solutions, metrics=metrics, plans=plans, each=each, corr=corr,
                            shares=shares)
        for b, seed in enumerate(seeds):
            rows.append({
                "setting": label, "seed": seed, "trials": solutions[b].info["trials"],
                "trials_to_tolerance": trials_to_tolerance(task, solutions[b]), "satisfied": metrics[b].satisfied,
                "max_error": metrics[b].max_error,
                **{f"satisfied_{s.name}": bool(each[b, j]) for j, s in enumerate(task.sequences)},
                **{f"plan_{s.name}_unit{u + 1}": float(plans[b, j, u])
                   for j, s in enumerate(task.sequences) for u in range(plans.shape[2])},
                **{f"best_corr_{name}": float(v[b]) for name, v in corr.items()},
                **{f"variance_share_{name}": float(v[b]) for name, v in shares.items()},
            })
    null = {name: chance(best_correlation, f) for name, f in feats.items()}
    null_share = {name: chance(variance_share, np.sign(f - f.mean())) for name, f in feats.items()}
    paper, longer, adam = (found[label] for label in SETTINGS)
    measures = []
    for label, f in found.items():
        trials = np.array([trials_to_tolerance(task, s) for s in f["solutions"]], dtype=float)
        measures += [
            Measure.of(f"{label}: trials to tolerance, all four", trials, paper=PAPER_TRIALS),
            Measure.of(f"{label}: sequences satisfied in recall (of 4)", f["each"].sum(axis=1)),
            Measure.of(f"{label}: largest recall error (workspace units)", [m.max_error for m in f["metrics"]]),
        ]
    for label, f in (("paper's rule, 650 trials", paper), ("Adam per pass, 3000 trials", adam)):
        measures.append(Measure.of(
            f"{label}: largest |corr| of a plan unit with the vertical centre (chance: median "
            f"{null['vertical'][0]:.2f}, 95th percentile {null['vertical'][1]:.2f})", f["corr"]["vertical"]))
        for name in feats:
            measures.append(Measure.of(
                f"{label}: share of the plans' variance along the {name} (chance: median "
                f"{null_share[name][0]:.2f}, 95th percentile {null_share[name][1]:.2f})", f["shares"][name]))
    share = {label: float(np.mean([m.satisfied for m in f["metrics"]])) for label, f in found.items()}
    vertical = {label: float(np.median(f["corr"]["vertical"])) for label, f in found.items()}
    along = {label: {name: float(np.nanmedian(v)) for name, v in f["shares"].items()} for label, f in found.items()}
    supported = bool(share["paper's rule, 650 trials"] >= 0.5
                     and along["paper's rule, 650 trials"]["vertical"] > null_share["vertical"][1])
    verdict = (
        f"With the paper's rule, {share[list(SETTINGS)[0]]:.0%} of seeds perform all four sequences "
        f"after {PAPER_TRIALS} trials (median sequences satisfied "
        f"{np.median(paper['each'].sum(1)):.0f} of 4, largest recall error "
        f"{np.median([m.max_error for m in paper['metrics']]):.3f}), {share[list(SETTINGS)[1]]:.0%} "
        f"after up to 3000; beyond the paper (Adam per pass) {share[list(SETTINGS)[2]]:.0%}, median "
        f"{np.nanmedian([trials_to_tolerance(task, s) for s in adam['solutions']]):.0f} trials to tolerance. "
        f"The plan units' largest |correlation| with the sequences' vertical centre has median "
        f"{vertical[list(SETTINGS)[0]]:.2f} (paper's rule, 650 trials) and "
        f"{vertical[list(SETTINGS)[2]]:.2f} (Adam), against {null['vertical'][0]:.2f} for random "
        f"plans (95th percentile {null['vertical'][1]:.2f}), too few sequences for that to tell. "
        f"Of the plans' variance across the sequences, the vertical, horizontal and direction "
        f"contrasts carry medians {along[list(SETTINGS)[2]]['vertical']:.2f}, "
        f"{along[list(SETTINGS)[2]]['horizontal']:.2f}, {along[list(SETTINGS)[2]]['direction']:.2f} "
        f"(Adam; paper's rule at 650 trials {along[list(SETTINGS)[0]]['vertical']:.2f}, "
        f"{along[list(SETTINGS)[0]]['horizontal']:.2f}, {along[list(SETTINGS)[0]]['direction']:.2f}; "
        f"random plans 1/3 each, 95th percentile {null_share['vertical'][1]:.2f})."
    )
    headline = (f"paper's rule: {share[list(SETTINGS)[0]]:.0%} perform all four at {PAPER_TRIALS} trials; vertical "
                f"carries {along[list(SETTINGS)[0]]['vertical']:.2f} of plan variance (chance 95th percentile "
                f"{null_share['vertical'][1]:.2f})")
    data = {**_figure_data(adam, "adam", seeds), **_figure_data(paper, "paper", seeds)}
    return Finding(measures, verdict, headline, pd.DataFrame(rows), data, supported=supported)


DRAWN = (("adam", "Adam per pass, 3000 trials", "fig17_plans"),
         ("paper", "paper's rule, 650 trials", "fig17_paper_rule"))
"""The settings Figure 17 is drawn for: the figure data's prefix, the setting, the file's stem."""


def _figure_data(found: dict, prefix: str, seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figure 17 draws for one setting (keys starting ``prefix``): for the seed whose share of
    the plans' variance along the vertical centre is the median (the verdict's reading of
    "encodes the vertical dimension"; ``_which``, the share ``_share``), per sequence ``j`` its
    recalled postures (``_x{j}``, steps x dof) and its distributed plan activations (``_plans``,
    sequences x units)."""
    shares = found["shares"]["vertical"]
    b, which = shown_seed(shares, seeds, "the variance share along the vertical")
    return {f"{prefix}_which": np.array(which), f"{prefix}_share": np.array(shares[b]),
            f"{prefix}_plans": found["plans"][b],
            **{f"{prefix}_x{j}": np.asarray(x) for j, x in enumerate(found["solutions"][b].x)}}


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 17 per setting of :data:`DRAWN`, for its median seed (see :func:`_figure_data`):
    per sequence its recalled postures over a bar chart of its distributed plan activations."""
    task = load_task("four-squares")
    m = len(task.sequences)
    paths = []
    for prefix, label, stem in DRAWN:
        figure = Figure(figsize=(3.2 * m, 6.4), layout="constrained")
        axes = figure.subplots(2, m, height_ratios=[3, 1.4])
        for j, sequence in enumerate(task.sequences):
            x = data[f"{prefix}_x{j}"]
            error = step_errors(task, sequence, x).max()
            draw_sequence(axes[0, j], task, sequence, x, f"{sequence.name}\nrecall error {error:.3f}")
            ax = axes[1, j]
            activation = data[f"{prefix}_plans"][j]
            ax.bar(np.arange(1, len(activation) + 1), activation,
                   color=["navy" if a >= 0 else "crimson" for a in activation])
            ax.set_ylim(-1.05, 1.05)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_xticks(np.arange(1, len(activation) + 1))
            ax.set_xlabel("distributed plan unit", fontsize=8)
            ax.set_ylabel("activation", fontsize=8)
            ax.grid(alpha=0.3, axis="y")
        figure.suptitle(f"Figure 17: distributed plan activations and performance ({label}; "
                        f"{data[f'{prefix}_which']}: {data[f'{prefix}_share']:.2f})", fontsize=10)
        paths += save_figure(figure, figures / stem)
    return paths


STUDY = PaperStudy(
    name="paper-fig16-17",
    figure="Figs. 16-17",
    claim="The results after 650 learning trials are shown in Figure 17. ... The first such unit clearly "
          "encodes the vertical dimension of the workspace. ... In general, these units developed "
          "representations that appear to be useful parameterizations of the sequences to be performed.",
    short_claim="After 650 trials learned plan units encode the sequences; one the vertical.",
    measured="trials to tolerance for all four sequences; satisfied per sequence; the distributed plan "
             "activations per sequence and their largest correlation with the sequences' vertical "
             "centre, horizontal centre and direction, beside chance",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "the paper's rule for up to 3000 trials",
        "beyond the paper: Adam, one update per pass through the four sequences, step 0.1, 3000 trials",
    ),
)
