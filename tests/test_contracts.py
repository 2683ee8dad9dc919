"""Contracts checked, not only written: the per-posture contract of a task's functions (and the
batched helpers every batched caller goes through), :func:`workbench.testing.check_function`, and
the registry's one-line refusals of unresolvable annotations and of name clashes."""

from __future__ import annotations

import types

import numpy as np
import pytest

from workbench import make
from workbench.errors import PluginError, TaskError, WorkbenchError
from workbench.interface import registry
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import ArticulatoryFunction, Components, LinearMap, SquaredDistance
from workbench.model.plants import LinearPlant
from workbench.model.task import ArticulatoryConstraint, Criterion, GainSchedule, Sequence, Task
from workbench.testing import check_function


class PerPosture(ArticulatoryFunction):
    """A user's function written to the documented contract only: a built-in's map (its Jacobian
    scaled by ``jacobian_factor``) that refuses anything but one posture."""

    def __init__(self, inner: ArticulatoryFunction, jacobian_factor: float = 1.0) -> None:
        self.inner, self.dim, self.factor = inner, inner.dim, jacobian_factor

    def value(self, x):
        assert np.ndim(x) == 1, "one posture only"
        return self.inner.value(x)

    def jacobian(self, x):
        assert np.ndim(x) == 1, "one posture only"
        return self.factor * self.inner.jacobian(x)

    def casadi(self, x):
        return self.inner.casadi(x)

    def torch(self, x):
        return self.inner.torch(x)


def _task(constraint: ArticulatoryFunction, criterion: ArticulatoryFunction) -> Task:
    plant = LinearPlant(np.array([[1.0, 1.0, 1.0]]), lower=-2.0, upper=2.0)
    steps = tuple(TargetConstraint.build([t]) for t in (0.5, 1.0, -0.5))
    return Task(
        "contracts",
        plant,
        (Sequence("s", steps, cyclic=True),),
        constraints=(ArticulatoryConstraint(constraint, TargetConstraint.build([0.0], ["ge"])),),
        criteria=(Criterion(criterion, 0.0, GainSchedule(0.1, "linear", 20.0)),),
    )


def test_a_per_posture_user_function_gives_the_learner_the_results_of_the_batched_built_in():
    built_in = _task(Components([0]), SquaredDistance([0.1, 0.0, -0.1]))
    user = _task(PerPosture(Components([0])), PerPosture(SquaredDistance([0.1, 0.0, -0.1])))
    with pytest.raises(AssertionError):
        user.constraints[0].function.value(np.zeros((2, 3)))  # it really misbehaves on a batch
    method = make("sequential-network", trials=30, model_trials=100)
    expected, got = method.solve(built_in, 0), method.solve(user, 0)
    assert len(expected.x) == len(got.x)
    for a, b in zip(expected.x, got.x):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-10)


def test_the_default_helpers_loop_and_the_built_ins_give_the_loops_numbers():
    X = np.random.default_rng(0).uniform(-1, 1, (4, 3))
    for function in (Components([2, 0]), LinearMap([[1.0, 2.0, 3.0], [0.0, -1.0, 0.5]]), SquaredDistance([1, 2, 3])):
        looped = PerPosture(function)
        assert looped.values(X).shape == (4, function.dim)
        assert looped.jacobians(X).shape == (4, function.dim, 3)
        np.testing.assert_array_equal(function.values(X), looped.values(X))
        np.testing.assert_array_equal(function.jacobians(X), looped.jacobians(X))


@pytest.mark.parametrize(
    "function",
    [Components([0, 2]), LinearMap([[1.0, -2.0, 0.5]]), SquaredDistance(), SquaredDistance([0.3, -0.2, 1.0])],
    ids=["components", "linear", "norm", "distance"],
)
def test_check_function_passes_every_built_in(function):
    check_function(function, 3)
    check_function(function, 3, lower=[-0.5, 0.0, 1.0], upper=[0.5, np.inf, 3.0], seed=4)


def test_check_function_catches_a_wrong_jacobian_naming_it_and_by_how_much():
    with pytest.raises(TaskError, match=r"jacobian differs from finite differences .* by up to [0-9.e+-]+"):
        check_function(PerPosture(SquaredDistance(), jacobian_factor=1.5), 3)


def test_check_function_catches_helpers_and_a_casadi_form_that_disagree():
    class BadHelper(PerPosture):
        def values(self, X):
            return super().values(X) + 1e-3

    with pytest.raises(TaskError, match="values\\(X\\) differs from value row by row by up to 0.001"):
        check_function(BadHelper(Components([1])), 3)

    class BadCasadi(PerPosture):
        def casadi(self, x):
            return 2 * self.inner.casadi(x)

    with pytest.raises(TaskError, match="casadi form differs from value"):
        check_function(BadCasadi(SquaredDistance()), 3)

    class NoCasadi(PerPosture):
        def casadi(self, x):
            raise NotImplementedError

    check_function(NoCasadi(SquaredDistance()), 3)  # no CasADi form: nothing to hold it to


def test_a_task_built_from_a_user_function_checks_it_in_one_line():
    with pytest.raises(TaskError) as caught:
        _task(Components([0]), PerPosture(SquaredDistance(), jacobian_factor=2.0))
    message = str(caught.value)
    assert message.startswith("criteria[0] (PerPosture): jacobian differs from finite differences")
    assert "\n" not in message


BAD_ANNOTATION = """
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import workbench
from workbench import Method

if TYPE_CHECKING:
    from decimal import Decimal


@workbench.register("typed-ik")
class TypedIK(Method):
    @dataclass
    class Params:
        steps: int = 3
        scale: Decimal = 1

    def solve(self, task, seed):
        raise NotImplementedError
"""


