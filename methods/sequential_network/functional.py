"""Elementwise activation functions that give the same bits whatever the batch size.

``torch.sigmoid`` evaluates some elements on a vectorised path and others on a scalar one,
depending on where they fall in the tensor, and the two differ in the last bit; a network's
numbers would then depend on how many networks share its batch. ``exp``, addition and division
are the same on both paths, so :func:`logistic_layer` built from them keeps a batched run of
``B`` networks equal, bit for bit, to ``B`` single runs.
"""

from __future__ import annotations

import torch


def logistic_layer(bias: torch.Tensor, inputs: torch.Tensor, weights_t: torch.Tensor) -> torch.Tensor:
    """A layer of logistic units, ``1 / (1 + e^-s)`` (asymptotes 0 and 1) of the net input
    ``s = bias + inputs @ weights_t``, for ``bias`` (B, 1, M), ``inputs`` (B, N, I) and
    ``weights_t`` (B, I, M): (B, N, M). ``baddbmm`` forms ``-s`` directly (``beta = alpha = -1``
    negates each of its two terms, exactly), which saves a negation."""
    minus_s = torch.baddbmm(bias, inputs, weights_t, beta=-1, alpha=-1)
    return torch.reciprocal(1 + torch.exp(minus_s))
