"""The learner's rows as recorded before issue 27 (``tests/learner_baseline.py``; the paper's rows
re-recorded once for issue 28's protocol): the paper's preset, the defaults and compare-robots-like
settings give the same recall, errors and trials, whatever options were added beyond the paper since."""

import json

import numpy as np
import pytest
from learner_baseline import CASES, FILE, measure

RECORDED = json.loads(FILE.read_text())


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_learner_gives_the_rows_recorded_before_its_options_beyond_the_paper(case):
    now = measure(*CASES[case])
    assert len(now) == len(RECORDED[case])
    for seed, (row, then) in enumerate(zip(now, RECORDED[case])):
        assert row["trials"] == then["trials"], f"{case}, seed {seed}"
        for x, x_then in zip(row["x"], then["x"]):
            np.testing.assert_allclose(x, x_then, rtol=0, atol=1e-12, err_msg=f"{case}, seed {seed}")
        assert row["max_error"] == pytest.approx(then["max_error"], rel=1e-9, abs=1e-12)
        assert row["smoothness"] == pytest.approx(then["smoothness"], rel=1e-9, abs=1e-12)
