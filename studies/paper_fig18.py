"""``paper-fig18``: inaccuracies in the model. After identification the forward model's weights
are distorted by Gaussian noise whose power is a fraction of each weight tensor's mean power,
then frozen; the network learns ``cyclic-square`` through the distorted model's Jacobian.

Measured per seed and noise power (0, 0.25, 0.5 -- the paper's -- and 1.0): trials to tolerance,
whether the recall satisfies the task, and the smoothness of the recall, beside ``trajopt``'s
optimum. The error of a learning trial is measured on the plant (the paper: "the error vectors
y* - y can still be computed correctly"); the recall here feeds the state units the plant's
endpoints (``recall_feedback="sensed"``) rather than the target units' outputs, because a
distorted model's outputs are off by far more than the tolerance and would lead the recall away
from what was learned (with target feedback no seed's recall satisfies the task at noise 0.25).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, optimum, shown_seed, trials_to_tolerance
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

POWERS = (0.0, 0.25, 0.5, 1.0)
PAPER_POWER = 0.5
DRAWN = (0.0, PAPER_POWER)
"""The noise powers whose recalled postures Figure 18 draws."""
SAMPLES = 200  # random postures per network for the Jacobian comparison


def _baseline(numbers) -> bool:
    """Whether a noise-free seed reached tolerance: something to be slower and rougher than."""
    return numbers["solved_clean"] >= 1


def _slower_rougher(numbers) -> bool:
    return (numbers["trials_noisy"] > numbers["trials_clean"]
            and numbers["smoothness_noisy"] > numbers["smoothness_clean"])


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
        lambda n: ("not testable as stated" if not _baseline(n) else "not supported" if n["solved_noisy"] < 1
                   else "supported" if _slower_rougher(n) else "partly supported")),
    stricter=Reading(
        "at least half of the seeds at noise 0.5 reach tolerance in learning and perform it within "
        "tolerance in the paper's recall (the target units' outputs fed back), slower and rougher as "
        "in the reading: supported; at least one seed reaches tolerance in learning: partly "
        "supported; none: not supported (not testable as stated as in the reading)",
        lambda n: ("not testable as stated" if not _baseline(n) else
                   "supported" if n["solved_recall_target_noisy"] >= 0.5 * n["seeds"] and _slower_rougher(n) else
                   "partly supported" if n["solved_noisy"] >= 1 else "not supported")),
    looser=Reading(
        "any seed at noise 0.5 reaches tolerance in learning or in a recall with either feedback, "
        "whatever its speed and smoothness: supported; none: not supported",
        lambda n: ("supported" if max(n["solved_noisy"], n["solved_recall_target_noisy"],
                                      n["solved_recall_sensed_noisy"]) >= 1 else "not supported")),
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


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    best = optimum(task, quick)
    rows, shown = [], {}
    for power in POWERS:
        method, solutions, metrics = learn(task, seeds, quick, model_distortion=power, recall_feedback="sensed")
        positive, cosine = descent_agreement(task, method.learned_.model, seeds[0])
        for seed, solution, metric, share, cos in zip(seeds, solutions, metrics, positive, cosine):
            rows.append({"descent_share": share, "descent_cosine": cos, "noise_power": power, "seed": seed,
                         "trials_to_tolerance": trials_to_tolerance(task, solution),
                         "satisfied": metric.satisfied, "max_error": metric.max_error,
                         "smoothness": metric.smoothness, "model_rms_error": solution.info["model_rms_error"]})
        if power in DRAWN:
            smooth = [m.smoothness if m.satisfied else np.nan for m in metrics]
            satisfied = sum(m.satisfied for m in metrics)
            k, which = shown_seed(smooth, seeds, f"smoothness ({satisfied}/{len(seeds)} satisfied)")
            shown |= {f"postures_{DRAWN.index(power)}": np.asarray(solutions[k].x[0]),
                      f"which_{DRAWN.index(power)}": np.array(which)}
    table = pd.DataFrame(rows)
    by = {power: table[table.noise_power == power] for power in POWERS}
    measures = []
    for power in POWERS:
        group = by[power]
        measures += [
            Measure.of(f"noise {power:g}: trials to tolerance", group.trials_to_tolerance),
            Measure.share(f"noise {power:g}: satisfied in recall", group.satisfied),
            Measure.of(f"noise {power:g}: smoothness", group.smoothness[group.satisfied.astype(bool)],
                       optimum=best.metrics.smoothness),
            Measure.of(f"noise {power:g}: share of steps J'^T e descending the true error", group.descent_share),
        ]
    clean, noisy = by[0.0], by[PAPER_POWER]
    solved = int(noisy.satisfied.sum())
    trials = [float(np.nanmedian(g.trials_to_tolerance)) if g.trials_to_tolerance.notna().any() else np.nan
              for g in (noisy, clean)]
    smooth = [float(g.smoothness[g.satisfied.astype(bool)].median()) for g in (noisy, clean)]
    slower, rougher = trials[0] > trials[1], smooth[0] > smooth[1]
    supported = bool(solved >= 0.5 * len(seeds) and slower and rougher)
    verdict = (f"With noise of half the weights' power {solved} of {len(seeds)} seeds find an exact solution "
               f"(without noise: {int(clean.satisfied.sum())}); trials to tolerance {trials[0]:.0f} against "
               f"{trials[1]:.0f} and smoothness {smooth[0]:.3f} against {smooth[1]:.3f} (medians over the seeds "
               f"that reach them); the others stall with errors of "
               f"{noisy.max_error[~noisy.satisfied.astype(bool)].median():.2f} (median). The distorted model's "
               f"steps J'^T e have a positive inner product with the true J^T e for "
               f"{noisy.descent_share.median():.0%} of random postures and errors (without noise "
               f"{clean.descent_share.median():.0%}): the paper's condition holds only in part.")
    headline = (f"noise {PAPER_POWER:g}: {solved}/{len(seeds)} seeds solve it, in {trials[0]:.0f} trials (clean "
                f"{trials[1]:.0f}), smoothness {smooth[0]:.3f} (clean {smooth[1]:.3f})")
    columns = ("noise_power", "satisfied", "trials_to_tolerance", "smoothness")
    return Finding(measures, verdict, headline, table,
                   shown | {column: table[column].to_numpy(dtype=float) for column in columns}, supported=supported)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 18: the recalled postures (``postures_i``, steps x dof) with the clean and the
    distorted model (noise power ``DRAWN[i]``; ``which_i`` names the seed, the one of median
    smoothness); trials to tolerance and smoothness of the satisfied rows against the noise power
    (per row of results.csv: ``noise_power``, ``satisfied``, ``trials_to_tolerance``,
    ``smoothness``)."""
    task = load_task("cyclic-square")
    figure = Figure(figsize=(13, 3.8), layout="constrained")
    axes = figure.subplots(1, 4)
    for i, (ax, power) in enumerate(zip(axes[:2], DRAWN)):
        which = str(data[f"which_{i}"])
        draw_sequence(ax, task, task.sequences[0], data[f"postures_{i}"],
                      f"noise power {power:g}: " + which.replace(", ", ",\n", 1))
    satisfied = data["satisfied"].astype(bool)
    for ax, column, label in ((axes[2], "trials_to_tolerance", "trials to tolerance"),
                              (axes[3], "smoothness", "smoothness (satisfied seeds)")):
        values = [data[column][(data["noise_power"] == p) & satisfied] for p in POWERS]
        values = [v[np.isfinite(v)] for v in values]
        ax.boxplot([v if len(v) else [np.nan] for v in values], tick_labels=[f"{p:g}" for p in POWERS])
        ax.set_xlabel("noise power / weight power")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    figure.suptitle("Figure 18: learning with a distorted forward model", fontsize=10)
    return save_figure(figure, figures / "fig18_distorted_model")


STUDY = PaperStudy(
    name="paper-fig18",
    figure="Fig. 18",
    claim="The power in the noise was one-half the power in the original weights ... it was still possible "
          "for the system to find an exact solution to the problem, even with an distorted model. The "
          "distortion had two effects on the solution: first, it took longer to learn the sequence than "
          "before, and second, the solution was fairly awkward",
    short_claim="With a half-power-noise model an exact solution is found, slower and awkward.",
    measured="trials to tolerance, satisfied share and smoothness against noise power 0, 0.25, 0.5, 1.0",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "noise powers 0, 0.25 and 1.0 beside the paper's 0.5",
    ),
)
