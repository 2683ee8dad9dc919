"""Animations of the arm moving through a task's sequences (``workbench animate``, ``solve
--animate``, ``run --animate``).

An animation is a GIF (matplotlib's animation writers: Pillow, or ffmpeg for a path ending in
``.mp4``), one panel per method side by side on one shared clock: each panel draws the arm at the
clock's step (a 3-D arm as an isometric view with its top and side projections,
:mod:`workbench.reports.plotting`), the targets, the endpoint's path so far, and says the step
and that posture's error as the workbench measures it (:func:`workbench.measure.metrics.step_errors`
on the task). A cyclic sequence is shown over several performances where they are known (``solve
--animate`` asks the method to repeat it, :meth:`~workbench.interface.method.Method.repeat`, as
many cycles as fit :data:`MAX_FRAMES`, at most the :data:`~workbench.measure.metrics.REPEATS`
that ``drift`` compares); a study stores one performance, which is what an animation of a results
folder shows, and its title says so. A sequence of more steps than :data:`MAX_FRAMES` is
subsampled (the path so far still passes through every step).

From a results folder each method (label) is drawn at a representative seed
(:func:`representative_rows`): the median by smoothness of its satisfied rows; a method with no
satisfied row, its median row by smoothness over the rows that ran, and its panel says so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from workbench.errors import WorkbenchError
from workbench.measure.metrics import REPEATS, step_errors
from workbench.model.task import Task
from workbench.reports.plotting import (
    ARM,
    SPACE_WIDTHS,
    TOOL_LENGTH,
    VIEWS,
    ArmView,
    arm_view,
    cube_limits,
    draw_targets,
    frame_space_axes,
    projected,
    space_legend,
    space_panels,
    square_limits,
    tool_arrow,
)
from workbench.reports.standings import satisfied
from workbench.store.task_records import target_points

MAX_FRAMES = 60
"""The most frames an animation has: longer clocks are subsampled evenly."""

FPS = 5
"""Frames per second."""

HOLD_FRAMES = FPS
"""How many more frames the last one is shown (a second), so that the motion's end can be read
before the animation starts again (a GIF writer merges them into one frame of longer duration)."""

DPI = 100
"""Dots per inch of every frame, fewer where a frame would exceed :data:`MAX_PIXELS`: with
:data:`MAX_FRAMES`, an animation stays under about 1.5 MB."""

MAX_PIXELS = 1.4e6
"""The most pixels a frame has (many methods side by side are drawn at fewer dots per inch)."""

PATH = {"color": "forestgreen", "lw": 1.6, "alpha": 0.9}
"""How the endpoint's path so far is drawn."""

BASE_PATH = {"color": "0.35", "lw": 1.0, "ls": ":"}
"""How the base's path so far is drawn: a base that moves (the paper's arms translate theirs)
and does not come back to where it started shows a cycle's drift."""

OTHER_TARGETS = 0.2
"""The opacity of the targets of the sequences not being performed (the current one's: 1)."""

ANIMATIONS = "animations"
"""The folder of a results folder that ``workbench animate`` writes into, one file per task."""


@dataclass(frozen=True)
class Panel:
    """One method's panel: its ``label`` (two lines at most: the method, and how its row was
    chosen) and per sequence its performances ``(cycles, n, dof)`` in the order performed."""

    label: str
    performances: list[np.ndarray]


