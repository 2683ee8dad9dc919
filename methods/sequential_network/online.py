"""The forward model learned on the learner's own experience while it learns (beyond the paper).

In the paper the model is identified once, on postures drawn at random, and then frozen. Jordan
and Rumelhart (1992, "Forward models: supervised learning with a distal teacher") go on training
it on what the controller does: the model need only be right where the controller goes. Here,
with ``model_refit`` other than ``none``:

- after every trial each network's executed postures ``x_i`` and the plant's outputs ``c(x_i)``
  (already measured for the error), and ``probes`` probes ``x_i + delta`` with ``delta`` Gaussian
  of ``probe_scale`` per unit (clipped to the bounds; one plant evaluation each), join a replay
  buffer of the newest ``replay_size`` postures and probe pairs (:class:`Experience`);
- every ``refit_every`` trials the model takes ``refit_steps`` Adam steps on the whole buffer
  (:meth:`OnlineModel.refit`), on the loss ``model_refit`` names:

  ``values``: eq. (9) on the buffer, ``E_v = 1/2 mean |c'(x) - c(x)|^2`` over the postures and
  the probes;

  ``derivatives`` (derivative matching, after Czarnecki et al. 2017, "Sobolev training for
  neural networks"): ``E_d = 1/2 mean |(c'(x + delta) - c'(x)) - (c(x + delta) - c(x))|^2 /
  |delta|^2`` over the probe pairs: the model's difference quotient along each probe against the
  plant's, which for small ``delta`` is ``J'(x) u`` against ``J(x) u`` (``u = delta / |delta|``)
  and is unbiased at any ``delta`` (a one-sided quotient of the plant against the model's
  derivative would fit secants: 35% off the UR5's Jacobian at ``probe_scale`` 0.05). The learner
  sends its error back through ``J'^T`` (eq. 7), so the Jacobian decides how it descends; the
  model's values still feed the state units in recall (``recall_feedback = "target"``) and on
  don't-cares;

  ``both``: ``E_v + E_d``, unweighted (``E_v`` in workspace units squared, ``E_d`` in workspace
  units squared per articulatory unit squared: on these arms of the same order).

Every random number comes from the network's own :attr:`~model_check.Stream.PROBES` stream,
drawn only while it learns, and every operation treats each network alike, so a batched run
equals its networks run one by one, to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from methods.sequential_network.forward_model import ForwardModel, plant_fk
from methods.sequential_network.model_check import Stream, stream
from methods.sequential_network.optim import Adam
from methods.sequential_network.params import SequentialNetworkParams
from workbench.model.plants import Plant

REFIT_MOMENTUM = 0.9
"""Adam's ``beta_1`` for the refits."""


@dataclass
class Ring:
    """A ring buffer of the newest ``size`` rows per network, each row a few tensors' entries.

    Attributes:
        columns: Per column, the stored values (B, size, width).
        filled: Which slots hold a row (B, size), as 0.0 / 1.0.
        position: Each network's next slot to write (B,), counting from the first write.
    """

    columns: list[torch.Tensor]
    filled: torch.Tensor
    position: np.ndarray

    @classmethod
    def empty(cls, networks: int, size: int, widths: tuple[int, ...]) -> Ring:
        """An empty buffer of ``size`` rows of columns ``widths`` per network."""
        return cls(
            [torch.zeros(networks, size, w, dtype=torch.float64) for w in widths],
            torch.zeros(networks, size, dtype=torch.float64),
            np.zeros(networks, dtype=np.int64),
        )

    def push(self, rows: np.ndarray, values: list[torch.Tensor]) -> None:
        """Write ``values`` (per column (len(rows), m, width)) for the networks ``rows``, the
        newest ``size`` of them if ``m`` is more."""
        size, m = self.filled.shape[1], values[0].shape[1]
        if m > size:
            values, m = [v[:, -size:] for v in values], size
        slots = torch.from_numpy((self.position[rows, None] + np.arange(m)) % size)
        networks = torch.from_numpy(rows)[:, None]
        for column, v in zip(self.columns, values):
            column[networks, slots] = v
        self.filled[networks, slots] = 1.0
        self.position[rows] += m


