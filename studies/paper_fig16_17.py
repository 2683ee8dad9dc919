"""``paper-fig16-17``: learned distributed plans for four sequences (Figs. 16-17).

One network per seed learns ``four-squares`` with modifiable plans (``plans="learned"``: one
local plan unit per sequence feeding four distributed plan units, logistic with asymptotes -1
and 1, footnote 20) and feedback from the articulatory units to six extra state units (first-
order filters, footnote 21). The reading's condition is :data:`PRIMARY`: the paper's
:data:`~methods.sequential_network.params.PAPER` (steepest descent, the weights changed once per
pass through the four sequences, eq. 3: "w does not change until an entire pass through the set
of sequences has been made"; a one-posture identification trial) at learning rate 0.3 (ours) for
the paper's 650 trials, with no stop on a stall (``patience = trials``). Beside it (ablations):
rates 0.1 and 1, rate 0.3 for 3000 trials, and the defaults (one update per trial, momentum 0.9,
a ten-posture identification trial), also with per-pass updates at rate 0.3 (the issue's probe).
Every condition reports the trials it actually ran.

Measured per seed: trials until all four sequences are within tolerance (NaN when never),
whether the recall satisfies each sequence, and the distributed plan activations
``tanh(w_j / 2)`` per sequence (``plan.weight`` of :mod:`methods.sequential_network.network`).
Their summary: over the four sequences, the largest ``|correlation|`` of any plan unit with the
sequences' vertical centre (the paper: unit 1 encodes the vertical dimension), horizontal
centre and direction (counterclockwise or clockwise), beside chance: the same statistic for
random plan vectors (uniform in [-1, 1]^4 per sequence); and the share of the plans' variance
across the sequences along each of those contrasts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import (
    curves_data,
    data_curves,
    draw_error_bands,
    error_curve,
    learn,
    shown_seed,
    trials_to_tolerance,
)
from workbench.figures import save_figure
from workbench.metrics import step_errors
from workbench.plotting import draw_sequence
from workbench.registry import make
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

PAPER_TRIALS = 650
LONGER_TRIALS = 3000
QUICK_LONGER_TRIALS = 1000
"""The longer condition at --quick size."""
PLAN_UNITS = 4  # "a set of four distributed plan units"
FIGURE = dict(plans="learned", articulatory_feedback=True, plan_units=PLAN_UNITS)
"""What the paper states for this simulation beside :data:`PAPER`: learned plans (footnote 20),
articulatory feedback (footnote 21), four distributed plan units."""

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
        lambda n: (
            "supported"
            if _has_vertical_unit(n) and n["median_error"] < ERROR_BOUND
            else "partly supported"
            if _has_vertical_unit(n) or n["median_error"] < ERROR_BOUND
            else "not supported"
        ),
    ),
    stricter=Reading(
        "as the reading, but (i) in at least 8 of 10 seeds and the median share of the plans' variance "
        "along the vertical contrast above its chance 95th percentile, and (ii) all four sequences "
        "within tolerance in recall for at least half of the seeds: supported if both; partly "
        "supported if the plan part alone; not supported otherwise",
        lambda n: (
            "supported"
            if n["vertical_unit_share"] >= 0.8
            and n["vertical_variance_share"] > n["vertical_variance_chance95"]
            and n["satisfied_share"] >= 0.5
            else "partly supported"
            if n["vertical_unit_share"] >= 0.8 and n["vertical_variance_share"] > n["vertical_variance_chance95"]
            else "not supported"
        ),
    ),
    looser=Reading(
        "the plan part alone: supported if (i) holds in at least half of the seeds at 650 trials at any "
        "learning rate of the sweep (0.1, 0.3, 1), whatever the recall error; not supported otherwise",
        lambda n: "supported" if n["vertical_unit_share_any_rate"] >= 0.5 else "not supported",
    ),
)
"""How the claim is judged, written before the runs from the paper's words ("The results after 650
learning trials ... The first such unit clearly encodes the vertical dimension")."""


def settings(quick: bool) -> dict[str, dict]:
    """The conditions, by label: the learner's overrides (every run to its stated trial count:
    ``patience`` = ``trials``, so none stops on a stall). The reading's is :data:`PRIMARY`; the
    rest are ablations: the learning-rate sweep, the longer run, and the defaults (one update per
    trial, momentum 0.9, a ten-posture identification trial), with and without per-pass updates
    at rate 0.3 (the issue's probe). ``quick`` keeps the reading's condition and the longer one,
    run to :data:`QUICK_LONGER_TRIALS`."""

    def run(trials: int, **overrides) -> dict:
        return overrides | FIGURE | dict(trials=trials, patience=trials)

    paper = {
        f"PAPER, rate {rate:g}, {PAPER_TRIALS} trials": run(PAPER_TRIALS, **PAPER, learning_rate=rate)
        for rate in SWEEP_RATES
    }
    found = paper | {
        longer_label(quick): run(QUICK_LONGER_TRIALS if quick else LONGER_TRIALS, **PAPER, learning_rate=PRIMARY_RATE),
        f"defaults, {PAPER_TRIALS} trials": run(PAPER_TRIALS),
        f"defaults per pass, rate 0.3, {PAPER_TRIALS} trials": run(PAPER_TRIALS, update="pass", learning_rate=0.3),
    }
    if quick:
        found = {label: found[label] for label in (PRIMARY, longer_label(quick))}
    return found


