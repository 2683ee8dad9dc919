"""The forward model ``y' = c'(x)``, learned by system identification (eq. 9) and then frozen.

The model subnetwork of Figure 4 takes the articulatory units ``x`` to logistic hidden units
(0..1) and on to the target units, which are logistic with asymptotes at the ends of the target
box (the paper's "range -1..1" for the manipulators' workspace, in general the range of the
identification data widened by :data:`TARGET_MARGIN` on each side)::

    g = sigma(V_h x + c_h),    y' = lo + (hi - lo) * sigma(V_y g + c_y)

Identification ("Simulations"): random articulatory vectors uniform within the plant's bounds,
the plant's response ``y = c(x)`` as target, gradient descent with momentum on
``E_m = 1/2 |y - y'|^2`` (eq. 9), averaged over each trial's batch. After learning the model
serves only to multiply a target-space vector by its Jacobian transpose (eq. 7,
:meth:`ForwardModel.vjp`); the error it multiplies is measured on the real plant.

Every tensor carries a leading batch dimension ``B``: ``B`` independent models, one per network.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import torch

from methods.sequential_network.functional import logistic_layer
from methods.sequential_network.network import views
from methods.sequential_network.optim import Adam
from workbench.model.plants import Plant, capabilities

TARGET_MARGIN = 0.1
"""Fraction of the identification data's range added on each side to place the target units'
asymptotes."""

MODEL_WEIGHTS = ("V_h", "c_h", "V_y", "c_y")
"""The model's learned tensors."""

RMS_WINDOW = 200
"""Identification trials at the end whose errors (measured on fresh samples before each update,
so out-of-sample) give the reported RMS error."""


