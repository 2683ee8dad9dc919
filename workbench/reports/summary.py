"""``summary.md``: the leaderboard, then per task the methods side by side, from the folder's files
alone (``results.csv``, ``runs.jsonl``, ``tasks.json``, ``methods.json``).

The first screen answers who is smoothest, who is fastest and who fails where: a reading of two
sentences computed from the leaderboard's numbers (:func:`reading`), the leaderboard with a
legend of one line per column (:data:`LEADERBOARD_COLUMNS`, the one place that maps the board's
columns to headers and legends), the common tasks and the controls left out of them
(:attr:`workbench.interface.method.Method.control`, recorded in ``methods.json``), and per method
the tasks where its rows are not satisfied (:func:`misses`). The columns' full definitions are in
docs/summary.md, not on the page.

Each figure of the task tables is the median over seeds with a 95% bootstrap interval of the
median (2000 resamples of the seeds, a fixed generator, so the same rows give the same summary).
The page names the date, the CPU, the package versions and the git commit of the runs that
computed the rows, and how many rows each code (package version and commit) and each method
version computed (:mod:`workbench.store.provenance`), so the same files give the same page.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.files import write_text
from workbench.reports.profiles import profiles_section
from workbench.reports.standings import (
    REPORTED,
    best_known,
    charged_note,
    common_tasks,
    leaderboard,
    reported,
    row_time_limit,
    satisfied,
    smoothness_ratios,
)
from workbench.running.study import FIGURES
from workbench.store.method_records import controls as control_labels
from workbench.store.method_records import read_method_records
from workbench.store.provenance import code_sentence, runs_paragraph
from workbench.store.results_io import read_runs, read_table

RESAMPLES = 2000


def bootstrap_median(values: np.ndarray, resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float, float]:
    """Median of ``values`` (NaN dropped) and the 2.5 and 97.5 percentiles of its bootstrap."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return (np.nan, np.nan, np.nan)
    if values.size == 1:
        return (float(values[0]), np.nan, np.nan)
    rng = np.random.default_rng(seed)
    medians = np.median(rng.choice(values, (resamples, values.size), replace=True), axis=1)
    low, high = np.percentile(medians, [2.5, 97.5])
    return (float(np.median(values)), float(low), float(high))


def _format(stat: tuple[float, float, float], style: str) -> str:
    median, low, high = stat
    if not np.isfinite(median):
        return "–"
    fmt = (lambda v: f"{v:.2e}") if style == "e" else (lambda v: f"{v:.4g}")
    if not np.isfinite(low) or fmt(low) == fmt(high):  # one value, or an interval too narrow to print
        return fmt(median)
    return f"{fmt(median)} [{fmt(low)}, {fmt(high)}]"


def setup_table(results: pd.DataFrame) -> str:
    """Per method, the one-time setup its rows paid (imports, compilation, cached builds: not
    in their wall time), in all and at most in one row."""
    lines = ["| method | rows | setup in all (s) | largest in one row (s) |", "|---|---:|---:|---:|"]
    for label, group in results.groupby("label", sort=False):
        lines.append(f"| {label} | {len(group)} | {group['setup_s'].sum():.3g} | {group['setup_s'].max():.3g} |")
    return "\n".join(lines)


def _g(value: float, digits: int = 3) -> str:
    return f"{value:.{digits}g}" if np.isfinite(value) else "–"


LEADERBOARD_DEFINITIONS = 'Definitions: docs/summary.md, "The leaderboard", in the edof-workbench repository.'
TASK_DEFINITIONS = 'Definitions: docs/summary.md, "The task tables", in the edof-workbench repository.'
REPORTED_DEFINITIONS = 'Definitions: docs/summary.md, "What the methods report", in the edof-workbench repository.'
"""Where the page's columns are defined in full (its legends say each in a line)."""