def performances(task: Task, method, solution) -> tuple[list[np.ndarray], str]:
    """Per sequence of ``task``, the performances ``(cycles, n, dof)`` of ``solution`` (what
    ``method`` last solved): each cyclic sequence as many times as every sequence's steps fit
    :data:`MAX_FRAMES` (at most :data:`REPEATS`), the later ones from :meth:`Method.repeat`, each
    continuing from the one before, as ``drift`` repeats them; another sequence once. And a note
    of what is shown."""
    xs = [np.asarray(x, dtype=float) for x in solution.x]
    if not any(s.cyclic for s in task.sequences):
        return [x[None] for x in xs], "one performance"
    cycles = max(1, min(REPEATS, MAX_FRAMES // sum(len(x) for x in xs)))
    out = [[x] for x in xs]
    for cycle in range(2, cycles + 1):
        again = method.repeat(task, [solution], cycle)
        if again is None:
            return [x[None] for x in xs], "one performance (the method does not repeat its cycles: no drift)"
        for per, x in zip(out, again[0]):
            if x is not None:
                per.append(np.asarray(x, dtype=float))
    return [np.stack(per) for per in out], f"{cycles} performances of each cyclic sequence, as drift repeats them"


def representative_rows(results: pd.DataFrame) -> list[tuple[object, str]]:
    """Per label of ``results`` (one task's rows), in order of appearance, the row to animate and
    how it was chosen: the median by smoothness of its satisfied rows (of an even count the
    smoother of the two middle ones; ties to the lower seed); with none satisfied, its median
    row by smoothness over the rows that ran, said so. Labels whose rows all failed are left out."""
    chosen = []
    ran = results[results["status"] != "failed"]
    for label in dict.fromkeys(ran["label"]):
        rows = ran[ran["label"] == label]
        good = rows[satisfied(rows)]
        pool = good if len(good) else rows
        ordered = pool.sort_values(["smoothness", "seed"], kind="stable")
        row = ordered.iloc[(len(ordered) - 1) // 2]
        rows_said = f"{len(ordered)} {'satisfied ' if len(good) else ''}row{'s' if len(ordered) > 1 else ''}"
        rule = f"the median smoothness of its {rows_said}" + ("" if len(good) else ", none satisfied")
        chosen.append((row, f"seed {row.seed}\n({rule})"))
    return chosen


def animate_folder(
    folder: str | Path,
    task: str | None = None,
    method: str | None = None,
    seed: int | None = None,
    out: str | Path | None = None,
    task_files: Sequence[str] = (),
) -> list[Path]:
    """Animate each task of the results ``folder`` (or only ``task``), every method side by side
    (or only ``method``, a label or a method name) at its representative seed
    (:func:`representative_rows`), or at ``seed``; written to ``out`` (one task) or
    ``folder/animations/<task>.gif``. Each task is loaded, to measure each step's error: by name,
    or from its task file, ``task`` when it is one or one of ``task_files`` (``run --tasks``'s: a
    study run on one's own task keys its rows by the task's name), and must be the content its
    rows were computed on (:func:`_task_of_rows`). Every task is checked before the first file
    is written."""
    from workbench.model.standard_tasks import is_task_file, load_task
    from workbench.store.results_io import read_table, trajectories

    folder = Path(folder)
    results = read_table(folder, "results.csv")
    if results.empty:
        raise WorkbenchError(f"{folder} has no complete rows (see any warning above): 'workbench run' computes them")
    tasks = list(dict.fromkeys(results["task"]))
    given: dict[str, tuple[str, Task]] = {}  # a task's name -> its task file, and the task read from it
    for file in [*task_files, *([task] if task is not None else [])]:
        if is_task_file(file):
            loaded = load_task(file)
            given[loaded.name] = (file, loaded)
            task = loaded.name if file == task else task
    if task is not None:
        if task not in tasks:
            raise WorkbenchError(f"{folder} has no rows of task {task!r}; its tasks: {', '.join(tasks)}")
        tasks = [task]
    if out is not None and len(tasks) > 1:
        raise WorkbenchError(f"--out names one file, but {folder} has {len(tasks)} tasks: add --task T")
    cells = dict(list(read_table(folder, "trajectories.csv").groupby(["task", "method", "param_hash", "seed"])))
    jobs = []
    for name in tasks:
        rows = results[results["task"] == name]
        if method is not None:
            rows = rows[(rows["label"] == method) | (rows["method"] == method)]
            if rows.empty:
                raise WorkbenchError(f"{folder} has no rows of method {method!r} on task {name!r}")
        if seed is not None:
            asked = rows[(rows["seed"] == seed) & (rows["status"] != "failed")]
            picked = [(row, f"seed {seed}\n(as asked)") for _, row in asked.iterrows()]
        else:
            picked = representative_rows(rows)
        panels = [
            Panel(f"{row.label}, {how}", [x[None] for x in trajectories(cells[_cell(row)])])
            for row, how in picked
            if _cell(row) in cells
        ]
        if not panels:
            raise WorkbenchError(
                f"{folder} has no stored trajectory to animate for task {name!r}{_at(seed, rows, cells)}"
            )
        loaded = _task_of_rows(folder, name, given.get(name), [row for row, _ in picked])
        target = Path(out) if out is not None else folder / ANIMATIONS / f"{name}.gif"
        title = f"{name}: each method's stored performance\n(a study keeps one; its drift column measures the cycles)"
        jobs.append((loaded, panels, target, title))
    return [animate(*job) for job in jobs]


def _cell(row) -> tuple:
    """The key of a result row's trajectory rows (task, method, parameter hash, seed)."""
    return (row.task, row.method, row.param_hash, row.seed)


def _at(seed: int | None, rows: pd.DataFrame, cells: dict) -> str:
    """What the message of no stored trajectory adds: the seed asked and the seeds stored, if one was asked."""
    if seed is None:
        return ""
    stored = sorted({int(row.seed) for row in rows.itertuples() if row.status != "failed" and _cell(row) in cells})
    return f" at seed {seed} (its stored seeds: {', '.join(map(str, stored)) or 'none'})"


def _task_of_rows(folder: Path, name: str, given: tuple[str, Task] | None, rows: list) -> Task:
    """The task ``name`` (``given``: read from its task file, else loaded by name), refused in one
    line unless it is the content that ``rows`` were computed on (their ``task_hash``,
    :func:`workbench.store.inputs.task_hash`, as ``workbench run`` refuses a resume): otherwise
    the stored postures would be drawn against other targets, and their errors measured on
    another task. Rows of an earlier layout, with no hash, are not checked."""
    from workbench.model.standard_tasks import load_task
    from workbench.store.inputs import RECOMPUTE, task_hash

    file, loaded = given or (None, None)
    if loaded is None:
        try:
            loaded = load_task(name)
        except WorkbenchError as error:
            raise WorkbenchError(
                f"cannot animate task {name!r}, whose step errors are measured on it ({error}); "
                f"if it came from a task file, give it: --task FILE.toml"
            ) from None
    stored = {row.task_hash for row in rows} - {""}
    if stored and stored != {task_hash(file or name)}:
        what = f"the task file {file}" if file else f"task {name!r}"
        raise WorkbenchError(
            f"{what} differs from the task that {folder}'s rows of {name!r} were computed on (its content "
            f"changed since): give the task file as it was then (--task FILE.toml), or compute those rows again "
            f"from it (workbench run {rows[0].study} --tasks {file or name} {RECOMPUTE} --out {folder}, with the "
            f"run's other options)"
        )
    return loaded


def animate(task: Task, panels: list[Panel], path: str | Path, title: str) -> Path:
    """Write the animation of ``panels`` on ``task`` to ``path`` (``.gif``, or ``.mp4`` where
    ffmpeg is installed), one shared clock, at most :data:`MAX_FRAMES` frames."""
    path = Path(path)
    problem = _format_problem(path)
    if problem:
        raise WorkbenchError(f"{path}: {problem}")
    writer = FFMpegWriter(fps=FPS) if path.suffix.lower() == ".mp4" else PillowWriter(fps=FPS)
    view = arm_view(task.plant)
    clock = _clock(panels[0].performances)
    figure = Figure(figsize=_size(view, len(panels)), layout="constrained")
    FigureCanvasAgg(figure)
    drawers = _drawers(figure, task, view, panels)
    figure.suptitle(f"{title}\nerror: the step's configurational error as the workbench measures it", fontsize=9)
    if view is not None:
        _legend(figure, view, task)
    for drawer in drawers:
        drawer.show(*clock[0])
    figure.canvas.draw()
    figure.set_layout_engine("none")  # the layout of the first frame, kept: no jitter, and fast
    path.parent.mkdir(parents=True, exist_ok=True)
    width, height = figure.get_size_inches()
    with writer.saving(figure, str(path), min(DPI, float(np.sqrt(MAX_PIXELS / (width * height))))):
        for frame in clock:
            for drawer in drawers:
                drawer.show(*frame)
            writer.grab_frame()
        for _ in range(HOLD_FRAMES):  # the last posture held before the loop starts again
            writer.grab_frame()
    return path


def _format_problem(path: Path) -> str:
    """Why no animation can be written in the format ``path`` names, or ``""``: its suffix is
    neither ``.gif`` nor ``.mp4``, or it is ``.mp4`` and ffmpeg is not installed."""
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        return "give a file name ending in .gif (or .mp4, with ffmpeg)"
    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        return "writing .mp4 needs ffmpeg, which is not installed; give a .gif path"
    return ""


def check_animation_path(path: str | Path, option: str) -> None:
    """A one-line :class:`WorkbenchError` naming ``option`` (the command line's, as typed:
    ``--animate``, ``--out``) unless an animation can be written at ``path``: its format
    (:func:`_format_problem`) and its folder (:func:`workbench.files.target_problem`). For the
    commands to call before they compute or write anything."""
    from workbench.files import target_problem

    problem = _format_problem(Path(path)) or target_problem(path)
    if problem:
        raise WorkbenchError(f"{option} {path}: {problem}")


def _clock(performances: list[np.ndarray]) -> list[tuple[int, int, int]]:
    """The frames: (sequence, cycle, step) in the order performed, subsampled evenly to
    :data:`MAX_FRAMES` (the last always shown)."""
    ticks = [(j, c, i) for j, per in enumerate(performances) for c in range(per.shape[0]) for i in range(per.shape[1])]
    if len(ticks) <= MAX_FRAMES:
        return ticks
    return [ticks[k] for k in np.unique(np.linspace(0, len(ticks) - 1, MAX_FRAMES).round().astype(int))]


def _size(view: ArmView | None, count: int) -> tuple[float, float]:
    """A figure's inches: a 3-D arm a row of three views per method; otherwise up to four
    panels to a row."""
    if view is not None and view.dims == 3:
        return (10.0, 3.4 * count + 1.5)
    columns = min(count, 4)
    return (max(3.6 * columns, 6.0), 3.8 * -(-count // columns) + 1.5)


def _legend(figure: Figure, view: ArmView, task: Task) -> None:
    """The key below the panels."""
    from matplotlib.lines import Line2D

    targets = [_targets(task, view, s) for s in task.sequences]
    handles = [h for h in space_legend(view, targets) if "first step" not in h.get_label()]
    handles[-1 if view.tools is None else -2] = Line2D([], [], color=ARM, marker="o", lw=1.6, ms=2.5, label="arm")
    handles.append(Line2D([], [], label="endpoint's path so far", **PATH))
    handles.append(Line2D([], [], label="base's path so far", **BASE_PATH))
    figure.legend(handles=handles, loc="outside lower center", ncols=min(3, len(handles)), fontsize=7)


def _targets(task: Task, view: ArmView, sequence) -> np.ndarray:
    """A sequence's target points in the view's dimensions (NaN where free)."""
    if view.dims == 3:
        return target_points(task.plant, sequence)
    return sequence.touch_points(len(task.plant.endpoints[0]))


class _Drawer:
    """One panel's artists, moved to each frame of the clock."""

    def __init__(self, axes: list, task: Task, view: ArmView | None, panel: Panel, limits) -> None:
        self.axes, self.task, self.view, self.panel, self.limits = axes, task, view, panel, limits
        self.errors = [step_errors(task, s, per) for s, per in zip(task.sequences, panel.performances)]
        self.tools: list = []
        self.arms, self.paths = [], []
        self.targets: list[list] = [[] for _ in task.sequences]  # per sequence its targets' artists
        if view is None:
            self._units_axes()
            return
        drawn = [[view.lines(x) for x in per.reshape(-1, per.shape[-1])] for per in panel.performances]
        self.ends = [np.array([[line[-1] for line in lines] for lines in seq]) for seq in drawn]
        self.bases = [np.array([[line[0] for line in lines] for lines in seq]) for seq in drawn]
        # per sequence (cycles * n, endpoints, dims): where each endpoint and its arm's base went
        shown = [None, *(v for _, v in VIEWS[1:])] if view.dims == 3 else [(0, 1)]
        self.shown = shown
        count = self.ends[0].shape[1]  # endpoint frames, one arm each
        nothing = np.zeros((1, view.dims))
        for ax, projection in zip(axes, shown):
            arms = [ax.plot(*projected(nothing, projection), "-o", color=ARM, lw=1.8, ms=3)[0] for _ in range(count)]
            bases = [ax.plot(*projected(nothing, projection), "s", color="0.2", ms=5)[0] for _ in range(count)]
            traces = [ax.plot(*projected(nothing, projection), "-", zorder=3, **PATH)[0] for _ in range(count)]
            traces += [ax.plot(*projected(nothing, projection), **BASE_PATH)[0] for _ in range(count)]
            self.arms.append((arms, bases))
            self.paths.append(traces)
        if view.dims == 3:
            for ax, projection in zip(axes, shown):
                for j, sequence in enumerate(task.sequences):
                    self.targets[j] += draw_targets(ax, projection, _targets(task, view, sequence), self.limits)
            frame_space_axes(axes, self.limits, view.unit, "")
        else:
            ax = axes[0]
            for j, sequence in enumerate(task.sequences):
                buttons = _targets(task, view, sequence)
                if len(buttons):
                    self.targets[j] += ax.plot(
                        buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=10, mew=1.4
                    )
            (xlim, ylim) = self.limits
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
            ax.set_aspect("equal")
            ax.set_xlabel(f"x ({view.unit})", fontsize=8)
            ax.set_ylabel(f"y ({view.unit})", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        self.title = axes[0].set_title(" \n \n \n ", fontsize=7.5)

    def _units_axes(self) -> None:
        ax = self.axes[0]
        first = self.panel.performances[0]
        ax.set_xlim(0.5, first.shape[1] + 0.5)
        values = np.concatenate([per.reshape(-1, per.shape[-1]) for per in self.panel.performances])
        low, high = float(values.min()), float(values.max())
        ax.set_ylim(low - 0.05 * (high - low + 1e-9), high + 0.05 * (high - low + 1e-9))
        self.unit_lines = [ax.plot([], [], "-o", ms=3, label=f"x{u + 1}")[0] for u in range(values.shape[1])]
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.tick_params(labelsize=7)
        ax.set_xlabel("step", fontsize=8)
        ax.set_ylabel("articulatory value", fontsize=8)
        ax.legend(fontsize=6, ncols=2)
        ax.grid(alpha=0.3)
        self.title = ax.set_title(" \n \n \n ", fontsize=7.5)

    def show(self, sequence: int, cycle: int, step: int) -> None:
        """Move the panel to ``step`` of ``cycle`` of ``sequence``."""
        per = self.panel.performances[sequence]
        x = per[cycle, step]
        error = float(self.errors[sequence][cycle, step])
        name = self.task.sequences[sequence].name
        cycles = f", cycle {cycle + 1}/{per.shape[0]}" if per.shape[0] > 1 else ""
        within = "within" if error <= self.task.tolerance else "OUTSIDE"
        self.title.set_text(
            f"{self.panel.label}\n{name}: step {step + 1}/{per.shape[1]}{cycles}\n"
            f"error {error:.2g} ({within} tolerance {self.task.tolerance:g})"
        )
        self.title.set_color("black" if error <= self.task.tolerance else "firebrick")
        if self.view is None:
            for unit, line in enumerate(self.unit_lines):
                line.set_data(np.arange(1, step + 2), per[cycle, : step + 1, unit])
            return
        for j, artists in enumerate(self.targets):  # the sequence performed in full, the others faint
            for artist in artists:
                artist.set_alpha(1.0 if j == sequence else OTHER_TARGETS)
        lines = self.view.lines(x)
        now = cycle * per.shape[1] + step + 1
        ends, bases_so_far = self.ends[sequence][:now], self.bases[sequence][:now]  # (now, endpoints, dims)
        for tool in self.tools:
            tool.remove()
        self.tools = []
        span = float(np.ptp(self.limits[0]))
        for ax, projection, (arms, bases), traces in zip(self.axes, self.shown, self.arms, self.paths):
            for k, line in enumerate(lines):
                self._set(arms[k], line, projection)
                self._set(bases[k], line[:1], projection)
                self._set(traces[k], ends[:, k], projection)
                self._set(traces[len(lines) + k], bases_so_far[:, k], projection)
            if self.view.tools is not None:
                for origin, axis in self.view.tools(x):
                    self.tools.append(tool_arrow(ax, projection, origin, TOOL_LENGTH * span * axis))

    def _set(self, artist, points: np.ndarray, projection) -> None:
        if projection is None:
            artist.set_data_3d(*points.T)
        else:
            artist.set_data(points[:, projection[0]], points[:, projection[1]])


def _shared_limits(task: Task, view: ArmView | None, panels: list[Panel]):
    """One set of limits for every panel: around every posture of every panel and the targets
    (a cube for a 3-D arm, a square otherwise); ``None`` for a plant drawn as its units."""
    if view is None:
        return None
    xs = [per.reshape(-1, per.shape[-1]) for panel in panels for per in panel.performances]
    points = view.points(xs, [_targets(task, view, s) for s in task.sequences])
    return cube_limits(points) if view.dims == 3 else square_limits(points)


def _drawers(figure: Figure, task: Task, view: ArmView | None, panels: list[Panel]) -> list[_Drawer]:
    """Each panel's axes (a row of :data:`VIEWS` for a 3-D arm) and its drawer, on shared limits."""
    limits = _shared_limits(task, view, panels)
    if view is not None and view.dims == 3:
        grid = figure.add_gridspec(len(panels), 3, width_ratios=SPACE_WIDTHS)
        rows = [space_panels(figure, grid, k) for k in range(len(panels))]
        return [_Drawer(axes, task, view, panel, limits) for axes, panel in zip(rows, panels)]
    columns = min(len(panels), 4)
    axes = figure.subplots(-(-len(panels) // columns), columns, squeeze=False).ravel()
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    return [_Drawer([ax], task, view, panel, limits) for ax, panel in zip(axes, panels)]
