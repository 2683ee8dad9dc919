"""What a method returns: its postures per sequence and the trajectories it passed through.

The one type a method hands to the workbench (:meth:`workbench.interface.method.Method.solve`
returns it); the measurement below the method interface reads it, so it lives here, beside the
history records it holds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from workbench.measure.history import HistoryRecord


@dataclass
class Solution:
    """What a method returns.

    Attributes:
        x: Per sequence, the articulatory vectors of its steps, ``(n_steps, dof)``.
        history: The trajectories the method passed through (:class:`HistoryRecord`), in
            order; the last one is ``x``. The workbench evaluates them.
        status: ``ok`` when the method finished (the workbench then judges satisfaction), or
            ``failed`` when it could not produce a trajectory (solver error, diverged).
        message: Why it failed, or a remark (e.g. the solver's return status).
        info: Method-specific figures (timings of phases, solver statistics), JSON-friendly.
    """

    x: list[np.ndarray]
    history: list[HistoryRecord] = field(default_factory=list)
    status: Literal["ok", "failed"] = "ok"
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)
