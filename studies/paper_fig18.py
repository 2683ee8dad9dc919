"""``paper-fig18``: inaccuracies in the model. After identification the forward model's weights
are distorted by Gaussian noise whose power is a fraction of each weight tensor's mean power
(variance ``fraction x`` its mean square, per tensor), then frozen; the network learns
``cyclic-square`` through the distorted model's Jacobian.

The protocol (:func:`studies._protocol.protocol`): the paper's rule
(:data:`~methods.sequential_network.params.PAPER`: steepest descent, a one-posture identification
trial, the target units' outputs fed back in recall) at the reproduction's one calibrated learning
rate ``alpha`` (:data:`studies._protocol.CALIBRATION_RULE`, fixed before any claim; not chosen for
this study), with noise 0.5 of the weights' power (the paper's) against noise 0, each run to at
most :data:`TRIALS` trials with no stop on a stall (``patience = trials``; a network stops when it
performs the sequence, the paper's stop). The same seed gives the same network and model before
the distortion, so noise 0 and noise 0.5 are paired per seed.

"It took longer to learn the sequence than before" presupposes that the network learned it before:
a seed *learned* if its noise-free network performs the sequence in the paper's recall within
tolerance, and the distorted model is judged on those seeds only (below half of them, "not
testable under this protocol"). A network "finds an exact solution" when a learning trial's
largest step error is within the task's tolerance (Fig. 9's measure; the error of a trial is
measured on the plant: "the error vectors y* - y can still be computed correctly"); its solution
is the postures of that trial.

The claim has parts of two kinds (:data:`~workbench.paper.reproduction.CLAIM_KINDS`): "it was still
possible for the system to find an exact solution" is existential (at least one learned seed finds
one at noise 0.5; the study's ``kind``); "it took longer to learn" and "the solution was fairly
awkward" are typical behaviour (medians over the learned seeds: trials to tolerance, a seed that
finds no solution counted as more than the cap; and the solution's smoothness against the same
seeds' noise-free solution, over the seeds that found one).

Both recalls are reported: the paper's (the target units' outputs fed back, ``target``) and the
plant's endpoint fed back (``sensed``), and, per recall, the share of articulatory units within 2 %
of their bounds (``|x| > 0.98`` in units of the half range: saturated logistic units, whose
derivative nearly vanishes), for the seeds that fail and those that succeed. Ablation: noise 1.
The sensitivity table (:func:`studies._paper.sensitivity`) runs noise 0 and 0.5 on the first 5
seeds at ``alpha / 3``, ``3 alpha`` and with momentum 0.9 (off-paper); a row whose noise-free
networks mostly did not learn skips its noise-0.5 run.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import (
    QUICK_TRIALS,
    error_curve,
    learn,
    optimum,
    sensitivity,
    setting_params,
    shown_seed,
    trial_records,
    trials_to_tolerance,
)
from studies._protocol import calibrate, protocol
from workbench.measure.metrics import smoothness, step_errors
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import LEARNED_QUORUM, Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

PAPER_POWER = 0.5
TRIALS = 1500
"""Most learning trials (ours: the paper gives no cap); every condition may run them all
(:data:`~studies._paper.QUICK_TRIALS` at reduced size)."""
LEARNED = "the noise-free network performs the sequence in the paper's recall (target feedback) within tolerance"
"""What a seed must have learned before the distorted model is judged on it."""
SATURATED = 0.98
"""An articulatory unit within 2 % of its bound, in units of its half range, is saturated."""
SAMPLES = 200  # random postures per network for the Jacobian comparison
FEEDBACKS = ("target", "sensed")
"""The recalls: the paper's (the target units' outputs fed back) and the plant's endpoint."""


def _slower_rougher(numbers) -> bool:
    return (
        numbers["trials_noisy"] > numbers["trials_clean"] and numbers["smoothness_noisy"] > numbers["smoothness_clean"]
    )


