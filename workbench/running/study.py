"""Studies: declarative grids of tasks x methods (with parameter sets) x seeds.

A study module in ``studies/`` defines ``STUDY = Study(...)``; :mod:`workbench.running.study_runner`
expands it into :class:`Cell` objects, one result row each, keyed by (study, task, method,
parameter hash, seed).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from workbench.errors import WorkbenchError
from workbench.interface.registry import make
from workbench.running.runner import param_hash

FIGURES = ("postures", "convergence", "comparison", "evaluations", "profiles", "accuracy")


@dataclass(frozen=True)
class MethodSpec:
    """A method with one parameter set.

    Attributes:
        method: Registered method name.
        params: Parameter overrides (the method's defaults otherwise).
        label: Name in tables and figures; by default the method name, with the overrides.
        tasks: The study's tasks this spec runs on; empty: all of them. Specs of one label with
            disjoint task sets are one column of the tables (a setting tuned per plant, say,
            compared as one variant).
    """

    method: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    tasks: tuple[str, ...] = ()

    def runs_on(self, task: str) -> bool:
        """Whether the spec runs on ``task``."""
        return not self.tasks or task in self.tasks

    @property
    def name(self) -> str:
        """The label, or ``method[key=value, ...]``."""
        if self.label:
            return self.label
        if not self.params:
            return self.method
        return f"{self.method}[{', '.join(f'{k}={v}' for k, v in sorted(self.params.items()))}]"


@dataclass(frozen=True)
class Study:
    """A grid of tasks x methods x seeds, and the figures to draw from its rows.

    Attributes:
        name: The study's name (``workbench run NAME``).
        description: One line for ``workbench list``.
        tasks: Standard task names or task-file paths.
        methods: Method specs; empty means every registered method with its defaults.
        seeds: Number of seeds, ``0 .. seeds - 1``.
        figures: Which of :data:`FIGURES` to draw.
        time_limit: Seconds one row may take before it is stopped and recorded as ``failed``.
        record_every: Keep every k-th intermediate history record (:mod:`workbench.measure.history`).
        overrides: For a study that lists no methods (so runs every registered one): parameter
            overrides by method name, each such method labelled by its name alone
            (:meth:`spec`).
        variants: For a study that lists no methods: by method name, more parameter sets of that
            method to run beside its own spec, each a :class:`MethodSpec` of that method with a
            label of its own (:meth:`specs`).
    """

    name: str
    description: str
    tasks: tuple[str, ...]
    methods: tuple[MethodSpec, ...] = ()
    seeds: int = 10
    figures: tuple[str, ...] = FIGURES
    time_limit: float = 300.0
    record_every: int = 1
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    variants: dict[str, tuple[MethodSpec, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.overrides and self.methods:
            raise WorkbenchError(
                f"study {self.name!r}: overrides are for a study that lists no methods; give them in its MethodSpecs"
            )
        self._check_variants()
        if not self.tasks:
            raise WorkbenchError(f"study {self.name!r} has no tasks")
        if self.seeds < 1:
            raise WorkbenchError(f"study {self.name!r}: seeds must be >= 1, got {self.seeds}")
        if self.record_every < 1:
            raise WorkbenchError(f"study {self.name!r}: record_every must be >= 1, got {self.record_every}")
        unknown = set(self.figures) - set(FIGURES)
        if unknown:
            raise WorkbenchError(f"study {self.name!r}: unknown figures {sorted(unknown)}; known: {FIGURES}")
        for spec in self.methods:
            strays = [task for task in spec.tasks if task not in self.tasks]
            if strays:
                raise WorkbenchError(
                    f"study {self.name!r}: {spec.name!r} runs on {strays[0]!r}, not a task of the study"
                )

    def spec(self, method: str) -> MethodSpec:
        """The spec of a registered method in a study that lists none: its defaults, or its
        :attr:`overrides` labelled by its name."""
        if method not in self.overrides:
            return MethodSpec(method)
        return MethodSpec(method, dict(self.overrides[method]), label=method)

    def specs(self, method: str) -> tuple[MethodSpec, ...]:
        """The specs of a registered method in a study that lists none: its own (:meth:`spec`),
        then its :attr:`variants`."""
        return (self.spec(method), *self.variants.get(method, ()))

    def _check_variants(self) -> None:
        """Refuse, in one line, variants in a study that lists methods, a variant that is not a
        spec of the method it is given for, and a variant label that is a method's name or another
        variant's label."""
        if self.variants and self.methods:
            raise WorkbenchError(
                f"study {self.name!r}: variants are for a study that lists no methods; give them in its MethodSpecs"
            )
        names = set(self.variants) | set(self.overrides)
        labels: set[str] = set()
        for method, specs in self.variants.items():
            strays = (
                [s for s in specs if not (isinstance(s, MethodSpec) and s.method == method)]
                if isinstance(specs, tuple)
                else [specs]
            )
            if strays:
                raise WorkbenchError(
                    f"study {self.name!r}: variants[{method!r}] must be a tuple of MethodSpecs of {method!r}, "
                    f"got {strays[0]!r}"
                )
            for spec in specs:
                if spec.name in names:
                    raise WorkbenchError(
                        f"study {self.name!r}: a variant of {method!r} is labelled {spec.name!r}, a method's name; "
                        "give it a label of its own"
                    )
                if spec.name in labels:
                    raise WorkbenchError(f"study {self.name!r}: two variants are labelled {spec.name!r}")
                labels.add(spec.name)


@dataclass(frozen=True)
class Cell:
    """One row of a study: everything a worker needs to compute it."""

    study: str
    task: str
    method: str
    params: tuple[tuple[str, Any], ...]  # the overrides, sorted (key, value) pairs
    label: str
    seed: int
    param_hash: str  # hash of the method's full parameters (defaults and overrides)
    record_every: int = 1  # history stride (not part of the row's identity)
    task_file: str = ""  # the file a task given to this run by file is loaded from; "": by ``task``

    @property
    def source(self) -> str:
        """What loads the cell's task (:func:`workbench.model.standard_tasks.load_task`): its file,
        for a task a run was given by file (``workbench run STUDY --tasks mine.toml``), whose rows
        are keyed by the task's own name; otherwise ``task`` itself."""
        return self.task_file or self.task

    @property
    def overrides(self) -> dict[str, Any]:
        """The parameter overrides as keyword arguments of ``make`` (not the full parameters:
        those are ``Method.param_dict()``)."""
        return dict(self.params)

    @property
    def key(self) -> tuple[str, str, str, str, int]:
        """(study, task, method, parameter hash, seed): the identity of a result row."""
        return (self.study, self.task, self.method, self.param_hash, self.seed)


def cells(
    study: Study,
    methods: list[MethodSpec],
    tasks: list[str],
    seeds: int,
    record_every: int | None = None,
    files: Mapping[str, str] | None = None,
) -> list[Cell]:
    """The grid, in a fixed order: task, then method, then seed. Two specs (by label) of one
    method with the same full parameters are an error: their rows would have one key. ``files``
    gives, by task name, the task file of each task of ``tasks`` that a run was given by file
    (:attr:`Cell.task_file`)."""
    files = files or {}
    hashes = [param_hash(make(spec.method, **spec.params).param_dict()) for spec in methods]
    seen: dict[tuple[str, str], str] = {}
    for spec, digest in zip(methods, hashes):
        other = seen.setdefault((spec.method, digest), spec.name)
        if other != spec.name:
            raise WorkbenchError(
                f"study {study.name!r}: {other!r} and {spec.name!r} run {spec.method!r} with the same parameters"
            )
    return [
        Cell(
            study.name,
            task,
            spec.method,
            tuple(sorted(spec.params.items())),
            spec.name,
            seed,
            digest,
            record_every or study.record_every,
            files.get(task, ""),
        )
        for task in tasks
        for spec, digest in zip(methods, hashes)
        if spec.runs_on(task)
        for seed in range(seeds)
    ]
