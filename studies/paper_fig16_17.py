"""``paper-fig16-17``: learned distributed plans for four sequences (Figs. 16-17).

One network per seed learns ``four-squares`` with modifiable plans (``plans="learned"``: one
local plan unit per sequence feeding four distributed plan units, logistic with asymptotes -1
and 1, footnote 20) and feedback from the articulatory units to six extra state units (first-
order filters, footnote 21).

The protocol. Every run is :func:`studies._protocol.protocol`: the paper's
:data:`~methods.sequential_network.params.PAPER` (steepest descent, the weights changed once per
pass through the four sequences with the pass's gradient the mean of its sequences', a one-posture
identification trial) at the calibrated ``alpha`` (:data:`~studies._protocol.CALIBRATION_RULE`;
no rate chosen for this study), with :data:`FIGURE`'s settings and no stop on a stall
(``patience = trials``).

Both readings of "trial" (:data:`READINGS`). The paper's "results after 650 learning trials" may
count one sequence's run as a trial or one pass through all four. The verdict rests on the first,
chosen before the runs because the paper defines a learning trial as one sequence's run ("a
learning trial involved the following procedure. First, the plan vector for the sequence being
learned was clamped on the plan units"): 650 sequence-trials. The other reading, 650 passes
(2600 sequence-trials), is run and reported beside it.

Learned, then judged: a seed has learned when its recall performs all four sequences within the
task's tolerance (the claim presupposes a network that performs them: "the final performance of
the network for each sequence"); the share is reported at the cap (650) and, from the recall the
2600-trial run records at trial 1300, at twice the cap. Fewer than half learned makes the claim
"not testable under this protocol". The plan statistics are judged on the learned seeds only:
per seed, the largest ``|correlation|`` of a distributed plan unit (``tanh(w_j / 2)``) with the
sequences' vertical centre beside chance (random plan vectors, uniform in [-1, 1]^4 per
sequence), and the share of the plans' variance along the vertical, horizontal and direction
contrasts. The claim is existential (the paper reports the one network of Figure 17: "The first
such unit clearly encodes the vertical dimension"), so the reading asks at least one learned seed
(:data:`~workbench.paper.reproduction.CLAIM_KINDS`); the stricter reading asks the median over the
learned seeds. The sensitivity table (alpha / 3, 3 alpha, momentum 0.9 off-paper) runs the
verdict's reading on the first five seeds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import (
    curves_data,
    data_curves,
    draw_error_bands,
    error_curve,
    learn,
    sensitivity,
    setting_params,
    shown_seed,
    trials_to_tolerance,
)
from studies._protocol import calibrate, protocol
from workbench.measure.metrics import evaluate_history, step_errors
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

PAPER_TRIALS = 650
"""The paper's count: "The results after 650 learning trials"."""
SEQUENCES = 4
READINGS = {"sequence": PAPER_TRIALS, "pass": SEQUENCES * PAPER_TRIALS}
"""Sequence-trials per reading of "trial": one sequence's run (650), one pass through the four
(650 passes = 2600 sequence-trials)."""
VERDICT_READING = "sequence"
"""The reading the verdict rests on, chosen before the runs (the paper's definition of a trial)."""
QUICK_PASS_TRIALS = 2 * PAPER_TRIALS
"""The pass reading at --quick size: twice the cap, so that the share at twice the cap is still measured."""
PLAN_UNITS = 4  # "a set of four distributed plan units"
FIGURE = dict(plans="learned", articulatory_feedback=True, plan_units=PLAN_UNITS)
"""What the paper states for this simulation beside :data:`PAPER`: learned plans (footnote 20),
articulatory feedback (footnote 21), four distributed plan units."""
LEARNED = "all four sequences performed in recall within tolerance"


def label(reading: str, quick: bool = False) -> str:
    """A reading's condition in words: its trials."""
    if reading == "sequence":
        return f"{PAPER_TRIALS} sequence-trials"
    trials = QUICK_PASS_TRIALS if quick else READINGS["pass"]
    return f"{trials // SEQUENCES} passes = {trials} sequence-trials"


