"""Known failures declared per parameter set: which declaration applies (the most specific of those
whose ``when`` the parameters include), what the registry refuses, and where the choice shows (a
result row, ``workbench describe``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from workbench import KnownFailure, Method, Solution, load_task, make, register, run
from workbench.errors import WorkbenchError
from workbench.interface.method import known_failure


@dataclasses.dataclass(frozen=True)
class _Params:
    """Attributes:
    gain: Unused.
    mode: Unused.
    """

    gain: int = 0
    mode: str = "plain"


class _Still(Method):
    """Every step at zero, declared a known failure per parameter set."""

    Params = _Params
    known_failures = {
        "line-a": (
            KnownFailure("any parameters", "failed"),
            KnownFailure("gain 1", "failed", when={"gain": 1}),
            KnownFailure("gain 1, fancy", "failed", when={"gain": 1, "mode": "fancy"}),
        ),
        "toy-linear": KnownFailure("fancy only", "failed", when={"mode": "fancy"}),
    }

    def solve(self, task, seed):
        return Solution(x=[np.zeros((len(s), task.plant.dof)) for s in task.sequences])


@pytest.fixture
def still(isolated_registry) -> type[Method]:
    """:class:`_Still`, registered as ``test-still`` for the test."""
    return register("test-still")(_Still)


def reason(method, task: str, params=None) -> str | None:
    failure = known_failure(method, task, params)
    return None if failure is None else failure.reason


def test_the_most_specific_declaration_that_applies_wins(still):
    assert reason(still, "line-a", {"gain": 1, "mode": "plain"}) == "gain 1"
    assert reason(still, "line-a", {"gain": 1, "mode": "fancy"}) == "gain 1, fancy"
    assert reason(still, "line-a", {"gain": 2, "mode": "fancy"}) == "any parameters"
    assert reason(make("test-still", gain=1), "line-a") == "gain 1"  # an instance: its own parameters


def test_without_parameters_the_defaults_choose(still):
    assert reason(still, "line-a") == "any parameters"
    assert reason(still, "toy-linear") is None  # declared for another mode than the default
    assert reason(still, "toy-linear", {"gain": 0, "mode": "fancy"}) == "fancy only"
    assert reason(still, "cyclic-square") is None


def test_a_result_row_carries_the_declaration_for_its_parameters(still):
    task = load_task("toy-linear")
    assert run(make("test-still"), task, seed=0).row()["known_failure"] == ""
    assert run(make("test-still", mode="fancy"), task, seed=0).row()["known_failure"] == "failed: fancy only"


def test_a_when_is_a_mapping_and_leaves_the_declaration_hashable():
    with pytest.raises(ValueError, match="when is a mapping of parameter names to values"):
        KnownFailure("misses", "failed", when=[("gain", 1)])
    assert len({KnownFailure("misses", "failed", when={"gain": 1}), KnownFailure("misses", "failed")}) == 2


@pytest.mark.parametrize(
    "declared, words",
    [
        (
            (KnownFailure("a", "failed", when={"gain": 1}), KnownFailure("b", "failed", when={"gain": 1})),
            r"known_failures\['line-a'\] declares two known failures with when=\{gain=1\}",
        ),
        (
            (KnownFailure("a", "failed"), KnownFailure("b", "failed")),
            r"known_failures\['line-a'\] declares two known failures with when=\{\}",
        ),
        (
            (KnownFailure("a", "failed", when={"gain": 1}), KnownFailure("b", "failed", when={"mode": "fancy"})),
            r"a parameter set with \{gain=1, mode=fancy\} matches when=\{gain=1\} and when=\{mode=fancy\} equally",
        ),
        (
            KnownFailure("a", "failed", when={"damping": 0.1}),
            r"known_failures\['line-a'\]: when names 'damping', not a parameter; parameters: gain, mode",
        ),
        ((), r"known_failures\['line-a'\] must be a workbench.KnownFailure or a tuple of them"),
    ],
    ids=["equal-when", "two-for-every-set", "equally-specific", "unknown-parameter", "empty"],
)
def test_the_registry_refuses_declarations_it_cannot_choose_between(isolated_registry, declared, words):
    class Declared(_Still):
        known_failures = {"line-a": declared}

    with pytest.raises(WorkbenchError, match=words):
        register("test-declared")(Declared)


def test_declarations_that_a_more_specific_one_separates_are_accepted(isolated_registry):
    class Separated(_Still):
        known_failures = {
            "line-a": (
                KnownFailure("gain 1", "failed", when={"gain": 1}),
                KnownFailure("fancy", "failed", when={"mode": "fancy"}),
                KnownFailure("both", "failed", when={"gain": 1, "mode": "fancy"}),
            ),
            "toy-linear": (  # no parameter set has both
                KnownFailure("gain 1", "failed", when={"gain": 1}),
                KnownFailure("gain 2", "failed", when={"gain": 2}),
            ),
        }

    register("test-separated")(Separated)
    assert reason(Separated, "line-a", {"gain": 1, "mode": "fancy"}) == "both"
    assert reason(Separated, "toy-linear", {"gain": 2, "mode": "plain"}) == "gain 2"


def test_describe_prints_each_declaration_with_its_parameter_set(still, workbench_main):
    out = workbench_main("describe", "test-still")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    for line in (
        "  line-a: failed",
        "  line-a [gain=1]: failed",
        "  line-a [gain=1, mode=fancy]: failed",
        "  toy-linear [mode=fancy]: failed",
    ):
        assert line in lines
    assert lines[lines.index("  line-a [gain=1]: failed") + 1] == "      gain 1"
