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
from methods.sequential_network.network import OutputMap, SequentialNet, StateDynamics, views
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


def _smoothness(x: np.ndarray, following: np.ndarray) -> np.ndarray:
    """The workbench's smoothness metric (:func:`workbench.metrics.smoothness`) of a sequence
    performed as ``x`` (B, n, dof), every network at once: (B,). ``following`` (:func:`_following`)
    indexes the step after each of the sequence's steps."""
    steps = x[:, following] - x[:, : len(following)]
    return 0.5 * np.sum(steps**2, axis=(1, 2))


def _following(sequence: Sequence) -> np.ndarray:
    """For :func:`_smoothness`: the index of each step's successor, ``1 .. n - 1``, then ``0``
    for the closing step of a cyclic sequence."""
    n = len(sequence)
    return np.arange(1, n + 1) % n if sequence.cyclic and n > 1 else np.arange(1, n)


@dataclass
class TrialLog:
    """Every trial's figures per network, written in place (``(trials, B)`` arrays), and the
    history records built from them once at the end.

    Attributes:
        error: The trial's largest step error.
        cost: Its ``J^j`` (eq. 1).
        smoothness: Its smoothness metric.
        lam: Its ``lambda``.
        m: Sequences: trial ``t`` runs sequence ``t mod m``.
    """

    error: np.ndarray
    cost: np.ndarray
    smoothness: np.ndarray
    lam: np.ndarray
    m: int

    @classmethod
    def empty(cls, trials: int, networks: int, m: int) -> TrialLog:
        """A log for up to ``trials`` trials of ``networks`` networks on ``m`` sequences."""
        return cls(*(np.empty((trials, networks)) for _ in range(4)), m)

    def _latest(self, values: np.ndarray, trials: int) -> np.ndarray:
        """Per trial ``t < trials`` and network, ``values`` of the latest trial of each sequence
        up to ``t`` (NaN before its first): ``(trials, B, m)``, C-contiguous, so that a reduction
        over the sequences adds in the same order as on one trial's ``(B, m)``."""
        t = np.arange(trials)[:, None]
        latest = t - (t - np.arange(self.m)) % self.m  # (trials, m); negative: none yet
        padded = np.concatenate([np.full((1, values.shape[1]), np.nan), values[:trials]])
        return np.ascontiguousarray(padded[np.maximum(latest + 1, 0)].transpose(0, 2, 1))

    def histories(self, trials: int, done_after: np.ndarray) -> list[list[HistoryRecord]]:
        """Per network ``b`` the :class:`HistoryRecord` of each of its first ``done_after[b]``
        trials (of the ``trials`` run): over the latest trial of every sequence the largest step
        error, the smoothness metric and the sum of the ``J^j`` (error and smoothness NaN until
        every sequence has had a trial)."""
        error = self._latest(self.error, trials).max(-1)
        smooth = np.where(np.isnan(error), np.nan, self._latest(self.smoothness, trials).sum(-1))
        total = self._latest(self.cost, trials).sum(-1)
        rows = zip(done_after.tolist(), error.T.tolist(), smooth.T.tolist(), total.T.tolist())
        return [list(map(HistoryRecord, range(1, n + 1), *figures)) for n, *figures in rows]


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


def _plant_rows(phase: np.ndarray, params: SequentialNetworkParams) -> np.ndarray | None:
    """The networks (B,) that send the error back through the plant's Jacobian in their
    current phase, or ``None`` when none can."""
    if params.jacobian == "plant":
        return np.ones(len(phase), dtype=bool)
    return phase != LEARN if params.refine_jacobian == "plant" else None


