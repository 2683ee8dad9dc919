"""A corpus of malformed and hostile task files: each is refused with one line on stderr that
names the field, exit status 2, no traceback, and nothing written; then hostile URDF files that a
task file names, refused the same way with the parser's own reason and nothing else on file
descriptor 2 (urdfdom writes there from C++); and a byte-order mark, accepted."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from workbench.cli import main

HEAD = 'name = "t"\nplant = "manipulator-1"\n'
SEQ = "[[sequences]]\ntargets = [[0.3, 0.1]]\n"
ARM2 = 'name = "t"\nplant = "manipulator-2"\n'

CORPUS: dict[str, tuple[str | bytes, str]] = {
    # name: (file contents, words the one-line message must contain)
    "not-toml": ("this is not [toml", "is not valid TOML"),
    "binary": (b"\x00\xff\xfe\x00garbage\x81", "cannot be read"),
    "empty-file": ("", "missing the required key 'name'"),
    "name-is-number": ('name = 3\nplant = "manipulator-1"\n' + SEQ, "name must be a string"),
    "no-plant": ('name = "t"\n' + SEQ, "missing the required key 'plant'"),
    "unknown-plant": ('name = "t"\nplant = "octopus"\n' + SEQ, "unknown plant 'octopus'"),
    "plant-unknown-key": (
        'name = "t"\nplant = { linear = [[1.0]], colour = "red" }\n[[sequences]]\ntargets = [[0.1]]\n',
        "plant has unknown key 'colour'",
    ),
    "ragged-linear": (
        'name = "t"\nplant = { linear = [[1, 2], [3]] }\n[[sequences]]\ntargets = [[0.1, 0.2]]\n',
        "plant.linear must be numeric (and rectangular)",
    ),
    "inverted-bounds": (
        'name = "t"\nplant = { linear = [[1.0]], lower = 1.0, upper = 0.0 }\n[[sequences]]\ntargets = [[0.1]]\n',
        "plant.lower must not exceed plant.upper",
    ),
    "missing-urdf": ('name = "t"\nplant = { urdf = "nowhere/arm.urdf", frames = ["tip"] }\n' + SEQ, "nowhere/arm.urdf"),
    "urdf-no-frames": ('name = "t"\nplant = { urdf = "arm.urdf" }\n' + SEQ, "plant.frames must be a non-empty list"),
    "sequences-table": (HEAD + "[sequences]\ntargets = [[0.3, 0.1]]\n", "sequences must be a list"),
    "no-sequences": (HEAD, "missing the required key 'sequences'"),
    "empty-sequences": (HEAD + "sequences = []\n", "sequences is empty"),
    "empty-targets": (HEAD + "[[sequences]]\ntargets = []\n", "sequences[0].targets is empty"),
    "targets-string": (HEAD + '[[sequences]]\ntargets = "0.3, 0.1"\n', "sequences[0].targets must be a list"),
    "wrong-width": (HEAD + "[[sequences]]\ntargets = [[0.3, 0.1, 0.0]]\n", "targets[0] has 3 entries; expected 2"),
    "nan-target": (HEAD + "[[sequences]]\ntargets = [[nan, 0.1]]\n", "targets[0][0] must be finite"),
    "inf-target": (HEAD + "[[sequences]]\ntargets = [[0.3, -inf]]\n", "targets[0][1] must be finite"),
    "string-number": (HEAD + '[[sequences]]\ntargets = [[0.3, "0.1"]]\n', "targets[0][1] must be a number or '*'"),
    "bool-number": (HEAD + "[[sequences]]\ntargets = [[0.3, false]]\n", "targets[0][1] must be a number"),
    "tolerance-string": (HEAD + 'tolerance = "0.01"\n' + SEQ, "tolerance must be a number"),
    "tolerance-negative": (HEAD + "tolerance = -0.01\n" + SEQ, "tolerance must be a positive number"),
    "cyclic-string": (HEAD + 'cyclic = "yes"\n' + SEQ, "cyclic must be true or false"),
    "unknown-kind": (HEAD + SEQ + 'kinds = [["eq", "roughly"]]\n', "unknown kind 'roughly'"),
    "kinds-rows": (HEAD + SEQ + 'kinds = [["eq", "eq"], ["eq", "eq"]]\n', "kinds has 2 rows; expected 1"),
    "inverted-range": (
        HEAD + '[[sequences]]\ntargets = [["*", 0.1]]\nkinds = [["range", "eq"]]\n'
        'lower = [[0.5, "*"]]\nupper = [[0.2, "*"]]\n',
        "inverted range",
    ),
    "range-without-ends": (
        HEAD + '[[sequences]]\ntargets = [["*", 0.1]]\nkinds = [["range", "eq"]]\n',
        "a range needs numeric lower and upper values",
    ),
    "eq-dont-care": (
        HEAD + '[[sequences]]\ntargets = [["*", 0.1]]\nkinds = [["eq", "eq"]]\n',
        "needs a numeric target",
    ),
    "buttons-one-arm": (HEAD + "[[sequences]]\nbuttons = [[0.3, 0.1]]\n", "needs a plant with two or more endpoints"),
    "assign-range": (
        ARM2 + "[[sequences]]\nbuttons = [[0.3, 0.1]]\nassign = [2]\n",
        "assign[0] must be 'closest' or an endpoint index 0..1",
    ),
    "targets-and-buttons": (
        ARM2 + "[[sequences]]\nbuttons = [[0.3, 0.1]]\ntargets = [[0.1, 0.1, 0.1, 0.1]]\n",
        "exactly one of 'targets' and 'buttons'",
    ),
    "posture-length": (
        HEAD + "[smoothness]\nposture = [0, 0]\nposture_weight = 1.0\n" + SEQ,
        "smoothness.posture must have shape (6,)",
    ),
    "weight-not-psd": (
        HEAD + "[smoothness]\nweight = [[1, 2, 0, 0, 0, 0], [2, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], "
        "[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]\n" + SEQ,
        "smoothness.weight must be positive semi-definite",
    ),
    "gain-not-spd": (HEAD + "gain = [[1, 2], [2, 1]]\n" + SEQ, "gain (Gamma) must be symmetric positive definite"),
    "component-range": (
        HEAD + SEQ + '[[constraints]]\nfunction = "articulatory"\ncomponents = [6]\ntargets = [0.0]\n',
        "constraints[0]: unit index 6 out of range for 6 units",
    ),
    "criterion-function": (HEAD + SEQ + '[[criteria]]\nfunction = "happiness"\n', "criteria[0].function must be"),
    "deep-tables": (HEAD + SEQ + "[a.b.c.d.e.f.g.h.i.j.k]\nx = 1\n", "task has unknown key 'a'"),
    "deep-arrays": (HEAD + "x = " + "[" * 3000 + "]" * 3000 + "\n" + SEQ, "nests arrays or tables too deeply"),
    "weight-overflow": (
        HEAD + "[smoothness]\nweight = 1e400\n" + SEQ,
        "smoothness.weight must be finite, got inf (a number beyond 1.8e308 reads as inf)",
    ),
    "weight-objective-overflow": (
        HEAD + "[smoothness]\nweight = 1e308\n" + SEQ,
        "smoothness.weight is too large: a trajectory within the plant's bounds would "
        "make the objective overflow to infinity",
    ),
    "weight-vector-overflow": (
        HEAD + "[smoothness]\nweight = [1e308, 1, 1, 1, 1, 1]\n" + SEQ,
        "smoothness.weight is too large",
    ),
    "weight-matrix-overflow": (
        HEAD + "[smoothness]\nweight = [[1e308, 1e308, 0, 0, 0, 0], "
        "[1e308, 1e308, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], "
        "[0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]\n" + SEQ,
        "smoothness.weight is too large",
    ),
    "posture-weight-overflow": (
        HEAD + "[smoothness]\nposture = [0, 0, 0, 0, 0, 0]\nposture_weight = 1e308\n" + SEQ,
        "smoothness.posture_weight is too large",
    ),
    "integer-overflow": (HEAD + "[[sequences]]\ntargets = [[0.3, 1" + "0" * 400 + "]]\n", "must be finite, got inf"),
    "target-squares-overflow": (
        HEAD + "[[sequences]]\ntargets = [[1e300, 0.1]]\n",
        "sequences[0].targets[0][0] is 1e+300; it must be at most 1e+150 in magnitude",
    ),
    "target-sum-of-squares-overflow": (  # each square is finite, their sum is not
        HEAD + "[[sequences]]\ntargets = [[1.3e154, 1.3e154]]\n",
        "sequences[0].targets[0][0] is 1.3e+154; it must be at most 1e+150",
    ),
    "range-squares-overflow": (
        HEAD + '[[sequences]]\ntargets = [["*", 0.1]]\nkinds = [["range", "eq"]]\n'
        'lower = [[-1e200, "*"]]\nupper = [[0.2, "*"]]\n',
        "sequences[0].lower[0][0] is -1e+200",
    ),
    "button-squares-overflow": (ARM2 + "[[sequences]]\nbuttons = [[1e300, 0.1]]\n", "buttons[0][0] is 1e+300"),
    "constraint-squares-overflow": (
        HEAD + SEQ + '[[constraints]]\nfunction = "articulatory"\ncomponents = [0]\ntargets = [1e300]\n',
        "constraints[0].targets[0][0] is 1e+300",
    ),
    "criterion-center-overflow": (
        HEAD + SEQ + '[[criteria]]\nfunction = "norm"\ncenter = [1e300, 0, 0, 0, 0, 0]\n',
        "criteria[0].center[0] is 1e+300",
    ),
    "criterion-gain-overflow": (HEAD + SEQ + "[[criteria]]\ngain = 1e200\n", "criteria[0].gain is 1e+200"),
    "gain-squares-overflow": (HEAD + "gain = [1e300, 1]\n" + SEQ, "gain[0] is 1e+300; it must be at most 1e+150"),
    "posture-squares-overflow": (
        HEAD + "[smoothness]\nposture = [1e300, 0, 0, 0, 0, 0]\n" + SEQ,
        "smoothness.posture[0] is 1e+300",
    ),
    "bound-squares-overflow": (
        'name = "t"\nplant = { linear = [[1.0, 1.0]], lower = -1e300, upper = 1.0 }\n'
        "[[sequences]]\ntargets = [[0.5]]\n",
        "plant.lower[0] is -1e+300; it must be at most 1e+150 in magnitude",
    ),
    "huge-sequence": (
        HEAD + "[[sequences]]\ntargets = [" + "[0.3, 0.1], " * 100_001 + "]\n",
        "has 100001 entries; at most 100000 are allowed",
    ),
}


def test_the_corpus_is_large():
    assert len(CORPUS) >= 25


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_hostile_task_file(name, tmp_path, capsys):
    content, words = CORPUS[name]
    path = tmp_path / f"{name}.toml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = tmp_path / "out"
    status = main(["solve", str(path), "pseudoinverse", "--plot", str(out / "figure.png"), "--json"])
    captured = capsys.readouterr()
    assert status == 2
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and words in captured.err, captured.err
    assert captured.err.startswith(named(path)), captured.err
    assert "Traceback" not in captured.err
    assert not out.exists()


def named(path) -> tuple[str, str]:
    """The starts of a one-line error that names the task file ``path`` first: ``PATH: field ...``,
    or for a file not read as TOML, ``task file 'PATH' ...``."""
    return f"workbench: error: {path}: ", f"workbench: error: task file {str(path)!r} "


STRUCTURE = {
    # a kind of structure error: (the bad file's contents, its message after "PATH: ")
    "target": (HEAD + '[[sequences]]\ntargets = [[0.3, 0.1], [0.2, "x"]]\n', "sequences[0].targets[1][1] must be"),
    "unknown-key": (HEAD + "tolerence = 0.1\n" + SEQ, "task has unknown key 'tolerence'"),
    "missing-key": ('plant = "manipulator-1"\n' + SEQ, "task is missing the required key 'name'"),
    "width": (HEAD + "[[sequences]]\ntargets = [[0.3, 0.1, 0.0]]\n", "sequences[0].targets[0] has 3 entries"),
    "table": (HEAD + "[sequences]\ntargets = [[0.3, 0.1]]\n", "sequences must be a list, got dict"),
}
"""One of each kind of structure error: an entry's type, an unknown key, a missing key, a row's
width, a table's type (a kind's, a plant's and a tolerance's errors named the file before)."""


@pytest.mark.parametrize("kind", sorted(STRUCTURE))
@pytest.mark.parametrize("command", ["solve", "check", "run"])
def test_a_structure_error_names_the_file_among_several(kind, command, tmp_path, capsys):
    """Of two task files given together, the bad one is named first in the one line."""
    good, bad = tmp_path / "mine.toml", tmp_path / "bad.toml"
    good.write_text(HEAD.replace('"t"', '"mine"') + SEQ)
    bad.write_text(STRUCTURE[kind][0])
    out = tmp_path / "out"
    argv = {
        "solve": ["solve", str(bad), "pseudoinverse"],
        "check": ["check", "pseudoinverse", "--tasks", f"{good},{bad}"],
        "run": ["run", "compare", "--tasks", f"{good},{bad}", "--seeds", "1", "--methods", "pseudoinverse"],
    }[command]
    status = main([*argv, "--workers", "1", "--out", str(out)] if command == "run" else argv)
    captured = capsys.readouterr()
    assert status == 2 and captured.out == ""
    assert captured.err.startswith(f"workbench: error: {bad}: {STRUCTURE[kind][1]}"), captured.err
    assert captured.err.count("\n") == 1 and not out.exists()


def test_a_byte_order_mark_is_read_as_none(tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (HEAD + SEQ).encode())
    assert main(["solve", str(path), "pseudoinverse", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "satisfied"


# -- hostile URDF files: the parser's reason in the one line, nothing else on descriptor 2 ------


def _urdf(joint: str) -> str:
    """A URDF of the link ``l1`` on the joint ``j1`` (its elements ``joint``) and the endpoint
    ``tip`` 0.3 beyond it on a fixed joint."""
    return f"""<robot name="r">
  <link name="base_link"/><link name="l1"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>{joint}</joint>
  <joint name="t" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""


