"""A study's figures, drawn from its CSV files alone (PNG and SVG, in ``figures/``).

- ``postures/<task>__<method>``: the best seed's postures, step by step, with the buttons, in the
  manner of the paper's Figure 9 (best: the smoothest satisfied row; where none is satisfied,
  the one with the least max error).
- ``convergence/<task>``: the workbench's evaluated max configurational error of each history
  record, against the method's own unit (iteration, trial, epoch) and against seconds since
  ``solve`` began; per method the median over seeds with the inter-quartile band; a seed that
  stopped early keeps its last value. A learner's curve is its free-running recall (ending at the
  row's value), its teacher-forced trials dashed beside it.
- ``comparison``: per task and method, median smoothness and median max error with
  inter-quartile whiskers.
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from workbench.history import ANSWERS
from workbench.plotting import plot_postures
from workbench.results_io import read_table, trajectories
from workbench.standard_tasks import load_task
from workbench.study import FIGURES

FORMATS = (".png", ".svg")

_task = lru_cache(maxsize=None)(load_task)  # each task read once per draw_figures call


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_")


def save_figure(figure: Figure, stem: Path) -> list[Path]:
    """Save ``figure`` as ``stem`` with every suffix of :data:`FORMATS`; the paths written."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for suffix in FORMATS:
        path = stem.with_suffix(suffix)
        figure.savefig(path, dpi=120)
        paths.append(path)
    return paths


def best_rows(results: pd.DataFrame) -> pd.DataFrame:
    """Per (task, label), the row to draw: of the satisfied rows the smoothest, and where none is
    satisfied the one with the least max error (ties to the lowest seed)."""
    usable = results[results["status"] != "failed"].copy()
    usable["rank_satisfied"] = ~usable["satisfied"].astype(bool)
    usable["rank"] = np.where(usable["satisfied"].astype(bool), usable["smoothness"], usable["max_error"])
    usable = usable.sort_values(["rank_satisfied", "rank", "seed"], kind="stable")
    return usable.groupby(["task", "label"], sort=False).head(1)


def draw_postures(folder: Path, results: pd.DataFrame) -> list[Path]:
    paths = []
    cells = dict(list(read_table(folder, "trajectories.csv").groupby(["task", "method", "param_hash", "seed"])))
    for row in best_rows(results).itertuples():
        cell = cells.get((row.task, row.method, row.param_hash, row.seed))
        if cell is None:
            continue
        title = (f"{row.task} / {row.label}, seed {row.seed}\n{row.status}, max error {row.max_error:.2g}, "
                 f"smoothness {row.smoothness:.3g}")
        stem = folder / "figures" / "postures" / f"{_slug(row.task)}__{_slug(row.label)}"
        plot_postures(_task(row.task), trajectories(cell), stem.with_suffix(FORMATS[0]), title, also=FORMATS[1:])
        paths += [stem.with_suffix(suffix) for suffix in FORMATS]
    return paths


def _curves(histories: pd.DataFrame, by: str) -> pd.DataFrame:
    """``by`` (iteration or seconds) x seed table of evaluated errors, each seed carried
    forward after it stopped."""
    table = histories.pivot_table(index=by, columns="seed", values="error", aggfunc="last")
    return table.sort_index().ffill()


def _curve_records(histories: pd.DataFrame) -> pd.DataFrame:
    """The records a convergence curve draws: the method's answers (iterates, recalls, results;
    not a learner's teacher-forced trials, which are drawn apart), so that it ends at the row."""
    return histories[histories["kind"].isin(ANSWERS)]


def draw_convergence(folder: Path, results: pd.DataFrame) -> list[Path]:
    """Per task two panels: the workbench's evaluated max error against each method's own unit
    (iterations, trials, epochs), and against seconds since ``solve`` began on one axis for all."""
    histories = read_table(folder, "histories.csv")
    labels = results.drop_duplicates(["method", "param_hash"]).set_index(["method", "param_hash"])["label"]
    paths = []
    for task, rows in results.groupby("task", sort=False):
        figure = Figure(figsize=(11.0, 4.2), layout="constrained")
        by_unit, by_time = figure.subplots(1, 2, sharey=True)
        units = set()
        for k, ((method, param_hash), group) in enumerate(
                histories[histories["task"] == task].groupby(["method", "param_hash"], sort=False)):
            label, unit = labels.get((method, param_hash), method), str(group["unit"].iloc[0])
            units.add(unit)
            colour = f"C{k % 10}"
            several = group["start"].nunique() > 1  # a multi-start method: its starts' iterates in turn
            name = f"{label} ({unit}s{', every start in turn' if several else ''})"
            for ax, by in ((by_unit, "iteration"), (by_time, "seconds")):
                _draw_band(ax, _curves(_curve_records(group), by), colour, name, thin=several)
            learning = group[group["kind"] == "trial"]
            if len(learning):  # a learner: its teacher-forced trials, dashed
                _draw_band(by_unit, _curves(learning, "iteration"), colour, f"{label}: teacher-forced trials",
                           dashed=True)
        tolerance = _task(task).tolerance
        for ax in (by_unit, by_time):
            ax.axhline(tolerance, color="k", ls=":", lw=1, label=f"tolerance {tolerance:g}")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
        by_unit.set_xlabel(f"the method's own unit: {', '.join(sorted(units))} (log)")
        by_time.set_xlabel("seconds since solve began (log)")
        by_unit.set_ylabel("max configurational error (workspace units)\nas the workbench evaluates it")
        by_unit.legend(fontsize=7)
        figure.suptitle(f"{task}: convergence, median and inter-quartile range over seeds; lower is better",
                        fontsize=9)
        paths += save_figure(figure, folder / "figures" / "convergence" / _slug(task))
    return paths


