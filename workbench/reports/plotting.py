"""Figures of solutions, in the manner of the paper's Figure 9.

Each panel overlays a sequence's postures, step by step, from light to dark (each endpoint
numbered with its step just beyond the hand, clear of the button it touches), the base as a square
and the buttons (the ``eq`` targets) as circles, with a key to all three: the links of a plant
that declares ``link_points`` (:class:`workbench.model.plants.Capabilities`). An arm whose endpoint
is measured in space (x, y and z: the Panda, the UR5) is drawn in 3-D (:func:`arm_view`): an
isometric view beside its top (x-y) and side (x-z) projections, in metres, each endpoint numbered,
and the frame axes its task constrains (``panda-circle``'s ``Zz``, the tool pointing down) as
arrows. Other plants (linear or function plants) are drawn as each articulatory unit's value over
the steps. Figures use :class:`matplotlib.figure.Figure` directly, so no GUI backend is ever
needed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from mpl_toolkits import mplot3d  # noqa: F401 (registers the "3d" projection)

from robots.robot import AXES, FRAME_AXES, Robot
from workbench.files import save_figure_file, target_problem
from workbench.model.plants import Plant, capabilities, length_unit
from workbench.model.task import Sequence, Task
from workbench.store.task_records import target_points

FIGURE_FORMATS = (".png", ".svg", ".pdf")
"""The formats a figure of ``workbench solve --plot`` can be saved in, by the file's extension:
the three the workbench draws and tests (matplotlib knows more, but some need extras, such as
LaTeX for ``.pgf``)."""


def figure_path_problem(path: str | Path) -> str:
    """Why a figure cannot be saved at ``path``, or ``""``, said of the path (a caller puts it
    first): a folder, an extension missing or not one of :data:`FIGURE_FORMATS` (any case), or a
    folder that is missing or cannot be written (:func:`workbench.files.target_problem`)."""
    path = Path(path)
    supported = ", ".join(FIGURE_FORMATS)
    if path.is_dir():
        return f"is a folder; give a file name ending in {supported}"
    if not path.suffix:
        return f"has no extension; give a file name ending in {supported}"
    if path.suffix.lower() not in FIGURE_FORMATS:
        return f"unsupported format {path.suffix!r}; supported: {supported}"
    return target_problem(path)


def square_limits(points: np.ndarray, margin: float = 0.08, least: float = 0.6) -> tuple:
    """Equal x and y ranges around ``points`` (k, 2), at least ``least`` wide."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (low + high), max(0.5 * float(np.max(high - low)) + margin, 0.5 * least)
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def sequence_points(task: Task, sequence: Sequence, x: np.ndarray) -> np.ndarray:
    """Every 2-D point a drawing of ``x`` (n, dof) on ``sequence`` shows: joints and buttons."""
    return linked_points(capabilities(task.plant).link_points, sequence.touch_points(len(task.plant.endpoints[0])), x)


