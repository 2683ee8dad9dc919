"""The method registry: names, parameters, entry points."""

from __future__ import annotations

import sys
import textwrap

import pytest

from workbench import available, make, registry
from workbench.errors import ParameterError, UnknownNameError, WorkbenchError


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
    (tmp_path / "third_party_ik.py").write_text(textwrap.dedent("""
        from workbench import Method, Solution
        LOADED = True
        class Zero(Method):
            '''Returns the zero posture.'''
            def solve(self, task, seed):
                import numpy as np
                return Solution(x=[np.zeros((len(s), task.plant.dof)) for s in task.sequences])
    """))
    info = tmp_path / "third_party_ik-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: third-party-ik\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[workbench.methods]\nzero-ik = third_party_ik:Zero\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "_registry", dict(registry._registry))  # undone after the test
    assert "zero-ik" in available()
    assert "third_party_ik" not in sys.modules  # listed without being imported
    method = make("zero-ik")
    assert type(method).name == "zero-ik" and "third_party_ik" in sys.modules