PRIMARY = f"PAPER, rate {PRIMARY_RATE:g}, {PAPER_TRIALS} trials"
"""The condition the verdict rests on."""
SWEEP = tuple(f"PAPER, rate {rate:g}, {PAPER_TRIALS} trials" for rate in SWEEP_RATES)
"""The learning-rate sweep's conditions (the looser reading reads them all)."""


def longer_label(quick: bool) -> str:
    """The longer condition: the reading's, run to :data:`LONGER_TRIALS` trials."""
    return f"PAPER, rate {PRIMARY_RATE:g}, {QUICK_LONGER_TRIALS if quick else LONGER_TRIALS} trials"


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


def _condition(task, seeds: list[int], quick: bool, params: dict) -> dict:
    """One condition's networks, per seed: the solutions, their metrics, the distributed plan
    activations ``tanh(w_j / 2)`` (seeds x sequences x units), which sequences the recall
    satisfies (seeds x sequences) and the learning-error curves."""
    import torch

    method, solutions, metrics = learn(task, seeds, quick, **params)
    net = method.learned_.net
    plans = torch.stack([net.plan(j) for j in range(len(task.sequences))], 1).numpy()
    each = np.array(
        [
            [step_errors(task, s, x).max() <= task.tolerance for s, x in zip(task.sequences, solution.x)]
            for solution in solutions
        ]
    )
    return dict(
        solutions=solutions, metrics=metrics, plans=plans, each=each, curves=[error_curve(task, s) for s in solutions]
    )


def _plan_statistics(found: dict, feats: dict[str, np.ndarray], threshold: float) -> dict[str, np.ndarray]:
    """Per seed: the largest |correlation| of a plan unit with each feature (``corr_<name>``),
    the share of the plans' variance along each feature's sign contrast (``share_<name>``), and
    whether a unit encodes the vertical centre beyond ``threshold`` (``vertical_unit``)."""
    plans = found["plans"]
    out = {}
    for name, feature in feats.items():
        out[f"corr_{name}"] = np.array([best_correlation(p, feature) for p in plans])
        contrast = np.sign(feature - feature.mean())
        out[f"share_{name}"] = np.array([variance_share(p, contrast) for p in plans])
    out["vertical_unit"] = out["corr_vertical"] > threshold
    return out


