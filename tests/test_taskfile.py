"""Task files: every standard task loads; each field is read as documented; bad files are
refused with a message that names the field."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import TaskFileError, UnknownNameError
from workbench.model.constraints import ButtonConstraint
from workbench.model.standard_tasks import load_task, standard_task_names
from workbench.model.taskfile import load_task_file

STANDARD = {
    # name: (plant dof, target_dim, steps per sequence, cyclic)
    "toy-linear": (3, 2, [2], False),
    "cyclic-square": (6, 2, [4], True),
    "cyclic-square-cw": (6, 2, [4], True),
    "shifted-square": (6, 2, [4], True),
    "line-a": (6, 2, [5], False),
    "line-b": (6, 2, [5], False),
    "four-squares": (6, 2, [4, 4, 4, 4], True),
    "two-arm": (6, 4, [4], True),
    "planar-2link-arc": (2, 2, [5], False),
}


def test_every_standard_task_is_registered():
    assert standard_task_names() == sorted(STANDARD)


@pytest.mark.parametrize("name", sorted(STANDARD))
def test_standard_task_shape(name):
    task = load_task(name)
    dof, k, steps, cyclic = STANDARD[name]
    assert (task.plant.dof, task.plant.target_dim) == (dof, k)
    assert [len(s) for s in task.sequences] == steps
    assert all(s.cyclic == cyclic for s in task.sequences)
    assert task.tolerance == 0.01


def test_standard_geometry_matches_design():
    square = load_task("cyclic-square").sequences[0]
    np.testing.assert_allclose([s.target for s in square.steps], [[0.5, -0.2], [0.5, 0.2], [0.1, 0.2], [0.1, -0.2]])
    shifted = load_task("shifted-square").sequences[0]
    np.testing.assert_allclose(
        [s.target for s in shifted.steps], np.array([s.target for s in square.steps]) + [0, -0.2]
    )
    cw = load_task("cyclic-square-cw").sequences[0]
    assert {tuple(s.target) for s in cw.steps} == {tuple(s.target) for s in square.steps}

    # the signed area of a counterclockwise polygon is positive, of a clockwise one negative
    def area(seq):
        p = np.array([s.target for s in seq.steps])
        return 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])

    assert area(square) > 0 > area(cw)
    squares = load_task("four-squares").sequences
    centres = {s.name: np.mean([st.target for st in s.steps], axis=0) for s in squares}
    np.testing.assert_allclose(centres["top-left-ccw"], [0.15, 0.25])
    np.testing.assert_allclose(centres["bottom-right-ccw"], [0.45, -0.25])
    for s in squares:
        assert (area(s) > 0) == s.name.endswith("-ccw")
        assert area(s) == pytest.approx(0.04 if s.name.endswith("-ccw") else -0.04)
    arc = load_task("planar-2link-arc").sequences[0]
    points = np.array([s.target for s in arc.steps])
    np.testing.assert_allclose(np.hypot(*points.T), 0.75)
    np.testing.assert_allclose(np.degrees(np.arctan2(points[:, 1], points[:, 0])), [-30, -15, 0, 15, 30])
    a = {tuple(s.target) for s in load_task("line-a").sequences[0].steps}
    b = {tuple(s.target) for s in load_task("line-b").sequences[0].steps}
    assert a & b == {(0.3, 0.0)}
    two = load_task("two-arm").sequences[0]
    assert all(isinstance(s, ButtonConstraint) for s in two.steps)


def test_toy_linear_is_the_papers_example():
    task = load_task("toy-linear")
    np.testing.assert_array_equal(task.plant.C, [[1, 1, 0], [0, 1, 1]])
    np.testing.assert_array_equal(task.plant.lower, 0)
    np.testing.assert_array_equal(task.plant.upper, 1)
    first, second = task.sequences[0].steps
    assert first.kinds == ("eq", "free") and second.kinds == ("free", "eq")


def write(tmp_path, text: str, name: str = "task.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


HEADER = 'name = "t"\nplant = "manipulator-1"\n'


def test_kinds_ranges_constraints_and_criteria(tmp_path):
    path = write(
        tmp_path,
        HEADER
        + """
