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

from methods.sequential_network.forward_model import ForwardModel, Identification, identify
from methods.sequential_network.network import OutputMap, SequentialNet, StateDynamics
from methods.sequential_network.optim import make_optimizer
from methods.sequential_network.params import SequentialNetworkParams
from methods.sequential_network.trial import ForcedStates, Objective, free_run, teacher_forced, terms
from workbench.method import HistoryRecord, Solution
from workbench.task import Sequence, Task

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
    found = identify(plant, generators, params.model_hidden_units, params.model_trials,
                     params.model_batch, params.model_rate, params.model_momentum, params.init_scale)
    model = found.model.distorted(params.model_distortion, generators)
    phase = default_phase(task) if params.phase is None else params.phase
    dynamics = StateDynamics.from_phase(
        phase, params.radius, params.feedback_gain, plant.target_dim,
        plant.dof if params.articulatory_feedback else 0, params.articulatory_decay,
    )
    net = SequentialNet.initialise(generators, params.plan_units, params.hidden_units, plant.dof,
                                   dynamics, OutputMap.for_bounds(plant.lower, plant.upper),
                                   params.init_scale)
    return Learned(net, model, found, [], plant.dof, plant.target_dim)


def learn(task: Task, params: SequentialNetworkParams, seeds: list[int],
          previous: Learned | None = None) -> tuple[Learned, list[Solution]]:
    """Learn ``task`` with one network per seed, batched; return the learned state and, per
    seed, the :class:`Solution` whose ``x`` is the network's recall.

    With ``previous`` (same plant, same number of networks) learning continues from it: its
    model and weights are kept, its plans reused for sequences of the same name.
    """
    generators = [torch.Generator().manual_seed(int(seed)) for seed in seeds]
    learned = build(task, params, generators) if previous is None else copy.deepcopy(previous)
    new = [s.name for s in task.sequences if s.name not in learned.plan_names]
    if new:
        learned.net.add_plans(generators, len(new), params.init_scale, params.plans == "learned")
        learned.plan_names.extend(new)
    plans = [learned.plan_index(s.name) for s in task.sequences]
    histories, info = _train(task, params, learned, plans)
    solutions = []
    recall = [free_run(learned.net, learned.model, task, plans[j], len(s), params.recall_feedback)
              for j, s in enumerate(task.sequences)]
    for b in range(len(seeds)):
        extra = {key: value[b] for key, value in info.items()}
        extra.update(model_rms_error=float(learned.identification.rms_error[b]),
                     model_curve=learned.identification.curve[b].tolist())
        solution = Solution(x=[x[b] for x in recall], history=histories[b], info=extra)
        if extra["diverged_at"]:
            solution.status = "failed"
            solution.message = (f"learning diverged after trial {extra['diverged_at']} (the weights "
                                "became non-finite); try a lower learning_rate")
        solutions.append(solution)
    return learned, solutions


def _smoothness(x: np.ndarray, sequence: Sequence) -> np.ndarray:
    """The workbench's smoothness metric (:func:`workbench.metrics.smoothness`) of ``sequence``
    performed as ``x`` (B, n, dof), every network at once: (B,)."""
    steps = np.diff(x, axis=1)
    if sequence.cyclic and x.shape[1] > 1:
        steps = np.concatenate([steps, x[:, :1] - x[:, -1:]], axis=1)
    return 0.5 * np.sum(steps**2, axis=(1, 2))


def _advance(phase: np.ndarray, met: np.ndarray, stalled: np.ndarray, over: bool,
             refined: np.ndarray, params: SequentialNetworkParams) -> np.ndarray:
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


