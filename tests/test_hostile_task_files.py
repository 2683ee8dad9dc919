"""A corpus of malformed and hostile task files: each is refused with one line on stderr that
names the field, exit status 2, no traceback, and nothing written."""

from __future__ import annotations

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
    assert "Traceback" not in captured.err
    assert not out.exists()


def test_a_folder_and_the_real_command(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "workbench", "solve", str(tmp_path), "pseudoinverse"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "is a folder, not a file" in out.stderr and out.stderr.count("\n") == 1
