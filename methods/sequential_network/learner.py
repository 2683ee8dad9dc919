"""Learning sequences with ``B`` independent sequential networks as one batched computation.

:func:`learn` runs the paper's whole procedure for each seed: system identification of the
forward model (eq. 9, then frozen), fresh networks and plan vectors, and learning trials
(eq. 13) with the sequences interspersed, then recall. Each network draws every random number
from its own ``torch.Generator`` seeded by its seed, in the same order whatever ``B`` is, and
every batched operation treats each network alike (no reduction or kernel path mixes them), so
network ``b`` of a batched run reproduces the single run with seed ``seeds[b]`` bit for bit.

The trial loop (:func:`train`) reads as the paper's procedure: per trial, a teacher-forced pass
(:mod:`~methods.sequential_network.trial`), eq. (13)'s terms
(:mod:`~methods.sequential_network.eq13`), ``lambda = kappa E``, backpropagation into the
weights; each network's phase, progress and multipliers live in
:class:`~methods.sequential_network.training.Training`.
"""

from __future__ import annotations

import copy
import gc
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch

from methods.sequential_network.eq13 import Objective, terms
from methods.sequential_network.forward_model import ForwardModel
from methods.sequential_network.model_check import (
    CheckedIdentification,
    ModelFit,
    Stream,
    held_out,
    identify_checked,
    model_fit,
)
from methods.sequential_network.network import (
    OutputMap,
    SequentialNet,
    StateDynamics,
    views,
)
from methods.sequential_network.online import OnlineModel
from methods.sequential_network.optim import make_optimizer
from methods.sequential_network.params import SequentialNetworkParams
from methods.sequential_network.training import Training
from methods.sequential_network.trial import ForcedStates, free_run, start_state, teacher_forced
from workbench.measure.history import HistoryRecord, Recording, recording
from workbench.measure.solution import Solution
from workbench.model.task import Task


@dataclass
class Learned:
    """What ``B`` networks have learned: the state a study continues from.

    Attributes:
        net: The sequential networks (weights, plan vectors, fixed state dynamics).
        model: The forward models (frozen, as in the paper, unless ``model_refit`` refits them).
        identification: Their identification record, checked (:mod:`.model_check`).
        box: The models' fit on the whole articulatory box as the learning trials start (after
            any distortion), on each network's :attr:`~.model_check.Stream.DIAGNOSTIC` sample.
        plan_names: The sequence name of each plan (index of ``net.plan``).
        dof: Articulatory units of the plant they were built for.
        target_dim: Target units of that plant.
    """

    net: SequentialNet
    model: ForwardModel
    identification: CheckedIdentification
    box: ModelFit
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


