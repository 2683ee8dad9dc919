"""``paper-fig18``: inaccuracies in the model. After identification the forward model's weights
are distorted by Gaussian noise whose power is a fraction of each weight tensor's mean power
(variance ``fraction x`` its mean square, per tensor), then frozen; the network learns
``cyclic-square`` through the distorted model's Jacobian.

The reading's conditions are the paper's :data:`~methods.sequential_network.params.PAPER`
(steepest descent, a one-posture identification trial, the target units' outputs fed back in
recall) with noise 0.5 of the weights' power (the paper's) against noise 0, each run to at most
:data:`TRIALS` trials with no stop on a stall (``patience = trials``; a network stops when it
performs the sequence, the paper's stop). A network "finds an exact solution" when a learning
trial's largest step error is within the task's tolerance (Fig. 9's measure; the error of a trial
is measured on the plant: "the error vectors y* - y can still be computed correctly"); its
solution is the postures of that trial, whose smoothness ("the solution was fairly awkward") is
compared with the noise-free seeds'. Both recalls are reported: the paper's (the target units'
outputs fed back, ``target``) and the plant's endpoint fed back (``sensed``), and, per recall, the
share of articulatory units within 2 % of their bounds (``|x| > 0.98`` in units of the half range:
saturated logistic units, whose derivative nearly vanishes), for the seeds that fail and those
that succeed. Ablations: noise 0.25 and 1, and the defaults (momentum 0.9, a ten-posture
identification trial) at noise 0 and 0.5.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import (
    error_curve,
    learn,
    optimum,
    shown_seed,
    trial_records,
    trials_to_tolerance,
)
from workbench.figures import save_figure
from workbench.metrics import smoothness, step_errors
from workbench.plotting import draw_sequence
from workbench.registry import make
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

PAPER_POWER = 0.5
TRIALS = 1500
"""Most learning trials (ours: the paper gives no cap); every condition may run them all."""
SATURATED = 0.98
"""An articulatory unit within 2 % of its bound, in units of its half range, is saturated."""
SAMPLES = 200  # random postures per network for the Jacobian comparison
FEEDBACKS = ("target", "sensed")
"""The recalls: the paper's (the target units' outputs fed back) and the plant's endpoint."""


def _baseline(numbers) -> bool:
    """Whether a noise-free seed reached tolerance: something to be slower and rougher than."""
    return numbers["solved_clean"] >= 1


def _slower_rougher(numbers) -> bool:
    return (
        numbers["trials_noisy"] > numbers["trials_clean"] and numbers["smoothness_noisy"] > numbers["smoothness_clean"]
    )


RULE = Rule(
    reading=Reading(
        "the paper's 'it was still possible ... to find an exact solution': PAPER (steepest descent, a "
        "one-posture identification trial, target feedback in recall; ours: learning rate 1, lambda "
        "gain 3, no stop on patience) with Gaussian noise of 0.5 of each model weight tensor's power: "
        "supported if at least 1 seed of 10 reaches the task's tolerance on a learning trial (Fig. 9's "
        "measure) and those seeds take more trials to tolerance (median) than the noise-free seeds and "
        "their solution (the postures of that first trial within tolerance) has a larger smoothness "
        "cost (median); partly supported if a seed solves it but not both slower and rougher; not "
        "supported if none; not testable as stated if no noise-free seed reaches tolerance",
        lambda n: (
            "not testable as stated"
            if not _baseline(n)
            else "not supported"
            if n["solved_noisy"] < 1
            else "supported"
            if _slower_rougher(n)
            else "partly supported"
        ),
    ),
    stricter=Reading(
        "at least half of the seeds at noise 0.5 reach tolerance in learning and perform it within "
        "tolerance in the paper's recall (the target units' outputs fed back), slower and rougher as "
        "in the reading: supported; at least one seed reaches tolerance in learning: partly "
        "supported; none: not supported (not testable as stated as in the reading)",
        lambda n: (
            "not testable as stated"
            if not _baseline(n)
            else "supported"
            if n["solved_and_recalled_noisy"] >= 0.5 * n["seeds"] and _slower_rougher(n)
            else "partly supported"
            if n["solved_noisy"] >= 1
            else "not supported"
        ),
    ),
    looser=Reading(
        "any seed at noise 0.5 reaches tolerance in learning or in a recall with either feedback, "
        "whatever its speed and smoothness: supported; none: not supported",
        lambda n: (
            "supported"
            if max(n["solved_noisy"], n["solved_recall_target_noisy"], n["solved_recall_sensed_noisy"]) >= 1
            else "not supported"
        ),
    ),
)
"""How the claim is judged, written before the runs from the paper's words ("it was still possible
for the system to find an exact solution ... it took longer to learn ... the solution was fairly
awkward")."""


