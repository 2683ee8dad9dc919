"""Fuzzing the documents a user writes, with Hypothesis: any task document, and any URDF document
a task file names, either loads or is refused with a WorkbenchError of one line; never another
exception, no warning, and nothing on file descriptor 2 (where urdfdom writes from C++).

Task documents are the shipped task files (``workbench/model/tasks/**/*.toml``) and two of the
tests' (``tests/data/every-section.toml``, ``buttons.toml``) mutated (keys
dropped or added, values replaced by other types, by nan, inf, numbers whose squares overflow,
huge integers, empty lists and tables), or tables of random shape whose keys are mostly the valid
ones; each written back as TOML, with or without a byte-order mark. URDF documents are random joint
trees: random joint types (fixed among them), random, missing or non-finite limits, origins and
axes, duplicate names, cycles and dangling parents, named by a task file as its plant.

The defects of issue 32 are pinned as explicit examples (``@example``), so the small default count
covers them: a URDF of only fixed joints and one whose endpoint is fixed to the base (a traceback
from ``Smoothness.check``), urdfdom's messages for nan and inf limits, a nan origin and a revolute
joint without ``<limit>`` (on descriptor 2), a target of 1e300 and an integer beyond float64.

How many examples: ``WORKBENCH_FUZZ_EXAMPLES`` per test (default 25, a few seconds in all), e.g.
``WORKBENCH_FUZZ_EXAMPLES=2000 python -m pytest -n 0 -q tests/test_fuzz_inputs.py``.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import re
import tempfile
import tomllib
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import robots
from workbench.errors import WorkbenchError
from workbench.model.taskfile import (
    CONSTRAINT_KEYS,
    CRITERION_KEYS,
    SEQUENCE_KEYS,
    SMOOTHNESS_KEYS,
    TOP_KEYS,
    load_task_file,
)

EXAMPLES = int(os.environ.get("WORKBENCH_FUZZ_EXAMPLES", "25"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])

TESTS = Path(__file__).resolve().parent
TASKS = TESTS.parent / "workbench" / "model" / "tasks"
BASES = {
    path.stem: tomllib.loads(path.read_text())
    for path in sorted([*TASKS.rglob("*.toml"), TESTS / "data" / "every-section.toml", TESTS / "data" / "buttons.toml"])
}
"""The documents the mutations start from: the shipped task files, one of every section and key of
the format, and one of buttons with a fixed assignment, parsed."""

# -- writing TOML -----------------------------------------------------------------------------


def toml_value(value: Any) -> str:
    """``value`` (what :mod:`tomllib` reads) as an inline TOML value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):  # JSON's escapes are TOML's, but for DEL, which TOML wants escaped
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{toml_value(str(k))} = {toml_value(v)}" for k, v in value.items()) + "}"


def toml_document(table: dict[str, Any]) -> str:
    """The table as a TOML document, one ``key = value`` line per entry."""
    return "".join(f"{toml_value(key)} = {toml_value(value)}\n" for key, value in table.items())


# -- task documents ---------------------------------------------------------------------------

KEYS = st.one_of(
    st.sampled_from(sorted(TOP_KEYS | SEQUENCE_KEYS | SMOOTHNESS_KEYS | CONSTRAINT_KEYS | CRITERION_KEYS)),
    st.text(max_size=6),
)
PLANTS = st.sampled_from(
    [
        "manipulator-1",
        "manipulator-2",
        "panda",
        {"linear": [[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]], "lower": -1.0, "upper": 1.0},
        {"linear": [[1.0, 1e300]], "lower": -1e300, "upper": math.inf},
        {"robot": "ur5", "coords": "x y z Zz"},
        {"urdf": "nowhere.urdf", "frames": ["tip"]},
    ]
)
SCALARS = st.one_of(
    st.sampled_from(
        [math.nan, math.inf, -math.inf, 1e300, -1e300, 1.3e154, 1e150, 0.0, -0.0, 5e-324, 0, -1, 2**63, 10**400]
    ),
    st.sampled_from(["", "*", "eq", "range", "ge", "closest", "linear", "norm", "articulatory", "joint"]),
    st.floats(-2.0, 2.0),
    st.floats(),
    st.integers(-3, 8),
    st.integers(),
    st.booleans(),
    st.text(max_size=8),
    PLANTS,
)
VALUES = st.recursive(
    SCALARS, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(KEYS, inner, max_size=4), max_leaves=12
)


def _paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """The path (keys and indices) of every value under ``node``, ``node`` itself first."""
    yield prefix
    children = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in children:
        yield from _paths(child, (*prefix, key))


def _at(node: Any, path: tuple) -> Any:
    for key in path:
        node = node[key]
    return node


