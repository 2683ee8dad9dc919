"""The paper's dynamics studies at reduced size (3 seeds, ``quick``): each asserts its claim as
we measure it, and that its files are written.

paper-fig19 (paper-interference: test_paper_g_fig10_interference.py; paper-fig14-15 and paper-fig16-17:
test_paper_g_fig14_fig16.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
from shared import PAPER_SEEDS

SEEDS = PAPER_SEEDS


def _run(paper_run, name: str) -> tuple[dict, pd.DataFrame, Path]:
    """Study ``name`` at reduced size (run once per test run, :class:`shared.PaperRun`): its
    record, rows and folder, with the files it must have written."""
    record, folder = paper_run.study(name)
    for written in ("results.csv", "measures.csv", "finding.json", "summary.md"):
        assert (folder / written).stat().st_size > 0, written
    assert json.loads((folder / "finding.json").read_text())["seeds"] == SEEDS
    figures = list((folder / "figures").iterdir())
    assert {p.suffix for p in figures} >= {".png", ".svg"}
    assert "**Verdict:**" in (folder / "summary.md").read_text()
    return record, pd.read_csv(folder / "results.csv"), folder


def test_fig19_obvious_assignment_and_free_endpoint_coarticulates(paper_run):
    record, rows, folder = _run(paper_run, "paper-fig19")
    assert rows.obvious.all() and rows.satisfied.all()
    # Random postures put it a median 0.36 (5th percentile 0.22) from those buttons, the neutral
    # posture 0.16.
    assert (rows.free_nearest_mean < 0.15).all()
    assert not (folder / "ablations.csv").exists()
