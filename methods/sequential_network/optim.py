"""Weight updates for ``B`` networks at once: gradient descent with momentum, or Adam.

Both act in place on the networks' weights packed in one ``(B, total)`` tensor
(:meth:`~methods.sequential_network.network.SequentialNet.pack`), with the gradient in the same
layout, and take a mask of the networks still learning; a masked-out network's weights and
optimiser state stay exactly as they were, so a batched run equals the single runs of its
networks. Every operation is elementwise, so it gives each weight the bits it would have in a
tensor of its own.
"""

from __future__ import annotations

import numpy as np
import torch


class Momentum:
    """``v <- momentum * v - rate * grad``, ``w <- w + v`` (eq. 3 with momentum)."""

    def __init__(self, weights: torch.Tensor, rate: float, momentum: float) -> None:
        self.rate = rate
        self.momentum = momentum
        self.velocity = torch.zeros_like(weights)

    def step(self, weights: torch.Tensor, grads: torch.Tensor, active: np.ndarray) -> None:
        """Update ``weights`` (B, total) in place for the networks where ``active`` (B,) is true."""
        if active.all():  # in place: the same products and difference, without new tensors
            self.velocity.mul_(self.momentum).sub_(grads * self.rate)
            weights.add_(self.velocity)
            return
        velocity = self.velocity * self.momentum - grads * self.rate
        mask = torch.from_numpy(active)[:, None]
        self.velocity = torch.where(mask, velocity, self.velocity)
        weights.copy_(torch.where(mask, weights + velocity, weights))


class Adam:
    """Adam (Kingma & Ba 2015) with ``beta_1 = momentum``, ``beta_2 = 0.999``, ``eps = 1e-8``."""

    BETA_2 = 0.999
    EPSILON = 1e-8

    def __init__(self, weights: torch.Tensor, rate: float, momentum: float) -> None:
        self.rate = rate
        self.beta_1 = momentum
        self.first = torch.zeros_like(weights)
        self.second = torch.zeros_like(weights)
        self.steps = torch.zeros(weights.shape[0], 1, dtype=torch.float64)

    def step(self, weights: torch.Tensor, grads: torch.Tensor, active: np.ndarray) -> None:
        """Update ``weights`` (B, total) in place for the networks where ``active`` (B,) is true."""
        mask = torch.from_numpy(active)[:, None]
        t = self.steps = torch.where(mask, self.steps + 1, self.steps)
        m = self.beta_1 * self.first + (1 - self.beta_1) * grads
        v = self.BETA_2 * self.second + (1 - self.BETA_2) * grads * grads
        corrected = torch.sqrt(v / (1 - self.BETA_2**t)) + self.EPSILON
        update = self.rate * (m / (1 - self.beta_1**t)) / corrected
        self.first = torch.where(mask, m, self.first)
        self.second = torch.where(mask, v, self.second)
        weights.copy_(torch.where(mask, weights - update, weights))


def make_optimizer(kind: str, weights: torch.Tensor, rate: float, momentum: float) -> Momentum | Adam:
    """The optimiser named ``kind`` (``momentum`` or ``adam``) for ``weights`` (B, total)."""
    return (Adam if kind == "adam" else Momentum)(weights, rate, momentum)
