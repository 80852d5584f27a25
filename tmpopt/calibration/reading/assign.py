"""Columns assigned to quantities, for the kinds whose quantities are one column each
(tester cycles and jump summaries): by the ``data:`` section where it names them, else
by their headers."""

from __future__ import annotations

from tmpopt.calibration.reading.columns import (
    Column,
    find_named,
    match,
    numbers,
    resolve_units,
)
from tmpopt.calibration.reading.headers import Header
from tmpopt.calibration.reading.quantities import Quantity
from tmpopt.calibration.reading.table import RawTable
from tmpopt.errors import DataError
from tmpopt.model.units import factor


def assign(
    table: RawTable, headers: list[Header], quantities: tuple[Quantity, ...], section, kind: str
) -> dict[str, int]:
    """Each quantity's column index (the required ones, and the optional ones present).

    Raises
    ------
    DataError
        For a required quantity no column matches, or one that several match equally.
    """
    chosen: dict[str, int] = {}
    for q in quantities:
        named = getattr(section, q.role, None)
        if named is not None:
            chosen[q.role] = find_named(table, headers, named, f"data.{kind}.{q.role}")
    taken = set(chosen.values())
    for q in quantities:
        if q.role in chosen:
            continue
        found = match(q, headers, taken)
        if len(found) > 1:
            listed = " and ".join(repr(headers[i].text) for i in found)
            first = headers[found[0]].text
            raise DataError(
                f"{table.path}: two or more columns could be the {q.role}: {listed}; say "
                f'which in the problem file (data:\n    {kind}: {{{q.role}: "{first}"}}) or '
                f'with --column {q.role}="..."'
            )
        if found:
            chosen[q.role] = found[0]
            taken.add(found[0])
    absent = [q for q in quantities if q.required and q.role not in chosen]
    if absent:
        raise DataError(
            f"{table.path}: no column is the {' or the '.join(q.role for q in absent)} "
            f"({', '.join(q.column for q in absent)}); columns found: "
            f"{', '.join(repr(h.text) for h in headers)}. Name "
            f"{'it' if len(absent) == 1 else 'them'} in the problem file with data: "
            f"{kind}: {{{', '.join(f'{q.role}: ...' for q in absent)}}} or with --column"
        )
    return chosen


def read_columns(
    table: RawTable,
    headers: list[Header],
    quantities: tuple[Quantity, ...],
    chosen: dict[str, int],
    units,
    kind: str,
    plausible_prefix: str = "",
) -> tuple[dict[str, Column], list[str]]:
    """The chosen columns in SI, and a note for each unit taken from the values."""
    out, notes = {}, []
    for q in quantities:
        if q.role not in chosen:
            continue
        index = chosen[q.role]
        header = headers[index]
        raw = numbers(table, index, header, allow_missing=False)
        if q.dimension is None:
            out[q.role] = Column(q.role, header, index, None, "", raw)
            continue
        plausible = q.column if q.column != "time_s" else f"{plausible_prefix}:time_s"
        hint = f'{kind}: {{{q.role}: "{header.text}", units: {{{q.role}: <unit>}}}}'
        [(unit, where)], note = resolve_units(
            table, headers, [index], [raw], q.dimension, getattr(units, q.role),
            f"data.{kind}.units.{q.role}", plausible, q.role, hint,
        )  # fmt: skip
        if note:
            notes.append(note)
        out[q.role] = Column(q.role, header, index, unit, where, raw * factor(unit))
    return out, notes
