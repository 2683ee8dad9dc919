"""Running one method on one task: timing, exceptions, metrics, the result row.

:func:`run` is the single place where a method's :meth:`~workbench.interface.method.Method.solve` is called
for a result: it times the call, turns an exception into a ``failed`` result carrying the message,
and has the workbench compute the metrics. Studies call it once per grid cell.
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.interface.method import Method, known_failure
from workbench.interface.registry import make
from workbench.measure.history import recording_of_solve
from workbench.measure.metrics import BREACH, REPEATS, EvaluatedHistory, Metrics, failed_metrics, judge
from workbench.measure.solution import Solution
from workbench.model.standard_tasks import load_task
from workbench.model.task import Task
from workbench.store.columns import RESULT_COLUMNS
from workbench.store.provenance import code_identity

INFO_LIMIT = 64 * 1024
"""The most characters of a row's ``info`` (:func:`info_json`)."""


MAX_SEED = 2**32 - 1
"""The largest seed: a seed is an integer from 0 to 2^32 - 1 (what every random generator the
methods use takes: NumPy's, Torch's, and 32-bit seeding alike)."""


def check_seed(seed: object, name: str = "seed") -> int:
    """``seed`` if it is an integer from 0 to :data:`MAX_SEED`; otherwise :class:`WorkbenchError`
    naming it as ``name`` (``--seed`` on the command line)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed <= MAX_SEED:
        raise WorkbenchError(f"{name} must be an integer from 0 to {MAX_SEED}, got {seed!r}")
    return int(seed)


def param_hash(params: dict[str, Any]) -> str:
    """A short stable hash of a method's parameters (the key of a parameter set)."""
    text = json.dumps(params, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def info_json(info: Any) -> str:
    """A solution's ``info`` as the text of its row's ``info`` column: JSON, keys sorted, compact.

    It never fails, whatever a method put there: what JSON encodes is kept, but NaN and infinities
    become ``null`` and keys become text; NumPy scalars and arrays become Python numbers and lists;
    any other value (a set, an object) becomes its ``repr`` string. Above :data:`INFO_LIMIT`
    characters (64 KiB), or nested too deeply to encode, it is ``{"keys": [...], "truncated":
    true}`` instead: the top-level keys it had (as many as fit)."""
    try:
        text = _dumps(_jsonable(info))
    except RecursionError:
        return _truncated(info)
    return text if len(text) <= INFO_LIMIT else _truncated(info)


def _dumps(value: Any) -> str:
    """JSON-native ``value`` as strict, ASCII JSON text, keys sorted, compact separators."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _jsonable(value: Any, within: frozenset[int] = frozenset()) -> Any:
    """``value`` as JSON-native values, by the rule of :func:`info_json`; ``within`` holds the ids
    of the containers it is inside, so that a container holding itself becomes its ``repr``."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist(), within)
    if isinstance(value, (dict, list, tuple)) and id(value) not in within:
        inside = within | {id(value)}
        if isinstance(value, dict):
            return {_key(key): _jsonable(item, inside) for key, item in value.items()}
        return [_jsonable(item, inside) for item in value]
    return _repr(value)


def _key(key: Any) -> str:
    """A dict key as JSON's text: a string as it is, any other key the text of its value."""
    return key if isinstance(key, str) else str(_jsonable(key))


def _repr(value: Any) -> str:
    """``repr(value)``, or what it is when its ``repr`` raises."""
    try:
        return repr(value)
    except Exception:  # a method's object must not fail its row
        return f"<a {type(value).__name__} whose repr raised>"


def _truncated(info: Any) -> str:
    """The ``info`` of a row whose info is too big: its top-level keys, halved until they fit."""
    keys = sorted(_key(key) for key in info) if isinstance(info, dict) else []
    while len(text := _dumps({"keys": keys, "truncated": True})) > INFO_LIMIT:
        keys = keys[: len(keys) // 2]
    return text


@dataclass
class Result:
    """One (task, method, parameter set, seed) run: identifiers, metrics, time, solution.

    Attributes:
        wall_s: Seconds in ``solve`` (a batch's seconds shared equally by its seeds).
        shared_by: How many rows share ``wall_s`` and ``setup_s`` equally (the seeds of one
            batch of a ``batched`` method; 1 for a row timed alone).
        known_failure: The method's declared :class:`~workbench.interface.method.KnownFailure` on this
            task for its parameters (``"<status>: <reason>"``), or ``""`` where none applies.
        setup_s: Seconds in the method's one-time :meth:`~workbench.interface.method.Method.setup`
            before it (near zero once a process has paid it).
        repeat_s: Seconds in :meth:`~workbench.interface.method.Method.repeat` after it, the cycles
            performed again for ``drift`` (shared like ``wall_s``); NaN where ``drift`` was not asked
            for (:func:`run`) or the task has no cyclic sequence.
        history: The solution's history as the workbench evaluated it (``None`` if there is no
            usable one).
        unit: What one history record counts (the method's ``unit``).
        method_version: The method's :attr:`~workbench.interface.method.Method.version` (``""``
            for a row no method computed: a study's store then stamps the run's).

    The row also names the code that computed it (``code``: the package version and git commit,
    :func:`workbench.store.provenance.code_identity`) and leaves ``task_hash`` empty: a study's
    store stamps the hash of the task's content as the run read it (:mod:`workbench.store.inputs`).
    """

    task: str
    method: str
    params: dict[str, Any]
    seed: int
    metrics: Metrics
    wall_s: float
    solution: Solution | None
    study: str = ""
    label: str = ""
    setup_s: float = 0.0
    history: EvaluatedHistory | None = None
    unit: str = "iteration"
    shared_by: int = 1
    known_failure: str = ""
    repeat_s: float = float("nan")
    method_version: str = ""

    def row(self) -> dict[str, Any]:
        """The result row, with the columns of :data:`RESULT_COLUMNS` in order."""
        values = asdict(self.metrics)
        values.update(
            study=self.study,
            task=self.task,
            method=self.method,
            label=self.label or self.method,
            seed=self.seed,
            param_hash=param_hash(self.params),
            wall_s=self.wall_s,
            setup_s=self.setup_s,
            repeat_s=self.repeat_s,
            unit=self.unit,
            shared_by=self.shared_by,
            known_failure=self.known_failure,
            info="" if self.solution is None else info_json(self.solution.info),
            params=json.dumps(self.params, sort_keys=True, default=str),
            task_hash="",
            method_version=self.method_version,
            code=code_identity(),
        )
        return {column: values[column] for column in RESULT_COLUMNS}


def declared_failure(method: Method, task_name: str, params: dict[str, Any] | None = None) -> str:
    """The method's declared known failure on ``task_name`` for its parameters (``params``, its
    own if not given: :func:`~workbench.interface.method.known_failure`) as
    ``"<status>: <reason>"``, or ``""``."""
    failure = known_failure(method, task_name, params)
    return "" if failure is None else f"{failure.status}: {failure.reason}"


def describe_exception(error: Exception) -> str:
    """An exception as a row's message: its type, text and where it was raised."""
    last = traceback.extract_tb(error.__traceback__)[-1]
    return f"{type(error).__name__}: {error} at {last.filename.rsplit('/', 1)[-1]}:{last.lineno}"


def _setup(method: Method, task: Task) -> tuple[float, str]:
    """Run the method's one-time setup; its seconds, and the failure message if it raised."""
    start = time.perf_counter()
    try:
        method.setup(task)
    except Exception as error:  # a failing method becomes a failed row, never a crash
        return time.perf_counter() - start, describe_exception(error)
    return time.perf_counter() - start, ""


def run(
    method: Method,
    task: Task,
    seed: int,
    study: str = "",
    label: str = "",
    record_every: int = 1,
    solving: Callable[[], None] | None = None,
    drift: bool = False,
) -> Result:
    """Solve ``task`` with ``method`` and ``seed``; never raises for a method's own failure.

    The method's :meth:`~workbench.interface.method.Method.setup` runs first, timed apart (``setup_s``);
    ``wall_s`` is the time of ``solve`` alone, on the clock its history records are stamped with
    (:mod:`workbench.measure.history`, keeping the intermediate records whose iteration is a multiple of
    ``record_every``). ``study`` and ``label`` (the method's name in tables, e.g. with its
    parameter set) only mark the row; ``solving`` is called between setup and solve (a worker
    starts the row's time limit then). With ``drift`` the method then performs each cyclic
    sequence again (:meth:`~workbench.interface.method.Method.repeat`, off the solve's clock, timed as
    ``repeat_s``) for the ``drift`` column, as a study's rows do; without it ``drift`` is NaN. A seed
    outside 0 .. :data:`MAX_SEED` is a :class:`~workbench.errors.WorkbenchError` (:func:`check_seed`),
    before anything runs."""
    return _solved(method, task, [seed], study, label, record_every, solving, batch=False, drift=drift)[0]


def solve(task: Task | str | Path, method: Method | str, seed: int = 0, drift: bool = False, **params: Any) -> Result:
    """One call: solve ``task`` with ``method`` and ``seed``, the row :func:`run` gives.

    ``task`` is a :class:`~workbench.model.task.Task`, a standard or robot task's name, or a task file's
    path (:func:`~workbench.model.standard_tasks.load_task`); ``method`` is a registered method's name,
    built with the parameter overrides ``params`` (:func:`~workbench.interface.registry.make`), or a
    :class:`~workbench.interface.method.Method` instance, which takes no overrides. The result is what
    ``run(make(method, **params), task, seed)`` returns; like :func:`run` it never raises for a
    method's own failure (the row says ``failed``), only for a bad task, method, parameter or
    seed (a :class:`~workbench.errors.WorkbenchError`). ``drift`` measures the ``drift`` column too
    (:func:`run`)."""
    if isinstance(method, Method):
        if params:
            raise WorkbenchError(
                f"solve: parameters ({', '.join(sorted(params))}) go with a method's name, "
                f"not with a Method instance (build it with them instead)"
            )
        instance = method
    elif isinstance(method, str):
        instance = make(method, **params)
    else:
        raise WorkbenchError(f"solve: method must be a method's name or a Method, got {type(method).__name__}")
    if not isinstance(task, Task):
        if not isinstance(task, (str, Path)):
            kind = type(task).__name__
            raise WorkbenchError(f"solve: task must be a Task, a task's name or a task file's path, got {kind}")
        task = load_task(task)
    return run(instance, task, seed, drift=drift)


def run_many(
    method: Method,
    task: Task,
    seeds: list[int],
    study: str = "",
    label: str = "",
    record_every: int = 1,
    solving: Callable[[], None] | None = None,
    drift: bool = False,
) -> list[Result]:
    """:func:`run` for several seeds: for a ``batched`` method through its
    :meth:`~workbench.interface.method.Method.solve_many`, one computation giving each seed the numbers of
    its own ``solve``, whose rows share the batch's time (``wall_s``, ``setup_s``, the history's
    seconds) equally, and an exception fails every row; for any other method seed by seed."""
    if not method.batched:
        return [
            run(method, task, seed, study, label, record_every, solving if k == 0 else None, drift)
            for k, seed in enumerate(seeds)
        ]
    return _solved(method, task, list(seeds), study, label, record_every, solving, batch=True, drift=drift)


def _solved(
    method: Method,
    task: Task,
    seeds: list[int],
    study: str,
    label: str,
    record_every: int,
    solving: Callable[[], None] | None,
    batch: bool,
    drift: bool,
) -> list[Result]:
    """Set up, then solve ``seeds`` (with ``solve_many`` if ``batch``, else the one seed with
    ``solve``) on one clock, repeat the cycles if ``drift`` (:func:`_repeated`), and judge each
    solution (:func:`_judged`)."""

    def result(
        seed: int,
        metrics: Metrics,
        wall: float,
        solution: Solution | None = None,
        history: EvaluatedHistory | None = None,
        repeat_s: float = float("nan"),
    ) -> Result:
        return Result(
            task.name,
            method.name,
            dict(params),
            seed,
            metrics,
            wall,
            solution,
            study,
            label,
            setup_s / len(seeds),
            history,
            method.unit,
            len(seeds),
            failure,
            repeat_s,
            str(method.version),
        )

    for seed in seeds:
        check_seed(seed)
    params = method.param_dict()  # once: dataclasses.asdict copies deeply (each row gets a dict of its own)
    failure = declared_failure(method, task.name, params)
    setup_s, problem = _setup(method, task)
    if problem:
        return [result(seed, failed_metrics(f"setup: {problem}"), 0.0) for seed in seeds]
    if solving is not None:
        solving()
    with recording_of_solve(record_every) as clock:
        try:
            solutions = method.solve_many(task, seeds) if batch else [method.solve(task, seeds[0])]
        except Exception as error:  # a failing method becomes failed rows, never a crash
            wall = clock.seconds() / len(seeds)
            return [result(seed, failed_metrics(describe_exception(error)), wall) for seed in seeds]
        wall = clock.seconds() / len(seeds)
    if not isinstance(solutions, list) or len(solutions) != len(seeds):
        message = f"{BREACH}: solve_many returned {_kind(solutions)}, not a list of {len(seeds)} Solutions"
        return [result(seed, failed_metrics(message), wall) for seed in seeds]
    begin = time.perf_counter()
    repeated, notes = _repeated(method, task, solutions) if drift else ([None] * len(seeds), [""] * len(seeds))
    cyclic = drift and any(s.cyclic for s in task.sequences)
    repeat_s = (time.perf_counter() - begin) / len(seeds) if cyclic else float("nan")
    results = []
    for seed, solution, again, note in zip(seeds, solutions, repeated, notes):
        metrics, history = _judged(task, solution, len(seeds), again)
        if note:
            metrics = replace(metrics, message="; ".join(filter(None, (metrics.message, note))))
        kept = solution if isinstance(solution, Solution) else None
        results.append(result(seed, metrics, wall, kept, history, repeat_s))
    return results


def _repeated(method: Method, task: Task, solutions: list) -> tuple[list, list[str]]:
    """Per solution, the method's :data:`~workbench.measure.metrics.REPEATS`-th performance of each
    cyclic sequence (:meth:`Method.repeat`, after the solve, off its clock), or ``None``; and per
    solution a note for its row's message when the repetition raised or came back malformed
    (``drift`` is then NaN; the row stands). A failed solution has no performance to repeat: its
    entry is ignored."""
    nothing, quiet = [None] * len(solutions), [""] * len(solutions)
    if not any(s.cyclic for s in task.sequences) or not all(isinstance(s, Solution) for s in solutions):
        return nothing, quiet
    ran = [s.status == "ok" for s in solutions]
    if not any(ran):
        return nothing, quiet
    try:
        repeated = method.repeat(task, solutions, REPEATS)
    except Exception as error:  # the rows stand; only their drift is missing
        note = f"repeating the cycles failed ({describe_exception(error)})"
        return nothing, [note if ok else "" for ok in ran]
    if repeated is None:
        return nothing, quiet
    expected = [(len(s), task.plant.dof) if s.cyclic else None for s in task.sequences]

    def fits(per: object) -> bool:
        if not isinstance(per, (list, tuple)) or len(per) != len(expected):
            return False
        shapes = [None if x is None else np.shape(x) for x in per]
        return shapes == expected and all(x is None or np.all(np.isfinite(x)) for x in per)

    if not (isinstance(repeated, (list, tuple)) and len(repeated) == len(solutions)):
        note = f"{BREACH}: repeat returned {_kind(repeated)}, not one entry per solution; drift not measured"
        return nothing, [note if ok else "" for ok in ran]
    bad = f"{BREACH}: repeat returned postures that do not fit the cyclic sequences; drift not measured"
    kept = [per if ok and fits(per) else None for per, ok in zip(repeated, ran)]
    return kept, [bad if ok and not fits(per) else "" for per, ok in zip(repeated, ran)]


def _kind(value: object) -> str:
    """What a method returned, for a message: ``a str``, ``a list of 3``, ``None``."""
    if value is None:
        return "None"
    if isinstance(value, (list, tuple)):
        return f"a {type(value).__name__} of {len(value)}"
    return f"a {type(value).__name__}"


def _judged(
    task: Task, solution: object, share: int, repeated: list | None = None
) -> tuple[Metrics, EvaluatedHistory | None]:
    """The metrics and evaluated history of what ``solve`` returned (:func:`judge`). Something
    that is not a :class:`Solution`, or a solution the workbench cannot evaluate (the judge
    raises), is a failed row saying so: the method's breach, never an exception (which would be
    taken for the user's error, or kill a study's worker)."""
    if not isinstance(solution, Solution):
        return failed_metrics(f"{BREACH}: solve returned {_kind(solution)}, not a Solution"), None
    try:
        return judge(task, solution, share=share, repeated=repeated)
    except Exception as error:  # what the method returned defeats the checks: still its row
        return failed_metrics(f"{BREACH}: its solution cannot be evaluated ({describe_exception(error)})"), None
