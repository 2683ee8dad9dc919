"""Reproductions of the paper's simulations: each claim quoted beside our measurement.

A paper study (``studies/paper_*.py``) defines ``STUDY = PaperStudy(...)``: the figure it
reproduces, the paper's words, a ``reproduce(seeds, quick)`` function that runs the simulation
for those seeds and returns a :class:`Finding`: the measured quantities per seed
(:class:`Measure`), ``trajopt``'s optimum where one exists, the per-seed table, a verdict that
says, with the numbers, whether the measurement supports the claim, and what its figures draw
(named arrays); and a ``draw(data, figures)`` function that draws the figures from those arrays
alone. A claim our measurement does not support is reported as such: that is a result.

:func:`run_paper_study` writes a study's folder (``results.csv``, ``measures.csv``,
``figure_data.npz``, ``finding.json``, ``summary.md``, ``figures/``), each file replaced atomically once the study is
done, so that an interrupted run leaves either the whole folder or the previous one; a rerun
skips a study whose ``finding.json`` was made with the same seeds and size. :func:`run_suite`
runs several (``workbench run paper``) into one folder each, a study that raises becoming a
failed line of the suite's table, and writes the table of claims and measurements.

``finding.json`` is the run's record: the study's words, the measures, the verdict and the
machine it ran on (:func:`workbench.store.provenance.environment`, read when the study ran). Every
``summary.md`` is made from these records alone by :func:`write_paper_summaries`, at the end of a
run as by ``workbench report``, so a rebuilt page is the run's, byte for byte.
"""

from __future__ import annotations

import json
import multiprocessing
import time
import traceback
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.errors import WorkbenchError
from workbench.files import atomic_path
from workbench.files import write_text as _write
from workbench.store.provenance import describe, environment

FINDING = "finding.json"
FIGURE_DATA = "figure_data.npz"
FORMAT = 5
"""The layout of ``finding.json``: a record of another layout is run again, not skipped."""


@dataclass(frozen=True)
class Measure:
    """One measured quantity, one value per seed (NaN where a seed gives none).

    Attributes:
        name: What is measured, with its unit, e.g. ``"trials to tolerance"``.
        values: Per seed.
        optimum: ``trajopt``'s value of the same quantity, where one exists.
        paper: The paper's figure for it, where it gives one.
        count: A yes/no quantity (values 1 or 0): reported as how many seeds say yes.
    """

    name: str
    values: tuple[float, ...]
    optimum: float | None = None
    paper: float | None = None
    count: bool = False

    @classmethod
    def of(cls, name: str, values, optimum: float | None = None, paper: float | None = None) -> Measure:
        return cls(
            name,
            tuple(float(v) for v in np.asarray(values, dtype=float).ravel()),
            None if optimum is None else float(optimum),
            paper,
        )

    @classmethod
    def share(cls, name: str, flags) -> Measure:
        """A yes/no quantity per seed, e.g. ``"satisfied in recall"``."""
        return cls(name, tuple(float(bool(f)) for f in flags), count=True)

    def quartiles(self) -> tuple[float, float, float]:
        """Median and the 25th and 75th percentiles over the finite values (NaN if none)."""
        finite = np.asarray(self.values, dtype=float)
        finite = finite[np.isfinite(finite)]
        if finite.size == 0:
            return (np.nan, np.nan, np.nan)
        q1, median, q3 = np.percentile(finite, [25, 50, 75])
        return (float(median), float(q1), float(q3))

    def text(self) -> str:
        """``median [q1, q3] (k of n seeds)``, or ``k of n seeds`` for a count."""
        if self.count:
            return f"{int(sum(self.values))} of {len(self.values)} seeds"
        median, q1, q3 = self.quartiles()
        finite = int(np.isfinite(self.values).sum())
        if not np.isfinite(median):
            return f"none of {len(self.values)} seeds"
        counted = "" if finite == len(self.values) else f" ({finite} of {len(self.values)} seeds)"
        return f"{_number(median)} [{_number(q1)}, {_number(q3)}]{counted}"


NOT_TESTABLE = "not testable under this protocol"
VERDICTS = ("supported", "partly supported", "not supported", "not testable as stated", NOT_TESTABLE)
"""What a reading of a claim can conclude from a study's numbers; :data:`NOT_TESTABLE` is given
by the workbench, not by a rule, where fewer than :data:`LEARNED_QUORUM` of the seeds learned
what the claim presupposes."""

LEARNED_QUORUM = 0.5
"""The share of seeds that must have learned what a claim presupposes for the claim to be judged."""