def test_an_annotation_under_type_checking_is_one_line_naming_the_class_and_the_annotation(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))
    path = tmp_path / "typed.py"
    path.write_text(BAD_ANNOTATION)
    with pytest.raises(PluginError) as caught:
        registry.load_plugin(str(path))
    message = str(caught.value)
    assert "\n" not in message
    assert "TypedIK" in message and "'scale: Decimal'" in message and "NameError" in message
    assert "typed-ik" not in registry._registry


def test_an_annotation_under_type_checking_exits_2_on_the_command_line(tmp_path, workbench_main):
    (tmp_path / "typed.py").write_text(BAD_ANNOTATION)
    ran = workbench_main("--load", str(tmp_path / "typed.py"), "list")
    assert ran.returncode == 2 and ran.stdout == ""
    assert ran.stderr.count("\n") == 1 and ran.stderr.startswith("workbench: error: ")
    assert "TypedIK" in ran.stderr and "'scale: Decimal'" in ran.stderr


PLUGIN = """
import workbench
from workbench import Method


@workbench.register({name!r})
class {cls}(Method):
    def solve(self, task, seed):
        raise NotImplementedError
"""


def test_two_methods_under_one_name_are_one_line_naming_both_sources(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))
    for folder in ("one", "two"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "plugin_ik.py").write_text(PLUGIN.format(name="same-ik", cls="MyIK"))
    registry.load_plugin(str(tmp_path / "one" / "plugin_ik.py"))
    registry.load_plugin(str(tmp_path / "one" / "plugin_ik.py"))  # the same source again: no clash
    with pytest.raises(PluginError) as caught:
        registry.load_plugin(str(tmp_path / "two" / "plugin_ik.py"))
    message = str(caught.value)
    assert "\n" not in message and "'same-ik' is registered twice" in message
    assert str(tmp_path / "one" / "plugin_ik.py") in message and str(tmp_path / "two" / "plugin_ik.py") in message


def test_a_plugin_class_named_as_an_in_tree_one_under_its_name_is_refused_naming_both(tmp_path, workbench_main):
    (tmp_path / "clash.py").write_text(PLUGIN.format(name="pseudoinverse", cls="Pseudoinverse"))
    ran = workbench_main("--load", str(tmp_path / "clash.py"), "list")
    assert ran.returncode == 2 and ran.stdout == ""
    assert ran.stderr.count("\n") == 1 and "'pseudoinverse' is registered twice" in ran.stderr
    assert "methods.pseudoinverse.Pseudoinverse" in ran.stderr and str(tmp_path / "clash.py") in ran.stderr


class FakeEntryPoint:
    """An entry point ``name`` whose ``load`` gives ``cls``, written as ``value``."""

    def __init__(self, name: str, cls: type, value: str) -> None:
        self.name, self.cls, self.value = name, cls, value

    def load(self) -> type:
        return self.cls


def test_an_entry_point_under_an_in_tree_name_is_a_clash_naming_both(monkeypatch, capsys):
    class Pseudoinverse(registry.Method):  # the in-tree class's name, another source
        def solve(self, task, seed):
            raise NotImplementedError

    entry_point = FakeEntryPoint("pseudoinverse", Pseudoinverse, "other_pkg.ik:Pseudoinverse")
    registry.available()
    monkeypatch.setattr(registry, "_entry_points", lambda: {"pseudoinverse": entry_point})
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))
    monkeypatch.setattr(registry, "_broken", {})
    monkeypatch.setattr(registry, "_warned", set())
    assert "pseudoinverse" in registry.available()  # the in-tree one stays, with one warning naming both
    warning = capsys.readouterr().err
    assert warning.count("\n") == 1 and "registered twice" in warning
    assert "methods.pseudoinverse.Pseudoinverse" in warning and "test_contracts" in warning
    with pytest.raises(PluginError, match="registered twice: by methods.pseudoinverse.Pseudoinverse"):
        registry.get("pseudoinverse")


def test_an_entry_point_naming_the_registered_class_is_no_clash(monkeypatch):
    cls = registry.get("pseudoinverse")
    entry_point = FakeEntryPoint("pseudoinverse", cls, f"{cls.__module__}:{cls.__qualname__}")
    monkeypatch.setattr(registry, "_entry_points", lambda: {"pseudoinverse": entry_point})
    assert registry.get("pseudoinverse") is cls
    with pytest.raises(WorkbenchError, match="registered twice"):
        registry.register("pseudoinverse")(type("Pseudoinverse", (registry.Method,), {"solve": lambda s, t, n: None}))


def test_a_method_name_two_distributions_declare_is_a_clash_naming_both(monkeypatch, capsys):
    class EntryPoint:  # the fields of importlib.metadata.EntryPoint the registry reads
        def __init__(self, value: str, distribution: str) -> None:
            self.name, self.value, self.dist = "my-ik", value, types.SimpleNamespace(name=distribution)

    declared = [EntryPoint("pkg_a.ik:IK", "pkg-a"), EntryPoint("pkg_b.ik:IK", "pkg-b")]
    monkeypatch.setattr(registry, "entry_points", lambda group: declared)
    monkeypatch.setattr(registry, "_scan", lambda path: registry.declared(registry.ENTRY_POINT_GROUP, "method"))
    monkeypatch.setattr(registry, "_broken", {})
    monkeypatch.setattr(registry, "_warned", set())
    both = (
        "method name 'my-ik' is declared twice: by pkg_a.ik:IK (distribution pkg-a) "
        "and by pkg_b.ik:IK (distribution pkg-b)"
    )
    with pytest.raises(PluginError) as raised:
        registry.get("my-ik")
    assert str(raised.value) == both
    assert "my-ik" not in registry.available()
    assert capsys.readouterr().err == f"workbench: warning: {both}; it is left out\n"
