"""The sequential network of Figures 2-3: plan and state units, hidden units, articulatory units.

Per time step ``i`` of sequence ``j`` the input ``q_i = <p_j | s_i>`` (plan, state) passes
through logistic hidden units (0..1) to the articulatory units, logistic with asymptotes at the
plant's articulatory bounds (for the manipulators -1 and 1, the paper's
``x = (1 - e^-a) / (1 + e^-a)``)::

    h_i = sigma(W_h q_i + b_h),   a_i = W_x h_i + b_x,   x_i = lo + (hi - lo) sigma(a_i)

(linear ``x_i = a_i`` on a unit without finite bounds).

The state units are linear with fixed weights (:class:`StateDynamics`): per pair of target
units an oscillator with auto-connections ``mu`` and cross-connections ``xi``, ``-xi``
(eigenvalues ``mu +- i xi``, phase ``atan(xi / mu)``), driven through fixed gains ``beta`` by the
fed-back target values, started at ``<0, 1>``; optionally one first-order filter per
articulatory unit (footnote 21). The learned weights are ``W_h, b_h, W_x, b_x`` and, with learned
plans, the weights from the local to the distributed plan units (footnote 20).

Every tensor carries a leading batch dimension ``B`` of independent networks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from methods.sequential_network.functional import logistic_layer

Weights = dict[str, torch.Tensor]
"""Learned weights by name, each ``(B, ...)``."""


@dataclass(frozen=True)
class StateDynamics:
    """The fixed recurrent weights of the state units (Figure 3), shared by all networks.

    Attributes:
        mu: Auto-connection of the oscillator units.
        xi: Cross-connection (``xi`` from the second unit of a pair to the first, ``-xi`` back).
        beta: Gain of the feedback from the target units (and from the articulatory units).
        target_dim: Target units ``K``; ``ceil(K / 2)`` oscillator pairs, pair ``k`` fed by
            target units ``2k`` and ``2k + 1``.
        articulatory: Filter units fed by the articulatory units (0, or ``dof``).
        decay: Auto-connection of the filter units.
    """

    mu: float
    xi: float
    beta: float
    target_dim: int
    articulatory: int = 0
    decay: float = 0.5

    @classmethod
    def from_phase(
        cls, phase: float, radius: float, beta: float, target_dim: int, articulatory: int = 0, decay: float = 0.5
    ) -> StateDynamics:
        """Dynamics with eigenvalues ``radius * exp(+-i phase)``: ``mu = r cos``, ``xi = r sin``."""
        return cls(radius * math.cos(phase), radius * math.sin(phase), beta, target_dim, articulatory, decay)

    @property
    def pairs(self) -> int:
        """Number of oscillator pairs, ``ceil(K / 2)``."""
        return (self.target_dim + 1) // 2

    @property
    def size(self) -> int:
        """Number of state units."""
        return 2 * self.pairs + self.articulatory

    @cached_property
    def _coefficients(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Per state unit: its auto-connection, its cross-connection and the partner it comes
        from (``s'_u = auto_u s_u + cross_u s_partner(u) + ...``)."""
        S, P = self.size, 2 * self.pairs
        auto = torch.full((S,), self.decay, dtype=torch.float64)
        auto[:P] = self.mu
        cross = torch.zeros(S, dtype=torch.float64)
        cross[0:P:2], cross[1:P:2] = self.xi, -self.xi
        partner = torch.arange(S)
        partner[0:P:2], partner[1:P:2] = partner[1:P:2].clone(), partner[0:P:2].clone()
        return auto, cross, partner

    def initial(self, batch: int) -> torch.Tensor:
        """The start state ``<0, 1>`` per oscillator pair (filters at 0): ``(batch, size)``."""
        s = torch.zeros(batch, self.size, dtype=torch.float64)
        s[:, 1 : 2 * self.pairs : 2] = 1.0
        return s

    def periodic(self, targets: torch.Tensor) -> torch.Tensor:
        """The start ``s_1`` (1, S) of the state's periodic orbit when the target units feed back
        ``targets`` (n, K) over and over (no articulatory units): the fixed point of the n-step
        map, ``s_1 = (I - A^n)^-1 sum_i A^(n-i) beta y*_i``, so that driven by ``y*_1 .. y*_n`` the
        state is back at ``s_1`` after ``n`` steps. A ``ValueError`` when ``A^n`` has an
        eigenvalue 1 (``radius = 1`` with a whole number of periods per cycle: no unique orbit)."""
        S = self.size
        starts = torch.cat([torch.zeros(1, S, dtype=torch.float64), torch.eye(S, dtype=torch.float64)])
        s = starts
        for y in targets:
            s = self.step(s, y.expand(len(starts), -1), None)
        offset = s[0]  # sum_i A^(n-i) beta y*_i
        power = (s[1:] - offset).T  # A^n, column k from the start e_k
        identity = torch.eye(S, dtype=torch.float64)
        if torch.linalg.matrix_rank(identity - power, tol=1e-9) < S:
            raise ValueError(
                "the state units have no unique periodic orbit (radius 1?): start_state='periodic' needs radius < 1"
            )
        return torch.linalg.solve(identity - power, offset)[None]

    def step(self, s: torch.Tensor, targets: torch.Tensor, x: torch.Tensor | None) -> torch.Tensor:
        """The next state from state ``s`` (B, S), fed-back target values (B, K) and
        articulatory units (B, dof; unused, and may be ``None``, without articulatory feedback):
        ``mu s_1 + xi s_2 + beta y_1``, ``-xi s_1 + mu s_2 + beta y_2`` per oscillator pair,
        ``decay s + beta x`` per filter unit (elementwise, so that a network's state does not
        depend on the batch it is in)."""
        auto, cross, partner = self._coefficients
        if self.size == self.target_dim:  # no padding: every state unit is fed by a target unit
            fed = targets
        else:
            fed = torch.zeros_like(s)
            fed[:, : self.target_dim] = targets
            if self.articulatory:
                fed[:, 2 * self.pairs :] = x
        return torch.addcmul(auto * s, cross, s[:, partner]).add_(fed, alpha=self.beta)


