"""A tester's export read as tester cycles: time, compression and compressive force in SI.

Testers disagree on signs, and the fitters take one convention (the compression from
the resting height, and the force the bellow pushes back with, both positive). Where the
``data:`` section does not give a sign, it is detected and reported:

* **the force**: the largest loads of a compression test push back, so a column whose
  largest magnitudes are negative reads compression negative (a tension-positive load
  cell), and is negated;
* **the displacement**: the force rises with the compression, so a column that falls
  while the force rises reads against it. Readings at or below zero are an extension
  that reads compression negative (negated); readings away from zero are a crosshead
  position, whose first sample is taken as zero compression unless
  ``displacement_zero`` says otherwise.
"""

from __future__ import annotations

import numpy as np

from tmpopt.calibration.reading.assign import assign, read_columns
from tmpopt.calibration.reading.columns import Column
from tmpopt.calibration.reading.headers import Header
from tmpopt.calibration.reading.quantities import TESTER
from tmpopt.calibration.reading.table import RawTable
from tmpopt.model.units import factor

#: Readings whose largest is at most this share of their range above zero read an
#: extension that is negative in compression, not a position.
AT_ZERO_SHARE = 0.05


def read_tester(
    table: RawTable, headers: list[Header], section
) -> tuple[dict[str, np.ndarray], list[Column], list[str]]:
    """The SI columns ``time_s, displacement_m, force_N`` (and ``cycle``), the columns
    read and the notes of what was converted."""
    chosen = assign(table, headers, TESTER, section, "tester")
    columns, notes = read_columns(table, headers, TESTER, chosen, section.units, "tester", "tester")
    force = columns["force"].values
    x = columns["displacement"].values
    force_sign = section.force_sign
    if force_sign is None:
        force_sign = _force_sign(force)
        if force_sign < 0:
            notes.append(
                f"force: {columns['force'].header.text!r} reads compression negative (its "
                "largest loads are negative, a tension-positive load cell): negated"
            )
    force = force_sign * force
    sign = section.displacement_sign
    detected = sign is None
    if detected:
        sign = 1 if _rises_with(x, force) else -1
    zero_unit = columns["displacement"].unit
    if section.displacement_zero is not None:
        zero = section.displacement_zero * factor(zero_unit)
        moves = (
            "a crosshead position (it falls as the force rises)"
            if sign < 0
            else ("a position that rises with the compression")
        )
        how = (
            f"{moves}, with zero compression at its reading {section.displacement_zero:g} "
            f"{zero_unit} (data.tester.displacement_zero)"
        )
    elif sign < 0 and np.max(x) <= AT_ZERO_SHARE * max(np.ptp(x), 1e-300):
        zero, how = 0.0, "an extension that reads compression negative: negated"
    elif sign < 0:
        zero = float(x[0])
        how = (
            f"a crosshead position (it falls as the force rises): the compression is the first "
            f"sample's reading, {x[0] / factor(zero_unit):g} {zero_unit}, minus the reading "
            "(set data.tester.displacement_zero if the test did not start at the resting height)"
        )
    else:
        zero, how = 0.0, ""
    if sign < 0 or section.displacement_zero is not None:
        notes.append(f"displacement: {columns['displacement'].header.text!r} read as {how}")
    elif detected and np.min(x) > 0.2 * np.ptp(x):
        notes.append(
            f"displacement: {columns['displacement'].header.text!r} never reads near zero "
            f"(from {np.min(x) / factor(zero_unit):g} {zero_unit}); taken as the compression "
            "as it reads (set data.tester.displacement_zero if it is a position)"
        )
    frame = {
        "time_s": columns["time"].values,
        "displacement_m": sign * (x - zero),
        "force_N": force,
    }
    if "cycle" in columns:
        frame["cycle"] = columns["cycle"].values
    return frame, list(columns.values()), notes


def _force_sign(force: np.ndarray) -> int:
    """+1 where the largest tenth of the loads' magnitudes are mostly positive."""
    magnitude = np.abs(force)
    top = force[magnitude >= np.quantile(magnitude, 0.9)]
    return 1 if np.median(top) >= 0 else -1


def _rises_with(x: np.ndarray, force: np.ndarray) -> bool:
    """Whether the displacement grows with the (compressive) force: the sign of their
    correlation (True for a constant column, which no sign can help)."""
    if np.ptp(x) == 0 or np.ptp(force) == 0:
        return True
    return bool(np.corrcoef(x, force)[0, 1] >= 0)
