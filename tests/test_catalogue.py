"""The study catalogue: every study found through the entry-point group ``workbench.studies``,
the in-tree ones through this project's own (pyproject.toml), held to its name."""

from __future__ import annotations

import tomllib
import types
from pathlib import Path

import pytest

from workbench.errors import PluginError, UnknownNameError
from workbench.running import catalogue

ROOT = Path(__file__).resolve().parents[1]


class EntryPoint:
    """The fields of importlib.metadata.EntryPoint the catalogue reads."""

    def __init__(self, name: str, value: str, loaded: object, distribution: str = "pkg") -> None:
        self.name, self.value, self.dist, self._loaded = name, value, types.SimpleNamespace(name=distribution), loaded

    def load(self) -> object:
        if isinstance(self._loaded, Exception):
            raise self._loaded
        return self._loaded


@pytest.fixture
def declared(monkeypatch):
    """Replace the installed study entry points with a list the test fills."""
    points: list[EntryPoint] = []
    monkeypatch.setattr(catalogue, "_scan", lambda path: catalogue.declared(catalogue.ENTRY_POINT_GROUP, "study"))
    monkeypatch.setattr("workbench.interface.registry.entry_points", lambda group: points)
    catalogue._loaded.cache_clear()
    yield points
    catalogue._loaded.cache_clear()


def test_every_in_tree_study_is_an_entry_point_under_its_own_name():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["workbench.studies"]
    modules = {p.stem for p in (ROOT / "studies").glob("*.py") if not p.stem.startswith("_")}
    assert {value.split(":")[0].removeprefix("studies.") for value in declared.values()} == modules
    assert catalogue.study_names() == sorted(declared)
    for name in declared:
        assert catalogue.load_study(name).name == name


def test_an_unknown_study_lists_the_known_ones(declared):
    declared.append(EntryPoint("mine", "pkg.studies:STUDY", types.SimpleNamespace(name="mine", description="")))
    with pytest.raises(UnknownNameError, match="unknown study 'nope'; available: mine"):
        catalogue.load_study("nope")


@pytest.mark.parametrize(
    "loaded, words",
    [
        (ImportError("no module named pkg\nmore"), "cannot be loaded: ImportError: no module named pkg$"),
        (
            types.SimpleNamespace(name="other", description=""),
            "names SimpleNamespace 'other', not a study called 'mine'",
        ),
        (types.SimpleNamespace(name="mine"), "not a study called 'mine' with a description"),
    ],
)
def test_a_study_entry_point_that_cannot_be_loaded_is_one_line(declared, loaded, words):
    declared.append(EntryPoint("mine", "pkg.studies:STUDY", loaded))
    with pytest.raises(PluginError, match=words):
        catalogue.load_study("mine")


def test_a_study_name_two_distributions_declare_is_a_clash_naming_both(declared):
    study = types.SimpleNamespace(name="mine", description="")
    declared += [EntryPoint("mine", "a.s:STUDY", study, "pkg-a"), EntryPoint("mine", "b.s:STUDY", study, "pkg-b")]
    with pytest.raises(
        PluginError, match=r"study name 'mine' is declared twice: by a.s:STUDY \(distribution pkg-a\) and"
    ):
        catalogue.load_study("mine")
