"""Learning sequences with ``B`` independent sequential networks as one batched computation.

:func:`learn` runs the paper's whole procedure for each seed: system identification of the
forward model (eq. 9, then frozen), fresh networks and plan vectors, and learning trials
(eq. 13) with the sequences interspersed, then recall. Each network draws every random number
from its own ``torch.Generator`` seeded by its seed, in the same order whatever ``B`` is, and
every batched operation treats each network alike (no reduction or kernel path mixes them), so
network ``b`` of a batched run reproduces the single run with seed ``seeds[b]`` bit for bit.

Phases of a network:

- *learn*: ``lambda = kappa E``, the paper's rule: proportional to the trial's total
  configurational error ``E``, so that it vanishes as the constraints are met. It ends when
  every sequence's latest learning error is within ``stop_error * tolerance`` (the weights that
  performed those trials are kept), when ``trials`` are spent, or when the largest error has not
  fallen by :data:`PROGRESS` for ``patience`` trials.
- *refine* (beyond the paper, ``refine_trials > 0``): the paper's rule lets ``lambda`` vanish
  before the trajectory is smooth. For ``refine_trials`` trials ``lambda`` is held at
  ``max(kappa E, lambda_floor)`` and the constraints are kept met by multipliers (the method of
  multipliers, an integral action): the error is sent back from shifted targets
  ``y* + mu_i``, with ``mu_i <- mu_i + multiplier_rate H_i (y*_i - c(x_i))`` after every trial,
  so that at rest ``c(x_i) = y*_i`` and ``mu_i`` balances the smoothness gradient; optionally
  through the plant's Jacobian (``refine_jacobian``), whose stationary points are the true
  constrained optima (the model's 25-35 % Jacobian error moves them).
- *settle*: the paper's rule again, without multipliers, until the stop condition holds.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
import torch

from methods.sequential_network.forward_model import (
    ForwardModel,
    Identification,
    identify,
)
from methods.sequential_network.network import (
    OutputMap,
    SequentialNet,
    StateDynamics,
    views,
)
from methods.sequential_network.optim import make_optimizer
from methods.sequential_network.params import SequentialNetworkParams
from methods.sequential_network.trial import (
    ForcedStates,
    Objective,
    free_run,
    start_state,
    teacher_forced,
    terms,
)
from workbench.history import HistoryRecord, Recording, recording
from workbench.method import Solution
from workbench.task import Task

PROGRESS = 0.01
"""Relative improvement of the best learning error that counts as progress for ``patience``."""

LEARN, REFINE, SETTLE, DONE = range(4)
"""Phases of a network: learning by the paper's rule, refining, settling after refinement,
done."""


@dataclass
class Learned:
    """What ``B`` networks have learned: the state a study continues from.

    Attributes:
        net: The sequential networks (weights, plan vectors, fixed state dynamics).
        model: The frozen forward models.
        identification: Their identification record.
        plan_names: The sequence name of each plan (index of ``net.plan``).
        dof: Articulatory units of the plant they were built for.
        target_dim: Target units of that plant.
    """

    net: SequentialNet
    model: ForwardModel
    identification: Identification
    plan_names: list[str]
    dof: int
    target_dim: int

    def plan_index(self, name: str) -> int:
        """The plan of the sequence called ``name``."""
        return self.plan_names.index(name)


def default_phase(task: Task) -> float:
    """``2 pi / n`` for the longest sequence of ``task`` (``n`` at least 3): one period of the
    state oscillators is one cycle of an n-step sequence."""
    return 2 * math.pi / max(3, max(len(s) for s in task.sequences))


def build(task: Task, params: SequentialNetworkParams, generators: list[torch.Generator]) -> Learned:
    """Fresh networks for ``task``: the forward model by system identification (then distorted
    if asked), then the sequential networks' weights, per generator in that order."""
    plant = task.plant
    found = identify(
        plant,
        generators,
        params.model_hidden_units,
        params.model_trials,
        params.model_batch,
        params.model_rate,
        params.model_momentum,
        params.init_scale,
    )
    model = found.model.distorted(params.model_distortion, generators)
    phase = default_phase(task) if params.phase is None else params.phase
    dynamics = StateDynamics.from_phase(
        phase,
        params.radius,
        params.feedback_gain,
        plant.target_dim,
        plant.dof if params.articulatory_feedback else 0,
        params.articulatory_decay,
    )
    net = SequentialNet.initialise(
        generators,
        params.plan_units,
        params.hidden_units,
        plant.dof,
        dynamics,
        OutputMap.for_bounds(plant.lower, plant.upper),
        params.init_scale,
    )
    return Learned(net, model, found, [], plant.dof, plant.target_dim)