def _train(task: Task, params: SequentialNetworkParams, learned: Learned,
           plans: list[int]) -> tuple[list[list[HistoryRecord]], dict[str, list]]:
    """The learning trials, in place on ``learned.net``; per network its history
    (:meth:`TrialLog.histories`, one record per trial) and info.

    The states of a sequence whose fed-back values are all known (:class:`ForcedStates`) are
    computed once here, and its trials are taken over all steps at once; the other sequences'
    trials run step by step (:func:`~methods.sequential_network.trial.teacher_forced`). The
    per-network bookkeeping of a trial is a few whole-array operations, whatever ``B`` is.
    """
    net, model = learned.net, learned.model
    B, m = net.weights["hidden.weight"].shape[0], len(task.sequences)
    objective = Objective.of(task, params.closing_step)
    forced = [ForcedStates.of(s.steps, net.dynamics) for s in task.sequences]
    following = [_following(s) for s in task.sequences]
    weights = net.pack()  # (B, total), every entry of net.weights a view of it
    grads = torch.empty_like(weights)  # the update's gradient, in the same layout
    step = grads if params.update == "trial" else torch.empty_like(weights)  # a trial's
    step_views = views(step, net.weights)
    optimizer = make_optimizer(params.optimizer, weights, params.learning_rate, params.momentum)
    log = TrialLog.empty(params.trials + params.refine_trials, B, m)
    phase = np.full(B, LEARN)
    active = np.ones(B, dtype=bool)  # phase != DONE
    plant_rows = _plant_rows(phase, params)
    refined = np.zeros(B, dtype=int)  # refinement trials done
    refine_start = np.full(B, -1)
    errors = np.full((B, m), np.nan)  # the learning error of the latest trial of each sequence
    shifts = [np.zeros((B, len(s), task.plant.target_dim)) for s in task.sequences]  # mu_i
    done_after = np.zeros(B, dtype=int)  # trials each network performed
    postures: list[list] = [[] for _ in range(B)]  # (trial, sequence, x) when recording
    diverged = np.zeros(B, dtype=int)  # trial after which the weights became non-finite (0: never)
    best = np.full(B, np.inf)  # best largest learning error so far
    last_progress = np.zeros(B, dtype=int)  # trial of its last improvement by PROGRESS
    stop_error = params.stop_error * task.tolerance
    for t in range(len(log.lam)):
        j = t % m
        run = teacher_forced(net, model, task, j, plans[j], forced[j])
        shift = None
        if params.refine_trials and (refining := phase == REFINE).any():
            shift = np.where(refining[:, None, None], shifts[j], 0.0)
            refined += refining
            shifts[j] += params.multiplier_rate * refining[:, None, None] * run.residual
        now = terms(objective, model, run, j, t, shift, plant_rows)
        lam = np.multiply(params.lambda_gain, now.configurational, out=log.lam[t])
        if shift is not None:
            np.copyto(lam, np.maximum(lam, params.lambda_floor), where=refining)
        net.gradient(run.q, run.h, run.a, now.descent(lam), plans[j], out=step_views)
        if step is not grads:  # the sum of a pass's gradients (eq. 3)
            if j == 0:
                grads.copy_(step)
            else:
                grads.add_(step)
        x = run.x.numpy()
        errors[:, j] = now.errors.max(1, out=log.error[t])
        log.cost[t] = now.J(lam)
        log.smoothness[t] = _smoothness(x, following[j])
        if params.record_postures:
            for b in np.flatnonzero(active):
                postures[b].append((t + 1, j, x[b].tolist()))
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
    recorded = {"trial_postures": postures} if params.record_postures else {}
    return log.histories(t + 1, done_after), {
        **recorded,
        "trials": done_after.tolist(),
        "refine_start": [int(r) if r >= 0 else None for r in refine_start],
        "final_lambda": log.lam[done_after - 1, np.arange(B)].tolist(),  # every network ran trial 1
        "diverged_at": [int(d) or None for d in diverged],
    }


def _non_finite(weights: torch.Tensor) -> np.ndarray:
    """The networks (B,) with a non-finite weight among ``weights`` (B, total). Screened first by
    the norm of all of them: a NaN or an infinity anywhere makes it non-finite (an overflow of
    finite weights only sends them to the exact test)."""
    if math.isfinite(torch.linalg.vector_norm(weights)):
        return np.zeros(weights.shape[0], dtype=bool)
    return ~torch.isfinite(weights).all(1).numpy()
