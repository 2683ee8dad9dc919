"""Weight updates for ``B`` networks at once: gradient descent with momentum, or Adam.

Both act on a dict of weight tensors with a leading batch dimension and take a mask of the
networks still learning; a masked-out network's weights and optimiser state stay exactly as they
were, so a batched run equals the single runs of its networks.
"""

from __future__ import annotations

import torch

from methods.sequential_network.network import Weights


class Momentum:
    """``v <- momentum * v - rate * grad``, ``w <- w + v`` (eq. 3 with momentum)."""

    def __init__(self, weights: Weights, rate: float, momentum: float) -> None:
        self.rate = rate
        self.momentum = momentum
        self.velocity = {name: torch.zeros_like(w) for name, w in weights.items()}

    def step(self, weights: Weights, grads: Weights, active: torch.Tensor) -> None:
        """Update ``weights`` in place for the networks where ``active`` (B,) is true.

        The same elementwise arithmetic on every tensor, each operation applied to all of them
        by one ``torch._foreach_*`` call (as ``torch.optim`` does)."""
        names = list(weights)
        velocity = torch._foreach_sub(torch._foreach_mul([self.velocity[k] for k in names], self.momentum),
                                      torch._foreach_mul([grads[k] for k in names], self.rate))
        moved = torch._foreach_add([weights[k] for k in names], velocity)
        every = bool(active.all())
        for name, v, w in zip(names, velocity, moved):
            if every:
                self.velocity[name], weights[name] = v, w
                continue
            mask = _expand(active, w)
            self.velocity[name] = torch.where(mask, v, self.velocity[name])
            weights[name] = torch.where(mask, w, weights[name])


class Adam:
    """Adam (Kingma & Ba 2015) with ``beta_1 = momentum``, ``beta_2 = 0.999``, ``eps = 1e-8``."""

    BETA_2 = 0.999
    EPSILON = 1e-8

    def __init__(self, weights: Weights, rate: float, momentum: float) -> None:
        self.rate = rate
        self.beta_1 = momentum
        self.first = {name: torch.zeros_like(w) for name, w in weights.items()}
        self.second = {name: torch.zeros_like(w) for name, w in weights.items()}
        self.steps = torch.zeros(next(iter(weights.values())).shape[0], dtype=torch.float64)

    def step(self, weights: Weights, grads: Weights, active: torch.Tensor) -> None:
        """Update ``weights`` in place for the networks where ``active`` (B,) is true."""
        self.steps = torch.where(active, self.steps + 1, self.steps)
        for name, w in weights.items():
            mask = _expand(active, w)
            g = grads[name]
            m = self.beta_1 * self.first[name] + (1 - self.beta_1) * g
            v = self.BETA_2 * self.second[name] + (1 - self.BETA_2) * g * g
            t = _expand(self.steps, w)
            corrected = torch.sqrt(v / (1 - self.BETA_2**t)) + self.EPSILON
            update = self.rate * (m / (1 - self.beta_1**t)) / corrected
            self.first[name] = torch.where(mask, m, self.first[name])
            self.second[name] = torch.where(mask, v, self.second[name])
            weights[name] = torch.where(mask, w - update, w)


def _expand(per_network: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """A (B,) tensor shaped to broadcast against ``like`` (B, ...)."""
    return per_network.reshape(-1, *[1] * (like.ndim - 1))


def make_optimizer(kind: str, weights: Weights, rate: float, momentum: float) -> Momentum | Adam:
    """The optimiser named ``kind`` (``momentum`` or ``adam``)."""
    return (Adam if kind == "adam" else Momentum)(weights, rate, momentum)
