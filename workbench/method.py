"""The method interface: one small abstract class, ``solve(task, seed) -> Solution``.

A method is built by the registry from a name and parameter overrides
(:func:`workbench.registry.make`). ``__init__`` only stores the parameters; anything a method
learns lives in attributes ending in ``_`` so that a study can call :meth:`Method.solve` again on
a second task (generalisation, interference) or run the learned network freely. A method never
computes its own metrics: :func:`workbench.metrics.evaluate` does, the same way for all.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from workbench.task import Task


@dataclass(frozen=True)
class NoParams:
    """Parameters of a method that has none."""


@dataclass(frozen=True)
class HistoryRecord:
    """One iteration (or learning trial) of a method.

    Attributes:
        iteration: Iteration or trial number, from 1.
        error: Largest configurational error over all steps then, workspace units.
        smoothness: The smoothness metric of the trajectory then (identity weighting).
        objective: The method's own objective then (NaN if it has none).
    """

    iteration: int
    error: float
    smoothness: float
    objective: float = float("nan")


@dataclass
class Solution:
    """What a method returns.

    Attributes:
        x: Per sequence, the articulatory vectors of its steps, ``(n_steps, dof)``.
        history: Per-iteration records, in order.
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


class Method(abc.ABC):
    """A way of solving tasks. Subclass, set ``Params``, implement :meth:`solve`, register.

    Class attributes:
        name: Registry name (set by :func:`workbench.registry.register`).
        Params: A frozen dataclass of the method's parameters with defaults.
        known_failures: Task name -> reason, for tasks this method is known not to satisfy;
            the conformance suite asserts that these do fail.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    known_failures: ClassVar[Mapping[str, str]] = {}

    def __init__(self, params: Any = None) -> None:
        self.params = self.Params() if params is None else params

    @abc.abstractmethod
    def solve(self, task: Task, seed: int) -> Solution:
        """Solve every sequence of ``task``; the same ``seed`` must give the same solution."""

    def param_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (for result rows)."""
        return dataclasses.asdict(self.params)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.param_dict().items())
        return f"{type(self).__name__}({args})"
