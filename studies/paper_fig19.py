"""``paper-fig19``: Manipulator II, each button pressed by the nearer endpoint (Fig. 19).

The protocol (:func:`studies._protocol.protocol`): one network per seed learns ``two-arm`` (four
buttons, two on each side, cyclic) under the paper's rule
(:data:`~methods.sequential_network.params.PAPER`: steepest descent) at the reproduction's one
calibrated learning rate ``alpha`` (:data:`studies._protocol.CALIBRATION_RULE`, fixed before any
claim; not chosen for this study), up to the learner's 1500 trials; at every step the button is
assigned to the endpoint nearest to it (:class:`~workbench.model.constraints.ButtonConstraint`), the
other endpoint is free (don't-care). A seed *learned* if its recall performs the sequence within
tolerance (satisfied); the claim is judged on those seeds only (below half of them, "not testable
under this protocol").

The claim has two parts of two kinds (:data:`~workbench.paper.reproduction.CLAIM_KINDS`). "The system
was able to find the obvious endpoint-to-button assignments" is existential (what the system can
do): at least one learned seed finds them. "The system coarticulates: ... the other endpoint
tends to anticipate or persevere" is typical behaviour: the median over the learned seeds of the
free endpoint's distance, against chance. The study's ``kind`` is ``typical``, the part the
verdict turns on once an assignment is found. The sensitivity table
(:func:`studies._paper.sensitivity`) re-learns on the first 5 seeds at ``alpha / 3``, ``3 alpha``
and with momentum 0.9 (off-paper) and reads the same numbers.

Measured per seed, on the recall:

- the assignment (which endpoint presses each button) against the obvious one, the endpoint on
  the button's side, which is also ``trajopt``'s; and the last learning trial whose assignment
  differed from it (the assignment may change during learning);
- whether the recall satisfies the task;
- coarticulation, the free endpoint's motion: at each step, the distance from the free endpoint
  to the nearer of the buttons it pressed last and presses next (its own previous and next
  actions in the cyclic sequence), and the share of free steps at which it is within
  :data:`NEAR` of one of them; the references are the same distance (mean over the steps) at
  random postures (uniform within the bounds, :data:`RANDOM_POSTURES` draws) and at the neutral
  posture ``x = 0``, and ``trajopt``'s optimum gives its own.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import SequentialNetworkParams
from studies._paper import (
    QUICK_TRIALS,
    learn,
    optimum,
    sensitivity,
    setting_params,
    shown_seed,
    trial_postures,
    trials_to_tolerance,
)
from studies._protocol import calibrate, protocol
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

TRIALS = SequentialNetworkParams().trials
"""The trial cap at full size: the learner's default, 1500 (:data:`~studies._paper.QUICK_TRIALS` at reduced size)."""
NEAR = 0.1
"""Workspace units: a free endpoint this close to its previous or next button anticipates or
perseveres (a third of the 0.3 between an arm's two buttons)."""

RANDOM_POSTURES = 2000


LEARNED = "the sequence performed in recall within tolerance (satisfied)"
"""What a seed must have learned before the claim is judged on it."""


def _judge(numbers, chance: str, every_seed: bool = False) -> str:
    """On the learned seeds: ``supported`` if at least one finds the obvious assignment (every one
    with ``every_seed``) and the free endpoint's mean distance to its previous or next button lies
    below ``chance`` in the median learned seed (with ``every_seed``: in every learned seed, each
    also below the neutral posture's); ``partly supported`` if one of the two holds."""
    if every_seed:
        assigned = numbers["share obvious"] == 1.0
        coarticulates = numbers["share of seeds below chance and the neutral posture"] == 1.0
    else:
        assigned = numbers["seeds obvious"] >= 1
        coarticulates = numbers["median free-endpoint distance"] < numbers[chance]
    return (
        "supported"
        if assigned and coarticulates
        else "partly supported"
        if assigned or coarticulates
        else "not supported"
    )


