"""A study's figures (PNG and SVG, in ``figures/``), drawn from its folder alone (the store,
:mod:`workbench.store.results_io`).

- ``postures/<task>``: small multiples, one row per method, one column per sequence, on shared
  axes: the best seed's postures, step by step, with the base and buttons, in the manner of the
  paper's Figure 9 (best: the smoothest satisfied row; where none is satisfied, the one with the
  least max error; an unsatisfied method's title in red).
- ``convergence/<task>``: the workbench's evaluated max configurational error of each history
  record, against the method's own unit (iteration, trial, epoch) and against seconds since
  ``solve`` began, one panel per unit and one for seconds (unlike units never share an axis);
  per method the median over seeds with the inter-quartile band, from where every seed has
  answered (a median over the same seeds all along); a seed that stopped early keeps its last
  value; a multi-start method's is its least error so far over its starts in turn, which never
  rises, with a diamond at the answer it returns (its own rule's choice: trajopt's smoothest start
  within tolerance). A learner's curve is its free-running recall (ending at the row's value), its
  teacher-forced trials dashed beside it. Errors in the task's length unit
  (:func:`workbench.model.plants.length_unit`).
- ``comparison``: per task and method, the share of seeds satisfied, the satisfied rows'
  smoothness as a ratio to the best known for the task, and the max error, medians with
  inter-quartile whiskers on log axes.
- ``profiles``: the performance profiles (Dolan and Moré) of smoothness and of wall time, one
  curve per method, and their numbers as ``figures/profiles.csv``
  (:mod:`workbench.reports.profiles`).
- ``accuracy``: per method, the share of (task, seed) cells within each accuracy level of
  :data:`workbench.reports.profiles.ACCURACY_LEVELS`, relative to each task's scale.

Every log axis but the accuracy levels' (ticked at the levels) is set up by :func:`log_scale`:
as many labelled ticks as stand apart, measured as drawn, in plain numbers or powers of ten.
"""

from __future__ import annotations

import functools
import multiprocessing
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.layout_engine import PlaceHolderLayoutEngine
from matplotlib.textpath import TextToPath
from matplotlib.ticker import Formatter, FuncFormatter, Locator, MaxNLocator, NullFormatter

from workbench.files import save_figure_file
from workbench.measure.history import ANSWERS, UNITS
from workbench.model.plants import length_unit
from workbench.reports import profiles as profiling
from workbench.reports.plotting import (
    SPACE_WIDTHS,
    arm_view,
    cube_limits,
    draw_linked,
    draw_space,
    draw_units,
    figure_legend,
    legend_handles,
    linked_points,
    space_legend,
    space_panels,
    square_limits,
)
from workbench.reports.standings import best_known, reported, satisfied, smoothness_ratios
from workbench.running.study import FIGURES
from workbench.store.results_io import read_table, trajectories
from workbench.store.task_records import TaskRecord, task_records_for

FORMATS = (".png", ".svg")
DPI = 120
"""Dots per inch of the PNG files."""

ERROR_FLOOR = 1e-12
"""Where the figures draw a max error below it, exactly 0 included (the task's length unit), on
their log axes."""


TICK_GAP = 1.0
"""The least space between two neighbouring tick labels of a log axis (:class:`LogTicks`), in
ems of their font: one blank label's height (a y axis) or a wide letter (an x axis)."""

OVERHANG = 0.5
"""How far a log x axis's tick label may reach past the axis's end, in ems (:class:`LogTicks`):
half of :data:`TICK_GAP`, so that two panels side by side keep their labels apart."""

SMALLEST_LABEL = 0.6
"""The least width or height of a tick label, in ems (one digit's width): a cheap bound that
rules a set of ticks out before its labels are measured (:meth:`LogTicks._shown`)."""

_TEXT = TextToPath()


@functools.lru_cache(maxsize=4096)
def label_size(text: str, font: FontProperties) -> tuple[float, float]:
    """The width and height of ``text`` (mathtext between ``$``) in ``font``, in points;
    remembered, as parsing mathtext takes milliseconds a label (matplotlib keeps its last 50)."""
    width, height, _ = _TEXT.get_text_width_height_descent(text, font, text.startswith("$"))
    return float(width), float(height)


def log_labels(ticks: np.ndarray) -> list[str]:
    """The labels of a log axis's major ``ticks``: plain numbers where every tick is from 0.001
    to 9999 ("1", "1.05", "2.5", "0.01"), else powers of ten for all ("10⁻¹²", "3×10⁻⁵", in
    mathtext), so that one axis never mixes the two."""
    if all(1e-3 <= abs(tick) < 1e4 for tick in ticks):
        return [f"{tick:.4g}" for tick in ticks]
    labels = []
    for tick in ticks:
        mantissa, exponent = f"{tick:.3e}".split("e")
        power = f"10^{{{int(exponent)}}}"
        labels.append(f"${power}$" if float(mantissa) == 1.0 else f"${float(mantissa):g}\\times{power}$")
    return labels


