"""``summary.md``: the leaderboard, then per task the methods side by side, from the folder's files
alone (``results.csv``, ``runs.jsonl``).

Each figure is the median over seeds with a 95% bootstrap interval of the median (2000 resamples
of the seeds, a fixed generator, so the same rows give the same summary). The page names
the date, the CPU, the package versions and the git commit of the runs that computed the rows
(:mod:`workbench.store.provenance`), so the same files give the same page.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from workbench.files import write_text
from workbench.reports.standings import (
    RATIO_SHIFT,
    REPORTED,
    SMOOTHNESS_FLOOR,
    TIME_SHIFT,
    best_known,
    common_tasks,
    leaderboard,
    reported,
    satisfied,
    smoothness_ratios,
)
from workbench.running.study import FIGURES
from workbench.store.provenance import runs_paragraph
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


def leaderboard_table(results: pd.DataFrame, best: pd.DataFrame) -> str:
    """The leaderboard (:func:`workbench.reports.standings.leaderboard`) as Markdown, best first."""
    common = common_tasks(results)
    lines = [
        "| method | satisfied | smoothness × best (satisfied rows) "
        f"| × best on the {len(common)} common tasks | wall time (s) | seconds to tol | failed "
        "| known failures |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in leaderboard(results, best).itertuples():
        wall = _g(r.wall_s) + (" (batch share)" if r.batched else "")
        lines.append(
            f"| {r.label} | {r.satisfied}/{r.rows} ({100 * r.share_satisfied:.0f}%) "
            f"| {_g(r.smoothness_ratio)} ({r.satisfied}) | {_g(r.common_ratio)} ({r.common_rows}) "
            f"| {wall} | {_g(r.seconds_to_tol)} | {r.failed} | {r.known_failures} |"
        )
    return (
        "\n".join(lines)
        + f"\n\nCommon tasks (every method satisfies at least one seed): {', '.join(common) or 'none'}."
    )


LEADERBOARD_TEXT = (
    "Per method and parameter set, over every task and seed. **satisfied**: the rows whose every "
    "step's configurational error is within the task's tolerance with the postures in bounds, and "
    "their share. **smoothness × best**: each satisfied row's smoothness S (1/2 sum |x_i - x_{i-1}|^2, "
    "articulatory units squared) as a ratio (S + e) / (S* + e) to its task's best-known smoothness S* "
    "(the task file's `reference_smoothness`, its exact optimum, where one is stated, else the least of "
    "the study's satisfied rows over every method and seed; e = "
    f"{SMOOTHNESS_FLOOR:g} keeps a task whose best trajectory does not move finite), combined over the "
    f"method's satisfied rows (their number in brackets) by a geometric mean (shift {RATIO_SHIFT:g}: the "
    "ratios are never near 0). 1 means the smoothest trajectory known on every task it satisfies; below 1, "
    "smoother than a stated optimum, by the slack its tolerance leaves. Unsatisfied rows have no ratio, so "
    "methods that satisfy different tasks are compared on different tasks: the next column restricts "
    "every method to the **common tasks**, on which each has a satisfied seed. **wall time**: the shifted "
    f"geometric mean exp(mean(log(t + s))) - s with s = {TIME_SHIFT * 1e3:g} ms (times below a "
    "millisecond differ by the timer and the scheduler, not the method) of the seconds in `solve` of "
    "every row that ran (failed rows, stopped at the time limit, are left out and counted apart); a "
    "batched method's rows share one batch's time, so theirs is a share (the batch takes that times the "
    "seeds). **seconds to tol**: the same mean of the satisfied rows' seconds until their first answer "
    "within tolerance. **known failures**: the tasks on which the method declares a known failure for "
    "the label's parameters (`Method.known_failures`). Sorted by share satisfied, then smoothness ratio, "
    "then wall time. Lower is better in every column but satisfied."
)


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
        (
            "| method | satisfied | smoothness (satisfied rows) | × best | max error (satisfied rows) "
            "| max error (unsatisfied rows) | smoothness (unsatisfied rows) | iterations to tol | seconds to tol "
            "| wall time (s) |"
        ),
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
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
        "| method | largest step | joint path length | drift after 10 cycles |",
        "|---|---:|---:|---:|",
    ]
    for label, group in rows.groupby("label", sort=False):
        ran = group[group["status"] != "failed"]
        cells = [_format(bootstrap_median(ran[column]), "g") for column in ("max_step", "path_length_joint", "drift")]
        lines.append(f"| {label} | {' | '.join(cells)} |")
    return "\n".join(lines)


TASK_TEXT = (
    "Per task and method: how many rows (seeds) are satisfied, of how many; then the median over seeds "
    "with a 95% bootstrap interval of the median in brackets (none where it is too narrow to print) of "
    "the satisfied rows' smoothness and its median ratio to the task's best-known smoothness (as in the "
    "leaderboard) and their max configurational error (workspace units); the unsatisfied rows' max error "
    "and smoothness, apart; iterations until the error was within tolerance, in each method's own unit "
    "(the first answer of its history, as the workbench evaluates it, within tolerance: a learner's "
    "answers are its free-running recalls, recorded every `recall_every` trials, 25 by default, so its "
    "count is a multiple of that or its last trial, where the paper studies count teacher-forced "
    "trials); seconds since `solve` began until then; and the wall time per solve. Wall time excludes "
    "each method's one-time setup of a process (imports, compilation, cached symbolic builds), given in "
    "the last table; a batched method's seeds (the learner's, learned together) share one batch's time, "
    "given as the batch's seconds. A method that declares a known failure on a task is marked so, with "
    "its reason below the table. A second table gives the continuity of the trajectories (the rows that "
    "ran, satisfied or not): the largest articulatory step between consecutive postures, the joint-space "
    "path length (radians, and workspace units for prismatic joints), both with the closing step of cyclic "
    "sequences, and for cyclic tasks the drift: the largest articulatory distance between a posture of "
    "the first performance and of the 10th, each performance continuing from the last (the "
    "non-repeatability of per-step control); a plan (trajopt) and a feedforward map (direct-inverse) are "
    "replayed unchanged, so 0; – where the method cannot repeat or the task has no cyclic sequence."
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
            f"| {_g(float(ran['iterations'].median()))} | {_g(float(ran['wall_s'].median()))} | "
            + " | ".join(cells)
            + f" | {int(values['reidentified'].sum())} of {len(values)} |"
        )
    return "\n".join(lines)


REPORTED_TEXT = (
    "What the methods report of themselves (their rows' `info`), medians over the rows that ran: plant "
    "evaluations, the calls of `c(x)` the method made to learn (a learner's identification, the check that "
    "decides on re-identifying it, its trials and probes; not the diagnostic samples of the columns after it), "
    "and plant Jacobians apart; its learned model's normalised value error (RMS error over the outputs' RMS "
    "spread; 1 predicts the mean) on a check sample of the box it was identified on, its value RMS error "
    "(workspace units) and relative Jacobian error `|J' - J|_F / |J|_F` on a held-out sample of the whole joint "
    "box (which a model identified on part of it is not fitted to) and, after learning, at its answer's "
    "postures (the task); and in how many rows the model failed its check and was identified again."
)


def _task_section(task: str, rows: pd.DataFrame, best: pd.DataFrame) -> list[str]:
    reference = best.loc[task]
    known = (
        f"{_g(float(reference['smoothness']), 4)} ({reference['source']})"
        if reference["source"]
        else "none (no reference is stated and no row is satisfied)"
    )
    parts = ["", f"## {task}", "", f"Best-known smoothness S*: {known}.", "", task_table(rows, best)]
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
    results: pd.DataFrame, provenance: str = "", references: dict[str, float | None] | None = None
) -> str:
    """The whole summary page for a results table; ``references`` as for
    :func:`workbench.reports.standings.best_known`."""
    studies = ", ".join(sorted(results["study"].dropna().astype(str).unique())) or "(none)"
    best = best_known(results, references)
    parts = [
        f"# Study summary: {studies}",
        "",
        provenance,
        "",
        "## Leaderboard",
        "",
        leaderboard_table(results, best),
        "",
        LEADERBOARD_TEXT,
        "",
        "## Per task",
        "",
        TASK_TEXT,
    ]
    for task, rows in results.groupby("task", sort=False):
        parts += _task_section(task, rows, best)
    parts += ["", "## One-time setup", "", setup_table(results)]
    return "\n".join(parts) + "\n"


def write_summary(folder: str | Path) -> Path:
    """Write ``summary.md`` in ``folder`` from its store's results and runs, and its tasks'
    records (``tasks.json``, :mod:`workbench.store.task_records`; never a task file)."""
    from workbench.store.task_records import task_records_for

    folder = Path(folder)
    results = read_table(folder, "results.csv")
    records = task_records_for(folder, results["task"])
    references = {name: record.reference_smoothness for name, record in records.items()}
    text = summary_markdown(results, runs_paragraph(read_runs(folder)), references)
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