CLAIM_KINDS = {
    "existential": "an existential claim (the network can do it): supported if at least one seed that learned does it",
    "typical": "a claim of typical behaviour: judged by the median over the seeds that learned",
    "optimum": "a claim about the task's optimum: judged by trajopt's best-known solution, the networks beside it",
}
"""The one statistic per kind of claim, which every paper study's rule uses for its kind."""


@dataclass(frozen=True)
class Learned:
    """Whether each seed's network learned what the claim presupposes, before the claim is judged.

    Attributes:
        what: What learning means here, e.g. ``"the sequence performed in recall within tolerance"``.
        flags: Per seed, whether it learned.
        cap: The trial cap the networks ran to, in words (e.g. ``"1500 trials"``).
        at_twice_cap: The share that learned with twice the cap (None where not run): the cap
            does not decide the verdict if it is close to :attr:`share`.
    """

    what: str
    flags: tuple[bool, ...]
    cap: str
    at_twice_cap: float | None = None

    @classmethod
    def of(cls, what: str, flags, cap: str, at_twice_cap: float | None = None) -> Learned:
        return cls(what, tuple(bool(f) for f in flags), cap, None if at_twice_cap is None else float(at_twice_cap))

    @property
    def share(self) -> float:
        return sum(self.flags) / len(self.flags) if self.flags else 0.0

    @property
    def testable(self) -> bool:
        return self.share >= LEARNED_QUORUM

    @property
    def cap_decides(self) -> bool:
        """Whether twice the cap puts the share on the other side of :data:`LEARNED_QUORUM`: the
        cap, not the networks, then decides whether the claim is testable."""
        return self.at_twice_cap is not None and (self.at_twice_cap >= LEARNED_QUORUM) != self.testable

    def record(self) -> dict:
        return {
            "what": self.what,
            "learned": int(sum(self.flags)),
            "of": len(self.flags),
            "share": self.share,
            "cap": self.cap,
            "at_twice_cap": self.at_twice_cap,
            "cap_decides": self.cap_decides,
        }


ROLES = ("alpha / 3", "alpha", "3 alpha", "off-paper")
"""The rows of a sensitivity table: the protocol's rate divided and multiplied by 3, the protocol,
and the off-paper variant (momentum 0.9)."""


@dataclass(frozen=True)
class Variant:
    """One row of a finding's sensitivity table: the study's key figure under one learning rule.

    Attributes:
        role: One of :data:`ROLES`.
        setting: The rule in words, e.g. ``"alpha / 3 = 1"``.
        seeds: How many seeds it ran.
        learned: The share of them that learned what the claim presupposes.
        figure: The key figure, in words with its unit.
        numbers: What the study's rule reads, measured under this setting (on its learned seeds).
    """

    role: str
    setting: str
    seeds: int
    learned: float
    figure: str
    numbers: Mapping[str, float]

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"a variant's role is one of {ROLES}, got {self.role!r}")


@dataclass(frozen=True)
class Reading:
    """One reading of a claim: the rule in words, with its thresholds, and the verdict it gives
    on the study's numbers (:attr:`Finding.numbers`), one of :data:`VERDICTS`."""

    rule: str
    verdict: Callable[[Mapping[str, float]], str]

    def judge(self, numbers: Mapping[str, float]) -> str:
        """The verdict on ``numbers``; a :class:`ValueError` if the rule answers outside :data:`VERDICTS`."""
        verdict = self.verdict(numbers)
        if verdict not in VERDICTS:
            raise ValueError(f"a reading's verdict is one of {VERDICTS}, got {verdict!r}")
        return verdict


@dataclass(frozen=True)
class Rule:
    """How a study judges its claim, written in its module before it measures: its reading of
    the claim, and a stricter and a looser one, whose verdicts on the same numbers are the
    sensitivity line."""

    reading: Reading
    stricter: Reading
    looser: Reading

    def texts(self) -> dict[str, str]:
        return {"reading": self.reading.rule, "stricter": self.stricter.rule, "looser": self.looser.rule}