class LogLabels(Formatter):
    """A log axis's major tick labels, :func:`log_labels` of the ticks drawn."""

    def __init__(self) -> None:
        self.labels: dict[float, str] = {}

    def set_locs(self, locs) -> None:
        self.labels = dict(zip(locs, log_labels(np.asarray(locs, dtype=float))))

    def __call__(self, x: float, pos: int | None = None) -> str:
        return self.labels.get(x) or log_labels(np.array([x]))[0]


def log_tick_sets(low: float, high: float) -> list[np.ndarray]:
    """Candidate major ticks of a log axis from ``low`` to ``high``, densest first, each within
    the range: on a span under a decade, evenly stepped plain numbers (1, 2, 2.5 or 5 times a
    power of ten, as a linear axis has them: a log axis of 1 to 1.3 gets 1.05, 1.1, ...); then
    1, 2 and 5 per decade; 1 and 3; then every decade, every second, third, ...; empty sets dropped."""
    decades = np.log10(high / low)
    sets = []
    if decades < 1.0:
        sets += [MaxNLocator(bins, steps=[1, 2, 2.5, 5, 10]).tick_values(low, high) for bins in (10, 6, 4, 2)]
    first, last = int(np.floor(np.log10(low))), int(np.ceil(np.log10(high)))
    sets += [np.array([m * 10.0**k for k in range(first, last + 1) for m in subs]) for subs in ((1, 2, 5), (1, 3))]
    exponents = np.arange(first, last + 1)
    sets += [10.0 ** exponents[exponents % stride == 0] for stride in (1, 2, 3, 4, 5, 6, 10, 20, 50)]
    slack = 1e-9 * (high - low)
    inside = [ticks[(ticks >= low - slack) & (ticks <= high + slack)] for ticks in sets]
    return [ticks for ticks in inside if len(ticks)]


class LogTicks(Locator):
    """The major ticks of a log axis whose labels (:func:`log_labels`) never collide: the densest
    of :func:`log_tick_sets` whose labels, measured in the axis's tick font, fit the axis as it
    is drawn (on an x axis their widths, on a y axis their heights, :data:`TICK_GAP` apart; on an
    x axis, without a tick whose label would reach more than :data:`OVERHANG` past an end, into
    a panel beside); the sparsest where none does. Chosen at each draw, so from the axis's final
    limits and size."""

    def __call__(self) -> np.ndarray:
        return self.tick_values(*self.axis.get_view_interval())

    def tick_values(self, vmin: float, vmax: float) -> np.ndarray:
        low, high = sorted((float(vmin), float(vmax)))
        if not 0.0 < low < high:
            return np.array([high]) if high > 0 else np.array([])
        sets = log_tick_sets(low, high)
        if not sets:
            return np.array([])
        if self.axis is None:
            return sets[0]
        shown = (self._shown(ticks, low, high) for ticks in sets)
        return next((ticks for ticks in shown if ticks is not None), sets[-1])

    def _shown(self, ticks: np.ndarray, low: float, high: float) -> np.ndarray | None:
        """``ticks`` less those whose labels would reach past an x axis's ends, if the labels of
        the rest stand apart on :attr:`axis`; else None."""
        font = self.axis.majorTicks[0].label1.get_fontproperties()
        em = font.get_size_in_points() * self.axis.axes.figure.dpi / 72.0  # pixels
        across = 0 if self.axis.axis_name == "x" else 1  # a label's width, or its height
        box = self.axis.axes.bbox
        length = box.width if across == 0 else box.height
        where = length * np.log10(ticks / low) / np.log10(high / low)
        if len(ticks) > 1 and np.diff(where).min() < (SMALLEST_LABEL + TICK_GAP) * em:
            return None  # too close for any label: not worth measuring
        sizes = self._sizes(ticks, font, across) * em / font.get_size_in_points()
        if across == 0:
            inside = (where - sizes / 2 >= -OVERHANG * em) & (where + sizes / 2 <= length + OVERHANG * em)
            ticks, where = ticks[inside], where[inside]
            # measured again: without the ticks trimmed, the rest may be labelled in plain numbers
            sizes = self._sizes(ticks, font, across) * em / font.get_size_in_points()
        if not len(ticks) or np.any(np.diff(where) < 0.5 * (sizes[1:] + sizes[:-1]) + TICK_GAP * em):
            return None
        return ticks

    @staticmethod
    def _sizes(ticks: np.ndarray, font: FontProperties, across: int) -> np.ndarray:
        """The widths (``across`` 0) or heights (1) of the labels of ``ticks``, in points."""
        return np.array([label_size(text, font)[across] for text in log_labels(ticks)])


def log_scale(ax, which: str) -> None:
    """Put ``ax``'s ``which`` axis ("x" or "y") on a log scale whose major tick labels never
    collide (:class:`LogTicks`, labelled by :class:`LogLabels`) and whose minor ticks carry none:
    the one way every log axis of the study figures is ticked."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(LogTicks())
    axis.set_major_formatter(LogLabels())
    axis.set_minor_formatter(NullFormatter())


def _length_units(records: list[TaskRecord]) -> str:
    """The length unit of ``records``' tasks, or both named where they differ."""
    units = sorted({length_unit(record.plant) for record in records})
    return units[0] if len(units) == 1 else " or ".join(units) + ", by task"