RULE = Rule(
    reading=Reading(
        "on the seeds that learned (the sequence performed in recall): 'the system was able to find the obvious "
        "assignments' is existential, so at least one learned seed presses every button with the endpoint on its "
        "side; 'the system coarticulates ... tends to anticipate or persevere' is typical behaviour, so the median "
        "over the learned seeds of the free endpoint's mean distance to the button it pressed last or presses next "
        "lies below the 5th percentile of that distance at random postures (chance): supported if both hold; partly "
        "supported if one; otherwise not supported",
        lambda n: _judge(n, "random 5th percentile"),
    ),
    stricter=Reading(
        "every learned seed finds the obvious assignment, and every learned seed's free-endpoint distance lies "
        "below both the random 5th percentile and the neutral posture's",
        lambda n: _judge(n, "", every_seed=True),
    ),
    looser=Reading(
        "at least one learned seed finds the obvious assignment, and the median free-endpoint distance over the "
        "learned seeds lies below the median at random postures",
        lambda n: _judge(n, "random median"),
    ),
)


def random_reference(task, expected: list[int]) -> np.ndarray:
    """The free endpoint's mean distance to its previous or next button when every step's
    posture is random (uniform within the bounds), per draw."""
    rng = np.random.default_rng(19)
    plant, n = task.plant, len(task.sequences[0])
    values = []
    for _ in range(RANDOM_POSTURES):
        y = plant.fk(rng.uniform(plant.lower, plant.upper, (n, plant.dof)))
        values.append(float(np.mean(coarticulation(task, y, expected)["nearest"])))
    return np.array(values)


def obvious(task) -> list[int]:
    """Per step, the endpoint on the button's side: the one nearer to the button at the neutral
    posture."""
    y = task.plant.fk(np.zeros(task.plant.dof))
    return [step.assigned(y) for step in task.sequences[0].steps]


def coarticulation(task, y: np.ndarray, assignment: list[int]) -> dict[str, np.ndarray]:
    """Per step the free endpoint's distance to its previous and next buttons (cyclic), and
    whether it is nearer the next one (anticipation) than the previous (perseveration)."""
    steps = task.sequences[0].steps
    n = len(steps)
    groups = task.plant.endpoints
    previous, following = [], []
    for i in range(n):
        free = 1 - assignment[i]
        own = [k for k in range(n) if assignment[k] == free]
        if not own:
            previous.append(np.nan)
            following.append(np.nan)
            continue
        before = max((k for k in own if k < i), default=max(own))
        after = min((k for k in own if k > i), default=min(own))
        point = y[i, list(groups[free])]
        previous.append(float(np.linalg.norm(point - steps[before].button)))
        following.append(float(np.linalg.norm(point - steps[after].button)))
    previous, following = np.array(previous), np.array(following)
    return {
        "previous": previous,
        "next": following,
        "nearest": np.minimum(previous, following),
        "anticipates": following < previous,
    }


def _learn(task, seeds: list[int], quick: bool, overrides: dict, expected: list[int]):
    """Learn ``task`` under ``overrides``: the per-seed table, the solutions and per seed the
    recall's endpoints, assignment and coarticulation."""
    steps = task.sequences[0].steps
    _, solutions, metrics = learn(task, seeds, quick, **overrides)
    rows, found = [], []
    for seed, solution, m in zip(seeds, solutions, metrics):
        y = task.plant.fk(solution.x[0])
        assignment = [s.assigned(r) for s, r in zip(steps, y)]
        co = coarticulation(task, y, assignment)
        changed = [
            trial
            for trial, x in trial_postures(solution).items()
            if [s.assigned(r) for s, r in zip(steps, task.plant.fk(x))] != expected
        ]
        found.append((y, assignment, co))
        rows.append(
            {
                "seed": seed,
                "satisfied": m.satisfied,
                "max_error": m.max_error,
                "trials_to_tolerance": trials_to_tolerance(task, solution),
                "assignment": "".join(map(str, assignment)),
                "obvious": assignment == expected,
                "last_trial_other_assignment": max(changed, default=0),
                "trials_other_assignment": len(changed),
                "free_nearest_mean": float(np.nanmean(co["nearest"])),
                "free_near_share": float(np.mean(co["nearest"] <= NEAR)),
                "anticipation_share": float(np.mean(co["anticipates"])),
                **{f"free_step{i + 1}_previous": co["previous"][i] for i in range(len(steps))},
                **{f"free_step{i + 1}_next": co["next"][i] for i in range(len(steps))},
            }
        )
    return pd.DataFrame(rows), solutions, found


