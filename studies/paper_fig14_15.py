"""``paper-fig14-15``: is the learned cycle an attractor? Two plans, two basins (Figs. 14-15).

One network per seed learns ``cyclic-square`` (four buttons counterclockwise); a second learns
it together with ``cyclic-square-cw`` (the same buttons clockwise, its own plan). Then each runs
freely for :data:`CYCLES` cycles from random states of the state units, uniform in ``[-1, 1]^2``
("initialized with random values for the state units"), drawn from a seeded generator, and its
last cycle is compared with two references:

- ``own``: the network's own free-running cycle, its last cycle after :data:`CYCLES` cycles from
  the state its trials start from, counted as a learned trajectory only if it performs the
  sequence (:data:`PERFORMS`);
- ``buttons``: the taught buttons, in the plan's order.

A start is *captured* by a reference when every endpoint of its last cycle lies within
:data:`CAPTURE` of it, in order up to a rotation of phase (:func:`cycle_match`). Both recall
feedbacks are run: the target units' outputs ``c'(x)`` (the paper's) and the plant's endpoint
``c(x)`` (sensed).

The protocol (:data:`PROTOCOLS`). The state units are decaying oscillators (``r < 1``). Started
at ``<0, 1>`` every trial, the teacher-forced state is a transient that never repeats (after one
cycle of ``n`` steps its unforced part is still ``r^n <0, 1>``, 0.66 for ``r = 0.9``, ``n = 4``,
while the periodic orbit the targets drive scales with ``beta`` and, at ``beta = 0.05``, is an
order of magnitude smaller): the network learns states that recall never revisits. The
study's protocol starts every trial on the state's periodic orbit (``start_state =
"periodic"``), so that the trained states are the ones the learned cycle runs through; the old
protocol (``<0, 1>``) and the old parameters are ablation rows.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import learn, median_seed, shown_seed, with_sequences
from workbench.figures import save_figure
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task
from workbench.task import Task

CYCLES = 10
"""Cycles of free running from each start."""

BEFORE = "<0, 1>, r 0.9, beta 0.05 (before)"
"""The protocol the study ran before issue 16: trials from ``<0, 1>`` at the learner's defaults."""

STARTS, QUICK_STARTS = 20, 6
"""Random start states per seed (full size, reduced size)."""

CAPTURE = 0.05
"""Workspace units: a last cycle within this of a reference cycle (each endpoint, up to phase)
is captured by it (a quarter of the half-side 0.2 of the square)."""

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
    return (
        numbers[f"capture_one_plan_{key}"] >= share
        and numbers[f"capture_present_plan_{key}"] >= share
        and numbers[f"capture_absent_plan_{key}"] <= other
    )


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


_CLAIM = (
    f"a random start is drawn in to a cycle when its cycle {CYCLES} lies within {CAPTURE} of it (every "
    f"endpoint, best phase); supported when, with one plan, the learned cycle captures >= {SHARE:.0%} of "
    f"random starts and, with two plans, the present plan's cycle >= {SHARE:.0%} and the absent plan's "
    f"<= {OTHER:.0%} (medians over seeds; partly: {PART_SHARE:.0%} and {PART_OTHER:.0%})"
)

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

PROTOCOLS: dict[str, dict[str, object]] = {
    "periodic": dict(start_state="periodic", radius=0.8, feedback_gain=0.5),
    "periodic, PAPER": PAPER | dict(start_state="periodic", radius=0.8, feedback_gain=0.5),
    "<0, 1>, r 0.8, beta 0.5": dict(radius=0.8, feedback_gain=0.5),
    BEFORE: {},
}
"""Learner overrides per protocol. ``periodic`` (the verdict's): every trial started on the
state's periodic orbit, with ours for two values the paper does not give, ``r = 0.8`` and
``beta = 0.5`` (the issue's setting; with ``beta = 0.05`` the orbit is swamped by the
plan's drive), the learner's defaults otherwise (momentum 0.9: with the paper's steepest descent
the network does not learn ``cyclic-square`` within its trials, see the next row). Beside it: the
same on the paper's parameter set
(:data:`~methods.sequential_network.params.PAPER`); the paper's ``<0, 1>`` start with the same
``r`` and ``beta`` (the start alone changed); and the study as it was (``<0, 1>``, ``r = 0.9``,
``beta = 0.05``)."""

VERDICT_PROTOCOL = "periodic"

TWO = "cyclic-square+cw"
"""The two-plan task: ``cyclic-square`` and ``cyclic-square-cw`` on one network."""

PLANS = ("ccw", "cw")
"""The two plans' sequences (their names in the two tasks)."""