def linked_points(link_points, buttons: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Every 2-D point a drawing of ``x`` (n, dof) shows: the joints by ``link_points`` (a
    plant's capability) and ``buttons`` (k, 2)."""
    points = [line[:, :2] for posture in x for line in link_points(posture)]
    points.append(buttons)
    return np.vstack(points)


ARM = (0.1, 0.2, 0.6)
"""The colour of the arm; a step's shade goes from :data:`FIRST_SHADE` (step 1) to 1."""

FIRST_SHADE = 0.35

STEP_LABEL_OFFSET = 10.0
"""Points between an endpoint and its step number, beyond the hand along the last link: clear of
the button circle (11 points across) the endpoint sits on, and of the arm itself."""


def _number_step(ax, step: int, line: np.ndarray, colour) -> None:
    """Write ``step`` just beyond the endpoint of ``line`` (a chain's points), along its last link."""
    point = line[-1, :2]
    reach = point - line[-2, :2] if len(line) > 1 else np.array([0.0, 1.0])
    norm = float(np.hypot(*reach))
    direction = reach / norm if norm > 1e-9 else np.array([0.0, 1.0])
    ax.annotate(
        str(step),
        point,
        textcoords="offset points",
        xytext=STEP_LABEL_OFFSET * direction,
        fontsize=6,
        color=colour,
        ha="center",
        va="center",
        zorder=4,  # over the later steps' links, which may pass over this endpoint
    )


def on_one_line(points: np.ndarray, tolerance: float = 1e-9) -> bool:
    """Whether the points ``(k, 2)`` lie on one straight line (their spread across it at most
    ``tolerance`` of their spread along it): an arm drawn so overlaps itself step after step."""
    centred = points - points.mean(axis=0)
    spread = np.linalg.svd(centred, compute_uv=False)
    return len(spread) > 1 and spread[0] > 0 and spread[1] <= tolerance * spread[0]


def draw_sequence(
    ax, task: Task, sequence: Sequence, x: np.ndarray, title: str, limits: tuple | None = None, numbers: bool = True
) -> None:
    """Overlay ``x`` (n, dof), the postures of ``sequence``'s steps, on ``ax``, light (first step)
    to dark (last), with the base (square), the buttons (circles) and, if ``numbers``, each step's
    number beside its endpoints. ``limits`` (x and y ranges) default to the drawing's own."""
    link_points = capabilities(task.plant).link_points
    draw_linked(ax, link_points, sequence.touch_points(len(task.plant.endpoints[0])), x, title, limits, numbers)


def draw_linked(
    ax,
    link_points,
    buttons: np.ndarray,
    x: np.ndarray,
    title: str,
    limits: tuple | None = None,
    numbers: bool = True,
    unit: str = "workspace units",
) -> None:
    """:func:`draw_sequence` from a plant's ``link_points`` and a sequence's ``buttons`` (k, 2);
    the axes' lengths in ``unit`` (:func:`workbench.model.plants.length_unit`)."""
    shades = np.linspace(0.35, 1.0, len(x))
    for step, (shade, posture) in enumerate(zip(shades, x), 1):
        colour = (0.1, 0.2, 0.6, shade)
        lines = link_points(posture)
        for line in lines:
            ax.plot(line[:, 0], line[:, 1], "-o", color=colour, lw=1.6, ms=2.5)
        base = lines[0][0]
        ax.plot(base[0], base[1], "s", color=(0.2, 0.2, 0.2, shade), ms=6)
        if numbers:  # opaque, so that step 1's number reads as well as the last's
            for line in lines:
                _number_step(ax, step, line, ARM)
    if len(buttons):
        ax.plot(buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=11, mew=1.5)
    if on_one_line(np.vstack([line[:, :2] for posture in x for line in link_points(posture)])):
        ax.text(
            0.5,
            0.96,
            "every posture lies on one line:\ndrawn over one another",
            transform=ax.transAxes,
            ha="center",
            va="top",
            fontsize=6.5,
            color="0.3",
        )
    xlim, ylim = limits or square_limits(linked_points(link_points, buttons, x))
    ax.set_aspect("equal")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel(f"x ({unit})", fontsize=8)
    ax.set_ylabel(f"y ({unit})", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)


def legend_handles(target: str = "button (target)") -> list[Line2D]:
    """The key of a posture drawing: base, buttons (``target``), first and last step's posture."""
    return [
        Line2D([], [], ls="none", marker="s", color=(0.2, 0.2, 0.2), ms=6, label="base"),
        Line2D([], [], ls="none", marker="o", mfc="none", mec="crimson", ms=11, mew=1.5, label=target),
        Line2D([], [], marker="o", color=(0.1, 0.2, 0.6, 0.35), lw=1.6, ms=2.5, label="first step's posture"),
        Line2D(
            [], [], marker="o", color=(0.1, 0.2, 0.6, 1.0), lw=1.6, ms=2.5, label="last step's posture (numbers: steps)"
        ),
    ]


def draw_units(ax, x: np.ndarray, title: str) -> None:
    """Each articulatory unit's value over the steps (a plant without links)."""
    steps = np.arange(1, len(x) + 1)
    for unit in range(x.shape[1]):
        ax.plot(steps, x[:, unit], "-o", label=f"x{unit + 1}")
    ax.set_xlabel("step")
    ax.set_ylabel("articulatory value")
    ax.set_xticks(steps)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)


@dataclass(frozen=True)
class ArmView:
    """How postures of an arm are drawn: its links (``lines``: a posture ``(dof,)`` to one
    polyline ``(k, dims)`` per endpoint frame), in ``dims`` 2 or 3 origin axes and ``unit``;
    for an arm in space whose task constrains a frame axis, ``tools``: a posture to per frame
    and constrained axis its origin and unit vector ``(m, 2, 3)``, named in ``tool_label``."""

    lines: Callable[[np.ndarray], list[np.ndarray]]
    dims: int
    unit: str
    tools: Callable[[np.ndarray], np.ndarray] | None = None
    tool_label: str = ""

    def points(self, xs: list[np.ndarray], targets: list[np.ndarray]) -> np.ndarray:
        """Every point a drawing of the postures ``xs`` (per sequence ``(n, dof)``) and the
        ``targets`` (per sequence ``(k, dims)``, NaN where free) shows, finite ones, ``(m, dims)``."""
        points = [line for x in xs for posture in np.asarray(x) for line in self.lines(posture)]
        points += [target[np.all(np.isfinite(target), axis=1)] for target in targets]
        return np.vstack([np.reshape(p, (-1, self.dims)) for p in points])


def arm_view(plant: Plant) -> ArmView | None:
    """The drawing of ``plant``'s postures: in 3-D for a robot that measures its endpoint
    frames' x, y and z (its links from :meth:`robots.Robot.link_points`, which the capability
    ``link_points`` leaves out when a frame axis is measured too, as ``panda-circle``'s ``Zz``;
    each measured axis an arrow), in 2-D for a plant that declares ``link_points``; ``None`` for
    one drawn as its units' values (:func:`draw_units`)."""
    declared = capabilities(plant)
    robot = declared.pinocchio
    unit = length_unit(plant)
    if robot is not None and set(AXES) <= set(robot.components):
        axes = list(dict.fromkeys(c[0] for c in robot.components if c not in AXES))  # "Zz" -> "Z"
        if not axes:
            return ArmView(robot.link_points, 3, unit)
        columns = tuple(FRAME_AXES.index(a) for a in axes)
        constrained = ", ".join(c for c in robot.components if c not in AXES)
        label = f"tool axis: {' and '.join(axes)} of {', '.join(robot.frames)} (the task constrains {constrained})"
        tools = partial(_tool_axes, robot, robot.model.createData(), columns)
        return ArmView(robot.link_points, 3, unit, tools, label)
    if declared.link_points is not None:
        return ArmView(declared.link_points, 2, unit)
    return None


def _tool_axes(robot: Robot, data: pin.Data, columns: tuple[int, ...], x: np.ndarray) -> np.ndarray:
    """Per endpoint frame of ``robot`` and each of its axes ``columns`` (0, 1, 2: X, Y, Z), the
    frame's origin and the axis's world unit vector at posture ``x``: ``(frames * axes, 2, 3)``
    (Pinocchio's frame placement, in ``data``, a scratch buffer of the drawing's own)."""
    pin.framesForwardKinematics(robot.model, data, robot.to_joint(np.asarray(x, dtype=float)))
    out = []
    for frame in robot.frames:
        placement = data.oMf[robot.model.getFrameId(frame)]
        out += [(placement.translation, placement.rotation[:, column]) for column in columns]
    return np.array(out, dtype=float)


TOOL_LENGTH = 0.08
"""The length of a tool-axis arrow, as a share of a 3-D drawing's span."""

VIEWS = (("isometric", None), ("top (x-y)", (0, 1)), ("side (x-z)", (0, 2)))
"""The panels of a 3-D drawing: an isometric view and two projections, by the axes they show."""

ISOMETRIC = {"elev": 35.264, "azim": -45.0}
"""The isometric view's elevation and azimuth (degrees): the three axes equally foreshortened."""

SPACE_WIDTHS = (1.35, 1.0, 1.0)
"""The widths of a 3-D drawing's panels: the isometric view wider, room for its z label."""

SPACE_GAP = 0.05
"""The space between a 3-D drawing's panels, a share of the figure's width (constrained layout's
``wspace``; its default, 0.02, let the isometric view's z label touch the next panel's y label)."""

TOOL = "darkorange"
"""The colour of a tool-axis arrow."""


def cube_limits(points: np.ndarray, margin: float = 0.06) -> np.ndarray:
    """Equal x, y and z ranges ``(3, 2)`` around ``points`` ``(k, 3)``, so that a metre is as
    long on every axis of every view."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (low + high), 0.5 * float(np.max(high - low)) * (1 + 2 * margin)
    return np.stack([centre - half, centre + half], axis=1)


def space_panels(figure: Figure, grid, row: int, column: int = 0) -> list:
    """The three axes of one 3-D drawing (:data:`VIEWS`) in ``grid`` (a gridspec), on ``row``,
    from ``column``: a 3-D axes, then two 2-D ones."""
    engine = figure.get_layout_engine()
    if isinstance(engine, ConstrainedLayoutEngine):
        engine.set(wspace=SPACE_GAP)  # its layout does not see the 3-D axes' z label
    axes = [figure.add_subplot(grid[row, column], projection="3d")]
    return axes + [figure.add_subplot(grid[row, column + k]) for k in (1, 2)]


def frame_space_axes(axes: list, limits: np.ndarray, unit: str, title: str) -> None:
    """Limits, labels, view and titles of :func:`space_panels`' axes; ``title`` over the first."""
    names = ("x", "y", "z")
    iso, *flat = axes
    iso.view_init(**ISOMETRIC)
    iso.set_xlim(*limits[0])
    iso.set_ylim(*limits[1])
    iso.set_zlim(*limits[2])
    iso.set_box_aspect((1, 1, 1))
    for name, setter in zip(names, (iso.set_xlabel, iso.set_ylabel, iso.set_zlabel)):
        setter(f"{name} ({unit})", fontsize=7, labelpad=-8 if name == "z" else -2)
    iso.tick_params(labelsize=6, pad=-2)
    iso.set_title(f"{title}\n{VIEWS[0][0]}" if title else VIEWS[0][0], fontsize=8)
    for ax, (name, (a, b)) in zip(flat, VIEWS[1:]):
        ax.set_xlim(*limits[a])
        ax.set_ylim(*limits[b])
        ax.set_aspect("equal")
        ax.set_xlabel(f"{names[a]} ({unit})", fontsize=7)
        ax.set_ylabel(f"{names[b]} ({unit})", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.grid(alpha=0.3)
        ax.set_title(name, fontsize=8)


def projected(points: np.ndarray, view) -> tuple:
    """The coordinates of ``points`` ``(k, 3)`` one view draws: all three, or the pair it shows."""
    return tuple(points.T) if view is None else (points[:, view[0]], points[:, view[1]])


def draw_space(
    axes: list,
    view: ArmView,
    targets: np.ndarray,
    x: np.ndarray,
    limits: np.ndarray,
    title: str = "",
) -> None:
    """Overlay ``x`` (n, dof) on :func:`space_panels`' three axes, light (step 1) to dark, the
    base a square, every endpoint numbered with its step (outwards from the endpoints' centre),
    the frame axes the task constrains as arrows (:attr:`ArmView.tools`) and the ``targets``
    (k, 3) as circles (a target with a free component as a dotted line along it)."""
    x = np.asarray(x)
    shades = np.linspace(FIRST_SHADE, 1.0, len(x))
    postures = [view.lines(posture) for posture in x]
    ends = np.array([line[-1] for lines in postures for line in lines])
    centre = 0.5 * (ends.min(axis=0) + ends.max(axis=0))
    span = float(np.ptp(limits[0]))
    numbered = (None, numbered_projection(ends))
    for ax, (_, shown) in zip(axes, VIEWS):
        for step, (shade, lines) in enumerate(zip(shades, postures), 1):
            colour = (*ARM, shade)
            for line in lines:
                ax.plot(*projected(line, shown), "-o", color=colour, lw=1.4, ms=2.0)
                if shown in numbered:
                    _number_space(ax, shown, step, line[-1], centre, span)
            ax.plot(*projected(lines[0][:1], shown), "s", color=(0.2, 0.2, 0.2, shade), ms=5)
            if view.tools is not None:
                _draw_tools(ax, shown, view.tools(x[step - 1]), span, shade)
        draw_targets(ax, shown, targets, limits)
    frame_space_axes(axes, limits, view.unit, title)


def numbered_projection(ends: np.ndarray) -> tuple[int, int]:
    """The projection of :data:`VIEWS` whose endpoints ``ends`` (k, 3) are numbered beside the
    isometric view's: the one they spread widest in (the larger of their narrower extents), so
    that a circle in a plane is numbered where it is a circle, not a line of numbers on top of
    one another."""
    projections = [shown for _, shown in VIEWS[1:]]
    extents = [min(np.ptp(ends[:, a]), np.ptp(ends[:, b])) for a, b in projections]
    return projections[int(np.argmax(extents))]


def _number_space(ax, shown, step: int, end: np.ndarray, centre: np.ndarray, span: float) -> None:
    """Write ``step`` beside the endpoint ``end``, outwards from the endpoints' ``centre``."""
    away = end - centre
    if shown is not None:
        away = away[list(shown)]
    norm = float(np.linalg.norm(away))
    direction = away / norm if norm > 1e-9 else np.eye(len(away))[-1]
    if shown is None:
        ax.text(*(end + 0.07 * span * direction), str(step), fontsize=6, color="black", ha="center", va="center")
        return
    ax.annotate(
        str(step),
        end[list(shown)],
        textcoords="offset points",
        xytext=STEP_LABEL_OFFSET * direction,
        fontsize=6,
        ha="center",
        va="center",
    )


def _draw_tools(ax, shown, tools: np.ndarray, span: float, shade: float) -> None:
    """Each (origin, unit axis) of ``tools`` as an arrow :data:`TOOL_LENGTH` of ``span`` long."""
    for origin, axis in tools:
        tool_arrow(ax, shown, origin, TOOL_LENGTH * span * axis, shade)


def tool_arrow(ax, shown, origin: np.ndarray, vector: np.ndarray, alpha: float = 1.0):
    """An arrow from ``origin`` along ``vector`` (3-D) in a view of :data:`VIEWS` (``shown``:
    ``None`` for the isometric one, else the pair of axes it shows); the artist, to remove."""
    if shown is None:
        return ax.quiver(*origin, *vector, color=TOOL, alpha=alpha, lw=1.3, arrow_length_ratio=0.35)
    a, b = shown
    return ax.annotate(
        "",
        (origin[a] + vector[a], origin[b] + vector[b]),
        (origin[a], origin[b]),
        arrowprops={"arrowstyle": "-|>", "color": TOOL, "alpha": alpha, "lw": 1.3, "shrinkA": 0, "shrinkB": 0},
    )


def draw_targets(ax, shown, targets: np.ndarray, limits: np.ndarray) -> list:
    """``targets`` (k, 3) as hollow circles; one with a free component as a dotted line along
    that axis, across the limits (a point in a projection that does not show the free axis).
    The artists drawn."""
    drawn = []
    for point in targets:
        free = np.flatnonzero(~np.isfinite(point))
        if len(free) and (shown is None or free[0] in shown):
            line = np.repeat(point[None], 2, axis=0)
            line[:, free[0]] = limits[free[0]]
            drawn += ax.plot(*projected(line, shown), ":", color="crimson", lw=1.3)
        else:
            drawn += ax.plot(*projected(point[None], shown), "o", mfc="none", mec="crimson", ms=9, mew=1.3)
    return drawn


def space_legend(view: ArmView, targets: list[np.ndarray]) -> list[Line2D]:
    """The key of a 3-D drawing: :func:`legend_handles`, a target with a free coordinate if one
    of ``targets`` (per sequence, :func:`draw_space`'s) has one, and the tool axis."""
    handles = legend_handles("target")
    if any(np.isnan(target).any() for target in targets):
        handles.insert(2, Line2D([], [], ls=":", color="crimson", lw=1.3, label="target, one coordinate free"))
    if view.tools is not None:
        handles.append(Line2D([], [], color=TOOL, lw=1.2, marker=">", ms=4, label=view.tool_label))
    return handles


def figure_legend(figure: Figure, handles: list, labels: list[str], most: int, **options) -> Legend:
    """``figure``'s legend below its axes (``loc="outside lower center"``) in as many columns, at
    most ``most``, as fit across the figure, measured: a legend wider than the figure is cut at
    both edges (constrained layout makes room below the axes, never beside)."""
    for columns in range(min(most, len(labels)), 1, -1):
        legend = figure.legend(handles, labels, loc="outside lower center", ncols=columns, **options)
        if legend.get_window_extent().width <= LEGEND_SHARE * figure.bbox.width:
            return legend
        legend.remove()
    return figure.legend(handles, labels, loc="outside lower center", ncols=1, **options)


LEGEND_SHARE = 0.97
"""The most of a figure's width a legend below it may take (:func:`figure_legend`)."""


def plot_postures(
    task: Task, xs: list[np.ndarray], path: str | Path, title: str = "", also: tuple[str, ...] = ()
) -> Path:
    """Draw every sequence of ``xs`` (per sequence ``(n, dof)``) on ``task`` and save to ``path``
    (the format follows the suffix: ``.png``, ``.svg``, ``.pdf``), and to the same path with
    each suffix in ``also`` (the figure is drawn once). An arm in space gets a row of three
    views per sequence (:func:`draw_space`), on one cube of limits."""
    view = arm_view(task.plant)
    xs = [np.asarray(x) for x in xs]
    if view is not None and view.dims == 3:
        figure = _space_figure(task, view, xs)
    else:
        figure = _flat_figure(task, view, xs)
    if title:
        figure.suptitle(title, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for target in (path, *(path.with_suffix(suffix) for suffix in also)):
        save_figure_file(figure, target, dpi=120)
    return path


def _flat_figure(task: Task, view: ArmView | None, xs: list[np.ndarray]) -> Figure:
    """The sequences side by side, four to a row, each drawn in the plane (or as units' values)."""
    count = len(xs)
    columns = min(count, 4)
    rows = int(np.ceil(count / columns))
    figure = Figure(figsize=(max(3.6 * columns, 5.0), 3.6 * rows + 0.7), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for ax, x, sequence in zip(axes, xs, task.sequences):
        label = f"{sequence.name} ({len(sequence)} steps)"
        if view is not None:
            buttons = sequence.touch_points(len(task.plant.endpoints[0]))
            draw_linked(ax, view.lines, buttons, x, label, unit=view.unit)
        else:
            draw_units(ax, x, label)
    for ax in axes[count:]:
        ax.set_visible(False)
    if view is not None:
        handles = legend_handles()
        figure_legend(figure, handles, [h.get_label() for h in handles], most=len(handles), fontsize=7)
    return figure


def _space_figure(task: Task, view: ArmView, xs: list[np.ndarray]) -> Figure:
    """Per sequence a row of :data:`VIEWS`, on one cube of limits, with the key below."""
    targets = [target_points(task.plant, sequence) for sequence in task.sequences]
    limits = cube_limits(view.points(xs, targets))
    figure = Figure(figsize=(12.0, 4.2 * len(xs) + 1.2), layout="constrained")
    grid = figure.add_gridspec(len(xs), 3, width_ratios=SPACE_WIDTHS)
    for row, (x, sequence, target) in enumerate(zip(xs, task.sequences, targets)):
        axes = space_panels(figure, grid, row)
        draw_space(axes, view, target, x, limits, f"{sequence.name} ({len(sequence)} steps)")
    handles = space_legend(view, targets)
    figure_legend(figure, handles, [h.get_label() for h in handles], most=len(handles), fontsize=7)
    return figure
