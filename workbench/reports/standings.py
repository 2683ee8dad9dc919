"""How far each method is from the best: smoothness ratios and the leaderboard of a study.

One home for the numbers that rank methods, read by ``summary.md`` (:mod:`workbench.reports.summary`)
and the comparison figure (:mod:`workbench.reports.figures`):

- A task's **best-known smoothness** ``S*`` is its stated ``reference_smoothness``
  (:attr:`workbench.model.task.Task.reference_smoothness`, the exact optimum where it is known), or
  else the least smoothness (articulatory units squared) of its satisfied rows, over every method
  and seed of the study.
- A satisfied row's **smoothness ratio** is ``(S + e) / (S* + e)``, with ``e`` =
  :data:`SMOOTHNESS_FLOOR`: 1 for the smoothest trajectory known, 2 for one twice as rough, below
  1 for a trajectory smoother than a stated optimum (it uses the slack its tolerance leaves); the
  floor keeps a task whose best trajectory does not move (``S* = 0``) finite. Unsatisfied rows
  have no ratio: the smoothness of a trajectory that misses its targets ranks nothing.
- The **common tasks** are those on which every method has a satisfied row (controls, methods
  that are there to be beaten, left out of "every"): the ratios over them compare methods on the
  same tasks.
- A **charged** time counts each row that is not satisfied (failed, stopped at the time limit, or
  returned unsatisfied) at the study's row time limit (:func:`time_limit_of`), as qpbenchmark
  does, so that a method that gives up at once does not look fast; a satisfied row counts at its
  own time.
- The **shifted geometric mean** of positive values ``v_i`` with shift ``s`` is
  ``exp(mean(log(v_i + s))) - s``: a typical factor that neither a few large outliers (as in an
  arithmetic mean) nor a few tiny values (as in a plain geometric mean) dominate.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from workbench.errors import WorkbenchError
from workbench.store.results_io import read_runs, read_table

SMOOTHNESS_FLOOR = 1e-6
"""``e`` of the smoothness ratio, articulatory units squared."""

RATIO_SHIFT = 0.0
"""Shift of the ratios' geometric mean: none, the ratios being about 1 or more (never near 0)."""

TIME_SHIFT = 1e-3
"""Shift of the times' geometric mean, seconds: differences below a millisecond are the timer's
and the scheduler's, not the method's."""


def shifted_geometric_mean(values, shift: float) -> float:
    """``exp(mean(log(v + shift))) - shift`` over the finite ``values`` (NaN if there are none)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return float("nan")
    if np.any(values + shift <= 0):
        raise ValueError(f"the shifted geometric mean needs values > {-shift}, got {values.min()}")
    return float(np.exp(np.mean(np.log(values + shift))) - shift)


def satisfied(results: pd.DataFrame) -> pd.Series:
    """Per row, whether it counts as satisfied: the workbench's verdict, and the row ran."""
    return results["satisfied"].astype(bool) & (results["status"] != "failed")


def reference_smoothness(task: str) -> float | None:
    """The stated ``reference_smoothness`` of the task named ``task``, where it can be loaded."""
    from workbench.model.standard_tasks import load_task

    try:
        return load_task(task).reference_smoothness
    except (WorkbenchError, OSError):
        return None


def best_known(results: pd.DataFrame, references: dict[str, float | None] | None = None) -> pd.DataFrame:
    """Per task (the index): ``smoothness`` ``S*``, and ``source``, where it comes from (``the
    task's reference``, or ``label, seed N``); NaN and ``""`` where no reference is stated and no
    row is satisfied. ``references`` maps task to stated value (by default each task's own,
    :func:`reference_smoothness`)."""
    tasks = list(dict.fromkeys(results["task"]))
    if references is None:
        references = {task: reference_smoothness(task) for task in tasks}
    good = results[satisfied(results)]
    out = []
    for task in tasks:
        rows = good[good["task"] == task].sort_values(["smoothness", "seed"], kind="stable")
        best, source = float("nan"), ""
        if len(rows):
            first = rows.iloc[0]
            best, source = float(first["smoothness"]), f"{first['label']}, seed {int(first['seed'])}"
        stated = references.get(task)
        if stated is not None:
            best, source = float(stated), "the task's reference"
        out.append({"task": task, "smoothness": best, "source": source})
    return pd.DataFrame(out, columns=["task", "smoothness", "source"]).set_index("task")


