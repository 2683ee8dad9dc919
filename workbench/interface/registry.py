"""The method registry: every method is found through an entry point, or registered by a plugin.

A package exposes its methods through the entry-point group ``workbench.methods``; the in-tree
methods (package ``methods``) are found the same way, through this project's own entry points
in ``pyproject.toml``, so the registry never imports a method package by name::

    [project.entry-points."workbench.methods"]
    my-ik = "my_package.ik:MyIK"

The entry point's name is the method's name. An entry point is loaded when its method is made
(:func:`get`) or when every method is listed (:func:`available`), never at import. One that
cannot be loaded (its import raises, or it names no :class:`Method` subclass) breaks only
itself: :func:`available` leaves it out with one warning line on stderr, once per process, and
:func:`get` raises :class:`PluginError` naming it and its error. One whose module raises
:class:`~workbench.errors.MethodUnavailable` at import (an optional library is missing, as the
peers without the ``peers`` extra) is left out quietly, its reason in :func:`unavailable`.

A module or file loaded with ``--load`` (:func:`load_plugin`) registers its methods with the
decorator ``@register("name")``: the quickest way to try a method without packaging it.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.util
import json
import sys
import types
import typing
import weakref
from collections.abc import Mapping
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from workbench.errors import MethodUnavailable, ParameterError, PluginError, WorkbenchError, one_line, unknown_name
from workbench.interface.method import KnownFailure, Method, declared_failures
from workbench.interface.parameters import assignments, number_problem
from workbench.measure.history import UNITS

ENTRY_POINT_GROUP = "workbench.methods"

_registry: dict[str, type[Method]] = {}
_plugins: list[str] = []  # what load_plugin imported, in order, for worker processes to repeat
_broken: dict[str, str] = {}  # entry points that cannot be loaded, by method name: the PluginError message
_unavailable: dict[str, str] = {}  # entry points whose module raised MethodUnavailable, by method name: why
_warned: set[str] = set()  # the broken entry points available() has warned about
_sources: weakref.WeakKeyDictionary[type, str] = weakref.WeakKeyDictionary()  # where each class was when registered


def register(name: str):
    """Class decorator: register a :class:`Method` subclass under ``name``."""

    def decorate(cls: type[Method]) -> type[Method]:
        if not (isinstance(cls, type) and issubclass(cls, Method)):
            raise WorkbenchError(f"@register({name!r}) must decorate a Method subclass")
        if not dataclasses.is_dataclass(cls.Params):
            raise WorkbenchError(f"method {name!r}: Params must be a dataclass")
        if cls.unit not in UNITS:
            raise WorkbenchError(f"method {name!r}: unit must be one of {', '.join(UNITS)}, got {cls.unit!r}")
        if not isinstance(cls.control, str) or "\n" in cls.control:
            raise WorkbenchError(
                f'method {name!r}: control must be a one-line string ("": not a control), got {cls.control!r}'
            )
        _check_annotations(name, cls)
        _check_known_failures(name, cls)
        existing = _registry.get(name)
        _sources.setdefault(cls, _source(cls))
        if existing is not None and _sources[existing] != _sources[cls]:
            raise WorkbenchError(
                f"method name {name!r} is registered twice: by {_sources[existing]} and by {_sources[cls]}"
            )
        cls.name = name
        _registry[name] = cls
        return cls

    return decorate


def _source(cls: type) -> str:
    """Where a class is defined, as a clash names it: ``module.Qualname (file)``, taken when it
    is registered (a later plugin file of the same stem replaces its module). Two registrations
    from one source are the same method registered again (a module executed again), not a
    clash."""
    module = sys.modules.get(cls.__module__)
    file = getattr(module, "__file__", None)
    where = f"{cls.__module__}.{cls.__qualname__}"
    return f"{where} ({file})" if file else where


def _check_annotations(name: str, cls: type[Method]) -> None:
    """Refuse, in one line naming the class and the annotation, a ``Params`` whose annotations
    ``typing.get_type_hints`` cannot resolve (a type imported only under ``TYPE_CHECKING``, a
    typo): the registry reads them to parse ``--set`` values and to describe the parameters."""
    try:
        typing.get_type_hints(cls.Params)
    except Exception as error:  # NameError mostly; whatever evaluating a user's annotation raises
        where = f"method {name!r} ({cls.__module__}.{cls.__qualname__})"
        for klass in reversed(cls.Params.__mro__):
            module = vars(sys.modules[klass.__module__]) if klass.__module__ in sys.modules else {}
            for field, annotation in vars(klass).get("__annotations__", {}).items():
                if not isinstance(annotation, str):
                    continue
                try:
                    eval(annotation, dict(module), dict(vars(klass)))  # as get_type_hints evaluates it
                except Exception as own:
                    raise WorkbenchError(
                        f"{where}: annotation '{field}: {annotation}' of {klass.__qualname__} cannot be resolved "
                        f"({one_line(own)}); import what it names at run time, not only under TYPE_CHECKING"
                    ) from None
        raise WorkbenchError(f"{where}: the annotations of its Params cannot be resolved ({one_line(error)})") from None


def _check_known_failures(name: str, cls: type[Method]) -> None:
    """Refuse, in one line, ``known_failures`` that :func:`workbench.interface.method.known_failure` cannot
    read unambiguously: a value that is not a :class:`KnownFailure` or a non-empty tuple of them, a
    ``when`` key that is not a field of ``Params``, and two declarations on one task that a
    parameter set could match equally with no more specific one matching it too (equal ``when``,
    or ``when`` of as many items that agree where they overlap)."""
    fields = {f.name for f in dataclasses.fields(cls.Params)}
    for task, declarations in declared_failures(cls).items():
        where = f"method {name!r}: known_failures[{task!r}]"
        if not declarations or not all(isinstance(failure, KnownFailure) for failure in declarations):
            raise WorkbenchError(f"{where} must be a workbench.KnownFailure or a tuple of them")
        for failure in declarations:
            unknown = [key for key in failure.when if key not in fields]
            if unknown:
                known = ", ".join(sorted(fields)) or "none"
                raise WorkbenchError(f"{where}: when names {unknown[0]!r}, not a parameter; parameters: {known}")
        for k, first in enumerate(declarations):
            for second in declarations[k + 1 :]:
                both = _joined(first.when, second.when)
                if both is None or len(first.when) != len(second.when):
                    continue  # no parameter set matches both, or the one of more items wins
                if any(len(other.when) > len(first.when) and other.applies(both) for other in declarations):
                    continue  # every parameter set matching both matches a more specific one
                if first.when == second.when:
                    raise WorkbenchError(
                        f"{where} declares two known failures with when={_items(first.when)}; "
                        "give each parameter set one"
                    )
                raise WorkbenchError(
                    f"{where}: a parameter set with {_items(both)} matches when={_items(first.when)} and "
                    f"when={_items(second.when)} equally; declare one for {_items(both)}"
                )


def _joined(first: Mapping[str, Any], second: Mapping[str, Any]) -> dict[str, Any] | None:
    """The items of both mappings, or ``None`` if they give one key different values."""
    if any(key in second and second[key] != value for key, value in first.items()):
        return None
    return {**first, **second}


def _items(when: Mapping[str, Any]) -> str:
    """A ``when`` as its items in braces: ``{model_refit=both, hidden=64}`` (``{}`` if empty)."""
    return "{" + assignments(when) + "}"


def _entry_points() -> dict[str, Any]:
    """The method entry points of the installed distributions, by name: read once per import
    path (scanning every distribution's metadata costs about 15 ms, most of a cheap row's time).
    A name two distributions declare for different objects is a clash: that method is broken,
    its error naming both."""
    found, clashes = _scan(tuple(sys.path))
    _broken.update(clashes)
    return found


@functools.lru_cache(maxsize=8)
def _scan(path: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, str]]:
    return declared(ENTRY_POINT_GROUP, "method")


def declared(group: str, kind: str) -> tuple[dict[str, Any], dict[str, str]]:
    """The entry points of ``group`` by name, and the names declared twice (for two different
    objects) with the one-line error naming both declarations; ``kind`` is the word for one."""
    found: dict[str, Any] = {}
    clashes: dict[str, str] = {}
    for entry_point in entry_points(group=group):
        earlier = found.setdefault(entry_point.name, entry_point)
        if earlier.value.replace(" ", "") != entry_point.value.replace(" ", ""):
            clashes[entry_point.name] = (
                f"{kind} name {entry_point.name!r} is declared twice: by {earlier.value} ({_distribution(earlier)}) "
                f"and by {entry_point.value} ({_distribution(entry_point)})"
            )
    return found, clashes


def _distribution(entry_point: Any) -> str:
    """The distribution that declares ``entry_point``, as a clash names it."""
    dist = getattr(entry_point, "dist", None)
    return f"distribution {dist.name}" if dist is not None else "an unnamed distribution"


def _names(entry_point: Any, cls: type) -> bool:
    """Whether ``entry_point`` names ``cls`` by its own path (``module:Qualname``), so that it need
    not be loaded to know it is the method already registered."""
    return entry_point.value.replace(" ", "") == f"{cls.__module__}:{cls.__qualname__}"


def _load_entry_point(name: str, entry_point: Any) -> type[Method]:
    """Import the class entry point ``name`` names and register it, or raise :class:`PluginError`.
    A failure is remembered, so that a broken entry point is imported once per process."""
    if name in _unavailable:
        raise PluginError(f"method {name!r} is not available here: {_unavailable[name]}")
    if name not in _broken:
        try:
            cls = entry_point.load()
            if isinstance(cls, type) and issubclass(cls, Method):
                return register(name)(cls)
            reason = "it is not a Method subclass"
        except MethodUnavailable as error:  # an optional library is missing: not an error
            _unavailable[name] = str(error)
            raise PluginError(f"method {name!r} is not available here: {error}") from None
        except Exception as error:  # whatever a plugin raises at import: ImportError, SyntaxError, ...
            reason = one_line(error)
        _broken[name] = f"method {name!r} (entry point {entry_point.value}) cannot be loaded: {reason}"
    raise PluginError(_broken[name])


def available(warn: bool = True) -> list[str]:
    """Names of every method that can be made: from the installed packages' entry points (loaded
    here; the in-tree methods among them) and loaded with ``--load``. An entry point that cannot be
    loaded is left out, with one warning line on stderr the first time; one that is unavailable
    here (:func:`unavailable`) is left out quietly (and so is a broken one, without ``warn``)."""
    for name, entry_point in _entry_points().items():
        if name in _registry and _names(entry_point, _registry[name]):
            continue
        try:
            _load_entry_point(name, entry_point)
        except PluginError as error:
            if warn and name not in _warned and name not in _unavailable:
                _warned.add(name)
                print(f"workbench: warning: {error}; it is left out", file=sys.stderr)
    return sorted(_registry)


def get(name: str) -> type[Method]:
    """The method class registered as ``name``, loading its entry point if it has one:
    :class:`PluginError` if that cannot be loaded, :class:`UnknownNameError` if there is none."""
    eps = _entry_points()
    if name in _registry:
        if name in eps and not _names(eps[name], _registry[name]):
            _load_entry_point(name, eps[name])  # the same class under another path, or a clash naming both
        return _registry[name]
    if name not in eps:  # a typo: list only what can be made here, so every entry point is tried (quietly)
        raise unknown_name("method", name, available(warn=False))
    return _load_entry_point(name, eps[name])


def unavailable() -> dict[str, str]:
    """The methods whose entry points are installed but whose modules said at import that they
    cannot run here (:class:`~workbench.errors.MethodUnavailable`), by name: the reason (e.g.
    ``pink``: the extra to install). Filled by :func:`available`."""
    available()
    return dict(_unavailable)


def make(name: str, **overrides: Any) -> Method:
    """Build method ``name`` with parameter overrides; string values (from the CLI) are parsed
    to the parameter's declared type."""
    cls = get(name)
    return cls(make_params(cls, overrides))