@dataclass(frozen=True)
class Page:
    """What the leaderboard's cells, legend and reading need beside a row of the board.

    Attributes:
        common: The common tasks (:func:`workbench.reports.standings.common_tasks`: the controls left out).
        controls: Label -> what it is a control for (:mod:`workbench.store.method_records`).
        recorded: Whether the folder records its labels' controls at all (``methods.json``).
        tasks: Label -> how many tasks it has rows on.
        time_limit: The row time limit (s) an unsatisfied row is charged at
            (:func:`workbench.reports.standings.row_time_limit`).
        limit_phrase: That limit as the page names it (where it comes from).
    """

    common: list[str]
    controls: dict[str, str]
    recorded: bool
    tasks: dict[str, int]
    time_limit: float = float("nan")
    limit_phrase: str = "the row time limit"


@dataclass(frozen=True)
class Column:
    """A leaderboard column: its header (``{common}``: the number of common tasks), its cell for
    a row of :func:`workbench.reports.standings.leaderboard`, and its legend line (what it is, its
    unit, which way is better)."""

    header: str
    cell: Callable[[Any, Page], str]
    legend: str


def _method_cell(r: Any, page: Page) -> str:
    return r.label + (" (control)" if r.label in page.controls else "")


def _known_cell(r: Any, page: Page) -> str:
    return f"{r.known_failures} of {page.tasks[r.label]} tasks"


LEADERBOARD_COLUMNS: tuple[Column, ...] = (
    Column("method", _method_cell, ""),
    Column(
        "satisfied",
        lambda r, page: f"{r.satisfied}/{r.rows} ({_percent(r.share_satisfied)})",
        "rows (task × seed) within tolerance at every step with the postures in bounds, of the method's rows; "
        "higher is better.",
    ),
    Column(
        "smoothness × best, {common} common tasks",
        lambda r, page: f"{_g(r.common_ratio)} ({r.common_rows})",
        "smoothness (½ Σ |x_i − x_{i−1}|², articulatory units²) over the task's best-known, geometric mean over the "
        "satisfied rows (counted in brackets) of the common tasks, which every method but the controls satisfies "
        "at least once; 1 = the smoothest known (below 1: smoother than a stated optimum, within the slack its "
        "tolerance leaves); lower is better.",
    ),
    Column(
        "smoothness × best, all satisfied rows",
        lambda r, page: f"{_g(r.smoothness_ratio)} ({r.satisfied})",
        "the same over all its satisfied rows, on whichever tasks it satisfies; lower is better.",
    ),
    Column(
        "seconds to tol, charged",
        lambda r, page: _g(r.seconds_to_tol),
        "seconds from the start of `solve` to the first answer within tolerance, geometric mean (shift 1 ms) over "
        "all the method's rows, a row that is not satisfied counted at the row time limit; lower is better.",
    ),
    Column(
        "seconds to tol, satisfied rows",
        lambda r, page: _g(r.seconds_to_tol_satisfied),
        "the same over the satisfied rows alone (a method that fails fast is not charged here); lower is better.",
    ),
    Column(
        "wall time (s), charged",
        lambda r, page: _g(r.wall_s) + (" (batch share)" if r.batched else ""),
        "seconds in `solve`, geometric mean (shift 1 ms) over all the method's rows, a row that is not satisfied "
        "counted at the row time limit; batch share: seeds solved together share their batch's time; lower is "
        "better.",
    ),
    Column(
        "wall time (s), satisfied rows",
        lambda r, page: _g(r.wall_s_satisfied),
        "the same over the satisfied rows alone; lower is better.",
    ),
    Column(
        "failed rows",
        lambda r, page: str(r.failed),
        "rows without a trajectory (the method raised, broke its contract or ran past the time limit; charged "
        "the limit in the charged times); lower is better.",
    ),
    Column(
        "known failures",
        _known_cell,
        "tasks (not rows), of those it ran, that the method declares it does not satisfy; declared, not measured.",
    ),
)
"""The leaderboard, column by column: the one place that maps the board's columns to headers and
legend lines."""

ORDER = (
    "Order: share satisfied (highest first), then smoothness × best over all satisfied rows as printed (3 "
    "digits), then charged wall time."
)
"""How :func:`workbench.reports.standings.leaderboard` sorts, as the page says it."""