def _ablation_row(label: str, params: dict, found: dict, stats: dict, task) -> dict:
    """One line of the ablation table: the condition's settings and what it measured (medians and
    ranges over the seeds)."""
    trials = [s.info["trials"] for s in found["solutions"]]
    errors = np.array([m.max_error for m in found["metrics"]])
    reached = np.array([trials_to_tolerance(task, s) for s in found["solutions"]])
    return {
        "condition": label,
        "update": params.get("update", "trial"),
        "optimizer": params.get("optimizer", "momentum"),
        "momentum": params.get("momentum", 0.9),
        "learning_rate": params.get("learning_rate", 1.0),
        "model_batch": params.get("model_batch", 10),
        "trials_stated": params["trials"],
        "trials_run_min": min(trials),
        "trials_run_max": max(trials),
        "seeds_at_tolerance_in_learning": int(np.isfinite(reached).sum()),
        "seeds_all_four_in_recall": int(sum(m.satisfied for m in found["metrics"])),
        "recall_error_median": float(np.median(errors)),
        "recall_error_min": float(errors.min()),
        "recall_error_max": float(errors.max()),
        "seeds_with_vertical_unit": int(stats["vertical_unit"].sum()),
        **{
            f"variance_share_{name}_median": float(np.nanmedian(stats[f"share_{name}"]))
            for name in ("vertical", "horizontal", "direction")
        },
    }


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("four-squares")
    feats = features(task)
    null = {name: chance(best_correlation, f) for name, f in feats.items()}
    null_share = {name: chance(variance_share, np.sign(f - f.mean())) for name, f in feats.items()}
    conditions = settings(quick)
    found, stats, rows, table = {}, {}, [], []
    for label, params in conditions.items():
        found[label] = _condition(task, seeds, quick, params)
        stats[label] = _plan_statistics(found[label], feats, null["vertical"][1])
        table.append(_ablation_row(label, params, found[label], stats[label], task))
        f, st = found[label], stats[label]
        for b, seed in enumerate(seeds):
            rows.append(
                {
                    "setting": label,
                    "seed": seed,
                    "trials": f["solutions"][b].info["trials"],
                    "trials_to_tolerance": trials_to_tolerance(task, f["solutions"][b]),
                    "satisfied": f["metrics"][b].satisfied,
                    "max_error": f["metrics"][b].max_error,
                    **{f"satisfied_{s.name}": bool(f["each"][b, j]) for j, s in enumerate(task.sequences)},
                    **{
                        f"plan_{s.name}_unit{u + 1}": float(f["plans"][b, j, u])
                        for j, s in enumerate(task.sequences)
                        for u in range(PLAN_UNITS)
                    },
                    **{f"best_corr_{name}": float(st[f"corr_{name}"][b]) for name in feats},
                    **{f"variance_share_{name}": float(st[f"share_{name}"][b]) for name in feats},
                    "vertical_unit": bool(st["vertical_unit"][b]),
                }
            )
    paper, st = found[PRIMARY], stats[PRIMARY]
    errors = np.array([m.max_error for m in paper["metrics"]])
    numbers = {
        "vertical_unit_share": float(st["vertical_unit"].mean()),
        "vertical_unit_share_any_rate": max(
            float(stats[label]["vertical_unit"].mean()) for label in SWEEP if label in stats
        ),
        "median_error": float(np.median(errors)),
        "satisfied_share": float(np.mean([m.satisfied for m in paper["metrics"]])),
        "vertical_variance_share": float(np.nanmedian(st["share_vertical"])),
        "vertical_variance_chance95": null_share["vertical"][1],
        "vertical_corr_chance95": null["vertical"][1],
    }
    measures = []
    for label, f in found.items():
        measures += [
            Measure.of(f"{label}: trials run", [s.info["trials"] for s in f["solutions"]]),
            Measure.of(f"{label}: largest recall error (workspace units)", [m.max_error for m in f["metrics"]]),
            Measure.of(f"{label}: sequences satisfied in recall (of 4)", f["each"].sum(axis=1)),
        ]
    measures += [
        Measure.of(
            f"{PRIMARY}: largest |corr| of a plan unit with the vertical centre (chance: median "
            f"{null['vertical'][0]:.3f}, 95th percentile {null['vertical'][1]:.3f})",
            st["corr_vertical"],
        ),
        Measure.share(
            f"{PRIMARY}: a plan unit encodes the vertical centre (|corr| above chance's 95th percentile)",
            st["vertical_unit"],
        ),
    ] + [
        Measure.of(
            f"{PRIMARY}: share of the plans' variance along the {name} (chance: median "
            f"{null_share[name][0]:.2f}, 95th percentile {null_share[name][1]:.2f})",
            st[f"share_{name}"],
        )
        for name in feats
    ]
    longer = longer_label(quick)
    long_errors = [m.max_error for m in found[longer]["metrics"]]
    runs = "; ".join(f"{row['condition']}: {row['trials_run_min']}-{row['trials_run_max']}" for row in table)
    verdict = (
        f"PAPER (steepest descent, one update per pass), rate {PRIMARY_RATE:g}, {PAPER_TRIALS} trials: "
        f"{int(st['vertical_unit'].sum())} of {len(seeds)} seeds have a distributed plan unit whose |correlation| "
        f"with the sequences' vertical centre exceeds chance's 95th percentile ({null['vertical'][1]:.3f}); "
        f"the plans' variance along the vertical contrast has median {numbers['vertical_variance_share']:.2f} "
        f"(chance 95th percentile {null_share['vertical'][1]:.2f}). The largest recall error is "
        f"{np.median(errors):.3f} (median; {errors.min():.3f}-{errors.max():.3f}), "
        f"{round(numbers['satisfied_share'] * len(seeds))} of {len(seeds)} perform all four within tolerance; at "
        f"{longer.split(', ')[-1]} {np.median(long_errors):.3f} ({min(long_errors):.3f}-{max(long_errors):.3f}), "
        f"{sum(m.satisfied for m in found[longer]['metrics'])} within tolerance, and the plans code position more "
        f"evenly (vertical {np.nanmedian(stats[longer]['share_vertical']):.2f}, horizontal "
        f"{np.nanmedian(stats[longer]['share_horizontal']):.2f} of their variance; a vertical unit in "
        f"{int(stats[longer]['vertical_unit'].sum())} of {len(seeds)}). Trials run: {runs}."
    )
    headline = (
        f"PAPER, {PAPER_TRIALS} trials: {int(st['vertical_unit'].sum())}/{len(seeds)} seeds have a vertical "
        f"plan unit; recall error {np.median(errors):.2f} (median)"
    )
    curved = [label for label in conditions if label != PRIMARY]  # the primary's curve is the longer's start
    data = {
        **_figure_data(found[PRIMARY], stats[PRIMARY], "paper", seeds),
        **_figure_data(found[longer], stats[longer], "longer", seeds),
        **{
            key: value
            for i, label in enumerate(curved)
            for key, value in curves_data(f"curves_{i}", found[label]["curves"]).items()
        },
        "curve_labels": np.array(curved),
        "longer_label": np.array(longer),
        "tolerance": np.array(task.tolerance),
    }
    params = {label: make("sequential-network", **p).param_dict() for label, p in conditions.items()}
    rows, ablations = pd.DataFrame(rows), pd.DataFrame(table)
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


