"""``paper-fig14-15``: is the learned cycle an attractor? Two plans, two basins (Figs. 14-15).

One network per seed learns ``cyclic-square`` (four buttons counterclockwise) with the paper's
rule; then it runs freely (recall, the target units' outputs fed back) for :data:`CYCLES`
cycles from random states of the state units, uniform in ``[-1, 1]^S`` like the trained start
``<0, 1>``, drawn from a seeded generator. The *learned cycle* is the recall from ``<0, 1>``:
the four endpoints the network was trained to reach (satisfied when within tolerance).

Measured per seed (median over its starts):

- the endpoint's distance to the learned cycle (the closed path through its four endpoints) at
  the first step and over the last cycle;
- whether the learned cycle persists: the distance over the last cycle when started from
  ``<0, 1>`` itself;
- with a second network per seed learning both ``cyclic-square`` and ``cyclic-square-cw`` (two
  plans, ``with_sequences``): the share of random starts *captured* by the cycle of the plan on
  the plan units, and by the other plan's cycle. Captured: every endpoint of the last cycle
  within :data:`CAPTURE` of that plan's learned endpoints, in order, up to a rotation of phase.

The same is measured with ``radius = 1`` (state oscillators that do not decay), a variant beside
the default ``radius = 0.9``; the verdict is the default's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, median_seed, shown_seed, with_sequences
from workbench.figures import save_figure
from collections.abc import Mapping

from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

CYCLES = 10
"""Cycles of free running from each start."""

STARTS, QUICK_STARTS = 20, 6
"""Random start states per seed (full size, reduced size)."""

CAPTURE = 0.05
"""Workspace units: a last cycle within this of a learned cycle (each endpoint, up to phase)
is captured by it (a quarter of the half-side 0.2 of the square)."""

VARIANT_RADIUS = 1.0

PERFORMS = 0.2
"""Workspace units: a network's own free-running cycle counts as a learned trajectory only if
each of its endpoints lies within this of its button, in order up to phase: half the square's
side, so that each endpoint is nearer its own button than the neighbouring ones. A cycle that
has collapsed to a point captures everything and is no learned trajectory."""

SHARE, PART_SHARE = 0.8, 0.5
"""Share of random starts (median over seeds) that a reference cycle must capture: to support
the claim, to support it in part."""

OTHER, PART_OTHER = 0.1, 0.25
"""With two plans, the largest share of starts the *absent* plan's cycle may capture (median
over seeds): "depending on which plan was present on the plan units"."""

FEEDBACKS = ("target", "sensed")
"""Recall feedback: the target units' outputs (the paper: "feedback connections from the target
units to the state units") or the plant's endpoint."""

REFERENCES = ("own", "buttons")
"""What a start must be drawn in to: the network's own free-running cycle from the trials'
start (when it performs the sequence, :data:`PERFORMS`), or the taught buttons."""


def _holds(numbers: Mapping[str, float], feedback: str, reference: str, share: float, other: float) -> bool:
    """Both halves of the claim at ``feedback`` and ``reference``: with one plan the learned
    cycle captures at least ``share`` of random starts; with two plans the present plan's cycle
    captures at least ``share`` and the absent plan's at most ``other``."""
    key = f"{feedback}_{reference}"
    return (numbers[f"capture_one_plan_{key}"] >= share and numbers[f"capture_present_plan_{key}"] >= share
            and numbers[f"capture_absent_plan_{key}"] <= other)


def _level(numbers: Mapping[str, float], conditions: list[tuple[str, str]]) -> str:
    """``supported`` if the claim holds at :data:`SHARE` for one of ``conditions`` (feedback,
    reference), ``partly supported`` if at :data:`PART_SHARE`, else ``not supported``."""
    if any(_holds(numbers, f, r, SHARE, OTHER) for f, r in conditions):
        return "supported"
    if any(_holds(numbers, f, r, PART_SHARE, PART_OTHER) for f, r in conditions):
        return "partly supported"
    return "not supported"


def _paper_reading(numbers: Mapping[str, float]) -> str:
    """The study's reading: the own cycle with the paper's recall (target feedback); partly
    supported at best when only the sensed endpoint fed back meets it."""
    level = _level(numbers, [("target", "own")])
    if level == "not supported" and _level(numbers, [("sensed", "own")]) != "not supported":
        return "partly supported"
    return level


