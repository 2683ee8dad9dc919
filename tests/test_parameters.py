"""Parameters as ``workbench describe`` shows them: every registered method's documented."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from workbench.interface.parameters import Parameter, attribute_docs, parameters

ROOT = Path(__file__).resolve().parents[1]


def test_attribute_sections_under_headings_with_continuation_lines():
    docs = attribute_docs("""Parameters of a thing.

    Architecture:

    Attributes:
        units: Hidden units (4).
        phase: Phase angle, radians; ``None`` gives
            ``2 pi / n``.

    Learning, a heading
    of two lines (eq. 13):

    Attributes:
        rate: Learning rate.
            rate_like: still the rate's description.
    """)
    assert docs == {
        "units": ("Architecture:", "Hidden units (4)."),
        "phase": ("Architecture:", "Phase angle, radians; ``None`` gives ``2 pi / n``."),
        "rate": (
            "Learning, a heading of two lines (eq. 13):",
            "Learning rate. rate_like: still the rate's description.",
        ),
    }
    assert attribute_docs("""Attributes:
    damping: The damping factor.
    iterations: Iterations per step.
    """) == {"damping": ("", "The damping factor."), "iterations": ("", "Iterations per step.")}
    assert attribute_docs("No sections.\n\n    units: not an entry.") == {}


def test_types_and_defaults_read_as_set_takes_them():
    @dataclass(frozen=True)
    class Params:
        """Attributes:
        start: Where.
        """

        start: Literal["center", "random"] = "center"
        rate: float | None = None
        flag: bool = False
        hidden: tuple[int, ...] = (32, 32)
        options: dict[str, Any] = field(default_factory=dict)

    assert parameters(Params) == [
        Parameter("start", "center | random", "center", "", "Where."),
        Parameter("rate", "float | none", "none", "", ""),
        Parameter("flag", "bool", "false", "", ""),
        Parameter("hidden", "JSON tuple[int, ...]", "[32, 32]", "", ""),
        Parameter("options", "JSON dict[str, Any]", "{}", "", ""),
    ]


SCRIPT = """
import json, sys
from workbench.interface.parameters import parameters
from workbench.interface.registry import available, get, load_plugin

load_plugin(sys.argv[1])
print(json.dumps({name: [vars(p) for p in parameters(get(name).Params)] for name in available()}))
"""


def test_every_registered_method_documents_every_parameter():
    # a fresh process: the registered methods (in-tree, entry points) and the guide's example,
    # without the test methods other test modules register
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(ROOT / "examples" / "damped_least_squares.py")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    methods = json.loads(out.stdout)
    assert {"pseudoinverse", "trajopt", "sequential-network", "damped-least-squares"} <= set(methods)
    for name, declared in methods.items():
        for p in declared:
            assert p["doc"] and p["type"] and p["default"], (name, p)