FASTEST = "geometric mean over all its rows, each one not satisfied charged the row time limit"
"""How the reading qualifies the fastest method's seconds to tolerance (as its column is computed)."""


def _count(n: int, unit: str) -> str:
    """``"1 task"``, ``"7 tasks"``."""
    return f"{n} {unit}{'' if n == 1 else 's'}"


def _names(names: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _leaders(board: pd.DataFrame, column: str) -> tuple[list[str], str]:
    """The labels with the least finite ``column`` as printed (3 significant digits: ties are what
    the page shows equal), and that value as printed; ``([], "")`` if none is finite."""
    finite = board[np.isfinite(board[column].astype(float))]
    if finite.empty:
        return [], ""
    least = _g(float(finite[column].min()))
    return [r.label for r in finite.itertuples() if _g(float(getattr(r, column))) == least], least


def reading(board: pd.DataFrame, common: list[str], controls: Mapping[str, str], recorded: bool = True) -> str:
    """Two sentences from the numbers of ``board`` (:func:`workbench.reports.standings.leaderboard`): which methods (not
    controls) are the smoothest on the ``common`` tasks and the fastest to tolerance, ties as
    printed named together; then where the controls sit (their share satisfied against the
    others'), or, with none, which method satisfies the fewest rows."""
    compared = board[~board["label"].isin(list(controls))]
    return f"{_first_sentence(compared, common)} {_second_sentence(board, compared, controls, recorded)}"


def _first_sentence(compared: pd.DataFrame, common: list[str]) -> str:
    if compared.empty:
        return "Every method is a control, so none is compared."
    fastest, seconds = _leaders(compared, "seconds_to_tol")
    fast = (
        f"{_names(fastest)} {'is' if len(fastest) == 1 else 'are'} the fastest to tolerance ({seconds} s, {FASTEST})"
        if fastest
        else "no method reaches tolerance"
    )
    smoothest, ratio = _leaders(compared, "common_ratio")
    if len(compared) == 1:
        only = compared.iloc[0]
        smooth = (
            f"at {_g(float(only['common_ratio']))} × the best-known smoothness on the {_count(len(common), 'task')} it "
            "satisfies"
            if common
            else "satisfying no task"
        )
        tol = f"{seconds} s to tolerance ({FASTEST})" if fastest else "never within tolerance"
        return f"{only['label']} is the only method compared: {smooth}, {tol}."
    if not common:
        none = [r.label for r in compared.itertuples() if r.satisfied == 0]
        why = (
            f" ({_names(none)} satisfies none)" if len(none) == 1 else f" ({_names(none)} satisfy none)" if none else ""
        )
        return (
            f"No task is satisfied by every method but the controls{why}, so smoothness is compared on no common "
            f"task; {fast}."
        )
    verb = "is" if len(smoothest) == 1 else "are"
    return (
        f"On the {_count(len(common), 'common task')}, {_names(smoothest)} {verb} the smoothest "
        f"({ratio} × the best-known smoothness); {fast}."
    )


def _percent(share: float) -> str:
    return f"{100 * share:.0f}%"


def _second_sentence(board: pd.DataFrame, compared: pd.DataFrame, controls: Mapping[str, str], recorded: bool) -> str:
    rows = board[board["label"].isin(list(controls))]
    if len(rows):
        shares = list(dict.fromkeys(_percent(v) for v in sorted(compared["share_satisfied"])))
        others = (
            ""
            if not shares
            else f", against {shares[0]} for the other methods"
            if len(shares) == 1
            else f", against {shares[0]} to {shares[-1]} for the other methods"
        )
        each = [
            f"{r.label} satisfies {r.satisfied} of {r.rows} rows ({_percent(r.share_satisfied)}{others})"
            + (f" and declares known failures on {_count(r.known_failures, 'task')}" if r.known_failures else "")
            for r in rows.itertuples()
        ]
        return f"The control{'s' if len(each) > 1 else ''} {'; '.join(each)}."
    none = "No method is declared a control" if recorded else "This folder records no controls"
    least = compared["share_satisfied"].min()
    if least == 1:
        return f"{none}; every method satisfies every row."
    fewest = [f"{r.label}'s ({r.satisfied} of {r.rows})" for r in compared.itertuples() if r.share_satisfied == least]
    return f"{none}; the lowest share of rows satisfied, {_percent(least)}, is {_names(fewest)}."


def _headers(page: Page) -> list[str]:
    return [column.header.format(common=len(page.common)) for column in LEADERBOARD_COLUMNS]


def leaderboard_table(board: pd.DataFrame, page: Page) -> str:
    """The leaderboard (:func:`workbench.reports.standings.leaderboard`) as Markdown, best first."""
    headers = _headers(page)
    lines = ["| " + " | ".join(headers) + " |", "|---|" + "---:|" * (len(headers) - 1)]
    for r in board.itertuples():
        lines.append("| " + " | ".join(column.cell(r, page) for column in LEADERBOARD_COLUMNS) + " |")
    return "\n".join(lines)


def _listed(board: pd.DataFrame, page: Page) -> tuple[list[str], dict[str, str]]:
    """The labels in the leaderboard's order, and each as its method cell shows it (the controls
    marked), for the tables below it."""
    return list(board["label"]), {r.label: _method_cell(r, page) for r in board.itertuples()}


def leaderboard_legend(page: Page) -> str:
    """One line per column of the leaderboard (but the method's), then how its times are charged,
    its order and where it is defined in full."""
    legend = [f"- **{h}**: {c.legend}" for h, c in zip(_headers(page), LEADERBOARD_COLUMNS) if c.legend]
    return "\n".join(
        ["The columns:", "", *legend, "", charged_note(page.limit_phrase), "", f"{ORDER} {LEADERBOARD_DEFINITIONS}"]
    )


def controls_line(page: Page) -> str:
    """Which labels are controls, left out of the common tasks; or that none is (or that the
    folder does not say)."""
    common = f"Common tasks ({len(page.common)}): {', '.join(page.common) or 'none'}."
    if not page.recorded:
        return (
            f"{common} Controls: none recorded (the folder has no methods.json, an older workbench's), so every "
            "method counts in the common tasks."
        )
    if not page.controls:
        return f"{common} Controls: none (no method of the study declares itself one)."
    each = "; ".join(f"{label}, {what}" for label, what in page.controls.items())
    return f"{common} Controls, left out of the common tasks: {each}."


def misses(results: pd.DataFrame, page: Page) -> str:
    """Who fails where: per label with a task on which some row is not satisfied, those tasks
    grouped by what the task table's satisfied cell says; then the labels that miss nowhere."""
    lines, clean = [], []
    for label, group in results.groupby("label", sort=False):
        cells: dict[str, list[str]] = {}
        for task, rows in group.groupby("task", sort=False):
            if not satisfied(rows).all():
                cells.setdefault(_satisfied_cell(rows), []).append(str(task))
        name = label + (" (control)" if label in page.controls else "")
        if cells:
            lines.append(f"- {name}: " + "; ".join(f"{cell} on {', '.join(tasks)}" for cell, tasks in cells.items()))
        else:
            clean.append(name)
    if clean:
        lines.append(f"- every row satisfied: {', '.join(clean)}")
    return "\n".join(["Where rows are not satisfied (satisfied/rows per task):", "", *lines])


def _satisfied_cell(group: pd.DataFrame) -> str:
    count = int(satisfied(group).sum())
    failed = int((group["status"] == "failed").sum())
    known = group["known_failure"]
    return (
        f"{count}/{len(group)}"
        + (f" ({failed} failed)" if failed else "")
        + (" (known failure)" if (known != "").any() else "")
    )


def _wall_cell(group: pd.DataFrame) -> str:
    """Median wall time per row with its interval; for rows that share a batch's time, the
    batch's seconds and how many rows share them (an interval of equal shares would say nothing)."""
    shared = int(group["shared_by"].max())
    if shared > 1:
        batch = group["wall_s"] * group["shared_by"]
        each = _g(float(group["wall_s"].median()), 4)
        return f"{_g(float(batch.median()), 4)} per batch of {shared} seeds ({each} each)"
    return _format(bootstrap_median(group["wall_s"]), "g")


def _plural(count: str, unit: str) -> str:
    """``"2 iterations"``, ``"1 iteration"``; ``"–"`` where there is no count."""
    return "–" if count == "–" else f"{count} {unit}" + ("" if count == "1" else "s")


def task_table(rows: pd.DataFrame, best: pd.DataFrame) -> str:
    """The Markdown table of one task's rows: one line per method label."""
    ratios = smoothness_ratios(rows, best)
    lines = [
        "| method | " + " | ".join(header for header, _ in TASK_COLUMNS) + " |",
        "|---|" + "---:|" * len(TASK_COLUMNS),
    ]
    for label, group in rows.groupby("label", sort=False):
        ran = group[group["status"] != "failed"]
        good, bad = ran[satisfied(ran)], ran[~satisfied(ran)]
        iterations = _format(bootstrap_median(group["iterations_to_tol"]), "g")
        lines.append(
            f"| {label} | {_satisfied_cell(group)} "
            f"| {_format(bootstrap_median(good['smoothness']), 'g')} "
            f"| {_g(float(ratios[good.index].median()) if len(good) else np.nan)} "
            f"| {_format(bootstrap_median(good['max_error']), 'e')} "
            f"| {_format(bootstrap_median(bad['max_error']), 'e')} "
            f"| {_format(bootstrap_median(bad['smoothness']), 'g')} "
            f"| {_plural(iterations, '/'.join(sorted(set(group['unit']))))} "
            f"| {_format(bootstrap_median(group['seconds_to_tol']), 'g')} "
            f"| {_wall_cell(group)} |"
        )
    return "\n".join(lines)


def continuity_table(rows: pd.DataFrame) -> str:
    """The Markdown table of one task's continuity columns: per method label, the medians (with
    their bootstrap intervals) over the rows that ran."""
    lines = [
        "| method | " + " | ".join(header for header, _ in CONTINUITY_COLUMNS) + " |",
        "|---|" + "---:|" * len(CONTINUITY_COLUMNS),
    ]
    for label, group in rows.groupby("label", sort=False):
        ran = group[group["status"] != "failed"]
        cells = [_format(bootstrap_median(ran[column]), "g") for column in ("max_step", "path_length_joint", "drift")]
        lines.append(f"| {label} | {' | '.join(cells)} |")
    return "\n".join(lines)


TASK_COLUMNS: tuple[tuple[str, str], ...] = (
    ("satisfied", "rows (seeds) satisfied, of the task's rows; failed rows and a declared known failure are noted"),
    ("smoothness (satisfied rows)", "½ Σ |x_i − x_{i−1}|², articulatory units²; lower is better"),
    ("× best", "the satisfied rows' median ratio to the task's best-known smoothness S*; lower is better"),
    (
        "max error (satisfied rows)",
        "the largest step error, in the task's length unit (named under its heading); lower is better",
    ),
    ("max error (unsatisfied rows)", "the same for the rows that miss, apart"),
    ("smoothness (unsatisfied rows)", "theirs, apart: it ranks nothing"),
    ("iterations to tol", "records of the method's own unit until its first answer within tolerance; lower is better"),
    ("seconds to tol", "seconds from the start of `solve` until then; lower is better"),
    ("wall time (s)", "seconds in `solve` (a batch's, for seeds solved together), setup excluded; lower is better"),
)
"""The task table's columns after the method: header and legend line, in order."""

CONTINUITY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("largest step", "the largest articulatory step between consecutive postures; lower is smoother"),
    ("joint path length", "radians (the task's length unit for prismatic joints), closing steps included"),
    (
        "drift after 10 cycles",
        "a cyclic task's largest articulatory distance between a posture of the first performance and of the "
        "10th; 0 = repeatable, – = cannot repeat or no cycle",
    ),
)
"""The continuity table's columns after the method (the rows that ran, satisfied or not)."""


