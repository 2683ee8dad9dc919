"""Direct inverse modelling: the negative control of the paper's footnote 2.

A network is trained on pairs ``(c(x), x)``: postures ``x`` drawn uniformly over the articulatory
bounds (``samples`` of them, from the seed), their targets ``y = c(x)`` from the plant. It is then
asked, step by step, for the posture of each target ``y*``: ``x = net(y*)``. Training minimises
the mean squared articulatory error ``1/N sum_n |net(c(x_n)) - x_n|^2`` (articulatory units
squared), so the trained network answers the *conditional mean* of the postures that reach a
target, ``E[x | c(x) = y*]``.

Why it must fail with excess degrees of freedom. When ``c`` is many-to-one each target is reached
by a whole set of postures (for Manipulator I a four-dimensional family), and the network sees
the pairs ``(y, x_1), (y, x_2), ...`` for one ``y``: the vector that minimises
``sum_k |x - x_k|^2`` is their average, which for a nonlinear ``c`` is in general no solution,
``c(mean x_k) != y``. Where ``c`` is one-to-one (``planar-2link``: one elbow branch) the mean of
one posture is that posture and the method succeeds: the positive control that shows the failure
on the redundant arms is the averaging, not the implementation. (For a linear ``c`` the set of
solutions is convex, so its mean is a solution again: ``toy-linear`` is met.)

What a network can be asked. Its input is a vector of target values, so:

- ``eq`` and ``free`` components: one network per *pattern* of constrained components, trained on
  the same samples with only those components of ``y`` as input; a free component is then
  averaged over like any other excess degree of freedom.
- Buttons (``assign = "closest"``): the disjunction "the nearer endpoint touches the button" is
  asked of each endpoint's network (input: that endpoint's components); the step keeps the answer
  whose posture puts the nearer endpoint closer to the button (one evaluation of ``c`` per
  endpoint, no search).
- ``le``, ``ge`` and ``range`` components, and hard constraints on ``x``: a set is no input
  value, so the method returns ``failed`` and names the first such component. Optimality
  criteria are ignored (they are preferences, not constraints).

The network: ``x = m + s tanh(W_L phi(... phi(W_1 u + b_1) ...) + b_L)`` with ``phi = tanh``,
``u`` the constrained components standardised by their sample mean and deviation, ``m`` and
``s`` the centre and half-width of the bounds, so no posture leaves them. The samples are a
scrambled Sobol sequence (uniform, and more even than independent draws, so the averages carry
less sampling noise); the first ``1 - validation`` of them train, the rest are held out. Training
runs for ``epochs``, or until the best held-out loss has improved by no more than ``rtol``
(relative) over the last ``patience`` epochs: the point where, with redundant targets, the
network starts to fit the scatter of the postures rather than their mean. An epoch is
:data:`LBFGS_ITERATIONS` full-batch quasi-Newton iterations for ``lbfgs`` and one pass of
minibatches for ``adam``. Everything is float64 and drawn from generators derived from the seed
(and the pattern), so the same seed gives the same numbers; training runs on one Torch thread
(restored afterwards), so that they do not depend on the machine's core count either (other
reduction orders round differently, and training amplifies that).

History: one record per epoch (``unit = "epoch"``), the postures the networks would answer
for the task's steps after that epoch (a network that converged earlier answers with its last
weights); each network keeps its weights after every epoch (``snapshots``, about 19 KB an epoch
at the default sizes), so the history can be rebuilt for any task.

One model per plant and seed. What the method learns depends on the plant, the seed and the
parameters, not on the targets, so an instance keeps what it trained (a :class:`TrainedModel`
per seed and plant, the last :data:`MODELS_KEPT` of them) and a later ``solve`` with the same
seed on a plant with the same bounds that gives the same ``c`` on the first stored samples
reuses the networks and trains only the patterns it lacks (the method is ``reusable``: a
study's worker keeps one instance per parameter set, so the six tasks of Manipulator I train
one model per seed, not six). Its answers and its history are those a fresh instance gives, and
so are its times: each network keeps the seconds its epochs took when it was trained, and a
solve that reuses it charges them to its clock (:meth:`workbench.measure.history.Recording.charge`) and
stamps the reused epochs as that training did, so a row's ``wall_s`` and ``seconds_to_tol`` are
what it costs from nothing, whichever row of a study trained the model. Learned state:
``networks_`` (pattern -> network) and ``losses_`` (pattern -> training and held-out loss per
epoch) of the last solve's model, and its samples ``samples_``. :meth:`DirectInverse.answer`
runs the trained networks on any task of the plant.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from workbench.interface.method import KnownFailure, Method, replayed
from workbench.measure.history import HistoryRecord, Recording, recording
from workbench.measure.solution import Solution
from workbench.model.constraints import ButtonConstraint, StepConstraint
from workbench.model.task import Task

if TYPE_CHECKING:
    import torch

Pattern = tuple[int, ...]  # the constrained target components a network takes as input

LBFGS_ITERATIONS = 10  # quasi-Newton iterations per L-BFGS epoch
LBFGS_HISTORY = 20  # curvature pairs L-BFGS keeps
PROBES = 8  # stored samples on which a later plant must give the same c(x) for reuse
MODELS_KEPT = 16  # trained models (seed x plant) an instance keeps for later solves, the last used


@dataclass(frozen=True)
class DirectInverseParams:
    """Parameters of :class:`DirectInverse`.

    Attributes:
        hidden: Sizes of the hidden (tanh) layers, each >= 1.
        samples: Training pairs ``(c(x), x)``, >= 2.
        epochs: Largest number of training epochs, >= 1. Only ``planar-2link-arc`` (the positive
            control) trains to it on ``compare``; the other tasks converge first. Measured on 10
            seeds (issue 31): at 100 it is still met on 10 of 10 (largest error 0.0068 against
            0.0052 at 150, tolerance 0.01) for two thirds of the CPU; with 1000 samples instead
            of 2000, half the CPU, ``toy-linear`` is met on 3 seeds, not 6. The control's
            margin was kept over its cost.
        optimizer: ``lbfgs`` (full batch, strong-Wolfe line search) or ``adam`` (minibatches).
        learning_rate: Step scale > 0; ``None`` for the optimiser's usual value (1 for L-BFGS,
            1e-2 for Adam).
        batch_size: Minibatch size for ``adam``, >= 1.
        validation: Fraction of the samples held out to judge convergence, in [0, 1).
        rtol: Converged when the best held-out loss (the training loss if nothing is held out)
            improved by no more than this fraction over the last ``patience`` epochs, >= 0. The
            default 0 stops only where it no longer improves at all. Measured on ``compare`` (10
            seeds, patience 10): 1e-3 leaves ``toy-linear`` satisfied on 0 seeds and 1e-4 on 1,
            against 6 at 0 (its loss is mostly the postures' irreducible scatter, so the fit of
            their mean improves by far less than 1e-4 of it an epoch, and still lowers the error);
            ``planar-2link-arc``'s best held-out loss still falls 5-17% over epochs 140-150,
            so no such rule stops it before ``epochs``.
        patience: Epochs over which convergence is judged, >= 1.
    """

    hidden: tuple[int, ...] = (32, 32, 32)
    samples: int = 2000
    epochs: int = 150
    optimizer: Literal["lbfgs", "adam"] = "lbfgs"
    learning_rate: float | None = None
    batch_size: int = 128
    validation: float = 0.2
    rtol: float = 0.0
    patience: int = 10

    def __post_init__(self) -> None:
        hidden = tuple(self.hidden) if isinstance(self.hidden, (list, tuple)) else None
        if not hidden or not all(isinstance(h, int) and h >= 1 for h in hidden):
            raise ValueError(f"hidden must be a non-empty list of layer sizes >= 1, got {self.hidden!r}")
        object.__setattr__(self, "hidden", hidden)
        if self.samples < 2:
            raise ValueError(f"samples must be >= 2, got {self.samples}")
        if self.epochs < 1:
            raise ValueError(f"epochs must be >= 1, got {self.epochs}")
        if self.optimizer not in ("lbfgs", "adam"):
            raise ValueError(f"optimizer must be 'lbfgs' or 'adam', got {self.optimizer!r}")
        if self.learning_rate is not None and not (np.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"learning_rate must be a finite number > 0 or None, got {self.learning_rate}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
        if not 0 <= self.validation < 1 or int(self.samples * (1 - self.validation)) < 1:
            raise ValueError(f"validation must be in [0, 1) and leave training samples, got {self.validation}")
        if not (np.isfinite(self.rtol) and self.rtol >= 0):
            raise ValueError(f"rtol must be a finite number >= 0, got {self.rtol}")
        if self.patience < 1:
            raise ValueError(f"patience must be >= 1, got {self.patience}")


class Inexpressible(Exception):
    """A constraint that no target vector can stand for, so no network input exists."""


def queries(task: Task) -> list[list[list[tuple[Pattern, np.ndarray]]]]:
    """Per sequence, per step, the alternative network queries ``(pattern, y*_pattern)``: one for
    a target vector, one per endpoint for a button. Raises :class:`Inexpressible`."""
    if task.constraints:
        raise Inexpressible("direct inverse modelling cannot take the task's hard constraints on x")
    return [
        [_step_queries(sequence.name, i, step) for i, step in enumerate(sequence.steps)] for sequence in task.sequences
    ]


def _step_queries(sequence: str, i: int, step: StepConstraint) -> list[tuple[Pattern, np.ndarray]]:
    """The queries of step ``i`` of ``sequence``; raises :class:`Inexpressible` for a set."""
    if isinstance(step, ButtonConstraint):
        return [(tuple(group), step.button) for group in step.endpoints]
    for component, kind in enumerate(step.kinds):
        if kind not in ("eq", "free"):
            raise Inexpressible(
                f"direct inverse modelling cannot express the {kind!r} component {component} of "
                f"step {i} of sequence {sequence!r}: a network input is a target value, not a set"
            )
    pattern = tuple(k for k, kind in enumerate(step.kinds) if kind == "eq")
    return [(pattern, step.lower[list(pattern)])]


def _generator(seed: int, pattern: Pattern) -> torch.Generator:
    """The Torch generator of one pattern's network (initial weights, minibatch order)."""
    import torch

    entropy = [seed, len(pattern), *pattern]
    return torch.Generator().manual_seed(int(np.random.SeedSequence(entropy).generate_state(1)[0]))