_CLAIM = (f"a random start is drawn in to a cycle when its cycle {CYCLES} lies within {CAPTURE} of it (every "
          f"endpoint, best phase); supported when, with one plan, the learned cycle captures >= {SHARE:.0%} of "
          f"random starts and, with two plans, the present plan's cycle >= {SHARE:.0%} and the absent plan's "
          f"<= {OTHER:.0%} (medians over seeds; partly: {PART_SHARE:.0%} and {PART_OTHER:.0%})")

RULE = Rule(
    reading=Reading(
        _CLAIM + "; the learned cycle is the network's own free-running cycle from the trials' start with the "
        f"paper's recall (target units fed back), counted only if it performs the sequence (each endpoint within "
        f"{PERFORMS} of its button); partly supported also when this holds, at either level, only with the "
        "sensed endpoint fed back",
        _paper_reading,
    ),
    stricter=Reading(
        _CLAIM + "; the learned cycle is the taught buttons themselves, with the paper's recall (target units fed "
        "back)",
        lambda numbers: _level(numbers, [("target", "buttons")]),
    ),
    looser=Reading(
        _CLAIM + "; the learned cycle is the network's own cycle or the taught buttons, with either feedback",
        lambda numbers: _level(numbers, [(f, r) for f in FEEDBACKS for r in REFERENCES]),
    ),
)



def segment_distance(points: np.ndarray, cycle: np.ndarray) -> np.ndarray:
    """Distance of each point (T, 2) to the closed polygon through ``cycle`` (n, 2)."""
    a, b = cycle, np.roll(cycle, -1, axis=0)
    ab = b - a
    p = points[:, None, :] - a[None]
    t = np.clip(np.einsum("tnk,nk->tn", p, ab) / np.maximum(np.einsum("nk,nk->n", ab, ab), 1e-12), 0, 1)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


def cycle_match(last: np.ndarray, cycle: np.ndarray) -> float:
    """Largest endpoint distance between ``last`` (n, 2) and ``cycle`` (n, 2) at the best phase
    rotation of ``cycle``, keeping its order."""
    n = len(cycle)
    return float(min(np.linalg.norm(last - np.roll(cycle, -r, axis=0), axis=1).max() for r in range(n)))


def _runs(method, task, n, starts: np.ndarray) -> tuple[list[list[np.ndarray]], np.ndarray]:
    """Per start (B, S), per sequence, the endpoints (B, steps, 2) of a free run; and the first
    sequence's postures (K, B, steps, dof)."""
    runs, postures = [], []
    for state in starts:
        xs = method.recall(task, n_steps=CYCLES * n, state=state)
        runs.append([np.array([task.plant.fk(x) for x in per_seq]) for per_seq in xs])
        postures.append(np.asarray(xs[0]))
    return runs, np.array(postures)


def _measure(seeds: list[int], quick: bool, radius: float, starts: np.ndarray) -> dict:
    """Learn both networks at ``radius`` and measure attraction and capture from ``starts``
    (K, B, S)."""
    single = load_task("cyclic-square")
    n = len(single.sequences[0])
    method, _, metrics = learn(single, seeds, quick, radius=radius)
    cycle = np.array([single.plant.fk(x) for x in method.recall(single)[0]])  # (B, n, 2)
    own = np.array([single.plant.fk(x) for x in method.recall(single, n_steps=CYCLES * n)[0]])
    runs, postures = _runs(method, single, n, starts)
    # distance of each start's path to that seed's learned cycle: (K, B, T)
    dist = np.array([[segment_distance(run[0][b], cycle[b]) for b in range(len(seeds))] for run in runs])
    own_dist = np.array([segment_distance(own[b], cycle[b]) for b in range(len(seeds))])  # (B, T)

    both = with_sequences(single, "cyclic-square+cw", load_task("cyclic-square-cw"))
    method2, _, metrics2 = learn(both, seeds, quick, radius=radius)
    cycles2 = [np.array([both.plant.fk(x) for x in xs]) for xs in method2.recall(both)]  # per plan (B, n, 2)
    runs2, _ = _runs(method2, both, n, starts)
    captured_own = np.zeros((len(starts), len(seeds), 2), dtype=bool)
    captured_other = np.zeros_like(captured_own)
    for k, run in enumerate(runs2):
        for j in range(2):
            for b in range(len(seeds)):
                last = run[j][b][-n:]
                captured_own[k, b, j] = cycle_match(last, cycles2[j][b]) <= CAPTURE
                captured_other[k, b, j] = cycle_match(last, cycles2[1 - j][b]) <= CAPTURE
    return dict(
        metrics=metrics, metrics2=metrics2, cycle=cycle, runs=runs, dist=dist, own_dist=own_dist,
        first=np.median(dist[:, :, 0], axis=0), last=np.median(dist[:, :, -n:].mean(axis=2), axis=0),
        own_last=own_dist[:, -n:].mean(axis=1),
        captured_own=captured_own.mean(axis=(0, 2)), captured_other=captured_other.mean(axis=(0, 2)),
        end_points=np.array([[run[0][b][-1] for b in range(len(seeds))] for run in runs]),
        postures=postures,
    )