gain = [2.0, 1.0]
[smoothness]
weight = [1, 1, 2, 2, 2, 2]
domain = "joint"
posture = [0, 0, 0, 0, 0, 0]
posture_weight = 0.1
[[sequences]]
name = "s"
cyclic = true
targets = [[0.3, 0.0], [0.3, "*"], ["*", "*"]]
kinds = [["eq", "ge"], ["le", "free"], ["range", "free"]]
lower = [["*", "*"], ["*", "*"], [0.1, "*"]]
upper = [["*", "*"], ["*", "*"], [0.4, "*"]]
[[constraints]]
function = "articulatory"
components = [2, 3]
targets = [0.0, 0.0]
kinds = ["ge", "ge"]
[[criteria]]
function = "norm"
gain = 0.5
schedule = "exponential"
horizon = 20
""",
    )
    task = load_task_file(path)
    steps = task.sequences[0].steps
    assert steps[0].kinds == ("eq", "ge") and steps[1].kinds == ("le", "free")
    np.testing.assert_array_equal(steps[2].lower[:1], [0.1])
    np.testing.assert_array_equal(steps[2].upper[:1], [0.4])
    np.testing.assert_array_equal(task.Gamma, np.diag([2.0, 1.0]))
    assert task.smoothness.domain == "joint" and task.smoothness.posture_weight == 0.1
    assert task.constraints[0].function.indices == (2, 3)
    assert task.criteria[0].gain(20) == pytest.approx(0.25)
    assert task.sequences[0].cyclic


def test_fixed_button_assignment(tmp_path):
    path = write(
        tmp_path,
        'name = "t"\nplant = "manipulator-2"\n[[sequences]]\nbuttons = [[0.3, 0.1], [-0.3, 0.1]]\nassign = [0, 1]\n',
    )
    first, second = load_task_file(path).sequences[0].steps
    assert first.kinds == ("eq", "eq", "free", "free")
    assert second.kinds == ("free", "free", "eq", "eq")


def test_linear_plant_table_and_urdf_relative_path(tmp_path):
    import robots

    robots.load("planar-2link").to_urdf(tmp_path / "arm.urdf")
    path = write(
        tmp_path,
        'name = "u"\nplant = { urdf = "arm.urdf", frames = ["tip"], coords = "xy" }\n'
        "[[sequences]]\ntargets = [[0.5, 0.2]]\n",
    )
    task = load_task_file(path)
    assert task.plant.target_dim == 2 and task.plant.dof == 2


BAD = [
    ("not toml at all [[[", "not valid TOML"),
    ('plant = "manipulator-1"\n[[sequences]]\ntargets = [[0.1, 0.2]]', "missing the required key 'name'"),
    (HEADER + "[[sequences]]\ntargets = [[0.1]]", r"sequences\[0\].targets\[0\] has 1 entries; expected 2"),
    (HEADER + "[[sequences]]\ntargets = [[0.1, nan]]", r"targets\[0\]\[1\] must be finite"),
    (HEADER + "[[sequences]]\ntargets = [[0.1, inf]]", r"targets\[0\]\[1\] must be finite"),
    (HEADER + '[[sequences]]\ntargets = [[0.1, "0.2"]]', r"targets\[0\]\[1\] must be a number or '\*'"),
    (HEADER + "[[sequences]]\ntargets = [[0.1, true]]", r"targets\[0\]\[1\] must be a number"),
    (HEADER + "[[sequences]]\ntargets = []", "sequences.0..targets is empty"),
    (HEADER + "sequences = []", "sequences is empty"),
    (HEADER + '[[sequences]]\ntargets = [[0.1, 0.2]]\nkinds = [["eq", "between"]]', "unknown kind 'between'"),
    (
        HEADER
        + '[[sequences]]\ntargets = [[0.1, "*"]]\nkinds = [["eq", "range"]]\n'
        + 'lower = [["*", 0.5]]\nupper = [["*", 0.1]]',
        "inverted range",
    ),
    ('name = "t"\nplant = "manipulator-9"\n[[sequences]]\ntargets = [[0.1, 0.2]]', "unknown plant 'manipulator-9'"),
    (
        'name = "t"\nplant = { urdf = "missing.urdf", frames = ["tip"] }\n[[sequences]]\ntargets = [[0.1, 0.2]]',
        "missing.urdf",
    ),
    (HEADER + "colour = 3\n[[sequences]]\ntargets = [[0.1, 0.2]]", "unknown key 'colour'"),
    (HEADER + "tolerance = -1\n[[sequences]]\ntargets = [[0.1, 0.2]]", "tolerance must be a positive number"),
    (HEADER + "[[sequences]]\nbuttons = [[0.1, 0.2]]", "needs a plant with two or more endpoints"),
    (HEADER + "[smoothness]\nweight = [1, 2]\n[[sequences]]\ntargets = [[0.1, 0.2]]", "smoothness.weight"),
    (
        HEADER
        + '[[sequences]]\ntargets = [[0.1, 0.2]]\n[[constraints]]\nfunction = "articulatory"\n'
        + "components = [9]\ntargets = [0.0]",
        r"constraints\[0\]: unit index 9 out of range",
    ),
]


@pytest.mark.parametrize("text, words", BAD, ids=[w for _, w in BAD])
def test_bad_task_files_are_refused_naming_the_file_and_the_field(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(TaskFileError, match=words) as refused:
        load_task_file(path)
    # the file first: as "PATH: field ...", or for a file not read as TOML, "task file 'PATH' ..."
    assert str(refused.value).startswith((f"{path}: ", f"task file {str(path)!r} ")), refused.value


def test_missing_file_and_unknown_name():
    with pytest.raises(TaskFileError, match="does not exist"):
        load_task_file("/nonexistent/task.toml")
    with pytest.raises(UnknownNameError, match="available: .*cyclic-square"):
        load_task("no-such-task")
