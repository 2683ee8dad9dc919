"""Performance profiles and accuracy at several tolerances: the distributions behind the
leaderboard's single numbers (docs/summary.md, "Performance profiles" and "Accuracy at several
tolerances").

- A **cell** is a (task, seed) pair of the study; every method label is judged on every cell, a
  cell where a label has no row counting as not satisfied there.
- A **performance profile** (Dolan and Moré 2002) of a metric ``f`` (lower is better): on each
  cell, each method's ratio ``r = f / f_best`` to the best ``f`` of the methods satisfied on that
  cell, and infinity where the method is not satisfied; then per method
  ``rho(tau) = share of cells with r <= tau``, a non-decreasing step function of ``tau >= 1`` that
  ends at the method's share of cells satisfied. ``rho(1)`` is the share of cells on which the
  method is the best (ties count for each). The metrics: ``smoothness``, ``f = S + e`` with the
  leaderboard's floor ``e`` (:data:`workbench.reports.standings.SMOOTHNESS_FLOOR`), so ``r`` is the
  ratio of two smoothness ratios of one task and does not depend on its best-known ``S*``; and
  ``time``, ``f = wall_s + s`` with the leaderboard's shift ``s``
  (:data:`workbench.reports.standings.TIME_SHIFT`: differences below a millisecond are the
  timer's). The best is the cell's best over the methods, as Dolan and Moré define it, not the
  task's best-known smoothness: a stated optimum no method reaches would leave every ``rho(1)``
  at 0, and the leaderboard already gives the ratio to the best known.
- **Accuracy at several tolerances**: per method, the share of cells whose row ran (not failed)
  with a max configurational error within ``level x scale``, for the :data:`ACCURACY_LEVELS`,
  where a task's **scale** is its own tolerance divided by :data:`TOLERANCE_LEVEL` (1e-2): a
  task's tolerance is the 1e-2 level of its scale, as the standard tasks' 0.01 is of workspaces
  about one unit across, so the 1e-2 column is the share satisfied and each further column asks
  100 times more. The rule holds for every kind of constraint, whatever its units (a task with a
  tighter tolerance, ``panda-pick-place``'s 0.002 m, is asked for proportionally more at each
  level), and needs no figure of the task beyond the tolerance a folder records.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from workbench.files import write_text
from workbench.reports.standings import SMOOTHNESS_FLOOR, TIME_SHIFT, satisfied

PROFILE_METRICS = {
    "smoothness": "smoothness ratio to the cell's best",
    "time": "wall time ratio to the cell's best",
}
"""The metrics profiled, with their axis labels (the ratio ``r`` of each: module docstring)."""

TAUS = (1.0, 1.1, 2.0, 10.0)
"""The ``tau`` at which the summary tabulates ``rho``."""

TOLERANCE_LEVEL = 1e-2
"""The accuracy level a task's own tolerance stands for: its scale is the tolerance divided by it."""

ACCURACY_LEVELS = (1e-2, 1e-4, 1e-6, 1e-8)
"""The accuracy levels, relative to each task's scale."""

RATIO_DIGITS = 12
"""Significant digits a profile's ratios are rounded to, and :data:`PROFILES_CSV` prints: two
ratios equal but for the last bits of a division are one step (and a ratio of 2 within tau = 2)."""

PROFILES_CSV = "profiles.csv"
"""The profiles' file, in a folder's ``figures/``, beside ``profiles.png``."""


def cells(results: pd.DataFrame) -> pd.MultiIndex:
    """The study's (task, seed) cells, in the table's order."""
    pairs = dict.fromkeys(zip(results["task"], results["seed"].astype(int)))
    return pd.MultiIndex.from_tuples(list(pairs), names=["task", "seed"])


def _labels(results: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(results["label"]))


def _figure(results: pd.DataFrame, metric: str) -> pd.Series:
    """Per row, the profiled figure ``f`` of ``metric`` (lower is better)."""
    if metric == "smoothness":
        return results["smoothness"].astype(float) + SMOOTHNESS_FLOOR
    if metric == "time":
        return results["wall_s"].astype(float) + TIME_SHIFT
    raise KeyError(f"no profile metric {metric!r}; the metrics are {', '.join(PROFILE_METRICS)}")