def _train(task: Task, params: SequentialNetworkParams, learned: Learned,
           plans: list[int]) -> tuple[list[list[HistoryRecord]], dict[str, list]]:
    """The learning trials, in place on ``learned.net``; per network its history and info.

    History record ``t`` (one per trial) holds, over the latest trial of every sequence, the
    largest step error (workspace units), the smoothness metric and the sum of the ``J^j`` of
    eq. (1) (error and smoothness NaN until every sequence has had a trial).

    The states of a sequence whose fed-back values are all known (:class:`ForcedStates`) are
    computed once here, and its trials are taken over all steps at once; the other sequences'
    trials run step by step (:func:`~methods.sequential_network.trial.teacher_forced`).
    """
    net, model = learned.net, learned.model
    B, m = net.weights["hidden.weight"].shape[0], len(task.sequences)
    objective = Objective.of(task, params.closing_step)
    forced = [ForcedStates.of(s.steps, net.dynamics) for s in task.sequences]
    optimizer = make_optimizer(params.optimizer, net.weights, params.learning_rate, params.momentum)
    phase = np.full(B, LEARN)
    refined = np.zeros(B, dtype=int)  # refinement trials done
    refine_start = np.full(B, -1)
    # Of the latest trial of each sequence (rows of networks that are done are not read again):
    errors = np.full((B, m), np.nan)  # the learning error
    costs = np.full((B, m), np.nan)  # J^j
    smooths = np.zeros((B, m))  # the smoothness metric
    shifts = [np.zeros((B, len(s), task.plant.target_dim)) for s in task.sequences]  # mu_i
    records: list[np.ndarray] = []  # per trial (3, B): error, smoothness, sum of J^j
    done_after = np.zeros(B, dtype=int)  # trials each network performed
    lam_last = np.zeros(B)
    postures: list[list] = [[] for _ in range(B)]  # (trial, sequence, x) when recording
    diverged = np.zeros(B, dtype=int)  # trial after which the weights became non-finite (0: never)
    best = np.full(B, np.inf)  # best largest learning error so far
    last_progress = np.zeros(B, dtype=int)  # trial of its last improvement by PROGRESS
    grads = None
    for t in range(params.trials + params.refine_trials):
        active = phase != DONE
        if not active.any():
            break
        j = t % m
        run = teacher_forced(net, model, task, j, plans[j], forced[j])
        refining = phase == REFINE
        plant_rows = np.full(B, params.jacobian == "plant")
        if params.refine_jacobian == "plant":
            plant_rows |= phase != LEARN
        shift = None
        if refining.any():
            shift = np.where(refining[:, None, None], shifts[j], 0.0)
            refined += refining
            shifts[j] += params.multiplier_rate * refining[:, None, None] * run.residual
        now = terms(objective, model, run, j, t, shift, plant_rows)
        lam = params.lambda_gain * now.configurational
        if shift is not None:
            lam = np.where(refining, np.maximum(lam, params.lambda_floor), lam)
        step = net.gradient(run.q, run.h, run.a, now.descent(lam), plans[j])
        grads = step if grads is None else {k: grads[k] + step[k] for k in grads}
        x = run.x.numpy()
        errors[:, j], costs[:, j] = now.errors.max(1), now.J(lam)
        smooths[:, j] = _smoothness(x, task.sequences[j])
        if params.record_postures:
            for b in np.flatnonzero(active):
                postures[b].append((t + 1, j, x[b].tolist()))
        lam_last[active] = lam[active]
        error, total = errors.max(1), costs.sum(1)
        smooth = np.where(np.isnan(error), np.nan, smooths.sum(1))
        records.append(np.stack([error, smooth, total]))
        done_after[active] = t + 1
        if params.update == "pass" and (t + 1) % m:
            continue
        improved = error < (1 - PROGRESS) * best  # NaN compares False
        best[improved], last_progress[improved] = error[improved], t
        started = _advance(phase, active & (error <= params.stop_error * task.tolerance),
                           active & (t - last_progress >= params.patience), t + 1 >= params.trials,
                           refined, params)
        refine_start[started] = t + 1
        optimizer.step(net.weights, grads, torch.as_tensor(phase != DONE))  # done: keep these weights
        grads = None
        broken = _non_finite(net.weights)
        if broken.any():  # diverged: stop those networks, and zero them so the batch runs on
            diverged[broken & (phase != DONE)] = t + 1
            phase[broken] = DONE
            for w in net.weights.values():
                w[torch.as_tensor(broken)] = 0.0
    recorded = {"trial_postures": postures} if params.record_postures else {}
    return _histories(records, done_after), {
        **recorded,
        "trials": done_after.tolist(),
        "refine_start": [int(r) if r >= 0 else None for r in refine_start],
        "final_lambda": lam_last.tolist(),
        "diverged_at": [int(d) or None for d in diverged],
    }


def _non_finite(weights: dict[str, torch.Tensor]) -> np.ndarray:
    """The networks (B,) with a non-finite weight. Screened first by the norm of each tensor
    over all networks: a NaN or an infinity anywhere makes it non-finite (an overflow of finite
    weights only sends them to the exact test)."""
    tensors = list(weights.values())
    if math.isfinite(sum(map(float, torch._foreach_norm(tensors)))):
        return np.zeros(tensors[0].shape[0], dtype=bool)
    return ~np.all([torch.isfinite(w).flatten(1).all(1).numpy() for w in tensors], axis=0)


def _histories(records: list[np.ndarray], done_after: np.ndarray) -> list[list[HistoryRecord]]:
    """Per network ``b`` the :class:`HistoryRecord` of each trial it performed (its first
    ``done_after[b]``: a network that is done stays done) from the per-trial ``records`` (3, B)."""
    if not records:
        return [[] for _ in done_after]
    error, smooth, total = np.stack(records, axis=-1).tolist()  # each (B, trials)
    return [list(map(HistoryRecord, range(1, n + 1), *rows))
            for n, *rows in zip(done_after.tolist(), error, smooth, total)]
