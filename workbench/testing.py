"""The conformance checks every method must pass, shipped with the package.

In the manner of scikit-learn's ``check_estimator``: each property is one
``check_<property>(method, task_name)`` that raises ``AssertionError`` with the evidence.
``method`` is a configuration: a registered method's name (its defaults), a ``(name, params)``
pair, a :class:`~workbench.interface.method.Method` instance (its class and its parameters) or a
:class:`Configuration` (:func:`configuration` says how each is read). A plugin author checks the
configurations they ship without a clone of this repository, from the command line
(``workbench --load my_method.py check my-method --set damping=1e-3``) or from their own tests::

    from workbench.testing import parametrize_with_checks

    @parametrize_with_checks(["my-method", ("my-method", {"damping": 1e-3})])
    def test_conformance(check, method, task):
        check(method, task)

A method that is known not to satisfy a task declares a
:class:`~workbench.interface.method.KnownFailure` (status and range of ``max_error``); the checks
hold a configuration both ways to the declaration that applies to its parameters (the one
:func:`~workbench.interface.method.known_failure` picks): a known failure that starts passing
fails the check (the declaration is stale), and so does one that gets worse (another status, or
an error outside the declared range). Declarations for other parameter sets (their ``when``)
are not checked by that configuration's run.

The checks build their own instances of the configuration, each fresh (an instance given is
read for its class and parameters, never solved with), and share one seed-0 row per
configuration and task (:func:`solved`) between them: each check that compares rows runs one
more, and the others only read it.

Two rows that must be the same (a new instance, the same instance again, after a reuse, in a
batch) are compared in every result column but the measured times, each excluded with its
reason (:data:`MEASURED`); their times are held instead: a second row that costs a small
fraction of the first did not pay for work it kept from before (:func:`_same_cost`), and every
row's times must be charged by the workbench's clock (:func:`check_clock`).

The constraint functions of a task have their own check, :func:`check_function` (from
:mod:`workbench.model.functions`, where a :class:`~workbench.model.task.Task` calls it on every function of
the user's): value, Jacobian against finite differences, batched helpers and CasADi form held to
each other.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.interface.method import Method, known_failure
from workbench.interface.parameters import value_text
from workbench.interface.registry import get, make_params
from workbench.measure.metrics import BOUNDS_SLACK
from workbench.measure.solution import Solution
from workbench.model.functions import check_function as check_function  # re-exported: the functions' check
from workbench.model.standard_tasks import load_task, standard_task_names
from workbench.model.task import Task
from workbench.running.runner import Result, run, run_many
from workbench.store.columns import RESULT_COLUMNS


@dataclass(frozen=True, eq=False)
class Configuration:
    """A method class and one parameter set of it: what the checks hold.

    Two configurations are equal when they have the same class and the same parameter values
    (so a name and its defaults, given either way, are one configuration). Build one with
    :func:`configuration`.

    Attributes:
        cls: The registered method class.
        params: An instance of its ``Params``, validated.
    """

    cls: type[Method]
    params: Any

    @property
    def name(self) -> str:
        """The method's registered name."""
        return self.cls.name

    def param_dict(self) -> dict[str, Any]:
        """Every parameter, as a plain dict (what a row's ``params`` holds)."""
        return dataclasses.asdict(self.params)

    def overrides(self) -> dict[str, Any]:
        """The parameters whose values differ from the defaults, in the order of ``Params``."""
        defaults = dataclasses.asdict(self.cls.Params())
        return {key: value for key, value in self.param_dict().items() if _text(defaults.get(key)) != _text(value)}

    @property
    def label(self) -> str:
        """The method's name, with the parameters that differ from its defaults in brackets as
        ``--set`` takes them: ``pseudoinverse``, ``pseudoinverse[damping=0.001]``,
        ``sequential-network[hidden=[64,64],model_refit=both]``."""
        changed = self.overrides()
        if not changed:
            return self.name
        return f"{self.name}[{','.join(f'{key}={_value_text(value)}' for key, value in changed.items())}]"

    def make(self) -> Method:
        """A fresh instance, with a copy of the parameters."""
        return self.cls(copy.deepcopy(self.params))

    def _key(self) -> tuple[type[Method], str]:
        return self.cls, _text(self.param_dict())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Configuration) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __str__(self) -> str:
        return self.label


