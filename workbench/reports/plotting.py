"""Figures of solutions, in the manner of the paper's Figure 9.

Each panel overlays a sequence's postures, step by step, from light to dark (each endpoint
numbered with its step just beyond the hand, clear of the button it touches), the base as a square
and the buttons (the ``eq`` targets) as circles, with a key to all three: the links of a plant
that declares ``link_points`` (:class:`workbench.model.plants.Capabilities`). Other plants (linear or
function plants) are drawn as each articulatory unit's value over the steps. Figures
use :class:`matplotlib.figure.Figure` directly, so no GUI backend is ever needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from workbench.files import save_figure_file, target_problem
from workbench.model.plants import capabilities, drawable
from workbench.model.task import Sequence, Task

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
    )


def draw_sequence(
    ax, task: Task, sequence: Sequence, x: np.ndarray, title: str, limits: tuple | None = None, numbers: bool = True
) -> None:
    """Overlay ``x`` (n, dof), the postures of ``sequence``'s steps, on ``ax``, light (first step)
    to dark (last), with the base (square), the buttons (circles) and, if ``numbers``, each step's
    number beside its endpoints. ``limits`` (x and y ranges) default to the drawing's own."""
    link_points = capabilities(task.plant).link_points
    draw_linked(ax, link_points, sequence.touch_points(len(task.plant.endpoints[0])), x, title, limits, numbers)


def draw_linked(
    ax, link_points, buttons: np.ndarray, x: np.ndarray, title: str, limits: tuple | None = None, numbers: bool = True
) -> None:
    """:func:`draw_sequence` from a plant's ``link_points`` and a sequence's ``buttons`` (k, 2)."""
    shades = np.linspace(0.35, 1.0, len(x))
    for step, (shade, posture) in enumerate(zip(shades, x), 1):
        colour = (0.1, 0.2, 0.6, shade)
        lines = link_points(posture)
        for line in lines:
            ax.plot(line[:, 0], line[:, 1], "-o", color=colour, lw=1.6, ms=2.5)
        base = lines[0][0]
        ax.plot(base[0], base[1], "s", color=(0.2, 0.2, 0.2, shade), ms=6)
        if numbers:
            for line in lines:
                _number_step(ax, step, line, colour)
    if len(buttons):
        ax.plot(buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=11, mew=1.5)
    xlim, ylim = limits or square_limits(linked_points(link_points, buttons, x))
    ax.set_aspect("equal")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("x (workspace units)", fontsize=8)
    ax.set_ylabel("y (workspace units)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)


def legend_handles() -> list[Line2D]:
    """The key of a posture drawing: base, buttons, first and last step's posture."""
    return [
        Line2D([], [], ls="none", marker="s", color=(0.2, 0.2, 0.2), ms=6, label="base"),
        Line2D([], [], ls="none", marker="o", mfc="none", mec="crimson", ms=11, mew=1.5, label="button (target)"),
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


def plot_postures(
    task: Task, xs: list[np.ndarray], path: str | Path, title: str = "", also: tuple[str, ...] = ()
) -> Path:
    """Draw every sequence of ``xs`` (per sequence ``(n, dof)``) on ``task`` and save to ``path``
    (the format follows the suffix: ``.png``, ``.svg``, ``.pdf``), and to the same path with
    each suffix in ``also`` (the figure is drawn once)."""
    linked = drawable(task.plant)
    count = len(xs)
    columns = min(count, 4)
    rows = int(np.ceil(count / columns))
    figure = Figure(figsize=(max(3.6 * columns, 5.0), 3.6 * rows + 0.5), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for ax, x, sequence in zip(axes, xs, task.sequences):
        label = f"{sequence.name} ({len(sequence)} steps)"
        if linked:
            draw_sequence(ax, task, sequence, np.asarray(x), label)
        else:
            draw_units(ax, np.asarray(x), label)
    for ax in axes[count:]:
        ax.set_visible(False)
    if title:
        figure.suptitle(title, fontsize=10)
    if linked:
        figure.legend(handles=legend_handles(), loc="outside lower center", ncols=4, fontsize=7)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for target in (path, *(path.with_suffix(suffix) for suffix in also)):
        save_figure_file(figure, target, dpi=120)
    return path