@dataclass(frozen=True)
class OutputMap:
    """The articulatory units' squashing onto the plant's bounds, per unit:
    ``x = lo + (hi - lo) sigma(a) = centre + half tanh(a / 2)`` (the paper's
    ``(1 - e^-a) / (1 + e^-a)`` for bounds -1 and 1), or ``x = a`` on a unit without finite bounds.

    Attributes:
        centre: ``(lo + hi) / 2`` (dof,), 0 where unbounded.
        half: ``(hi - lo) / 2`` (dof,), 0 marks a linear unit.
    """

    centre: torch.Tensor
    half: torch.Tensor

    @classmethod
    def for_bounds(cls, lower: np.ndarray, upper: np.ndarray) -> OutputMap:
        """Logistic units between finite bounds, linear units elsewhere."""
        bounded = np.isfinite(lower) & np.isfinite(upper)
        lower, upper = np.where(bounded, lower, 0.0), np.where(bounded, upper, 0.0)
        return cls(torch.as_tensor((lower + upper) / 2), torch.as_tensor((upper - lower) / 2))

    @cached_property
    def bounded(self) -> bool:
        """Whether every unit is logistic."""
        return bool(torch.all(self.half > 0))

    def __call__(self, a: torch.Tensor) -> torch.Tensor:
        """``x`` from the net inputs ``a`` (..., dof)."""
        x = torch.addcmul(self.centre, self.half, torch.tanh(a * 0.5))
        return x if self.bounded else torch.where(self.half > 0, x, a)

    @cached_property
    def _half_slope(self) -> torch.Tensor:
        """``half / 2`` (dof,), the slope at ``a = 0``."""
        return self.half * 0.5

    def derivative(self, a: torch.Tensor) -> torch.Tensor:
        """``dx/da`` (..., dof), elementwise: ``half (1 - tanh^2(a / 2)) / 2``."""
        t = torch.tanh(a * 0.5)
        slope = self._half_slope * torch.rsub(t * t, 1)  # 1 - t^2
        return slope if self.bounded else torch.where(self.half > 0, slope, torch.ones_like(a))


def views(flat: torch.Tensor, like: Weights) -> Weights:
    """Views of ``flat`` (B, total) shaped as the tensors of ``like`` (B, ...), one after the
    other in its order: the layout of :meth:`SequentialNet.pack`."""
    out, start = {}, 0
    for name, w in like.items():
        size = math.prod(w.shape[1:])
        out[name] = flat[:, start : start + size].view(w.shape)
        start += size
    return out


def uniform(generator: torch.Generator, scale: float, *shape: int) -> torch.Tensor:
    """Weights uniform in ``[-scale, scale]`` from ``generator``."""
    return scale * (2 * torch.rand(shape, generator=generator, dtype=torch.float64) - 1)