def descent_agreement(task, model, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The paper's condition for reaching a solution through a distorted model: the step it sends
    back, ``J'^T e``, must have a positive inner product with the true ``J^T e``. Per network,
    over :data:`SAMPLES` random postures within bounds and random unit errors ``e``: the share of
    positive inner products and the median cosine."""
    import torch

    plant = task.plant
    rng = np.random.default_rng(seed)
    B = model.V_h.shape[0]
    x = rng.uniform(plant.lower, plant.upper, (B, SAMPLES, plant.dof))
    e = rng.normal(size=(B, SAMPLES, plant.target_dim))
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    J_model = model.jacobian(torch.as_tensor(x)).numpy()  # (B, N, K, dof)
    J_plant = plant.jacobian(x.reshape(-1, plant.dof)).reshape(J_model.shape)
    sent = np.einsum("bnkd,bnk->bnd", J_model, e)
    true = np.einsum("bnkd,bnk->bnd", J_plant, e)
    cosine = np.sum(sent * true, -1) / (np.linalg.norm(sent, axis=-1) * np.linalg.norm(true, axis=-1))
    return np.mean(cosine > 0, axis=1), np.median(cosine, axis=1)


def conditions(quick: bool) -> dict[str, tuple[dict, float]]:
    """The conditions by label: the learner's overrides (beside :data:`TRIALS` and no stop on a
    stall) and the noise power. The reading's are ``PAPER, noise 0`` and ``PAPER, noise 0.5``;
    ``quick`` keeps those."""
    found = {f"PAPER, noise {power:g}": (dict(PAPER), power) for power in (0.0, 0.25, PAPER_POWER, 1.0)}
    found |= {f"defaults, noise {power:g}": ({}, power) for power in (0.0, PAPER_POWER)}
    if quick:
        found = {label: found[label] for label in (CLEAN, NOISY)}
    return found


CLEAN, NOISY = "PAPER, noise 0", f"PAPER, noise {PAPER_POWER:g}"
"""The reading's two conditions."""
DEFAULTS_NOISY = f"defaults, noise {PAPER_POWER:g}"
"""The defaults' ablation at the paper's noise, where the failures saturate."""


def solution_postures(task, solution) -> np.ndarray | None:
    """The postures (n, dof) of the first learning trial within the task's tolerance (the exact
    solution found), None if no trial is."""
    reached = np.flatnonzero(error_curve(task, solution) <= task.tolerance)
    return None if not reached.size else np.asarray(trial_records(solution)[reached[0]].x[0])


def saturation(task, x: np.ndarray) -> np.ndarray:
    """Per network, the share of its articulatory units over the steps of ``x`` (B, n, dof) within
    2 % of their bounds: ``|x - centre| / half > SATURATED``."""
    lower, upper = task.plant.lower, task.plant.upper
    scaled = np.abs(x - (lower + upper) / 2) / ((upper - lower) / 2)
    return np.mean(scaled > SATURATED, axis=(1, 2))


def recalls(task, method) -> dict[str, np.ndarray]:
    """The learned networks' free-running recall of the sequence with each feedback of
    :data:`FEEDBACKS`: per feedback (B, n, dof)."""
    from methods.sequential_network.trial import free_run

    learned = method.learned_
    return {
        feedback: free_run(learned.net, learned.model, task, 0, len(task.sequences[0]), feedback)
        for feedback in FEEDBACKS
    }


