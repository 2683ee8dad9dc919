"""Animations (``workbench animate``, ``solve --animate``) and the 3-D drawings of arms in space."""

from __future__ import annotations

from functools import partial
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from matplotlib.animation import FFMpegWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from workbench.errors import WorkbenchError
from workbench.measure.metrics import step_errors
from workbench.model.standard_tasks import load_task
from workbench.reports import animation
from workbench.reports.figures import _posture_grid
from workbench.reports.plotting import VIEWS, _flat_figure, _space_figure, arm_view, numbered_projection
from workbench.store.task_records import TaskRecord, task_record

MEGABYTE = 1e6


@pytest.fixture(scope="module")
def circle():
    return load_task("panda-circle")


@pytest.fixture(scope="module")
def circle_postures(circle):
    """Postures that move: each step a little further along every joint (not a solution)."""
    steps = len(circle.sequences[0])
    return [np.linspace(-0.3, 0.3, steps)[:, None] * np.linspace(1.0, 0.4, circle.plant.dof)[None, :]]


@pytest.fixture(scope="module")
def space_figure(circle, circle_postures):
    view = arm_view(circle.plant)
    figure = _space_figure(circle, view, circle_postures)
    FigureCanvasAgg(figure).draw()
    return figure


def test_an_arm_in_space_is_drawn_in_3d_in_metres_with_its_tool_axis(circle):
    view = arm_view(circle.plant)
    assert view.dims == 3 and view.unit == "m"
    assert view.tools is not None and "Zz" in view.tool_label
    tools = view.tools(np.zeros(circle.plant.dof))
    assert tools.shape == (1, 2, 3) and np.isclose(np.linalg.norm(tools[0, 1]), 1.0)
    # the tool axis's world z is the task's Zz, as the plant measures it
    assert np.isclose(tools[0, 1, 2], circle.plant.fk(np.zeros(circle.plant.dof))[3])
    assert arm_view(load_task("cyclic-square").plant).dims == 2
    assert arm_view(load_task("cyclic-square").plant).unit == "workspace units"


def test_the_3d_figure_has_three_views_in_metres_and_its_legend_inside(space_figure):
    axes = space_figure.axes
    assert axes[0].name == "3d" and [ax.get_title() for ax in axes[1:3]] == [name for name, _ in VIEWS[1:]]
    assert all("(m)" in ax.get_xlabel() for ax in axes)
    assert "workspace units" not in " ".join(ax.get_xlabel() + ax.get_ylabel() for ax in axes)
    legend = space_figure.legends[0]
    box, frame = legend.get_window_extent(), space_figure.bbox
    assert box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y0 >= frame.y0 and box.y1 <= frame.y1
    assert any("tool axis" in text.get_text() for text in legend.get_texts())


@pytest.fixture(scope="module")
def animation_figure(circle, circle_postures):
    """An animation's figure of the circle, at its first frame (one panel of one cycle)."""
    figure = Figure(figsize=(10.0, 4.9), layout="constrained")
    panel = animation.Panel("moving", [circle_postures[0][None]])
    for drawer in animation._drawers(figure, circle, arm_view(circle.plant), [panel]):
        drawer.show(0, 0, 0)
    FigureCanvasAgg(figure).draw()
    return figure


@pytest.mark.parametrize("drawing", ["space_figure", "animation_figure"])
def test_the_isometric_view_s_z_label_keeps_clear_of_the_top_view_s_y_label(drawing, request):
    figure = request.getfixturevalue(drawing)
    iso, top = figure.axes[:2]
    renderer = figure.canvas.get_renderer()
    z, y = iso.zaxis.label.get_window_extent(renderer), top.yaxis.label.get_window_extent(renderer)
    assert z.x1 + 5 <= y.x0, f"z label ends at {z.x1:.0f} px, the top view's y label begins at {y.x0:.0f} px"


def test_every_step_is_numbered_step_1_too(space_figure, circle):
    steps = {str(k) for k in range(1, len(circle.sequences[0]) + 1)}
    iso, top, side = space_figure.axes[:3]
    assert steps <= {text.get_text() for text in iso.texts}
    numbered = top if numbered_projection(np.array([[0, 0, 0], [1, 1, 0], [1, 0, 0]])) == (0, 1) else side
    assert steps <= {text.get_text() for text in numbered.texts + top.texts}


def test_a_circle_in_a_horizontal_plane_is_numbered_in_the_top_view():
    ends = np.c_[np.cos(np.linspace(0, 6, 16)), np.sin(np.linspace(0, 6, 16)), np.full(16, 0.2)]
    assert numbered_projection(ends) == (0, 1)
    assert numbered_projection(ends[:, [0, 2, 1]]) == (0, 2)


def _rows(label: str, seeds, smoothness, satisfied) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "task": "t",
            "method": label,
            "label": label,
            "seed": list(seeds),
            "status": ["satisfied" if ok else "not_satisfied" for ok in satisfied],
            "satisfied": list(satisfied),
            "smoothness": list(smoothness),
        }
    )


def test_the_representative_row_is_the_median_smoothness_of_the_satisfied_ones():
    rows = pd.concat(
        [
            _rows("a", range(5), [5.0, 1.0, 4.0, 2.0, 0.1], [True, True, True, True, False]),
            _rows("b", range(3), [3.0, 1.0, 2.0], [False, False, False]),
        ]
    )
    (a, how_a), (b, how_b) = animation.representative_rows(rows)
    assert (a.label, a.seed) == ("a", 3)  # smoothness 1, 2, 4, 5 of the satisfied: the smoother middle one
    assert "4 satisfied rows" in how_a
    assert (b.label, b.seed) == ("b", 2) and "none satisfied" in how_b