MethodLike = str | Method | Configuration | tuple[str, Mapping[str, Any]]
"""What the checks take as a method: see :func:`configuration`."""

Check = Callable[[MethodLike, str], None]


def configuration(method: MethodLike, params: Mapping[str, Any] | None = None) -> Configuration:
    """The configuration ``method`` names, checked before anything runs.

    - a registered method's name, with ``params`` (overrides of its defaults; a string value is
      parsed to the parameter's type, as ``--set`` values are:
      :func:`~workbench.interface.registry.make_params`), or none (its defaults);
    - a ``(name, params)`` pair, the same;
    - a :class:`~workbench.interface.method.Method` instance of a registered class: its class and a
      copy of its parameters (the checks build fresh instances of it, so what it learned is not
      read), with no ``params``;
    - a :class:`Configuration`, as it is, with no ``params``.

    An unknown name, a bad parameter or an instance of an unregistered class is a
    :class:`~workbench.errors.WorkbenchError` in one line."""
    if isinstance(method, tuple) and len(method) == 2 and isinstance(method[0], str):
        if params:
            raise WorkbenchError("give a method's parameters once: in its (name, params) pair or as params")
        method, params = method
        params = {} if params is None else params
        if not isinstance(params, Mapping):
            raise WorkbenchError(f"a (name, params) pair's params must be a mapping, got {type(params).__name__}")
    if isinstance(method, str):
        cls = get(method)
        return Configuration(cls, make_params(cls, dict(params or {})))
    if params:
        raise WorkbenchError(
            f"parameters ({', '.join(sorted(params))}) go with a method's name, not with a "
            f"{type(method).__name__} (build it with them instead)"
        )
    if isinstance(method, Configuration):
        return method
    if isinstance(method, Method):
        cls = type(method)
        if not cls.name:
            raise WorkbenchError(f"{cls.__qualname__} is not registered: register it (@register) to check it")
        return Configuration(cls, copy.deepcopy(method.params))
    kind = type(method).__name__
    raise WorkbenchError(f"a method to check is a name, a (name, params) pair or a Method instance, got a {kind}")


def _text(value: Any) -> str:
    """A parameter value (or dict of them) as text to compare: JSON, keys sorted."""
    return json.dumps(value, sort_keys=True, default=repr)


def _value_text(value: Any) -> str:
    """A parameter value in a label: as ``--set`` takes it, a list or dict without spaces."""
    if isinstance(value, (list, tuple, dict)):
        try:
            return json.dumps(value, separators=(",", ":"))
        except TypeError:
            pass
    return value_text(value)


def solved(method: MethodLike, task_name: str, seed: int = 0) -> Result:
    """One run of a fresh instance of a configuration (by default a method's defaults), shared by
    the checks that only read it."""
    return _solved(configuration(method), task_name, seed)[1]


@cache
def _solved(config: Configuration, task_name: str, seed: int) -> tuple[Method, Result]:
    """:func:`solved`, with the instance that ran it."""
    method = config.make()
    return method, run(method, load_task(task_name), seed=seed)


MEASURED: dict[str, str] = {
    "wall_s": "seconds measured around solve: no two runs take the same time (held instead to the cost of the "
    "row compared, within COST_RATIO: _same_cost)",
    "seconds_to_tol": "seconds read from the history's stamps, on the clock of wall_s (held like it)",
    "setup_s": "seconds measured around setup, whose one-time costs of a process the first row there pays",
    "repeat_s": "seconds measured around the cycles repeated for drift (a study's rows; NaN in a plain run)",
    "info": "a method's info may hold timings of its own (trajopt's build_s and solve_s), so it is not compared",
}
"""The result columns two runs of one configuration and seed need not give equal, each with why:
the measured times of :data:`~workbench.store.columns.TIME_COLUMNS`. Every other result column
is compared (``shared_by`` too, but between ``solve`` and ``solve_many``:
:data:`BATCH_MEASURED`)."""

BATCH_MEASURED: dict[str, str] = {
    **MEASURED,
    "shared_by": "the rows of a batch share its time: 2 for a seed solved in a batch of two, 1 for one solved alone",
}
""":data:`MEASURED`, and what differs between a seed solved alone and in a batch."""

