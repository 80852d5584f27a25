"""The text of an export, cut into its parts: metadata lines, header, units row, rows.

Instruments write tables in many dialects. This module finds, without being told:

* the **separator**, comma, semicolon or tab: the one that splits the most rows into
  two or more numbers;
* **decimal commas** (``0,125``), where the separator is not a comma;
* the **header**: the first line with as many cells as the rows below it, followed by
  rows of numbers (optionally after a units row); every line above it is **metadata**
  (``Specimen,TMP-3``), kept and shown by ``tmpopt check-data``;
* a **units row** under the header, whose every cell is a unit (``"(s)","(mm)","(kN)"``);
* a **group row** over the header, as a video tracker writes one track's name over its
  ``t, x, y`` columns (``mass A,,,mass B,,``).

Cells stay text here; :mod:`tmpopt.calibration.reading.columns` converts the ones it
uses, so that an error can name the line and the column.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

from tmpopt.calibration.reading.headers import parse_unit_cell
from tmpopt.errors import DataError

SEPARATORS = (",", ";", "\t")
_NUMBER = re.compile(r"^[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?$")
_MISSING = {"", "nan", "NaN", "NAN", "na", "NA", "n/a", "-", "--"}


@dataclass(frozen=True)
class RawTable:
    """An export's parts, as text.

    Attributes
    ----------
    path : Path
    separator : str
    decimal_comma : bool
        The numbers are written with a decimal comma.
    metadata : tuple of (str, str)
        The lines above the header, as (first cell, the other cells joined).
    header : tuple of str
        The column names as written (stripped).
    groups : tuple of str
        Each column's group name from a group row over the header ('' without one).
    units : tuple of str
        Each column's cell of a units row under the header ('' without one).
    rows : tuple of tuple of str
        The data rows, each padded to the header's length.
    lines : tuple of int
        The file line number (1-based, as an editor shows it) of each row.
    """

    path: Path
    separator: str
    decimal_comma: bool
    metadata: tuple[tuple[str, str], ...]
    header: tuple[str, ...]
    groups: tuple[str, ...]
    units: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    lines: tuple[int, ...]

    def column(self, index: int) -> list[str]:
        """The cells of one column, top to bottom."""
        return [row[index] for row in self.rows]


def is_number(cell: str) -> bool:
    """Whether a cell is written as a number (decimal point or comma)."""
    return bool(_NUMBER.match(cell.strip()))


def is_missing(cell: str) -> bool:
    """Whether a cell is empty or says 'no value' (NaN, n/a, -)."""
    return cell.strip() in _MISSING


def to_float(cell: str, decimal_comma: bool) -> float:
    """A number cell's value; raises ValueError for any other text."""
    text = cell.strip()
    if not _NUMBER.match(text):
        raise ValueError(text)
    if "," in text:
        if not decimal_comma:
            raise ValueError(text)
        text = text.replace(",", ".")
    return float(text)


def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DataError(f"{path}: no such data file") from None
    except OSError as exc:
        raise DataError(f"{path}: cannot read it: {exc}") from None
    if b"\x00" in data[:4096]:
        raise DataError(f"{path}: cannot read it as text (it holds binary data)")
    for encoding in ("utf-8-sig", "cp1252", "latin-1"):
        try:
            return data.decode(encoding)
        except UnicodeDecodeError:
            continue
    raise DataError(f"{path}: cannot read it as text")  # pragma: no cover - latin-1 decodes all


def _split(lines: list[str], separator: str) -> list[list[str]]:
    rows = []
    for row in csv.reader(lines, delimiter=separator, skipinitialspace=True):
        rows.append([cell.strip() for cell in row])
    return rows


def _numeric_row(row: list[str]) -> bool:
    """Mostly numbers: more than half of the non-missing cells, and at least one."""
    filled = [c for c in row if not is_missing(c)]
    return bool(filled) and sum(is_number(c) for c in filled) * 2 > len(filled)


def _score(rows: list[list[str]]) -> tuple[int, int]:
    counts = [len(r) for r in rows if len(r) >= 2 and _numeric_row(r)]
    return len(counts), max(counts, default=0)


def _blank(row: list[str]) -> bool:
    return all(c == "" for c in row)