def test_a_long_clock_is_subsampled_to_the_frame_budget_and_keeps_its_ends():
    clock = animation._clock([np.zeros((3, 50, 2))])
    assert len(clock) <= animation.MAX_FRAMES and clock[0] == (0, 0, 0) and clock[-1] == (0, 2, 49)
    assert len(animation._clock([np.zeros((2, 4, 2))])) == 8


@pytest.fixture(scope="module")
def square_cycles():
    """Three synthetic cycles of cyclic-square: (task, Panel)."""
    task = load_task("cyclic-square")
    steps, dof = len(task.sequences[0]), task.plant.dof
    cycles = np.stack([np.full((steps, dof), 0.1 * k) + np.linspace(0, 0.3, steps)[:, None] for k in range(3)])
    return task, animation.Panel("synthetic", [cycles])


def test_a_panel_says_the_step_the_cycle_and_the_measured_error(square_cycles):
    task, panel = square_cycles
    drawers = animation._drawers(Figure(), task, arm_view(task.plant), [panel])
    drawers[0].show(0, 2, 1)
    measured = step_errors(task, task.sequences[0], panel.performances[0][2])[1]
    title = drawers[0].title.get_text()
    assert f"error {measured:.2g}" in title and "cycle 3/3" in title and "step 2/4" in title


@pytest.mark.slow  # a few seconds under load: 12 frames written
def test_a_planar_animation_has_a_frame_per_step_and_cycle(square_cycles, tmp_path):
    task, panel = square_cycles
    steps = len(task.sequences[0])
    path = animation.animate(task, [panel], tmp_path / "square.gif", "synthetic")
    with Image.open(path) as gif:
        assert gif.n_frames == 3 * steps
        durations = []
        for k in range(gif.n_frames):
            gif.seek(k)
            durations.append(gif.info["duration"])
    frame_ms = 1000 / animation.FPS
    assert durations[:-1] == [frame_ms] * (3 * steps - 1)  # every step its frame
    assert durations[-1] == frame_ms * (1 + animation.HOLD_FRAMES)  # the last held, then the loop
    assert path.stat().st_size < 1.5 * MEGABYTE


def test_an_animation_path_that_is_not_a_gif_is_refused_in_one_line(tmp_path):
    task = load_task("cyclic-square")
    panel = animation.Panel("p", [np.zeros((1, len(task.sequences[0]), task.plant.dof))])
    with pytest.raises(WorkbenchError, match="gif"):
        animation.animate(task, [panel], tmp_path / "a.png", "")
    if not FFMpegWriter.isAvailable():
        with pytest.raises(WorkbenchError, match="ffmpeg"):
            animation.animate(task, [panel], tmp_path / "a.mp4", "")


@pytest.mark.slow  # a tiny study (seconds) and its animations
def test_animate_writes_one_animation_per_task_of_a_folder(tmp_path, workbench_main):
    from workbench.reports.summary import write_reports
    from workbench.running.study import MethodSpec, Study
    from workbench.running.study_runner import run_study

    tiny = Study("tiny", "two drawn tasks", ("line-a", "cyclic-square"), (MethodSpec("pseudoinverse"),), seeds=2)
    run_study(tiny, tmp_path / "tiny", quiet=True, reports=partial(write_reports, figures=()))
    ran = workbench_main("animate", str(tmp_path / "tiny"))
    assert ran.returncode == 0, ran.stderr
    written = sorted(p.name for p in (tmp_path / "tiny" / "animations").iterdir())
    assert written == ["cyclic-square.gif", "line-a.gif"]
    for name in written:
        with Image.open(tmp_path / "tiny" / "animations" / name) as gif:
            assert gif.n_frames == len(load_task(name.removesuffix(".gif")).sequences[0])


@pytest.mark.slow  # trajopt on the Panda's circle (tens of seconds under load) and 48 frames in 3-D
def test_solve_animates_the_panda_circle_in_3d_over_several_cycles(tmp_path, workbench_main):
    ran = workbench_main("solve", "panda-circle", "trajopt", "--animate", str(tmp_path / "a.gif"))
    assert ran.returncode == 0, ran.stderr
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames >= 16 and gif.size[0] >= 800
    assert (tmp_path / "a.gif").stat().st_size < 1.5 * MEGABYTE


def _inside(figure) -> bool:
    box, frame = figure.legends[0].get_window_extent(), figure.bbox
    return box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y0 >= frame.y0 and box.y1 <= frame.y1


def test_a_planar_postures_figure_keeps_its_legend_inside_a_narrow_figure():
    task = load_task("cyclic-square")
    xs = [np.zeros((len(s), task.plant.dof)) for s in task.sequences]
    figure = _flat_figure(task, arm_view(task.plant), xs)
    FigureCanvasAgg(figure).draw()
    assert figure.get_figwidth() <= 5.0 and _inside(figure)


def test_the_study_postures_figure_draws_an_arm_in_space_in_3d_from_its_record():
    record = TaskRecord.of(task_record("panda-pick-place"))
    assert record.sequences[0].points.shape == (4, 3) and np.isnan(record.sequences[0].points[1, 2])  # height free
    row = SimpleNamespace(label="synthetic", seed=0, satisfied=False, max_error=0.5, smoothness=1.0)
    figure = _posture_grid(record, [(row, [np.zeros((4, record.plant.dof))])])
    FigureCanvasAgg(figure).draw()
    assert figure.axes[0].name == "3d" and "(m)" in figure.axes[1].get_xlabel() and _inside(figure)