def _run(task, seeds: list[int], quick: bool, overrides: dict, power: float) -> tuple[pd.DataFrame, np.ndarray, dict]:
    """One condition: per seed, trials run and to tolerance, the solution's smoothness, per
    recall whether it is within tolerance, its largest error and its saturation, the descent
    agreement of the (distorted) model and its identification error; the target-feedback
    recalls (B, n, dof); the learner's parameters."""
    method, solutions, _ = learn(
        task, seeds, quick, **overrides, model_distortion=power, trials=TRIALS, patience=TRIALS
    )
    recalled = recalls(task, method)
    positive, cosine = descent_agreement(task, method.learned_.model, seeds[0])
    rows = {
        "seed": seeds,
        "trials": [s.info["trials"] for s in solutions],
        "trials_to_tolerance": [trials_to_tolerance(task, s) for s in solutions],
    }
    found = [solution_postures(task, s) for s in solutions]
    rows["solved"] = [x is not None for x in found]
    rows["smoothness"] = [np.nan if x is None else smoothness([x], task.sequences) for x in found]
    for feedback, x in recalled.items():
        error = step_errors(task, task.sequences[0], x).max(axis=1)
        rows[f"recall_{feedback}_error"] = error
        rows[f"recall_{feedback}_satisfied"] = error <= task.tolerance
        rows[f"recall_{feedback}_saturation"] = saturation(task, x)
        rows[f"recall_{feedback}_smoothness"] = [smoothness([xb], task.sequences) for xb in x]
    rows |= {
        "descent_share": positive,
        "descent_cosine": cosine,
        "model_rms_error": [s.info["model_rms_error"] for s in solutions],
    }
    params = make(
        "sequential-network", **overrides, model_distortion=power, trials=TRIALS, patience=TRIALS
    ).param_dict()
    return pd.DataFrame(rows), recalled["target"], params


def _median(values) -> float:
    """The median of the finite values, NaN if none."""
    values = np.asarray(values, dtype=float)
    return float(np.median(values[np.isfinite(values)])) if np.isfinite(values).any() else float("nan")


def _ablation_row(label: str, overrides: dict, power: float, g: pd.DataFrame) -> dict:
    """One line of the ablation table: the condition and what it measured over the seeds."""
    solved = g.solved.astype(bool)
    return {
        "condition": label,
        "noise_power": power,
        "momentum": overrides.get("momentum", 0.9),
        "model_batch": overrides.get("model_batch", 10),
        "trials_stated": TRIALS,
        "trials_run_min": int(g.trials.min()),
        "trials_run_max": int(g.trials.max()),
        "seeds_solved_in_learning": int(solved.sum()),
        "trials_to_tolerance_median": _median(g.trials_to_tolerance),
        "smoothness_median_solved": _median(g.smoothness),
        **{f"seeds_recall_{f}_within_tolerance": int(g[f"recall_{f}_satisfied"].sum()) for f in FEEDBACKS},
        **{
            f"saturation_{f}_{which}": _median(g[f"recall_{f}_saturation"][mask])
            for f in FEEDBACKS
            for which, mask in (("failing", ~solved), ("solving", solved))
        },
        "descent_share_median": _median(g.descent_share),
        "model_rms_error_median": _median(g.model_rms_error),
    }