def _units_row(row: list[str]) -> bool:
    filled = [c for c in row if c]
    return bool(filled) and all(parse_unit_cell(c) is not None for c in filled)


def read_table(path: str | Path) -> RawTable:
    """Cut an export into its parts (see the module's docstring).

    Raises
    ------
    DataError
        If the file is missing, not text, or holds no table.
    """
    path = Path(path)
    text = _read_text(path)
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise DataError(f"{path}: the file is empty")
    best = max(SEPARATORS, key=lambda s: _score(_split(lines, s)))
    rows = _split(lines, best)
    numbers = [len(r) >= 2 and _numeric_row(r) for r in rows]
    header_at = _find_header(rows, numbers)
    if header_at is None:
        raise DataError(
            f"{path}: holds no table of numbers with a header row (separators tried: comma, "
            "semicolon, tab)"
        )
    header = rows[header_at]
    width = len(header)
    below = header_at + 1
    while below < len(rows) and _blank(rows[below]):
        below += 1
    units = [""] * width
    if below < len(rows) and not numbers[below] and _units_row(rows[below]):
        units = (rows[below] + [""] * width)[:width]
        below += 1
    groups = [""] * width
    metadata_end = header_at
    if header_at > 0 and _group_row(rows[header_at - 1], header):
        groups = _forward_fill((rows[header_at - 1] + [""] * width)[:width])
        metadata_end = header_at - 1
    metadata = tuple(
        (r[0], ", ".join(c for c in r[1:] if c)) for r in rows[:metadata_end] if not _blank(r)
    )
    data_rows, data_lines = [], []
    for index in range(below, len(rows)):
        row = rows[index]
        if _blank(row):
            continue
        if len(row) > width and any(row[width:]):
            raise DataError(
                f"{path}, line {index + 1}: has {len(row)} cells, the header has {width} "
                f"(is the separator {_name(best)} right for every line?)"
            )
        data_rows.append(tuple((row + [""] * width)[:width]))
        data_lines.append(index + 1)
    decimal_comma = best != "," and any("," in c for r in data_rows for c in r if is_number(c))
    return RawTable(
        path=path,
        separator=best,
        decimal_comma=decimal_comma,
        metadata=metadata,
        header=tuple(header),
        groups=tuple(groups),
        units=tuple(units),
        rows=tuple(data_rows),
        lines=tuple(data_lines),
    )


def _name(separator: str) -> str:
    return {",": "comma", ";": "semicolon", "\t": "tab"}[separator]


def _find_header(rows: list[list[str]], numbers: list[bool]) -> int | None:
    """The header: a row of two or more names and no number, followed (past blank lines
    and a units row) by a row of numbers no wider than itself; failing that, one followed
    by mostly such rows among the next three (a corrupted first row is then reported as
    such); failing that, the first row of names when no row is numeric (no rows)."""
    candidates = []
    for index, row in enumerate(rows):
        filled = [c for c in row if not is_missing(c)]
        if len(filled) < 2 or any(is_number(c) for c in filled):
            continue
        below = [i for i in range(index + 1, len(rows)) if not _blank(rows[i])]
        if below and not numbers[below[0]] and _units_row(rows[below[0]]):
            below = below[1:]
        fitting = [numbers[i] and not any(rows[i][len(row) :]) for i in below[:3]]
        candidates.append((index, fitting))
    for index, fitting in candidates:
        if fitting and fitting[0]:
            return index
    for index, fitting in candidates:
        if fitting and sum(fitting) * 2 > len(fitting):
            return index
    if candidates and not any(numbers):
        return candidates[0][0]
    return None


def _group_row(row: list[str], header: list[str]) -> bool:
    """A row of track names over the header: fewer names than columns, no numbers, and
    a header that repeats its names (``t, x, y, t, x, y``)."""
    filled = [c for c in row if c]
    if not filled or len(filled) >= len(header) or any(is_number(c) for c in filled):
        return False
    names = [h.casefold() for h in header if h]
    return len(set(names)) < len(names)


def _forward_fill(cells: list[str]) -> list[str]:
    out, current = [], ""
    for cell in cells:
        current = cell or current
        out.append(current)
    return out
