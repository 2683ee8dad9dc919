"""Small validators for the arrays that cross the workbench's boundaries."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.errors import TaskError, WorkbenchError


def float_array(
    value: Any,
    field: str,
    shape: tuple[int | None, ...] | None = None,
    *,
    allow_nan: bool = False,
    allow_inf: bool = False,
    error: type[WorkbenchError] = TaskError,
) -> np.ndarray:
    """Return ``value`` as a float64 array, or raise ``error`` naming ``field``.

    Args:
        value: Anything ``numpy.asarray`` accepts.
        field: The name used in the message, for example ``"sequences[0].targets"``.
        shape: Expected shape; ``None`` entries accept any length.
        allow_nan: Whether NaN entries are allowed (they mark don't-cares).
        allow_inf: Whether infinite entries are allowed (open bounds).
        error: The error class to raise.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{field} must be numeric (and rectangular), got {value!r}") from None
    if shape is not None:
        ok = array.ndim == len(shape) and all(want is None or want == got for want, got in zip(shape, array.shape))
        if not ok:
            want_text = str(tuple("N" if s is None else s for s in shape)).replace("'", "")
            raise error(f"{field} must have shape {want_text}, got {array.shape}")
    if not allow_inf and np.isinf(array).any():
        raise error(f"{field} contains inf")
    if not allow_nan and np.isnan(array).any():
        raise error(f"{field} contains NaN")
    return array
