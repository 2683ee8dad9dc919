"""The conformance suite holds a configuration, not only a method's defaults (issue 30, item 5):
``workbench check METHOD --set KEY=VALUE``, :func:`workbench.testing.check_method` taking an
instance or a name with parameters, pytest ids naming the parameters; and its clock: a row's
times charged by the workbench's clock (``check_clock``), a second run of a configuration
costing what the first did (``check_deterministic``, ``check_solving_again``, ``check_reuse``),
so that a plugin that forgets to charge its clock fails ``workbench check``."""

from __future__ import annotations

import pytest

from workbench import make
from workbench.errors import ParameterError, WorkbenchError
from workbench.interface import registry
from workbench.store.columns import RESULT_COLUMNS, TIME_COLUMNS
from workbench.testing import (
    BATCH_MEASURED,
    CHECKS,
    COST_RATIO,
    MEASURED,
    Configuration,
    check_clock,
    check_deterministic,
    check_meets_constraints,
    check_method,
    check_reuse,
    check_solving_again,
    configuration,
    parametrize_with_checks,
)

TRAINING_S = 0.5
"""Seconds the plugin's methods spend "training a model of the plant" (a sleep): 20 times
:data:`~workbench.testing.COST_FLOOR_S`, and hundreds of times what the pseudoinverse that
answers then takes on a standard task, so that an uncharged reuse is far below a twentieth."""

PLUGIN = f'''
"""Methods that keep the clock well and badly: each answers as pseudoinverse does."""

import time

import workbench
from methods.pseudoinverse import Pseudoinverse
from workbench import HistoryRecord, KnownFailure, Method, Solution, recording, register

TRAINING_S = {TRAINING_S}


class Trained(Method):
    """Trains a model of the plant (a sleep), keyed by seed and bounds, then answers as the
    pseudoinverse does (its records stamped on the solve's clock)."""

    reusable = True
    charges = True

    def __init__(self, params=None):
        super().__init__(params)
        self.models_ = {{}}

    def models(self):
        return self.models_

    def setup(self, task):
        workbench.make("pseudoinverse").setup(task)

    def solve(self, task, seed):
        clock = recording()
        key = (seed, task.plant.lower.tobytes(), task.plant.upper.tobytes())
        models = self.models()
        if key not in models:
            began = clock.seconds()
            time.sleep(TRAINING_S)
            models[key] = clock.seconds() - began
        elif self.charges:
            clock.charge(models[key])
        return workbench.make("pseudoinverse").solve(task, seed)


@register("test-charged")
class Charged(Trained):
    """Reuses its model and charges the seconds it took: rows of a fresh instance."""


@register("test-uncharged")
class Uncharged(Trained):
    """Reuses its model and forgets to charge its clock: a reused row costs nothing."""

    charges = False


@register("test-class-cache")
class ClassCache(Trained):
    """Not reusable, but keeps its models in a class attribute, shared by every instance, and
    charges nothing: a second instance's row costs nothing."""

    reusable = False
    charges = False
    shared = {{}}

    def models(self):
        return type(self).shared


class Stamped(Method):
    """The pseudoinverse's answer, its one record stamped by the method itself."""

    def setup(self, task):
        workbench.make("pseudoinverse").setup(task)

    def solve(self, task, seed):
        xs = workbench.make("pseudoinverse").solve(task, seed).x
        return Solution(x=xs, history=[HistoryRecord(1, tuple(xs), self.stamp())])


@register("test-own-clock")
class OwnClock(Stamped):
    """Stamps its record with its own clock, time.time(), not the solve's."""

    def stamp(self):
        return time.time()


@register("test-zero-stamps")
class ZeroStamps(Stamped):
    """Writes its record's seconds itself: 0."""

    def stamp(self):
        return 0.0


@register("test-one-step")
class OneStep(Pseudoinverse):
    """The pseudoinverse, declaring what one iteration a step does on line-b."""

    known_failures = {{
        "line-b": KnownFailure("one Newton iteration a step", max_error=(0.01, 0.03), when={{"max_iterations": 1}})
    }}
'''


@pytest.fixture
def plugin(tmp_path):
    path = tmp_path / "clocks.py"
    path.write_text(PLUGIN)
    return str(path)


@pytest.fixture
def loaded(plugin, isolated_registry):
    registry.load_plugin(plugin)
    return plugin


# --- a configuration ------------------------------------------------------------------------


