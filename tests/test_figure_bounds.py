"""No legend, title or axis label outside its figure: every kind of figure the compare,
compare-robots and paper studies write, measured with matplotlib's ``get_tightbbox`` as it is
saved (the figure laid out at the saving dots per inch, as ``savefig`` would draw it).

The study figures are drawn from one small results folder made once for the module, in this
process and without a worker pool: two fast real methods (the pseudoinverse and the Jacobian
transpose) and three test doubles that answer at once with the histories of a learner (trials,
teacher-forced and recalled, a long label, plant evaluations reported), a network trained in
epochs and a multi-start solver, on a planar task with one sequence, one with four, the linear
task and a Panda task. The paper's figures come from its studies at reduced size (slow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from shared import isolated_plugins

from workbench import Method, Solution, recording, register
from workbench.reports.figures import DRAWERS
from workbench.running.study import FIGURES, MethodSpec, Study

TASKS = ("line-a", "four-squares", "toy-linear", "panda-circle")
SEEDS = 2
SLACK = 1.0
"""Pixels an artist may reach past the figure's edge (rounding)."""


def _centre(task, seed: int, spread: float = 0.01) -> list[np.ndarray]:
    """Every step near the centre of the bounds, jittered by the seed."""
    rng = np.random.default_rng(seed)
    plant = task.plant
    centre = np.where(np.isfinite(plant.lower + plant.upper), 0.5 * (plant.lower + plant.upper), 0.0)
    return [
        np.clip(centre + rng.uniform(-spread, spread, (len(s), plant.dof)), plant.lower, plant.upper)
        for s in task.sequences
    ]


class Trials(Method):
    """A learner's history at once: 40 teacher-forced trials, a recall every 8, plant evaluations."""

    unit = "trial"

    def solve(self, task, seed):
        clock, xs = recording(), _centre(task, seed)
        history = []
        for trial in range(1, 41):
            history.append(clock.record(trial, [x * trial / 40 for x in xs], "trial"))
            if trial % 8 == 0:
                history.append(clock.record(trial, [x * trial / 40 for x in xs], "recall"))
        return Solution(x=xs, history=history, info={"plant_evaluations": 4000 + 100 * seed})


class Epochs(Method):
    """A network trained in epochs: ten records."""

    unit = "epoch"

    def solve(self, task, seed):
        clock, xs = recording(), _centre(task, seed, 0.05)
        return Solution(x=xs, history=[clock.record(e, [x * e / 10 for x in xs]) for e in range(1, 11)])


class Starts(Method):
    """Three starts of five iterations each, then the result: the second start."""

    def solve(self, task, seed):
        clock = recording()
        starts = [_centre(task, seed + 10 * s, 0.1 / (s + 1)) for s in range(3)]
        history = [clock.record(5 * s + i, xs, "iterate", s) for s, xs in enumerate(starts) for i in range(1, 6)]
        history.append(clock.record(15, starts[1], "result", 1))
        return Solution(x=starts[1], history=history)


STUDY = Study(
    name="bounds",
    description="every kind of study figure, small",
    tasks=TASKS,
    methods=(
        MethodSpec("pseudoinverse"),
        MethodSpec("jacobian-transpose"),
        MethodSpec("bounds-trials", {}, "bounds-trials[a-long-variant-label+learned-model]"),
        MethodSpec("bounds-epochs"),
        MethodSpec("bounds-starts"),
    ),
    seeds=SEEDS,
)


def build(folder: Path) -> None:
    """:data:`STUDY`'s rows computed here, one cell at a time, into a study folder as a run writes
    it (store, CSV files, task and method records)."""
    from workbench.running.pool import compute
    from workbench.running.study import cells
    from workbench.running.study_runner import method_records
    from workbench.store.method_records import write_method_records
    from workbench.store.results_io import ResultStore
    from workbench.store.task_records import write_task_records

    store = ResultStore(folder)
    try:
        write_task_records(folder, list(TASKS))
        write_method_records(folder, method_records(list(STUDY.methods)))
        for cell in cells(STUDY, list(STUDY.methods), list(TASKS), SEEDS):
            if (cell.task, cell.method) != ("panda-circle", "jacobian-transpose"):  # 90 s a seed
                store.append(*compute((cell,)))
    finally:
        store.finish()


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """A small study folder (module docstring), the test doubles registered only while it is made."""
    folder = tmp_path_factory.mktemp("bounds")
    with pytest.MonkeyPatch.context() as patch, isolated_plugins(patch):
        for name, method in (("bounds-trials", Trials), ("bounds-epochs", Epochs), ("bounds-starts", Starts)):
            register(name)(method)
        build(folder)
    return folder