def _legend(columns: tuple[tuple[str, str], ...]) -> list[str]:
    return [f"- **{header}**: {text}." for header, text in columns]


TASK_LEGEND = "\n".join(
    [
        "Each figure is the median over seeds, with a 95% bootstrap interval of the median in brackets where it is "
        "wide enough to print. The first table of each task:",
        "",
        *_legend(TASK_COLUMNS),
        "",
        "The second, continuity (the rows that ran, satisfied or not):",
        "",
        *_legend(CONTINUITY_COLUMNS),
        "",
        TASK_DEFINITIONS,
    ]
)


def reported_table(rows: pd.DataFrame, best: pd.DataFrame) -> str:
    """The Markdown table of what one task's methods report in ``info``
    (:data:`workbench.reports.standings.REPORTED`), beside the seeds satisfied, the median smoothness ratio
    of the satisfied rows and the median iterations and wall time: one line per label that reports
    any, medians over its rows that ran; ``""`` when none does."""
    figures = reported(rows)
    if figures.empty:
        return ""
    ratios = smoothness_ratios(rows, best)
    keys = list(REPORTED)
    lines = [
        "| method | satisfied | × best (median) | iterations | wall time (s) | "
        + " | ".join(REPORTED[key] for key in keys)
        + " | re-identified |",
        "|---|---:|---:|---:|---:|" + "---:|" * len(keys) + "---:|",
    ]
    for label, group in rows.groupby("label", sort=False):
        ran = group[group["status"] != "failed"]
        values = figures.loc[ran.index]
        if values[keys].isna().all().all():
            continue
        good = ran[satisfied(ran)]
        cells = [_g(float(values[key].median())) for key in keys]
        lines.append(
            f"| {label} | {_satisfied_cell(group)} | {_g(float(ratios[good.index].median()) if len(good) else np.nan)} "
            f"| {_plural(_g(float(ran['iterations'].median())), '/'.join(sorted(set(group['unit']))))} "
            f"| {_g(float(ran['wall_s'].median()))} | "
            + " | ".join(cells)
            + f" | {int(values['reidentified'].sum())} of {len(values)} |"
        )
    return "\n".join(lines)