AXIS = '<axis xyz="0 0 1"/>'
LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
FIXED_ONLY = """<robot name="rigid">
  <link name="base_link"/><link name="tip"/>
  <joint name="j1" type="fixed"><parent link="base_link"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""
ON_THE_BASE = f"""<robot name="beside">
  <link name="base_link"/><link name="tip"/><link name="l1"/><link name="l2"/>
  <joint name="t" type="fixed"><parent link="base_link"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>{AXIS}{LIMIT}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>{AXIS}{LIMIT}</joint>
</robot>
"""

URDF_CORPUS: dict[str, tuple[str, str]] = {
    # name: (URDF contents, words the one-line message must contain)
    "limit-nan": (
        _urdf(AXIS + '<limit lower="nan" upper="1" effort="1" velocity="1"/>'),
        "could not read the URDF {urdf}: joint [j1]: lower value (nan) is not a valid float.",
    ),
    "limit-inf": (
        _urdf(AXIS + '<limit lower="-1" upper="inf" effort="1" velocity="1"/>'),
        "joint [j1]: upper value (inf) is not a valid float.",
    ),
    "origin-nan": (
        _urdf('<origin xyz="nan 0 0"/>' + AXIS + LIMIT),
        "Unable to parse component [nan] to a double (while parsing a vector value).",
    ),
    "revolute-without-limit": (_urdf(AXIS), "Joint [j1] is of type REVOLUTE but it does not specify limits."),
    "two-roots": (
        _urdf(AXIS + LIMIT).replace('<link name="tip"/>', '<link name="tip"/><link name="loose"/>'),
        "Failed to find root link: Two root links found: [base_link] and [loose].",
    ),
    "only-fixed-joints": (
        FIXED_ONLY,
        "task 't': plant 'rigid' has no degrees of freedom (a URDF of only fixed joints?)",
    ),
    "endpoint-on-the-base": (ON_THE_BASE, "task 't': no unit of plant 'beside' moves its targets"),
}


@pytest.mark.parametrize("name", sorted(URDF_CORPUS))
def test_hostile_urdf(name, tmp_path, capfd):
    content, words = URDF_CORPUS[name]
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(content)
    path = tmp_path / "t.toml"
    path.write_text(
        'name = "t"\nplant = { urdf = "arm.urdf", frames = ["tip"] }\n[[sequences]]\ntargets = [[0.3, 0, 0]]\n'
    )
    status = main(["solve", str(path), "pseudoinverse", "--json"])
    captured = capfd.readouterr()  # descriptors 1 and 2: what C++ writes too
    assert status == 2
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith(f"workbench: error: {path}: "), captured.err
    assert words.format(urdf=urdf) in captured.err, captured.err


def test_a_folder_and_the_real_command(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "workbench", "solve", str(tmp_path), "pseudoinverse"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "is a folder, not a file" in out.stderr and out.stderr.count("\n") == 1
