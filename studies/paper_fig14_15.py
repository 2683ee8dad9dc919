"""``paper-fig14-15``: is the learned cycle an attractor? Two plans, two basins (Figs. 14-15).

One network per seed learns ``cyclic-square`` (four buttons counterclockwise); a second learns
it together with ``cyclic-square-cw`` (the same buttons clockwise, its own plan). Then each runs
freely for :data:`CYCLES` cycles from random states of the state units, uniform in ``[-1, 1]^2``
("initialized with random values for the state units"), drawn from a seeded generator, and its
last cycle is compared with two references:

- ``own``: the network's own free-running cycle, its last cycle after :data:`CYCLES` cycles from
  the state its trials start from;
- ``buttons``: the taught buttons, in the plan's order.

A start is *captured* by a reference when every endpoint of its last cycle lies within
:data:`CAPTURE` of it, in order up to a rotation of phase (:func:`cycle_match`). Both recall
feedbacks are run: the target units' outputs ``c'(x)`` (the paper's) and the plant's endpoint
``c(x)`` (sensed).

The protocol (:data:`READING`): :func:`studies._protocol.protocol`, the paper's PAPER preset
(steepest descent) at the calibrated ``alpha`` (no rate chosen for this study), with the state
units as the paper states them, chosen before measuring: started at ``<0, 1>`` every trial
("the state units were initialized with the pattern <0, 1> ... This started the oscillatory
behavior on these units", Simulations), and with no decay, ``r = 1``: the paper gives the
oscillator only by its eigenvalues ``mu +- i xi`` and their phase angle ("It therefore oscillates
with a frequency determined by the phase angle"), never a decay; the learner's ``r = 0.9``
is ours, and it turns the ``<0, 1>`` start into a transient that recall never revisits. ``beta``
keeps the learner's 0.05 (the paper gives none). The decay and the start are stated sensitivity
parameters (:data:`ABLATIONS`, one plan on the first :data:`ABLATION_SEEDS` seeds): ``r = 0.9`` from
``<0, 1>`` and ``r = 0.9`` from the state's periodic orbit (``r = 1`` has no periodic orbit to
start on).

Learned, then judged: a one-plan network has learned when its recall performs the sequence within
the task's tolerance and its own free-running cycle (target feedback) performs it too (every
endpoint within :data:`PERFORMS` of its button, best phase); a two-plan network when both
sequences are so performed. The attraction claim is judged on the learned networks only (the
finding's learned share is the one-plan networks'; the two-basin half is judged on the two-plan
networks that learned, and is not testable when fewer than half did; the share of two-plan
networks that learn with twice the cap is measured on the first :data:`ABLATION_SEEDS` seeds). The claim is existential
(:data:`~workbench.paper.reproduction.CLAIM_KINDS`): the paper shows one network ("A network with
feedback connections from the target units to the state units can exhibit interesting nonlinear
dynamical phenomena ... After learning the sequence shown in Figure 8, the network was
initialized with random values"), so the reading asks at least one learned network; the stricter
reading asks the median over them. The sensitivity table (alpha / 3, 3 alpha, momentum 0.9
off-paper) runs the reading's setting on the first five seeds.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, median_seed, sensitivity, setting_params, shown_seed, with_sequences
from studies._protocol import calibrate, protocol
from workbench.model.standard_tasks import load_task
from workbench.model.task import Task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure

CYCLES = 10
"""Cycles of free running from each start."""

STARTS, QUICK_STARTS = 20, 6
"""Random start states per seed (full size, reduced size)."""

CAPTURE = 0.05
"""Workspace units: a last cycle within this of a reference cycle (each endpoint, up to phase)
is captured by it (a quarter of the half-side 0.2 of the square)."""

PERFORMS = 0.2
"""Workspace units: a network's own free-running cycle performs the sequence only if each of its
endpoints lies within this of its button, in order up to phase: half the square's side, so that
each endpoint is nearer its own button than the neighbouring ones. A cycle that has collapsed to a
point captures everything and is no learned trajectory."""

SHARE, PART_SHARE = 0.8, 0.5
"""Share of random starts a learned network's cycle must capture: to support the claim, to
support it in part ("tends to be drawn in"; "Starting the system in a variety of other
positions ... led to similar results")."""

OTHER, PART_OTHER = 0.1, 0.25
"""With two plans, the largest share of starts the *absent* plan's cycle may capture:
"depending on which plan was present on the plan units"."""

FEEDBACKS = ("target", "sensed")
"""Recall feedback: the target units' outputs (the paper: "feedback connections from the target
units to the state units") or the plant's endpoint."""

REFERENCES = ("own", "buttons")
"""What a start must be drawn in to: the network's own free-running cycle from the trials'
start, or the taught buttons."""

STATE = dict(radius=1.0, start_state="unit")
"""The state units of the reading: no decay, started at ``<0, 1>`` (the paper's words, see above)."""
READING = "r 1 (no decay), <0, 1> start"
ABLATIONS: dict[str, dict[str, object]] = {
    "r 0.9 (ours; the other studies' value), <0, 1> start": dict(radius=0.9, start_state="unit"),
    "r 0.9 (ours), periodic start": dict(radius=0.9, start_state="periodic"),
}
"""The decay and the start as stated sensitivity parameters, under the same protocol, on the
first :data:`ABLATION_SEEDS` seeds and one plan only (the two-plan half presupposes the one-plan
network learned)."""
ABLATION_SEEDS = 5
LEARNED_ONE = (
    f"the sequence performed in recall within tolerance and by the own free-running cycle (every endpoint within "
    f"{PERFORMS} of its button)"
)
STATISTICS = {"best": np.max, "median": np.median}
"""The statistic over the learned networks: existential (the reading) and typical (the stricter)."""


def _level_one(numbers: Mapping[str, float], stat: str, key: str) -> int:
    """The one-plan half at ``key``: 2 if the learned networks' ``stat`` capture reaches
    :data:`SHARE`, 1 if :data:`PART_SHARE`, else 0."""
    value = numbers[f"one_{stat}_{key}"]
    return 2 if value >= SHARE else 1 if value >= PART_SHARE else 0


def _level_two(numbers: Mapping[str, float], stat: str, key: str) -> int | None:
    """The two-plan half at ``key`` (None if fewer than half the two-plan networks learned):
    2 if the present plan's cycle captures :data:`SHARE` and the absent plan's at most
    :data:`OTHER`, 1 at :data:`PART_SHARE` and :data:`PART_OTHER`, else 0; ``best`` asks one
    learned network, ``median`` the medians."""
    if numbers["learned_two_share"] < 0.5:
        return None
    return int(numbers[f"two_{stat}_{key}"])


def _verdict_of(numbers: Mapping[str, float], stat: str, keys: list[str]) -> str:
    """Supported if both halves hold at the full level at one of ``keys``; partly supported if
    either half holds at least in part (or the one-plan half alone where the two-plan half is not
    testable); not supported otherwise."""
    best = "not supported"
    for key in keys:
        one, two = _level_one(numbers, stat, key), _level_two(numbers, stat, key)
        if one == 2 and two == 2:
            return "supported"
        if one >= 1 or (two or 0) >= 1:
            best = "partly supported"
    return best


_CLAIM = (
    f"a random start is drawn in to a cycle when its cycle {CYCLES} lies within {CAPTURE} of it (every endpoint, "
    f"best phase); with one plan the learned cycle must capture >= {SHARE:.0%} of random starts and, with two "
    f"plans, the present plan's cycle >= {SHARE:.0%} and the absent plan's <= {OTHER:.0%} (partly: "
    f"{PART_SHARE:.0%} and {PART_OTHER:.0%}); supported if both halves hold, partly supported if either holds at "
    "least in part (the two-basin half is not testable when fewer than half the two-plan networks learned); "
    "judged on the learned networks only"
)

RULE = Rule(
    reading=Reading(
        _CLAIM + "; existential: at least one learned network; the learned cycle is the network's own free-running "
        "cycle with the paper's recall (target units fed back)",
        lambda n: _verdict_of(n, "best", ["target_own"]),
    ),
    stricter=Reading(
        "as the reading, but typical: the median over the learned networks in place of the best one",
        lambda n: _verdict_of(n, "median", ["target_own"]),
    ),
    looser=Reading(
        "as the reading, but a start may be drawn in to the own cycle or the taught buttons, with either feedback",
        lambda n: _verdict_of(n, "best", [f"{f}_{r}" for f in FEEDBACKS for r in REFERENCES]),
    ),
)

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


def _performs(cycles: np.ndarray, buttons: np.ndarray) -> np.ndarray:
    """Per network, the largest endpoint distance (best phase) of its cycle ``cycles`` (B, n, 2)
    from ``buttons`` (n, 2)."""
    return np.array([cycle_match(c, buttons) for c in cycles])


def _measure(overrides: dict, seeds: list[int], quick: bool, starts: np.ndarray, two: bool = True) -> dict:
    """Learn one plan and two plans under ``overrides`` and measure capture per feedback and
    reference: per network, shares (B,) keyed ``capture_{one,present,absent}_plan_{feedback}_{reference}``,
    the own cycles' distance to the buttons, ``own_off_one_{feedback}`` and per plan
    ``own_off_two_{feedback}_{ccw,cw}``, and which networks learned (``learned_one``, ``learned_two``);
    with the figures' runs. Without ``two`` the two-plan networks are not learned (their figures
    NaN, none learned)."""
    single = load_task("cyclic-square")
    both = with_sequences(single, TWO, load_task("cyclic-square-cw"))
    n, seeded = len(single.sequences[0]), len(seeds)
    starts = starts[:, :seeded]
    method, _, metrics = learn(single, seeds, quick, **overrides)
    found: dict = {"metrics": metrics, "metrics2": None, "two": two}
    if two:
        method2, _, found["metrics2"] = learn(both, seeds, quick, **overrides)
    buttons, buttons2 = _buttons(single), _buttons(both)
    nan = np.full(seeded, np.nan)
    for feedback in FEEDBACKS:
        own = _own_cycles(method, single, feedback)
        runs = _free_runs(method, single, starts, feedback)
        found[f"own_off_one_{feedback}"] = _performs(own[0], buttons[0])
        refs = {"own": own[0], "buttons": np.broadcast_to(buttons[0], own[0].shape)}
        for reference in REFERENCES:
            found[f"capture_one_plan_{feedback}_{reference}"] = _captured(runs[0][:, :, -n:], refs[reference])
        found[f"own_{feedback}"], found[f"runs_{feedback}"] = own[0], runs[0]
        found[f"by_cycle_{feedback}"] = _by_cycle(runs[0], buttons[0])
        if not two:
            for j, s in enumerate(both.sequences):
                found[f"own_off_two_{feedback}_{s.name}"] = nan
            for reference in REFERENCES:
                found[f"capture_present_plan_{feedback}_{reference}"] = nan
                found[f"capture_absent_plan_{feedback}_{reference}"] = nan
            continue
        own2 = _own_cycles(method2, both, feedback)
        runs2 = _free_runs(method2, both, starts, feedback)
        for j, s in enumerate(both.sequences):
            found[f"own_off_two_{feedback}_{s.name}"] = _performs(own2[j], buttons2[j])
        refs2 = {"own": own2, "buttons": np.broadcast_to(buttons2[:, None], own2.shape)}
        for reference in REFERENCES:
            key = f"{feedback}_{reference}"
            cycles = refs2[reference]
            present = [_captured(runs2[j][:, :, -n:], cycles[j]) for j in range(2)]
            absent = [_captured(runs2[j][:, :, -n:], cycles[1 - j]) for j in range(2)]
            found[f"capture_present_plan_{key}"] = np.mean(present, axis=0)
            found[f"capture_absent_plan_{key}"] = np.mean(absent, axis=0)
        if feedback == "target":
            found.update(own2=own2, runs2=runs2)
    found["learned_one"] = np.array([m.satisfied for m in metrics]) & (found["own_off_one_target"] <= PERFORMS)
    found["learned_two"] = (
        np.array([m.satisfied for m in found["metrics2"]])
        & np.all([found[f"own_off_two_target_{p}"] <= PERFORMS for p in PLANS], axis=0)
        if two
        else np.zeros(seeded, dtype=bool)
    )
    return found


def _two_at(overrides: dict, seeds: list[int], quick: bool, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two-plan networks under ``overrides``: per seed whether it learned (both orders
    performed in recall within tolerance and by their own free-running cycles, target feedback),
    and the share of random starts the present plan's own cycle captures (target feedback)."""
    single = load_task("cyclic-square")
    both = with_sequences(single, TWO, load_task("cyclic-square-cw"))
    n = len(single.sequences[0])
    method, _, metrics = learn(both, seeds, quick, **overrides)
    own, buttons = _own_cycles(method, both, "target"), _buttons(both)
    on = np.all([_performs(own[j], buttons[j]) <= PERFORMS for j in range(len(both.sequences))], axis=0)
    runs = _free_runs(method, both, starts[:, : len(seeds)], "target")
    present = np.mean([_captured(runs[j][:, :, -n:], own[j]) for j in range(2)], axis=0)
    return np.array([m.satisfied for m in metrics]) & on, present


def _captured(last: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per network, the share of starts whose last cycle ``last`` (K, B, n, 2) is within
    :data:`CAPTURE` of its ``reference`` (B, n, 2)."""
    hit = np.array(
        [[cycle_match(last[k, b], reference[b]) <= CAPTURE for b in range(last.shape[1])] for k in range(len(last))]
    )
    return hit.mean(axis=0)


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
"""The shares measured, per network."""


def _two_level(present: float, absent: float) -> int:
    """The two-plan half of one network (or of medians): 2, 1 or 0 (see :func:`_level_two`)."""
    if present >= SHARE and absent <= OTHER:
        return 2
    return 1 if present >= PART_SHARE and absent <= PART_OTHER else 0


def _numbers(found: dict) -> dict[str, float]:
    """The rule's numbers, over the learned networks only: per feedback and reference ``key``,
    the best and the median one-plan capture (``one_best_key``, ``one_median_key``; 0 where none
    learned), and the two-plan level of the best learned network and of the medians
    (``two_best_key``, ``two_median_key``); the shares that learned."""
    one, two = found["learned_one"], found["learned_two"]
    numbers = {"learned_share": float(one.mean()), "learned_two_share": float(two.mean())}
    for f in FEEDBACKS:
        for r in REFERENCES:
            key = f"{f}_{r}"
            captured = found[f"capture_one_plan_{key}"][one]
            present, absent = found[f"capture_present_plan_{key}"][two], found[f"capture_absent_plan_{key}"][two]
            for stat, statistic in STATISTICS.items():
                numbers[f"one_{stat}_{key}"] = float(statistic(captured)) if captured.size else 0.0
            levels = [_two_level(p, a) for p, a in zip(present, absent)]
            numbers[f"two_best_{key}"] = float(max(levels, default=0))
            numbers[f"two_median_{key}"] = (
                float(_two_level(np.median(present), np.median(absent))) if present.size else 0.0
            )
    return numbers


def _key_figure(found: dict) -> str:
    """The key figure in words: the learned shares and the captures by the own cycle (target feedback)."""
    one, two = found["learned_one"], found["learned_two"]
    captured = found["capture_one_plan_target_own"][one]
    best = f"best {captured.max():.0%}, median {np.median(captured):.0%}" if captured.size else "none learned"
    plans = f"{int(two.sum())}/{len(two)} (two plans)" if found["two"] else "two plans not run"
    return f"learned {int(one.sum())}/{len(one)} (one plan), {plans}; starts captured by the own cycle: {best}"


def _ablations(found: dict[str, dict]) -> pd.DataFrame:
    """One row per condition x feedback: the learned shares, the own cycles' distance to the
    buttons and the shares of starts captured by the own cycle (medians over the learned networks)."""
    rows = []
    for condition, f in found.items():
        one, two = f["learned_one"], f["learned_two"]
        for feedback in FEEDBACKS:
            key = f"{feedback}_own"

            def med(name: str, learned: np.ndarray) -> float:
                values = f[name][learned]
                return float(np.median(values)) if values.size else float("nan")

            rows.append(
                {
                    "condition": condition,
                    "seeds": len(one),
                    "feedback": feedback,
                    "learned (one plan)": int(one.sum()),
                    "learned (two plans)": int(two.sum()) if f["two"] else None,
                    "own cycle off the buttons (one plan, median of all)": float(
                        np.median(f[f"own_off_one_{feedback}"])
                    ),
                    "captured by the own cycle, one plan (best of learned)": float(
                        f[f"capture_one_plan_{key}"][one].max()
                    )
                    if one.any()
                    else float("nan"),
                    "captured by the own cycle, one plan (median of learned)": med(f"capture_one_plan_{key}", one),
                    "captured by the present plan's (median of learned)": med(f"capture_present_plan_{key}", two),
                    "captured by the absent plan's (median of learned)": med(f"capture_absent_plan_{key}", two),
                }
            )
    return pd.DataFrame(rows)


def _rows(found: dict[str, dict], seeds: list[int]) -> pd.DataFrame:
    """Per condition and seed: satisfaction, learned, the own cycles' distance to the buttons and
    every share of :data:`CAPTURES`."""
    return pd.concat(
        [
            pd.DataFrame(
                {
                    "protocol": condition,
                    "seed": seeds[: len(f["metrics"])],
                    "satisfied_one_plan": [m.satisfied for m in f["metrics"]],
                    "satisfied_two_plans": [m.satisfied for m in f["metrics2"]]
                    if f["two"]
                    else [np.nan] * len(f["metrics"]),
                    "learned_one_plan": f["learned_one"],
                    "learned_two_plans": f["learned_two"],
                    **{f"own_off_one_{fb}": f[f"own_off_one_{fb}"] for fb in FEEDBACKS},
                    **{f"own_off_two_{fb}_{p}": f[f"own_off_two_{fb}_{p}"] for fb in FEEDBACKS for p in PLANS},
                    **{key: f[key] for key in CAPTURES},
                }
            )
            for condition, f in found.items()
        ],
        ignore_index=True,
    )


CAP, QUICK_CAP = (1500, 500), (600, 300)
"""The learner's trial cap and stall patience (full size; --quick, :data:`~studies._paper.QUICK_TRIALS`)."""


def _cap(quick: bool, factor: int = 1) -> str:
    """The trial cap in words, times ``factor``."""
    trials, patience = QUICK_CAP if quick else CAP
    return f"{factor * trials} trials (stop on a {factor * patience}-trial stall)"


def _verdict(
    found: dict[str, dict], numbers: Mapping[str, float], twice: tuple[np.ndarray, np.ndarray], quick: bool
) -> str:
    """The verdict's sentences: what was learned, the captures on the learned networks, the ablations."""
    base = found[READING]
    one, two = base["learned_one"], base["learned_two"]
    n = len(one)

    def shares(key: str, learned: np.ndarray) -> str:
        values = base[key][learned]
        return f"best {values.max():.0%}, median {np.median(values):.0%}" if values.size else "none learned"

    by_cycle = np.median(base["by_cycle_target"][:, one].reshape(-1, CYCLES), axis=0) if one.any() else [np.nan]
    if one.mean() >= 0.5:
        opening = (
            f"Learned: {int(one.sum())} of {n} one-plan networks ({LEARNED_ONE}); with the paper's recall "
            f"(target units fed back) their own cycle captures {shares('capture_one_plan_target_own', one)} of "
            f"{len(base['runs_target'])} random starts of the state units by cycle {CYCLES} (sensed endpoint fed "
            f"back: {shares('capture_one_plan_sensed_own', one)}); their own cycle lies "
            f"{np.median(base['own_off_one_target'][one]):.3f} off the buttons (median). A free run keeps the cycle "
            f"its random start sets (undamped state units do not forget their start): the median over starts and "
            f"learned networks of its distance to the buttons is {by_cycle[0]:.3f} in cycle 1 and {by_cycle[-1]:.3f} "
            f"in cycle {CYCLES}."
        )
    else:
        opening = (
            f"Learned: {int(one.sum())} of {n} one-plan networks ({LEARNED_ONE}): fewer than half, so the "
            "attraction claim is not testable under this protocol (it presupposes a learned cycle)."
        )
    learned2, present2 = twice
    shares2 = (
        f"best {present2[learned2].max():.0%}, median {np.median(present2[learned2]):.0%} of starts"
        if learned2.any()
        else "nothing"
    )
    held = learned2.any() and present2[learned2].max() >= SHARE
    decides = ": with more trials the two-basin half could hold" if held else ": the cap does not decide the verdict"
    if two.mean() >= 0.5:
        second = (
            f"{int(two.sum())} of {n} two-plan networks learned both orders; on them the present plan's cycle "
            f"captures {shares('capture_present_plan_target_own', two)} of starts, the absent plan's "
            f"{shares('capture_absent_plan_target_own', two)}."
        )
    else:
        second = (
            f"The two-basin half is not testable: {int(two.sum())} of {n} two-plan networks learned both orders "
            f"(cap {_cap(quick)}; with twice the cap {int(learned2.sum())} of the first {len(learned2)}, on which the "
            f"present plan's own cycle captures {shares2}{decides})."
        )
    others = "; ".join(f"{c}: {_key_figure(f)}" for c, f in found.items() if c != READING)
    return (
        f"{opening} {second} Protocol: PAPER at the calibrated alpha = {calibrate().alpha:g}, the state units "
        f"without decay (r 1) and started at <0, 1> as the paper states. The paper does not state r; this study "
        f"reads it as 1 (no decay) because the claim is about the free-running dynamics, while the other paper "
        f"studies use r 0.9 (ours). The decay and the start "
        f"(on {ABLATION_SEEDS} seeds, one plan): {others}."
    )


def reproduce(seeds: list[int], quick: bool) -> Finding:
    rng = np.random.default_rng(1988)
    starts = rng.uniform(-1.0, 1.0, (QUICK_STARTS if quick else STARTS, len(seeds), 2))
    reading = protocol(**STATE)
    found = {READING: _measure(reading, seeds, quick, starts)}
    few = seeds[:ABLATION_SEEDS]
    for condition, state in ABLATIONS.items():
        found[condition] = _measure(protocol(**state), few, quick, starts, two=False)
    trials, patience = QUICK_CAP if quick else CAP
    twice, twice_present = _two_at(protocol(**STATE, trials=2 * trials, patience=2 * patience), few, quick, starts)
    base = found[READING]
    numbers = _numbers(base) | {"learned_two_share_at_twice_cap": float(twice.mean())}
    learned = Learned.of(LEARNED_ONE + " (one plan)", base["learned_one"], _cap(quick))

    def measure(overrides: dict, some: list[int]):
        f = _measure(overrides, some, quick, starts)
        return _numbers(f), float(f["learned_one"].mean()), _key_figure(f)

    variants = sensitivity(measure, (numbers, learned.share, _key_figure(base)), seeds, **STATE)
    measures = [
        Measure.share("learned, one plan", base["learned_one"]),
        Measure.share("learned, two plans (both orders)", base["learned_two"]),
        Measure.share(f"learned, two plans, with twice the cap ({_cap(quick, 2)}; first seeds)", twice),
    ]
    measures += [
        Measure.of(f"{key.replace('_', ' ')} (share of random starts, every seed)", base[key]) for key in CAPTURES
    ]
    measures += [
        Measure.of(f"own cycle off the buttons, one plan, {fb} feedback (workspace units)", base[f"own_off_one_{fb}"])
        for fb in FEEDBACKS
    ]
    one = base["learned_one"]
    captured = base["capture_one_plan_target_own"][one]
    headline = (
        f"{int(one.sum())}/{len(one)} learned; own cycle captures at best {captured.max():.0%} of random starts"
        if captured.size
        else f"{int(one.sum())}/{len(one)} learned the square"
    )
    rows, data, ablations = _rows(found, seeds), _figure_data(found, seeds), _ablations(found)
    params = setting_params(reading, {c: protocol(**s) for c, s in ABLATIONS.items()})
    return Finding(
        measures,
        _verdict(found, numbers, (twice, twice_present), quick),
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


def _figure_data(found: dict[str, dict], seeds: list[int]) -> dict[str, np.ndarray]:
    """What Figures 14-15 draw, for the verdict's protocol and the seed whose one-plan capture
    by its own cycle (target feedback) is the median (``which``): per feedback ``fb``, from that
    seed's median start by the last cycle's distance to the buttons (``start_fb`` of
    ``starts``), the endpoints of the free run (``run_fb``, T x 2) and its own cycle
    (``cycle_fb``, n x 2); the ``buttons``; with two plans (target feedback) the endpoints of
    every start's last cycle under each plan (``last2``, plans x K x n x 2) and each plan's own
    cycle (``cycles2``); per protocol ``k`` (``protocols``) and feedback the median over starts
    of each cycle's distance to the buttons (``by_cycle_k_fb``, seeds x cycles)."""
    base = found[READING]
    n = base["own_target"].shape[1]
    b, which = shown_seed(base["capture_one_plan_target_own"], seeds, "the share captured by the own cycle")
    data = {
        "which": np.array(which),
        "starts": np.array(len(base["runs_target"])),
        "buttons": _buttons(load_task("cyclic-square"))[0],
        "last2": base["runs2"][:, :, b, -n:],
        "cycles2": base["own2"][:, b],
        "learned_two_shown": np.array(bool(base["learned_two"][b])),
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
    shown_learned = bool(data["learned_two_shown"]) if "learned_two_shown" in data else True
    ax.set_title(
        "two plans, target feedback"
        + ("" if shown_learned else " (not learned)")
        + ":\nevery start's last cycle, per plan present",
        fontsize=9,
    )
    for ax in axes[:3]:
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
        ax.set_xlabel("x (workspace units)", fontsize=8)
        ax.set_ylabel("y (workspace units)", fontsize=8)
    ax = axes[3]
    cycles = np.arange(1, CYCLES + 1)
    for k, condition in enumerate(data["protocols"]):
        for fb, style in zip(FEEDBACKS, ("-", "--")):
            (line,) = ax.plot(
                cycles,
                np.median(data[f"by_cycle_{k}_{fb}"], axis=0),
                style,
                color=f"C{k}",
                label=f"{condition}, {fb} ({data[f'by_cycle_{k}_{fb}'].shape[0]} seeds)",
            )
    ax.axhline(CAPTURE, color="k", ls=":", label=f"capture ({CAPTURE})")
    ax.set_yscale("log")
    ax.set_xlabel("cycle of the free run")
    ax.set_ylabel("distance of the cycle to the buttons (workspace units)\n(largest endpoint, best phase)", fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=5)
    counts = sorted({data[f"by_cycle_{k}_target"].shape[0] for k in range(len(data["protocols"]))}, reverse=True)
    ax.set_title(
        f"one plan: median over starts,\nthen over {' or '.join(map(str, counts))} seeds (see the legend)", fontsize=9
    )
    figure.suptitle(f"Figures 14-15, {READING}, PAPER at the calibrated alpha ({data['which']})", fontsize=10)
    return save_figure(figure, figures / "fig14_15_attractor")


STUDY = PaperStudy(
    name="paper-fig14-15",
    figure="Figs. 14-15",
    claim="However, due to the dynamics of the network, the manipulator endpoint tends to be drawn in to the "
    "learned trajectory, showing that the learned trajectory is an attractor in target space. ... When the system "
    "was started in random positions, the manipulator endpoint was drawn in to one of the two learned cycles, "
    "depending on which plan was present on the plan units. The learned trajectories are limit cycles that "
    "partition target space into two basins of attraction.",
    short_claim="Learned cycles are attractors; each plan's cycle captures random starts.",
    measured="under the protocol (PAPER at the calibrated alpha; state units without decay, started at <0, 1>): "
    "which networks learned the square(s), and on them the share of random states whose cycle 10 is within 0.05 of "
    "the own cycle or the buttons, one plan and two plans, target and sensed feedback",
    reproduce=reproduce,
    draw=draw,
    ablations=tuple(f"{c}, on {ABLATION_SEEDS} seeds" for c in ABLATIONS),
    rule=RULE,
    kind="existential",
)