REPORTED_TEXT = (
    "What the methods report of themselves (their rows' `info`), medians over the rows that ran: plant calls, "
    "and their learned model's errors against the plant (lower is better). " + REPORTED_DEFINITIONS
)


def _task_section(task: str, rows: pd.DataFrame, best: pd.DataFrame, unit: str | None = None) -> list[str]:
    """One task's part of the page: its heading, best-known smoothness and length ``unit`` (the
    unit its errors are in; unnamed where not given), then its tables and notes."""
    reference = best.loc[task]
    known = (
        f"{_g(float(reference['smoothness']), 4)} ({reference['source']})"
        if reference["source"]
        else "none (no reference is stated and no row is satisfied)"
    )
    lengths = f" Max errors in {unit}." if unit else ""
    parts = ["", f"## {task}", "", f"Best-known smoothness S*: {known}.{lengths}", "", task_table(rows, best)]
    parts += ["", continuity_table(rows)]
    table = reported_table(rows, best)
    if table:
        parts += ["", REPORTED_TEXT, "", table]
    declared = rows[rows["known_failure"] != ""].drop_duplicates("label")
    if len(declared):
        parts += ["", "Known failures (declared by the method):", ""]
        parts += [f"- {r.label}: {r.known_failure}" for r in declared.itertuples()]
    failures = rows[rows["status"] == "failed"]
    if len(failures):
        parts += ["", "Failed rows:", ""]
        parts += [f"- {r.label}, seed {r.seed}: {r.message}" for r in failures.itertuples()]
    return parts


