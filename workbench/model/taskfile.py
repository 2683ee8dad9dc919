"""Task files: a task described in TOML (docs/tasks.md, "Task files"), refused field by field.

Example::

    name = "triangle"
    plant = "manipulator-1"
    cyclic = true
    tolerance = 0.01

    [smoothness]
    weight = 1.0

    [[sequences]]
    name = "ccw"
    targets = [[0.5, 0.0], [0.2, 0.2], [0.2, -0.2]]   # "*" is a don't-care
    # kinds = [["eq", "ge"], ...]; ranges: kinds "range" with `lower` and `upper` rows

Beyond the original design (docs/design.md, "Departures from the original design, and why"):
``buttons`` with ``assign = "closest"`` or a fixed list of endpoint indices
(the teacher's assignment); ``[[constraints]]`` on ``x`` itself (``function = "articulatory"``
with 0-based ``components``, or ``function = "linear"`` with ``matrix``; then ``targets``,
``kinds``, ``lower``, ``upper`` as for a step); ``[[criteria]]`` (``function = "norm"``,
optional ``center``, ``target``, ``gain``, ``schedule``, ``horizon``); ``gain`` (``Gamma``: a
list for its diagonal or a matrix); per-sequence ``cyclic``; ``reference_smoothness``, the
smoothness of the smoothest satisfying trajectory known for the task (reports measure every
method's smoothness as a ratio to it).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import TaskFileError, WorkbenchError
from workbench.model.constraints import ButtonConstraint, StepConstraint, TargetConstraint
from workbench.model.functions import (
    ArticulatoryFunction,
    Components,
    LinearMap,
    SquaredDistance,
)
from workbench.model.plants import Plant, load_plant
from workbench.model.task import (
    DEFAULT_TOLERANCE,
    ArticulatoryConstraint,
    Criterion,
    GainSchedule,
    Sequence,
    Smoothness,
    Task,
    check_magnitude,
)

MAX_STEPS = 100_000  # per sequence: larger files are refused rather than exhausting memory
MAX_SEQUENCES = 10_000

TOP_KEYS = {
    "name",
    "description",
    "plant",
    "cyclic",
    "tolerance",
    "gain",
    "smoothness",
    "sequences",
    "constraints",
    "criteria",
    "reference_smoothness",
}
SEQUENCE_KEYS = {"name", "targets", "buttons", "kinds", "lower", "upper", "assign", "cyclic"}
SMOOTHNESS_KEYS = {"weight", "mask", "domain", "posture", "posture_weight"}
CONSTRAINT_KEYS = {"function", "components", "matrix", "targets", "kinds", "lower", "upper"}
CRITERION_KEYS = {"function", "center", "target", "gain", "schedule", "horizon"}


def load_task_file(path: str | Path) -> Task:
    """Read a task file; a malformed one raises :class:`TaskFileError` naming the file and then
    the field (``"PATH: sequences[0].targets[1][1] must be ..."``), so that a user given several
    task files can tell which one is wrong: a file that cannot be read or parsed is named in the
    message's own words (``"task file 'PATH' does not exist"``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark, if any, is not TOML
    except FileNotFoundError:
        raise TaskFileError(f"task file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise TaskFileError(f"task file {str(path)!r} is a folder, not a file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise TaskFileError(f"task file {str(path)!r} cannot be read: {error}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise TaskFileError(f"task file {str(path)!r} is not valid TOML: {error}") from None
    except RecursionError:
        raise TaskFileError(f"task file {str(path)!r} nests arrays or tables too deeply to read") from None
    try:
        return task_from_dict(data, base_dir=path.parent)
    except TaskFileError as error:
        raise TaskFileError(f"{path}: {error}") from None


def task_from_dict(data: dict[str, Any], base_dir: Path | None = None) -> Task:
    """Build a :class:`Task` from the parsed TOML table ``data`` (a relative URDF path is read from
    ``base_dir``); a malformed one raises :class:`TaskFileError` naming the field."""
    try:
        return _build(data, base_dir)
    except TaskFileError:
        raise
    except WorkbenchError as error:  # a plant's, a kind's or the task's own check
        raise TaskFileError(str(error)) from None


def _build(data: dict[str, Any], base_dir: Path | None) -> Task:
    _keys(data, TOP_KEYS, "task")
    name = _string(_required(data, "name", "task"), "name")
    plant = load_plant(_required(data, "plant", "task"), base_dir)
    cyclic = _bool(data.get("cyclic", False), "cyclic")
    tolerance = _number(data.get("tolerance", DEFAULT_TOLERANCE), "tolerance")
    sequences = _list(_required(data, "sequences", "task"), "sequences", MAX_SEQUENCES)
    if not sequences:
        raise TaskFileError("sequences is empty: a task needs at least one sequence")
    return Task(
        name=name,
        plant=plant,
        sequences=tuple(_sequence(s, n, plant, cyclic) for n, s in enumerate(sequences)),
        tolerance=tolerance,
        smoothness=_smoothness(data.get("smoothness", {})),
        gain=_gain(data["gain"], plant.target_dim) if "gain" in data else None,
        constraints=tuple(_constraint(c, n) for n, c in enumerate(_list(data.get("constraints", []), "constraints"))),
        criteria=tuple(_criterion(c, n) for n, c in enumerate(_list(data.get("criteria", []), "criteria"))),
        description=_string(data.get("description", ""), "description"),
        reference_smoothness=(
            _number(data["reference_smoothness"], "reference_smoothness") if "reference_smoothness" in data else None
        ),
    )


def _sequence(data: Any, n: int, plant: Plant, cyclic: bool) -> Sequence:
    where = f"sequences[{n}]"
    table = _table(data, where)
    _keys(table, SEQUENCE_KEYS, where)
    name = _string(table.get("name", f"sequence-{n}"), f"{where}.name")
    cyclic = _bool(table.get("cyclic", cyclic), f"{where}.cyclic")
    if ("targets" in table) == ("buttons" in table):
        raise TaskFileError(f"{where} must have exactly one of 'targets' and 'buttons'")
    if "buttons" in table:
        return Sequence(name, _buttons(table, where, plant), cyclic)
    targets = _rows(table["targets"], f"{where}.targets", plant.target_dim)
    count = len(targets)
    kinds = _kind_rows(table.get("kinds"), f"{where}.kinds", count, plant.target_dim)
    lower = _rows(table["lower"], f"{where}.lower", plant.target_dim, count) if "lower" in table else None
    upper = _rows(table["upper"], f"{where}.upper", plant.target_dim, count) if "upper" in table else None
    steps: list[StepConstraint] = [
        TargetConstraint.build(
            targets[i],
            None if kinds is None else kinds[i],
            None if lower is None else lower[i],
            None if upper is None else upper[i],
            field=f"{where}.targets[{i}]",
        )
        for i in range(count)
    ]
    return Sequence(name, tuple(steps), cyclic)


def _buttons(table: dict, where: str, plant: Plant) -> tuple[StepConstraint, ...]:
    endpoints = plant.endpoints
    width = len(endpoints[0])
    buttons = _rows(table["buttons"], f"{where}.buttons", width, allow_free=False)
    for key in ("kinds", "lower", "upper"):
        if key in table:
            raise TaskFileError(f"{where}.{key} cannot be used with buttons")
    assign = table.get("assign", "closest")
    if assign == "closest":
        if len(endpoints) < 2:
            raise TaskFileError(f"{where}.assign = 'closest' needs a plant with two or more endpoints")
        return tuple(ButtonConstraint(np.asarray(b), endpoints, plant.target_dim) for b in buttons)
    indices = _list(assign, f"{where}.assign")
    if len(indices) != len(buttons):
        raise TaskFileError(f"{where}.assign has {len(indices)} entries for {len(buttons)} buttons")
    steps = []
    for i, (button, e) in enumerate(zip(buttons, indices)):
        if not isinstance(e, int) or isinstance(e, bool) or not 0 <= e < len(endpoints):
            raise TaskFileError(
                f"{where}.assign[{i}] must be 'closest' or an endpoint index 0..{len(endpoints) - 1}, got {e!r}"
            )
        target = np.full(plant.target_dim, np.nan)
        target[list(endpoints[e])] = button
        steps.append(TargetConstraint.build(target, field=f"{where}.buttons[{i}]"))
    return tuple(steps)


def _smoothness(data: Any) -> Smoothness:
    table = _table(data, "smoothness")
    _keys(table, SMOOTHNESS_KEYS, "smoothness")
    weight = table.get("weight", 1.0)
    return Smoothness(
        weight=_number(weight, "smoothness.weight")
        if not isinstance(weight, list)
        else _matrix_or_vector(weight, "smoothness.weight"),
        mask=_vector(table["mask"], "smoothness.mask") if "mask" in table else None,
        domain=_string(table.get("domain", "articulatory"), "smoothness.domain"),
        posture=_vector(table["posture"], "smoothness.posture", bounded=True) if "posture" in table else None,
        posture_weight=_number(table.get("posture_weight", 0.0), "smoothness.posture_weight"),
    )


def _gain(value: Any, k: int) -> np.ndarray:
    gain = _matrix_or_vector(value, "gain", bounded=True)
    return np.diag(gain) if gain.ndim == 1 else gain


def _function(table: dict, where: str, default: str | None = None) -> tuple[str, ArticulatoryFunction]:
    kind = _string(
        _required(table, "function", where) if default is None else table.get("function", default), f"{where}.function"
    )
    if kind == "articulatory":
        components = _list(_required(table, "components", where), f"{where}.components")
        if not all(isinstance(c, int) and not isinstance(c, bool) for c in components):
            raise TaskFileError(f"{where}.components must be unit indices (integers from 0)")
        return kind, Components(components)
    if kind == "linear":
        return kind, LinearMap(_matrix_or_vector(_required(table, "matrix", where), f"{where}.matrix"))
    if kind == "norm":
        center = _vector(table["center"], f"{where}.center", bounded=True) if "center" in table else None
        return kind, SquaredDistance(center)
    raise TaskFileError(f"{where}.function must be 'articulatory', 'linear' or 'norm', got {kind!r}")


def _constraint(data: Any, n: int) -> ArticulatoryConstraint:
    where = f"constraints[{n}]"
    table = _table(data, where)
    _keys(table, CONSTRAINT_KEYS, where)
    kind, function = _function(table, where)
    if kind == "norm":
        raise TaskFileError(f"{where}.function 'norm' is a criterion; use [[criteria]]")
    targets = _rows([_required(table, "targets", where)], f"{where}.targets", function.dim)[0]
    kinds = _kind_rows([table["kinds"]], f"{where}.kinds", 1, function.dim) if "kinds" in table else None
    lower = _rows([table["lower"]], f"{where}.lower", function.dim)[0] if "lower" in table else None
    upper = _rows([table["upper"]], f"{where}.upper", function.dim)[0] if "upper" in table else None
    constraint = TargetConstraint.build(
        targets, None if kinds is None else kinds[0], lower, upper, field=f"{where}.targets"
    )
    return ArticulatoryConstraint(function, constraint)


def _criterion(data: Any, n: int) -> Criterion:
    where = f"criteria[{n}]"
    table = _table(data, where)
    _keys(table, CRITERION_KEYS, where)
    _, function = _function(table, where, default="norm")
    if function.dim != 1:
        raise TaskFileError(f"{where}.function must be scalar; use 'norm'")
    schedule = GainSchedule(
        initial=_number(table.get("gain", 1.0), f"{where}.gain", bounded=True),
        kind=_string(table.get("schedule", "linear"), f"{where}.schedule"),
        horizon=_number(table.get("horizon", 100.0), f"{where}.horizon"),
    )
    return Criterion(function, _number(table.get("target", 0.0), f"{where}.target", bounded=True), schedule)


# -- scalar and array readers, each naming its field -------------------------------------------


def _required(table: dict, key: str, where: str) -> Any:
    if key not in table:
        raise TaskFileError(f"{where} is missing the required key {key!r}")
    return table[key]


def _keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise TaskFileError(f"{where} has unknown key {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")


def _table(value: Any, field: str) -> dict:
    if not isinstance(value, dict):
        raise TaskFileError(f"{field} must be a table, got {type(value).__name__}")
    return value


def _list(value: Any, field: str, limit: int = MAX_STEPS) -> list:
    if not isinstance(value, list):
        raise TaskFileError(f"{field} must be a list, got {type(value).__name__}")
    if len(value) > limit:
        raise TaskFileError(f"{field} has {len(value)} entries; at most {limit} are allowed")
    return value


def _string(value: Any, field: str) -> str:
    if not isinstance(value, str):
        raise TaskFileError(f"{field} must be a string, got {value!r}")
    return value


def _bool(value: Any, field: str) -> bool:
    if not isinstance(value, bool):
        raise TaskFileError(f"{field} must be true or false, got {value!r}")
    return value


def _number(value: Any, field: str, bounded: bool = False) -> float:
    """A finite number; if ``bounded`` (targets and gains, whose squares are summed), at most
    :data:`~workbench.model.task.MAX_MAGNITUDE` in magnitude."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskFileError(f"{field} must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond float64's range
        number = math.inf if value > 0 else -math.inf
    if not math.isfinite(number):
        overflow = " (a number beyond 1.8e308 reads as inf)" if math.isinf(number) else ""
        raise TaskFileError(f"{field} must be finite, got {number!r}{overflow}")
    if bounded:
        check_magnitude(number, field)
    return number


def _vector(value: Any, field: str, bounded: bool = False) -> np.ndarray:
    items = _list(value, field)
    return np.array([_number(v, f"{field}[{i}]", bounded) for i, v in enumerate(items)])


def _matrix_or_vector(value: Any, field: str, bounded: bool = False) -> np.ndarray:
    items = _list(value, field)
    if items and all(isinstance(row, list) for row in items):
        rows = [_vector(row, f"{field}[{i}]", bounded) for i, row in enumerate(items)]
        if len({len(r) for r in rows}) != 1:
            raise TaskFileError(f"{field} rows have different lengths")
        return np.stack(rows)
    return _vector(items, field, bounded)


def _rows(value: Any, field: str, width: int, count: int | None = None, allow_free: bool = True) -> list[np.ndarray]:
    """Rows of ``width`` numbers, ``"*"`` (a don't-care, NaN) allowed where ``allow_free``."""
    rows = _list(value, field)
    if not rows:
        raise TaskFileError(f"{field} is empty: a sequence needs at least one step")
    if count is not None and len(rows) != count:
        raise TaskFileError(f"{field} has {len(rows)} rows; expected {count}, one per step")
    out = []
    for i, row in enumerate(rows):
        entries = _list(row, f"{field}[{i}]")
        if len(entries) != width:
            raise TaskFileError(f"{field}[{i}] has {len(entries)} entries; expected {width}")
        values = []
        for j, v in enumerate(entries):
            if allow_free and v == "*":
                values.append(np.nan)
            elif isinstance(v, str):
                expected = "a number or '*'" if allow_free else "a number"
                raise TaskFileError(f"{field}[{i}][{j}] must be {expected}, got {v!r}")
            else:
                values.append(_number(v, f"{field}[{i}][{j}]", bounded=True))
        out.append(np.array(values))
    return out


def _kind_rows(value: Any, field: str, count: int, width: int) -> list[list[str]] | None:
    if value is None:
        return None
    rows = _list(value, field)
    if len(rows) != count:
        raise TaskFileError(f"{field} has {len(rows)} rows; expected {count}, one per step")
    out = []
    for i, row in enumerate(rows):
        entries = _list(row, f"{field}[{i}]")
        if len(entries) != width or not all(isinstance(k, str) for k in entries):
            raise TaskFileError(f"{field}[{i}] must be {width} kind names")
        out.append(entries)
    return out