def smoothness_ratios(results: pd.DataFrame, best: pd.DataFrame | None = None) -> pd.Series:
    """Per row, ``(S + e) / (S* + e)`` where the row is satisfied, NaN elsewhere."""
    best = best_known(results) if best is None else best
    reference = results["task"].map(best["smoothness"]).to_numpy(dtype=float)
    ratio = (results["smoothness"].to_numpy(dtype=float) + SMOOTHNESS_FLOOR) / (reference + SMOOTHNESS_FLOOR)
    return pd.Series(np.where(satisfied(results), ratio, np.nan), index=results.index, name="smoothness_ratio")


def common_tasks(results: pd.DataFrame, controls=()) -> list[str]:
    """The tasks on which every method label, but the ``controls`` (labels), has at least one
    satisfied row; none where every label is a control (nothing is then compared)."""
    good = results[satisfied(results)]
    labels = set(results["label"]) - set(controls)
    if not labels:
        return []
    return [task for task in dict.fromkeys(results["task"]) if set(good.loc[good["task"] == task, "label"]) >= labels]


LEADERBOARD_COLUMNS = (
    "label",
    "rows",
    "satisfied",
    "share_satisfied",
    "smoothness_ratio",
    "common_ratio",
    "common_rows",
    "wall_s",
    "wall_s_satisfied",
    "batched",
    "seconds_to_tol",
    "seconds_to_tol_satisfied",
    "failed",
    "known_failures",
)

PRINTED_DIGITS = 3
"""Significant digits the summary prints a smoothness ratio with; the leaderboard ranks by the
ratio so rounded, so that two methods that print the same ratio are ordered by time."""


def printed(value: float, digits: int = PRINTED_DIGITS) -> float:
    """``value`` rounded to ``digits`` significant digits, as ``f"{value:.{digits}g}"`` prints it
    (NaN stays NaN)."""
    return float(f"{value:.{digits}g}") if np.isfinite(value) else float(value)


def charged(times: pd.Series, good: pd.Series, limit: float) -> pd.Series:
    """``times`` where ``good`` (satisfied) and finite, else ``limit``: each row that is not
    satisfied, or that has no time, counts at the row time limit."""
    times = times.astype(float)
    return times.where(good.astype(bool) & np.isfinite(times), float(limit))


def row_time_limit(runs: list[dict], results: pd.DataFrame) -> tuple[float, str]:
    """The row time limit to charge unsatisfied rows at, from a folder's run records (``runs``,
    :func:`workbench.store.results_io.read_runs`, each with the ``time_limit`` it ran with) and
    its ``results``, and a phrase for the page: the runs' limit; the largest if they disagree; the
    largest ``wall_s`` of the table where no run records one (a folder of an older workbench)."""
    limits = [
        float(run["time_limit"])
        for run in runs
        if isinstance(run.get("time_limit"), (int, float)) and not isinstance(run["time_limit"], bool)
    ]
    unrecorded = len(runs) - len(limits)
    if not limits:
        walls = results["wall_s"].astype(float) if len(results) else pd.Series(dtype=float)
        largest = float(walls.max()) if walls.notna().any() else float("nan")
        return largest, f"the table's largest wall time, {largest:.3g} s (limit not recorded)"
    limit = max(limits)
    phrase = f"the row time limit, {limit:g} s"
    if len(set(limits)) > 1:
        phrase = (
            f"the largest of the runs' row time limits ({', '.join(f'{v:g}' for v in sorted(set(limits)))} s), "
            f"{limit:g} s"
        )
    if unrecorded:
        phrase += f" ({unrecorded} of {len(runs)} runs did not record theirs)"
    return limit, phrase


def time_limit_of(folder) -> tuple[float, str]:
    """:func:`row_time_limit` of the study folder ``folder`` (its run records and results table):
    a function of the folder alone, as the reports are."""
    return row_time_limit(read_runs(folder), read_table(folder, "results.csv"))


CHARGED_NOTE = (
    "Times charged: in wall time and seconds to tol, a row that is not satisfied (failed, stopped at the "
    "time limit, or returned unsatisfied) counts at {phrase}, as qpbenchmark charges an unsolved problem; "
    "the means over the satisfied rows alone are beside them."
)
"""The one line under the leaderboard that says how its times are charged (``phrase`` from
:func:`row_time_limit`)."""


def charged_note(phrase: str) -> str:
    """:data:`CHARGED_NOTE` for the limit described by ``phrase``."""
    return CHARGED_NOTE.format(phrase=phrase)