def summary_markdown(
    results: pd.DataFrame,
    provenance: str = "",
    references: dict[str, float | None] | None = None,
    controls: Mapping[str, str] | None = None,
    runs: list[dict] | None = None,
    tolerances: dict[str, float] | None = None,
    units: Mapping[str, str] | None = None,
) -> str:
    """The whole summary page for a results table; ``references`` as for
    :func:`workbench.reports.standings.best_known`; ``controls``, label -> what it is a control
    for (:mod:`workbench.store.method_records`), ``None`` for a folder that records none; ``runs``,
    the folder's run records (their row time limit, :func:`workbench.reports.standings.row_time_limit`);
    ``tolerances``, each task's tolerance (the accuracy table's scale; without them, no such table);
    ``units``, each task's length unit, named in its section (:func:`workbench.model.plants.length_unit`)."""
    studies = ", ".join(sorted(results["study"].dropna().astype(str).unique())) or "(none)"
    best = best_known(results, references)
    declared = {label: what for label, what in (controls or {}).items() if label in set(results["label"])}
    limit, phrase = row_time_limit(runs or [], results)
    page = Page(
        common=common_tasks(results, controls=tuple(declared)),
        controls=declared,
        recorded=controls is not None,
        tasks={str(label): rows["task"].nunique() for label, rows in results.groupby("label", sort=False)},
        time_limit=limit,
        limit_phrase=phrase,
    )
    board = leaderboard(results, best, time_limit=limit, controls=tuple(declared))
    parts = [
        f"# Study summary: {studies}",
        "",
        provenance,
        "",
        "## Leaderboard",
        "",
        reading(board, page.common, page.controls, page.recorded),
        "",
        leaderboard_table(board, page),
        "",
        controls_line(page),
        "",
        misses(results, page),
        "",
        leaderboard_legend(page),
        "",
        *([profiles_section(results, tolerances, *_listed(board, page)), ""] if tolerances is not None else []),
        "## Per task",
        "",
        TASK_LEGEND,
    ]
    for task, rows in results.groupby("task", sort=False):
        parts += _task_section(task, rows, best, (units or {}).get(task))
    parts += ["", "## One-time setup", "", setup_table(results)]
    return "\n".join(parts) + "\n"