COST_FLOOR_S = 0.05
"""Seconds below which a row's ``wall_s`` (or ``seconds_to_tol``) is not held to another's: a
few milliseconds are the machine's noise (a garbage collection, another process)."""

COST_RATIO = 20.0
"""How much cheaper than the row it is compared with a run of the same configuration and seed
may be before the check calls it uncharged work: measured rows of the in-tree methods differ by
up to about five times (a process's first solve pays lazy costs, another process takes a core),
one that reuses what it did not charge (a model trained earlier) by a hundred times or more."""


def _same_rows(
    where: str, first: Result, second: Result, what: str, measured: Mapping[str, str] = MEASURED, cost: bool = True
) -> None:
    """Assert that two runs of one configuration and seed give the same row: every result column
    but those of ``measured`` (each with its reason) equal, the same trajectory, the same
    evaluated history (but its seconds); and with ``cost`` that the second costs what the first
    did, within what measuring allows (:func:`_same_cost`). ``where`` names the configuration
    and task in the messages."""
    a, b = first.row(), second.row()
    for key in RESULT_COLUMNS:
        if key in measured:
            continue
        same = a[key] == b[key] or (isinstance(a[key], float) and np.isnan(a[key]) and np.isnan(b[key]))
        assert same, f"{where}: {key} differs {what} ({a[key]} vs {b[key]})"
    if first.solution is not None and second.solution is not None:
        assert len(first.solution.x) == len(second.solution.x), f"{where}: the number of sequences differs {what}"
        for xa, xb in zip(first.solution.x, second.solution.x):
            np.testing.assert_array_equal(xa, xb, err_msg=f"{where}: x differs {what}")
    if first.history is not None and second.history is not None:
        for figure in (f.name for f in dataclasses.fields(first.history) if f.name != "seconds"):
            np.testing.assert_array_equal(
                getattr(first.history, figure),
                getattr(second.history, figure),
                err_msg=f"{where}: the history's {figure} differs {what}",
            )
    if cost:
        _same_cost(where, first, second, what)


def _same_cost(where: str, first: Result, second: Result, what: str) -> None:
    """Assert that the second run's ``wall_s`` and ``seconds_to_tol`` are not under a
    :data:`COST_RATIO`-th of the first's, where the first's is above :data:`COST_FLOOR_S`: a run
    of the same configuration and seed does the same work, and one that kept work from before
    (a model trained by an earlier solve, or by another instance through a class or module
    attribute) must charge its seconds to the clock (``Recording.charge``), so that its row
    says what it costs from nothing whichever row came first."""
    a, b = first.row(), second.row()
    for key in ("wall_s", "seconds_to_tol"):
        if math.isfinite(a[key]) and a[key] > COST_FLOOR_S:
            assert b[key] >= a[key] / COST_RATIO, (
                f"{where}: {key} is {b[key]:.3g} s {what}, under 1/{COST_RATIO:g} of the "
                f"first run's {a[key]:.3g} s: work kept from before is not charged to its clock (charge what a solve "
                f"reuses with Recording.charge; pay a process's one-time costs in setup)"
            )


def _charged(where: str, result: Result) -> None:
    """Assert what :func:`check_clock` says of one row; ``where`` names it in the messages."""
    row = result.row()
    if row["message"].startswith("setup: "):
        return  # setup failed: no solve ran, nothing was timed; check_meets_constraints judges it
    wall = row["wall_s"]
    assert math.isfinite(wall) and wall > 0, f"{where}: wall_s is {wall}, not a positive time"
    assert math.isfinite(row["setup_s"]) and row["setup_s"] >= 0, f"{where}: setup_s is {row['setup_s']}"
    history = result.history
    if history is not None and len(history):
        seconds = history.seconds
        bad = np.flatnonzero(~(np.isfinite(seconds) & (seconds > 0)))
        assert not bad.size, (
            f"{where}: record {bad[0]} has seconds {seconds[bad[0]]}, not stamped by the solve's clock "
            f"(workbench.recording(): clock.record or clock.seconds() read more than 0)"
        )
        back = np.flatnonzero(np.diff(seconds) < 0)
        assert not back.size, (
            f"{where}: the history's seconds go back at record {back[0] + 1} ({seconds[back[0]]:.3g} then "
            f"{seconds[back[0] + 1]:.3g})"
        )
        assert seconds[-1] <= wall, (
            f"{where}: the last record's seconds {seconds[-1]:.3g} exceed the solve's wall_s {wall:.3g}: not "
            f"stamped by the solve's clock (workbench.recording())"
        )
    to_tol = row["seconds_to_tol"]
    if not math.isnan(to_tol):
        assert 0 < to_tol <= wall, f"{where}: seconds_to_tol {to_tol:.3g} is not within the solve's {wall:.3g} s"


