"""``summary.md``: per task, the methods side by side, from ``results.csv`` alone.

Each figure is the median over seeds with a 95% bootstrap interval of the median (2000 resamples
of the seeds, a fixed generator, so the same rows give the same summary). The page names
the date, the CPU, the package versions and the git commit of the runs that computed the rows
(:mod:`workbench.provenance`), so the same files give the same page.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from workbench.provenance import runs_paragraph
from workbench.results_io import read_table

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
    if not np.isfinite(low):
        return fmt(median)
    return f"{fmt(median)} [{fmt(low)}, {fmt(high)}]"


def _units(group: pd.DataFrame) -> str:
    """The plural of the rows' history unit (``trials``), for the iterations column."""
    units = sorted(set(group["unit"].dropna().astype(str)))
    return "/".join(f"{unit}s" for unit in units)


def setup_table(results: pd.DataFrame) -> str:
    """Per method, the one-time setup its rows paid (imports, compilation, cached builds: not
    in their wall time), in all and at most in one row."""
    lines = ["| method | rows | setup in all (s) | largest in one row (s) |", "|---|---:|---:|---:|"]
    for label, group in results.groupby("label", sort=False):
        lines.append(f"| {label} | {len(group)} | {group['setup_s'].sum():.3g} | {group['setup_s'].max():.3g} |")
    return "\n".join(lines)


def task_table(rows: pd.DataFrame) -> str:
    """The Markdown table of one task's rows: one line per method label."""
    lines = [
        "| method | rows | satisfied | smoothness | max error | rms error | iterations to tol | seconds to tol "
        "| wall time (s) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, group in rows.groupby("label", sort=False):
        satisfied = int(group["satisfied"].astype(bool).sum())
        failed = int((group["status"] == "failed").sum())
        rate = f"{satisfied}/{len(group)}" + (f" ({failed} failed)" if failed else "")
        lines.append(
            f"| {label} | {len(group)} | {rate} "
            f"| {_format(bootstrap_median(group['smoothness']), 'g')} "
            f"| {_format(bootstrap_median(group['max_error']), 'e')} "
            f"| {_format(bootstrap_median(group['rms_error']), 'e')} "
            f"| {_format(bootstrap_median(group['iterations_to_tol']), 'g')} {_units(group)} "
            f"| {_format(bootstrap_median(group['seconds_to_tol']), 'g')} "
            f"| {_format(bootstrap_median(group['wall_s']), 'g')} |"
        )
    return "\n".join(lines)


def summary_markdown(results: pd.DataFrame, provenance: str = "") -> str:
    """The whole summary page for a results table."""
    studies = ", ".join(sorted(results["study"].dropna().astype(str).unique())) or "(none)"
    parts = [
        f"# Study summary: {studies}",
        "",
        provenance,
        "",
        "Per task and method: the number of rows (seeds), how many are satisfied (every step's "
        "configurational error within the task's tolerance, postures within bounds), and the median "
        "over seeds with a 95% bootstrap interval of the median, in brackets, of smoothness "
        "(1/2 sum |x_i - x_{i-1}|^2, articulatory units, closing step of cyclic sequences included), "
        "max and RMS configurational error (workspace units), iterations until the error was within "
        "tolerance in each method's own unit (the first record of its history, as the workbench evaluates "
        "it, within tolerance), seconds since the solve began until then, and wall time per solve. Wall "
        "time excludes each method's one-time setup of a process (imports, compilation, cached symbolic "
        "builds), given once in the table below; the rows of a batched method (the learner, its seeds "
        "learned together) share the batch's time equally.",
        "",
        "### One-time setup",
        "",
        setup_table(results),
    ]
    for task, rows in results.groupby("task", sort=False):
        parts += ["", f"## {task}", "", task_table(rows)]
        failures = rows[rows["status"] == "failed"]
        if len(failures):
            parts += ["", "Failed rows:", ""]
            parts += [f"- {r.label}, seed {r.seed}: {r.message}" for r in failures.itertuples()]
    return "\n".join(parts) + "\n"


def write_summary(folder: str | Path) -> Path:
    """Write ``summary.md`` in ``folder`` from its ``results.csv``."""
    folder = Path(folder)
    path = folder / "summary.md"
    path.write_text(summary_markdown(read_table(folder, "results.csv"), runs_paragraph(folder)), encoding="utf-8")
    return path
