"""Which column holds which quantity, in which unit: decided from the headers, the
problem file's ``data:`` section and, for a column without a unit, from its values.

A unit comes from, in this order: the ``data:`` section (or ``--unit``), the header
(``Load (kN)``), the units row under the header. A column that has none gets one only if
exactly one unit of its dimension gives plausible values for a TMP jumper
(:data:`PLAUSIBLE`); where two do (a height column that could be cm or mm), the file is
refused with the ``data:`` lines that would decide it. Nothing is ever read at a guessed
scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tmpopt.calibration.reading.headers import Header, normalise, parse_header, parse_unit_cell
from tmpopt.calibration.reading.quantities import Quantity
from tmpopt.calibration.reading.table import RawTable, is_missing, to_float
from tmpopt.errors import DataError
from tmpopt.model.units import SI, dimension, factor, symbols

#: The units a column without one may be in, by dimension: every unit an instrument
#: writes, so that a unit is taken from the values only when no other one could be right
#: (a force column without a unit is nearly always refused: N and lbf differ by 4.4).
CANDIDATES = {
    "length": ("m", "cm", "mm", "um", "in"),
    "time": ("s", "ms", "min"),
    "force": ("N", "kN", "mN", "lbf"),
}
#: Plausible ranges [SI] of the statistic :func:`statistic` takes of a column, by the
#: column's SI name: heights and compressions of a bellow under a metre, jumps under 2 m,
#: a tester's sampling from 1 kHz to 1 Hz and a camera's from 20 kHz to 20 fps, the
#: forces of a PET bellow from tens of millinewtons to hundreds of newtons.
PLAUSIBLE = {
    "displacement_m": (0.003, 0.5),
    "force_N": (0.05, 500.0),
    "tester:time_s": (2e-4, 1.0),
    "trajectory:time_s": (5e-5, 0.05),
    "height_m": (0.02, 2.0),
    "airtime_s": (0.05, 3.0),
    "airtime_std_s": (1e-4, 1.0),
    "clearance_m": (0.005, 1.5),
    "clearance_std_m": (1e-4, 0.5),
    "compression_m": (0.003, 0.5),
}


@dataclass(frozen=True)
class Column:
    """A quantity as read: its column, unit and SI values.

    Attributes
    ----------
    role : str
        The ``data:`` key (``force``).
    header : Header
    index : int
        Its position in the file (0-based).
    unit : str or None
        The unit read from (None for counts).
    unit_from : str
        Where the unit came from: ``header``, ``units row``, ``data:`` or ``values``.
    values : numpy.ndarray
        SI values, NaN where the cell was empty.
    """

    role: str
    header: Header
    index: int
    unit: str | None
    unit_from: str
    values: np.ndarray

    def describe(self) -> str:
        """``'Load (kN)', kN (header) -> N x 1000``, for check-data."""
        if self.unit is None:
            return f"{self.header.text!r}"
        si = SI[dimension(self.unit)]
        scale = "" if self.unit == si else f" -> {si} x {factor(self.unit):g}"
        return f"{self.header.text!r}, {self.unit} ({self.unit_from}){scale}"


def headers_of(table: RawTable) -> list[Header]:
    """Each column's parsed header; a group row's name is put before it."""
    out = []
    for text, group in zip(table.header, table.groups, strict=True):
        header = parse_header(text)
        if group:
            header = Header(f"{group} {text}", normalise(f"{group} {header.name}"), header.unit,
                            header.unknown_unit)  # fmt: skip
        out.append(header)
    return out


def mapping_line(key: str, value: str) -> str:
    """``data.tester.units.force`` and a value as the problem file's line:
    ``tester: {units: {force: N}}``."""
    parts = key.split(".")[1:]
    text = value
    for part in reversed(parts[1:]):
        text = f"{{{part}: {text}}}"
    return f"{parts[0]}: {text}"


def find_named(table: RawTable, headers: list[Header], name: str, key: str) -> int:
    """The column a ``data:`` entry names: its header as written, or its name without
    the unit (``Standard force`` for ``Standard force (N)``)."""
    wanted = name.strip().casefold()
    exact = [i for i, h in enumerate(headers) if h.text.strip().casefold() == wanted]
    found = exact or [i for i, h in enumerate(headers) if h.name == normalise(name)]
    if len(found) == 1:
        return found[0]
    listed = ", ".join(repr(h.text) for h in headers)
    if not found:
        raise DataError(
            f"{table.path}: {key} names column {name!r}, which the file lacks (columns: {listed})"
        )
    raise DataError(
        f"{table.path}: {key} names column {name!r}, and {len(found)} columns have that name "
        f"({listed}); name one by its whole header"
    )


def match(quantity: Quantity, headers: list[Header], taken: set[int]) -> list[int]:
    """The columns that match a quantity best (strong before weak), not yet taken."""
    strengths = {i: quantity.strength(h) for i, h in enumerate(headers) if i not in taken}
    best = max(strengths.values(), default=0)
    return [i for i, s in strengths.items() if s == best and best > 0]


def unit_of(
    table: RawTable, header: Header, index: int, dim: str, given: str | None, key: str
) -> tuple[str | None, str]:
    """The unit of a column and where it came from (None, 'values' when it has none yet)."""
    if given is not None:
        return given, "data:"
    if header.unknown_unit is not None:
        raise DataError(
            f"{table.path}: column {header.text!r}: unit {header.unknown_unit!r} is not one "
            f"tmpopt knows (for a {dim}: {', '.join(symbols(dim))}); say it in the problem "
            f"file with data: {mapping_line(key, '<unit>')} or on the command line with "
            f"--unit {key.rsplit('.', 1)[-1]}=<unit>"
        )
    unit, where = header.unit, "header"
    if unit is None and table.units[index]:
        unit, where = parse_unit_cell(table.units[index]), "units row"
    if unit is not None and dimension(unit) != dim:
        raise DataError(
            f"{table.path}: column {header.text!r} is read as a {dim}, but its unit {unit} is "
            f"a {dimension(unit)}; map the columns with data: (see tmpopt check-data)"
        )
    return (unit, where) if unit is not None else (None, "values")


def numbers(table: RawTable, index: int, header: Header, allow_missing: bool) -> np.ndarray:
    """A column's cells as numbers (NaN for empty cells where allowed), or a DataError
    naming the line and the column."""
    out = np.empty(len(table.rows))
    for i, cell in enumerate(table.column(index)):
        if is_missing(cell):
            if allow_missing:
                out[i] = np.nan
                continue
            raise DataError(
                f"{table.path}, line {table.lines[i]}, column {header.text}: is empty; "
                "expected a finite number"
            )
        try:
            out[i] = to_float(cell, table.decimal_comma)
        except ValueError:
            raise DataError(
                f"{table.path}, line {table.lines[i]}, column {header.text}: is {cell!r}; "
                "expected a finite number"
            ) from None
        if not np.isfinite(out[i]):
            raise DataError(
                f"{table.path}, line {table.lines[i]}, column {header.text}: is {cell!r}; "
                "expected a finite number"
            )
    return out


def statistic(values: np.ndarray, plausible_key: str) -> float:
    """What the plausibility of a unit is judged on: the median step of a time axis,
    the range of a displacement, the largest magnitude of anything else."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return float("nan")
    if plausible_key.endswith("time_s"):
        steps = np.diff(finite)
        steps = steps[steps > 0]
        return float(np.median(steps)) if steps.size else float("nan")
    if plausible_key == "displacement_m":
        return float(np.ptp(finite))
    return float(np.max(np.abs(finite)))