@dataclass
class SequentialNet:
    """``B`` sequential networks: their learned weights and their fixed parts.

    Attributes:
        weights: ``hidden.weight`` (B, H, P + S), ``hidden.bias`` (B, H), ``output.weight``
            (B, dof, H), ``output.bias`` (B, dof); with learned plans ``plan.weight``
            (B, P, L), L local plan units.
        plans: Fixed random plan vectors (B, L, P), or ``None`` with learned plans.
        dynamics: The state units' fixed weights.
        output: The articulatory units' squashing.
    """

    weights: Weights
    plans: torch.Tensor | None
    dynamics: StateDynamics
    output: OutputMap

    @classmethod
    def initialise(
        cls,
        generators: list[torch.Generator],
        plan_units: int,
        hidden: int,
        dof: int,
        dynamics: StateDynamics,
        output: OutputMap,
        scale: float,
    ) -> SequentialNet:
        """Fresh networks: weights uniform in ``[-scale, scale]``, biases 0, per generator."""
        inputs = plan_units + dynamics.size
        weights = {
            "hidden.weight": torch.stack([uniform(g, scale, hidden, inputs) for g in generators]),
            "hidden.bias": torch.zeros(len(generators), hidden, dtype=torch.float64),
            "output.weight": torch.stack([uniform(g, scale, dof, hidden) for g in generators]),
            "output.bias": torch.zeros(len(generators), dof, dtype=torch.float64),
        }
        return cls(weights, None, dynamics, output)

    def pack(self) -> torch.Tensor:
        """The learned weights as one ``(B, total)`` tensor, every entry of :attr:`weights`
        becoming a view of it (:func:`views`), so that an optimiser updates them all at once, in
        place."""
        flat = torch.cat([w.flatten(1) for w in self.weights.values()], dim=1)
        self.weights = views(flat, self.weights)
        return flat

    @property
    def plan_units(self) -> int:
        """Number of (distributed) plan units ``P``."""
        return self.weights["hidden.weight"].shape[2] - self.dynamics.size

    @property
    def learned_plans(self) -> bool:
        """Whether plans are learned distributed codes of local plan units."""
        return "plan.weight" in self.weights

    def add_plans(self, generators: list[torch.Generator], count: int, scale: float, learned: bool) -> None:
        """Append ``count`` plan vectors (random, uniform in [-1, 1]^P) or local plan units
        (learned, their weights uniform in ``[-scale / 10, scale / 10]``), per generator."""
        P = self.plan_units
        if learned:
            new = torch.stack([uniform(g, scale / 10, P, count) for g in generators])
            old = self.weights.get("plan.weight")
            self.weights["plan.weight"] = new if old is None else torch.cat([old, new], dim=2)
        else:
            new = torch.stack([uniform(g, 1.0, count, P) for g in generators])
            self.plans = new if self.plans is None else torch.cat([self.plans, new], dim=1)

    def plan(self, index: int) -> torch.Tensor:
        """The plan vector ``p_j`` of plan ``index`` (B, P): fixed, or the distributed plan
        units ``tanh(w_j / 2)`` (logistic with asymptotes -1 and 1) of local unit ``index``."""
        if self.learned_plans:
            return torch.tanh(self.weights["plan.weight"][:, :, index] / 2)
        return self.plans[:, index]

    def plan_drive(self, plan: torch.Tensor) -> torch.Tensor:
        """The hidden units' net input from the plan and the biases, ``W_h[:, :P] p + b_h``
        (B, 1, H): constant within a sequence."""
        w = self.weights
        plan_weights = w["hidden.weight"][:, :, : self.plan_units].transpose(1, 2)
        return torch.baddbmm(w["hidden.bias"][:, None], plan[:, None], plan_weights)

    def forward(self, drive: torch.Tensor, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Hidden ``h_i`` (B, N, H), articulatory net inputs ``a_i`` and units ``x_i`` (B, N, dof)
        at states ``s_i`` (B, N, S) under the plan drive ``drive`` (:meth:`plan_drive`): the
        forward pass of ``N`` steps whose states are known."""
        w = self.weights
        P = self.plan_units
        h = logistic_layer(drive, s, w["hidden.weight"][:, :, P:].transpose(1, 2))
        a = torch.baddbmm(w["output.bias"][:, None], h, w["output.weight"].transpose(1, 2))
        return h, a, self.output(a)

    def step(self, drive: torch.Tensor, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:meth:`forward` of one step: ``h`` (B, H), ``a`` and ``x`` (B, dof) at state ``s``
        (B, S)."""
        h, a, x = self.forward(drive, s[:, None])
        return h[:, 0], a[:, 0], x[:, 0]

    def gradient(
        self,
        q: torch.Tensor,
        h: torch.Tensor,
        a: torch.Tensor,
        descent: torch.Tensor,
        plan_index: int,
        out: Weights | None = None,
    ) -> Weights:
        """``grad_w J = -sum_i (dx_i/dw)^T delta x_i`` for articulatory error vectors ``delta x_i``
        (B, N, dof), eq. (13)'s ``-dJ/dx_i``, backpropagated through the network at the stored activations of each
        step (the paper's restored activations, footnote 17), with the inputs ``q_i`` held fixed.

        Written into ``out`` (tensors shaped as :attr:`weights`, new ones if not given), and
        returned.
        """
        w = self.weights
        grads = out or {name: torch.empty_like(v) for name, v in w.items()}
        # dJ/da (B, N, dof), negated once: negation is exact, so -(u v) = (-u) v bit for bit.
        grad_a = (descent * self.output.derivative(a)).neg_()
        grad_h = torch.bmm(grad_a, w["output.weight"]) * h * torch.rsub(h, 1)  # dJ/d(hidden net input)
        torch.bmm(grad_h.transpose(1, 2), q, out=grads["hidden.weight"])
        torch.sum(grad_h, 1, out=grads["hidden.bias"])
        torch.bmm(grad_a.transpose(1, 2), h, out=grads["output.weight"])
        torch.sum(grad_a, 1, out=grads["output.bias"])
        if self.learned_plans:
            P = self.plan_units
            grad_p = torch.bmm(grad_h, w["hidden.weight"][:, :, :P]).sum(1)  # dJ/dp_j, (B, P)
            p = self.plan(plan_index)
            grads["plan.weight"].zero_()[:, :, plan_index] = grad_p * (1 - p * p) / 2
        return grads
