"""The summary's first screen: the two-sentence reading computed from the leaderboard's numbers
(hand-made boards: ties, a control, a method with no satisfied row, a single method), the legend
of one line per column, the controls left out of the common tasks, who misses where, and the
folder's record of its controls (methods.json)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from test_standings import NO_REFERENCES, table

from workbench.errors import WorkbenchError
from workbench.interface.method import Method
from workbench.interface.registry import get, load_plugin, register
from workbench.reports.summary import FASTEST, LEADERBOARD_COLUMNS, reading, summary_markdown, write_summary
from workbench.running.study import MethodSpec, Study
from workbench.running.study_runner import method_records, run_study
from workbench.store.method_records import (
    METHODS,
    METHODS_FORMAT,
    MethodRecord,
    controls,
    read_method_records,
    write_method_records,
)

load_plugin("study_methods")

BOARD_COLUMNS = ["label", "rows", "satisfied", "common_ratio", "smoothness_ratio", "seconds_to_tol", "known_failures"]


def board(*rows) -> pd.DataFrame:
    """A leaderboard by hand: per label its rows, satisfied rows, common ratio, ratio over all
    satisfied rows, seconds to tol and known-failure tasks."""
    frame = pd.DataFrame(list(rows), columns=BOARD_COLUMNS)
    return frame.assign(share_satisfied=frame["satisfied"] / frame["rows"], failed=0, wall_s=0.1, batched=False)


NAN = float("nan")


def test_the_reading_names_the_smoothest_on_the_common_tasks_and_the_fastest():
    b = board(
        ("plan", 10, 10, 1.0, 1.0, 0.02, 0),
        ("newton", 10, 10, 2.61, 2.5, 0.0008, 0),
        ("learner", 10, 8, 1.3, 2.0, 1.5, 1),
    )
    text = reading(b, ["t1", "t2", "t3"], {})
    assert text == (
        "On the 3 common tasks, plan is the smoothest (1 × the best-known smoothness); newton is the fastest to "
        f"tolerance (0.0008 s, {FASTEST}). No method is declared a control; the lowest "
        "share of rows satisfied, 80%, is learner's (8 of 10)."
    )
    assert text.count(". ") == 1 and text.endswith(".")  # two sentences


def test_methods_that_print_the_same_are_named_together():
    b = board(
        ("a", 4, 4, 3.571, 3.571, 0.0011, 0),  # prints 3.57, as b does: the page cannot tell them apart
        ("b", 4, 4, 3.5704, 3.5704, 0.00112, 0),  # 0.00112: prints apart from a's 0.0011
        ("c", 4, 4, 3.58, 3.58, 0.0011, 0),
    )
    text = reading(b, ["t"], {})
    assert text.startswith("On the 1 common task, a and b are the smoothest (3.57 × the best-known smoothness); ")
    assert "a and c are the fastest to tolerance (0.0011 s," in text
    assert text.endswith("No method is declared a control; every method satisfies every row.")


def test_a_control_is_not_compared_and_the_reading_says_where_it_sits():
    b = board(
        ("control", 18, 4, 0.9, 0.9, 0.0001, 7),  # smoother and faster on the little it satisfies
        ("trajopt", 18, 18, 1.0, 1.0, 0.013, 0),
        ("pseudoinverse", 18, 18, 2.6, 2.6, 0.00075, 0),
        ("learner", 18, 16, 1.3, 2.0, 0.99, 1),
    )
    text = reading(b, ["t"] * 8, {"control": "the negative control"})
    assert "trajopt is the smoothest (1 ×" in text and "pseudoinverse is the fastest to tolerance (0.00075 s" in text
    assert text.endswith(
        "The control control satisfies 4 of 18 rows (22%, against 89% to 100% for the other methods) and declares "
        "known failures on 7 tasks."
    )


def test_a_method_with_no_satisfied_row_is_named_when_it_leaves_no_common_task():
    b = board(("a", 4, 4, NAN, 1.2, 0.01, 0), ("b", 4, 0, NAN, NAN, NAN, 0))
    text = reading(b, [], {}, recorded=False)
    assert text == (
        "No task is satisfied by every method but the controls (b satisfies none), so smoothness is compared on no "
        f"common task; a is the fastest to tolerance (0.01 s, {FASTEST}). This folder "
        "records no controls; the lowest share of rows satisfied, 0%, is b's (0 of 4)."
    )


def test_a_single_method_and_a_page_of_controls_alone():
    only = board(("a", 4, 3, 1.25, 1.25, 0.5, 1))
    assert reading(only, ["t1"], {}) == (
        "a is the only method compared: at 1.25 × the best-known smoothness on the 1 task it satisfies, 0.5 s to "
        f"tolerance ({FASTEST}). No method is declared a control; the lowest share of "
        "rows satisfied, 75%, is a's (3 of 4)."
    )
    nothing = board(("a", 4, 0, NAN, NAN, NAN, 0))
    assert reading(nothing, [], {}).startswith("a is the only method compared: satisfying no task, never within")
    controls_only = reading(only, ["t1"], {"a": "a control"})
    assert controls_only == (
        "Every method is a control, so none is compared. The control a satisfies 3 of 4 rows (75%) and declares "
        "known failures on 1 task."
    )


def _line(text: str, start: str) -> list[str]:
    line = next(line for line in text.splitlines() if line.startswith(start))
    return [cell.strip() for cell in line.strip("|").split("|")]


def test_the_page_leaves_a_control_out_of_the_common_tasks_and_says_so():
    """In the hand-made table c satisfies nothing, so no task is common; declared a control, it
    leaves t1 and t2 common to a and b."""
    rows = table()
    before = summary_markdown(rows, "", NO_REFERENCES, {})
    assert "Common tasks (0): none. Controls: none (no method of the study declares itself one)." in before
    text = summary_markdown(rows, "", NO_REFERENCES, {"c": "satisfies nothing, on purpose"})
    assert "Common tasks (2): t1, t2. Controls, left out of the common tasks: c, satisfies nothing, on purpose." in text
    header = _line(text, "| method |")
    assert header[2] == "smoothness × best, 2 common tasks" and header[-2:] == ["failed rows", "known failures"]
    assert _line(text, "| c (control) |")[-2:] == ["1", "0 of 2 tasks"]  # rows, then tasks: each says its unit
    assert _line(text, "| b |")[-1] == "1 of 2 tasks"
    assert "The control c satisfies 0 of 2 rows (0%, against 67% to 100% for the other methods)." in text
    old = summary_markdown(rows, "", NO_REFERENCES)  # a folder without methods.json
    assert "Controls: none recorded (the folder has no methods.json" in old and "This folder records no controls" in old


def test_one_legend_line_per_column_says_which_way_is_better():
    text = summary_markdown(table(), "", NO_REFERENCES, {})
    legend = [line for line in text[: text.index("## Per task")].splitlines() if line.startswith("- **")]
    assert len(legend) == len(LEADERBOARD_COLUMNS) - 1  # every column but the method's
    for line in legend:
        assert any(word in line for word in ("lower is better", "higher is better", "declared, not measured")), line
    assert 'Definitions: docs/summary.md, "The leaderboard"' in text
    assert 'Definitions: docs/summary.md, "The task tables"' in text
    assert len(text[: text.index("## t1")].split()) < 900  # no paragraph of definitions left on the page


def test_who_misses_where():
    text = summary_markdown(table(), "", NO_REFERENCES, {"c": "a control"})
    block = text[text.index("Where rows are not satisfied") : text.index("## Per task")]
    assert "- b: 1/2 (known failure) on t1" in block
    assert "- c (control): 0/1 (1 failed) on t1; 0/1 on t2" in block
    assert "- every row satisfied: a" in block


def test_method_records_round_trip_and_merge(tmp_path):
    assert read_method_records(tmp_path) is None  # an older folder: no record
    write_method_records(tmp_path, {"b": MethodRecord(("m",)), "a": MethodRecord(("n",), "a control")})
    first = (tmp_path / METHODS).read_bytes()
    write_method_records(tmp_path, {"a": MethodRecord(("n",), "a control"), "b": MethodRecord(("m",))})
    assert (tmp_path / METHODS).read_bytes() == first  # the same records, the same bytes
    write_method_records(tmp_path, {"c": MethodRecord(("m",), "another")})  # a run of one label keeps the others
    records = read_method_records(tmp_path)
    assert list(records) == ["a", "b", "c"] and controls(records) == {"a": "a control", "c": "another"}
    write_method_records(tmp_path, {"a": MethodRecord(("n",))})  # the latest declaration is the one shown
    assert controls(read_method_records(tmp_path)) == {"c": "another"}
    write_method_records(tmp_path, {"b": MethodRecord(("m",))}, fresh=True)
    assert list(read_method_records(tmp_path)) == ["b"]
    data = json.loads((tmp_path / METHODS).read_text())
    (tmp_path / METHODS).write_text(json.dumps({**data, "format": METHODS_FORMAT + 1}))
    assert read_method_records(tmp_path) is None and controls(None) == {}


def test_direct_inverse_is_the_declared_control_and_a_control_is_a_line():
    assert get("direct-inverse").control.startswith("the negative control of footnote 2")
    assert get("pseudoinverse").control == ""
    records = method_records([MethodSpec("direct-inverse"), MethodSpec("pseudoinverse", {"damping": 0.1}, "pi")])
    assert records == {
        "direct-inverse": MethodRecord(("direct-inverse",), get("direct-inverse").control),
        "pi": MethodRecord(("pseudoinverse",)),
    }
    for bad in (True, "two\nlines"):
        with pytest.raises(WorkbenchError, match="control must be a one-line string"):
            register("test-bad-control")(type("BadControl", (Method,), {"control": bad, "solve": lambda s, t, n: 0}))


def test_a_study_records_its_controls_and_the_summary_reads_them(tmp_path):
    study = Study(
        "controlled",
        "",
        tasks=("toy-linear",),
        seeds=1,
        methods=(MethodSpec("pseudoinverse"), MethodSpec("test-control")),
    )
    run_study(study, tmp_path, quiet=True, reports=write_summary)
    assert controls(read_method_records(tmp_path)) == {"test-control": get("test-control").control}
    text = (tmp_path / "summary.md").read_text()
    assert "| test-control (control) |" in text and "Common tasks (1): toy-linear." in text
    assert math.isfinite(float(_line(text, "| pseudoinverse |")[2].split()[0]))  # compared on toy-linear
    assert np.isnan(float(_line(text, "| test-control (control) |")[2].split()[0].replace("–", "nan")))
    written = (tmp_path / "summary.md").read_bytes()
    (tmp_path / METHODS).unlink()  # as an older folder: no controls, and the page says so
    write_summary(tmp_path)
    assert "Common tasks (0): none. Controls: none recorded" in (tmp_path / "summary.md").read_text()
    run_study(study, tmp_path, quiet=True, reports=write_summary)  # a resume records them again
    assert (tmp_path / "summary.md").read_bytes() == written


def test_the_summary_names_each_tasks_own_length_unit(tmp_path, monkeypatch):
    """A folder of a paper arm's task and a URDF robot's: each task's errors in its own unit, as
    its figures have them (metres for the Panda, workspace units for line-a), and the legend
    names no unit of its own."""
    from workbench.reports import summary
    from workbench.store.task_records import write_task_records

    write_task_records(tmp_path, ["line-a", "panda-circle"])
    rows = table().replace({"task": {"t1": "line-a", "t2": "panda-circle"}}).assign(code="c", method_version="1")
    monkeypatch.setattr(summary, "read_table", lambda folder, name: rows)
    monkeypatch.setattr(summary, "read_runs", lambda folder: [])
    text = write_summary(tmp_path).read_text()
    legend, line_a, panda = text.split("\n## line-a\n")[0], *text.split("\n## line-a\n")[1].split("\n## panda-circle\n")
    assert "Max errors in workspace units." in line_a and "Max errors in m." not in line_a
    assert "Max errors in m." in panda and "workspace units" not in panda.split("\n## ")[0]
    assert "workspace units" not in legend