def resolve_units(
    table: RawTable, headers: list[Header], indices: list[int], raws, dim: str,
    given: str | None, key: str, plausible_key: str, role: str, hint: str,
):  # fmt: skip
    """Each column's ``(unit, where)`` (:func:`unit_of`), the ones without a unit taken
    together in the one unit that makes their values plausible (:func:`infer_unit`); and
    the note of that inference, None when no unit had to be inferred."""
    found = [unit_of(table, headers[i], i, dim, given, key) for i in indices]
    unknown = [k for k, (unit, _) in enumerate(found) if unit is None]
    if not unknown:
        return found, None
    unit, note = infer_unit(
        table, headers, [indices[k] for k in unknown], [raws[k] for k in unknown],
        dim, plausible_key, role, hint,
    )  # fmt: skip
    return [(u or unit, where) for u, where in found], note


def infer_unit(
    table: RawTable, headers: list[Header], indices: list[int], raw: list[np.ndarray],
    dim: str, plausible_key: str, key: str, mapping_hint: str,
) -> tuple[str, str]:  # fmt: skip
    """The one unit that gives plausible values to columns without a unit, or a
    DataError saying which units remain and the ``data:`` line that decides."""
    value = statistic(np.concatenate(raw), plausible_key)
    low, high = PLAUSIBLE[plausible_key]
    fits = [u for u in CANDIDATES[dim] if low <= value * factor(u) <= high]
    names = " and ".join(repr(headers[i].text) for i in indices)
    what = {
        "time_s": "median time step",
        "displacement_m": "range",
    }.get(plausible_key.split(":")[-1], "largest value")
    if len(fits) == 1:
        return fits[0], (
            f"{names}: no unit in the header; only {fits[0]} gives a plausible {dim} "
            f"({what} {value:g} -> {value * factor(fits[0]):g} {SI[dim]})"
        )
    readings = ", ".join(f"{u} gives {value * factor(u):g} {SI[dim]}" for u in CANDIDATES[dim])
    if fits:
        listed = ", ".join(fits[:-1]) + f" and {fits[-1]}"
        verdict = f"{listed} {'both ' if len(fits) == 2 else 'all '}give plausible values"
    else:
        verdict = "no unit gives a plausible value"
    raise DataError(
        f"{table.path}: cannot tell the unit of column {names}: its header gives none, and "
        f"of its {what} {value:g}, {readings}; {verdict}. Columns found: "
        f"{', '.join(repr(h.text) for h in headers)}. Say the unit in the problem file, e.g.\n"
        f"  data:\n    {mapping_hint}\nor on the command line: --unit {key}=<unit>"
    )