@dataclass(frozen=True)
class ForwardModel:
    """``B`` frozen model subnetworks ``c'``: ``(B, N, dof) -> (B, N, target_dim)``.

    Attributes:
        V_h: Hidden weights ``(B, M, dof)``.
        c_h: Hidden biases ``(B, M)``.
        V_y: Target-unit weights ``(B, K, M)``.
        c_y: Target-unit biases ``(B, K)``.
        lo: Lower asymptotes of the target units ``(B, K)``, workspace units.
        hi: Upper asymptotes ``(B, K)``.
    """

    V_h: torch.Tensor
    c_h: torch.Tensor
    V_y: torch.Tensor
    c_y: torch.Tensor
    lo: torch.Tensor
    hi: torch.Tensor

    @cached_property
    def _width(self) -> torch.Tensor:
        """``hi - lo`` (B, 1, K): the target units' range."""
        return (self.hi - self.lo)[:, None]

    @cached_property
    def _layers(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """``c_h`` (B, 1, M), ``V_h^T`` (B, dof, M), ``c_y`` (B, 1, K), ``V_y^T`` (B, M, K):
        views of the weights (identification updates them in place), shaped for
        :func:`logistic_layer`."""
        return self.c_h[:, None], self.V_h.transpose(1, 2), self.c_y[:, None], self.V_y.transpose(1, 2)

    def _forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Hidden activations ``g`` and target-unit logistic values ``sigma(V_y g + c_y)``."""
        c_h, V_h_t, c_y, V_y_t = self._layers
        g = logistic_layer(c_h, x, V_h_t)
        return g, logistic_layer(c_y, g, V_y_t)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        """``y' = c'(x)``: ``(B, N, dof) -> (B, N, K)``."""
        return torch.addcmul(self.lo[:, None], self._width, self._forward(x)[1])

    def vjp(self, x: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        """``(dy'/dx)^T v`` at ``x`` (B, N, dof) for ``v`` (B, N, K): eq. (7), read right to left.

        Activation flows forward to instantiate the Jacobian; ``v`` itself need not depend on
        ``y'`` (the paper sends ``Gamma H (y* - c(x))``, measured on the real plant).
        """
        g, z = self._forward(x)
        delta = v * self._width * z * torch.rsub(z, 1)  # torch.rsub(z, 1) = 1 - z, without Python's operator
        return torch.bmm(torch.bmm(delta, self.V_y) * g * torch.rsub(g, 1), self.V_h)

    def jvp(self, x: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
        """``(dy'/dx) delta`` at ``x`` (B, N, dof) for directions ``delta`` (B, N, dof): the
        model's directional derivative, ``(hi - lo) z (1 - z) V_y [g (1 - g) V_h delta]``
        (B, N, K); differentiable in the weights (derivative matching fits it)."""
        g, z = self._forward(x)
        inner = torch.bmm(delta, self.V_h.transpose(1, 2)) * g * torch.rsub(g, 1)
        return torch.bmm(inner, self.V_y.transpose(1, 2)) * self._width * z * torch.rsub(z, 1)

    def subset(self, rows: torch.Tensor) -> ForwardModel:
        """The models of the networks ``rows`` (indices into B), copied."""
        return ForwardModel(*(getattr(self, name)[rows] for name in (*MODEL_WEIGHTS, "lo", "hi")))

    def packed(self, flat: torch.Tensor | None = None) -> tuple[ForwardModel, torch.Tensor]:
        """The model with its weights as views of one ``(B, total)`` tensor, in
        :data:`MODEL_WEIGHTS` order, and that tensor: ``flat`` if given (its values replace the
        weights, e.g. a leaf that autograd differentiates), else a new copy of the weights."""
        weights = {name: getattr(self, name) for name in MODEL_WEIGHTS}
        if flat is None:
            flat = torch.cat([w.flatten(1) for w in weights.values()], dim=1)
        return replace(self, **views(flat, weights)), flat

    def jacobian(self, x: torch.Tensor) -> torch.Tensor:
        """``dy'/dx`` at ``x`` (B, N, dof): ``(B, N, K, dof)``."""
        g, z = self._forward(x)
        outer = (self._width * z * (1 - z))[..., None]  # (B, N, K, 1)
        inner = self.V_y[:, None] * (g * (1 - g))[:, :, None, :]  # (B, N, K, M)
        return outer * (inner @ self.V_h[:, None])

    def gradient(self, x: torch.Tensor, y: torch.Tensor) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """The gradient of eq. (9), ``E_m = 1/2 |y - y'|^2`` averaged over the N samples, with
        respect to each weight tensor, at inputs ``x`` (B, N, dof) and plant responses ``y``
        (B, N, K); and each network's mean ``|y - y'|^2`` (B,)."""
        g, z = self._forward(x)
        error = torch.addcmul(self.lo[:, None], self._width, z) - y  # y' - y
        delta = error * ((self.hi - self.lo) / x.shape[1])[:, None] * z * torch.rsub(z, 1)
        delta_h = torch.bmm(delta, self.V_y) * g * torch.rsub(g, 1)
        grads = {
            "V_h": torch.bmm(delta_h.transpose(1, 2), x),
            "c_h": delta_h.sum(1),
            "V_y": torch.bmm(delta.transpose(1, 2), g),
            "c_y": delta.sum(1),
        }
        return grads, error.pow(2).sum(-1).mean(-1)

    def distorted(self, fraction: float, generators: list[torch.Generator]) -> ForwardModel:
        """A copy with Gaussian noise of ``fraction`` of each weight tensor's power added
        ("Inaccuracies in the model": the paper used one half), per network from its generator."""
        if fraction == 0:
            return self
        noisy = {}
        for name in MODEL_WEIGHTS:
            weights = getattr(self, name)
            power = weights.pow(2).flatten(1).mean(1)  # (B,)
            noise = torch.stack([torch.randn(weights.shape[1:], generator=g, dtype=weights.dtype) for g in generators])
            scale = torch.sqrt(fraction * power).reshape(-1, *[1] * (weights.ndim - 1))
            noisy[name] = weights + scale * noise
        return replace(self, **noisy)


@dataclass(frozen=True)
class Identification:
    """A learned model and how well it learned.

    Attributes:
        model: The frozen model.
        rms_error: Per network (B,), the RMS of ``|y - y'|`` over the last :data:`RMS_WINDOW`
            trials' fresh samples, workspace units.
        curve: Per network, the RMS error of each block of 100 trials (B, blocks).
        evaluations: Plant evaluations each network's identification made (B,).
    """

    model: ForwardModel
    rms_error: np.ndarray
    curve: np.ndarray
    evaluations: np.ndarray


def plant_fk(plant: Plant) -> Callable[[np.ndarray], np.ndarray]:
    """The plant's ``y = c(x)`` for a batch (N, dof): its declared vectorised
    ``batch_fk`` (equal to its Pinocchio ``fk`` to 1e-15, each row independent of the batch),
    or the plant's ``fk``."""
    return capabilities(plant).batch_fk or plant.fk


def sample_articulatory(plant: Plant, generator: torch.Generator, n: int, span: float = 1.0) -> torch.Tensor:
    """``n`` articulatory vectors uniform within the plant's bounds ([-1, 1] where unbounded), or
    with ``span < 1`` within that fraction of the box about its centre."""
    lower, upper = articulatory_box(plant, span)
    unit = torch.rand(n, plant.dof, generator=generator, dtype=torch.float64)
    return torch.as_tensor(lower) + torch.as_tensor(upper - lower) * unit


def articulatory_box(plant: Plant, span: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The box identification samples (dof,) each: the plant's bounds ([-1, 1] where unbounded),
    shrunk about their centre to ``span`` of their width."""
    lower = np.where(np.isfinite(plant.lower), plant.lower, -1.0)
    upper = np.where(np.isfinite(plant.upper), plant.upper, 1.0)
    if span == 1:
        return lower, upper
    centre, half = (lower + upper) / 2, span * (upper - lower) / 2
    return centre - half, centre + half


def identify(
    plant: Plant,
    generators: list[torch.Generator],
    hidden: int,
    trials: int,
    batch: int,
    rate: float,
    momentum: float,
    init_scale: float,
    optimizer: str = "momentum",
    span: float = 1.0,
) -> Identification:
    """Learn ``B = len(generators)`` forward models of ``plant`` by eq. (9), one per generator.

    Each network draws its identification data (``trials * batch`` articulatory vectors, within
    ``span`` of the box: :func:`articulatory_box`) and then its initial weights, uniform in
    ``[-init_scale, init_scale]``, from its own generator. ``optimizer``: ``momentum`` (the
    paper's steepest descent with ``momentum = 0``) or ``adam`` (rate and ``beta_1 = momentum``,
    :class:`~methods.sequential_network.optim.Adam`), a better-conditioned fit of the same
    ``E_m``.
    """
    D, K, n = plant.dof, plant.target_dim, trials * batch
    X = torch.stack([sample_articulatory(plant, g, n, span) for g in generators])  # (B, n, D)
    Y = torch.as_tensor(plant_fk(plant)(X.reshape(-1, D).numpy())).reshape(len(generators), n, K)

    def uniform(g: torch.Generator, *shape: int) -> torch.Tensor:
        return init_scale * (2 * torch.rand(shape, generator=g, dtype=torch.float64) - 1)

    low, high = Y.amin(1), Y.amax(1)
    width = torch.clamp(high - low, min=1e-9)
    model = ForwardModel(
        V_h=torch.stack([uniform(g, hidden, D) for g in generators]),
        c_h=torch.zeros(len(generators), hidden, dtype=torch.float64),
        V_y=torch.stack([uniform(g, K, hidden) for g in generators]),
        c_y=torch.zeros(len(generators), K, dtype=torch.float64),
        lo=low - TARGET_MARGIN * width,
        hi=high + TARGET_MARGIN * width,
    )
    squared = torch.empty(len(generators), trials, dtype=torch.float64)
    if optimizer == "adam":
        model, flat = model.packed()
        adam = Adam(flat, rate, momentum)
        everyone = np.ones(len(generators), dtype=bool)
        for t in range(trials):
            part = slice(t * batch, (t + 1) * batch)
            grads, squared[:, t] = model.gradient(X[:, part], Y[:, part])
            adam.step(flat, torch.cat([grads[name].flatten(1) for name in MODEL_WEIGHTS], dim=1), everyone)
    else:
        velocity = {name: torch.zeros_like(getattr(model, name)) for name in MODEL_WEIGHTS}
        for t in range(trials):
            part = slice(t * batch, (t + 1) * batch)
            grads, squared[:, t] = model.gradient(X[:, part], Y[:, part])
            for name, v in velocity.items():
                v.mul_(momentum).sub_(grads[name], alpha=rate)
                getattr(model, name).add_(v)
    blocks = (
        squared[:, : trials - trials % 100].reshape(len(generators), -1, 100) if trials >= 100 else squared[:, None]
    )
    return Identification(
        model=model,
        rms_error=squared[:, -RMS_WINDOW:].mean(1).sqrt().numpy(),
        curve=blocks.mean(-1).sqrt().numpy(),
        evaluations=np.full(len(generators), n),
    )
