"""A method's parameters as a user sets them: name, type, default and description.

A method declares its parameters as the fields of its ``Params`` dataclass and documents them in
that class's docstring, one entry per field under an ``Attributes:`` header (Google style; a
docstring may have several such sections, each under a heading of its own)::

    Attributes:
        damping: Damped-least-squares factor (0: the plain pseudoinverse).
        start: First posture of each sequence: the centre of the bounds, or uniform random
            within them from the seed.

:func:`parameters` reads both; ``workbench describe METHOD`` prints them. Types and defaults are
written as ``--set KEY=VALUE`` takes them (:func:`workbench.interface.registry.make_params`): a choice as
``center | random``, ``none`` and ``true``/``false`` in lower case, lists and dicts as JSON.

:func:`number_problem` is the one range check every parameter value passes, whatever its method:
a float is finite (``nan``, ``inf`` and overflows such as ``1e400`` are refused), an integer lies
within :data:`MAX_INTEGER`, and so does every number inside a list or dict value.
:func:`check_stepwise` checks the parameters the per-step methods share.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import numbers
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

MAX_INTEGER = 10**9
"""The largest magnitude of an integer parameter. Every integer parameter counts something
(iterations, trials, units, samples, starts): a count beyond a billion is a typo or an overflow,
not a setting, and the methods' compiled loops and arrays take 64-bit sizes (the pseudoinverse
allocates one posture per iteration)."""

SECTION = re.compile(r"^(\s*)(Attributes|Args|Parameters):\s*$")
ENTRY = re.compile(r"^(\s*)(\w+)(?:\s*\([^)]*\))?:\s*(.*)$")


@dataclass(frozen=True)
class Parameter:
    """One field of a method's ``Params``, as ``workbench describe`` shows it.

    Attributes:
        name: The field's name, the ``KEY`` of ``--set KEY=VALUE``.
        type: Its type as a user writes the value, e.g. ``int``, ``center | random``.
        default: Its default value, written the same way.
        group: The heading of its docstring section ("" if none), e.g. ``Recall:``.
        doc: Its description from the docstring, one paragraph ("" if it has none).
    """

    name: str
    type: str
    default: str
    group: str
    doc: str


def parameters(params_class: type) -> list[Parameter]:
    """The fields of a ``Params`` dataclass with their types, defaults and docstring entries."""
    hints = typing.get_type_hints(params_class)
    docs = attribute_docs(params_class.__doc__ or "")
    return [
        Parameter(f.name, type_name(hints[f.name]), value_text(_default(f)), *docs.get(f.name, ("", "")))
        for f in dataclasses.fields(params_class)
    ]


def attribute_docs(docstring: str) -> dict[str, tuple[str, str]]:
    """Name -> (heading, description) of every entry under an ``Attributes:`` (or ``Args:``,
    ``Parameters:``) header of a Google-style docstring, continuation lines joined. The heading
    is the paragraph just before the header if it ends with a colon (``Forward model (eq. 9):``),
    else "". A section ends at a line indented less than its entries (a heading, the summary)."""
    entries: dict[str, tuple[str, list[str]]] = {}
    inside, indent, name = False, None, None  # in a section; its entries' indent; the entry being read
    paragraph: list[str] = []  # the last paragraph outside the sections
    heading, fresh = "", True  # the section's heading; whether a line outside starts a paragraph
    for line in inspect.cleandoc(docstring).splitlines():
        depth = len(line) - len(line.lstrip())
        entry = ENTRY.match(line)
        if not line.strip():
            fresh = True
            continue
        if SECTION.match(line):
            inside, indent, name = True, None, None
            heading = " ".join(paragraph) if paragraph and paragraph[-1].endswith(":") else ""
            paragraph = []
        elif inside and entry and depth == (depth if indent is None else indent):
            indent, name = depth, entry.group(2)
            entries[name] = (heading, [entry.group(3)])
        elif inside and name is not None and depth > indent:
            entries[name][1].append(line.strip())
        else:  # a line outside the sections; one that ends a section starts a paragraph
            if fresh or inside:
                paragraph = []
            paragraph.append(line.strip())
            inside = False
        fresh = False
    return {key: (heading, " ".join(filter(None, words))) for key, (heading, words) in entries.items()}


def type_name(hint: Any) -> str:
    """A type as ``--set`` parses its value: ``float``, ``center | random``, ``float | none``,
    ``JSON tuple[int, ...]``."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Literal:
        return " | ".join(value_text(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join("none" if a is type(None) else type_name(a) for a in args)
    if hint in (int, float, str, bool):
        return hint.__name__
    return f"JSON {inspect.formatannotation(hint).replace('typing.', '')}"


def value_text(value: Any) -> str:
    """A value as ``--set`` takes it: ``center``, ``1e-09``, ``none``, ``true``, ``[32, 32]``."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return repr(value)
    try:
        return json.dumps(value)
    except TypeError:
        return repr(value)


def assignments(values: Mapping[str, Any]) -> str:
    """Parameter values as ``--set`` takes them, in their order: ``model_refit=both, hidden=[64]``."""
    return ", ".join(f"{key}={value_text(value)}" for key, value in values.items())


def _default(field: dataclasses.Field) -> Any:
    """A field's default, calling its ``default_factory`` if it has one."""
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return field.default


def number_problem(value: Any, where: str, text: str | None = None) -> str:
    """Why ``value`` of parameter ``where`` is not a usable number, or ``""``: a float must be
    finite and an integer within +-:data:`MAX_INTEGER`; the numbers inside a list, tuple or dict
    are checked one by one (``where[2]``, ``where['key']``). Other values (strings, ``None``,
    booleans) pass: their types are the method's to check. ``text``, the value as the user wrote
    it, is what the message quotes for a number (``1e400`` rather than ``inf``)."""
    if isinstance(value, bool):
        return ""
    if isinstance(value, numbers.Integral):
        if abs(int(value)) > MAX_INTEGER:
            return (
                f"{where} must be an integer from {-MAX_INTEGER} to {MAX_INTEGER}, "
                f"got {text if text is not None else _shown(value)}"
            )
        return ""
    if isinstance(value, numbers.Real):
        if math.isfinite(value):
            return ""
        return f"{where} must be a finite number, got {text if text is not None else repr(value)}"
    if isinstance(value, (list, tuple)):
        items = ((f"{where}[{i}]", item) for i, item in enumerate(value))
    elif isinstance(value, dict):
        items = ((f"{where}[{key!r}]", item) for key, item in value.items())
    else:
        return ""
    return next((problem for problem in (number_problem(item, name) for name, item in items) if problem), "")


def check_stepwise(params: Any) -> None:
    """``ValueError`` unless the parameters that the per-step methods share (``pseudoinverse``,
    ``jacobian-transpose``, ``pink``) are in range: ``max_iterations`` >= 1, ``tolerance`` > 0
    (workspace units), ``start`` ``center`` or ``random``. A method's ``__post_init__`` calls it
    before checking its own."""
    if params.max_iterations < 1:
        raise ValueError(f"max_iterations must be >= 1, got {params.max_iterations}")
    if not params.tolerance > 0:
        raise ValueError(f"tolerance must be > 0, got {params.tolerance}")
    if params.start not in ("center", "random"):
        raise ValueError(f"start must be 'center' or 'random', got {params.start!r}")


def _shown(value: numbers.Integral) -> str:
    """An integer as a message shows it: in full, or as ``1e+30`` when it is longer than 15 digits."""
    return str(value) if abs(int(value)) < 10**15 else f"{float(value):.3g}"