def check_meets_constraints(method: MethodLike, task_name: str) -> None:
    """The solution is ``satisfied`` as the workbench measures it; for a declared known failure
    that applies to the configuration's parameters
    (:func:`~workbench.interface.method.known_failure`), it has the declared status and a
    ``max_error`` within the declared range."""
    config = configuration(method)
    result = solved(config, task_name)
    row, label = result.row(), config.label
    failure = known_failure(config.cls, task_name, result.params)
    if failure is None:
        why = f" ({row['message']})" if row["message"] else ""
        assert row["status"] == "satisfied", (
            f"{label} on {task_name}: {row['status']}, max_error {row['max_error']:.3g}{why}"
        )
        return
    assert row["status"] != "satisfied", (
        f"{label} on {task_name} is declared a known failure ({failure.reason}) but satisfied it "
        f"(max_error {row['max_error']:.3g}): remove the declaration"
    )
    assert row["status"] == failure.status, (
        f"{label} on {task_name}: declared {failure.status}, got {row['status']} ({row['message']})"
    )
    if failure.status == "not_satisfied":
        lo, hi = failure.max_error
        assert lo <= row["max_error"] <= hi, (
            f"{label} on {task_name}: max_error {row['max_error']:.4g} outside the declared known "
            f"failure's range [{lo:.4g}, {hi:.4g}]"
        )


def check_within_bounds(method: MethodLike, task_name: str) -> None:
    """Every returned posture lies within the plant's articulatory bounds."""
    config = configuration(method)
    task = load_task(task_name)
    result = solved(config, task_name)
    postures = _postures(task, result.solution)
    if postures is None:
        return  # the method failed, or returned no postures of the task: check_meets_constraints judges it
    for j, x in enumerate(postures):  # a row failed for a posture out of bounds still has them
        below = np.argwhere(x < task.plant.lower - BOUNDS_SLACK)
        above = np.argwhere(x > task.plant.upper + BOUNDS_SLACK)
        where = f"{config.label} on {task_name}: sequence {j}, step and unit"
        assert not below.size, f"{where} {below[0]} below its bound"
        assert not above.size, f"{where} {above[0]} above its bound"


def _postures(task: Task, solution: Solution | None) -> list[np.ndarray] | None:
    """The postures of a solution the method did not call failed, per sequence ``(n, dof)``, or
    ``None`` where there are none of the task's shapes."""
    if not isinstance(solution, Solution) or solution.status == "failed":
        return None
    if not isinstance(solution.x, (list, tuple)) or len(solution.x) != len(task.sequences):
        return None
    try:
        postures = [np.asarray(x, dtype=float) for x in solution.x]
    except (TypeError, ValueError):
        return None
    shapes = [(len(sequence), task.plant.dof) for sequence in task.sequences]
    return postures if [x.shape for x in postures] == shapes else None


def check_deterministic(method: MethodLike, task_name: str) -> None:
    """A new instance with the same seed gives the same trajectory, history and result columns
    (but the measured ones, :data:`MEASURED`), and costs what the first did (:func:`_same_cost`:
    not under a :data:`COST_RATIO`-th of its ``wall_s``, so no work kept across instances)."""
    config = configuration(method)
    first, second = solved(config, task_name), run(config.make(), load_task(task_name), seed=0)
    _same_rows(f"{config.label} on {task_name}", first, second, "between two instances")