def write_summary(folder: str | Path) -> Path:
    """Write ``summary.md`` in ``folder`` from its store's results and runs, and its tasks' and
    labels' records (``tasks.json``, :mod:`workbench.store.task_records`, and ``methods.json``,
    :mod:`workbench.store.method_records`; never a task file, never the registry)."""
    from workbench.model.plants import length_unit
    from workbench.store.task_records import task_records_for

    folder = Path(folder)
    results = read_table(folder, "results.csv")
    records = task_records_for(folder, results["task"])
    references = {name: record.reference_smoothness for name, record in records.items()}
    labels = read_method_records(folder)
    controls = None if labels is None else control_labels(labels)
    runs = read_runs(folder)
    tolerances = {name: record.tolerance for name, record in records.items()}
    units = {name: length_unit(record.plant) for name, record in records.items()}
    code = code_sentence(zip(results["code"], results["method"], results["method_version"]))
    provenance = " ".join(filter(None, (runs_paragraph(runs), code)))
    text = summary_markdown(results, provenance, references, controls, runs, tolerances, units)
    return write_text(folder / "summary.md", text)


def write_reports(folder: str | Path, figures: tuple[str, ...] = FIGURES, workers: int = 1, quiet: bool = True) -> None:
    """A grid study folder's reports from its store alone: ``summary.md`` and the ``figures``
    named (:func:`workbench.reports.figures.draw_figures`, in up to ``workers`` processes); with
    ``quiet`` false, one line on stderr first (the figures of a large study take a while)."""
    from workbench.reports.figures import draw_figures  # matplotlib: only where figures are drawn

    if not quiet:
        print(f"{Path(folder).name}: writing summary.md and figures/ ...", file=sys.stderr, flush=True)
    write_summary(folder)
    draw_figures(folder, figures, workers)