def cell_ratios(results: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Cells (the index, :func:`cells`) x labels (the columns): each method's ratio of ``metric``
    to the best over the methods satisfied on the cell, to :data:`RATIO_DIGITS` significant
    digits; infinity where it is not satisfied (or has no row, or no finite figure)."""
    value = _figure(results, metric)
    good = satisfied(results) & np.isfinite(value) & (value > 0)
    table = pd.DataFrame(
        {"task": results["task"], "seed": results["seed"].astype(int), "label": results["label"], "f": value}
    )[good]
    wide = table.pivot_table(index=["task", "seed"], columns="label", values="f", aggfunc="min")
    wide = wide.reindex(index=cells(results), columns=_labels(results))
    ratios = wide.div(wide.min(axis=1), axis=0).fillna(np.inf)
    return ratios.map(lambda r: float(f"{r:.{RATIO_DIGITS}g}"))


def profile(results: pd.DataFrame, metric: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per label, its profile of ``metric`` as a right-continuous step function: the ``tau`` at
    which it steps (1, then each distinct finite ratio above 1 of the label, ascending) and
    ``rho`` from each of them on (the last one the label's share of cells satisfied)."""
    ratios = cell_ratios(results, metric)
    out = {}
    for label in ratios.columns:
        r = ratios[label].to_numpy(dtype=float)
        finite = np.sort(r[np.isfinite(r)])
        taus = np.unique(np.concatenate([[1.0], finite[finite > 1.0]]))
        rho = np.searchsorted(finite, taus, side="right") / max(len(r), 1)
        out[label] = (taus, rho)
    return out


def rho_at(results: pd.DataFrame, metric: str, taus=TAUS) -> pd.DataFrame:
    """Labels (the index) x ``taus`` (the columns): ``rho(tau)`` of ``metric``."""
    ratios = cell_ratios(results, metric)
    n = max(len(ratios), 1)
    return pd.DataFrame(
        {tau: [float((ratios[label] <= tau).sum()) / n for label in ratios.columns] for tau in taus},
        index=pd.Index(ratios.columns, name="label"),
    )


def profiles_frame(results: pd.DataFrame) -> pd.DataFrame:
    """Every profile in long form, the rows of :data:`PROFILES_CSV`: ``metric``, ``label``,
    ``tau``, ``rho`` (per metric and label, :func:`profile`'s steps in order)."""
    rows = [
        (metric, label, float(tau), float(rho))
        for metric in PROFILE_METRICS
        for label, (taus, rhos) in profile(results, metric).items()
        for tau, rho in zip(taus, rhos)
    ]
    return pd.DataFrame(rows, columns=["metric", "label", "tau", "rho"])


def profiles_csv(results: pd.DataFrame) -> str:
    """The text of :data:`PROFILES_CSV`: :func:`profiles_frame`, numbers to :data:`RATIO_DIGITS`
    significant digits."""
    buffer = io.StringIO()
    profiles_frame(results).to_csv(buffer, index=False, float_format=f"%.{RATIO_DIGITS}g", lineterminator="\n")
    return buffer.getvalue()


def write_profiles_csv(results: pd.DataFrame, path: str | Path) -> Path:
    """Write :func:`profiles_csv` to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, profiles_csv(results))


def _share(value: float) -> str:
    return f"{100 * value:.0f}%"


HEADINGS = {"smoothness": "smoothness", "time": "wall time"}
"""How the summary's tables head each metric's columns."""


def _rows(labels: list[str], order: Sequence[str] | None, names: Mapping[str, str] | None) -> list[tuple[str, str]]:
    """``(label, shown name)`` in ``order`` (the leaderboard's; labels it lacks after, as they
    come), each shown as ``names`` has it (the leaderboard's "(control)" mark), else as itself."""
    listed = [label for label in (order or []) if label in labels]
    ordered = listed + [label for label in labels if label not in listed]
    return [(label, (names or {}).get(label, label)) for label in ordered]


def profile_table(
    results: pd.DataFrame, taus=TAUS, order: Sequence[str] | None = None, names: Mapping[str, str] | None = None
) -> str:
    """Per label, ``rho`` of each metric at ``taus`` (Markdown), then one line saying what it is."""
    tables = {metric: rho_at(results, metric, taus) for metric in PROFILE_METRICS}
    heads = [f"{HEADINGS[metric]} ρ({tau:g})" for metric in PROFILE_METRICS for tau in taus]
    lines = ["| method | " + " | ".join(heads) + " |", "|---|" + "---:|" * len(heads)]
    for label, shown in _rows(_labels(results), order, names):
        values = [_share(tables[metric].loc[label, tau]) for metric in PROFILE_METRICS for tau in taus]
        lines.append(f"| {shown} | " + " | ".join(values) + " |")
    return "\n".join(lines) + "\n\n" + PROFILE_NOTE.format(cells=len(cells(results)))


PROFILE_NOTE = (
    "ρ(τ): the share of the {cells} (task, seed) cells on which the method is satisfied with a figure "
    "within a factor τ of the best of the methods satisfied on that cell (smoothness + 1e-06, wall time "
    "+ 1 ms); an unsatisfied cell never counts, so ρ(1) is the share of cells on which the method is the "
    "best (ties count for each) and ρ at large τ its share satisfied (figures/profiles.png, profiles.csv)."
)


def accuracy_shares(results: pd.DataFrame, tolerances: dict[str, float], levels=ACCURACY_LEVELS) -> pd.DataFrame:
    """Labels (the index) x ``levels`` (the columns): the share of cells (:func:`cells`) on which
    the label's row ran (not failed) with ``max_error <= level * tolerance / TOLERANCE_LEVEL``,
    ``tolerances`` by task."""
    n = max(len(cells(results)), 1)
    tolerance = results["task"].map(tolerances).astype(float)
    ran = (results["status"] != "failed") & results["max_error"].notna()
    error = results["max_error"].astype(float)
    out = {}
    for level in levels:
        within = ran & (error <= tolerance * (level / TOLERANCE_LEVEL))
        out[level] = [float(within[results["label"] == label].sum()) / n for label in _labels(results)]
    return pd.DataFrame(out, index=pd.Index(_labels(results), name="label"))


def accuracy_table(
    results: pd.DataFrame,
    tolerances: dict[str, float],
    levels=ACCURACY_LEVELS,
    order: Sequence[str] | None = None,
    names: Mapping[str, str] | None = None,
) -> str:
    """:func:`accuracy_shares` as Markdown, then one line stating the rule."""
    shares = accuracy_shares(results, tolerances, levels)
    lines = ["| method | " + " | ".join(f"{level:.0e}" for level in levels) + " |", "|---|" + "---:|" * len(levels)]
    for label, shown in _rows(list(shares.index), order, names):
        lines.append(f"| {shown} | " + " | ".join(_share(shares.loc[label, level]) for level in levels) + " |")
    return "\n".join(lines) + "\n\n" + ACCURACY_NOTE.format(cells=len(cells(results)))


ACCURACY_NOTE = (
    "The share of the {cells} (task, seed) cells whose row ran with a max configurational error within "
    "level × scale, a task's scale being its tolerance / 1e-02: the 1e-02 column is the share satisfied, "
    "each next one asks 100 times more, from the final errors of the same rows (figures/accuracy.png)."
)


def profiles_section(
    results: pd.DataFrame,
    tolerances: dict[str, float],
    order: Sequence[str] | None = None,
    names: Mapping[str, str] | None = None,
) -> str:
    """The summary's block of both tables, under their headings (Markdown, no trailing newline),
    the methods in ``order`` and shown by ``names`` (as the leaderboard lists and marks them)."""
    return "\n".join(
        [
            "## Performance profiles",
            "",
            profile_table(results, order=order, names=names),
            "",
            "## Accuracy at several tolerances",
            "",
            accuracy_table(results, tolerances, order=order, names=names),
        ]
    )