def outside(figure: Figure) -> list[str]:
    """The legends, titles and axis labels of ``figure`` (its subfigures' too) that reach past its
    edges, laid out as saved: each named with its box and the figure's, in pixels."""
    figure.draw_without_rendering()  # runs a layout engine still set, as savefig's draw does
    edge = figure.bbox
    found = []
    for name, artist in _checked(figure):
        if not artist.get_visible() or (hasattr(artist, "get_text") and not artist.get_text()):
            continue
        box = artist.get_tightbbox()
        if box is None:
            continue
        if box.x0 < edge.x0 - SLACK or box.y0 < edge.y0 - SLACK or box.x1 > edge.x1 + SLACK or box.y1 > edge.y1 + SLACK:
            found.append(f"{name} {box.bounds} beyond the figure {edge.bounds}")
    return found


def _checked(figure) -> list[tuple[str, object]]:
    """(name, artist) of every legend, title and axis label of ``figure`` and its subfigures."""
    artists = [(f"figure legend {k}", legend) for k, legend in enumerate(figure.legends)]
    artists += [(f"figure {name}", getattr(figure, f"_{name}")) for name in ("suptitle", "supxlabel", "supylabel")]
    artists = [(name, artist) for name, artist in artists if artist is not None]
    for k, ax in enumerate(figure.axes):
        if not ax.get_visible():
            continue
        texts = [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        if hasattr(ax, "zaxis"):
            texts.append(ax.zaxis.label)
        artists += [(f"axes {k} {text.get_text()!r}", text) for text in texts]
        if ax.get_legend() is not None:
            artists.append((f"axes {k} legend", ax.get_legend()))
    for sub in figure.subfigs:
        artists += _checked(sub)
    return artists


@pytest.fixture
def saved(monkeypatch) -> list[tuple[str, list[str]]]:
    """Every figure saved in the test, checked (:func:`outside`) instead of written: (file, what
    reaches past its edges). An empty file stands for the image, for the atomic rename after."""
    checked = []

    def check(figure, fname, *, dpi=None, **options):
        if dpi is not None:
            figure.set_dpi(dpi)
        checked.append((Path(fname).name, outside(figure)))
        Path(fname).write_bytes(b"")

    monkeypatch.setattr(Figure, "savefig", check)
    return checked


@pytest.mark.slow  # the figures of four tasks take 20 s to lay out beside other processes
@pytest.mark.parametrize("kind", FIGURES)
def test_every_study_figure_keeps_its_legends_and_titles_inside(folder, saved, kind):
    from workbench.store.results_io import read_table

    DRAWERS[kind](folder, read_table(folder, "results.csv"))
    assert saved, f"no {kind} figure drawn"
    assert [(name, problems) for name, problems in saved if problems] == []


@pytest.mark.slow
def test_convergence_panels_hold_one_unit_each_and_name_each_curve_once(folder, saved, monkeypatch):
    from workbench.reports import figures
    from workbench.store.results_io import read_table

    drawn = []
    monkeypatch.setattr(figures, "save_figure", lambda figure, stem: drawn.append((stem.name, figure)) or [])
    figures.draw_convergence(folder, read_table(folder, "results.csv"))
    assert sorted(name for name, _ in drawn) == sorted(TASKS)
    for name, figure in drawn:
        xlabels = sorted(ax.get_xlabel() for ax in figure.axes)
        assert xlabels == ["epochs (log)", "iterations (log)", "seconds since solve began (log)", "trials (log)"]
        [legend] = figure.legends
        labels = [text.get_text() for text in legend.get_texts()]
        assert "bounds-starts: the answer it returns (median over seeds)" in labels
        assert f"bounds-starts ({SEEDS} seeds; least error so far over its starts in turn)" in labels
        assert not [label for label in labels if label.count("(") > 1 or ") (" in label]
        unit = "m" if name.startswith("panda") else "workspace units"
        assert unit in figure.axes[0].get_ylabel() and f"({unit};" in figure.axes[0].get_ylabel()


def paper_studies() -> list[str]:
    from workbench.running.catalogue import load_study

    return list(load_study("paper").studies)


@pytest.mark.parametrize("name", paper_studies())
def test_every_paper_figure_keeps_its_legends_and_titles_inside(paper_run, saved, name):
    from workbench.paper.reproduction import draw_paper_figures
    from workbench.running.catalogue import load_study

    record, folder = paper_run.study(name)
    assert record["status"] == "done"
    saved.clear()  # what the run saved, if this process ran it
    draw_paper_figures(load_study(name), folder)
    assert saved, f"{name} drew no figure"
    assert [(file, problems) for file, problems in saved if problems] == []


def test_the_check_finds_a_legend_past_the_edge(saved, tmp_path):
    from workbench.files import save_figure_file

    figure = Figure(figsize=(3.0, 2.0), layout="constrained")
    ax = figure.subplots()
    ax.plot([0, 1], label="a label far too long for a figure three inches wide, in one column")
    figure.legend(loc="outside lower center")
    ax.set_title("a title")
    save_figure_file(figure, tmp_path / "wide.png", dpi=120)
    [(_, problems)] = saved
    assert len(problems) == 1 and problems[0].startswith("figure legend 0")


def colliding_tick_labels(figure: Figure, dpi: float = 120) -> list[str]:
    """The pairs of tick labels (major and minor, of one axis or of two: panels side by side) of
    ``figure`` that overlap or touch (boxes within a pixel), laid out as saved at ``dpi``: each
    named with its axes, its axis and both texts."""
    figure.set_dpi(dpi)
    figure.draw_without_rendering()
    boxes = []
    for k, ax in enumerate(figure.axes):
        if not ax.get_visible() or hasattr(ax, "zaxis"):
            continue
        for axis in (ax.xaxis, ax.yaxis):
            low, high = sorted(axis.get_view_interval())
            boxes += [
                (f"axes {k} {axis.axis_name} {tick.label1.get_text()!r}", tick.label1.get_window_extent().padded(1.0))
                for tick in axis.get_major_ticks() + axis.get_minor_ticks()
                if tick.label1.get_visible() and tick.label1.get_text() and low <= tick.get_loc() <= high
            ]
    return [
        f"{a} touches {b}" for i, (a, box) in enumerate(boxes) for b, other in boxes[i + 1 :] if box.overlaps(other)
    ]


def labelled_ticks(axis) -> list[tuple[float, str]]:
    """(value, text) of every labelled major tick within ``axis``'s view, drawn."""
    axis.axes.figure.draw_without_rendering()
    low, high = sorted(axis.get_view_interval())
    ticks = axis.get_major_ticks()
    return [(t.get_loc(), t.label1.get_text()) for t in ticks if t.label1.get_text() and low <= t.get_loc() <= high]


# a convergence panel's seconds (the review's "3×10⁻⁵4×10⁻⁵"), a profile's narrow tau, a ratio
# panel under a decade, a max error over twelve decades, wall times over six
SPANS = ((7e-6, 7e-5), (1.0, 1.17), (1.0, 1.37), (0.95, 2.6), (1e-12, 1.0), (1e-3, 1e3), (2.0, 9.0))


@pytest.mark.parametrize("which", ("x", "y"))
@pytest.mark.parametrize("span", SPANS)
def test_log_axis_tick_labels_never_touch_and_label_at_least_two_ticks(span, which):
    from workbench.reports.figures import log_scale

    figure = Figure(figsize=(2.5, 2.0) if which == "x" else (2.0, 2.5), layout="constrained")  # axes 2 inches
    ax = figure.subplots()
    (ax.plot(span, [1, 2]) if which == "x" else ax.plot([1, 2], span))
    log_scale(ax, which)
    (ax.set_xlim if which == "x" else ax.set_ylim)(*span)
    assert colliding_tick_labels(figure) == []
    labelled = labelled_ticks(ax.xaxis if which == "x" else ax.yaxis)
    assert len(labelled) >= 2, labelled


@pytest.mark.parametrize("span", ((5e-4, 3.6e-2), (0.8, 50.0)))
def test_log_x_tick_labels_reach_at_most_half_an_em_past_the_axes(span):
    """ur5-square's convergence panels side by side: the seconds' first label (5×10⁻⁴, at the
    axis's left end) reached into the gap as far as the iterations' last (50, at its right end)."""
    from workbench.reports.figures import OVERHANG, log_scale

    figure = Figure(figsize=(5.5, 3.0), layout="constrained")
    ax = figure.subplots()
    log_scale(ax, "x")
    ax.set_xlim(*span)
    labelled = labelled_ticks(ax.xaxis)
    em = ax.xaxis.get_major_ticks()[0].label1.get_fontsize() * figure.dpi / 72
    box = ax.get_window_extent()
    for tick in ax.xaxis.get_major_ticks():
        if tick.label1.get_text() and span[0] <= tick.get_loc() <= span[1]:
            extent = tick.label1.get_window_extent()
            assert box.x0 - OVERHANG * em <= extent.x0 and extent.x1 <= box.x1 + OVERHANG * em, tick.label1.get_text()
    assert len(labelled) >= 2


@pytest.mark.parametrize(
    ("span", "plain"),
    [((0.95, 2.6), True), ((1.0, 1.17), True), ((1e-3, 9e3), True), ((7e-6, 7e-5), False), ((1e-12, 1.0), False)],
)
def test_a_log_axis_is_labelled_in_plain_numbers_or_powers_of_ten_never_both(span, plain):
    from workbench.reports.figures import log_scale

    figure = Figure(figsize=(3.0, 5.0), layout="constrained")
    ax = figure.subplots()
    log_scale(ax, "y")
    ax.set_ylim(*span)
    texts = [text for _, text in labelled_ticks(ax.yaxis)]
    powers = [text for text in texts if "10^" in text]
    assert powers == ([] if plain else texts), texts
    if plain:
        assert all(float(text) > 0 for text in texts)  # "2", "1.5", never "2×10⁰"


@pytest.mark.slow  # a convergence figure: 3 s
def test_a_convergence_figure_over_one_decade_of_seconds_keeps_its_tick_labels_apart(tmp_path, monkeypatch):
    """The review's case: one seed of two methods on cyclic-square, answering within 8 to 71
    microseconds (matplotlib labelled its minor ticks there, "3×10⁻⁵4×10⁻⁵" touching)."""
    import pandas as pd

    from workbench.reports import figures
    from workbench.store.task_records import write_task_records

    write_task_records(tmp_path, ["cyclic-square"])
    errors = {"jacobian-transpose": [0.29, 0.13, 0.017, 2.9e-3, 3.2e-4, 6.6e-5, 2.7e-5, 3.2e-6, 8.4e-7]}
    errors["pseudoinverse"] = [0.059, 1.9e-4, 4.8e-12]
    start = {"jacobian-transpose": 8.3e-6, "pseudoinverse": 11.6e-6}
    histories = pd.DataFrame(
        [
            ("cyclic-square", method, method[:4], 0, k + 1, "iteration", "iterate", 0, start[method] * (k + 1), error)
            for method, values in errors.items()
            for k, error in enumerate(values)
        ],
        columns=["task", "method", "param_hash", "seed", "iteration", "unit", "kind", "start", "seconds", "error"],
    )
    results = pd.DataFrame({"task": "cyclic-square", "method": list(errors), "param_hash": [m[:4] for m in errors]})
    results["label"] = results["method"]
    drawn = []
    monkeypatch.setattr(figures, "read_table", lambda folder, name: histories)
    monkeypatch.setattr(figures, "save_figure", lambda figure, stem: drawn.append(figure) or [])
    figures.draw_convergence(tmp_path, results)
    [figure] = drawn
    assert colliding_tick_labels(figure) == []
    for ax in figure.axes:
        assert len(labelled_ticks(ax.xaxis)) >= 2 and len(labelled_ticks(ax.yaxis)) >= 2