def learn(
    task: Task, params: SequentialNetworkParams, seeds: list[int], previous: Learned | None = None
) -> tuple[Learned, list[Solution]]:
    """Learn ``task`` with one network per seed, batched; return the learned state and, per
    seed, the :class:`Solution` whose ``x`` is the network's recall.

    With ``previous`` (same plant, same number of networks) learning continues from it: its
    model and weights are kept, its plans reused for sequences of the same name.
    """
    clock = recording()
    generators = [torch.Generator().manual_seed(int(seed)) for seed in seeds]
    learned = build(task, params, generators) if previous is None else copy.deepcopy(previous)
    new = [s.name for s in task.sequences if s.name not in learned.plan_names]
    if new:
        learned.net.add_plans(generators, len(new), params.init_scale, params.plans == "learned")
        learned.plan_names.extend(new)
    plans = [learned.plan_index(s.name) for s in task.sequences]
    records = TrialRecords(len(seeds), len(task.sequences), clock)
    info = _train(task, params, learned, plans, records)
    recall = _recall(learned, task, plans, params)
    records.recall_all(info["trials"], recall)
    solutions = []
    for b in range(len(seeds)):
        extra = {key: value[b] for key, value in info.items()}
        extra.update(
            model_rms_error=float(learned.identification.rms_error[b]),
            model_curve=learned.identification.curve[b].tolist(),
        )
        solution = Solution(x=[x[b] for x in recall], history=records.records[b], info=extra)
        if extra["diverged_at"]:
            solution.status = "failed"
            solution.message = (
                f"learning diverged after trial {extra['diverged_at']} (the weights "
                "became non-finite); try a lower learning_rate"
            )
        solutions.append(solution)
    return learned, solutions


class TrialRecords:
    """The history of ``B`` networks as they learn: per network its records.

    Every kept trial (``clock.wants``) adds a ``trial`` record holding the postures of the
    sequences performed since the last kept one (the others ``None``: as they were); every
    ``recall_every`` trials, and after the last, a ``recall`` record holds every sequence's
    free-running recall.

    Attributes:
        records: Per network, its :class:`HistoryRecord` list.
    """

    def __init__(self, networks: int, m: int, clock: Recording) -> None:
        self.records: list[list[HistoryRecord]] = [[] for _ in range(networks)]
        self._unkept: list[list[np.ndarray | None]] = [[None] * m for _ in range(networks)]
        self._clock = clock

    def trial(self, t: int, j: int, x: np.ndarray, active: np.ndarray) -> None:
        """Trial ``t`` (from 1) performed sequence ``j`` as ``x`` (B, n, dof) by the networks
        ``active`` (B,)."""
        keep = self._clock.wants(t)
        seconds = self._clock.seconds() if keep else 0.0
        for b in np.flatnonzero(active):
            pending = self._unkept[b]
            pending[j] = x[b].copy()
            if keep:
                self.records[b].append(HistoryRecord(t, tuple(pending), seconds, "trial"))
                self._unkept[b] = [None] * len(pending)

    def recall(self, t: int, recalled: list[np.ndarray], networks: np.ndarray) -> None:
        """The networks ``networks`` (B,) recalled each sequence as ``recalled[j]``
        (B, n, dof) after ``t`` trials."""
        seconds = self._clock.seconds()
        for b in np.flatnonzero(networks):
            self.records[b].append(HistoryRecord(t, tuple(x[b].copy() for x in recalled), seconds, "recall"))

    def recall_all(self, trials: list[int], recalled: list[np.ndarray]) -> None:
        """The end: each network's last trial (its ``trials[b]``-th) if the stride skipped it,
        then its final recall ``recalled`` (per sequence (B, n, dof)), the solution's ``x``."""
        seconds = self._clock.seconds()
        for b, t in enumerate(trials):
            if any(x is not None for x in self._unkept[b]):
                self.records[b].append(HistoryRecord(t, tuple(self._unkept[b]), seconds, "trial"))
            self.records[b].append(HistoryRecord(t, tuple(x[b].copy() for x in recalled), seconds, "recall"))