class OnlineModel:
    """``B`` forward models refitted on their networks' experience (the module's procedure).

    Attributes:
        model: The models, their weights views of :attr:`flat`, updated in place (the learner's
            ``Learned.model`` is this object).
        evaluations: Plant evaluations the probes made, per network (B,).
        refits: Refits each network took (B,).
    """

    def __init__(self, model: ForwardModel, plant: Plant, params: SequentialNetworkParams, seeds: list[int]) -> None:
        self.model, self.flat = model.packed()
        self._adam = Adam(self.flat, params.refit_rate, REFIT_MOMENTUM)
        self._plant = plant
        self._params = params
        self._generators = [stream(seed, Stream.PROBES) for seed in seeds]
        self._lower, self._upper = torch.tensor(plant.lower), torch.tensor(plant.upper)  # copies; may be infinite
        B, D, K = len(seeds), plant.dof, plant.target_dim
        self._values = Ring.empty(B, params.replay_size, (D, K))  # x, c(x)
        self._pairs = Ring.empty(B, params.replay_size, (D, D, K))  # x, delta, c(x + delta) - c(x)
        self.evaluations = np.zeros(B, dtype=np.int64)
        self.refits = np.zeros(B, dtype=np.int64)

    @property
    def fits_values(self) -> bool:
        """Whether the loss has the value term ``E_v``."""
        return self._params.model_refit in ("values", "both")

    @property
    def fits_derivatives(self) -> bool:
        """Whether the loss has the derivative term ``E_d``."""
        return self._params.model_refit in ("derivatives", "both")

    def observe(self, x: torch.Tensor, y: np.ndarray, active: np.ndarray) -> None:
        """A trial's executed postures ``x`` (B, n, dof) and the plant's outputs ``y`` (B, n, K)
        for them, with their probes, into the buffers of the networks ``active`` (B,)."""
        rows = np.flatnonzero(active)
        if not len(rows):
            return
        x, y = x[rows].detach(), torch.as_tensor(y[rows])
        probes, (n, D) = self._params.probes, x.shape[1:]
        if self.fits_values:
            self._values.push(rows, [x, y])
        if not probes:
            return
        noise = torch.stack(
            [torch.randn(n * probes, D, generator=self._generators[b], dtype=torch.float64) for b in rows]
        )
        base = x.repeat_interleave(probes, dim=1)  # each posture's probes together
        probed = torch.clamp(base + self._params.probe_scale * noise, self._lower, self._upper)
        y_probed = torch.as_tensor(plant_fk(self._plant)(probed.reshape(-1, D).numpy())).reshape(
            probed.shape[:2] + (-1,)
        )
        self.evaluations[rows] += n * probes
        if self.fits_values:
            self._values.push(rows, [probed, y_probed])
        if self.fits_derivatives:
            self._pairs.push(rows, [base, probed - base, y_probed - y.repeat_interleave(probes, dim=1)])

    def refit(self, active: np.ndarray) -> None:
        """:attr:`~SequentialNetworkParams.refit_steps` Adam steps of the networks ``active``
        (B,) on their buffers' loss. Only those networks' models and buffers are computed (every
        operation treats each network alike, so their numbers are those of the whole batch);
        the others' weights and Adam state stay as they were."""
        rows = np.flatnonzero(active)
        if not len(rows):
            return
        subset = None if len(rows) == len(active) else torch.from_numpy(rows)
        base = self.model if subset is None else self.model.subset(subset)
        buffers = self._buffers(subset)
        gradient = torch.zeros_like(self.flat)
        for _ in range(self._params.refit_steps):
            leaf = (self.flat if subset is None else self.flat[subset]).detach().clone().requires_grad_(True)
            model, _ = base.packed(leaf)
            (part,) = torch.autograd.grad(self._loss(model, *buffers).sum(), leaf)
            if subset is None:
                gradient = part
            else:
                gradient[subset] = part
            self._adam.step(self.flat, gradient, active)
        self.refits += active

    def loss(self, model: ForwardModel) -> torch.Tensor:
        """Each network's refit loss (B,) for ``model``: ``E_v``, ``E_d`` or their sum."""
        return self._loss(model, *self._buffers(None))

    def _buffers(self, subset: torch.Tensor | None) -> tuple[Ring | None, Ring | None]:
        """The value and pair buffers the loss reads (``None`` for a term it has not), of the
        networks ``subset`` (all if ``None``)."""

        def rows(ring: Ring) -> Ring:
            if subset is None:
                return ring
            return Ring([column[subset] for column in ring.columns], ring.filled[subset], ring.position[subset.numpy()])

        return (
            rows(self._values) if self.fits_values else None,
            rows(self._pairs) if self.fits_derivatives else None,
        )

    @staticmethod
    def _loss(model: ForwardModel, values: Ring | None, pairs: Ring | None) -> torch.Tensor:
        """Each network's ``E_v`` on ``values`` plus its ``E_d`` on ``pairs`` (B,), the terms
        whose buffer is given."""
        total = torch.zeros(model.V_h.shape[0], dtype=torch.float64)
        if values is not None:
            (x, y), filled = values.columns, values.filled
            squared = (model(x) - y).pow(2).sum(-1)
            total = total + 0.5 * (squared * filled).sum(1) / filled.sum(1).clamp(min=1)
        if pairs is not None:
            (x, delta, change), filled = pairs.columns, pairs.filled
            length = delta.pow(2).sum(-1, keepdim=True).sqrt().clamp(min=1e-12)
            squared = ((model(x + delta) - model(x) - change) / length).pow(2).sum(-1)
            total = total + 0.5 * (squared * filled).sum(1) / filled.sum(1).clamp(min=1)
        return total