DRAWN = (("paper", "fig17_plans"), ("longer", "fig17_plans_longer"))
"""The conditions Figure 17 is drawn for: the figure data's prefix, the file's stem."""


def _figure_data(found: dict, stats: dict, prefix: str, seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figure 17 draws for one condition (keys starting ``prefix``): for the seed whose
    largest |correlation| of a plan unit with the vertical centre is the median (the reading of
    "encodes the vertical dimension"; ``_which``), per sequence ``j`` its recalled postures
    (``_x{j}``, steps x dof) and its distributed plan activations (``_plans``, sequences x units)."""
    b, which = shown_seed(stats["corr_vertical"], seeds, "the largest |corr| of a plan unit with the vertical")
    return {
        f"{prefix}_which": np.array(which),
        f"{prefix}_plans": found["plans"][b],
        **{f"{prefix}_x{j}": np.asarray(x) for j, x in enumerate(found["solutions"][b].x)},
    }


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 17 for the reading's condition and the longer run (:data:`DRAWN`), each for its
    median seed (see :func:`_figure_data`): per sequence its recalled postures over a bar chart of
    its distributed plan activations; and the learning-error curves (median and IQR over seeds)
    of every condition but the reading's, whose curve is the longer run's first 650 trials
    (``curve_labels``, ``curves_<i>``)."""
    task = load_task("four-squares")
    m = len(task.sequences)
    paths = []
    labels = {"paper": PRIMARY, "longer": str(data["longer_label"])}
    for prefix, stem in DRAWN:
        figure = Figure(figsize=(3.2 * m, 6.4), layout="constrained")
        axes = figure.subplots(2, m, height_ratios=[3, 1.4])
        for j, sequence in enumerate(task.sequences):
            x = data[f"{prefix}_x{j}"]
            error = step_errors(task, sequence, x).max()
            draw_sequence(axes[0, j], task, sequence, x, f"{sequence.name}\nrecall error {error:.3f}")
            ax = axes[1, j]
            activation = data[f"{prefix}_plans"][j]
            ax.bar(
                np.arange(1, len(activation) + 1),
                activation,
                color=["navy" if a >= 0 else "crimson" for a in activation],
            )
            ax.set_ylim(-1.05, 1.05)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_xticks(np.arange(1, len(activation) + 1))
            ax.set_xlabel("distributed plan unit", fontsize=8)
            ax.set_ylabel("activation", fontsize=8)
            ax.grid(alpha=0.3, axis="y")
        figure.suptitle(
            f"Figure 17: distributed plan activations and performance ({labels[prefix]})\n{data[f'{prefix}_which']}",
            fontsize=10,
        )
        paths += save_figure(figure, figures / stem)
    figure = Figure(figsize=(7, 4.5), layout="constrained")
    ax = figure.subplots()
    draw_error_bands(
        ax,
        {str(label): data_curves(data, f"curves_{i}") for i, label in enumerate(data["curve_labels"])},
        float(data["tolerance"]),
        mark=(PAPER_TRIALS, f"trial {PAPER_TRIALS}"),
    )
    figure.suptitle("Figs. 16-17: learning error on the four squares", fontsize=10)
    return paths + save_figure(figure, figures / "fig16_learning_error")


STUDY = PaperStudy(
    name="paper-fig16-17",
    figure="Figs. 16-17",
    claim="The results after 650 learning trials are shown in Figure 17. ... The first such unit clearly "
    "encodes the vertical dimension of the workspace. ... In general, these units developed "
    "representations that appear to be useful parameterizations of the sequences to be performed.",
    short_claim="After 650 trials learned plan units encode the sequences; one the vertical.",
    measured="with PAPER's per-pass steepest descent, 650 trials, no early stop: whether a distributed "
    "plan unit encodes the sequences' vertical centre (|correlation| beside random plans), the "
    "plans' variance along vertical, horizontal and direction, the recall error; trials run",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "PAPER at learning rates 0.1 and 1 beside 0.3",
        "PAPER at rate 0.3 for 3000 trials",
        "the defaults (one update per trial, momentum 0.9, ten-posture identification), 650 trials",
        "the defaults with per-pass updates at rate 0.3 (the issue's probe), 650 trials",
    ),
    rule=RULE,
)