def build(task: Task, params: SequentialNetworkParams, generators: list[torch.Generator], seeds: list[int]) -> Learned:
    """Fresh networks for ``task``: the forward model by system identification, checked (and
    re-identified if asked, :func:`~.model_check.identify_checked`), then distorted if asked, then
    the sequential networks' weights, per generator in that order (``seeds`` derive the streams
    the check draws from)."""
    plant = task.plant
    checked = identify_checked(plant, seeds, generators, params)
    found = checked.identification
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
    box = model_fit(model, plant, held_out(plant, seeds, purpose=Stream.DIAGNOSTIC))
    return Learned(net, model, checked, box, [], plant.dof, plant.target_dim)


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
    learned = build(task, params, generators, list(seeds)) if previous is None else copy.deepcopy(previous)
    new = [s.name for s in task.sequences if s.name not in learned.plan_names]
    if new:
        learned.net.add_plans(generators, len(new), params.init_scale, params.plans == "learned")
        learned.plan_names.extend(new)
    plans = [learned.plan_index(s.name) for s in task.sequences]
    records = TrialRecords(len(seeds), len(task.sequences), clock)
    online = None if params.model_refit == "none" else OnlineModel(learned.model, task.plant, params, list(seeds))
    if online is not None:
        learned.model = online.model
    info = train(task, params, learned, plans, records, online)
    recall = _recall(learned, task, plans, params)
    records.recall_all(info["trials"], recall)
    task_fit = model_fit(learned.model, task.plant, torch.as_tensor(np.concatenate(recall, axis=1)))
    model_info = _model_info(learned, task_fit, online, previous is None)
    solutions = []
    for b in range(len(seeds)):
        extra = {key: value[b] for key, value in info.items()}
        extra.update({key: value[b] for key, value in model_info.items()})
        extra["plant_evaluations"] += (
            extra["model_evaluations"] + extra["check_evaluations"] + extra["probe_evaluations"]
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


def _model_info(learned: Learned, task_fit: ModelFit, online: OnlineModel | None, identified: bool) -> dict[str, list]:
    """Per network, the model's record for the row's ``info``: identification's training RMS
    error and curve, its attempts and the plant evaluations of identification and its check (0
    when this solve continued from a model identified before); the normalised fit the check read
    (on the identification box); the fit on the whole box as learning began and on the task's
    region (the recall's postures) after it; the probes' plant evaluations and the refits
    (:mod:`.online`)."""
    checked, box = learned.identification, learned.box
    found, zeros = checked.identification, np.zeros(len(checked.attempts), dtype=int)
    return {
        "model_rms_error": found.rms_error.tolist(),
        "model_curve": found.curve.tolist(),
        "model_attempts": checked.attempts.tolist(),
        "model_evaluations": (found.evaluations if identified else zeros).tolist(),
        "check_evaluations": (checked.check_evaluations if identified else zeros).tolist(),
        "model_fit_span": checked.fit.normalised.tolist(),
        "model_fit_box": box.normalised.tolist(),
        "model_value_rms_box": box.value_rms.tolist(),
        "model_jacobian_error_box": box.jacobian_error.tolist(),
        "model_value_rms_task": task_fit.value_rms.tolist(),
        "model_jacobian_error_task": task_fit.jacobian_error.tolist(),
        "probe_evaluations": (zeros if online is None else online.evaluations).tolist(),
        "model_refits": (zeros if online is None else online.refits).tolist(),
    }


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
        self._none: list[None] = [None] * m
        self._clock = clock

    def trial(self, t: int, j: int, x: np.ndarray, active: np.ndarray) -> None:
        """Trial ``t`` (from 1) performed sequence ``j`` as ``x`` (B, n, dof) by the networks
        ``active`` (B,)."""
        networks = np.flatnonzero(active)
        rows = zip(networks.tolist(), x[networks])  # one copy of the batch; each record holds a view of it
        if not self._clock.wants(t):
            for b, row in rows:
                self._unkept[b][j] = row
            return
        seconds = self._clock.seconds()
        for b, row in rows:
            unkept = self._unkept[b]
            unkept[j] = row
            self.records[b].append(HistoryRecord(t, tuple(unkept), seconds, "trial"))
            unkept[:] = self._none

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


def train(
    task: Task,
    params: SequentialNetworkParams,
    learned: Learned,
    plans: list[int],
    records: TrialRecords,
    online: OnlineModel | None = None,
) -> dict[str, list]:
    """The learning trials, in place on ``learned.net``, recorded in ``records`` (with a recall
    every ``recall_every`` trials); per network its info (:meth:`Training.info`). With ``online``
    each trial's postures feed it and it refits the model every ``refit_every`` trials.

    The states of a sequence whose fed-back values are all known (:class:`ForcedStates`) are
    computed once here. The per-network bookkeeping of a trial is a few whole-array operations,
    whatever ``B`` is.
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
    lengths = [len(s) for s in task.sequences]
    state = Training.start(B, lengths, task.plant.target_dim, params.trials + params.refine_trials)
    stop_error = params.stop_error * task.tolerance
    with _collector_paused():
        for t in range(len(state.lambdas)):
            j = t % m
            if t and t % params.recall_every == 0:  # after t trials
                records.recall(t, _recall(learned, task, plans, params), state.active)
            run = teacher_forced(net, model, task, j, plans[j], forced[j])
            shift = state.step_multipliers(j, run.residual, params)
            now = terms(objective, model, run, j, t, shift, state.plant_rows(params))
            lam = state.smoothness_weight(t, now.E, params)
            net.gradient(run.q, run.h, run.a, now.articulatory_errors(lam), plans[j], out=step_views)
            if step is not grads:  # the sum of a pass's gradients (eq. 3)
                if j == 0:
                    grads.copy_(step)
                else:
                    grads.add_(step)
                if j == m - 1 and params.pass_gradient == "mean":
                    grads.div_(m)
            state.errors[:, j] = now.errors.max(1)
            records.trial(t + 1, j, run.x.numpy(), state.active)
            state.trials[state.active] = t + 1
            state.count_evaluations(lengths[j], params)
            if online is not None:
                online.observe(run.x, run.y, state.active)
            if params.update == "pass" and (t + 1) % m:
                _refit(online, t, params, state.active)
                continue
            state.advance(t, stop_error, params)
            optimizer.step(weights, grads, state.active)  # done: keep these weights
            broken = _non_finite(weights)
            if broken.any():  # diverged: stop those networks, and zero them so the batch runs on
                state.stop_diverged(broken, t)
                weights[torch.from_numpy(broken)] = 0.0
            _refit(online, t, params, state.active)
            if not state.active.any():
                break
    return state.info()


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector held off while the trials run (:func:`train`).

    The trials keep one history record per network and trial, and each full collection walks
    every object kept so far: at 1000 networks on ``cyclic-square`` the collections took about
    two thirds of the records' cost, several microseconds per network and trial
    (``benchmarks/sequential_network.py``). The trials make no reference cycles (their tensors,
    arrays and records are freed by reference counting), so nothing waits on the collector;
    it runs as before afterwards, if it ran before.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _refit(online: OnlineModel | None, t: int, params: SequentialNetworkParams, active: np.ndarray) -> None:
    """After trial ``t`` (from 0), every ``refit_every`` trials, the model's refit for the
    networks still learning: one that has just stopped keeps the model its last trials met the
    stop condition with."""
    if online is not None and (t + 1) % params.refit_every == 0:
        online.refit(active)


def _non_finite(weights: torch.Tensor) -> np.ndarray:
    """The networks (B,) with a non-finite weight among ``weights`` (B, total). Screened first by
    the norm of all of them: a NaN or an infinity anywhere makes it non-finite (an overflow of
    finite weights only sends them to the exact test)."""
    if math.isfinite(torch.linalg.vector_norm(weights)):
        return np.zeros(weights.shape[0], dtype=bool)
    return ~torch.isfinite(weights).all(1).numpy()