def leaderboard(
    results: pd.DataFrame, best: pd.DataFrame | None = None, time_limit: float | None = None, controls=()
) -> pd.DataFrame:
    """Per method label over every task and seed: ``rows``; ``satisfied`` rows and their
    ``share_satisfied``; ``smoothness_ratio``, the shifted geometric mean (:data:`RATIO_SHIFT`) of
    the satisfied rows' smoothness ratios, and ``common_ratio`` the same over the satisfied rows
    (``common_rows`` of them) of the :func:`common_tasks` (``controls`` left out of deciding
    them); ``wall_s``, the shifted geometric mean (:data:`TIME_SHIFT`) of the **charged** wall
    time of every row (:func:`charged`: a row that is not satisfied counts at ``time_limit``, by
    default the largest ``wall_s`` of ``results``), and ``wall_s_satisfied`` that of the
    satisfied rows alone; ``batched`` if rows share a batch's time; ``seconds_to_tol``, the same
    charged mean of the seconds until the first answer within tolerance (a row that is not
    satisfied counts at the limit), and ``seconds_to_tol_satisfied`` that of the satisfied rows;
    ``failed`` rows; ``known_failures``, the tasks on which the method declares a known failure
    for the label's parameters (the rows' ``known_failure``). Sorted by share satisfied (most
    first), then the smoothness ratio as printed (:func:`printed`), then charged wall time."""
    ratios = smoothness_ratios(results, best)
    common = results["task"].isin(common_tasks(results, controls))
    good = satisfied(results)
    if time_limit is None:
        time_limit = float(results["wall_s"].max())
    out = []
    for label, rows in results.groupby("label", sort=False):
        counted = ratios[rows.index].notna()
        mine = good[rows.index]
        declared = rows.loc[rows["known_failure"] != "", "task"]
        out.append(
            {
                "label": label,
                "rows": len(rows),
                "satisfied": int(counted.sum()),
                "share_satisfied": float(counted.mean()),
                "smoothness_ratio": shifted_geometric_mean(ratios[rows.index], RATIO_SHIFT),
                "common_ratio": shifted_geometric_mean(ratios[rows.index][common[rows.index]], RATIO_SHIFT),
                "common_rows": int((counted & common[rows.index]).sum()),
                "wall_s": shifted_geometric_mean(charged(rows["wall_s"], mine, time_limit), TIME_SHIFT),
                "wall_s_satisfied": shifted_geometric_mean(rows.loc[mine, "wall_s"], TIME_SHIFT),
                "batched": bool((rows["shared_by"] > 1).any()),
                "seconds_to_tol": shifted_geometric_mean(charged(rows["seconds_to_tol"], mine, time_limit), TIME_SHIFT),
                "seconds_to_tol_satisfied": shifted_geometric_mean(rows.loc[mine, "seconds_to_tol"], TIME_SHIFT),
                "failed": int((rows["status"] == "failed").sum()),
                "known_failures": declared.nunique(),
            }
        )
    board = pd.DataFrame(out, columns=list(LEADERBOARD_COLUMNS))
    board["_ratio"] = [printed(value) for value in board["smoothness_ratio"]]
    board["_ratio"] = board["_ratio"].fillna(np.inf)
    board["_wall"] = board["wall_s"].fillna(np.inf)
    board = board.sort_values(["share_satisfied", "_ratio", "_wall"], ascending=[False, True, True], kind="stable")
    return board.drop(columns=["_ratio", "_wall"]).reset_index(drop=True)


REPORTED: dict[str, str] = {
    "plant_evaluations": "plant evaluations",
    "plant_jacobians": "plant Jacobians",
    "model_fit_span": "model normalised error, identification box",
    "model_value_rms_box": "model value RMS, whole joint box",
    "model_jacobian_error_box": "model Jacobian error, whole joint box",
    "model_value_rms_task": "model value RMS, task",
    "model_jacobian_error_task": "model Jacobian error, task",
}
"""Figures a method may report in its rows' ``info`` that the summary tabulates (median over a
label's seeds on a task), with their headings: what a learned method paid in plant evaluations,
and how far its learned model is from the plant (relative Frobenius errors of the Jacobian, value
RMS in workspace units; docs/methods.md)."""


def reported(results: pd.DataFrame) -> pd.DataFrame:
    """Per row (the index of ``results``), the :data:`REPORTED` figures of its ``info`` JSON (NaN
    where a row has none), and ``reidentified``, whether its model was identified more than once;
    an empty frame when no row reports any (or the table has no ``info`` column)."""
    if "info" not in results:
        return pd.DataFrame(index=results.index)
    infos = [json.loads(text) if isinstance(text, str) and text else {} for text in results["info"]]
    if not any(key in info for info in infos for key in REPORTED):
        return pd.DataFrame(index=results.index)
    table = pd.DataFrame(
        {key: [_number(info.get(key)) for info in infos] for key in REPORTED}, index=results.index, dtype=float
    )
    table["reidentified"] = [_number(info.get("model_attempts")) > 1 for info in infos]
    return table


def _number(value: object) -> float:
    """A reported value as a float, NaN if missing or not a number."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else float("nan")