def test_workbench_check_runs_the_suite_on_the_configuration_set(workbench_main):
    out = workbench_main("check", "pseudoinverse", "--set", "damping=1e-3", "--tasks", "line-a,toy-linear")
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split() == ["task", "meets_constraints", "within_bounds", "deterministic", "solving_again"] + [
        "history",
        "clock",
    ]
    assert lines[-1] == "pseudoinverse[damping=0.001]: 12 passed, 0 failed"


def test_workbench_check_fails_a_configuration_its_defaults_pass_naming_it(workbench_main):
    assert workbench_main("check", "pseudoinverse", "--tasks", "line-b").returncode == 0
    out = workbench_main("check", "pseudoinverse", "--tasks", "line-b", "--set", "max_iterations=1")
    assert out.returncode == 1, out.stdout + out.stderr
    assert (
        "FAIL check_meets_constraints[line-b]: pseudoinverse[max_iterations=1] on line-b: not_satisfied" in out.stdout
    )
    assert out.stdout.splitlines()[-1] == "pseudoinverse[max_iterations=1]: 5 passed, 1 failed"


def test_a_configuration_is_held_to_the_known_failure_declared_for_its_parameters(workbench_main, plugin):
    for extra in ((), ("--set", "max_iterations=1")):  # the defaults satisfy line-b; one iteration fails as declared
        out = workbench_main("--load", plugin, "check", "test-one-step", "--tasks", "line-b", *extra)
        assert out.returncode == 0, out.stdout + out.stderr
    out = workbench_main("--load", plugin, "check", "test-one-step", "--tasks", "line-a", "--set", "max_iterations=1")
    assert out.returncode == 0, out.stdout + out.stderr  # nothing declared there, and it satisfies line-a


@pytest.mark.parametrize(
    "args, words",
    [
        (("--set", "damping=x"), "damping must be float, got 'x'"),
        (("--set", "nope=1"), "method 'pseudoinverse' has no parameter 'nope'"),
        (("--set", "damping"), "--set expects KEY=VALUE, got 'damping'"),
        (("--set", "damping=-1"), "damping must be >= 0"),
    ],
)
def test_a_bad_parameter_is_one_line_with_status_2_before_any_check(workbench_main, args, words):
    out = workbench_main("check", "pseudoinverse", *args, "--tasks", "line-a")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and words in out.stderr, out.stderr


def test_check_method_takes_a_name_with_parameters_an_instance_or_a_pair_alike():
    by_name = check_method("pseudoinverse", ["line-a"], params={"damping": 1e-3})
    assert by_name and all(r.passed for r in by_name)
    assert check_method(make("pseudoinverse", damping=1e-3), ["line-a"]) == by_name
    assert check_method(("pseudoinverse", {"damping": "1e-3"}), ["line-a"]) == by_name  # parsed as --set values


def test_a_configuration_is_its_class_and_parameter_values_whichever_way_given():
    default = configuration("pseudoinverse")
    assert default == configuration(make("pseudoinverse")) == configuration(("pseudoinverse", {"damping": 0.0}))
    assert default.label == "pseudoinverse" and str(default) == "pseudoinverse"
    damped = configuration("pseudoinverse", {"damping": "1e-3", "start": "random"})
    assert damped == configuration(make("pseudoinverse", damping=0.001, start="random"))
    pair = ("pseudoinverse", {"damping": 1e-3, "start": "random"})
    assert damped != default and hash(damped) == hash(configuration(pair))
    assert damped.label == "pseudoinverse[damping=0.001,start=random]"
    assert damped.overrides() == {"damping": 0.001, "start": "random"}
    fresh = damped.make()
    assert fresh.param_dict() == damped.param_dict() and fresh is not damped.make()


def test_an_instance_stands_for_its_class_and_parameters_and_is_never_solved_with():
    instance = make("pseudoinverse", damping=1e-3)
    config = configuration(instance)
    assert isinstance(config, Configuration) and config.cls is type(instance)
    assert config.params == instance.params and config.params is not instance.params
    instance.solve = instance.solve_many = lambda *args: pytest.fail("the checks solved with the instance given")
    check_deterministic(instance, "line-a")


def test_what_a_configuration_cannot_be_is_one_line():
    with pytest.raises(WorkbenchError, match="go with a method's name, not with a Pseudoinverse"):
        check_method(make("pseudoinverse"), ["line-a"], params={"damping": 1e-3})
    with pytest.raises(ParameterError, match="has no parameter 'dampng'"):
        check_method("pseudoinverse", ["line-a"], params={"dampng": 1e-3})
    with pytest.raises(WorkbenchError, match="unknown method 'no-such-method'"):
        configuration(("no-such-method", {}))
    with pytest.raises(WorkbenchError, match="is a name, a \\(name, params\\) pair or a Method instance, got a int"):
        configuration(3)

    class Unregistered(type(make("pseudoinverse"))):
        pass

    Unregistered.name = ""
    with pytest.raises(WorkbenchError, match="Unregistered is not registered"):
        configuration(Unregistered())


