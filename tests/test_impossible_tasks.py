"""Impossible and degenerate tasks: every method answers honestly, never with NaN or an exception."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robots
from workbench import available, make, run
from workbench.model.constraints import TargetConstraint
from workbench.model.functions import Components
from workbench.model.plants import LinearPlant
from workbench.model.task import ArticulatoryConstraint, Sequence, Task

METRIC_COLUMNS = ("max_error", "rms_error", "smoothness", "smoothness_joint", "objective")


def targets(*rows):
    return tuple(TargetConstraint.build(np.array(r, dtype=float)) for r in rows)


def impossible_tasks() -> dict[str, tuple[Task, float | None]]:
    """name: (task, the least error any solution must have, or None where it may be met)."""
    arm, two_link = robots.load("manipulator-1"), robots.load("planar-2link")
    toy = LinearPlant([[1, 1, 0], [0, 1, 1]], 0.0, 1.0)
    caps = ArticulatoryConstraint(Components([0, 1]), TargetConstraint.build([0.2, 0.2], kinds=["le", "le"]))
    return {
        # the tip reaches at most 0.5 (base) + 0.4 (links) = 0.9 from the origin along x
        "unreachable": (Task("unreachable", arm, (Sequence("s", targets([2.0, 0.0], [0.3, 0.0])),)), 2.0 - 0.9),
        # x1 + x2 = 1.6 while x1 <= 0.2 and x2 <= 0.2: short by 1.2 at least
        "contradictory": (
            Task("contradictory", toy, (Sequence("s", targets([1.6, np.nan], [np.nan, 0.4])),), constraints=(caps,)),
            None,
        ),
        # the tip on the workspace boundary: base at its bound, arm fully stretched (singular)
        "boundary": (Task("boundary", arm, (Sequence("s", targets([0.3, 0.0], [0.9, 0.0])),)), None),
        # planar-2link stretched along +y: theta_1 = pi/2 (x1 = 1, where d asin / dx is infinite)
        # and theta_2 = 0 (x2 = -1): every unit on a bound
        "units-at-bounds": (Task("units-at-bounds", two_link, (Sequence("s", targets([0.6, 0.3], [0.0, 0.9])),)), None),
    }


CASES = [(m, t) for m in available() if not m.startswith("test-") for t in impossible_tasks()]  # no test doubles
SLOW = {("direct-inverse", "units-at-bounds")}
"""Marked ``slow``: about 12 s on two quiet cores (its training set on the bounds)."""


@pytest.mark.parametrize(
    "method, name",
    [pytest.param(m, t, id=f"{m}-{t}", marks=[pytest.mark.slow] if (m, t) in SLOW else []) for m, t in CASES],
)
def test_impossible_tasks_get_honest_rows(method, name):
    task, least_error = impossible_tasks()[name]
    result = run(make(method), task, seed=0)  # never raises
    row = result.row()
    assert row["status"] in ("satisfied", "not_satisfied", "failed")
    if row["status"] == "failed":
        assert row["message"], "a failed row says why"
        return
    for column in METRIC_COLUMNS:
        assert math.isfinite(row[column]), f"{column} is {row[column]}"
    if name == "contradictory":
        assert row["status"] == "not_satisfied" and row["max_error"] > 0.5
    if least_error is not None:
        assert row["status"] == "not_satisfied" and row["max_error"] >= least_error - 1e-6
    x = np.vstack(result.solution.x)
    assert np.all(np.isfinite(x))