@st.composite
def mutated_documents(draw: st.DrawFn) -> dict[str, Any]:
    """A shipped task file with one to four mutations, each at a random place in it."""
    document = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(list(_paths(document))))
        node = _at(document, path)
        action = draw(st.sampled_from(["replace", "replace", "drop", "add", "empty"]))
        if action == "add" and isinstance(node, dict):
            node[draw(KEYS)] = copy.deepcopy(draw(VALUES))  # a copy: PLANTS' tables are shared
        elif not path:  # the document itself stays a table
            continue
        elif action == "drop":
            del _at(document, path[:-1])[path[-1]]
        else:
            value = draw(st.sampled_from([[], {}, [[]]])) if action == "empty" else draw(VALUES)
            _at(document, path[:-1])[path[-1]] = copy.deepcopy(value)
    return document


RANDOM_DOCUMENTS = st.dictionaries(KEYS, VALUES, max_size=8)

TASK_TEXTS = st.tuples(st.booleans(), st.one_of(mutated_documents(), mutated_documents(), RANDOM_DOCUMENTS)).map(
    lambda case: ("\ufeff" if case[0] else "") + toml_document(case[1])
)
"""Task documents as text, a byte-order mark before some."""

LINE = 'name = "t"\nplant = "manipulator-1"\n[[sequences]]\n'


@contextlib.contextmanager
def descriptor_2() -> Iterator[list[str]]:
    """What is written to file descriptor 2 in the block (C++ too), in the list it yields."""
    written: list[str] = []
    with tempfile.TemporaryFile() as capture:
        saved = os.dup(2)
        os.dup2(capture.fileno(), 2)
        try:
            yield written
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            written.append(capture.read().decode("utf-8", errors="replace"))


def loads_or_refuses(text: str, files: dict[str, str] | None = None) -> None:
    """The property: the task document ``text`` (beside ``files``, name -> contents) loads, or
    is refused with a one-line WorkbenchError; no other exception, no warning, nothing on fd 2."""
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings(), descriptor_2() as err:
        warnings.simplefilter("error")
        for name, content in (files or {}).items():
            Path(folder, name).write_text(content)
        path = Path(folder, "task.toml")
        path.write_text(text, encoding="utf-8")
        try:
            load_task_file(path)
            event("loaded")  # --hypothesis-show-statistics counts the outcomes
        except WorkbenchError as error:
            assert str(error) and "\n" not in str(error), repr(str(error))
            event(f"refused: {_gist(str(error))}")
    assert err == [""], err


def _gist(message: str) -> str:
    """The kind of a refusal, for the statistics: its message without paths, numbers, quoted
    names and what it got."""
    message = re.sub(r"/\S+", "_", message.split(", got ")[0])
    return re.sub(r"'[^']*'|\[[^\]]*\]|-?[0-9][0-9.e+-]*", "_", message)[:90]


@FUZZ
@given(TASK_TEXTS)
@example("\ufeff" + (TASKS / "line-a.toml").read_text())  # a byte-order mark
@example(LINE + "targets = [[1e300, 0.1]]\n")  # squares overflow: rows came back with max_error null
@example(LINE + "targets = [[0.1, " + "1" * 400 + "]]\n")  # an integer beyond float64: a TypeError
def test_any_task_document_loads_or_is_refused_in_one_line(text):
    body = text.removeprefix("\ufeff")
    tomllib.loads(body)  # the writer writes TOML: what is refused is the task, not the syntax
    loads_or_refuses(text)


# -- URDF documents ---------------------------------------------------------------------------

PLAUSIBLE = st.floats(-1.0, 1.0).map(repr)
NUMBER = st.one_of(PLAUSIBLE, PLAUSIBLE, st.sampled_from(["nan", "inf", "-inf", "1e300", "1e400", "abc", "", "0"]))
TRIPLE = st.one_of(st.lists(PLAUSIBLE, min_size=3, max_size=3), st.lists(NUMBER, min_size=0, max_size=4)).map(" ".join)
JOINT_TYPES = ["revolute", "revolute", "prismatic", "fixed", "fixed", "continuous", "floating", "planar", "hinge"]
LIMIT_KEYS = ("lower", "upper", "effort", "velocity")


def _often(draw: st.DrawFn, chance: int) -> bool:
    """True in about ``chance`` - 1 draws of ``chance`` (drawn uniformly, as integers are not)."""
    return draw(st.sampled_from([True] * (chance - 1) + [False]))