@dataclass
class Finding:
    """What a reproduction measured.

    Attributes:
        measures: The quantities the claim is judged by.
        verdict: One or two sentences saying why, with the numbers.
        headline: The verdict's numbers in under :data:`HEADLINE_WORDS` words, for the suite's table.
        rows: The per-seed (per-condition) table, written as ``results.csv``.
        figure_data: What the figures draw, named arrays (strings as 0-d arrays), saved as
            ``figure_data.npz`` and drawn from it by the study's ``draw``.
        numbers: The figures the study's :class:`Rule` reads (e.g. ``{"median trials": 68.5}``).
        ablations: What was tried beside the reading's setting: one row per condition, its
            settings and what it measured; written as ``ablations.csv`` and tabled in the summary.
        params: The parameter sets the study ran with, by name (e.g. the learner's full
            parameters, ``{"learner": {...}}``).
        learned: Whether the seeds learned what the claim presupposes; below
            :data:`LEARNED_QUORUM` the claim is :data:`NOT_TESTABLE`.
        variants: The sensitivity table: the key figure at ``alpha / 3``, ``alpha``, ``3 alpha``
            and off-paper, each judged by the study's reading.
        protocol: The learning rule's calibration (``alpha``, its rule in words, the rates tried).
    """

    measures: list[Measure]
    verdict: str
    headline: str
    rows: pd.DataFrame
    figure_data: dict[str, np.ndarray]
    numbers: dict[str, float] = field(default_factory=dict)
    ablations: pd.DataFrame | None = None
    params: dict[str, Any] = field(default_factory=dict)
    learned: Learned | None = None
    variants: list[Variant] = field(default_factory=list)
    protocol: dict[str, Any] = field(default_factory=dict)


Reproduce = Callable[[list[int], bool], Finding]
Draw = Callable[[dict[str, np.ndarray], Path], list[Path]]

SHORT_CLAIM_WORDS = 15
HEADLINE_WORDS = 20
"""A study's ``short_claim`` and a finding's ``headline`` have fewer words than these."""


def words(text: str) -> int:
    """The number of words of ``text`` (runs of non-space characters)."""
    return len(text.split())


@dataclass(frozen=True)
class PaperStudy:
    """One of the paper's simulations.

    Attributes:
        name: ``workbench run NAME``, e.g. ``paper-fig9``.
        figure: The paper's figure(s) or section, e.g. ``"Figs. 8-9"``.
        claim: The paper's statement, quoted.
        short_claim: The claim in under :data:`SHORT_CLAIM_WORDS` words, for the suite's table.
        measured: What we measure to judge it, in a few words.
        reproduce: ``(seeds, quick) -> Finding``; ``quick`` runs a reduced size (fewer trials or
            starts) for the tests.
        draw: ``(figure data, figures folder) -> paths``: the figures, from the finding's
            ``figure_data`` alone.
        seeds: Seeds ``0 .. seeds - 1`` by default.
        ablations: The variants the study runs beside the paper's setting, one phrase each.
        rule: How it judges the claim (:class:`Rule`), stated before it measures.
        kind: ``existential``, ``typical`` or ``optimum`` (:data:`CLAIM_KINDS`): the statistic
            its rule uses.
    """

    name: str
    figure: str
    claim: str
    short_claim: str
    measured: str
    reproduce: Reproduce
    draw: Draw
    rule: Rule
    seeds: int = 10
    ablations: tuple[str, ...] = ()
    kind: str = "typical"

    def __post_init__(self) -> None:
        if self.kind not in CLAIM_KINDS:
            raise ValueError(f"a paper study's kind is one of {tuple(CLAIM_KINDS)}, got {self.kind!r}")

    def judge(self, finding: Finding) -> dict[str, Any]:
        """The record's verdict fields: ``verdict_level`` under the study's reading, the
        ``rule`` in words, the ``sensitivity`` (the verdicts under the stricter and looser
        readings), and the sensitivity table's verdicts; every verdict is :data:`NOT_TESTABLE`
        where fewer than :data:`LEARNED_QUORUM` of its seeds learned."""
        testable = finding.learned is None or finding.learned.testable

        def judged(reading: Reading) -> str:
            return reading.judge(finding.numbers) if testable else NOT_TESTABLE

        return {
            "verdict_level": judged(self.rule.reading),
            "rule": self.rule.texts(),
            "sensitivity": {"stricter": judged(self.rule.stricter), "looser": judged(self.rule.looser)},
            "variants": [
                {
                    "role": v.role,
                    "setting": v.setting,
                    "seeds": v.seeds,
                    "learned": v.learned,
                    "figure": v.figure,
                    "verdict": self.rule.reading.judge(v.numbers) if v.learned >= LEARNED_QUORUM else NOT_TESTABLE,
                }
                for v in finding.variants
            ],
        }

    @property
    def description(self) -> str:
        return f"{self.figure}: {self.measured}"


@dataclass(frozen=True)
class PaperSuite:
    """Several paper studies run one after the other (``workbench run paper``)."""

    name: str
    description: str
    studies: tuple[str, ...]