def _defaults_sentence(runs: dict[str, pd.DataFrame], n: int) -> str:
    """The defaults' ablation at noise 0.5 in words (empty when it was not run): how many seeds
    solve it, in how many trials against the defaults without noise, and how saturated the
    failing seeds' recalls are."""
    if DEFAULTS_NOISY not in runs:
        return ""
    g, clean = runs[DEFAULTS_NOISY], runs["defaults, noise 0"]
    failing = g[~g.solved.astype(bool)]
    return (
        f" With the defaults (momentum 0.9, a ten-posture identification trial) {int(g.solved.sum())} of {n} "
        f"solve it at noise {PAPER_POWER:g} ({_median(g.trials_to_tolerance):.0f} trials against "
        f"{_median(clean.trials_to_tolerance):.0f} without noise), and the failing seeds' recalls have "
        f"{_median(failing.recall_target_saturation):.0%} of their units saturated (median)."
    )


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    best = optimum(task, quick)
    runs, recalled, params, shown, table = {}, {}, {}, {}, []
    for label, (overrides, power) in conditions(quick).items():
        runs[label], recalled[label], params[label] = _run(task, seeds, quick, overrides, power)
        table.append(_ablation_row(label, overrides, power, runs[label]))
    rows = pd.concat([g.assign(condition=label) for label, g in runs.items()], ignore_index=True)
    clean, noisy = runs[CLEAN], runs[NOISY]
    numbers = {
        "seeds": float(len(seeds)),
        "solved_clean": float(clean.solved.sum()),
        "solved_noisy": float(noisy.solved.sum()),
        "trials_clean": _median(clean.trials_to_tolerance),
        "trials_noisy": _median(noisy.trials_to_tolerance),
        "smoothness_clean": _median(clean.smoothness),
        "smoothness_noisy": _median(noisy.smoothness),
        **{f"solved_recall_{f}_noisy": float(noisy[f"recall_{f}_satisfied"].sum()) for f in FEEDBACKS},
        "solved_and_recalled_noisy": float((noisy.solved & noisy.recall_target_satisfied).sum()),
    }
    measures = []
    for label, g in runs.items():
        solved = g.solved.astype(bool)
        measures += [
            Measure.of(f"{label}: trials run", g.trials),
            Measure.share(f"{label}: an exact solution found in learning", g.solved),
            Measure.of(f"{label}: trials to tolerance", g.trials_to_tolerance),
            Measure.of(
                f"{label}: smoothness of the solution (articulatory units^2)",
                g.smoothness,
                optimum=best.metrics.smoothness,
            ),
            *[
                Measure.share(f"{label}: recall with {f} feedback within tolerance", g[f"recall_{f}_satisfied"])
                for f in FEEDBACKS
            ],
            Measure.of(
                f"{label}: saturated units in the target-feedback recall, failing seeds",
                g.recall_target_saturation[~solved],
            ),
            Measure.of(
                f"{label}: saturated units in the target-feedback recall, solving seeds",
                g.recall_target_saturation[solved],
            ),
            Measure.of(f"{label}: share of steps J'^T e descending the true error", g.descent_share),
        ]
    n = len(seeds)
    failing = noisy[~noisy.solved.astype(bool)]
    verdict = (
        f"PAPER with noise of half the weights' power: {int(numbers['solved_noisy'])} of {n} seeds find an exact "
        f"solution in learning (noise 0: {int(numbers['solved_clean'])}), in {numbers['trials_noisy']:.0f} trials to "
        f"tolerance against {numbers['trials_clean']:.0f}, smoothness {numbers['smoothness_noisy']:.3f} against "
        f"{numbers['smoothness_clean']:.3f} (medians over the seeds that solve it); in recall "
        f"{int(numbers['solved_recall_target_noisy'])} of {n} are within tolerance with the target units' outputs "
        f"fed back (the paper's), {int(numbers['solved_recall_sensed_noisy'])} with the plant's endpoint. The failing "
        f"seeds' target-feedback recalls have {_median(failing.recall_target_saturation):.0%} of their units "
        f"saturated (median; solving seeds "
        f"{_median(noisy.recall_target_saturation[noisy.solved.astype(bool)]):.0%}); the distorted model's steps "
        f"J'^T e descend the true error for {noisy.descent_share.median():.0%} of random postures and errors "
        f"(noise 0: {clean.descent_share.median():.0%}).{_defaults_sentence(runs, n)} Trials run: "
        + "; ".join(f"{r['condition']}: {r['trials_run_min']}-{r['trials_run_max']}" for r in table)
        + "."
    )
    headline = (
        f"noise {PAPER_POWER:g}: {int(numbers['solved_noisy'])}/{n} seeds solve it, in "
        f"{numbers['trials_noisy']:.0f} trials (clean {numbers['trials_clean']:.0f}), smoothness "
        f"{numbers['smoothness_noisy']:.3f} (clean {numbers['smoothness_clean']:.3f})"
    )
    for i, label in enumerate((CLEAN, NOISY)):
        g = runs[label]
        k, which = shown_seed(g.smoothness, seeds, f"smoothness ({int(g.solved.sum())}/{n} solved)")
        shown |= {f"postures_{i}": recalled[label][k], f"which_{i}": np.array(which), f"label_{i}": np.array(label)}
    paper_rows = rows[rows.condition.str.startswith("PAPER")]
    columns = ("solved", "trials_to_tolerance", "smoothness", "recall_target_saturation")
    data = shown | {
        "noise_power": np.array([params[c]["model_distortion"] for c in paper_rows.condition]),
        **{column: paper_rows[column].to_numpy(dtype=float) for column in columns},
    }
    if DEFAULTS_NOISY in runs:
        data |= {
            f"defaults_{column}": runs[DEFAULTS_NOISY][column].to_numpy(dtype=float)
            for column in ("solved", "recall_target_saturation")
        }
    ablations = pd.DataFrame(table)
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 18: the paper's recall (target feedback; ``postures_i``, steps x dof) with the clean
    and the distorted model (``label_i``; ``which_i`` names the seed, the one of median smoothness
    among the solving seeds); per noise power of the PAPER conditions, the trials to tolerance and
    the smoothness of the solving seeds, and the saturated share of the recall's units for the
    failing and the solving seeds (per row: ``noise_power``, ``solved``, ``trials_to_tolerance``,
    ``smoothness``, ``recall_target_saturation``), beside the defaults' at noise 0.5 where run
    (``defaults_solved``, ``defaults_recall_target_saturation``)."""
    task = load_task("cyclic-square")
    figure = Figure(figsize=(17, 4.2), layout="constrained")
    axes = figure.subplots(1, 5)
    for i, ax in enumerate(axes[:2]):
        which = str(data[f"which_{i}"])
        draw_sequence(
            ax,
            task,
            task.sequences[0],
            data[f"postures_{i}"],
            f"{data[f'label_{i}']}, target-feedback recall\n" + textwrap.fill(which, 48),
        )
    powers = np.unique(data["noise_power"])
    solved = data["solved"].astype(bool)
    for ax, column, label in (
        (axes[2], "trials_to_tolerance", "trials to tolerance"),
        (axes[3], "smoothness", "smoothness of the solution"),
    ):
        values = [data[column][(data["noise_power"] == p) & solved] for p in powers]
        ax.boxplot([v if len(v) else [np.nan] for v in values], tick_labels=[f"{p:g}" for p in powers])
        ax.set_xlabel("noise power / weight power")
        ax.set_ylabel(f"{label} (solving seeds)")
        ax.grid(alpha=0.3)
    ax = axes[4]
    columns = [(data["noise_power"] == p, data["recall_target_saturation"], solved) for p in powers]
    ticks = [f"{p:g}" for p in powers]
    if "defaults_solved" in data:  # the defaults' ablation at the paper's noise
        defaults_solved = data["defaults_solved"].astype(bool)
        columns.append(
            (np.ones(len(defaults_solved), dtype=bool), data["defaults_recall_target_saturation"], defaults_solved)
        )
        ticks.append(f"{PAPER_POWER:g}\ndefaults")
    for k, (rows, values, ok) in enumerate(columns):
        for offset, mask, colour, name in ((-0.1, ~ok, "crimson", "failing"), (0.1, ok, "navy", "solving")):
            v = values[rows & mask]
            ax.scatter(np.full(len(v), k + offset), v, color=colour, s=14, label=name if k == 0 else None)
    ax.set_xticks(range(len(ticks)), ticks)
    ax.set_xlabel("noise power / weight power")
    ax.set_ylabel(f"share of recalled units at |x| > {SATURATED:g}")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    figure.suptitle("Figure 18: learning with a distorted forward model (PAPER)", fontsize=10)
    return save_figure(figure, figures / "fig18_distorted_model")


STUDY = PaperStudy(
    name="paper-fig18",
    figure="Fig. 18",
    claim="The power in the noise was one-half the power in the original weights ... it was still possible "
    "for the system to find an exact solution to the problem, even with an distorted model. The "
    "distortion had two effects on the solution: first, it took longer to learn the sequence than "
    "before, and second, the solution was fairly awkward",
    short_claim="With a half-power-noise model an exact solution is found, slower and awkward.",
    measured="with PAPER, noise 0.5 against 0: seeds that find an exact solution in learning, their trials to "
    "tolerance and smoothness; both recalls; saturated units of failing and solving seeds",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "noise powers 0.25 and 1 beside the paper's 0.5",
        "the defaults (momentum 0.9, a ten-posture identification trial) at noise 0 and 0.5",
        "both recalls: target units' outputs (the paper's) and the plant's endpoint fed back",
    ),
    rule=RULE,
)