RULE = Rule(
    reading=Reading(
        "on the seeds whose noise-free network learned the sequence (performed in the paper's recall), with "
        "Gaussian noise of 0.5 of each model weight tensor's power under the protocol (no stop on patience): "
        "'it was still possible ... to find an exact solution' is existential, so at least one learned seed "
        "reaches the task's tolerance on a learning trial (Fig. 9's measure); 'it took longer to learn' and 'the "
        "solution was fairly awkward' are typical behaviour, so the median over the learned seeds of the trials "
        "to tolerance (a seed that finds no solution counts as more than the cap) exceeds the noise-free median, "
        "and the median smoothness cost of the solutions (the postures of the first trial within tolerance) "
        "exceeds that of the same seeds' noise-free solutions: supported if all three hold; partly supported if "
        "a solution is found but not both slower and rougher; not supported if none is",
        lambda n: (
            "not supported" if n["solved_noisy"] < 1 else "supported" if _slower_rougher(n) else "partly supported"
        ),
    ),
    stricter=Reading(
        "at least half of the learned seeds at noise 0.5 reach tolerance in learning and perform it within "
        "tolerance in the paper's recall (the target units' outputs fed back), slower and rougher as in the "
        "reading: supported; at least one learned seed reaches tolerance in learning: partly supported; none: "
        "not supported",
        lambda n: (
            "supported"
            if n["solved_and_recalled_noisy"] >= 0.5 * n["seeds_learned"] and _slower_rougher(n)
            else "partly supported"
            if n["solved_noisy"] >= 1
            else "not supported"
        ),
    ),
    looser=Reading(
        "any learned seed at noise 0.5 reaches tolerance in learning or in a recall with either feedback, "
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


def conditions(quick: bool) -> dict[str, float]:
    """The noise powers by label. The reading's are ``noise 0`` and ``noise 0.5``; ``quick`` keeps
    those."""
    found = {f"noise {power:g}": power for power in (0.0, PAPER_POWER, 1.0)}
    return {label: found[label] for label in (CLEAN, NOISY)} if quick else found


CLEAN, NOISY = "noise 0", f"noise {PAPER_POWER:g}"
"""The reading's two conditions."""


def cap(quick: bool) -> int:
    """The trial cap: :data:`TRIALS`, :data:`~studies._paper.QUICK_TRIALS` at reduced size."""
    return QUICK_TRIALS if quick else TRIALS


def structural(quick: bool, power: float | None = None) -> dict:
    """The study's settings of the simulation (beside the learning rule): the cap, no stop on a
    stall, and the noise power if given."""
    found = {"trials": cap(quick), "patience": cap(quick)}
    return found if power is None else found | {"model_distortion": power}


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


def _run(task, seeds: list[int], quick: bool, overrides: dict, power: float) -> tuple[pd.DataFrame, np.ndarray]:
    """One condition: per seed, trials run and to tolerance, the solution's smoothness, per
    recall whether it is within tolerance, its largest error and its saturation, the descent
    agreement of the (distorted) model and its identification error; the target-feedback
    recalls (B, n, dof). ``overrides`` are the learning rule's (the protocol's or a sensitivity
    variant's, with :func:`structural`); ``power`` sets the noise."""
    method, solutions, _ = learn(task, seeds, quick, **(overrides | {"model_distortion": power}))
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
    return pd.DataFrame(rows), recalled["target"]


def _median(values) -> float:
    """The median of the finite values, NaN if none."""
    values = np.asarray(values, dtype=float)
    return float(np.median(values[np.isfinite(values)])) if np.isfinite(values).any() else float("nan")


def _ablation_row(label: str, power: float, g: pd.DataFrame, learned: np.ndarray, trials: int) -> dict:
    """One line of the ablation table: the condition and what it measured over the learned seeds."""
    g = g[learned]
    solved = g.solved.astype(bool)
    return {
        "condition": label,
        "noise_power": power,
        "trials_stated": trials,
        "seeds_learned": int(len(g)),
        "trials_run_min": int(g.trials.min()) if len(g) else 0,
        "trials_run_max": int(g.trials.max()) if len(g) else 0,
        "seeds_solved_in_learning": int(solved.sum()),
        "trials_to_tolerance_median_solving": _median(g.trials_to_tolerance),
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


def _numbers(clean: pd.DataFrame, noisy: pd.DataFrame, trials: int) -> dict[str, float]:
    """What the rule reads, over the seeds whose noise-free network learned (``clean``'s recall
    within tolerance): the paired noise-free and noisy figures (trials to tolerance with an unsolved
    seed as ``trials + 1``, more than the cap; smoothness over the seeds that solve it noisy)."""
    learned = clean.recall_target_satisfied.to_numpy(dtype=bool)
    c, z = clean[learned], noisy[learned]
    both = z.solved.to_numpy(dtype=bool)
    censored = lambda v: np.where(np.isfinite(v), v, trials + 1)  # noqa: E731
    return {
        "seeds": float(len(clean)),
        "seeds_learned": float(learned.sum()),
        "solved_clean": float(c.solved.sum()),
        "solved_noisy": float(z.solved.sum()),
        "trials_clean": _median(censored(c.trials_to_tolerance.to_numpy(dtype=float))),
        "trials_noisy": _median(censored(z.trials_to_tolerance.to_numpy(dtype=float))),
        "smoothness_clean": _median(c.smoothness[both]),
        "smoothness_noisy": _median(z.smoothness[both]),
        **{f"solved_recall_{f}_noisy": float(z[f"recall_{f}_satisfied"].sum()) for f in FEEDBACKS},
        "solved_and_recalled_noisy": float((z.solved & z.recall_target_satisfied).sum()),
    }


def _trials(value: float, trials: int) -> str:
    """A median of trials to tolerance in words: ``more than`` the cap where censored."""
    return f"more than {trials}" if value > trials else f"{value:.0f}"


def _smoothness(numbers) -> str:
    """The paired smoothness medians in words."""
    if np.isnan(numbers["smoothness_noisy"]):
        return "no distorted-model solution to compare the smoothness of"
    return (
        f"the solutions' smoothness is {numbers['smoothness_noisy']:.3f} against {numbers['smoothness_clean']:.3f} "
        "for the same seeds without noise (medians over the seeds that solve it)"
    )


def _figure(numbers, trials: int) -> str:
    """The key figure in words."""
    if not numbers["seeds_learned"]:
        return "no noise-free network learned"
    return (
        f"{numbers['solved_noisy']:.0f} of {numbers['seeds_learned']:.0f} learned seeds solve it at noise "
        f"{PAPER_POWER:g}; median {_trials(numbers['trials_noisy'], trials)} trials to tolerance against "
        f"{_trials(numbers['trials_clean'], trials)} without noise"
    )


def _measure(task, quick: bool, overrides: dict, seeds: list[int]) -> tuple[dict[str, float], float, str]:
    """One sensitivity row: noise 0 and noise 0.5 under ``overrides`` on ``seeds``; where fewer
    than half of the noise-free networks learned (the row is not testable whatever noise 0.5
    gives), noise 0.5 is not run and its numbers are NaN."""
    clean, _ = _run(task, seeds, quick, overrides, 0.0)
    share = float(clean.recall_target_satisfied.mean())
    if share < LEARNED_QUORUM:
        numbers = _numbers(clean, clean.assign(solved=False), cap(quick))
        numbers |= {k: float("nan") for k in numbers if k.endswith("_noisy")}
        return (
            numbers,
            share,
            f"{numbers['seeds_learned']:.0f} of {len(seeds)} learned without noise; noise {PAPER_POWER:g} not run",
        )
    noisy, _ = _run(task, seeds, quick, overrides, PAPER_POWER)
    numbers = _numbers(clean, noisy, cap(quick))
    return numbers, share, _figure(numbers, cap(quick))


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    best = optimum(task, quick)
    trials = cap(quick)
    runs, recalled, shown = {}, {}, {}
    for label, power in conditions(quick).items():
        runs[label], recalled[label] = _run(task, seeds, quick, protocol(**structural(quick)), power)
    clean, noisy = runs[CLEAN], runs[NOISY]
    learned = clean.recall_target_satisfied.to_numpy(dtype=bool)
    table = [_ablation_row(label, conditions(quick)[label], g, learned, trials) for label, g in runs.items()]
    rows = pd.concat([g.assign(condition=label, learned=learned) for label, g in runs.items()], ignore_index=True)
    numbers = _numbers(clean, noisy, trials)
    variants = sensitivity(
        lambda overrides, few: _measure(task, quick, overrides, few),
        (numbers, float(learned.mean()), _figure(numbers, trials)),
        seeds,
        **structural(quick),
    )
    measures = []
    for label, g in runs.items():
        g = g[learned]
        solved = g.solved.astype(bool)
        measures += [
            Measure.of(f"{label}: trials run (learned seeds)", g.trials),
            Measure.share(f"{label}: an exact solution found in learning (learned seeds)", g.solved),
            Measure.of(f"{label}: trials to tolerance (learned seeds that solve it)", g.trials_to_tolerance),
            Measure.of(
                f"{label}: smoothness of the solution (articulatory units^2)",
                g.smoothness,
                optimum=best.metrics.smoothness,
            ),
            *[
                Measure.share(f"{label}: recall with {f} feedback within tolerance", g[f"recall_{f}_satisfied"])
                for f in FEEDBACKS
            ],
            *(
                [
                    Measure.of(
                        f"{label}: saturated units in the target-feedback recall, failing seeds",
                        g.recall_target_saturation[~solved],
                    )
                ]
                if (~solved).any()
                else []
            ),
            Measure.of(
                f"{label}: saturated units in the target-feedback recall, solving seeds",
                g.recall_target_saturation[solved],
            ),
            Measure.of(f"{label}: share of steps J'^T e descending the true error", g.descent_share),
        ]
    n, k = len(seeds), int(learned.sum())
    z = noisy[learned]
    failing = z[~z.solved.astype(bool)]
    solving = z.trials_to_tolerance.to_numpy(dtype=float)
    solving = solving[np.isfinite(solving)]
    over_solving = (
        f"; over the {solving.size} that solve it, {np.median(solving):.0f}, as in the measures table"
        if 0 < solving.size < k
        else ""
    )
    both = z.solved.to_numpy(dtype=bool)
    rougher = int((z.smoothness[both].to_numpy() > clean[learned].smoothness[both].to_numpy()).sum())
    paired = f"; {rougher} of the {int(both.sum())} paired seeds are rougher with noise" if both.any() else ""
    solving_share = _median(z.recall_target_saturation[z.solved.astype(bool)])
    saturated = (
        f"The failing seeds' target-feedback recalls have {_median(failing.recall_target_saturation):.0%} of "
        f"their units saturated (median"
        + (f"; solving seeds {solving_share:.0%})" if np.isfinite(solving_share) else "; no solving seeds)")
        if len(failing)
        else "No seed fails; the solving seeds' target-feedback recalls have "
        f"{_median(z.recall_target_saturation):.0%} of their units saturated (median)"
    )
    verdict = (
        f"{k} of {n} noise-free networks learned cyclic-square under the protocol (alpha = {calibrate().alpha:g}; "
        f"performed in the paper's recall within tolerance, cap {trials} trials). With noise of half the weights' "
        f"power, {int(numbers['solved_noisy'])} of those {k} find an exact solution in learning; the median "
        f"trials to tolerance over the {k} are {_trials(numbers['trials_noisy'], trials)} against "
        f"{_trials(numbers['trials_clean'], trials)} without noise (a seed that finds none counts as more than "
        f"{trials}, which the rule reads{over_solving}); {_smoothness(numbers)}{paired}. In recall "
        f"{int(numbers['solved_recall_target_noisy'])} of "
        f"{k} are within tolerance with the target units' outputs fed back (the paper's), "
        f"{int(numbers['solved_recall_sensed_noisy'])} with the plant's endpoint. {saturated}; the distorted "
        f"model's steps "
        f"J'^T e descend the true error for {z.descent_share.median():.0%} of random postures and errors "
        f"(noise 0: {clean.descent_share[learned].median():.0%}). Trials run: "
        + "; ".join(f"{r['condition']}: {r['trials_run_min']}-{r['trials_run_max']}" for r in table)
        + "."
    )
    headline = (
        f"{k}/{n} learned; noise {PAPER_POWER:g}: {int(numbers['solved_noisy'])}/{k} solve it, "
        f"{_trials(numbers['trials_noisy'], trials)} trials ("
        + (
            f"unsolved >{trials}; solved {np.median(solving):.0f}; "
            if 0 < solving.size < k and numbers["trials_noisy"] <= trials
            else ""
        )
        + f"clean {_trials(numbers['trials_clean'], trials)}), smoothness "
        f"{numbers['smoothness_noisy']:.3f} (clean {numbers['smoothness_clean']:.3f})"
    )
    for i, label in enumerate((CLEAN, NOISY)):
        g = runs[label]
        pool = g.smoothness.where(learned) if learned.any() else g.smoothness
        j, which = shown_seed(pool, seeds, f"smoothness ({int(g.solved[learned].sum())}/{k} learned seeds solved)")
        shown |= {f"postures_{i}": recalled[label][j], f"which_{i}": np.array(which), f"label_{i}": np.array(label)}
    on = rows[rows.learned]
    columns = ("solved", "trials_to_tolerance", "smoothness", "recall_target_saturation")
    data = shown | {
        "noise_power": np.array([conditions(quick)[c] for c in on.condition]),
        **{column: on[column].to_numpy(dtype=float) for column in columns},
    }
    params = setting_params(
        protocol(**structural(quick, PAPER_POWER)),
        {label: protocol(**structural(quick, power)) for label, power in conditions(quick).items() if label != NOISY},
    )
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        ablations=pd.DataFrame(table),
        params=params,
        learned=Learned.of(LEARNED, learned, f"{trials} trials"),
        variants=variants,
        protocol=calibrate().record(),
    )


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 18: the paper's recall (target feedback; ``postures_i``, steps x dof) with the clean
    and the distorted model (``label_i``; ``which_i`` names the seed, the one of median smoothness
    among the learned seeds that solve it); per noise power, the trials to tolerance and
    the smoothness of the solving seeds, and the saturated share of the recall's units for the
    failing and the solving seeds (per row of a learned seed: ``noise_power``, ``solved``,
    ``trials_to_tolerance``, ``smoothness``, ``recall_target_saturation``)."""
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
    for ax, column, label, title in (
        (axes[2], "trials_to_tolerance", "trials to tolerance", "trials to tolerance, solving seeds"),
        (
            axes[3],
            "smoothness",
            "smoothness of the solution (articulatory units$^2$)",
            "smoothness of the solution, solving seeds",
        ),
    ):
        values = [data[column][(data["noise_power"] == p) & solved] for p in powers]
        ax.boxplot(
            [v if len(v) else [np.nan] for v in values],
            tick_labels=[f"{p:g}\n(n = {len(v)})" for p, v in zip(powers, values)],
        )
        ax.set_xlabel("noise power / weight power")
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    ax = axes[4]
    columns = [(data["noise_power"] == p, data["recall_target_saturation"], solved) for p in powers]
    ticks = [f"{p:g}" for p in powers]
    for k, (rows, values, ok) in enumerate(columns):
        for offset, mask, colour, name in ((-0.1, ~ok, "crimson", "failing"), (0.1, ok, "navy", "solving")):
            v = values[rows & mask]
            ax.scatter(np.full(len(v), k + offset), v, color=colour, s=14, label=name if k == 0 else None)
    ax.set_xticks(range(len(ticks)), ticks)
    ax.set_xlabel("noise power / weight power")
    ax.set_ylabel(f"share of recalled units at |x| > {SATURATED:g}")
    ax.set_title("saturated units in the target-feedback recall", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    figure.suptitle(
        "Figure 18: learning with a distorted forward model (the protocol: PAPER at the calibrated alpha)", fontsize=10
    )
    return save_figure(figure, figures / "fig18_distorted_model")


STUDY = PaperStudy(
    name="paper-fig18",
    figure="Fig. 18",
    claim="The power in the noise was one-half the power in the original weights. ... As can be seen, it was "
    "still possible for the system to find an exact solution to the problem, even with an distorted model. "
    "The distortion had two effects on the solution: first, it took longer to learn the sequence than before, "
    "and second, the solution was fairly awkward, that is, the trajectory in articulatory space was less smooth "
    "than before.",
    short_claim="With a half-power-noise model an exact solution is found, slower and awkward.",
    measured="under the protocol, noise 0.5 against 0 on the seeds that learned without noise: seeds that find an "
    "exact solution in learning, their trials to tolerance and smoothness; both recalls; saturated units",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "noise power 1 beside the paper's 0.5",
        "both recalls: target units' outputs (the paper's) and the plant's endpoint fed back",
    ),
    rule=RULE,
    kind="existential",
)
