"""``paper-fig19``: Manipulator II, each button pressed by the nearer endpoint (Fig. 19).

One network per seed learns ``two-arm`` (four buttons, two on each side, cyclic) under the
paper's rule (:data:`~methods.sequential_network.params.PAPER`); at every step the button is
assigned to the endpoint nearest to it (:class:`~workbench.constraints.ButtonConstraint`), the
other endpoint is free (don't-care).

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

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import (
    learn,
    optimum,
    setting_params,
    shown_seed,
    trial_postures,
    trials_to_tolerance,
)
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

NEAR = 0.1
"""Workspace units: a free endpoint this close to its previous or next button anticipates or
perseveres (a third of the 0.3 between an arm's two buttons)."""

RANDOM_POSTURES = 2000


def _judge(numbers, share: float, chance: str, every_seed: bool = False) -> str:
    """``supported`` if at least ``share`` of the seeds find the obvious assignment and satisfy the
    task in recall, and the free endpoint's mean distance to its previous or next button lies
    below ``chance`` (in the median seed; with ``every_seed``, in at least ``share`` of the seeds,
    each also below the neutral posture's); ``partly supported`` if one of the two holds."""
    assigned = min(numbers["share obvious"], numbers["share satisfied"]) >= share
    if every_seed:
        coarticulates = numbers["share of seeds below chance and the neutral posture"] >= share
    else:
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
        "supported if >= 80% of the seeds (the paper's rule) find the obvious assignment and >= 80% satisfy the "
        "task in recall, and the free endpoint's mean distance to the button it pressed last or presses next "
        "(median over seeds) lies below the 5th percentile of that distance at random postures (chance); partly "
        "supported if only one of the two holds; otherwise not supported",
        lambda n: _judge(n, 0.8, "random 5th percentile"),
    ),
    stricter=Reading(
        "every seed obvious and satisfied, and every seed's free-endpoint distance below both the "
        "random 5th percentile and the neutral posture's",
        lambda n: _judge(n, 1.0, "", every_seed=True),
    ),
    looser=Reading(
        ">= 50% obvious and satisfied, and the median free-endpoint distance below the median at random postures",
        lambda n: _judge(n, 0.5, "random median"),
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


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("two-arm")
    steps = task.sequences[0].steps
    expected = obvious(task)
    _, solutions, metrics = learn(task, seeds, quick, **PAPER)
    best = optimum(task, quick)
    y_best = task.plant.fk(best.solution.x[0])
    best_assignment = [s.assigned(r) for s, r in zip(steps, y_best)]
    best_co = coarticulation(task, y_best, best_assignment)
    neutral = np.tile(task.plant.fk(np.zeros(task.plant.dof)), (len(steps), 1))
    reference = float(np.mean(coarticulation(task, neutral, expected)["nearest"]))
    randoms = random_reference(task, expected)
    random_median, random_low = float(np.median(randoms)), float(np.percentile(randoms, 5))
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
    rows = pd.DataFrame(rows)
    measures = [
        Measure.share("assignment is the obvious one (each button by the endpoint on its side)", rows.obvious),
        Measure.share("satisfied in recall", rows.satisfied),
        Measure.of("trials to tolerance", rows.trials_to_tolerance),
        Measure.of("last learning trial with another assignment", rows.last_trial_other_assignment),
        Measure.of(
            f"free endpoint's distance to its previous or next button, mean over steps "
            f"(random postures: median {random_median:.3f}, 5th percentile {random_low:.3f}; "
            f"neutral posture: {reference:.3f})",
            rows.free_nearest_mean,
            optimum=float(np.mean(best_co["nearest"])),
        ),
        Measure.of(
            f"share of free steps within {NEAR} of the previous or next button",
            rows.free_near_share,
            optimum=float(np.mean(best_co["nearest"] <= NEAR)),
        ),
        Measure.of(
            "share of free steps nearer the next button than the previous (anticipation)",
            rows.anticipation_share,
            optimum=float(np.mean(best_co["anticipates"])),
        ),
    ]
    share_obvious, share_sat = float(rows.obvious.mean()), float(rows.satisfied.mean())
    nearest = float(rows.free_nearest_mean.median())
    coarticulates = nearest < random_low
    numbers = {
        "share obvious": share_obvious,
        "share satisfied": share_sat,
        "median free-endpoint distance": nearest,
        "random 5th percentile": random_low,
        "random median": random_median,
        "neutral posture": reference,
        "share of seeds below chance and the neutral posture": float(
            np.mean(rows.free_nearest_mean < min(random_low, reference))
        ),
    }
    verdict = (
        f"Under the paper's rule, {int(rows.obvious.sum())} of {len(seeds)} seeds press every button with the "
        f"endpoint on its "
        f"side (trajopt's assignment {''.join(map(str, best_assignment))}, the obvious "
        f"{''.join(map(str, expected))}); {share_sat:.0%} satisfied in recall. The free endpoint stays "
        f"a median {nearest:.3f} from the button it pressed last or presses next (within {NEAR} at "
        f"{float(rows.free_near_share.median()):.0%} of free steps; nearer the next one at "
        f"{float(rows.anticipation_share.median()):.0%}), against a median {random_median:.3f} (5th "
        f"percentile {random_low:.3f}) at random postures, {reference:.3f} at the neutral posture and "
        f"{float(np.mean(best_co['nearest'])):.3f} in trajopt's optimum: "
        + ("it anticipates or perseveres." if coarticulates else "no nearer than chance.")
    )
    k, which = shown_seed(rows.free_nearest_mean, seeds, "the free endpoint's distance")
    headline = (
        f"{int(rows.obvious.sum())}/{len(seeds)} obvious assignments, {share_sat:.0%} satisfied; free "
        f"endpoint {nearest:.3f} from its buttons (chance 5th percentile {random_low:.3f})"
    )
    y, assignment, _ = found[k]
    data = {
        "which": np.array(which),
        "postures": np.asarray(solutions[k].x[0]),
        "endpoints": y,
        "assignment": np.array(assignment),
        "nearest": np.array(rows.free_nearest_mean[k]),
    }
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, params=setting_params(PAPER))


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
    figure.suptitle(f"Figure 19: learning a sequence with the second manipulator ({data['which']})", fontsize=10)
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
)
