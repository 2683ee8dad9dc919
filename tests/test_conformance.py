"""Every registered method on every standard task: constraints met, bounds kept, deterministic."""

from __future__ import annotations

import pytest

from conformance import CHECKS
from workbench import available, standard_task_names

CASES = [(check, method, task) for method in available() for task in standard_task_names()
         for check in CHECKS]


@pytest.mark.parametrize("check, method, task", CASES,
                         ids=[f"{c.__name__}[{m}-{t}]" for c, m, t in CASES])
def test_conformance(check, method, task):
    check(method, task)
