"""A spreadsheet of jump summaries read as ``airtime_s, clearance_m`` and the optional
spreads, counts and release compressions, in SI.

Spreadsheets label a spread column ``Std (mm)`` or ``SD``, beside the mean it belongs to.
A spread column is the air-time's or the clearance's by, in this order: the quantity its
header names (``Clearance std (mm)``), its unit's dimension (``Std (ms)`` is a time), the
mean column just before it. One without a unit takes its mean's unit, and says so.
"""

from __future__ import annotations

import numpy as np

from tmpopt.calibration.reading.assign import assign, read_columns
from tmpopt.calibration.reading.columns import Column
from tmpopt.calibration.reading.headers import Header
from tmpopt.calibration.reading.quantities import SPREAD_WORDS, SUMMARIES
from tmpopt.calibration.reading.table import RawTable
from tmpopt.errors import DataError
from tmpopt.model.units import dimension

_SPREADS = {"airtime": "airtime_std", "clearance": "clearance_std"}


def read_summaries(
    table: RawTable, headers: list[Header], section
) -> tuple[dict[str, np.ndarray], list[Column], list[str]]:
    """The SI summary columns, the columns read and the notes."""
    chosen = assign(table, headers, SUMMARIES, section, "summaries")
    notes: list[str] = []
    units = section.units
    for spread, index in _spread_columns(table, headers, chosen).items():
        chosen[spread] = index
        mean = spread.removesuffix("_std")
        if getattr(units, spread) is None and headers[index].unit is None:
            unit = getattr(units, mean) or headers[chosen[mean]].unit
            if unit is not None and not table.units[index]:
                units = units.model_copy(update={spread: unit})
                notes.append(
                    f"{spread}: {headers[index].text!r} has no unit; taken in its mean's, {unit}"
                )
    columns, inferred = read_columns(table, headers, SUMMARIES, chosen, units, "summaries")
    frame = {SUMMARIES_BY_ROLE[role].column: c.values for role, c in columns.items()}
    return frame, list(columns.values()), notes + inferred


SUMMARIES_BY_ROLE = {q.role: q for q in SUMMARIES}


def _spread_columns(
    table: RawTable, headers: list[Header], chosen: dict[str, int]
) -> dict[str, int]:
    """Spread columns not matched by name, assigned to their means (see the module)."""
    taken = set(chosen.values())
    out: dict[str, int] = {}
    for index, header in enumerate(headers):
        if index in taken or not any(w in header.words for w in SPREAD_WORDS):
            continue
        spread = _spread_of(header, index, chosen)
        if spread is None:
            continue
        if spread in chosen or spread in out:
            raise DataError(
                f"{table.path}: two columns could be the {spread}: {header.text!r} and "
                "another; say which "
                f'with data: summaries: {{{spread}: "{header.text}"}}'
            )
        out[spread] = index
    return out


def _spread_of(header: Header, index: int, chosen: dict[str, int]) -> str | None:
    for mean, spread in _SPREADS.items():
        if SUMMARIES_BY_ROLE[mean].strength(Header(header.text, _strip_spread(header))) > 0:
            return spread
    if header.unit is not None:
        return {"time": "airtime_std", "length": "clearance_std"}.get(dimension(header.unit))
    before = [(i, m) for m, i in chosen.items() if m in _SPREADS and i < index]
    return _SPREADS[max(before)[1]] if before else None


def _strip_spread(header: Header) -> str:
    return " ".join(w for w in header.words if w not in SPREAD_WORDS)