def check_solving_again(method: MethodLike, task_name: str) -> None:
    """The same instance solving the same task again gives the same row, its cost included
    (what it learned in the first call does not leak into the second, nor spares it uncharged
    work), and leaves its parameters unchanged."""
    config = configuration(method)
    instance, first = _solved(config, task_name, 0)
    params = instance.param_dict()
    second = run(instance, load_task(task_name), seed=0)
    _same_rows(f"{config.label} on {task_name}", first, second, "when the same instance solves again")
    assert instance.param_dict() == params, f"{config.label}: solving changed its parameters"


def check_reuse(method: MethodLike, task_name: str) -> None:
    """For a ``reusable`` method: an instance that has solved another task first (``cyclic-square``,
    or ``line-a`` for it; on the same plant as most standard tasks, on another for the rest) gives
    a fresh instance's row, times included: every result column equal but the measured times
    (:data:`MEASURED`, each with its reason; ``shared_by`` is compared, 1 for both), its
    ``wall_s`` and ``seconds_to_tol`` not under a :data:`COST_RATIO`-th of the fresh row's (what
    it reused charged to its clock with ``Recording.charge``: :func:`_same_cost`), and its row's
    times charged by the workbench's clock as :func:`check_clock` holds them."""
    config = configuration(method)
    other = "line-a" if task_name == "cyclic-square" else "cyclic-square"
    instance, _ = _solved(config, other, 0)
    again = run(instance, load_task(task_name), seed=0)
    what = f"after the instance solved {other}"
    _same_rows(f"{config.label} on {task_name}", solved(config, task_name), again, what)
    _charged(f"{config.label} on {task_name}, {what}", again)


def check_history(method: MethodLike, task_name: str) -> None:
    """The history is consistent with the solution: its last record holds the returned
    trajectory (so the workbench's last evaluated error is the row's ``max_error``), and its
    iterations run forward (its seconds are :func:`check_clock`'s)."""
    config = configuration(method)
    result = solved(config, task_name)
    row, history, solution, label = result.row(), result.history, result.solution, config.label
    if row["status"] == "failed":
        return  # no trajectory to hold the history to; check_meets_constraints judges it
    assert history is not None and len(history), f"{label} on {task_name}: no history records"
    last = solution.history[-1]
    for j, x in enumerate(solution.x):
        assert last.x[j] is not None, f"{label} on {task_name}: the last record leaves sequence {j} out"
        np.testing.assert_array_equal(
            last.x[j],
            x,
            err_msg=f"{label} on {task_name}: the last record's sequence {j} is not the returned trajectory",
        )
    assert history.error[-1] == row["max_error"], (
        f"{label} on {task_name}: last record's error {history.error[-1]} != max_error {row['max_error']}"
    )
    assert np.all(np.diff(history.iteration) >= 0), f"{label} on {task_name}: iterations go back"


def check_clock(method: MethodLike, task_name: str) -> None:
    """The row's times are charged by the workbench's clock, the one the runner opens around
    ``solve`` (:func:`workbench.recording`), on the seed-0 row the other checks share:

    - ``wall_s``, measured by the runner around ``solve``, is finite and above 0, and ``setup_s``
      finite and at least 0 (a row whose setup failed ran no solve: it is left to
      :func:`check_meets_constraints`);
    - every history record's ``seconds`` is finite and above 0, the seconds run forward (never
      decrease from one record to the next), and the last is at most ``wall_s``: what a stamp
      of that clock reads (``clock.record`` or ``clock.seconds()``, or a sum of durations
      measured on it as a per-step method's composite records are), read after the clock
      started and before the solve returned. A stamp a method wrote itself reads otherwise: 0
      or NaN (``HistoryRecord``'s default) is below, ``time.time()`` or another clock started
      before ``solve`` above;
    - ``seconds_to_tol``, where the row has one, is above 0 and at most ``wall_s``.

    What a method keeps from one solve to another without charging it (a model trained earlier)
    shows in a second row's cost, which :func:`check_deterministic`, :func:`check_solving_again`
    and :func:`check_reuse` hold to the first's; work a method does before any solve (at import,
    in ``__init__``) is seen by none."""
    config = configuration(method)
    _charged(f"{config.label} on {task_name}", solved(config, task_name))