def _recall(learned: Learned, task: Task, plans: list[int], params: SequentialNetworkParams) -> list[np.ndarray]:
    """Every sequence's free-running recall by every network, from the state its trials start
    from (``start_state``): per sequence (B, n, dof)."""
    net = learned.net
    B = net.weights["hidden.weight"].shape[0]
    starts = [start_state(s, net.dynamics, params.start_state) for s in task.sequences]
    return [
        free_run(
            net,
            learned.model,
            task,
            plans[j],
            len(s),
            params.recall_feedback,
            None if starts[j] is None else starts[j].expand(B, -1),
        )
        for j, s in enumerate(task.sequences)
    ]


def _advance(
    phase: np.ndarray,
    met: np.ndarray,
    stalled: np.ndarray,
    over: bool,
    refined: np.ndarray,
    params: SequentialNetworkParams,
) -> np.ndarray:
    """Move each network to its next phase after an update boundary; returns the networks that
    have just entered the refinement phase."""
    refining = (phase == REFINE) & (refined >= params.refine_trials)
    done = met & (phase == SETTLE) | (phase == LEARN) & (over | stalled)
    start = (phase == LEARN) & met & (params.refine_trials > 0)
    done |= (phase == LEARN) & met & (params.refine_trials == 0)
    phase[refining] = SETTLE
    phase[done & ~start] = DONE
    phase[start] = REFINE
    return start


def _plant_rows(phase: np.ndarray, params: SequentialNetworkParams) -> np.ndarray | None:
    """The networks (B,) that send the error back through the plant's Jacobian in their
    current phase, or ``None`` when none can."""
    if params.jacobian == "plant":
        return np.ones(len(phase), dtype=bool)
    return phase != LEARN if params.refine_jacobian == "plant" else None