def make_params(cls: type[Method], overrides: dict[str, Any]) -> Any:
    """``cls.Params`` with ``overrides`` applied and validated: each value parsed to its declared
    type (from a string), then held to the range every parameter keeps
    (:func:`workbench.interface.parameters.number_problem`), then to the method's own checks (its
    ``Params``' ``__post_init__``)."""
    fields = {f.name: f for f in dataclasses.fields(cls.Params)}
    hints = typing.get_type_hints(cls.Params)
    values = {}
    for key, value in overrides.items():
        if key not in fields:
            known = ", ".join(fields) or "none"
            raise ParameterError(f"method {cls.name!r} has no parameter {key!r}; parameters: {known}")
        values[key] = _coerce(cls.name, key, value, hints[key]) if isinstance(value, str) else value
        problem = number_problem(values[key], key, value if isinstance(value, str) else None)
        if problem:
            raise ParameterError(f"{cls.name}: {problem}")
    try:
        return cls.Params(**values)
    except (TypeError, ValueError) as error:
        raise ParameterError(f"method {cls.name!r}: {error}") from None


def _coerce(method: str, key: str, text: str, hint: Any) -> Any:
    """Parse the CLI string ``text`` as the type ``hint`` of parameter ``key``."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is typing.Literal:
        for choice in args:
            if str(choice) == text:
                return choice
        choices = ", ".join(map(str, args))
        raise ParameterError(f"{method}: {key} must be one of {choices}, got {text!r}")
    if origin in (typing.Union, types.UnionType):
        if text.lower() == "none" and type(None) in args:
            return None
        for arg in args:
            if arg is not type(None):
                return _coerce(method, key, text, arg)
    if hint is bool:
        if text.lower() in ("true", "1", "yes", "on"):
            return True
        if text.lower() in ("false", "0", "no", "off"):
            return False
        raise ParameterError(f"{method}: {key} must be true or false, got {text!r}")
    if hint in (int, float, str):
        try:
            return hint(text)
        except ValueError:
            raise ParameterError(f"{method}: {key} must be {hint.__name__}, got {text!r}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        raise ParameterError(f"{method}: cannot parse {key}={text!r} as JSON") from None


def load_plugin(spec: str) -> None:
    """Import a module (``package.module``) or a Python file (``path/to/file.py``) so that its
    ``@register`` decorators run: the quickest way to try a method without packaging it. One that
    does not exist or fails to import is a :class:`PluginError` naming it and its error (and is
    not passed on to worker processes)."""
    if spec.endswith(".py"):
        spec = str(Path(spec).resolve())
        path = Path(spec)
        if not path.is_file():
            raise PluginError(f"plugin file {spec!r} does not exist")
        name = f"workbench_plugin_{path.stem}"
        module_spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = module
        try:
            module_spec.loader.exec_module(module)
        except Exception as error:  # the user's code: any error is theirs, said in one line
            del sys.modules[name]
            raise PluginError(f"plugin file {spec!r} cannot be loaded: {one_line(error)}") from None
    else:
        try:
            importlib.import_module(spec)
        except Exception as error:
            raise PluginError(f"plugin module {spec!r} cannot be imported: {one_line(error)}") from None
    if spec not in _plugins:
        _plugins.append(spec)


def loaded_plugins() -> tuple[str, ...]:
    """The plugins loaded in this process (worker processes load the same ones)."""
    return tuple(_plugins)
