"""An export read as one of the three kinds of measurement, in SI, with a record of how.

:func:`read_export` is the boundary between a file as an instrument wrote it and the
fitters: it cuts the text (:mod:`.table`), recognises the kind from the headers, assigns
the columns and units (:mod:`.columns`), converts to SI and to the fitters' signs
(:mod:`.tester`, :mod:`.tracks`, :mod:`.summaries`), and says what it did, for
``tmpopt check-data`` and the calibration report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from tmpopt.calibration.reading.assign import assign
from tmpopt.calibration.reading.columns import Column, headers_of
from tmpopt.calibration.reading.headers import Header
from tmpopt.calibration.reading.quantities import SUMMARIES, TESTER
from tmpopt.calibration.reading.summaries import read_summaries
from tmpopt.calibration.reading.table import RawTable, read_table
from tmpopt.calibration.reading.tester import read_tester
from tmpopt.calibration.reading.tracks import is_height, read_tracks
from tmpopt.errors import DataError
from tmpopt.model.schema import DataSpec

#: The SI columns each kind requires, as :mod:`tmpopt.calibration.data` names them.
REQUIRED = {
    "tester_cycles": ("time_s", "displacement_m", "force_N"),
    "jump_trajectories": ("time_s", "y1_m", "y2_m"),
    "jump_summaries": ("airtime_s", "clearance_m"),
}
_SECTION = {"tester_cycles": "tester", "jump_trajectories": "trajectories",
            "jump_summaries": "summaries"}  # fmt: skip


@dataclass(frozen=True)
class Reading:
    """What an export held, in SI, and how it was read.

    Attributes
    ----------
    kind : str
        ``tester_cycles``, ``jump_trajectories`` or ``jump_summaries``.
    frame : pandas.DataFrame
        The SI columns of the kind (``time_s, displacement_m, force_N`` ...).
    lines : numpy.ndarray
        Each row's line in the (first) file, 1-based.
    sources : dict of str to str
        Each SI column's header as written in the file.
    columns : tuple of Column
        The columns read, with their units.
    notes : tuple of str
        What was converted or decided, one sentence each.
    layout : str
        The file's dialect: separator, decimal mark, metadata lines, units row.
    metadata : tuple of (str, str)
        The metadata lines above the header.
    """

    kind: str
    frame: pd.DataFrame
    lines: np.ndarray
    sources: dict[str, str]
    columns: tuple[Column, ...]
    notes: tuple[str, ...]
    layout: str
    metadata: tuple[tuple[str, str], ...] = field(default=())

    def describe(self, column: str) -> str:
        """How one SI column was read: its header, unit and scale (``check-data``)."""
        header = self.sources[column]
        for c in self.columns:
            if c.header.text == header:
                return c.describe()
        return repr(header)


def read_export(paths: str | Path | list, data: DataSpec | None = None) -> Reading:
    """Read one export (or a tracker's two, one per mass) as measurements in SI.

    Parameters
    ----------
    paths : path or list of paths
    data : DataSpec, optional
        The problem file's ``data:`` section (with the command line's options).

    Raises
    ------
    DataError
        Naming the file, and the column and line where there is one.
    """
    data = data or DataSpec()
    paths = [Path(p) for p in (paths if isinstance(paths, list | tuple) else [paths])]
    tables = [read_table(p) for p in paths]
    headers = [headers_of(t) for t in tables]
    kind = "jump_trajectories" if len(tables) > 1 else _kind(tables[0], headers[0], data)
    section = getattr(data, _SECTION[kind])
    if kind == "tester_cycles":
        values, columns, notes = read_tester(tables[0], headers[0], section)
        rows = np.arange(len(tables[0].rows))
    elif kind == "jump_summaries":
        values, columns, notes = read_summaries(tables[0], headers[0], section)
        rows = np.arange(len(tables[0].rows))
    else:
        values, columns, notes, rows = read_tracks(tables, headers, section)
    frame = pd.DataFrame(values)
    sources = {c: _source(columns, kind, c, len(tables)) for c in frame.columns}
    return Reading(
        kind=kind,
        frame=frame,
        lines=np.asarray(tables[0].lines, dtype=int)[rows] if rows.size else np.zeros(0, int),
        sources={k: v for k, v in sources.items() if v},
        columns=tuple(columns),
        notes=tuple(notes),
        layout="; ".join(_layout(t) for t in tables),
        metadata=tuple(m for t in tables for m in t.metadata),
    )


def _source(columns, kind, column: str, files: int) -> str:
    role = {
        "time_s": "time", "displacement_m": "displacement", "force_N": "force",
        "airtime_s": "airtime", "clearance_m": "clearance", "airtime_std_s": "airtime_std",
        "clearance_std_m": "clearance_std", "trials": "trials", "compression_m": "compression",
        "trial": "trial", "cycle": "cycle",
    }.get(column)  # fmt: skip
    if kind == "jump_trajectories" and column in ("y1_m", "y2_m"):
        heights = [c for c in columns if c.role == "height"]
        return heights[0 if column == "y1_m" else 1].header.text if len(heights) == 2 else ""
    found = [c for c in columns if c.role == role]
    return found[0].header.text if found else ""


def _layout(table: RawTable) -> str:
    parts = [
        f"{ {',': 'comma', ';': 'semicolon', chr(9): 'tab'}[table.separator] }-separated",
        "decimal commas" if table.decimal_comma else "decimal points",
    ]
    if table.metadata:
        parts.append(f"{len(table.metadata)} metadata line(s) before the header")
    if any(table.units):
        parts.append("a units row under the header")
    if any(table.groups):
        parts.append("a row of track names over the header")
    return f"{table.path.name}: " + ", ".join(parts)


def _named(section) -> list[str]:
    """The column names a ``data:`` entry gives."""
    return [
        v for k, v in section.model_dump().items()
        if isinstance(v, str) and k not in ("units",)
    ]  # fmt: skip


def _kind(table: RawTable, headers: list[Header], data: DataSpec) -> str:
    """The kind: the one whose ``data:`` entry names columns, else by the headers."""
    for kind, name in _SECTION.items():
        if _named(getattr(data, name)):
            return kind
    found = {
        "jump_summaries": _found(table, headers, SUMMARIES, data.summaries),
        "tester_cycles": _found(table, headers, TESTER, data.tester),
    }
    if {"airtime", "clearance"} <= found["jump_summaries"]:
        return "jump_summaries"
    if {"force", "displacement", "time"} <= found["tester_cycles"]:
        return "tester_cycles"
    heights = [h for h in headers if is_height(h)]
    if len(heights) >= 1 and not found["tester_cycles"] - {"time"}:
        return "jump_trajectories"
    scores = {
        "tester_cycles": len(found["tester_cycles"] & {"time", "displacement", "force"}) / 3,
        "jump_summaries": len(found["jump_summaries"] & {"airtime", "clearance"}) / 2,
        "jump_trajectories": (("time" in found["tester_cycles"]) + min(len(heights), 2)) / 3,
    }
    best = max(scores, key=scores.get)
    have = {
        "tester_cycles": {"time_s": "time", "displacement_m": "displacement", "force_N": "force"},
        "jump_summaries": {"airtime_s": "airtime", "clearance_m": "clearance"},
    }
    if best == "jump_trajectories":
        missing = ["time_s"] if "time" not in found["tester_cycles"] else []
        missing += ["y1_m", "y2_m"][len(heights) :]
    else:
        missing = [c for c, role in have[best].items() if role not in found[best]]
    raise DataError(
        f"{table.path}: not a measurement file tmpopt knows: closest is "
        f"{best.replace('_', ' ')}, which is missing column(s) {', '.join(missing)} (columns "
        f"found: {', '.join(h.text for h in headers) or 'none'}; a header such as "
        f"{_EXAMPLES[best]}, or a data: section that names the columns, see tmpopt check-data)"
    )


_EXAMPLES = {
    "tester_cycles": "'Time (s), Extension (mm), Load (N)'",
    "jump_trajectories": "'t (s), lower y (mm), upper y (mm)'",
    "jump_summaries": "'Air time (s), Clearance (mm)'",
}


def _found(table, headers, quantities, section) -> set[str]:
    """The roles of a kind that some column matches (ambiguity is decided later)."""
    try:
        return set(assign(table, headers, quantities, section, "x"))
    except DataError:
        return {q.role for q in quantities if any(q.strength(h) for h in headers)}