@st.composite
def _joint(draw: st.DrawFn, name: str, child: str, links: list[str], names: list[str]) -> str:
    """A joint: mostly a plausible revolute, prismatic or fixed one in a tree; else hostile."""
    if _often(draw, 4):
        kind = draw(st.sampled_from(["revolute", "revolute", "prismatic", "fixed"]))
        parent = draw(st.sampled_from(links))
        origin = f'<origin xyz="{" ".join(draw(st.lists(PLAUSIBLE, min_size=3, max_size=3)))}"/>'
        axis = draw(st.sampled_from(["0 0 1", "0 1 0", "1 0 0"]))
        return (
            f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{origin}'
            f'<axis xyz="{axis}"/>{LIMIT}</joint>'
        )
    kind = draw(st.sampled_from(JOINT_TYPES))
    parent = draw(st.sampled_from([*links, child, "nowhere"]))  # a cycle, itself or a dangling parent
    parts = [f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>']
    if draw(st.booleans()):
        parts.append(f'<origin xyz="{draw(TRIPLE)}" rpy="{draw(TRIPLE)}"/>')
    if draw(st.booleans()):
        parts.append(f'<axis xyz="{draw(TRIPLE)}"/>')
    if _often(draw, 4):  # mostly with a limit, its attributes now and then missing or hostile
        plausible = {"lower": "-1", "upper": "1", "effort": "1", "velocity": "1"}
        attributes = {key: draw(st.sampled_from([plausible[key], None]) | NUMBER) for key in LIMIT_KEYS}
        parts.append("<limit " + " ".join(f'{k}="{v}"' for k, v in attributes.items() if v is not None) + "/>")
    if not _often(draw, 8):
        parts.append(f'<mimic joint="{draw(st.sampled_from(names or ["j0"]))}"/>')
    return "".join(parts) + "</joint>"


@st.composite
def joint_trees(draw: st.DrawFn) -> tuple[str, list[str]]:
    """A URDF document of up to five joints and the endpoint frames a task names in it."""
    count = draw(st.sampled_from([0, 1, 2, 2, 3, 3, 4, 5]))
    links = ["base_link", *(f"l{i}" for i in range(1, count + 1))]
    joints, names = [], []
    for i in range(1, count + 1):
        name = f"j{i}" if _often(draw, 8) else "j1"  # now and then a name twice
        joints.append(draw(_joint(name, links[i], links[:i], names)))
        names.append(name)
    tip = links[-1] if _often(draw, 4) else draw(st.sampled_from(links))  # the endpoint: on the base too
    joints.append(
        f'<joint name="tip_joint" type="fixed"><parent link="{tip}"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>'
    )
    document = (
        '<robot name="fuzzed">'
        + "".join(f'<link name="{link}"/>' for link in [*links, "tip"])
        + "".join(joints)
        + "</robot>\n"
    )
    frames = (
        ["tip"]
        if _often(draw, 4)
        else draw(st.lists(st.sampled_from(["tip", *links, *names, "nowhere"]), min_size=1, max_size=2))
    )
    return document, frames


def urdf_task(frames: list[str]) -> str:
    """A task file whose plant is ``arm.urdf`` with endpoint ``frames``, one step of targets."""
    targets = toml_value([[0.1] * (3 * len(frames))])
    plant = f'{{ urdf = "arm.urdf", frames = {toml_value(frames)} }}'
    return f'name = "t"\nplant = {plant}\n[[sequences]]\ntargets = {targets}\n'


def _chain(*joints: str) -> str:
    """A URDF of a chain of ``joints`` (each a joint's type and inner elements) to ``tip``."""
    links = [f"l{i}" for i in range(1, len(joints) + 1)]
    parents = ["base_link", *links]
    body = "".join(
        f'<joint name="j{i + 1}" type="{kind}"><parent link="{parents[i]}"/><child link="{links[i]}"/>{inner}</joint>'
        for i, (kind, inner) in enumerate(joint.split(" ", 1) for joint in joints)
    )
    return (
        '<robot name="fuzzed">'
        + "".join(f'<link name="{link}"/>' for link in ["base_link", *links, "tip"])
        + body
        + f'<joint name="tip_joint" type="fixed"><parent link="{parents[-1]}"/><child link="tip"/>'
        '<origin xyz="0.3 0 0"/></joint></robot>\n'
    )


AXIS, LIMIT = '<axis xyz="0 0 1"/>', '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
GOOD = f"revolute {AXIS}{LIMIT}"


@FUZZ
@given(joint_trees())
@example((_chain('fixed <origin xyz="0.1 0 0"/>', 'fixed <origin xyz="0.1 0 0"/>'), ["tip"]))  # no unit
@example((_chain(GOOD, GOOD), ["base_link"]))  # the endpoint on the base
@example((_chain(f'revolute {AXIS}<limit lower="nan" upper="1" effort="1" velocity="1"/>', GOOD), ["tip"]))
@example((_chain(f'revolute {AXIS}<limit lower="-inf" upper="inf" effort="1" velocity="1"/>', GOOD), ["tip"]))
@example((_chain(f'revolute <origin xyz="nan 0 0"/>{AXIS}{LIMIT}', GOOD), ["tip"]))
@example((_chain(f"revolute {AXIS}", GOOD), ["tip"]))  # a revolute joint without <limit>
@example((_chain(f"revolute {AXIS}{LIMIT}"), ["tip"]))  # one unit: a one-column Jacobian
def test_any_urdf_a_task_names_loads_or_is_refused_in_one_line(tree):
    document, frames = tree
    loads_or_refuses(urdf_task(frames), {"arm.urdf": document})


def test_a_one_unit_urdf_has_a_jacobian(tmp_path):
    """Found by the URDF fuzzing: Pinocchio returns a one-joint model's frame Jacobian as a
    vector, which the robot now reshapes to (6, 1)."""
    path = tmp_path / "arm.urdf"
    path.write_text(_chain(f"revolute {AXIS}{LIMIT}"))
    robot = robots.from_urdf(path, "tip")
    assert robot.jacobian([0.5]).shape == (3, 1)
