"""The method registry: names, parameters, entry points."""

from __future__ import annotations

import sys
import textwrap

import pytest

from workbench import available, make
from workbench.errors import (
    ParameterError,
    PluginError,
    UnknownNameError,
    WorkbenchError,
)
from workbench.interface import registry
from workbench.running.study import Study
from workbench.running.study_runner import select_methods


def test_unknown_method_lists_the_available_ones():
    with pytest.raises(UnknownNameError, match="unknown method 'newton'; available: .*pseudoinverse"):
        make("newton")


def test_parameters_from_strings_take_the_declared_types():
    method = make("pseudoinverse", damping="0.05", max_iterations="20", start="random")
    assert method.params.damping == 0.05 and method.params.max_iterations == 20
    assert method.params.start == "random"


@pytest.mark.parametrize(
    "overrides, words",
    [
        (dict(dampin="0.1"), "has no parameter 'dampin'; parameters: max_iterations"),
        (dict(damping="lots"), "damping must be float"),
        (dict(start="left"), "start must be one of center, random"),
        (dict(max_iterations="0"), "max_iterations must be >= 1"),
        (dict(nullspace_gain=2.0), r"nullspace_gain must be in \[0, 1\]"),
    ],
)
def test_bad_parameters_name_the_parameter(overrides, words):
    with pytest.raises(ParameterError, match=words):
        make("pseudoinverse", **overrides)


def test_register_refuses_non_methods_and_duplicates():
    with pytest.raises(WorkbenchError, match="must decorate a Method subclass"):
        registry.register("thing")(object)

    class Other(registry.Method):
        def solve(self, task, seed):
            raise NotImplementedError

    with pytest.raises(WorkbenchError, match="registered twice"):
        registry.register("pseudoinverse")(Other)


def test_entry_point_methods_are_found_and_loaded_lazily(tmp_path, monkeypatch):
    """A package exposing a method in group workbench.methods, installed as a real
    distribution (a .dist-info folder on sys.path, as pip leaves it)."""
    (tmp_path / "third_party_ik.py").write_text(
        textwrap.dedent("""
        from workbench import Method, Solution
        LOADED = True
        class Zero(Method):
            '''Returns the zero posture.'''
            def solve(self, task, seed):
                import numpy as np
                return Solution(x=[np.zeros((len(s), task.plant.dof)) for s in task.sequences])
    """)
    )
    info = tmp_path / "third_party_ik-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: third-party-ik\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[workbench.methods]\nzero-ik = third_party_ik:Zero\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))  # undone after the test
    make("pseudoinverse")
    assert "third_party_ik" not in sys.modules  # making another method does not import it
    with pytest.raises(UnknownNameError, match="available: .*zero-ik"):
        make("newton")
    assert "third_party_ik" in sys.modules  # a typo lists only what can be made: every entry point is tried
    method = make("zero-ik")
    assert type(method).name == "zero-ik" and "third_party_ik" in sys.modules
    assert "zero-ik" in available()


BROKEN = "method 'broken-ik' (entry point broken_pkg.ik:BrokenIK) cannot be loaded: "


class BrokenEntryPoint:
    """An entry point as importlib.metadata gives it, whose ``load`` raises ``error`` or returns
    ``loaded``; ``loads`` counts the attempts."""

    name = "broken-ik"
    value = "broken_pkg.ik:BrokenIK"

    def __init__(self, error: Exception | None = None, loaded: object = None):
        self.error, self.loaded, self.loads = error, loaded, 0

    def load(self) -> object:
        self.loads += 1
        if self.error is not None:
            raise self.error
        return self.loaded


def install(monkeypatch: pytest.MonkeyPatch, entry_point: BrokenEntryPoint) -> None:
    """Make ``entry_point`` the only installed one, with the registry's memory of failures empty."""
    monkeypatch.setattr(registry, "_entry_points", lambda: {entry_point.name: entry_point})
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))
    monkeypatch.setattr(registry, "_broken", {})
    monkeypatch.setattr(registry, "_warned", set())


@pytest.mark.parametrize(
    "entry_point, reason",
    [
        (
            BrokenEntryPoint(ModuleNotFoundError("No module named 'nonexistent'")),
            "ModuleNotFoundError: No module named 'nonexistent'",
        ),
        (BrokenEntryPoint(SyntaxError("invalid syntax")), "SyntaxError: invalid syntax"),
        (BrokenEntryPoint(RuntimeError("no licence\nsecond line")), "RuntimeError: no licence"),
        (BrokenEntryPoint(loaded=len), "it is not a Method subclass"),
    ],
    ids=["missing-module", "syntax-error", "exception", "not-a-method"],
)
def test_a_broken_entry_point_asked_for_by_name_is_a_one_line_error(monkeypatch, entry_point, reason):
    install(monkeypatch, entry_point)
    for _ in range(2):
        with pytest.raises(PluginError) as raised:
            make("broken-ik")
        assert str(raised.value) == BROKEN + reason
    assert entry_point.loads == 1  # the failure is remembered, not retried
    with pytest.raises(PluginError, match="broken-ik"):
        select_methods(Study("every", "", tasks=("toy-linear",)), ["pseudoinverse", "broken-ik"])


def test_every_method_leaves_a_broken_entry_point_out_with_one_warning(monkeypatch, capsys):
    install(monkeypatch, BrokenEntryPoint(ModuleNotFoundError("No module named 'nonexistent'")))
    every = Study("every", "", tasks=("toy-linear",))
    for _ in range(2):
        names = [spec.method for spec in select_methods(every, None)]
        assert "pseudoinverse" in names and "broken-ik" not in names
        assert "broken-ik" not in available()
    warning = f"workbench: warning: {BROKEN}ModuleNotFoundError: No module named 'nonexistent'; it is left out\n"
    assert capsys.readouterr().err == warning
    assert [spec.method for spec in select_methods(every, ["pseudoinverse"])] == ["pseudoinverse"]


def test_a_broken_plugin_breaks_only_itself_on_the_command_line(tmp_path, monkeypatch, workbench_main):
    """A real distribution whose entry point's module imports a module that does not exist, on the
    path of each command (run in-process, each with the registry of a fresh process)."""
    info = tmp_path / "broken_pkg-0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-pkg\nVersion: 0.0\n")
    (info / "entry_points.txt").write_text("[workbench.methods]\nbroken-ik = broken_pkg.ik:BrokenIK\n")
    (tmp_path / "broken_pkg").mkdir()
    (tmp_path / "broken_pkg" / "ik.py").write_text("import nonexistent_module_xyz\n")
    monkeypatch.syspath_prepend(tmp_path)
    workbench = workbench_main

    reason = BROKEN + "ModuleNotFoundError: No module named 'nonexistent_module_xyz'"
    listed = workbench("list")
    assert listed.returncode == 0, listed.stderr
    assert listed.stderr == f"workbench: warning: {reason}; it is left out\n"
    methods = listed.stdout.split("tasks:")[0].split()
    assert "pseudoinverse" in methods and "broken-ik" not in methods
    other = workbench("solve", "toy-linear", "pseudoinverse")
    assert other.returncode == 0 and other.stderr == "" and "satisfied" in other.stdout, other.stderr
    solved = workbench("solve", "toy-linear", "broken-ik")
    assert solved.returncode == 2 and solved.stdout == ""
    assert solved.stderr == f"workbench: error: {reason}\n"
