"""The floors of the code (docs/design.md, "Floors"): every import goes down or stays on its floor.

The import graph is read from the source with ``ast`` (no module is imported): every ``import``
and ``from ... import``, at module level or inside a function (a lazy import is an edge too), and
every ``importlib.import_module("...")`` of a constant name. An edge from a module to one on a
higher floor fails the test, naming both ends and the line.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("robots", "workbench", "methods", "studies")

FLOORS: tuple[tuple[str, ...], ...] = (
    ("robots",),
    ("workbench.errors", "workbench.files"),
    ("workbench.model",),
    ("workbench.measure",),
    ("workbench.interface",),
    ("workbench.store",),
    ("workbench.running",),
    ("workbench.reports", "workbench.paper"),
    ("workbench.cli", "workbench.testing", "workbench.__main__", "workbench"),
    ("methods",),
    ("studies",),
)
"""From the lowest floor up: a module may import its own floor's modules and the floors below.
A name stands for itself and everything under it; the longest name that covers a module places
it (``workbench`` alone is the package's ``__init__``, the public API, on the top floor of the
workbench)."""


def floor(module: str) -> int:
    """The floor of ``module`` (a dotted name under one of :data:`PACKAGES`)."""
    best, level = "", -1
    for index, names in enumerate(FLOORS):
        for name in names:
            covers = module == name or (module.startswith(name + ".") and name != "workbench")
            if covers and len(name) > len(best):
                best, level = name, index
    assert level >= 0, f"{module} is on no floor: add it to FLOORS"
    return level


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def sources() -> list[Path]:
    return sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


def known_modules() -> set[str]:
    return {module_name(path) for path in sources()}


def imported(path: Path, known: set[str]) -> list[tuple[str, int]]:
    """The project modules ``path`` imports, with the line of each import."""
    module = module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(parent + ([node.module] if node.module else []))
            # "from package import name": the submodule if there is one, else the package itself
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names = [node.args[0].value]
        found += [(name, node.lineno) for name in names if name.split(".")[0] in PACKAGES]
    return found


def upward_edges() -> list[str]:
    known = known_modules()
    edges = []
    for path in sources():
        module = module_name(path)
        for target, line in imported(path, known):
            if floor(target) > floor(module):
                edges.append(
                    f"{path.relative_to(ROOT)}:{line}: {module} (floor {floor(module)}) imports {target} "
                    f"(floor {floor(target)})"
                )
    return edges


def test_no_import_climbs_a_floor():
    edges = upward_edges()
    assert not edges, "imports that climb a floor:\n" + "\n".join(edges)


def test_robots_never_import_the_workbench():
    """So that a robot is usable without the workbench, and building one never runs its ``__init__``."""
    known = known_modules()
    edges = [
        f"{path.relative_to(ROOT)}:{line}: {target}"
        for path in (ROOT / "robots").rglob("*.py")
        for target, line in imported(path, known)
        if not target.startswith("robots")
    ]
    assert not edges, edges


def test_every_module_is_on_a_floor():
    for module in known_modules():
        floor(module)


@pytest.mark.parametrize(
    "source, words",
    [
        ("from workbench.reports.figures import draw_figures\n", "workbench.reports.figures"),
        ("def f():\n    import studies\n", "studies"),
        ("import importlib\nimportlib.import_module('methods')\n", "methods"),
        ("from workbench import solve\n", "workbench"),
    ],
)
def test_an_upward_import_is_found(tmp_path, monkeypatch, source, words):
    """The walk finds a top-level, a lazy, a dynamic and a public-API import made from a module of
    the model floor (so the test above can fail)."""
    fake = ROOT / "workbench" / "model" / "_layers_probe.py"
    monkeypatch.setattr(__import__(__name__), "sources", lambda: [fake])
    monkeypatch.setattr(Path, "read_text", lambda self, encoding=None: source)
    edges = upward_edges()
    assert len(edges) == 1 and edges[0].split(" imports ")[1].split(" (")[0] == words, edges