def test_parametrize_with_checks_ids_name_the_method_its_parameters_the_task_and_the_check():
    mark = parametrize_with_checks(
        ["pseudoinverse", ("pseudoinverse", {"damping": 1e-3}), make("jacobian-transpose")], tasks=["line-a"]
    ).mark
    names, cases = mark.args
    ids = mark.kwargs["ids"]
    assert names == "check, method, task" and len(ids) == len(set(ids)) == len(cases) == 3 * (len(CHECKS) - 2)
    assert "pseudoinverse-line-a-check_meets_constraints" in ids
    assert "pseudoinverse[damping=0.001]-line-a-check_clock" in ids
    assert "jacobian-transpose-line-a-check_history" in ids
    methods = [method for _, method, _ in cases]
    assert methods[0] == "pseudoinverse"  # a name given stays the name
    assert methods[-1] == configuration("jacobian-transpose")  # an instance becomes its configuration


@parametrize_with_checks([("pseudoinverse", {"damping": 1e-3, "nullspace_gain": 0.1})], tasks=["line-a", "two-arm"])
def test_a_plugin_authors_configuration_passes_the_suite(check, method, task):
    check(method, task)


# --- the clock ------------------------------------------------------------------------------


def test_every_result_column_is_compared_but_the_measured_times_each_with_its_reason():
    assert set(MEASURED) == set(TIME_COLUMNS) - {"shared_by"}  # shared_by is compared: 1 for a row alone
    assert set(BATCH_MEASURED) == set(TIME_COLUMNS)  # ... but between a batch and a row alone
    assert set(TIME_COLUMNS) <= set(RESULT_COLUMNS)
    assert all(len(reason) > 20 for reason in BATCH_MEASURED.values())
    assert "timings of its own" in MEASURED["info"]


def test_a_plugin_that_forgets_to_charge_its_clock_fails_workbench_check(workbench_main, plugin):
    out = workbench_main("--load", plugin, "check", "test-uncharged", "--tasks", "line-a")
    assert out.returncode == 1, out.stdout + out.stderr
    failed = [line for line in out.stdout.splitlines() if line.startswith("FAIL ")]
    assert {line.split("[")[0] for line in failed} == {"FAIL check_reuse", "FAIL check_solving_again"}
    reuse = next(line for line in failed if line.startswith("FAIL check_reuse[line-a]: "))
    assert "test-uncharged on line-a: wall_s is" in reuse and "after the instance solved cyclic-square" in reuse
    assert f"under 1/{COST_RATIO:g} of the first run's" in reuse and "not charged to its clock" in reuse
    assert out.stdout.splitlines()[-1] == "test-uncharged: 5 passed, 2 failed"


def test_the_same_plugin_charging_its_clock_passes(workbench_main, plugin):
    out = workbench_main("--load", plugin, "check", "test-charged", "--tasks", "line-a")
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.splitlines()[-1] == "test-charged: 7 passed, 0 failed"


def test_a_model_kept_across_instances_without_its_charge_fails_check_deterministic(loaded):
    with pytest.raises(AssertionError, match="wall_s is .* between two instances, under 1/20 of the first run's"):
        check_deterministic("test-class-cache", "toy-linear")
    with pytest.raises(AssertionError, match="when the same instance solves again, under 1/20"):
        check_solving_again("test-class-cache", "toy-linear")
    check_clock("test-class-cache", "toy-linear")  # each row alone is charged by the clock
    check_meets_constraints("test-class-cache", "toy-linear")


def test_check_clock_catches_records_stamped_off_the_solves_clock(loaded):
    with pytest.raises(AssertionError, match="the last record's seconds .* exceed the solve's wall_s"):
        check_clock("test-own-clock", "line-a")
    with pytest.raises(AssertionError, match="record 0 has seconds 0.0, not stamped by the solve's clock"):
        check_clock("test-zero-stamps", "line-a")
    check_clock("test-charged", "line-a")
    check_reuse("test-charged", "line-a")


def test_workbench_check_names_the_failing_clock_check(workbench_main, plugin):
    out = workbench_main("--load", plugin, "check", "test-own-clock", "--tasks", "line-a")
    assert out.returncode == 1, out.stdout + out.stderr
    assert "FAIL check_clock[line-a]: test-own-clock on line-a: the last record's seconds" in out.stdout
    assert out.stdout.splitlines()[-1] == "test-own-clock: 5 passed, 1 failed"