def alpha_dependence(record: dict) -> str:
    """The sentence a verdict opens with where its sensitivity table's verdicts at ``alpha / 3``,
    ``alpha`` and ``3 alpha`` differ among the rates at which the networks learned; ``""`` where
    they agree (or the table has no such rows). Rates at which too few learned are named apart."""
    rows = {v["role"]: v for v in record.get("variants", [])}
    if not all(role in rows for role in ROLES[:3]):
        return ""
    judged = [rows[role] for role in ROLES[:3] if rows[role]["verdict"] != NOT_TESTABLE]
    untested = [rows[role]["setting"] for role in ROLES[:3] if rows[role]["verdict"] == NOT_TESTABLE]
    unlearned = f" (at {' and '.join(untested)} too few seeds learned to judge)" if untested else ""
    if len({row["verdict"] for row in judged}) <= 1:
        return ""
    said = ", ".join(f"{row['verdict']} at {row['setting']}" for row in judged)
    return f"The verdict depends on the learning rate: {said}{unlearned}."


def _number(value: float) -> str:
    if not np.isfinite(value):
        return "–"
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
        return f"{value:.2e}"
    return f"{value:.4g}"


def measures_frame(measures: list[Measure]) -> pd.DataFrame:
    """The long table of measures: one line per (quantity, seed index)."""
    return pd.DataFrame(
        [{"quantity": m.name, "index": i, "value": v} for m in measures for i, v in enumerate(m.values)],
        columns=["quantity", "index", "value"],
    )


def verdict_word(record: dict) -> str:
    """A ``finding.json`` record's verdict: one of :data:`VERDICTS`, or ``failed``."""
    return "failed" if record["status"] == "failed" else record["verdict_level"]


def _cell(text: str) -> str:
    """``text`` for a Markdown table cell: a ``|`` in it (as in ``|x|``) would end the cell."""
    return str(text).replace("|", "\\|")


def _section(record: dict, links: str = "") -> list[str]:
    """A study's claim in full, what is measured, the measures, the verdict, the ablations and
    the figures (linked below ``links``), from its ``finding.json`` record."""
    lines = [f'**The paper:** "{record["claim"]}"', "", f"**Measured:** {record['measured']}.", ""]
    if record["measures"]:
        lines += ["| quantity | median [inter-quartile range] over seeds | paper | trajopt |", "|---|---|---:|---:|"]
        for m in record["measures"]:
            paper = "" if m["paper"] is None else _number(m["paper"])
            optimum = "" if m["optimum"] is None else _number(m["optimum"])
            lines.append(f"| {_cell(m['name'])} | {_cell(m['text'])} | {paper} | {optimum} |")
        lines.append("")
    protocol = record.get("protocol") or {}
    if protocol:
        tried = ", ".join(f"{t['alpha']:g}: {t['performed']} of {t['of']}" for t in protocol["tried"])
        lines += [
            f"**Learning rule:** alpha = {protocol['alpha']:g}: {protocol['rule']}. Seeds performing "
            f"{protocol.get('task', 'the calibration task')}, by rate tried: {tried}.",
            "",
        ]
    learned = record.get("learned")
    if learned:
        lines += [f"**Learned, before the claim is judged:** {_learned_text(learned)}", ""]
    rule = record.get("rule") or {}
    if rule:
        lines += [f"**Reading (stated before the run; {record['statistic']}):** {rule['reading']}", ""]
    lines.append(f"**Verdict:** {verdict_word(record)}. {record['verdict']}")
    if record.get("sensitivity"):
        sensitivity = record["sensitivity"]
        lines += [
            "",
            f"**Other readings:** under a stricter reading ({rule['stricter']}): "
            f"{sensitivity['stricter']}; under a looser reading ({rule['looser']}): {sensitivity['looser']}.",
        ]
    if record.get("variants"):
        lines += [
            "",
            "**Sensitivity to the learning rule** (the key figure and the reading's verdict; the rows other than "
            "the protocol's on their own seeds):",
            "",
            "| setting | seeds | learned | key figure | verdict |",
            "|---|---:|---:|---|---|",
            *(
                f"| {_cell(v['setting'])} | {v['seeds']} | {v['learned']:.0%} | {_cell(v['figure'])} | {v['verdict']} |"
                for v in record["variants"]
            ),
        ]
    if record.get("ablations"):
        lines += ["", "**Beside the paper's setting:** " + "; ".join(record["ablations"]) + "."]
    if record.get("ablation_table"):
        lines += ["", *_markdown_table(record["ablation_table"])]
    if record.get("params"):
        lines += [
            "",
            "**Ran with:** "
            + "; ".join(f"{name}: `{json.dumps(values, sort_keys=True)}`" for name, values in record["params"].items()),
        ]
    if record.get("figures"):
        lines += ["", "Figures: " + ", ".join(f"[{name}]({links}figures/{name})" for name in record["figures"])]
    return lines


