"""The method interface: one small abstract class, ``solve(task, seed) -> Solution``.

A method is built by the registry from a name and parameter overrides
(:func:`workbench.interface.registry.make`). ``__init__`` only stores the parameters; anything a method
learns lives in attributes ending in ``_`` so that a study can call :meth:`Method.solve` again on
a second task (generalisation, interference) or run the learned network freely. A method never
computes its own metrics: :func:`workbench.measure.metrics.evaluate` does, the same way for all.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np

from workbench.measure.solution import Solution
from workbench.model.task import Task


@dataclass(frozen=True)
class NoParams:
    """Parameters of a method that has none."""


@dataclass(frozen=True)
class KnownFailure:
    """A task a method is known not to satisfy, with what it does there instead.

    The conformance checks hold the method to it both ways: the check fails when the method
    starts satisfying the task (the declaration is stale) and when it does worse than declared
    (another status, or an error outside ``max_error``).

    Attributes:
        reason: Why, in a sentence, with the measured figures.
        status: The row's status there: ``not_satisfied`` (a trajectory that misses) or
            ``failed`` (no trajectory: the method cannot take the task).
        max_error: The range ``(lo, hi)`` the row's ``max_error`` falls in at seed 0, workspace
            units: required (finite) for ``not_satisfied``, so that a failure that grows is caught;
            unused for ``failed``.
        when: The parameter set it is declared for: it applies to a method instance whose
            parameters (:meth:`Method.param_dict`) include every item (equal values). Empty, the
            default, applies to every parameter set.
    """

    reason: str
    status: Literal["not_satisfied", "failed"] = "not_satisfied"
    max_error: tuple[float, float] | None = None
    when: Mapping[str, Any] = field(default_factory=dict, hash=False)  # a dict: hashing leaves it out

    def __post_init__(self) -> None:
        if not isinstance(self.when, Mapping):
            raise ValueError(f"a known failure's when is a mapping of parameter names to values, got {self.when!r}")
        if self.status not in ("not_satisfied", "failed"):
            raise ValueError(f"a known failure's status is not_satisfied or failed, got {self.status!r}")
        if self.status == "not_satisfied":
            if self.max_error is None:
                raise ValueError("a not_satisfied known failure needs max_error=(lo, hi), the range of its error")
            lo, hi = self.max_error
            if not 0 <= lo <= hi < float("inf"):
                raise ValueError(
                    f"a known failure's max_error must be a finite range 0 <= lo <= hi, got {self.max_error}"
                )

    def applies(self, params: Mapping[str, Any]) -> bool:
        """Whether it applies to a method with parameters ``params``: they include every item of
        :attr:`when`."""
        return all(key in params and params[key] == value for key, value in self.when.items())


class Method(abc.ABC):
    """A way of solving tasks. Subclass, set ``Params``, implement :meth:`solve`, register.

    Class attributes:
        name: Registry name (set by :func:`workbench.interface.registry.register`).
        Params: A frozen dataclass of the method's parameters with defaults.
        unit: What one record of its history counts: one of :data:`workbench.measure.history.UNITS`
            (``iteration``, ``trial``, ``epoch``).
        known_failures: Task name -> :class:`KnownFailure`, or a tuple of them declared for
            different parameter sets (their ``when``), for tasks this method is known not to
            satisfy; :func:`known_failure` picks the one that applies, and the conformance checks
            assert that the method fails as declared with its defaults.
        batched: Whether :meth:`solve_many` computes its seeds as one batch (a study then
            sends them together, and their rows share the batch's time).
        reusable: Whether one instance may solve every row of a study that has its parameters
            (a study's worker then keeps it from row to row): its results must not depend on what
            it solved before, and what it keeps to reuse (a model trained on the plant) must be
            charged to the clock of every solve that reuses it
            (:meth:`workbench.measure.history.Recording.charge`), so that its rows are those of fresh
            instances, times included. :func:`workbench.testing.check_reuse` checks it.
        control: What the method is a control for, in a sentence (``""``, the default: a method
            compared on its merits). A control is there to show an effect, not to compete (the
            paper's direct inverse modelling, footnote 2, fails where there are excess degrees of
            freedom): a study folder records it (``methods.json``), and the summary leaves it out of
            the common tasks, on which the other methods' smoothness is compared, and names it.
        version: The version of what the method computes (``"1"`` by default): bump it when a
            change alters the method's rows without a parameter changing. Each row records it,
            and a study resumed over rows of another version refuses, or recomputes them
            (:mod:`workbench.store.inputs`).
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    unit: ClassVar[str] = "iteration"
    known_failures: ClassVar[Mapping[str, KnownFailure | tuple[KnownFailure, ...]]] = {}
    batched: ClassVar[bool] = False
    reusable: ClassVar[bool] = False
    control: ClassVar[str] = ""
    version: ClassVar[str] = "1"

    def __init__(self, params: Any = None) -> None:
        self.params = self.Params() if params is None else params

    @classmethod
    def warm_up(cls) -> None:
        """Compile, or load from the machine's cache, what every process of the method needs
        whatever the task (Numba kernels): a study's parent calls it in the background as its
        workers start, so that on a new machine one process compiles while the workers go on with
        other rows, instead of each compiling at once. :meth:`setup` must still do what it needs
        (in a process of its own it is all there is); a method that compiles holds a lock across
        processes while it does, so that the others wait for the cache instead of compiling
        too. The default does nothing."""

    def setup(self, task: Task) -> None:
        """Pay the one-time costs of a process for ``task``'s kind (imports, compilation,
        symbolic builds that are cached across rows) before the clock of :meth:`solve` starts.

        The runner times it as ``setup_s``, apart from ``wall_s``; it must not change any
        result. The default does nothing."""

    @abc.abstractmethod
    def solve(self, task: Task, seed: int) -> Solution:
        """Solve every sequence of ``task``; the same ``seed`` must give the same solution."""

    def solve_many(self, task: Task, seeds: list[int]) -> list[Solution]:
        """One solution per seed, each the one :meth:`solve` gives. Override with a batched
        computation (and set ``batched = True``) when solving seeds together is cheaper."""
        return [self.solve(task, seed) for seed in seeds]

    def repeat(self, task: Task, solutions: list[Solution], cycles: int) -> list[list[np.ndarray | None]] | None:
        """How the method performs each cyclic sequence again and again, for the workbench's
        ``drift``: per solution of the last :meth:`solve` or :meth:`solve_many` on ``task`` (in
        order), per sequence, the postures (n_steps, dof) of its ``cycles``-th performance, each
        performance continuing from where the one before ended (``None`` for a sequence that is
        not cyclic). Called after the solve, off its clock.

        The default, ``None``, says the method cannot repeat (``drift`` is NaN). A per-step
        method repeats its step loop (:func:`workbench.interface.stepwise.repeated`), a recurrent
        network runs on, and a method whose answer does not depend on what it did before (a
        plan, a feedforward map) gives its solution back (:func:`replayed`)."""
        return None

    def param_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (for result rows)."""
        return dataclasses.asdict(self.params)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.param_dict().items())
        return f"{type(self).__name__}({args})"


def declared_failures(method: Method | type[Method]) -> dict[str, tuple[KnownFailure, ...]]:
    """Every task the method declares known failures on, with its declarations as a tuple (a
    single :class:`KnownFailure` becomes a tuple of one), in the order declared."""
    cls = method if isinstance(method, type) else type(method)
    return {
        task: declared if isinstance(declared, tuple) else (declared,) for task, declared in cls.known_failures.items()
    }


def known_failure(
    method: Method | type[Method], task_name: str, params: Mapping[str, Any] | None = None
) -> KnownFailure | None:
    """The method's declared known failure on ``task_name`` that applies to the parameters
    ``params`` (:meth:`KnownFailure.applies`), the one with the most ``when`` items if several do;
    ``None`` where none does. ``params`` ``None`` means the instance's own parameters, or the
    class's defaults (``Params()``) for a class. The registry refuses declarations that one
    parameter set could match equally (:func:`workbench.interface.registry.register`), so at most one is the
    most specific."""
    if params is None:
        params = dataclasses.asdict(method.Params()) if isinstance(method, type) else method.param_dict()
    matching = [failure for failure in declared_failures(method).get(task_name, ()) if failure.applies(params)]
    return max(matching, key=lambda failure: len(failure.when), default=None)


def replayed(task: Task, solutions: list[Solution]) -> list[list[np.ndarray | None]]:
    """:meth:`Method.repeat` of a method whose every performance of a sequence is its first (a
    plan replayed, a feedforward map of the targets): each cyclic sequence's postures as solved."""
    return [[x if s.cyclic else None for x, s in zip(solution.x, task.sequences)] for solution in solutions]
