"""The per-step methods' rows as recorded before the ``StepwiseMethod`` base class
(``tests/stepwise_baseline.py``): ``pseudoinverse`` and ``jacobian-transpose``, their defaults and
one other parameter set each, give the same recall, history, repeated performances, iterations
and metrics, bit for bit (timing aside), on every standard and robot task recorded."""

import json
import math

import pytest
from stepwise_baseline import CASES, FILE, METRICS, measure, tasks

from workbench import robot_task_names

RECORDED = json.loads(FILE.read_text())


def _same(now, then) -> bool:
    """Equal, NaN equal to NaN (``drift`` of a task with no cyclic sequence)."""
    if isinstance(now, float) and isinstance(then, float) and math.isnan(now) and math.isnan(then):
        return True
    return now == then


LONG = set(robot_task_names()) | {"two-arm"}
"""Tasks whose cases take seconds each (the robots' Pinocchio kinematics, and the two-armed plant's
buttons, which take the per-step methods' Python path): marked slow, run by CI's slow set."""


@pytest.mark.parametrize(
    "case, task",
    [
        pytest.param(case, task, marks=pytest.mark.slow) if task in LONG else (case, task)
        for case in sorted(CASES)
        for task in tasks(case)
    ],
)
def test_the_stepwise_methods_give_the_rows_recorded_before_the_base_class(case, task):
    now, then = measure(*CASES[case], task), RECORDED[case][task]
    assert len(now) == len(then)
    for seed, (row, before) in enumerate(zip(now, then)):
        assert set(row) == set(before)
        for key in row:
            if key in METRICS:
                assert _same(row[key], before[key]), f"{case}, {task}, seed {seed}: {key}"
            else:
                assert row[key] == before[key], f"{case}, {task}, seed {seed}: {key}"