def _learned_text(learned: dict) -> str:
    """A record's ``learned`` in words: how many seeds, what, the cap, and whether it is judged."""
    twice = "" if learned["at_twice_cap"] is None else f"; with twice the cap, {learned['at_twice_cap']:.0%}"
    if learned.get("cap_decides"):
        twice += ", so the cap decides whether the claim is testable"
    judged = (
        "the claim is judged on them"
        if learned["share"] >= LEARNED_QUORUM
        else f"fewer than {LEARNED_QUORUM:.0%}: the claim is not testable under this protocol"
    )
    return f"{learned['learned']} of {learned['of']} seeds ({learned['what']}; cap {learned['cap']}{twice}): {judged}."


def _markdown_table(rows: list[dict]) -> list[str]:
    """``rows`` (dicts with the same keys) as a Markdown table, numbers as :func:`_number` writes them."""
    columns = list(rows[0])

    def text(value: Any) -> str:
        if value is None:
            return "–"
        return _number(value) if isinstance(value, float) else _cell(value)

    return [
        f"| {' | '.join(_cell(c) for c in columns)} |",
        f"|{'---|' * len(columns)}",
        *(f"| {' | '.join(text(row[c]) for c in columns)} |" for row in rows),
    ]


def _run_line(record: dict) -> str:
    """The seeds, the size and the seconds of a study's run (or that it failed)."""
    if record["status"] == "failed":
        return "The run failed."
    count = record["seeds"]
    return f"Seeds 0-{count - 1} ({count}){', reduced size' if record['quick'] else ''}; {record['seconds']:.1f} s."


def summary_markdown(record: dict) -> str:
    """One study's ``summary.md`` from its ``finding.json`` record: the claim, the measures,
    the verdict, the figures."""
    lines = [f"# {record['study']}: {record['figure']}", "", describe(record["environment"]), "", _run_line(record), ""]
    return "\n".join(lines + _section(record)) + "\n"


def _read_record(folder: Path) -> dict:
    """``folder``'s ``finding.json``; a :class:`WorkbenchError` if it has another :data:`FORMAT`."""
    record = json.loads((folder / FINDING).read_text(encoding="utf-8"))
    if record.get("format") != FORMAT:
        raise WorkbenchError(
            f"{folder / FINDING} was written by an older workbench; run the study again: "
            f"workbench run {record.get('study', folder.name)} --fresh --out {folder.parent}"
        )
    return record


SUITE = "suite.json"
"""A suite folder's order of its studies (``{"format": 1, "order": [...]}``), written by
:func:`run_suite`; a suite folder without one (an older workbench's) lists its studies by name."""


def _recorded_order(folder: Path) -> list[str]:
    """The order in ``folder``'s :data:`SUITE`, or ``[]``."""
    try:
        data = json.loads((folder / SUITE).read_text(encoding="utf-8"))
        return [str(n) for n in data["order"]] if data.get("format") == 1 else []
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return []


def _suite_order(names: list[str], folder: Path) -> list[str]:
    """``names`` in the order ``folder``'s :data:`SUITE` records, then the others sorted."""
    order = _recorded_order(folder)
    return [n for n in order if n in names] + sorted(n for n in names if n not in order)


def _write_suite_order(folder: Path, names: list[str]) -> None:
    """Record in ``folder`` the ``paper`` suite's order (``studies/paper.py``) of ``names`` and
    of the studies it recorded before, the others after them by name."""
    from workbench.running.catalogue import load_study

    known = set(_recorded_order(folder)) | set(names)
    paper = load_study("paper").studies
    order = [n for n in paper if n in known] + sorted(n for n in known if n not in paper)
    folder.mkdir(parents=True, exist_ok=True)
    _write(folder / SUITE, json.dumps({"format": 1, "order": order}, indent=1) + "\n")


def paper_folders(folder: str | Path) -> list[Path]:
    """The paper-study folders ``folder`` holds: itself if it has a ``finding.json``, else (a
    suite folder) its subfolders that have one, in the suite's order; none if it is neither."""
    folder = Path(folder)
    if (folder / FINDING).exists():
        return [folder]
    if not folder.is_dir():
        return []
    names = [d.name for d in folder.iterdir() if (d / FINDING).exists()]
    return [folder / name for name in _suite_order(names, folder)]


def write_paper_summaries(folder: str | Path) -> list[Path]:
    """Rewrite the ``summary.md`` files of a paper-study folder from its ``finding.json`` alone
    (the run's record, with its machine), or of a suite folder (subfolders with a
    ``finding.json``): each study's and the suite's table. The same files give the same pages,
    byte for byte. Returns the paths written."""
    folder = Path(folder)
    studies = paper_folders(folder)
    if not studies:
        raise WorkbenchError(f"{folder} holds no paper study: no {FINDING} in it or in its subfolders")
    records = [_read_record(study) for study in studies]
    paths = []
    for study, record in zip(studies, records):
        paths.append(study / "summary.md")
        _write(paths[-1], summary_markdown(record))
    if studies != [folder]:
        paths.append(folder / "summary.md")
        _write(paths[-1], suite_markdown(records))
    return paths