@contextmanager
def _one_thread() -> Iterator[None]:
    """Run Torch on one thread, then restore the thread count. For these small matrices a second
    thread gains nothing on an idle machine and loses many times over on a busy one, and one
    thread makes the numbers independent of the machine's core count."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def uniform_samples(n: int, lower: np.ndarray, upper: np.ndarray, seed: int) -> np.ndarray:
    """``n`` postures uniform over the box ``[lower, upper]``, ``(n, dof)``: a scrambled Sobol
    sequence from ``seed`` (each point uniform, the set more even than independent draws, so
    the averages the network learns carry less sampling noise)."""
    import torch

    sobol = torch.quasirandom.SobolEngine(len(lower), scramble=True, seed=seed)
    return lower + (upper - lower) * sobol.draw(n, dtype=torch.float64).numpy()


class InverseNetwork:
    """``x = m + s tanh(MLP((y_P - mean) / scale))``: one pattern's inverse model, float64.

    Args:
        inputs: The sample targets' pattern components ``y_P`` ``(N, len(P))``, for the input
            standardisation.
        lower, upper: Articulatory bounds ``(dof,)``.
        hidden: Hidden layer sizes.
        generator: Draws the initial weights (uniform, Glorot's scale; zero biases).
    """

    def __init__(
        self,
        inputs: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        hidden: tuple[int, ...],
        generator: torch.Generator,
    ) -> None:
        import torch

        scale = inputs.std(axis=0)
        self.mean = torch.as_tensor(inputs.mean(axis=0))
        self.scale = torch.as_tensor(np.where(scale > 0, scale, 1.0))
        self.centre = torch.as_tensor(0.5 * (lower + upper))
        self.half = torch.as_tensor(0.5 * (upper - lower))
        sizes = [inputs.shape[1], *hidden, len(lower)]
        pieces, self.shapes = [], []
        for n_in, n_out in zip(sizes[:-1], sizes[1:]):
            bound = np.sqrt(6.0 / (n_in + n_out))
            pieces += [
                (torch.rand(n_out * n_in, generator=generator, dtype=torch.float64) * 2 - 1) * bound,
                torch.zeros(n_out, dtype=torch.float64),
            ]
            self.shapes.append((n_out, n_in))
        self.weights = torch.cat(pieces).requires_grad_()  # one flat tensor: cheap for L-BFGS
        self.snapshots: list[torch.Tensor] = []  # the weights after each training epoch

    def parameters(self) -> list[torch.Tensor]:
        """The tensors an optimiser updates: the one flat weight vector."""
        return [self.weights]

    def snapshot(self) -> None:
        """Keep the weights as they are after an epoch."""
        self.snapshots.append(self.weights.detach().clone())

    def _layers(self, weights: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """``(W, b)`` per layer, as views into the flat ``weights``."""
        layers, start = [], 0
        for n_out, n_in in self.shapes:
            W = weights[start : start + n_out * n_in].view(n_out, n_in)
            start += n_out * n_in
            layers.append((W, weights[start : start + n_out]))
            start += n_out
        return layers

    def __call__(self, y: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
        """Postures ``(n, dof)`` for the pattern's target values ``y`` ``(n, len(P))``, with the
        current weights or the flat ``weights`` given."""
        import torch

        h = (y - self.mean) / self.scale
        *hidden, (W, b) = self._layers(self.weights if weights is None else weights)
        for W_k, b_k in hidden:
            h = torch.tanh(torch.addmm(b_k, h, W_k.T))
        return self.centre + self.half * torch.tanh(torch.addmm(b, h, W.T))

    def answer(self, y: np.ndarray, epoch: int | None = None) -> np.ndarray:
        """:meth:`__call__` without gradients, NumPy in and out; with the weights after
        ``epoch`` (from 1; the last if it trained fewer), or the current ones."""
        import torch

        weights = None if epoch is None else self.snapshots[min(epoch, len(self.snapshots)) - 1]
        with torch.no_grad():
            return self(torch.as_tensor(y, dtype=torch.float64), weights).numpy()


class _Trainer:
    """One network's optimiser, stepped one epoch at a time, with its loss curves.

    The first ``(1 - validation) N`` samples train the network; the rest are held out. After each
    epoch ``curves["train"]`` and ``curves["held_out"]`` get the mean squared articulatory error
    on each part (the training loss stands in for the held-out one when nothing is held out).
    """

    def __init__(
        self,
        network: InverseNetwork,
        X: torch.Tensor,
        inputs: torch.Tensor,
        params: DirectInverseParams,
        generator: torch.Generator,
        curves: dict[str, list[float]],
    ) -> None:
        import torch

        n_train = int(len(X) * (1 - params.validation))
        self.network, self.params, self.generator, self.curves = network, params, generator, curves
        self.X, self.inputs = X[:n_train], inputs[:n_train]
        self.X_held, self.inputs_held = X[n_train:], inputs[n_train:]
        if params.optimizer == "lbfgs":
            self.optimizer = torch.optim.LBFGS(
                network.parameters(),
                lr=params.learning_rate or 1.0,
                max_iter=LBFGS_ITERATIONS,
                history_size=LBFGS_HISTORY,
                line_search_fn="strong_wolfe",
            )
        else:
            self.optimizer = torch.optim.Adam(network.parameters(), lr=params.learning_rate or 1e-2)

    def _loss(self, inputs: torch.Tensor, X: torch.Tensor) -> torch.Tensor:
        """``1/N sum_n |net(y_n) - x_n|^2``, articulatory units squared."""
        return ((self.network(inputs) - X) ** 2).sum(dim=1).mean()

    def _closure(self) -> torch.Tensor:
        self.optimizer.zero_grad()
        loss = self._loss(self.inputs, self.X)
        loss.backward()
        return loss

    def epoch(self) -> None:
        """One epoch of training, then the losses after it."""
        import torch

        if self.params.optimizer == "lbfgs":
            self.optimizer.step(self._closure)
        else:
            order = torch.randperm(len(self.X), generator=self.generator)
            for start in range(0, len(order), self.params.batch_size):
                rows = order[start : start + self.params.batch_size]
                self.optimizer.zero_grad()
                self._loss(self.inputs[rows], self.X[rows]).backward()
                self.optimizer.step()
        with torch.no_grad():
            train = float(self._loss(self.inputs, self.X))
            held_out = float(self._loss(self.inputs_held, self.X_held)) if len(self.X_held) else train
        self.curves["train"].append(train)
        self.curves["held_out"].append(held_out)
        self.network.snapshot()

    @property
    def converged(self) -> bool:
        """Whether the best held-out loss improved by no more than ``rtol`` (relative) over the
        last ``patience`` epochs, or is no longer finite."""
        p, held_out = self.params, self.curves["held_out"]
        if held_out and not np.isfinite(held_out[-1]):
            return True
        if len(held_out) <= p.patience:
            return False
        before, best = min(held_out[: -p.patience]), min(held_out)
        return before - best <= p.rtol * before


@dataclass
class TrainedModel:
    """What direct inverse modelling learns from one seed on one plant, grown pattern by pattern.

    Attributes:
        samples: The training pairs ``(X, Y)``: postures ``(N, dof)`` and ``Y = c(X)``.
        networks: Pattern -> its trained network.
        losses: Pattern -> ``{"train": [...], "held_out": [...]}``, per epoch.
        epoch_seconds: Pattern -> the seconds each of its epochs took when it was trained (on
            the clock of the solve that trained it), charged to any later solve that reuses it.
        sampling_seconds: The seconds ``c(X)`` of the samples took, charged likewise.
    """

    samples: tuple[np.ndarray, np.ndarray]
    sampling_seconds: float
    networks: dict[Pattern, InverseNetwork] = field(default_factory=dict)
    losses: dict[Pattern, dict[str, list[float]]] = field(default_factory=dict)
    epoch_seconds: dict[Pattern, list[float]] = field(default_factory=dict)


def lockstep_stamps(epoch_seconds: dict[Pattern, list[float]]) -> dict[Pattern, list[float]]:
    """Per pattern, the seconds at the end of each of its epochs when the networks train in
    lockstep (epoch ``e`` of every network that has not converged, then epoch ``e + 1``), from
    the seconds each epoch of each network took."""
    stamps: dict[Pattern, list[float]] = {pattern: [] for pattern in epoch_seconds}
    now = 0.0
    for epoch in range(max((len(t) for t in epoch_seconds.values()), default=0)):
        active = [pattern for pattern, times in epoch_seconds.items() if epoch < len(times)]
        now += sum(epoch_seconds[pattern][epoch] for pattern in active)
        for pattern in active:
            stamps[pattern].append(now)
    return stamps


class DirectInverse(Method):
    """A network trained on pairs (c(x), x) from uniform random x, asked for each target (footnote 2)."""

    Params = DirectInverseParams
    unit = "epoch"
    known_failures = {
        name: KnownFailure(
            f"excess degrees of freedom: the network answers the mean of the postures that reach each target, "
            f"which misses it (footnote 2); measured max error {error} at seed 0",
            max_error=(0.5 * error, 1.5 * error),
        )
        for name, error in [
            ("cyclic-square", 0.145),
            ("cyclic-square-cw", 0.145),
            ("shifted-square", 0.167),
            ("line-a", 0.172),
            ("line-b", 0.172),
            ("four-squares", 0.166),
            ("two-arm", 0.111),
            ("panda-pick-place", 0.577),  # the robot tasks (metres): the mean posture misses by far more
            ("ur5-square", 1.18),
        ]
    } | {
        "panda-circle": KnownFailure(
            "the tool's tilt is an inequality (Zz <= -cos 10 deg), and a network's input is a target value, "
            "not a set: direct inverse modelling cannot be asked for it",
            status="failed",
        )
    }

    reusable = True
    control = (
        "the negative control of footnote 2: averaging the postures that reach a target misses it "
        "where there are excess degrees of freedom"
    )

    def __init__(self, params: DirectInverseParams | None = None) -> None:
        super().__init__(params)
        self._models: OrderedDict[tuple, TrainedModel] = OrderedDict()

    def setup(self, task: Task) -> None:
        """Import Torch (a process's first import takes seconds)."""
        import torch  # noqa: F401

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]]:
        """A feedforward map of the targets, asked again: every performance is the first (:func:`replayed`)."""
        return replayed(task, solutions)

    def solve(self, task: Task, seed: int) -> Solution:
        clock = recording()
        plant = task.plant
        if not (np.all(np.isfinite(plant.lower)) and np.all(np.isfinite(plant.upper))):
            return Solution(
                x=[],
                status="failed",
                message="direct inverse modelling draws x uniformly within the bounds; they must be finite",
            )
        try:
            plan = queries(task)
        except Inexpressible as reason:
            return Solution(x=[], status="failed", message=str(reason))
        model, kept = self._model(task, seed)
        self.samples_, self.networks_, self.losses_ = model.samples, model.networks, model.losses
        patterns = list(dict.fromkeys(pattern for steps in plan for step in steps for pattern, _ in step))
        reused = lockstep_stamps({p: model.epoch_seconds[p] for p in patterns if p in model.networks})
        if kept:
            clock.charge(model.sampling_seconds)
        start = clock.seconds()
        clock.charge(max((times[-1] for times in reused.values()), default=0.0))
        stamps = {pattern: [start + t for t in times] for pattern, times in reused.items()}
        stamps |= self._train(task, seed, model, patterns, clock)
        history = self._history(task, patterns, stamps, clock)
        info = {
            str(list(p)): {
                "epochs": len(self.losses_[p]["train"]),
                "loss": self.losses_[p]["train"][-1],
                "held_out_loss": self.losses_[p]["held_out"][-1],
            }
            for p in patterns
        }
        return Solution(x=list(history[-1].x), history=history, info=info)

    def _model(self, task: Task, seed: int) -> tuple[TrainedModel, bool]:
        """The model of ``seed`` on ``task``'s plant, and whether it was kept from an earlier
        solve (with the same seed and bounds, and the same ``c`` on the first :data:`PROBES`
        samples) rather than made now, with its samples drawn and no networks yet."""
        plant = task.plant
        X = uniform_samples(self.params.samples, plant.lower, plant.upper, seed)
        probes = np.asarray(plant.fk(X[:PROBES]), dtype=float)
        key = (seed, plant.lower.tobytes(), plant.upper.tobytes(), probes.shape, probes.tobytes())
        kept = key in self._models
        if not kept:
            began = time.perf_counter()
            Y = np.asarray(plant.fk(X), dtype=float)
            self._models[key] = TrainedModel((X, Y), time.perf_counter() - began)
            if len(self._models) > MODELS_KEPT:
                self._models.popitem(last=False)
        self._models.move_to_end(key)
        return self._models[key], kept

    def _train(
        self, task: Task, seed: int, model: TrainedModel, patterns: list[Pattern], clock: Recording
    ) -> dict[Pattern, list[float]]:
        """Train a network into ``model`` for each of ``patterns`` it lacks, in lockstep, each
        until it converges; per pattern trained now, the seconds (on ``clock``) at the end of
        each epoch. Each epoch's own seconds go into ``model.epoch_seconds``."""
        import torch

        X, Y = model.samples
        plant = task.plant
        trainers = {}
        for pattern in patterns:
            if pattern in model.networks:
                continue
            generator = _generator(seed, pattern)
            inputs = Y[:, list(pattern)]
            model.networks[pattern] = InverseNetwork(inputs, plant.lower, plant.upper, self.params.hidden, generator)
            model.losses[pattern] = {"train": [], "held_out": []}
            model.epoch_seconds[pattern] = []
            trainers[pattern] = _Trainer(
                model.networks[pattern],
                torch.as_tensor(X),
                torch.as_tensor(inputs),
                self.params,
                generator,
                model.losses[pattern],
            )
        stamps: dict[Pattern, list[float]] = {pattern: [] for pattern in trainers}
        with _one_thread():
            for _ in range(self.params.epochs):
                active = [pattern for pattern, trainer in trainers.items() if not trainer.converged]
                if not active:
                    break
                for pattern in active:
                    began = time.perf_counter()
                    trainers[pattern].epoch()
                    model.epoch_seconds[pattern].append(time.perf_counter() - began)
                now = clock.seconds()
                for pattern in active:
                    stamps[pattern].append(now)
        return stamps

    def _history(
        self, task: Task, patterns: list[Pattern], stamps: dict[Pattern, list[float]], clock: Recording
    ) -> list[HistoryRecord]:
        """Per epoch (kept as ``clock`` wants, and the last), the networks' answers then, at the
        time the last of them was trained (for networks trained before this solve, as that
        training stamped it, charged to this solve's clock)."""
        epochs = max(len(self.networks_[p].snapshots) for p in patterns)
        history = []
        for epoch in range(1, epochs + 1):
            if not (clock.wants(epoch) or epoch == epochs):
                continue
            seconds = max((times[min(epoch, len(times)) - 1] for times in stamps.values() if times), default=0.0)
            history.append(HistoryRecord(epoch, tuple(self.answer(task, epoch)), seconds))
        return history

    def answer(self, task: Task, epoch: int | None = None) -> list[np.ndarray]:
        """Per sequence, the trained networks' postures ``(n_steps, dof)`` for ``task``'s steps
        (recall: no training; every pattern the task needs must have been trained), with their
        weights after ``epoch`` or their current ones."""
        xs = []
        for sequence, steps in zip(task.sequences, queries(task)):
            postures = []
            for step, alternatives in zip(sequence.steps, steps):
                candidates = [self.networks_[pattern].answer(y[None, :], epoch)[0] for pattern, y in alternatives]
                errors = [step.error(task.plant.fk(x)) for x in candidates] if len(candidates) > 1 else [0.0]
                postures.append(candidates[int(np.argmin(errors))])
            xs.append(np.stack(postures))
        return xs