def _train(
    task: Task, params: SequentialNetworkParams, learned: Learned, plans: list[int], records: TrialRecords
) -> dict[str, list]:
    """The learning trials, in place on ``learned.net``, recorded in ``records`` (with a recall
    every ``recall_every`` trials); per network its info.

    The states of a sequence whose fed-back values are all known (:class:`ForcedStates`) are
    computed once here, and its trials are taken over all steps at once; the other sequences'
    trials run step by step (:func:`~methods.sequential_network.trial.teacher_forced`). The
    per-network bookkeeping of a trial is a few whole-array operations, whatever ``B`` is.
    """
    net, model = learned.net, learned.model
    B, m = net.weights["hidden.weight"].shape[0], len(task.sequences)
    objective = Objective.of(task, params.closing_step)
    forced = [
        ForcedStates.of(s.steps, net.dynamics, start_state(s, net.dynamics, params.start_state)) for s in task.sequences
    ]
    weights = net.pack()  # (B, total), every entry of net.weights a view of it
    grads = torch.empty_like(weights)  # the update's gradient, in the same layout
    step = grads if params.update == "trial" else torch.empty_like(weights)  # a trial's
    step_views = views(step, net.weights)
    optimizer = make_optimizer(params.optimizer, weights, params.learning_rate, params.momentum)
    lams = np.empty((params.trials + params.refine_trials, B))  # each trial's lambda
    phase = np.full(B, LEARN)
    active = np.ones(B, dtype=bool)  # phase != DONE
    plant_rows = _plant_rows(phase, params)
    refined = np.zeros(B, dtype=int)  # refinement trials done
    refine_start = np.full(B, -1)
    errors = np.full((B, m), np.nan)  # the learning error of the latest trial of each sequence
    shifts = [np.zeros((B, len(s), task.plant.target_dim)) for s in task.sequences]  # mu_i
    done_after = np.zeros(B, dtype=int)  # trials each network performed
    diverged = np.zeros(B, dtype=int)  # trial after which the weights became non-finite (0: never)
    best = np.full(B, np.inf)  # best largest learning error so far
    last_progress = np.zeros(B, dtype=int)  # trial of its last improvement by PROGRESS
    stop_error = params.stop_error * task.tolerance
    for t in range(len(lams)):
        j = t % m
        if t and t % params.recall_every == 0:  # after t trials
            records.recall(t, _recall(learned, task, plans, params), active)
        run = teacher_forced(net, model, task, j, plans[j], forced[j])
        shift = None
        if params.refine_trials and (refining := phase == REFINE).any():
            shift = np.where(refining[:, None, None], shifts[j], 0.0)
            refined += refining
            shifts[j] += params.multiplier_rate * refining[:, None, None] * run.residual
        now = terms(objective, model, run, j, t, shift, plant_rows)
        lam = np.multiply(params.lambda_gain, now.configurational, out=lams[t])
        if shift is not None:
            np.copyto(lam, np.maximum(lam, params.lambda_floor), where=refining)
        net.gradient(run.q, run.h, run.a, now.descent(lam), plans[j], out=step_views)
        if step is not grads:  # the sum of a pass's gradients (eq. 3)
            if j == 0:
                grads.copy_(step)
            else:
                grads.add_(step)
        errors[:, j] = now.errors.max(1)
        records.trial(t + 1, j, run.x.numpy(), active)
        done_after[active] = t + 1
        if params.update == "pass" and (t + 1) % m:
            continue
        error = errors.max(1)
        improved = error < (1 - PROGRESS) * best  # NaN compares False
        best[improved], last_progress[improved] = error[improved], t
        met, stalled = active & (error <= stop_error), active & (t - last_progress >= params.patience)
        over = t + 1 >= params.trials
        if over or (met | stalled).any() or params.refine_trials and (phase == REFINE).any():
            refine_start[_advance(phase, met, stalled, over, refined, params)] = t + 1  # else: no change
            active, plant_rows = phase != DONE, _plant_rows(phase, params)
        optimizer.step(weights, grads, active)  # done: keep these weights
        broken = _non_finite(weights)
        if broken.any():  # diverged: stop those networks, and zero them so the batch runs on
            diverged[broken & active] = t + 1
            phase[broken] = DONE
            active, plant_rows = phase != DONE, _plant_rows(phase, params)
            weights[torch.from_numpy(broken)] = 0.0
        if not active.any():
            break
    return {
        "trials": done_after.tolist(),
        "refine_start": [int(r) if r >= 0 else None for r in refine_start],
        "final_lambda": lams[done_after - 1, np.arange(B)].tolist(),  # every network ran trial 1
        "diverged_at": [int(d) or None for d in diverged],
    }


def _non_finite(weights: torch.Tensor) -> np.ndarray:
    """The networks (B,) with a non-finite weight among ``weights`` (B, total). Screened first by
    the norm of all of them: a NaN or an infinity anywhere makes it non-finite (an overflow of
    finite weights only sends them to the exact test)."""
    if math.isfinite(torch.linalg.vector_norm(weights)):
        return np.zeros(weights.shape[0], dtype=bool)
    return ~torch.isfinite(weights).all(1).numpy()
