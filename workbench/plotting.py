"""Figures of solutions, in the manner of the paper's Figure 9.

Each panel overlays a sequence's postures, step by step, from light to dark (each endpoint
numbered with its step), the base as a square and the buttons (the ``eq`` targets) as circles. Plants without links (linear or function plants) are drawn
as each articulatory unit's value over the steps. Figures use :class:`matplotlib.figure.Figure`
directly, so no GUI backend is ever needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from workbench.constraints import ButtonConstraint
from workbench.task import Sequence, Task


def _buttons(sequence: Sequence, dims: int) -> np.ndarray:
    """The 2-D positions the steps ask an endpoint to touch (``eq`` pairs and buttons)."""
    points = []
    for step in sequence.steps:
        if isinstance(step, ButtonConstraint):
            points.append(step.button[:2])
            continue
        target = step.target
        for start in range(0, len(target) - 1, dims):
            pair = target[start:start + 2]
            if np.all(np.isfinite(pair)):
                points.append(pair)
    return np.array(points).reshape(-1, 2)


def _square_limits(points: np.ndarray, margin: float = 0.08, least: float = 0.6) -> tuple:
    """Equal x and y ranges around ``points`` (k, 2), at least ``least`` wide."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (low + high), max(0.5 * float(np.max(high - low)) + margin, 0.5 * least)
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def draw_sequence(ax, task: Task, sequence: Sequence, x: np.ndarray, title: str) -> None:
    """Overlay ``x`` (n, dof), the postures of ``sequence``'s steps, on ``ax``, light to dark,
    with the base, the step numbers at the endpoints and the buttons."""
    plant = task.plant
    shades = np.linspace(0.35, 1.0, len(x))
    drawn = []
    for step, (shade, posture) in enumerate(zip(shades, x), 1):
        lines = plant.link_points(posture)
        for line in lines:
            ax.plot(line[:, 0], line[:, 1], "-o", color=(0.1, 0.2, 0.6, shade), lw=1.6, ms=2.5)
            drawn.append(line[:, :2])
        base = lines[0][0]
        ax.plot(base[0], base[1], "s", color=(0.2, 0.2, 0.2, shade), ms=6)
        for line in lines:
            ax.annotate(str(step), line[-1, :2], textcoords="offset points", xytext=(3, 3), fontsize=6,
                        color=(0.1, 0.2, 0.6, shade))
    buttons = _buttons(sequence, len(getattr(plant, "coords", "xy")))
    if len(buttons):
        ax.plot(buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=11, mew=1.5)
        drawn.append(buttons)
    xlim, ylim = _square_limits(np.vstack(drawn))
    ax.set_aspect("equal")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("x (workspace units)", fontsize=8)
    ax.set_ylabel("y (workspace units)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)


def _draw_units(ax, x: np.ndarray, title: str) -> None:
    steps = np.arange(1, len(x) + 1)
    for unit in range(x.shape[1]):
        ax.plot(steps, x[:, unit], "-o", label=f"x{unit + 1}")
    ax.set_xlabel("step")
    ax.set_ylabel("articulatory value")
    ax.set_xticks(steps)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)


def plot_postures(task: Task, xs: list[np.ndarray], path: str | Path, title: str = "",
                  also: tuple[str, ...] = ()) -> Path:
    """Draw every sequence of ``xs`` (per sequence ``(n, dof)``) on ``task`` and save to ``path``
    (the format follows the suffix: ``.png``, ``.svg``, ``.pdf``), and to the same path with
    each suffix in ``also`` (the figure is drawn once)."""
    drawable = hasattr(task.plant, "link_points")
    count = len(xs)
    columns = min(count, 4)
    rows = int(np.ceil(count / columns))
    figure = Figure(figsize=(max(3.6 * columns, 5.0), 3.6 * rows + 0.5), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for ax, x, sequence in zip(axes, xs, task.sequences):
        label = f"{sequence.name} ({len(sequence)} steps)"
        if drawable:
            draw_sequence(ax, task, sequence, np.asarray(x), label)
        else:
            _draw_units(ax, np.asarray(x), label)
    for ax in axes[count:]:
        ax.set_visible(False)
    if title:
        figure.suptitle(title, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for target in (path, *(path.with_suffix(suffix) for suffix in also)):
        figure.savefig(target, dpi=120)
    return path
