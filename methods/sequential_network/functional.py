"""Elementwise activation functions that give the same bits whatever the batch size.

``torch.sigmoid`` evaluates some elements on a vectorised path and others on a scalar one,
depending on where they fall in the tensor, and the two differ in the last bit; a network's
numbers would then depend on how many networks share its batch. ``exp``, addition and division
are the same on both paths, so :func:`logistic` built from them keeps a batched run of ``B``
networks equal, bit for bit, to ``B`` single runs.
"""

from __future__ import annotations

import torch


def logistic(s: torch.Tensor) -> torch.Tensor:
    """The logistic function ``1 / (1 + e^-s)`` (asymptotes 0 and 1), elementwise."""
    return torch.reciprocal(1 + torch.exp(-s))