def _records(folder: Path, results: pd.DataFrame) -> dict[str, TaskRecord]:
    """The folder's record of each task of ``results`` (its ``tasks.json``; never a task file)."""
    return task_records_for(folder, results["task"])


def _references(records: dict[str, TaskRecord]) -> dict[str, float | None]:
    return {name: record.reference_smoothness for name, record in records.items()}


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_")


def save_figure(figure: Figure, stem: Path) -> list[Path]:
    """Save ``figure`` as ``stem`` with every suffix of :data:`FORMATS`; the paths written. No
    date and fixed SVG identifiers, so the same data give the same files, byte for byte."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    settle_layout(figure)
    with matplotlib.rc_context({"svg.hashsalt": "workbench"}):  # the same figure, the same bytes
        for suffix in FORMATS:
            path = stem.with_suffix(suffix)
            save_figure_file(figure, path, dpi=DPI, metadata={"Date": None} if suffix in (".svg", ".pdf") else None)
            paths.append(path)
    return paths


def settle_layout(figure: Figure) -> None:
    """Lay ``figure`` out once, at :data:`DPI`, and keep that layout for every format it is saved
    in: its layout engine (constrained layout, which measures every text of the figure, twice)
    would otherwise run again at each save, the most of what saving costs after drawing."""
    engine = figure.get_layout_engine()
    if engine is None or isinstance(engine, PlaceHolderLayoutEngine):  # none, or laid out already
        return
    figure.set_dpi(DPI)
    engine.execute(figure)
    figure.set_layout_engine("none")


def best_rows(results: pd.DataFrame) -> pd.DataFrame:
    """Per (task, label), the row to draw: of the satisfied rows the smoothest, and where none is
    satisfied the one with the least max error (ties to the lowest seed)."""
    usable = results[results["status"] != "failed"].copy()
    good = satisfied(usable)
    usable["rank_satisfied"] = ~good
    usable["rank"] = np.where(good, usable["smoothness"], usable["max_error"])
    usable = usable.sort_values(["rank_satisfied", "rank", "seed"], kind="stable")
    return usable.groupby(["task", "label"], sort=False).head(1)


def draw_postures(folder: Path, results: pd.DataFrame) -> list[Path]:
    """Per task one figure of small multiples: a row per method (its best seed, :func:`best_rows`),
    a column per sequence, every panel on the same axes' limits."""
    cells = dict(list(read_table(folder, "trajectories.csv").groupby(["task", "method", "param_hash", "seed"])))
    paths = []
    records = _records(folder, results)
    order = {label: k for k, label in enumerate(dict.fromkeys(results["label"]))}
    for task_name, chosen in best_rows(results).groupby("task", sort=False):
        chosen = chosen.sort_values("label", key=lambda labels: labels.map(order), kind="stable")
        task = records[task_name]
        drawn = [
            (row, trajectories(cells[row.task, row.method, row.param_hash, row.seed]))
            for row in chosen.itertuples()
            if (row.task, row.method, row.param_hash, row.seed) in cells
        ]
        if drawn:
            paths += save_figure(_posture_grid(task, drawn), folder / "figures" / "postures" / _slug(task_name))
    return paths