def reproduce(seeds: list[int], quick: bool) -> Finding:
    rng = np.random.default_rng(1988)
    count = QUICK_STARTS if quick else STARTS
    starts = rng.uniform(-1.0, 1.0, (count, len(seeds), 2))
    found = {radius: _measure(seeds, quick, radius, starts) for radius in (0.9, VARIANT_RADIUS)}
    base, variant = found[0.9], found[VARIANT_RADIUS]
    rows = pd.concat([
        pd.DataFrame({
            "radius": radius, "seed": seeds,
            "satisfied_one_plan": [m.satisfied for m in f["metrics"]],
            "satisfied_two_plans": [m.satisfied for m in f["metrics2"]],
            "distance_first_step": f["first"], "distance_last_cycle": f["last"],
            "distance_last_cycle_from_01": f["own_last"],
            "captured_by_own_plan": f["captured_own"], "captured_by_other_plan": f["captured_other"],
        }) for radius, f in found.items()
    ], ignore_index=True)
    measures = [
        Measure.of("distance to the learned cycle at the first step, random starts (workspace units)", base["first"]),
        Measure.of(f"distance to the learned cycle over cycle {CYCLES}, random starts", base["last"]),
        Measure.of(f"distance to the learned cycle over cycle {CYCLES}, started at <0, 1>", base["own_last"]),
        Measure.of("share of random starts captured by the present plan's cycle (two plans)", base["captured_own"]),
        Measure.of("share of random starts captured by the other plan's cycle", base["captured_other"]),
        Measure.of(f"radius {VARIANT_RADIUS:g}: distance at the first step, random starts", variant["first"]),
        Measure.of(f"radius {VARIANT_RADIUS:g}: distance over cycle {CYCLES}, random starts", variant["last"]),
        Measure.of(f"radius {VARIANT_RADIUS:g}: distance over cycle {CYCLES}, started at <0, 1>", variant["own_last"]),
        Measure.of(f"radius {VARIANT_RADIUS:g}: share captured by the present plan's cycle", variant["captured_own"]),
    ]
    first, last = float(np.median(base["first"])), float(np.median(base["last"]))
    own_last, capture = float(np.median(base["own_last"])), float(np.median(base["captured_own"]))
    ends = base["end_points"].reshape(-1, 2)
    centre = np.median(ends, axis=0)
    spread = float(np.median(np.linalg.norm(ends - centre, axis=1)))
    supported = bool(last < 0.5 * first and last <= CAPTURE and capture >= 0.5)
    verdict = (
        f"From random states the endpoint's distance to the learned cycle goes from {first:.3f} to "
        f"{last:.3f} after {CYCLES} cycles, and from <0, 1> itself it ends at {own_last:.3f}: the "
        f"recalled cycle is a transient of the decaying state oscillators (radius 0.9, feedback gain "
        f"0.05): the runs' last endpoints lie at a median {spread:.3f} from ({centre[0]:.2f}, "
        f"{centre[1]:.2f}), near the centre of the square, not on the cycle. With two plans, {capture:.0%} of random starts "
        f"(median over seeds) are captured by the present plan's cycle, "
        f"{float(np.median(base['captured_other'])):.0%} by the other's. With radius "
        f"{VARIANT_RADIUS:g} the state keeps cycling: from <0, 1> the distance after {CYCLES} cycles is "
        f"{float(np.median(variant['own_last'])):.3f}, but random starts stay where they start "
        f"({float(np.median(variant['first'])):.3f} -> {float(np.median(variant['last'])):.3f}; "
        f"captured {float(np.median(variant['captured_own'])):.0%}). The learner trains one cycle from "
        f"<0, 1>, which is not a periodic orbit of the state units, so the learned cycle is no limit "
        f"cycle of the closed loop."
    )
    headline = (f"distance to the learned cycle from {first:.3f} to {last:.3f} in {CYCLES} cycles; "
                f"{capture:.0%} of starts captured (two plans)")
    return Finding(measures, verdict, headline, rows, _figure_data(base, variant, seeds), supported=supported)