def structural(reading: str, quick: bool = False) -> dict:
    """The study's settings of the simulation for ``reading`` (what :func:`protocol` takes)."""
    trials = QUICK_PASS_TRIALS if quick and reading == "pass" else READINGS[reading]
    return FIGURE | dict(trials=trials, patience=trials)


def settings(quick: bool) -> dict[str, dict]:
    """The conditions, by label: the learner's overrides under the protocol, per reading of "trial"."""
    return {label(r, quick): protocol(**structural(r, quick)) for r in READINGS}


def _some(n) -> bool:
    return n["vertical_learned_count"] >= 1


RULE = Rule(
    reading=Reading(
        f"an existential claim, judged on the seeds that learned ({LEARNED}) after {PAPER_TRIALS} sequence-trials "
        "under the protocol (PAPER at the calibrated alpha; learned plans, four distributed plan units, articulatory "
        "feedback; no early stop): supported if at least one of them has a distributed plan unit that encodes the "
        "vertical dimension (its |correlation| with the sequences' vertical centre exceeds the 95th percentile of "
        "the largest |correlation| of four random plan units, uniform in [-1, 1]); not supported if none has",
        lambda n: "supported" if _some(n) else "not supported",
    ),
    stricter=Reading(
        "as the reading, but typical: a vertical unit in at least half of the learned seeds and the median over them "
        "of the plans' variance share along the vertical contrast above its chance 95th percentile; partly "
        "supported if at least one learned seed has a vertical unit",
        lambda n: (
            "supported"
            if n["vertical_learned_share"] >= 0.5 and n["vertical_variance_learned"] > n["vertical_variance_chance95"]
            else "partly supported"
            if _some(n)
            else "not supported"
        ),
    ),
    looser=Reading(
        f"as the reading, at either reading of 'trial' ({PAPER_TRIALS} sequence-trials or {PAPER_TRIALS} passes), "
        "each on its own learned seeds",
        lambda n: "supported" if _some(n) or n["pass_vertical_learned_count"] >= 1 else "not supported",
    ),
)
"""How the claim is judged, written before the runs from the paper's words ("The results after 650
learning trials ... The first such unit clearly encodes the vertical dimension")."""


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
        solutions=solutions,
        metrics=metrics,
        plans=plans,
        each=each,
        learned=np.array([m.satisfied for m in metrics]),
        curves=[error_curve(task, s) for s in solutions],
    )


def recalled_by(task, solution, trial: int) -> bool:
    """Whether the last recall the run recorded by ``trial`` performs every sequence within tolerance."""
    answers = [r for r in solution.history if r.kind in ("recall", "result")]
    evaluated = evaluate_history(task, answers)
    before = np.flatnonzero(evaluated.iteration <= trial)
    return bool(before.size) and bool(evaluated.error[before[-1]] <= task.tolerance)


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


def _judged(found: dict, stats: dict, prefix: str = "") -> dict[str, float]:
    """The numbers the rule reads for one condition, over its learned seeds: how many have a
    vertical unit, their share, and the median variance share along the vertical (NaN if none learned)."""
    learned = found["learned"]
    vertical = stats["vertical_unit"][learned]
    share = stats["share_vertical"][learned]
    return {
        f"{prefix}learned_share": float(learned.mean()),
        f"{prefix}vertical_learned_count": float(vertical.sum()),
        f"{prefix}vertical_learned_share": float(vertical.mean()) if vertical.size else float("nan"),
        f"{prefix}vertical_variance_learned": float(np.median(share)) if share.size else float("nan"),
    }


def _figure_text(found: dict, stats: dict) -> str:
    """A condition's key figure in words."""
    learned, errors = found["learned"], [m.max_error for m in found["metrics"]]
    return (
        f"{int(learned.sum())}/{len(learned)} learned; vertical plan unit in "
        f"{int(stats['vertical_unit'][learned].sum())} of them ({int(stats['vertical_unit'].sum())} of all); "
        f"recall error median {np.median(errors):.3f}"
    )