def check_solve_many(method: MethodLike, task_name: str) -> None:
    """For a ``batched`` method: a seed solved in a batch with another (seeds 1 and 0, in that
    order) gets the numbers of its own ``solve``: every result column but the measured ones and
    ``shared_by`` (:data:`BATCH_MEASURED`, each with its reason). Its cost is not compared: a
    batch is there to cost less than its seeds alone."""
    config = configuration(method)
    alone = solved(config, task_name)
    batched = run_many(config.make(), load_task(task_name), [1, 0])[1]
    where = f"{config.label} on {task_name}"
    _same_rows(where, alone, batched, "between solve and solve_many", BATCH_MEASURED, cost=False)


CHECKS: tuple[Check, ...] = (
    check_meets_constraints,
    check_within_bounds,
    check_deterministic,
    check_solving_again,
    check_reuse,
    check_history,
    check_clock,
    check_solve_many,
)
"""Every check, run for every method on every task."""


def applicable(check: Check, method: MethodLike) -> bool:
    """Whether ``check`` applies to the method (:func:`check_solve_many` to ``batched`` ones,
    :func:`check_reuse` to ``reusable`` ones)."""
    cls = configuration(method).cls
    if check is check_solve_many:
        return cls.batched
    if check is check_reuse:
        return cls.reusable
    return True


@dataclass(frozen=True)
class CheckResult:
    """One check of one method on one task: whether it passed, and why not."""

    check: str
    task: str
    passed: bool
    detail: str = ""


def check_method(
    method: MethodLike,
    tasks: Iterable[str] | None = None,
    checks: Iterable[Check] = CHECKS,
    *,
    params: Mapping[str, Any] | None = None,
) -> list[CheckResult]:
    """Run ``checks`` for a configuration on ``tasks`` (every standard task by default); a
    failing check's result carries its message, a crashing one its exception.

    ``method`` is a method's name (``params``, if given, overrides its defaults, string values
    parsed as ``--set`` parses them), a ``(name, params)`` pair, a
    :class:`~workbench.interface.method.Method` instance or a :class:`Configuration`
    (:func:`configuration`)::

        check_method("pseudoinverse", ["line-a"], params={"damping": 1e-3})
        check_method(make("pseudoinverse", damping=1e-3), ["line-a"])  # the same checks

    A bad method, parameter or task fails here, before any check runs."""
    config = configuration(method, params)
    results = []
    tasks = standard_task_names() if tasks is None else list(tasks)
    if not tasks:
        raise WorkbenchError("no tasks to check")
    checks = list(checks)
    for task in tasks:
        load_task(task)  # a bad task fails here
    for task in tasks:
        for check in (check for check in checks if applicable(check, config)):
            try:
                check(config, task)
            except AssertionError as error:
                results.append(CheckResult(check.__name__, task, False, _first_line(str(error))))
            except Exception as error:  # a check that crashes is a failed check, with its reason
                results.append(CheckResult(check.__name__, task, False, f"{type(error).__name__}: {error}"))
            else:
                results.append(CheckResult(check.__name__, task, True))
    return results


def _first_line(text: str) -> str:
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return lines[0] if lines else "assertion failed"


def parametrize_with_checks(methods: Iterable[MethodLike], tasks: Iterable[str] | None = None) -> Any:
    """A ``pytest.mark.parametrize`` over every method x task x check, for a test ``(check,
    method, task)`` that calls ``check(method, task)``.

    ``methods`` holds names (a method's defaults), ``(name, params)`` pairs, Method instances
    or :class:`Configuration` objects (:func:`configuration`); the test's ``method`` is the
    name where one was given, else the configuration. Each id names the configuration (its
    :attr:`Configuration.label`), the task and the check:
    ``pseudoinverse-line-a-check_meets_constraints``,
    ``pseudoinverse[damping=0.001]-line-a-check_meets_constraints``."""
    import pytest

    tasks = standard_task_names() if tasks is None else list(tasks)
    cases, ids = [], []
    for given in methods:
        config = configuration(given)
        method = given if isinstance(given, str) else config
        for task in tasks:
            for check in CHECKS:
                if applicable(check, config):
                    cases.append((check, method, task))
                    ids.append(f"{config.label}-{task}-{check.__name__}")
    return pytest.mark.parametrize("check, method, task", cases, ids=ids)