def _numbers(rows: pd.DataFrame, references: dict[str, float]) -> dict[str, float]:
    """What the rule reads, over the learned (satisfied) seeds; NaN where none learned."""
    on = rows[rows.satisfied.astype(bool)]
    nan = float("nan")
    return references | {
        "seeds learned": float(len(on)),
        "seeds obvious": float(on.obvious.sum()),
        "share obvious": float(on.obvious.mean()) if len(on) else nan,
        "median free-endpoint distance": float(on.free_nearest_mean.median()) if len(on) else nan,
        "share of seeds below chance and the neutral posture": float(
            np.mean(on.free_nearest_mean < min(references["random 5th percentile"], references["neutral posture"]))
        )
        if len(on)
        else nan,
    }


def _measured(rows: pd.DataFrame, references: dict[str, float]) -> tuple[dict[str, float], float, str]:
    """The sensitivity triple of one learning rule's run."""
    numbers = _numbers(rows, references)
    figure = (
        "no seed learned"
        if not numbers["seeds learned"]
        else f"{numbers['share obvious']:.0%} obvious; free endpoint a median "
        f"{numbers['median free-endpoint distance']:.3f} (workspace units) from its buttons"
    )
    return numbers, float(rows.satisfied.mean()), figure


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("two-arm")
    steps = task.sequences[0].steps
    expected = obvious(task)
    rows, solutions, found = _learn(task, seeds, quick, protocol(), expected)
    best = optimum(task, quick)
    y_best = task.plant.fk(best.solution.x[0])
    best_assignment = [s.assigned(r) for s, r in zip(steps, y_best)]
    best_co = coarticulation(task, y_best, best_assignment)
    neutral = np.tile(task.plant.fk(np.zeros(task.plant.dof)), (len(steps), 1))
    reference = float(np.mean(coarticulation(task, neutral, expected)["nearest"]))
    randoms = random_reference(task, expected)
    random_median, random_low = float(np.median(randoms)), float(np.percentile(randoms, 5))
    references = {"random 5th percentile": random_low, "random median": random_median, "neutral posture": reference}
    numbers = _numbers(rows, references)
    variants = sensitivity(
        lambda overrides, few: _measured(_learn(task, few, quick, overrides, expected)[0], references),
        _measured(rows, references),
        seeds,
    )
    learned = rows.satisfied.astype(bool)
    on = rows[learned]
    measures = [
        Measure.share("satisfied in recall (learned)", rows.satisfied),
        Measure.share(
            "assignment is the obvious one (each button by the endpoint on its side; learned seeds)", on.obvious
        ),
        Measure.of("trials to tolerance", rows.trials_to_tolerance),
        Measure.of("last learning trial with another assignment (learned seeds)", on.last_trial_other_assignment),
        Measure.of(
            f"free endpoint's distance to its previous or next button, mean over steps, learned seeds "
            f"(random postures: median {random_median:.3f}, 5th percentile {random_low:.3f}; "
            f"neutral posture: {reference:.3f})",
            on.free_nearest_mean,
            optimum=float(np.mean(best_co["nearest"])),
        ),
        Measure.of(
            f"share of free steps within {NEAR} of the previous or next button (learned seeds)",
            on.free_near_share,
            optimum=float(np.mean(best_co["nearest"] <= NEAR)),
        ),
        Measure.of(
            "share of free steps nearer the next button than the previous (anticipation; learned seeds)",
            on.anticipation_share,
            optimum=float(np.mean(best_co["anticipates"])),
        ),
    ]
    n, k_learned, k_obvious = len(seeds), int(learned.sum()), int(on.obvious.sum())
    nearest = numbers["median free-endpoint distance"]
    coarticulates = nearest < random_low
    verdict = (
        f"{k_learned} of {n} networks learned two-arm under the protocol (alpha = {calibrate().alpha:g}; the sequence "
        f"performed in recall within tolerance). Of those, {k_obvious} press every button with the endpoint on "
        f"its side (trajopt's assignment {''.join(map(str, best_assignment))}, the obvious "
        f"{''.join(map(str, expected))})"
        + (
            "; the obvious assignment holds from the first learning trial on in every learned seed (last trial "
            "with another assignment 0), so the existential half cannot fail here"
            if k_learned and k_obvious == k_learned and float(on.last_trial_other_assignment.max()) == 0
            else ""
        )
        + f". Their free endpoint stays a median {nearest:.3f} from the button it "
        f"pressed last or presses next (within {NEAR} at {float(on.free_near_share.median()):.0%} of free steps; "
        f"nearer the next one at {float(on.anticipation_share.median()):.0%}), against a median "
        f"{random_median:.3f} (5th percentile {random_low:.3f}) at random postures, {reference:.3f} at the "
        f"neutral posture and {float(np.mean(best_co['nearest'])):.3f} in trajopt's optimum: "
        + ("it anticipates or perseveres." if coarticulates else "no nearer than chance.")
    )
    headline = (
        f"{k_learned}/{n} learned; {k_obvious}/{k_learned} obvious assignments; free endpoint {nearest:.3f} from "
        f"its buttons (random 5th percentile {random_low:.3f})"
    )
    pool = rows.free_nearest_mean.where(learned) if learned.any() else rows.free_nearest_mean
    k, which = shown_seed(pool, seeds, "the free endpoint's distance (learned seeds)")
    y, assignment, _ = found[k]
    data = {
        "which": np.array(which),
        "postures": np.asarray(solutions[k].x[0]),
        "endpoints": y,
        "assignment": np.array(assignment),
        "nearest": np.array(rows.free_nearest_mean[k]),
    }
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        params=setting_params(protocol()),
        learned=Learned.of(LEARNED, learned, f"{QUICK_TRIALS if quick else TRIALS} trials"),
        variants=variants,
        protocol=calibrate().record(),
    )


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 19 for the seed ``which`` names (the median of the free endpoint's mean distance to
    its previous or next button, ``nearest``, workspace units): both arms' postures over the
    sequence (``postures``, steps x dof); each endpoint's path (``endpoints``, steps x 4) with the
    steps at which it is free marked (``assignment``: per step, the endpoint pressing the
    button)."""
    task = load_task("two-arm")
    y, assignment = data["endpoints"], data["assignment"]
    figure = Figure(figsize=(9.5, 4.4), layout="constrained")
    left, right = figure.subplots(1, 2)
    draw_sequence(left, task, task.sequences[0], data["postures"], "postures over the sequence")
    steps = task.sequences[0].steps
    buttons = np.array([s.button for s in steps])
    right.plot(buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=14, mew=1.5)
    for i, b in enumerate(buttons):
        right.annotate(f"B{i + 1}", b, textcoords="offset points", xytext=(8, -10), fontsize=7, color="crimson")
    for e, (group, colour) in enumerate(zip(task.plant.endpoints, ("navy", "darkgreen"))):
        path = y[:, list(group)]
        closed = np.vstack([path, path[:1]])
        right.plot(closed[:, 0], closed[:, 1], "-", color=colour, lw=1, alpha=0.6)
        for i, point in enumerate(path):
            free = assignment[i] != e
            right.plot(*point, "o" if not free else "x", color=colour, ms=7 if free else 5)
            right.annotate(str(i + 1), point, textcoords="offset points", xytext=(3, 3), fontsize=7, color=colour)
        right.plot([], [], "-", color=colour, label=f"endpoint {e + 1} (x: free)")
    right.set_aspect("equal")
    right.grid(alpha=0.3)
    right.legend(fontsize=7)
    right.set_xlabel("x (workspace units)", fontsize=8)
    right.set_ylabel("y (workspace units)", fontsize=8)
    right.set_title(
        f"endpoint paths; free endpoint within {data['nearest']:.3f}\nof its previous or next button on average",
        fontsize=9,
    )
    figure.suptitle(
        textwrap.fill(f"Figure 19: learning a sequence with the second manipulator ({data['which']})", 110),
        fontsize=10,
    )
    return save_figure(figure, figures / "fig19_two_arm")


STUDY = PaperStudy(
    name="paper-fig19",
    figure="Fig. 19",
    claim="The system was able to find the obvious endpoint-to-button assignments for this task. "
    "Furthermore, the system coarticulates: as the assigned endpoint touches a button, the other "
    "endpoint tends to anticipate or persevere other actions in the sequence.",
    short_claim="Obvious endpoint-to-button assignments are found; the free endpoint anticipates or perseveres.",
    measured="assignments over the sequence against the obvious one; satisfied; the free endpoint's "
    "distance to its previous or next button against the neutral posture's and trajopt's",
    reproduce=reproduce,
    draw=draw,
    rule=RULE,
    kind="typical",
)