def _ablation_row(name: str, found: dict, stats: dict, task) -> dict:
    """One line of the table of the two readings of "trial" (medians and ranges over the seeds)."""
    trials = [s.info["trials"] for s in found["solutions"]]
    errors = np.array([m.max_error for m in found["metrics"]])
    reached = np.array([trials_to_tolerance(task, s) for s in found["solutions"]])
    learned = found["learned"]
    return {
        "condition": name,
        "trials_run_min": min(trials),
        "trials_run_max": max(trials),
        "seeds_at_tolerance_in_learning": int(np.isfinite(reached).sum()),
        "seeds_learned (all four in recall)": int(learned.sum()),
        "recall_error_median": float(np.median(errors)),
        "recall_error_min": float(errors.min()),
        "recall_error_max": float(errors.max()),
        "seeds_with_vertical_unit (all)": int(stats["vertical_unit"].sum()),
        "seeds_with_vertical_unit (learned)": int(stats["vertical_unit"][learned].sum()),
        **{
            f"variance_share_{name}_median (all)": float(np.nanmedian(stats[f"share_{name}"]))
            for name in ("vertical", "horizontal", "direction")
        },
    }


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("four-squares")
    feats = features(task)
    null = {name: chance(best_correlation, f) for name, f in feats.items()}
    null_share = {name: chance(variance_share, np.sign(f - f.mean())) for name, f in feats.items()}
    threshold = null["vertical"][1]
    conditions = settings(quick)
    labels = {r: label(r, quick) for r in READINGS}
    found, stats, rows, table = {}, {}, [], []
    for name, params in conditions.items():
        found[name] = _condition(task, seeds, quick, params)
        stats[name] = _plan_statistics(found[name], feats, threshold)
        table.append(_ablation_row(name, found[name], stats[name], task))
        f, st = found[name], stats[name]
        for b, seed in enumerate(seeds):
            rows.append(
                {
                    "setting": name,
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
    primary, other = labels[VERDICT_READING], labels["pass"]
    paper, st = found[primary], stats[primary]
    twice = [recalled_by(task, s, 2 * PAPER_TRIALS) for s in found[other]["solutions"]]
    numbers = {
        **_judged(paper, st),
        **_judged(found[other], stats[other], "pass_"),
        "learned_share_at_twice_cap": float(np.mean(twice)),
        "vertical_variance_chance95": null_share["vertical"][1],
        "vertical_corr_chance95": threshold,
    }
    learned = Learned.of(LEARNED, paper["learned"], f"{PAPER_TRIALS} trials (one sequence's run each)", np.mean(twice))

    def measure(overrides: dict, few: list[int]):
        f = _condition(task, few, quick, overrides)
        s = _plan_statistics(f, feats, threshold)
        return (
            _judged(f, s) | {"vertical_variance_chance95": null_share["vertical"][1]},
            float(f["learned"].mean()),
            _figure_text(f, s),
        )

    variants = sensitivity(
        measure,
        (numbers, learned.share, _figure_text(paper, st)),
        seeds,
        **structural(VERDICT_READING, quick),
    )
    measures = []
    for name, f in found.items():
        measures += [
            Measure.share(f"{name}: learned ({LEARNED})", f["learned"]),
            Measure.of(f"{name}: largest recall error (workspace units)", [m.max_error for m in f["metrics"]]),
            Measure.of(f"{name}: sequences satisfied in recall (of 4)", f["each"].sum(axis=1)),
            Measure.of(
                f"{name}: largest |corr| of a plan unit with the vertical centre, every seed (chance: median "
                f"{null['vertical'][0]:.3f}, 95th percentile {threshold:.3f})",
                stats[name]["corr_vertical"],
            ),
            Measure.share(f"{name}: a plan unit encodes the vertical centre, every seed", stats[name]["vertical_unit"]),
        ]
    measures += [
        Measure.of(
            f"{primary}: share of the plans' variance along the {name}, every seed (chance: median "
            f"{null_share[name][0]:.2f}, 95th percentile {null_share[name][1]:.2f})",
            st[f"share_{name}"],
        )
        for name in feats
    ]
    n = len(seeds)

    def said(name: str) -> str:
        f, s = found[name], stats[name]
        errors = np.array([m.max_error for m in f["metrics"]])
        k = int(f["learned"].sum())
        judged = (
            f"a vertical plan unit in {int(s['vertical_unit'][f['learned']].sum())} of those {k}"
            if k
            else "none to judge"
        )
        return (
            f"{name}: {k} of {n} perform all four squares within tolerance in recall ({judged}); largest recall error "
            f"median {np.median(errors):.3f} (range {errors.min():.3f}-{errors.max():.3f}); "
            f"over every seed, learned or not, "
            f"a vertical unit in {int(s['vertical_unit'].sum())} of {n}, vertical variance share median "
            f"{np.nanmedian(s['share_vertical']):.2f} (chance 95th percentile {null_share['vertical'][1]:.2f})"
        )

    k = int(paper["learned"].sum())
    if learned.testable:
        opening = (
            f"Learned: {k} of {n} networks perform the four squares in {PAPER_TRIALS} sequence-trials; on them "
            f"{int(numbers['vertical_learned_count'])} have a distributed plan unit that encodes the vertical "
            "dimension."
        )
    else:
        opening = (
            f"Learned: {k} of {n} networks perform the four squares within tolerance in recall after {PAPER_TRIALS} "
            f"sequence-trials ({np.mean(twice):.0%} by trial {2 * PAPER_TRIALS}, twice the cap; "
            f"{numbers['pass_learned_share']:.0%} after {other}): fewer than half, so the plan-coding claim is not "
            "testable under this protocol (it would be judged on networks that did not learn the sequences)."
        )
    verdict = (
        f"{opening} The verdict rests on {primary} (the paper's learning trial is one sequence's run); beside it the "
        f"other reading of 'trial'. {said(primary)}. {said(other)}. Protocol: PAPER at the calibrated alpha = "
        f"{calibrate().alpha:g}, no early stop."
    )
    headline = (
        f"{k}/{n} learned the squares in {PAPER_TRIALS} trials, "
        f"{round(numbers['pass_learned_share'] * n)}/{n} in 650 passes; vertical unit in "
        f"{int(numbers['vertical_learned_count'])} learned"
    )
    data = {
        **_figure_data(found[primary], stats[primary], "paper", seeds),
        **_figure_data(found[other], stats[other], "longer", seeds),
        **curves_data("curves_0", found[other]["curves"]),
        "curve_labels": np.array([other]),
        "paper_label": np.array(primary),
        "longer_label": np.array(other),
        "tolerance": np.array(task.tolerance),
    }
    params = setting_params(conditions[primary], {other: conditions[other]})
    rows, ablations = pd.DataFrame(rows), pd.DataFrame(table)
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
        f"{prefix}_learned": np.array([int(np.sum(found["learned"])), len(seeds)]),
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
    labels = {"paper": str(data["paper_label"]), "longer": str(data["longer_label"])}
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
        k, n = (int(v) for v in (data[f"{prefix}_learned"] if f"{prefix}_learned" in data else (1, 1)))
        figure.suptitle(
            f"Figure 17: distributed plan activations and performance ({labels[prefix]})"
            + (f"; not learned (0 of {n})" if k == 0 else "")
            + f"\n{data[f'{prefix}_which']}",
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
    claim="The results after 650 learning trials are shown in Figure 17. The figure shows the final performance "
    "of the network for each sequence, and also displays the activations of the distributed plan units. The first "
    "such unit clearly encodes the vertical dimension of the workspace.",
    short_claim="After 650 trials learned plan units encode the sequences; one the vertical.",
    measured="under the protocol (PAPER at the calibrated alpha), 650 sequence-trials and 650 passes, no early stop: "
    "whether the four squares are performed in recall within tolerance (learned), and on the learned seeds whether a "
    "distributed plan unit encodes the sequences' vertical centre (|correlation| beside random plans)",
    reproduce=reproduce,
    draw=draw,
    ablations=(f"the other reading of 'trial': {PAPER_TRIALS} passes through the four sequences (2600 trials)",),
    rule=RULE,
    kind="existential",
)