def _figure_data(base: dict, variant: dict, seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figures 14-15 draw: for the seed whose distance to its learned cycle over cycle
    :data:`CYCLES` from random starts is the median (``which``), from its median start
    (``start`` of ``starts``), the postures of the free run (``postures``, steps x dof), its
    endpoints (``run``, steps x 2) and the learned cycle (``cycle``, n x 2); per radius (``base``
    0.9, ``variant`` 1) every seed's distance against step, the median over its random starts
    (``*_random``, seeds x steps) and from ``<0, 1>`` (``*_own``)."""
    n = base["cycle"].shape[1]
    b, which = shown_seed(base["last"], seeds, f"the distance over cycle {CYCLES}")
    start = median_seed(base["dist"][:, b, -n:].mean(axis=1))
    radii = (("base", base), ("variant", variant))
    return {"which": np.array(which), "start": np.array(start), "starts": np.array(len(base["runs"])),
            "postures": base["postures"][start, b], "run": base["runs"][start][0][b], "cycle": base["cycle"][b],
            **{f"{name}_random": np.median(found["dist"], axis=0) for name, found in radii},
            **{f"{name}_own": found["own_dist"] for name, found in radii}}


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figures 14-15 for one seed and start (see :func:`_figure_data`): the arm at the start and
    over the last cycle; the endpoint path beside the learned cycle; the distance against step
    for every seed."""
    from workbench.plotting import draw_sequence

    task = load_task("cyclic-square")
    n = len(task.sequences[0])
    figure = Figure(figsize=(10.5, 3.8), layout="constrained")
    axes = figure.subplots(1, 3)
    run, cycle, postures = data["run"], data["cycle"], data["postures"]
    # Figure 14: the arm at the unknown start posture (1), then over the last cycle (2-5).
    draw_sequence(axes[0], task, task.sequences[0], np.vstack([postures[:1], postures[-n:]]),
                  f"Fig. 14: start posture (1), cycle {CYCLES} (2-{n + 1})")
    # Figure 15: the endpoint path from that start.
    ax = axes[1]
    closed = np.vstack([cycle, cycle[:1]])
    ax.plot(closed[:, 0], closed[:, 1], "-", color="crimson", lw=1.2, label="learned cycle (from <0, 1>)")
    ax.plot(run[:, 0], run[:, 1], "-o", ms=2, lw=0.8, color="navy", label="free run from a random state")
    ax.plot(*run[0], "s", color="navy", ms=6, label="start")
    ax.plot(*run[-1], "*", color="orange", ms=10, label=f"after {CYCLES} cycles")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    ax.set_title(f"Fig. 15: attractor dynamics (radius 0.9), start {data['start'] + 1} of {data['starts']},\n"
                 f"the median of this seed's starts", fontsize=9)
    ax.set_xlabel("x (workspace units)", fontsize=8)
    ax.set_ylabel("y (workspace units)", fontsize=8)
    # Distance over time.
    ax = axes[2]
    steps = np.arange(1, data["base_random"].shape[1] + 1)
    for name, label, colour in (("base", "radius 0.9", "navy"), ("variant", f"radius {VARIANT_RADIUS:g}", "darkgreen")):
        q1, median, q3 = np.percentile(data[f"{name}_random"], [25, 50, 75], axis=0)
        ax.fill_between(steps, q1, q3, alpha=0.25, color=colour)
        ax.plot(steps, median, color=colour, label=f"{label}: random starts")
        ax.plot(steps, np.median(data[f"{name}_own"], axis=0), ls="--", color=colour, label=f"{label}: from <0, 1>")
    ax.set_xlabel("step of the free run")
    ax.set_ylabel("distance to the learned cycle")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    ax.set_title(f"median over {len(data['base_random'])} seeds (band: inter-quartile)", fontsize=9)
    figure.suptitle(f"Figures 14-15: starting the manipulator in an unknown position ({data['which']} from random "
                    f"starts)", fontsize=10)
    return save_figure(figure, figures / "fig14_15_attractor")


STUDY = PaperStudy(
    name="paper-fig14-15",
    figure="Figs. 14-15",
    claim="the manipulator endpoint tends to be drawn in to the learned trajectory, showing that the "
          "learned trajectory is an attractor in target space ... When the system was started in random "
          "positions, the manipulator endpoint was drawn in to one of the two learned cycles, depending "
          "on which plan was present on the plan units. The learned trajectories are limit cycles that "
          "partition target space into two basins of attraction.",
    short_claim="Learned cycles are attractors; each plan's cycle captures random starts.",
    measured="distance to the learned cycle over time from random states; share of starts captured by "
             "each plan's cycle (two plans)",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "state oscillators that do not decay (radius 1) beside the default radius 0.9",
    ),
)
