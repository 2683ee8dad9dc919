"""``workbench animate`` and ``solve --animate`` refuse in one line, before anything is computed
or written: a task file other than the one the rows were computed on, a path no animation can be
written to (named by the option typed), a seed with no stored trajectory."""

from __future__ import annotations

from pathlib import Path

import pytest

from workbench.model.standard_tasks import load_task
from workbench.reports import animation

TASK = """\
name = "mine"
plant = "manipulator-1"
cyclic = true

[[sequences]]
name = "tri"
targets = [[0.5, -0.2], [0.5, 0.2], [0.2, 0.0]]
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """A study folder of one seed of pseudoinverse on cyclic-square and on the task file
    ``mine.toml`` (beside it), its rows stamped with their task's content as ``workbench run``
    stamps them."""
    from workbench.interface.registry import get
    from workbench.running.pool import compute
    from workbench.running.study import MethodSpec, Study, cells
    from workbench.store.inputs import Inputs
    from workbench.store.results_io import ResultStore
    from workbench.store.task_records import write_task_records

    root = tmp_path_factory.mktemp("animate")
    file = root / "mine.toml"
    file.write_text(TASK, encoding="utf-8")
    spec, files, tasks = MethodSpec("pseudoinverse"), {"mine": str(file)}, ["cyclic-square", "mine"]
    study = Study("mine", "a task and a task file", ("cyclic-square", str(file)), (spec,), seeds=1)
    store = ResultStore(root / "study")
    try:
        store.inputs = Inputs.of({"cyclic-square": "cyclic-square", **files}, {spec.method: get(spec.method).version})
        write_task_records(store.folder, tasks, files=files)
        for cell in cells(study, [spec], tasks, 1, files=files):
            store.append(*compute((cell,)))
    finally:
        store.finish()
    return root / "study"


@pytest.fixture
def edited(folder, tmp_path) -> Path:
    """``mine.toml`` with one target moved."""
    path = tmp_path / "mine.toml"
    path.write_text(TASK.replace("[0.2, 0.0]", "[0.3, 0.05]"), encoding="utf-8")
    return path


def test_animate_refuses_a_task_file_edited_since_its_rows_in_one_line_before_writing(
    folder, edited, tmp_path, workbench_main
):
    ran = workbench_main("animate", str(folder), "--task", str(edited), "--out", str(tmp_path / "a.gif"))
    assert ran.returncode == 2 and ran.stdout == ""
    assert len(ran.stderr.splitlines()) == 1, ran.stderr
    assert f"the task file {edited} differs from the task that" in ran.stderr
    assert "give the task file as it was then" in ran.stderr and "--recompute-changed" in ran.stderr
    assert not (tmp_path / "a.gif").exists()
    ran = workbench_main("animate", str(folder), "--task", str(edited))  # into the folder's animations/
    assert ran.returncode == 2 and not (folder / animation.ANIMATIONS).exists()


def test_animate_writes_nothing_when_one_of_its_tasks_cannot_be_animated(folder, workbench_main):
    ran = workbench_main("animate", str(folder))  # cyclic-square could be; mine is a task file not given
    assert ran.returncode == 2 and ran.stdout == ""
    assert "cannot animate task 'mine'" in ran.stderr and "--task FILE.toml" in ran.stderr
    assert not (folder / animation.ANIMATIONS).exists()


def test_the_task_file_the_rows_were_computed_on_is_loaded_to_animate_them(folder):
    from workbench.store.results_io import read_table

    rows = [row for _, row in read_table(folder, "results.csv").iterrows() if row.task == "mine"]
    assert rows and all(row.task_hash for row in rows)
    file = str(folder.parent / "mine.toml")
    task = animation._task_of_rows(folder, "mine", (file, load_task(file)), rows)
    assert task.name == "mine" and len(task.sequences[0]) == 3


@pytest.mark.slow  # two animations written (seconds under load)
def test_a_run_s_task_files_animate_its_tasks_of_its_own(folder, tmp_path):
    """As ``workbench run STUDY --tasks ...,mine.toml --animate`` animates its folder: with the
    run's task files, each task of a file of one's own is loaded from it (without them, the
    test above: refused)."""
    import shutil

    copy = shutil.copytree(folder, tmp_path / "study")
    written = animation.animate_folder(copy, task_files=["cyclic-square", str(folder.parent / "mine.toml")])
    assert sorted(path.name for path in written) == ["cyclic-square.gif", "mine.gif"]


def test_rows_of_an_earlier_layout_are_animated_on_the_task_as_given(folder, edited):
    from workbench.store.results_io import read_table

    rows = [row.copy() for _, row in read_table(folder, "results.csv").iterrows() if row.task == "mine"]
    for row in rows:
        row["task_hash"] = ""  # recorded no content: nothing to compare
    assert animation._task_of_rows(folder, "mine", (str(edited), load_task(edited)), rows).name == "mine"


@pytest.mark.parametrize("name", ["a.png", "a", "a.GIFF"])
def test_animate_out_of_another_format_names_the_option_typed(folder, tmp_path, workbench_main, name):
    ran = workbench_main("animate", str(folder), "--task", "cyclic-square", "--out", str(tmp_path / name))
    assert ran.returncode == 2 and ran.stdout == ""
    assert (
        ran.stderr
        == f"workbench: error: --out {tmp_path / name}: give a file name ending in .gif (or .mp4, with ffmpeg)\n"
    )


def test_animate_out_in_a_missing_folder_names_the_option_typed(folder, tmp_path, workbench_main):
    out = tmp_path / "missing" / "a.gif"
    ran = workbench_main("animate", str(folder), "--task", "cyclic-square", "--out", str(out))
    assert ran.returncode == 2
    assert ran.stderr == f"workbench: error: --out {out}: its folder {str(out.parent)!r} does not exist\n"


@pytest.fixture
def no_ffmpeg(monkeypatch):
    """ffmpeg not installed, whether or not it is."""
    monkeypatch.setattr(animation.FFMpegWriter, "isAvailable", classmethod(lambda cls: False))


def test_animate_out_mp4_without_ffmpeg_is_refused_before_anything_is_drawn(
    folder, tmp_path, workbench_main, no_ffmpeg
):
    ran = workbench_main("animate", str(folder), "--task", "cyclic-square", "--out", str(tmp_path / "a.mp4"))
    assert ran.returncode == 2 and ran.stdout == ""
    assert ran.stderr.startswith(f"workbench: error: --out {tmp_path / 'a.mp4'}: writing .mp4 needs ffmpeg")


def test_solve_animate_mp4_without_ffmpeg_is_refused_before_it_solves_or_plots(tmp_path, workbench_main, no_ffmpeg):
    plot, movie = tmp_path / "p.png", tmp_path / "x.mp4"
    ran = workbench_main("solve", "cyclic-square", "pseudoinverse", "--plot", str(plot), "--animate", str(movie))
    assert ran.returncode == 2 and ran.stdout == ""  # no row printed: nothing solved
    assert ran.stderr == (
        f"workbench: error: --animate {movie}: writing .mp4 needs ffmpeg, which is not installed; give a .gif path\n"
    )
    assert not plot.exists() and not movie.exists()


def test_a_seed_with_no_stored_trajectory_is_named_with_the_seeds_stored(folder, workbench_main):
    ran = workbench_main("animate", str(folder), "--seed", "5")
    assert ran.returncode == 2
    assert ran.stderr == (
        f"workbench: error: {folder} has no stored trajectory to animate for task 'cyclic-square' at seed 5 "
        "(its stored seeds: 0)\n"
    )