def _posture_shape(methods: int, sequences: int) -> tuple[int, int]:
    """(rows, columns) of a task's posture grid: a row per method when there are several
    sequences (a column each), else the methods wrapped three to a row."""
    if sequences > 1:
        return methods, sequences
    columns = min(methods, 3)
    return -(-methods // columns), columns


def _posture_panels(figure: Figure, methods: int, sequences: int) -> list[list]:
    """Per method its axes, one per sequence, laid out as :func:`_posture_shape` says."""
    lines, columns = _posture_shape(methods, sequences)
    axes = figure.subplots(lines, columns, squeeze=False, sharex=True, sharey=True)
    if sequences > 1:
        return [list(line) for line in axes]
    axes = axes.ravel()
    for ax in axes[methods:]:
        ax.set_visible(False)
    return [[ax] for ax in axes[:methods]]


def _posture_grid(task: TaskRecord, drawn: list[tuple]) -> Figure:
    """``drawn``'s (row, postures per sequence), one method each, side by side on shared limits
    (an arm in space: a row of three views per method and sequence, :func:`_space_grid`)."""
    view = arm_view(task.plant)
    if view is not None and view.dims == 3 and all(s.points is not None for s in task.sequences):
        return _space_grid(task, view, drawn)
    linked = task.drawable
    sequences = len(task.sequences)
    lines, columns = _posture_shape(len(drawn), sequences)
    size = 2.7 if columns > 2 else 3.3
    figure = Figure(figsize=(max(size * columns, 6.0), size * lines + 1.1), layout="constrained")
    figure.get_layout_engine().set(h_pad=0.1)  # room between a panel and the two-line title below it
    panels = _posture_panels(figure, len(drawn), sequences)
    if linked:
        points = np.vstack(
            [
                linked_points(task.link_points, sequence.buttons, np.asarray(x))
                for _, xs in drawn
                for sequence, x in zip(task.sequences, xs)
            ]
        )
        limits = square_limits(points)
    for (row, xs), axes in zip(drawn, panels):
        verdict = "satisfied" if row.satisfied else "NOT satisfied"
        for k, (ax, sequence, x) in enumerate(zip(axes, task.sequences, xs)):
            title = sequence.name if sequences > 1 else ""
            if k == 0:
                title = (
                    f"{_wrapped(row.label)}\nseed {row.seed}: {verdict}\nmax error {row.max_error:.2g}, smoothness "
                    f"{row.smoothness:.3g}" + (f"\n{title}" if title else "")
                )
            if linked:
                draw_linked(ax, task.link_points, sequence.buttons, np.asarray(x), title, limits, unit=view.unit)
            else:
                draw_units(ax, np.asarray(x), title)
            ax.title.set_color("black" if row.satisfied else "firebrick")
            ax.label_outer()
    if linked:
        figure.legend(handles=legend_handles(), loc="outside lower center", ncols=2, fontsize=7)
    figure.suptitle(_posture_title(task), fontsize=9)
    return figure


def _wrapped(label: str, width: int = 26) -> str:
    """A variant's long label (``sequential-network[planar-base+learned-model]``) broken before
    its bracket, so that a panel's title stays within its column."""
    return label.replace("[", "\n[", 1) if len(label) > width else label


def _posture_title(task: TaskRecord) -> str:
    return (
        f"{task.name}: each method's best seed\n(satisfied: the smoothest; otherwise the least max "
        f"error; red: not satisfied), on shared axes"
    )


def _space_grid(task: TaskRecord, view, drawn: list[tuple]) -> Figure:
    """:func:`_posture_grid` of an arm in space: per method and sequence a row of the three
    views of :func:`workbench.reports.plotting.draw_space`, all on one cube of limits."""
    targets = [sequence.points for sequence in task.sequences]
    limits = cube_limits(view.points([np.asarray(x) for _, xs in drawn for x in xs], targets))
    lines = len(drawn) * len(task.sequences)
    figure = Figure(figsize=(12.0, 4.0 * lines + 1.4), layout="constrained")
    grid = figure.add_gridspec(lines, 3, width_ratios=SPACE_WIDTHS)
    line = 0
    for row, xs in drawn:
        verdict = "satisfied" if row.satisfied else "NOT satisfied"
        for sequence, x, target in zip(task.sequences, xs, targets):
            title = f"{row.label}, seed {row.seed}: {verdict}\nmax error {row.max_error:.2g}, "
            title += f"smoothness {row.smoothness:.3g}"
            if len(task.sequences) > 1:
                title += f"\n{sequence.name}"
            axes = space_panels(figure, grid, line)
            draw_space(axes, view, target, x, limits, title)
            axes[0].title.set_color("black" if row.satisfied else "firebrick")
            line += 1
    handles = space_legend(view, targets)
    figure_legend(figure, handles, [h.get_label() for h in handles], most=len(handles), fontsize=7)
    figure.suptitle(_posture_title(task), fontsize=9)
    return figure


def _curves(histories: pd.DataFrame, by: str, best_so_far: bool = False) -> pd.DataFrame:
    """``by`` (iteration or seconds) x seed table of evaluated errors, zeros at :data:`ERROR_FLOOR`,
    each seed carried forward after it stopped; ``best_so_far``: each seed's running least error
    over its answers (a multi-start method's starts in turn: how soon any of them came within
    tolerance), which never rises. The answer such a method returns is the one its own rule
    chooses (trajopt's: the smoothest start within tolerance, not the least error), drawn apart
    (:func:`_returned`)."""
    curves = histories.pivot_table(
        index=by, columns="seed", values="error", aggfunc="min" if best_so_far else "last"
    ).sort_index()
    if best_so_far:
        curves = curves.cummin()  # NaN where a seed has no record stays NaN, filled forward below
    return curves.ffill().clip(lower=ERROR_FLOOR)


def _returned(histories: pd.DataFrame, by: str) -> tuple[float, float] | None:
    """Where (``by``) the answer a method returns stands and its error, each the median over the
    seeds of their ``result`` records (the error at least :data:`ERROR_FLOOR`); None without one."""
    answers = histories[histories["kind"] == "result"]
    if answers.empty:
        return None
    return float(answers[by].median()), max(float(answers["error"].median()), ERROR_FLOOR)


def _curve_records(histories: pd.DataFrame) -> pd.DataFrame:
    """The records a convergence curve draws: the method's answers (iterates, recalls, results;
    not a learner's teacher-forced trials, which are drawn apart), so that a curve that is not a
    best so far ends at the row."""
    return histories[histories["kind"].isin(ANSWERS)]


def _convergence_axes(figure: Figure, units: list[str]) -> tuple[dict[str, object], object]:
    """Per unit of progress (iteration, trial, epoch) an axes of its own, and one axes against
    seconds for every method: side by side for one unit, else the units' in a row above the
    seconds' (as wide as them all); every one the same height, on the same error axis."""
    beside = len(units) <= 1
    axes = figure.subplot_mosaic([[*units, "seconds"]] if beside else [units, ["seconds"] * len(units)], sharey=True)
    if not beside:  # the seconds' panel is below the units', not beside them: its own labels, and theirs
        for ax in axes.values():
            ax.tick_params(labelleft=True)
    return {unit: axes[unit] for unit in units}, axes["seconds"]


def draw_convergence(folder: Path, results: pd.DataFrame) -> list[Path]:
    """Per task: the workbench's evaluated max error against each method's own unit, one panel per
    unit (iterations, trials, epochs: unlike units never share an axis), and against seconds
    since ``solve`` began, one panel for all. A multi-start method's curve is its best so far
    over its starts in turn, and a diamond marks the answer it returns."""
    histories = read_table(folder, "histories.csv")
    records = _records(folder, results)
    labels = results.drop_duplicates(["method", "param_hash"]).set_index(["method", "param_hash"])["label"]
    paths = []
    for task in dict.fromkeys(results["task"]):
        groups = list(histories[histories["task"] == task].groupby(["method", "param_hash"], sort=False))
        units = sorted({str(group["unit"].iloc[0]) for _, group in groups}, key=UNITS.index)
        figure = Figure(figsize=(11.0, 5.2 if len(units) <= 1 else 8.4), layout="constrained")
        by_unit, by_time = _convergence_axes(figure, units)
        handles: dict[str, object] = {}
        for k, ((method, param_hash), group) in enumerate(groups):
            label, unit = labels.get((method, param_hash), method), str(group["unit"].iloc[0])
            colour = f"C{k % 10}"
            several = group["start"].nunique() > 1  # a multi-start method: its starts' iterates in turn
            answers = _curve_records(group)
            for ax, by in ((by_unit[unit], "iteration"), (by_time, "seconds")):
                drawn = _draw_band(ax, _curves(answers, by, best_so_far=several), colour)
                if drawn is not None:
                    seeds, line = drawn
                    best = "; least error so far over its starts in turn" if several else ""
                    handles.setdefault(f"{label} ({seeds} seeds{best})", line)
                returned = _returned(answers, by) if several else None
                if returned is not None:
                    (mark,) = ax.plot(*returned, "D", color=colour, mec="k", mew=0.6, ms=6, zorder=3)
                    handles.setdefault(f"{label}: the answer it returns (median over seeds)", mark)
            learning = group[group["kind"] == "trial"]
            if len(learning):  # a learner: its teacher-forced trials, dashed
                drawn = _draw_band(by_unit[unit], _curves(learning, "iteration"), colour, dashed=True)
                if drawn is not None:
                    handles.setdefault(f"{label}: teacher-forced trials ({drawn[0]} seeds)", drawn[1])
        tolerance = records[task].tolerance
        for unit, ax in [*by_unit.items(), ("seconds", by_time)]:
            line = ax.axhline(tolerance, color="k", ls=":", lw=1)
            log_scale(ax, "x")
            log_scale(ax, "y")
            ax.grid(alpha=0.3, which="both")
            ax.set_xlabel(f"{unit} since solve began (log)" if unit == "seconds" else f"{unit}s (log)")
        handles[f"tolerance {tolerance:g}"] = line
        beside = len(units) <= 1  # the panels side by side, else the units' above the seconds'
        leftmost = [by_unit[units[0]]] if units else []
        for ax in leftmost if beside and units else [*leftmost, by_time]:
            ax.set_ylabel(
                f"max configurational error\n({length_unit(records[task].plant)}; log;\n"
                f"below {ERROR_FLOOR:g}, 0 included: at {ERROR_FLOOR:g})",
                fontsize=8,
            )
        figure_legend(figure, list(handles.values()), list(handles), most=3, fontsize=7)
        figure.suptitle(
            f"{task}: convergence, each method's max error as the workbench evaluates it against its own unit "
            f"({'left' if beside else 'above'}) and seconds ({'right' if beside else 'below'});\n"
            "median and inter-quartile range over seeds, each curve from where every seed has answered; "
            "lower is better",
            fontsize=9,
        )
        paths += save_figure(figure, folder / "figures" / "convergence" / _slug(task))
    return paths


def row_quantiles(values: np.ndarray, qs: tuple[float, ...]) -> np.ndarray:
    """Per row of ``values`` (rows, columns), its quantiles ``qs`` over the row's non-NaN entries
    (NaN for a row with none), ``(len(qs), rows)``: ``numpy.nanquantile``'s linear interpolation,
    computed for all rows at once (NumPy and pandas take a row with NaN one at a time, which for
    the tens of thousands of rows of a study's convergence curves is most of drawing them)."""
    ordered = np.sort(values, axis=1)  # NaN sort last
    counts = np.sum(~np.isnan(values), axis=1)
    out = np.full((len(qs), len(values)), np.nan)
    rows = np.flatnonzero(counts)
    for k, q in enumerate(qs):
        position = q * (counts[rows] - 1)
        below = np.floor(position).astype(int)
        above = np.minimum(below + 1, counts[rows] - 1)
        a, b, t = ordered[rows, below], ordered[rows, above], position - below
        difference = b - a
        out[k, rows] = np.where(t >= 0.5, b - difference * (1 - t), a + difference * t)  # NumPy's _lerp
    return out


def common_seeds(curves: pd.DataFrame) -> pd.DataFrame:
    """``curves`` (``by`` x seed) where every seed has a value: from the last seed's first record
    on (a seed without any value left out), so that a median is over the same seeds all along
    (over whichever seeds had answered by then, it jumps as each one joins, and against seconds
    the seeds start at different times)."""
    return curves.dropna(axis=1, how="all").dropna()


def _draw_band(ax, curves: pd.DataFrame, colour: str, dashed: bool = False) -> tuple[int, object] | None:
    """The median over seeds of ``curves`` (:func:`common_seeds`) with its inter-quartile band
    (``dashed``: a learner's trials, no band); markers where there are three records or fewer, so
    that a method that answers at once still shows. The seeds drawn and the median's line; None
    where nothing is drawn."""
    curves = common_seeds(curves)
    if curves.empty:
        return None
    q25, q50, q75 = row_quantiles(curves.to_numpy(dtype=float), (0.25, 0.5, 0.75))
    (line,) = ax.plot(
        curves.index,
        q50,
        lw=1.0 if dashed else 1.6,
        ls="--" if dashed else "-",
        color=colour,
        marker="o" if len(curves) <= 3 else None,
        ms=4,
    )
    if not dashed:
        ax.fill_between(curves.index, q25, q75, color=colour, alpha=0.2, lw=0)
    return curves.shape[1], line


def _quartiles(values: pd.Series) -> tuple[float, float, float]:
    values = values.dropna()
    if values.empty:
        return (np.nan, np.nan, np.nan)
    q25, q50, q75 = values.quantile([0.25, 0.5, 0.75]).to_numpy()
    return (q25, q50, q75)


def draw_comparison(folder: Path, results: pd.DataFrame) -> list[Path]:
    """Three panels, tasks along x and one mark per method: the share of seeds satisfied; the
    satisfied rows' smoothness as a ratio to the task's best-known (:mod:`workbench.reports.standings`),
    median and inter-quartile whiskers on a log axis, an ``x`` above where none is satisfied; the
    max error of every row that ran, the same way, zeros drawn at :data:`ERROR_FLOOR`."""
    records = _records(folder, results)
    usable = results[results["status"] != "failed"].copy()
    usable["ratio"] = smoothness_ratios(usable, best_known(results, _references(records)))
    shares = satisfied(results).groupby([results["label"], results["task"]]).mean()
    tasks = list(dict.fromkeys(results["task"]))
    labels = list(dict.fromkeys(results["label"]))
    inches = min(16.0, max(7.0, 3.0 + 1.3 * len(tasks)))  # 7: room for the legend
    figure = Figure(figsize=(inches, 9.0), layout="constrained")
    share_ax, ratio_ax, error_ax = figure.subplots(3, 1, sharex=True, height_ratios=[1.0, 1.6, 1.6])
    width = 0.8 / max(1, len(labels))
    positions = np.arange(len(tasks))
    none_satisfied = []
    for k, label in enumerate(labels):
        offset = positions - 0.4 + width * (k + 0.5)
        colour = f"C{k % 10}"
        rows = usable[usable["label"] == label]
        share = shares.loc[label].reindex(tasks).to_numpy(dtype=float)  # NaN where the label has no row
        share_ax.bar(offset, share, width, color=colour, label=label)
        for x in offset[share == 0]:  # no bar is not no data: say 0
            share_ax.text(x, 0.02, "0", color=colour, ha="center", va="bottom", fontsize=7, fontweight="bold")
        for ax, column in ((ratio_ax, "ratio"), (error_ax, "max_error")):
            values = rows[column] if column == "ratio" else rows[column].clip(lower=ERROR_FLOOR)
            stats = np.array([_quartiles(values[rows["task"] == t]) for t in tasks])  # (tasks, 3)
            q25, q50, q75 = stats.T
            ax.errorbar(offset, q50, yerr=[q50 - q25, q75 - q50], fmt="o", color=colour, ms=4.5, capsize=2, lw=0.9)
        none_satisfied += [(x, colour) for x, ok in zip(offset, share) if ok == 0]
    share_ax.set_ylim(0, 1.05)
    share_ax.set_ylabel("share of seeds satisfied\n(higher is better)")
    # a column as wide as the longest label (about 0.065 inch a character at size 8, and the patch),
    # at least 2 inches, so that a narrow figure (few tasks) wraps its legend rather than cut it
    column = max(2.0, 0.6 + 0.065 * max(len(label) for label in labels))
    columns = max(1, min(5, len(labels), int(inches // column)))
    share_ax.legend(fontsize=8, ncols=columns, loc="lower left", bbox_to_anchor=(0, 1.02))
    log_scale(ratio_ax, "y")
    ratio_ax.axhline(1.0, color="k", lw=0.8)
    low, high = ratio_ax.get_ylim()
    ceiling = max(high, 2.0)
    for x, colour in none_satisfied:
        ratio_ax.plot(x, ceiling, "x", color=colour, ms=7, mew=2, clip_on=False)
    ratio_ax.set_ylim(min(low, 0.95), ceiling * 1.3)
    ratio_ax.set_ylabel("smoothness ÷ best known,\nsatisfied rows (log; lower is better)")
    log_scale(error_ax, "y")
    error_ax.axhline(ERROR_FLOOR, color="0.6", lw=0.6, ls="--")
    error_ax.set_ylabel(
        f"max error, all rows (lower is better;\n{_length_units([records[task] for task in tasks])}; log;\n"
        f"below {ERROR_FLOOR:g}, 0 included: drawn at {ERROR_FLOOR:g})"
    )
    for i, task in enumerate(tasks):
        error_ax.hlines(records[task].tolerance, i - 0.45, i + 0.45, colors="k", linestyles=":", lw=1)
    error_ax.set_xticks(positions, tasks, rotation=30, ha="right", fontsize=8)
    for ax in (share_ax, ratio_ax, error_ax):
        ax.grid(alpha=0.3, axis="y", which="both")
        for i in positions[1:]:
            ax.axvline(i - 0.5, color="0.85", lw=0.6)
    figure.suptitle(
        "Median over seeds with inter-quartile whiskers. Ratio 1: the smoothest satisfying trajectory\n"
        "known for the task; x: no satisfied seed (no ratio). Dotted: each task's tolerance.",
        fontsize=9,
    )
    return save_figure(figure, folder / "figures" / "comparison")


def draw_evaluations(folder: Path, results: pd.DataFrame) -> list[Path]:
    """One panel per task: each row that ran and reports its plant evaluations
    (:func:`workbench.reports.standings.reported`), its smoothness ratio to the task's best-known (log
    axis) against them (thousands), one colour per label; a row that is not satisfied (no ratio)
    is a hollow mark at the panel's top edge. Nothing when no row reports plant evaluations."""
    figures = reported(results)
    if figures.empty or figures["plant_evaluations"].isna().all():
        return []
    usable = results[(results["status"] != "failed") & figures["plant_evaluations"].notna()].copy()
    references = _references(_records(folder, results))
    usable["ratio"] = smoothness_ratios(usable, best_known(results, references))
    usable["evaluations"] = figures.loc[usable.index, "plant_evaluations"]
    tasks = list(dict.fromkeys(usable["task"]))
    labels = list(dict.fromkeys(usable["label"]))
    figure = Figure(figsize=(min(16.0, 3.6 * len(tasks) + 1.0), 4.2), layout="constrained")
    axes = np.atleast_1d(figure.subplots(1, len(tasks), squeeze=False)[0])
    for ax, task in zip(axes, tasks):
        rows = usable[usable["task"] == task]
        top = max(2.0, float(rows["ratio"].max()) * 1.3 if rows["ratio"].notna().any() else 2.0)
        for k, label in enumerate(labels):
            mine = rows[rows["label"] == label]
            good = mine[mine["ratio"].notna()]
            colour = f"C{k % 10}"
            ax.plot(good["evaluations"], good["ratio"], "o", color=colour, ms=4.5, alpha=0.8, label=label)
            missed = mine[mine["ratio"].isna()]
            at_top = np.full(len(missed), top)
            ax.plot(missed["evaluations"], at_top, "o", mfc="none", color=colour, ms=6)
        log_scale(ax, "y")
        ax.set_ylim(0.9, top * 1.05)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value / 1000:g}k"))
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_title(task, fontsize=9)
        ax.set_xlabel("plant evaluations per row (as reported)")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("smoothness ÷ best known (log; lower is better)")
    handles = {label: handle for ax in axes for handle, label in zip(*ax.get_legend_handles_labels())}
    figure.legend(handles.values(), handles.keys(), fontsize=8, loc="outside right upper")
    figure.suptitle(
        "Each row whose method reports its plant evaluations in info (counted by the method, not the workbench). "
        "Hollow marks at the top: not satisfied (no ratio). "
        "Ratio 1: the smoothest satisfying trajectory known.",
        fontsize=9,
    )
    return save_figure(figure, folder / "figures" / "evaluations")


LINE_STYLES = ("-", "--", "-.", ":")
"""The methods' line styles in the profile and accuracy figures, cycled with the colours so that
curves that coincide (methods that tie on every cell) stay told apart."""


def _line_style(k: int) -> dict:
    return {"color": f"C{k % 10}", "ls": LINE_STYLES[k % len(LINE_STYLES)]}


def draw_profiles(folder: Path, results: pd.DataFrame) -> list[Path]:
    """Two panels, the performance profiles (:mod:`workbench.reports.profiles`) of smoothness and
    of wall time: per method ``rho(tau)`` as a step function, ``tau`` on a log axis from 1 to the
    largest finite ratio of the panel; and ``figures/profiles.csv``, the same steps
    (:func:`workbench.reports.profiles.profiles_frame`), beside the figure so that it goes and
    comes back with it."""
    figure = Figure(figsize=(11.0, 5.0), layout="constrained")
    axes = figure.subplots(1, len(profiling.PROFILE_METRICS), sharey=True)
    for ax, (metric, axis_label) in zip(np.atleast_1d(axes), profiling.PROFILE_METRICS.items()):
        steps = profiling.profile(results, metric)
        largest = max(float(taus[-1]) for taus, _ in steps.values())
        # to the largest finite ratio, and a little beyond so that a step there shows; every ratio
        # 1 (or none): an axis to show it on
        high = largest * 1.15 if largest > 1.0 else 10.0
        for k, (label, (taus, rho)) in enumerate(steps.items()):
            ax.step(np.append(taus, high), np.append(rho, rho[-1]), where="post", lw=1.4, label=label, **_line_style(k))
        log_scale(ax, "x")  # readable ticks over any range: 1.05, 1.1, ... on a narrow one
        ax.set_xlim(1.0, high)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(f"τ: {axis_label} (log)")
        ax.set_title(metric, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    np.atleast_1d(axes)[0].set_ylabel("ρ(τ): share of (task, seed) cells\nwithin τ of the cell's best")
    handles, labels = np.atleast_1d(axes)[0].get_legend_handles_labels()
    figure_legend(figure, handles, labels, most=4, fontsize=7)
    figure.suptitle(
        f"Performance profiles over {len(profiling.cells(results))} (task, seed) cells: the share of cells on "
        "which a method is satisfied within a factor τ of the best method there.\nAn unsatisfied cell never "
        "counts, so each curve ends at the method's share satisfied; higher and further left is better.",
        fontsize=9,
    )
    paths = save_figure(figure, folder / "figures" / "profiles")
    return [*paths, profiling.write_profiles_csv(results, folder / "figures" / profiling.PROFILES_CSV)]


def draw_accuracy(folder: Path, results: pd.DataFrame) -> list[Path]:
    """One line per method: the share of (task, seed) cells whose row ran with a max error within
    each accuracy level of :data:`workbench.reports.profiles.ACCURACY_LEVELS`, relative to each
    task's scale (its tolerance / :data:`workbench.reports.profiles.TOLERANCE_LEVEL`)."""
    tolerances = {name: record.tolerance for name, record in _records(folder, results).items()}
    shares = profiling.accuracy_shares(results, tolerances)
    levels = np.array(shares.columns, dtype=float)
    figure = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = figure.subplots()
    for k, (label, row) in enumerate(shares.iterrows()):
        ax.plot(levels, row.to_numpy(dtype=float), marker="o", ms=4, lw=1.4, label=label, **_line_style(k))
    ax.set_xscale("log")
    ax.set_xlim(levels.max() * 3, levels.min() / 3)  # tighter to the right
    ax.set_xticks(levels, [f"{level:.0e}" for level in levels])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(f"accuracy level, relative to each task's scale (its tolerance / {profiling.TOLERANCE_LEVEL:g}; log)")
    ax.set_ylabel("share of (task, seed) cells with max error\nwithin level × scale (higher is better)")
    ax.grid(alpha=0.3)
    figure_legend(figure, *ax.get_legend_handles_labels(), most=3, fontsize=7)
    figure.suptitle(
        f"Accuracy at several tolerances over {len(profiling.cells(results))} (task, seed) cells, from each "
        f"row's final max error;\nat {profiling.TOLERANCE_LEVEL:g} the share satisfied (each task's own tolerance)",
        fontsize=9,
    )
    return save_figure(figure, folder / "figures" / "accuracy")


PARALLEL_ROWS = 200
"""The rows from which :func:`draw_figures` draws in several processes: a spawned process takes
a few seconds to import what it draws with, more than a small study's figures take."""


def draw_figures(folder: str | Path, which: tuple[str, ...] = FIGURES, workers: int = 1) -> list[Path]:
    """Draw the figures named in ``which`` from the store in ``folder``; returns the files. With
    ``workers > 1``, each kind of figure (postures, convergence, comparison) is drawn in a
    spawned process of its own, at most ``workers`` at a time (the same files, drawn from the
    same tables: a study's figures otherwise take one core while the others idle), for a study
    of :data:`PARALLEL_ROWS` rows or more."""
    folder = Path(folder)
    workers = max(1, min(int(workers), len(which)))
    results = read_table(folder, "results.csv")
    if workers == 1 or len(results) < PARALLEL_ROWS:
        return [path for name in which for path in DRAWERS[name](folder, results)]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        return [path for paths in pool.map(_draw, [folder] * len(which), which) for path in paths]


def _draw(folder: Path, name: str) -> list[Path]:
    """The figures of kind ``name`` (a key of :data:`DRAWERS`) from the store in ``folder``, in a
    process of its own."""
    return DRAWERS[name](folder, read_table(folder, "results.csv"))


DRAWERS = {
    "postures": draw_postures,
    "convergence": draw_convergence,
    "comparison": draw_comparison,
    "evaluations": draw_evaluations,
    "profiles": draw_profiles,
    "accuracy": draw_accuracy,
}
"""Each kind of figure (:data:`workbench.running.study.FIGURES`) and the function that draws it."""