def redraw_paper_figures(folder: str | Path) -> list[tuple[str, Path, list[Path] | None]]:
    """Per paper-study folder of ``folder`` (:func:`paper_folders`): the study's name, the folder
    and its figures redrawn from its ``figure_data.npz`` alone (the paths written), or None where
    the run left none this version can draw (a failed run, or one by another version of the study)."""
    from workbench.running.catalogue import load_study

    drawn = []
    for study in paper_folders(folder):
        record = json.loads((study / FINDING).read_text(encoding="utf-8"))
        usable = record.get("format") == FORMAT and record.get("status") == "done" and (study / FIGURE_DATA).exists()
        name = record.get("study", study.name)
        try:
            drawn.append((name, study, draw_paper_figures(load_study(name), study) if usable else None))
        except KeyError:  # figure data written by another version of the study, without an array it draws
            drawn.append((name, study, None))
    return drawn


def run_paper_study(
    study: PaperStudy, folder: str | Path, seeds: int | None = None, quick: bool = False, fresh: bool = False
) -> dict:
    """Run ``study`` into ``folder`` unless its finding for these seeds and size is there already.

    Returns the study's line of the suite table (``finding.json``'s content)."""
    count = seeds or study.seeds
    if count < 1:
        raise WorkbenchError(f"--seeds must be >= 1, got {count}")
    folder = Path(folder)
    kept = None if fresh else _kept(folder, count, quick)
    if kept is not None:
        return kept | {"skipped": True}
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    finding = study.reproduce(list(range(count)), quick)
    seconds = time.perf_counter() - start
    _write(folder / "results.csv", finding.rows.to_csv(index=False))
    _write(folder / "measures.csv", measures_frame(finding.measures).to_csv(index=False))
    _write_arrays(folder / FIGURE_DATA, finding.figure_data)
    figures = draw_paper_figures(study, folder)
    table = [] if finding.ablations is None else json.loads(finding.ablations.to_json(orient="records"))
    if finding.ablations is not None:
        _write(folder / "ablations.csv", finding.ablations.to_csv(index=False))
    record = _study_record(study) | study.judge(finding)
    opening = alpha_dependence(record)
    record = record | {
        "environment": environment(),
        "seeds": count,
        "quick": quick,
        "seconds": round(seconds, 2),
        "status": "done",
        "verdict": f"{opening} {finding.verdict}" if opening else finding.verdict,
        "protocol": finding.protocol,
        "learned": None if finding.learned is None else finding.learned.record(),
        "headline": finding.headline,
        "numbers": finding.numbers,
        "ablation_table": table,
        "params": finding.params,
        "measures": [
            {"name": m.name, "text": m.text(), "median": m.quartiles()[0], "optimum": m.optimum, "paper": m.paper}
            for m in finding.measures
        ],
        "figures": [p.name for p in figures],
    }
    _write(folder / FINDING, json.dumps(record, indent=1))  # last: the folder is whole
    write_paper_summaries(folder)
    return record


def _write_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Replace ``path`` by an ``.npz`` of ``arrays`` atomically."""
    with atomic_path(path) as temporary, open(temporary, "wb") as handle:
        np.savez(handle, **arrays)


def draw_paper_figures(study: PaperStudy, folder: str | Path) -> list[Path]:
    """Draw ``study``'s figures into ``folder/figures`` from ``folder/figure_data.npz`` alone, as
    its run does; the paths written."""
    folder = Path(folder)
    with np.load(folder / FIGURE_DATA, allow_pickle=False) as stored:
        data = {name: stored[name] for name in stored.files}
    (folder / "figures").mkdir(exist_ok=True)
    return study.draw(data, folder / "figures")


def _study_record(study: PaperStudy) -> dict:
    """The part of a ``finding.json`` record that is the study's own words."""
    return {
        "format": FORMAT,
        "study": study.name,
        "figure": study.figure,
        "claim": study.claim,
        "short_claim": study.short_claim,
        "measured": study.measured,
        "ablations": list(study.ablations),
        "kind": study.kind,
        "statistic": CLAIM_KINDS[study.kind],
    }