def cycle_match(last: np.ndarray, cycle: np.ndarray) -> float:
    """Largest endpoint distance between ``last`` (n, 2) and ``cycle`` (n, 2) at the best phase
    rotation of ``cycle``, keeping its order."""
    n = len(cycle)
    return float(min(np.linalg.norm(last - np.roll(cycle, -r, axis=0), axis=1).max() for r in range(n)))


def _endpoints(task: Task, xs: np.ndarray) -> np.ndarray:
    """Endpoints (B, T, 2) of postures ``xs`` (B, T, dof)."""
    return np.array([task.plant.fk(x) for x in xs])


def _free_runs(method, task: Task, starts: np.ndarray, feedback: str) -> np.ndarray:
    """Per sequence of ``task`` (its plan on the plan units), per start, the endpoints of a free
    run of :data:`CYCLES` cycles: (m, K, B, T, 2) for ``starts`` (K, B, S)."""
    n = len(task.sequences[0])
    runs = [method.recall(task, n_steps=CYCLES * n, state=state, feedback=feedback) for state in starts]
    return np.array([[_endpoints(task, run[j]) for run in runs] for j in range(len(task.sequences))])


def _own_cycles(method, task: Task, feedback: str) -> np.ndarray:
    """Per sequence, each network's own free-running cycle: its last ``n`` endpoints after
    :data:`CYCLES` cycles from the trials' start (m, B, n, 2)."""
    n = len(task.sequences[0])
    return np.array([_endpoints(task, xs)[:, -n:] for xs in method.recall(task, n_steps=CYCLES * n, feedback=feedback)])


def _buttons(task: Task) -> np.ndarray:
    """Per sequence its targets ``y*_i`` (m, n, 2), in order."""
    return np.array([[step.lower for step in s.steps] for s in task.sequences])


