"""A study's figures, drawn from its CSV files alone (PNG and SVG, in ``figures/``).

- ``postures/<task>__<method>``: the best seed's postures, step by step, with the buttons, in the
  manner of the paper's Figure 9 (best: satisfied with the smallest smoothness; else the
  smallest max error).
- ``convergence/<task>``: max configurational error against iteration (trial), per method the
  median over seeds with the inter-quartile band; a seed that stopped early keeps its last value.
- ``comparison``: per task and method, median smoothness and median max error with
  inter-quartile whiskers.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from workbench.plotting import plot_postures
from workbench.results_io import read_table, trajectories
from workbench.standard_tasks import load_task
from workbench.study import FIGURES

FORMATS = (".png", ".svg")


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_")


def _save(figure: Figure, stem: Path) -> list[Path]:
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for suffix in FORMATS:
        path = stem.with_suffix(suffix)
        figure.savefig(path, dpi=120)
        paths.append(path)
    return paths


def best_rows(results: pd.DataFrame) -> pd.DataFrame:
    """Per (task, label), the row to draw: satisfied with least smoothness, else least error."""
    usable = results[results["status"] != "failed"].copy()
    usable["rank_satisfied"] = ~usable["satisfied"].astype(bool)
    usable = usable.sort_values(["rank_satisfied", "smoothness", "max_error", "seed"])
    return usable.groupby(["task", "label"], sort=False).head(1)


def draw_postures(folder: Path, results: pd.DataFrame) -> list[Path]:
    paths = []
    traj = read_table(folder, "trajectories.csv")
    for row in best_rows(results).itertuples():
        cell = traj[(traj["task"] == row.task) & (traj["method"] == row.method)
                    & (traj["param_hash"] == row.param_hash) & (traj["seed"] == row.seed)]
        if cell.empty:
            continue
        title = (f"{row.task} / {row.label}, seed {row.seed}: {row.status}, max error {row.max_error:.2g}, "
                 f"smoothness {row.smoothness:.3g}")
        stem = folder / "figures" / "postures" / f"{_slug(row.task)}__{_slug(row.label)}"
        plot_postures(load_task(row.task), trajectories(cell), stem.with_suffix(FORMATS[0]), title, also=FORMATS[1:])
        paths += [stem.with_suffix(suffix) for suffix in FORMATS]
    return paths


def _error_curves(histories: pd.DataFrame) -> pd.DataFrame:
    """Iteration x seed table of errors, each seed carried forward after it stopped."""
    table = histories.pivot_table(index="iteration", columns="seed", values="error", aggfunc="last")
    return table.sort_index().ffill()


def draw_convergence(folder: Path, results: pd.DataFrame) -> list[Path]:
    histories = read_table(folder, "histories.csv")
    labels = results.drop_duplicates(["method", "param_hash"]).set_index(["method", "param_hash"])["label"]
    paths = []
    for task, rows in results.groupby("task", sort=False):
        figure = Figure(figsize=(6.4, 4.2), layout="constrained")
        ax = figure.subplots()
        for (method, param_hash), group in histories[histories["task"] == task].groupby(["method", "param_hash"],
                                                                                          sort=False):
            curves = _error_curves(group)
            if curves.empty:
                continue
            q25, q50, q75 = (curves.quantile(q, axis=1) for q in (0.25, 0.5, 0.75))
            label = labels.get((method, param_hash), method)
            (line,) = ax.plot(curves.index, q50, lw=1.6, label=f"{label} ({curves.shape[1]} seeds)")
            ax.fill_between(curves.index, q25, q75, color=line.get_color(), alpha=0.2, lw=0)
        tolerance = load_task(task).tolerance
        ax.axhline(tolerance, color="k", ls=":", lw=1, label=f"tolerance {tolerance:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("iteration (trials for learners)")
        ax.set_ylabel("max configurational error (workspace units)")
        ax.set_title(f"{task}: convergence, median and inter-quartile range over seeds", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        paths += _save(figure, folder / "figures" / "convergence" / _slug(task))
    return paths


def draw_comparison(folder: Path, results: pd.DataFrame) -> list[Path]:
    usable = results[results["status"] != "failed"]
    tasks = list(dict.fromkeys(results["task"]))
    labels = list(dict.fromkeys(results["label"]))
    figure = Figure(figsize=(max(7.0, 1.1 * len(tasks) * max(1, len(labels)) * 0.45 + 2), 6.4),
                    layout="constrained")
    smooth_ax, error_ax = figure.subplots(2, 1, sharex=True)
    width = 0.8 / max(1, len(labels))
    positions = np.arange(len(tasks))
    for k, label in enumerate(labels):
        offset = positions - 0.4 + width * (k + 0.5)
        for ax, column in ((smooth_ax, "smoothness"), (error_ax, "max_error")):
            stats = [usable[(usable["task"] == t) & (usable["label"] == label)][column].quantile([0.25, 0.5, 0.75])
                     for t in tasks]
            q25, q50, q75 = (np.array([s.iloc[i] for s in stats]) for i in range(3))
            ax.bar(offset, q50, width, label=label if ax is smooth_ax else None,
                   yerr=[q50 - q25, q75 - q50], capsize=2, error_kw={"lw": 0.8})
    smooth_ax.set_ylabel("smoothness (articulatory units²)")
    error_ax.set_ylabel("max error (workspace units)")
    error_ax.set_yscale("log")
    for task in tasks:
        tolerance = load_task(task).tolerance
        i = tasks.index(task)
        error_ax.hlines(tolerance, i - 0.45, i + 0.45, colors="k", linestyles=":", lw=1)
    error_ax.set_xticks(positions, tasks, rotation=30, ha="right", fontsize=8)
    smooth_ax.set_title("median over seeds, inter-quartile whiskers; dotted: each task's tolerance", fontsize=9)
    smooth_ax.legend(fontsize=7, ncols=min(4, len(labels)))
    for ax in (smooth_ax, error_ax):
        ax.grid(alpha=0.3, axis="y")
    return _save(figure, folder / "figures" / "comparison")


def draw_figures(folder: str | Path, which: tuple[str, ...] = FIGURES) -> list[Path]:
    """Draw the figures named in ``which`` from the CSVs in ``folder``; returns the files."""
    folder = Path(folder)
    results = read_table(folder, "results.csv")
    drawers = {"postures": draw_postures, "convergence": draw_convergence, "comparison": draw_comparison}
    paths = []
    for name in which:
        paths += drawers[name](folder, results)
    return paths