def run_suite(
    studies: list[PaperStudy],
    folder: str | Path,
    seeds: int | None = None,
    quick: bool = False,
    fresh: bool = False,
    quiet: bool = False,
    workers: int = 1,
) -> list[dict]:
    """Run every study into ``folder/<name>``; a study that raises becomes a failed record (the
    others run on). Writes ``folder/summary.md``, the table of claims and measurements. Ctrl-C or
    SIGTERM (:func:`workbench.cli` raises it as a KeyboardInterrupt) ends the studies running at
    once and raises :class:`workbench.running.study_runner.Interrupted`, whose one line counts the
    studies that finished (each kept in its folder: a rerun runs only the others).

    With ``workers > 1`` the studies run side by side in that many spawned processes, each with
    one Torch thread (as a grid study's workers), and their records come back in the order of
    ``studies``; a study's numbers do not depend on the process it ran in. A process loads its
    study by name (:func:`studies.load`: a study's functions need not be picklable), so every
    study must be a registered one; others run in this process, one after another."""
    from workbench.running.progress import Progress

    folder = Path(folder)
    workers = max(1, min(int(workers), len(studies)))
    if workers > 1 and not all(_registered(study) for study in studies):
        workers = 1
    records: list[dict | None] = [None] * len(studies)
    with Progress(len(studies), "paper", "studies", quiet=quiet) as progress:
        if workers == 1:
            try:
                for k, study in enumerate(studies):
                    progress.running(study.name)
                    records[k] = _reproduced(study, folder, seeds, quick, fresh)
                    progress.advance(failed=records[k]["status"] == "failed")
            except KeyboardInterrupt as stop:
                raise _interrupted(studies, folder, seeds, quick, stop) from None
        else:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(workers, mp_context=context, initializer=_suite_worker_start) as pool:
                try:
                    futures = {
                        pool.submit(_reproduced_by_name, study.name, folder, seeds, quick, fresh): k
                        for k, study in enumerate(studies)
                    }
                    for future in as_completed(futures):
                        k = futures[future]
                        try:
                            records[k] = future.result()
                        except Exception as error:  # the process itself died: still the study's record
                            records[k] = _failed_record(studies[k], folder, error)
                        progress.advance(failed=records[k]["status"] == "failed")
                except KeyboardInterrupt as stop:  # Ctrl-C or SIGTERM: end the studies running now, at once
                    for child in multiprocessing.active_children():
                        child.kill()
                    pool.shutdown(wait=True, cancel_futures=True)
                    raise _interrupted(studies, folder, seeds, quick, stop) from None
    _write_suite_order(folder, [study.name for study in studies])
    write_paper_summaries(folder)
    return records


def _suite_worker_start() -> None:
    """A suite worker's start: Torch on one thread, so that two workers do not share each core;
    Ctrl-C and SIGTERM left to the suite's process (the worker ignores them, so a signal to the
    process group prints no worker's traceback), which ends its workers itself."""
    import signal

    import torch

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    torch.set_num_threads(1)


def _kept(folder: Path, count: int, quick: bool) -> dict | None:
    """The ``finding.json`` record of the study in ``folder`` if a run of ``count`` seeds at the
    ``quick`` size skips it (made with those seeds and size, of this :data:`FORMAT`; written last,
    so the folder is whole), else ``None``."""
    done = folder / FINDING
    if not done.exists():
        return None
    record = json.loads(done.read_text(encoding="utf-8"))
    same = record.get("seeds") == count and record.get("quick") == quick and record.get("format") == FORMAT
    return record if same else None


def _interrupted(
    studies: list[PaperStudy], folder: Path, seeds: int | None, quick: bool, stop: KeyboardInterrupt
) -> KeyboardInterrupt:
    """The suite's stop on Ctrl-C or SIGTERM (``stop``), with one line: how many of its studies
    are kept in their folders, those a rerun skips (:func:`_kept`: counted on disk, so that a study
    whose process wrote its record just before the stop, before its parent heard of it, counts)."""
    import signal

    from workbench.running.study_runner import Interrupted

    finished = sum(_kept(folder / study.name, seeds or study.seeds, quick) is not None for study in studies)
    message = f"interrupted; {finished} of {len(studies)} paper studies kept in {folder}; rerun to run the others"
    return Interrupted(message, getattr(stop, "signal", signal.SIGINT))


def _registered(study: PaperStudy) -> bool:
    """Whether ``study`` is the registered study of its name (so another process can load it)."""
    from workbench.running.catalogue import load_study

    try:
        return load_study(study.name) is study
    except Exception:  # an unknown name: not loadable elsewhere
        return False


def _reproduced_by_name(name: str, folder: Path, seeds: int | None, quick: bool, fresh: bool) -> dict:
    """:func:`_reproduced` of the registered study ``name`` (in a suite worker)."""
    from workbench.running.catalogue import load_study

    return _reproduced(load_study(name), folder, seeds, quick, fresh)