def _captured(last: np.ndarray, reference: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Per network, the share of starts whose last cycle ``last`` (K, B, n, 2) is within
    :data:`CAPTURE` of its ``reference`` (B, n, 2); 0 where ``valid`` (B,) is false."""
    hit = np.array(
        [[cycle_match(last[k, b], reference[b]) <= CAPTURE for b in range(last.shape[1])] for k in range(len(last))]
    )
    share = hit.mean(axis=0)
    return share if valid is None else np.where(valid, share, 0.0)


def _performs(cycles: np.ndarray, buttons: np.ndarray) -> np.ndarray:
    """Per network, the largest endpoint distance (best phase) of its cycle ``cycles`` (B, n, 2)
    from ``buttons`` (n, 2)."""
    return np.array([cycle_match(c, buttons) for c in cycles])


def _measure(protocol: str, seeds: list[int], quick: bool, starts: np.ndarray) -> dict:
    """Learn one plan and two plans under ``protocol`` and measure capture per feedback and
    reference: per network, shares (B,) keyed ``capture_{one,present,absent}_plan_{feedback}_{reference}``
    and the own cycles' distance to the buttons, ``own_off_one_{feedback}`` and per plan
    ``own_off_two_{feedback}_{ccw,cw}``; with the figures' runs."""
    single = load_task("cyclic-square")
    both = with_sequences(single, TWO, load_task("cyclic-square-cw"))
    n = len(single.sequences[0])
    overrides = PROTOCOLS[protocol]
    method, _, metrics = learn(single, seeds, quick, **overrides)
    method2, _, metrics2 = learn(both, seeds, quick, **overrides)
    found: dict = {"metrics": metrics, "metrics2": metrics2, "params": method.param_dict()}
    buttons, buttons2 = _buttons(single), _buttons(both)
    for feedback in FEEDBACKS:
        own, own2 = _own_cycles(method, single, feedback), _own_cycles(method2, both, feedback)
        runs, runs2 = _free_runs(method, single, starts, feedback), _free_runs(method2, both, starts, feedback)
        off = _performs(own[0], buttons[0])
        off2 = np.array([_performs(own2[j], buttons2[j]) for j in range(2)])  # (2, B)
        found[f"own_off_one_{feedback}"] = off
        for j, s in enumerate(both.sequences):
            found[f"own_off_two_{feedback}_{s.name}"] = off2[j]
        refs = {"own": (own[0], off <= PERFORMS), "buttons": (np.broadcast_to(buttons[0], own[0].shape), None)}
        refs2 = {"own": (own2, off2 <= PERFORMS), "buttons": (np.broadcast_to(buttons2[:, None], own2.shape), None)}
        for reference in REFERENCES:
            key = f"{feedback}_{reference}"
            found[f"capture_one_plan_{key}"] = _captured(runs[0][:, :, -n:], *refs[reference])
            cycles, valid = refs2[reference]
            present = [_captured(runs2[j][:, :, -n:], cycles[j], None if valid is None else valid[j]) for j in range(2)]
            absent = [
                _captured(runs2[j][:, :, -n:], cycles[1 - j], None if valid is None else valid[1 - j]) for j in range(2)
            ]
            found[f"capture_present_plan_{key}"] = np.mean(present, axis=0)
            found[f"capture_absent_plan_{key}"] = np.mean(absent, axis=0)
        found[f"own_{feedback}"], found[f"runs_{feedback}"] = own[0], runs[0]
        found[f"by_cycle_{feedback}"] = _by_cycle(runs[0], buttons[0])
        if feedback == "target":
            found.update(own2=own2, runs2=runs2)
    return found


def _by_cycle(runs: np.ndarray, buttons: np.ndarray) -> np.ndarray:
    """Per start, network and cycle, the largest endpoint distance of that cycle from the
    ``buttons`` (n, 2) at the best phase (:func:`cycle_match`): (K, B, :data:`CYCLES`) for
    ``runs`` (K, B, T, 2)."""
    n = len(buttons)
    K, B = runs.shape[:2]
    return np.array(
        [
            [[cycle_match(runs[k, b, c * n : (c + 1) * n], buttons) for c in range(CYCLES)] for b in range(B)]
            for k in range(K)
        ]
    )


CAPTURES = [
    f"capture_{which}_plan_{f}_{r}" for which in ("one", "present", "absent") for f in FEEDBACKS for r in REFERENCES
]
"""The shares the rule reads, per network."""


def _numbers(found: dict) -> dict[str, float]:
    """The rule's numbers: the median over seeds of every share in :data:`CAPTURES`."""
    return {key: float(np.median(found[key])) for key in CAPTURES}


def _ablations(found: dict[str, dict]) -> pd.DataFrame:
    """One row per protocol x feedback x reference: the medians over seeds of the three shares,
    the own cycles' distance to the buttons and how many networks met the task's tolerance."""
    rows = []
    for protocol, f in found.items():
        for feedback in FEEDBACKS:
            for reference in REFERENCES:
                key = f"{feedback}_{reference}"
                rows.append(
                    {
                        "protocol": protocol,
                        "feedback": feedback,
                        "reference": reference,
                        "satisfied (one plan, two plans)": _satisfied(f),
                        "own cycle off the buttons (one plan)": float(np.median(f[f"own_off_one_{feedback}"])),
                        "own cycles off the buttons (two plans: ccw, cw)": ", ".join(
                            f"{np.median(f[f'own_off_two_{feedback}_{p}']):.3f}" for p in PLANS
                        ),
                        "captured, one plan": float(np.median(f[f"capture_one_plan_{key}"])),
                        "captured by the present plan's": float(np.median(f[f"capture_present_plan_{key}"])),
                        "captured by the absent plan's": float(np.median(f[f"capture_absent_plan_{key}"])),
                    }
                )
    return pd.DataFrame(rows)


def _satisfied(found: dict) -> str:
    """How many networks met the task's tolerance in their recall, one plan and two plans."""
    one, two = (sum(m.satisfied for m in found[key]) for key in ("metrics", "metrics2"))
    return f"{one}, {two} of {len(found['metrics'])}"


def _rows(found: dict[str, dict], seeds: list[int]) -> pd.DataFrame:
    """Per protocol and seed: satisfaction, the own cycles' distance to the buttons and every
    share of :data:`CAPTURES`."""
    return pd.concat(
        [
            pd.DataFrame(
                {
                    "protocol": protocol,
                    "seed": seeds,
                    "satisfied_one_plan": [m.satisfied for m in f["metrics"]],
                    "satisfied_two_plans": [m.satisfied for m in f["metrics2"]],
                    **{f"own_off_one_{fb}": f[f"own_off_one_{fb}"] for fb in FEEDBACKS},
                    **{f"own_off_two_{fb}_{p}": f[f"own_off_two_{fb}_{p}"] for fb in FEEDBACKS for p in PLANS},
                    **{key: f[key] for key in CAPTURES},
                }
            )
            for protocol, f in found.items()
        ],
        ignore_index=True,
    )


def _verdict(found: dict[str, dict]) -> str:
    """The verdict's sentences: the verdict protocol's shares per feedback and reference, why
    two plans fail, and the other protocols' own cycles."""

    def med(key: str, protocol: str = VERDICT_PROTOCOL) -> float:
        return float(np.median(found[protocol][key]))

    r, beta = PROTOCOLS[VERDICT_PROTOCOL]["radius"], PROTOCOLS[VERDICT_PROTOCOL]["feedback_gain"]
    share = {key: f"{med(key):.0%}" for key in CAPTURES}
    return (
        f"Trained on the state's periodic orbit (r {r}, beta {beta}), with the paper's recall (target units fed "
        f"back) a median {share['capture_one_plan_target_own']} of random starts fall onto the network's own cycle "
        f"within {CAPTURE} by cycle {CYCLES}; that cycle lies {med('own_off_one_target'):.3f} off the buttons (the "
        f"forward model's error, fed back), so the buttons capture {share['capture_one_plan_target_buttons']}. With "
        f"the sensed endpoint fed back the own cycle lies {med('own_off_one_sensed'):.3f} off the buttons and "
        f"captures {share['capture_one_plan_sensed_own']} (buttons: {share['capture_one_plan_sensed_buttons']}). "
        f"With two plans the present plan's cycle captures {share['capture_present_plan_target_own']} (target) and "
        f"{share['capture_present_plan_sensed_own']} (sensed), the absent plan's "
        f"{share['capture_absent_plan_target_own']} and {share['capture_absent_plan_sensed_own']}: the network learns "
        f"the clockwise cycle (own cycle, sensed, {med('own_off_two_sensed_cw'):.3f} off the buttons) but not the "
        f"counter-clockwise one ({med('own_off_two_sensed_ccw'):.3f}), whose periodic state orbit is "
        f"(1 + r) / (1 - r) = {(1 + r) / (1 - r):.0f} times smaller, so the two-basin test fails on learning before "
        f"attraction. On the paper's parameter set (steepest descent) the one-plan own cycle lies "
        f"{med('own_off_one_sensed', 'periodic, PAPER'):.3f} off the buttons (sensed): not learned. Before (trials "
        f"from <0, 1>, r 0.9, beta 0.05) the one-cycle transient is learned but the free run decays "
        f"{med('own_off_one_target', BEFORE):.3f} off the buttons and no start is captured "
        f"({med('capture_one_plan_sensed_buttons', BEFORE):.0%})."
    )


def reproduce(seeds: list[int], quick: bool) -> Finding:
    rng = np.random.default_rng(1988)
    starts = rng.uniform(-1.0, 1.0, (QUICK_STARTS if quick else STARTS, len(seeds), 2))
    found = {protocol: _measure(protocol, seeds, quick, starts) for protocol in PROTOCOLS}
    base = found[VERDICT_PROTOCOL]
    numbers = _numbers(base)
    measures = [Measure.of(f"{key.replace('_', ' ')} (share of random starts)", base[key]) for key in CAPTURES]
    measures += [
        Measure.of(f"own cycle off the buttons, one plan, {fb} feedback (workspace units)", base[f"own_off_one_{fb}"])
        for fb in FEEDBACKS
    ]
    verdict = _verdict(found)
    n = numbers
    headline = (
        f"periodic-orbit training: {n['capture_one_plan_target_own']:.0%} of starts drawn to the own cycle, "
        f"{n['capture_present_plan_target_own']:.0%} to the present plan's (two plans)"
    )
    rows, data, ablations = _rows(found, seeds), _figure_data(found, seeds), _ablations(found)
    params = {f"learner ({p})": f["params"] for p, f in found.items()}
    return Finding(measures, verdict, headline, rows, data, numbers=numbers, ablations=ablations, params=params)


def _figure_data(found: dict[str, dict], seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figures 14-15 draw, for the verdict's protocol and the seed whose one-plan capture
    by its own cycle (target feedback) is the median (``which``): per feedback ``fb``, from that
    seed's median start by the last cycle's distance to the buttons (``start_fb`` of
    ``starts``), the endpoints of the free run (``run_fb``, T x 2) and its own cycle
    (``cycle_fb``, n x 2); the ``buttons``; with two plans (target feedback) the endpoints of
    every start's last cycle under each plan (``last2``, plans x K x n x 2) and each plan's own
    cycle (``cycles2``); per protocol ``k`` (``protocols``) and feedback the median over starts
    of each cycle's distance to the buttons (``by_cycle_k_fb``, seeds x cycles)."""
    base = found[VERDICT_PROTOCOL]
    n = base["own_target"].shape[1]
    b, which = shown_seed(base["capture_one_plan_target_own"], seeds, "the share captured by the own cycle")
    data = {
        "which": np.array(which),
        "starts": np.array(len(base["runs_target"])),
        "buttons": _buttons(load_task("cyclic-square"))[0],
        "last2": base["runs2"][:, :, b, -n:],
        "cycles2": base["own2"][:, b],
        "protocols": np.array(list(found)),
    }
    for fb in FEEDBACKS:
        start = median_seed(base[f"by_cycle_{fb}"][:, b, -1])
        data |= {
            f"start_{fb}": np.array(start),
            f"run_{fb}": base[f"runs_{fb}"][start, b],
            f"cycle_{fb}": base[f"own_{fb}"][b],
        }
        data |= {f"by_cycle_{k}_{fb}": np.median(f[f"by_cycle_{fb}"], axis=0) for k, f in enumerate(found.values())}
    return data


def _draw_run(ax, data: dict[str, np.ndarray], feedback: str) -> None:
    """Fig. 15 with ``feedback``: the free run from a random state beside the own cycle and
    the buttons."""
    run, cycle = data[f"run_{feedback}"], data[f"cycle_{feedback}"]
    ax.plot(*np.vstack([cycle, cycle[:1]]).T, "-", color="crimson", lw=1.2, label="own cycle (from the trials' start)")
    ax.plot(*data["buttons"].T, "o", mfc="none", mec="k", ms=9, label="buttons")
    ax.plot(run[:, 0], run[:, 1], "-o", ms=2, lw=0.6, color="navy", label="free run from a random state")
    ax.plot(*run[0], "s", color="navy", ms=6, label="start")
    ax.plot(*run[-1], "*", color="orange", ms=10, label=f"after {CYCLES} cycles")
    ax.set_title(
        f"Fig. 15, {feedback} feedback: start {int(data[f'start_{feedback}']) + 1} of "
        f"{int(data['starts'])}\n(this seed's median by cycle {CYCLES})",
        fontsize=9,
    )


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figures 14-15 (see :func:`_figure_data`): the endpoint's free run from a random state
    beside the network's own cycle and the buttons (Fig. 15), with each feedback; with two
    plans, where each start's last cycle lies under each plan; each cycle's distance to the
    buttons, per protocol and feedback."""
    figure = Figure(figsize=(15, 4.2), layout="constrained")
    axes = figure.subplots(1, 4)
    _draw_run(axes[0], data, "target")
    _draw_run(axes[1], data, "sensed")
    ax = axes[2]
    for j, (colour, name) in enumerate((("navy", "ccw plan present"), ("darkgreen", "cw plan present"))):
        ends = data["last2"][j].reshape(-1, 2)
        ax.plot(ends[:, 0], ends[:, 1], ".", color=colour, ms=4, alpha=0.6, label=f"{name}: cycle {CYCLES}")
        cycle2 = data["cycles2"][j]
        ax.plot(*np.vstack([cycle2, cycle2[:1]]).T, "-", color=colour, lw=1, label=f"{name}: own cycle")
    ax.plot(*data["buttons"].T, "o", mfc="none", mec="k", ms=9, label="buttons")
    ax.set_title("two plans, target feedback:\nevery start's last cycle, per plan present", fontsize=9)
    for ax in axes[:3]:
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
        ax.set_xlabel("x (workspace units)", fontsize=8)
        ax.set_ylabel("y (workspace units)", fontsize=8)
    ax = axes[3]
    cycles = np.arange(1, CYCLES + 1)
    for k, protocol in enumerate(data["protocols"]):
        for fb, style in zip(FEEDBACKS, ("-", "--")):
            (line,) = ax.plot(
                cycles, np.median(data[f"by_cycle_{k}_{fb}"], axis=0), style, color=f"C{k}", label=f"{protocol}, {fb}"
            )
    ax.axhline(CAPTURE, color="k", ls=":", label=f"capture ({CAPTURE})")
    ax.set_yscale("log")
    ax.set_xlabel("cycle of the free run")
    ax.set_ylabel("distance of the cycle to the buttons\n(largest endpoint, best phase)", fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=5)
    ax.set_title(f"one plan: median over starts, then {data['by_cycle_0_target'].shape[0]} seeds", fontsize=9)
    figure.suptitle(f"Figures 14-15, trained on the state's periodic orbit ({data['which']})", fontsize=10)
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
    measured="share of random states whose cycle 10 is within 0.05 of the own cycle or the buttons, one plan and "
    "two plans, target and sensed feedback, after training on the state's periodic orbit",
    reproduce=reproduce,
    draw=draw,
    ablations=(
        "the paper's parameter set (steepest descent) with the same protocol",
        "trials from <0, 1> with the same r and beta (the start alone changed)",
        "the study as it was: trials from <0, 1>, defaults, r 0.9, beta 0.05",
    ),
    rule=RULE,
)
