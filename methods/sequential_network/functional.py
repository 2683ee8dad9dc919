"""Elementwise activation functions that give the same bits whatever the batch size.

``torch.sigmoid`` evaluates some elements on a vectorised path and others on a scalar one,
depending on where they fall in the tensor, and the two differ in the last bit; a network's
numbers would then depend on how many networks share its batch. ``exp``, addition and division
are the same on both paths, so :func:`logistic_layer` built from them keeps a batched run of
``B`` networks equal, bit for bit, to ``B`` single runs.

Differentiated (the online model's refits, :mod:`~methods.sequential_network.online`), the layer
is one autograd node (:class:`_Logistic`) whose backward gives the bits Torch's autograd of the
same four operations gives, with half the full-size elementwise operations
(``tests/test_sequential_network.py`` checks them bitwise).
"""

from __future__ import annotations

from typing import Any

import torch


def _logistic(bias: torch.Tensor, inputs: torch.Tensor, weights_t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The layer's output ``r = 1 / (1 + e)`` and ``e = e^-s``."""
    e = torch.exp(torch.baddbmm(bias, inputs, weights_t, beta=-1, alpha=-1))
    return torch.reciprocal(1 + e), e


class _Logistic(torch.autograd.Function):
    """:func:`logistic_layer` as one autograd node.

    Autograd of the four operations sends back, for the incoming gradient ``g`` of ``r``,
    ``d = (-g (r r)) e`` to ``-s`` and then ``-d`` (``beta = alpha = -1``) to the bias, the inputs
    and the weights. Negation is exact and commutes with products and sums to the bit, so with
    ``p = (g (r r)) e = -d`` the gradients are ``sum p`` (over the bias's broadcast rows),
    ``p W`` and ``inputs^T p``: the same bits, without the negation of ``g`` and the three
    products by -1.
    """

    @staticmethod
    def forward(ctx: Any, bias: torch.Tensor, inputs: torch.Tensor, weights_t: torch.Tensor) -> torch.Tensor:
        r, e = _logistic(bias, inputs, weights_t)
        ctx.save_for_backward(inputs, weights_t, r, e)
        ctx.bias_shape = bias.shape
        return r

    @staticmethod
    def backward(ctx: Any, g: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        inputs, weights_t, r, e = ctx.saved_tensors
        p = g * (r * r) * e  # -dJ/d(-s)
        bias_grad, inputs_grad, weights_grad = ctx.needs_input_grad
        return (
            p.sum_to_size(ctx.bias_shape) if bias_grad else None,
            torch.bmm(p, weights_t.transpose(1, 2)) if inputs_grad else None,
            torch.bmm(inputs.transpose(1, 2), p) if weights_grad else None,
        )


def logistic_layer(bias: torch.Tensor, inputs: torch.Tensor, weights_t: torch.Tensor) -> torch.Tensor:
    """A layer of logistic units, ``1 / (1 + e^-s)`` (asymptotes 0 and 1) of the net input
    ``s = bias + inputs @ weights_t``, for ``bias`` (B, 1, M), ``inputs`` (B, N, I) and
    ``weights_t`` (B, I, M): (B, N, M). ``baddbmm`` forms ``-s`` directly (``beta = alpha = -1``
    negates each of its two terms, exactly), which saves a negation. Differentiable (through
    :class:`_Logistic`) when autograd records and an argument requires a gradient."""
    if torch.is_grad_enabled() and (bias.requires_grad or inputs.requires_grad or weights_t.requires_grad):
        return _Logistic.apply(bias, inputs, weights_t)
    return _logistic(bias, inputs, weights_t)[0]