def _draw_band(ax, curves: pd.DataFrame, colour: str, label: str, dashed: bool = False, thin: bool = False) -> None:
    """The median over seeds of ``curves`` with its inter-quartile band (``dashed``: a learner's
    trials, no band; ``thin``: the iterates of several starts in turn, no band, light)."""
    if curves.empty:
        return
    q25, q50, q75 = (curves.quantile(q, axis=1) for q in (0.25, 0.5, 0.75))
    ax.plot(curves.index, q50, lw=0.7 if thin else 1.0 if dashed else 1.6, ls="--" if dashed else "-",
            color=colour, alpha=0.6 if thin else 1.0, label=f"{label} ({curves.shape[1]} seeds)")
    if not (dashed or thin):
        ax.fill_between(curves.index, q25, q75, color=colour, alpha=0.2, lw=0)


def draw_comparison(folder: Path, results: pd.DataFrame) -> list[Path]:
    """Two panels, tasks along x and one bar per method: the median smoothness of the satisfied
    rows (a method with none on a task gets an ``x`` instead of a bar: an unsatisfied
    trajectory's smoothness means nothing), and the median max error of all rows that ran."""
    usable = results[results["status"] != "failed"]
    tasks = list(dict.fromkeys(results["task"]))
    labels = list(dict.fromkeys(results["label"]))
    figure = Figure(figsize=(min(16.0, max(7.0, 2.0 + 1.3 * len(tasks))), 7.0), layout="constrained")  # room for the legend
    smooth_ax, error_ax = figure.subplots(2, 1, sharex=True)
    width = 0.8 / max(1, len(labels))
    positions = np.arange(len(tasks))
    for k, label in enumerate(labels):
        offset = positions - 0.4 + width * (k + 0.5)
        rows = usable[usable["label"] == label]
        colour = f"C{k % 10}"
        for ax, column, subset in ((smooth_ax, "smoothness", rows[rows["satisfied"].astype(bool)]),
                                   (error_ax, "max_error", rows)):
            stats = np.array([subset[subset["task"] == t][column].quantile([0.25, 0.5, 0.75]).to_numpy()
                              for t in tasks])  # (tasks, 3), NaN where there is no row
            q25, q50, q75 = stats.T
            ax.bar(offset, q50, width, color=colour, label=label if ax is smooth_ax else None,
                   yerr=[q50 - q25, q75 - q50], capsize=2, error_kw={"lw": 0.8})
            if ax is smooth_ax:
                missing = np.isnan(q50)
                ax.plot(offset[missing], np.zeros(missing.sum()), "x", color=colour, ms=7, mew=2)
    smooth_ax.set_ylabel("smoothness of satisfied rows\n(articulatory units²)")
    error_ax.set_ylabel("max error (workspace units)")
    error_ax.set_yscale("log")
    for i, task in enumerate(tasks):
        tolerance = _task(task).tolerance
        error_ax.hlines(tolerance, i - 0.45, i + 0.45, colors="k", linestyles=":", lw=1)
    error_ax.set_xticks(positions, tasks, rotation=30, ha="right", fontsize=8)
    smooth_ax.set_title("median over seeds with inter-quartile whiskers; x: no satisfied row; "
                        "dotted: each task's tolerance", fontsize=9)
    smooth_ax.set_ylim(0, 1.2 * smooth_ax.get_ylim()[1])  # room for the legend above the bars
    smooth_ax.legend(fontsize=8, ncols=min(5, len(labels)), loc="upper right")
    for ax in (smooth_ax, error_ax):
        ax.grid(alpha=0.3, axis="y")
    return save_figure(figure, folder / "figures" / "comparison")


def draw_figures(folder: str | Path, which: tuple[str, ...] = FIGURES) -> list[Path]:
    """Draw the figures named in ``which`` from the CSVs in ``folder``; returns the files."""
    folder = Path(folder)
    _task.cache_clear()
    results = read_table(folder, "results.csv")
    drawers = {"postures": draw_postures, "convergence": draw_convergence, "comparison": draw_comparison}
    paths = []
    for name in which:
        paths += drawers[name](folder, results)
    return paths
