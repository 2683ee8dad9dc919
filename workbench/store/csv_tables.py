"""The CSV form of a study's tables: one line per row, each line carrying its own checksum.

The store (:mod:`workbench.store.results_io`) keeps a study's rows in SQLite and exports them as CSV
files that pandas, a spreadsheet or ``git diff`` read directly. Each exported line ends with a
``crc32`` field: the CRC-32 (hexadecimal) of the line's other fields joined by the unit
separator, so that a line cut short, edited, doubled or garbled is recognised when the CSVs are
read back, which happens only to rebuild a store that is missing or damaged
(:func:`parse_table`).

Every field is text, exactly as the export shows it (:func:`render`): the store holds the same
text, so an export, its checksums and a store rebuilt from it are equal, byte for byte.
"""

from __future__ import annotations

import csv
import io
import math
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError

CHECKSUM = "crc32"
"""The last column of every exported table."""


class TableError(WorkbenchError):
    """A CSV file is not a table the workbench wrote."""


def render(value: Any) -> str:
    """A field's text: ``""`` for none, ``True``/``False``, a float's shortest round-trip form
    (``nan``, ``inf`` included), an integer's digits, any other value's ``str`` (what is not
    UTF-8 in it, a lone surrogate from a file name, escaped: ``\\udcff``)."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (float, np.floating)):
        return "nan" if math.isnan(value) else repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return str(value).encode("utf-8", "backslashreplace").decode("utf-8")  # a lone surrogate as \\udcff


SEPARATOR = chr(31)
"""What joins the fields a checksum sums: the unit separator."""


def checksum(fields: Sequence[str]) -> str:
    """The CRC-32 of ``fields`` joined by the :data:`SEPARATOR` (``\\x1f``), as 8 hex digits."""
    return joined_checksum(SEPARATOR.join(fields))


def joined_checksum(text: str) -> str:
    """:func:`checksum` of fields already joined by the :data:`SEPARATOR` (the store joins its
    rows' fields in SQL: :mod:`workbench.store.results_io`)."""
    return f"{zlib.crc32(text.encode('utf-8', 'surrogatepass')):08x}"


def csv_text(columns: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """The CSV text of ``rows`` (fields as text) under ``columns``, each line with its checksum."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*columns, CHECKSUM])
    for row in rows:
        writer.writerow([*row, checksum(row)])
    return buffer.getvalue()


@dataclass
class BadLine:
    """A line that is not a whole, verified row: its number in the file (1 is the header), the
    reason, and its bytes as found."""

    number: int
    reason: str
    raw: bytes


@dataclass
class ParsedTable:
    """The verified rows of a CSV file (fields as text, without the checksum), the lines that are
    not, and whether the file had checksums (a file of an earlier version has none, and its lines
    are checked by their field count only)."""

    rows: list[list[str]] = field(default_factory=list)
    bad: list[BadLine] = field(default_factory=list)
    checked: bool = True


def parse_table(data: bytes, columns: Sequence[str], name: str) -> ParsedTable:
    """Read back a table :func:`csv_text` wrote, keeping only whole, verified rows.

    A row is verified when it parses as CSV, has one field per column and its checksum matches.
    Every other line is returned as a :class:`BadLine`: a line cut short, a garbled one, an extra
    field, a stray quote, invalid UTF-8. A stray quote cannot swallow the lines after it: a row
    spans several lines (a message with newlines) only when those lines together verify; else
    only its first line is bad, and reading goes on at the next. The last line may lack its newline
    (it is kept when it verifies). An empty file is an empty table; a file whose first line is not
    the header of ``name`` raises :class:`TableError`."""
    if not data:
        return ParsedTable()
    lines = data.split(b"\n")
    if lines[-1] == b"":
        lines.pop()
    header = _fields(lines[0])
    if header == [*columns, CHECKSUM]:
        table = ParsedTable()
    elif header == list(columns):
        table = ParsedTable(checked=False)
    else:
        raise TableError(
            f"{name}: its first line is not the header of a workbench table: move the file away "
            f"(or rerun with --fresh to start the folder afresh)"
        )
    unterminated = not data.endswith(b"\n")
    number = 1
    while number < len(lines):
        span, row, reason = _row_at(lines, number, len(columns), table.checked)
        if row is not None and not table.checked and unterminated and number + span == len(lines):
            row, reason = (
                None,
                "the last line has no newline (possibly cut short; an earlier version's file has no checksum to tell)",
            )
        if row is None:
            table.bad.append(BadLine(number + 1, reason, lines[number]))
            number += 1
        else:
            table.rows.append(row)
            number += span
    return table


def _fields(line: bytes) -> list[str] | None:
    """The fields of one physical line, or ``None`` if it is not valid UTF-8 or CSV."""
    try:
        rows = list(csv.reader(io.StringIO(line.decode("utf-8")), strict=True))
    except (UnicodeDecodeError, csv.Error):
        return None
    return rows[0] if len(rows) == 1 else None


def _row_at(lines: list[bytes], start: int, width: int, checked: bool) -> tuple[int, list[str] | None, str]:
    """The row that begins at line ``start``: the lines it spans, its fields (``None`` if it does
    not verify) and the reason it does not. A row goes on past a line while a quoted field is
    open there (an odd number of quote characters so far: CSV doubles a quote inside a field)."""
    end, quotes = start, lines[start].count(b'"')
    while quotes % 2 and end + 1 < len(lines):
        end += 1
        quotes += lines[end].count(b'"')
    if quotes % 2:
        return 1, None, "a quoted field that does not end"
    try:
        text = b"\n".join(lines[start : end + 1]).decode("utf-8")
    except UnicodeDecodeError:
        return 1, None, "invalid UTF-8"
    try:
        rows = list(csv.reader(io.StringIO(text), strict=True))
    except csv.Error as error:
        return 1, None, f"not CSV ({error})"
    if len(rows) != 1:
        return 1, None, "not one CSV row"
    return end + 1 - start, *_verify(rows[0], width, checked)


def _verify(fields: list[str], width: int, checked: bool) -> tuple[list[str] | None, str]:
    """``fields`` without the checksum if the row is whole, else ``None`` and why."""
    expected = width + 1 if checked else width
    if len(fields) != expected:
        return None, f"{len(fields)} fields, expected {expected}"
    if not checked:
        return fields, ""
    if checksum(fields[:-1]) != fields[-1]:
        return None, "its checksum does not match (a changed or cut field)"
    return fields[:-1], ""