def _reproduced(study: PaperStudy, folder: Path, seeds: int | None, quick: bool, fresh: bool) -> dict:
    """:func:`run_paper_study` into ``folder/<name>``; a study that raises becomes its failed
    record, written to its folder."""
    try:
        return run_paper_study(study, folder / study.name, seeds, quick, fresh)
    except Exception as error:  # one failing reproduction must not lose the others
        return _failed_record(study, folder, error)


def _failed_record(study: PaperStudy, folder: Path, error: Exception) -> dict:
    """The record of a study whose run raised ``error``, written as its ``finding.json``."""
    frames = traceback.extract_tb(error.__traceback__)
    where = f" at {frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno}" if frames else ""
    record = _study_record(study) | {
        "environment": environment(),
        "status": "failed",
        "verdict_level": "failed",
        "headline": f"the run raised {type(error).__name__}",
        "verdict": f"failed: {type(error).__name__}: {error}{where}",
        "measures": [],
        "figures": [],
    }
    (folder / study.name).mkdir(parents=True, exist_ok=True)
    _write(folder / study.name / FINDING, json.dumps(record, indent=1))
    return record


def _sensitivity(record: dict) -> str:
    """``stricter / looser``: the verdicts of a record's other two readings (``–`` if it has none)."""
    sensitivity = record.get("sensitivity") or {}
    return f"{sensitivity['stricter']} / {sensitivity['looser']}" if sensitivity else "–"


def _alpha(record: dict) -> str:
    protocol = record.get("protocol") or {}
    return f"{protocol['alpha']:g}" if protocol else "–"


def _learned_share(record: dict) -> str:
    learned = record.get("learned")
    return f"{learned['learned']}/{learned['of']}" if learned else "–"


def _rates(record: dict) -> str:
    """``verdict / verdict``: the reading's verdicts at ``alpha / 3`` and ``3 alpha`` (``–`` if none)."""
    rows = {v["role"]: v["verdict"] for v in record.get("variants", [])}
    return f"{rows['alpha / 3']} / {rows['3 alpha']}" if "alpha / 3" in rows and "3 alpha" in rows else "–"


def _one_machine(records: list[dict]) -> str:
    """The provenance sentence of ``records`` said once, where they ran on one machine with the
    same packages and commit (their dates spanning first to last); ``""`` where they did not."""
    environments = [r["environment"] for r in records]
    if not environments or any({**e, "date": ""} != {**environments[0], "date": ""} for e in environments):
        return ""
    dates = sorted(e["date"] for e in environments)
    return describe({**environments[0], "date": dates[0] if dates[0] == dates[-1] else f"{dates[0]} to {dates[-1]}"})


def suite_markdown(records: list[dict]) -> str:
    """The suite's ``summary.md``: a table of one line per study (its claim in short, the
    measured numbers, the verdict), then one section per study with the claim in full, the
    measures, the verdict's full wording, the ablations and the figures, and where it ran."""
    lines = [
        "# The paper's simulations: claims and measurements",
        "",
        "One line per simulation: the paper's claim in short, the learning rate every study uses (one rule, "
        "calibrated before any claim is measured), how many seeds learned what the claim presupposes (below "
        "half, the claim is not testable under this protocol), what we measured, the verdict under the "
        "study's reading of the claim (a rule written before the run), under a stricter and a looser "
        "reading, and under the protocol at a third and three times its learning rate. Below, per "
        "simulation, the claim quoted in full, the measures (the median over seeds with the inter-quartile "
        "range in brackets), the rules, the sensitivity table, the ablations and the parameters.",
        "",
        "| study | figure | claim | alpha | learned | measured | verdict | stricter / looser reading | "
        "at alpha / 3, 3 alpha |",
        "|---|---|---|---:|---:|---|---|---|---|",
    ]
    for r in records:
        lines.append(
            f"| [{r['study']}]({r['study']}/summary.md) | {r['figure']} | {_cell(r['short_claim'])} | "
            f"{_alpha(r)} | {_learned_share(r)} | {_cell(r['headline'])} | **{verdict_word(r)}** | "
            f"{_sensitivity(r)} | {_rates(r)} |"
        )
    machine = _one_machine(records)
    if machine:
        lines += ["", machine]
    for r in records:
        run = _run_line(r) if machine else f"{describe(r['environment'])} {_run_line(r)}"
        lines += ["", f"## {r['study']}: {r['figure']}", "", run, "", *_section(r, f"{r['study']}/")]
    return "\n".join(lines) + "\n"
