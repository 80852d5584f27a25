"""A video tracker's export read as jump trajectories: the lower and the upper mass's
heights against time, in SI.

Trackers (Tracker from Open Source Physics, Kinovea, DLTdv) write each tracked point as a
group of columns (``mass A: t, x, y``), either under a row of track names or with the
name in each header (``pt1_cam1_Y``), or one point per file. Heights are the vertical
coordinates (``y``, ``height``) from the tracker's own origin; a constant origin is
absorbed by the fit's marker offsets, and an origin above the platform is moved down to
the lower mass's resting level. The two tracks are taken as the lower and the upper mass
by their median heights (the upper mass is always the higher), unless their headers say
which (``y1``/``y2``, ``lower``/``upper``) or ``data: trajectories: {lower, upper}`` does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tmpopt.calibration.reading.columns import (
    Column,
    find_named,
    match,
    numbers,
    resolve_units,
)
from tmpopt.calibration.reading.headers import Header
from tmpopt.calibration.reading.quantities import TRAJECTORY_EXTRAS
from tmpopt.calibration.reading.table import RawTable
from tmpopt.errors import DataError
from tmpopt.model.units import factor

#: How far below the ground a lower marker's resting level may read before the
#: tracker's origin is taken to lie above the platform [m] (as the data check's limit).
ORIGIN_ABOVE_M = 0.03
_HEIGHT_WORDS = ("y", "height", "heights", "vertical")
_LOWER = ("lower", "bottom", "y1", "base")
_UPPER = ("upper", "top", "y2")


@dataclass(frozen=True)
class Track:
    """One tracked point: its heights [m] at its times [s], from one table."""

    column: Column
    time: Column
    table: RawTable

    @property
    def label(self) -> str:
        """Its header, with the file's name when the tracks come from two files."""
        return self.column.header.text


def is_height(header: Header) -> bool:
    """A vertical coordinate: a word y or height, or y1/y2; or a column named for the
    lower or upper mass that is not its x coordinate or its time."""
    words = header.words
    if any(w in _HEIGHT_WORDS or w in ("y1", "y2") for w in words):
        return True
    named = any(w in _LOWER or w in _UPPER for w in words)
    return named and not any(w in ("x", "t", "time", "frame") for w in words)


def read_tracks(tables: list[RawTable], headers: list[list[Header]], section):
    """The SI columns ``time_s, y1_m, y2_m`` (and ``trial``), the columns read, the notes,
    and the row of each sample in the first table."""
    notes: list[str] = []
    if len(tables) == 1:
        lower, upper, extras = _two_tracks(tables[0], headers[0], section, notes)
        rows = np.arange(len(tables[0].rows))
        frame = {"time_s": lower.time.values, "y1_m": lower.column.values,
                 "y2_m": upper.column.values}  # fmt: skip
        if "trial" in extras:
            frame["trial"] = extras["trial"].values
    elif len(tables) == 2:
        a = _one_track(tables[0], headers[0], section, notes)
        b = _one_track(tables[1], headers[1], section, notes)
        time, ya, yb, rows = _merge(a, b, notes)
        if np.median(ya) <= np.median(yb):
            lower, upper, y1, y2 = a, b, ya, yb
        else:
            lower, upper, y1, y2 = b, a, yb, ya
        frame = {"time_s": time, "y1_m": y1, "y2_m": y2}
        extras = {}
        notes.append(
            f"lower mass: {lower.label!r} of {lower.table.path.name}, upper mass: "
            f"{upper.label!r} of {upper.table.path.name} (by their median heights)"
        )
    else:
        raise DataError(
            f"a jump video is one tracker file, or one file per mass (two); got {len(tables)} files"
        )
    strict = _canonical_file(headers)
    frame, rows = _drop_untracked(frame, rows, notes, tables[0] if strict else None)
    if section.height_sign == -1:
        notes.append("heights negated (data.trajectories.height_sign: -1, the axis points down)")
    if not strict:
        if section.height_sign is None:
            _check_axis_up(frame, tables[0])
        _origin(frame, notes)
    columns = [lower.column, lower.time, upper.column, *extras.values()]
    return frame, columns, notes, rows


def _extras(table: RawTable, headers: list[Header], section) -> dict[str, int]:
    chosen: dict[str, int] = {}
    for q in TRAJECTORY_EXTRAS:
        named = getattr(section, q.role, None)
        if named is not None:
            chosen[q.role] = find_named(table, headers, named, f"data.trajectories.{q.role}")
    taken = set(chosen.values())
    if "time" not in chosen:
        times = [i for i, h in enumerate(headers) if i not in taken and _is_time(h)]
        if times:
            chosen["time"] = times[0]
            taken.update(times)
            others = times[1:]
            if others:
                chosen["_other_times"] = others  # type: ignore[assignment]
    for q in TRAJECTORY_EXTRAS[1:]:
        if q.role not in chosen:
            found = match(q, headers, taken)
            if len(found) == 1:
                chosen[q.role] = found[0]
                taken.add(found[0])
    return chosen


def _is_time(header: Header) -> bool:
    return bool(header.words) and (
        header.words[-1] in ("t", "time") or TRAJECTORY_EXTRAS[0].strength(header) == 2
    )


def _time(table: RawTable, headers: list[Header], chosen, section, notes) -> Column:
    if "time" not in chosen:
        if "frame" in chosen and section.frame_rate_hz is not None:
            index = chosen["frame"]
            frames = numbers(table, index, headers[index], allow_missing=False)
            notes.append(
                f"time: frame numbers of {headers[index].text!r} at "
                f"{section.frame_rate_hz:g} frames/s (data.trajectories.frame_rate_hz)"
            )
            return Column("time", headers[index], index, "s", "data:",
                          frames / section.frame_rate_hz)  # fmt: skip
        what = "frame numbers but no time" if "frame" in chosen else "no time column (time_s)"
        raise DataError(
            f"{table.path}: a tracker export with {what} (columns: "
            f"{', '.join(repr(h.text) for h in headers)}); name it with "
            'data: trajectories: {time: "..."}'
            + (
                " or give data.trajectories.frame_rate_hz (--frame-rate HZ)"
                if "frame" in chosen
                else ""
            )
        )
    index = chosen["time"]
    header = headers[index]
    raw = numbers(table, index, header, allow_missing=True)
    hint = f'trajectories: {{time: "{header.text}", units: {{time: <unit>}}}}'
    [(unit, where)], note = resolve_units(
        table, headers, [index], [raw], "time", section.units.time,
        "data.trajectories.units.time", "trajectory:time_s", "time", hint,
    )  # fmt: skip
    if note:
        notes.append(note)
    for other in chosen.get("_other_times", []):
        values = numbers(table, other, headers[other], allow_missing=True)
        both = np.isfinite(values) & np.isfinite(raw)
        if not np.allclose(values[both], raw[both], rtol=1e-9, atol=0):
            raise DataError(
                f"{table.path}: the time columns {header.text!r} and {headers[other].text!r} "
                'differ; name the one to use with data: trajectories: {time: "..."}'
            )
    return Column("time", header, index, unit, where, raw * factor(unit))


def _heights(table: RawTable, headers: list[Header], chosen, section) -> list[int]:
    named = [
        find_named(table, headers, getattr(section, role), f"data.trajectories.{role}")
        for role in ("lower", "upper")
        if getattr(section, role) is not None
    ]
    if named:
        return named
    taken = {v for k, v in chosen.items() if not k.startswith("_")}
    taken.update(chosen.get("_other_times", []))
    return [i for i, h in enumerate(headers) if i not in taken and is_height(h)]


def _height_columns(table, headers, indices, section) -> tuple[list[Column], str | None]:
    """The height columns in SI and upwards (``height_sign``), and the note of a unit
    taken from their values (None when their headers or ``data:`` give it)."""
    raws = [numbers(table, i, headers[i], allow_missing=True) for i in indices]
    found, note = resolve_units(
        table, headers, indices, raws, "length", section.units.height,
        "data.trajectories.units.height", "height_m", "height",
        "trajectories: {units: {height: <unit>}}",
    )  # fmt: skip
    sign = section.height_sign or 1
    return [
        Column("height", headers[i], i, unit, where, sign * raw * factor(unit))
        for i, raw, (unit, where) in zip(indices, raws, found, strict=True)
    ], note


def _two_tracks(table: RawTable, headers: list[Header], section, notes):
    chosen = _extras(table, headers, section)
    time = _time(table, headers, chosen, section, notes)
    indices = _heights(table, headers, chosen, section)
    if len(indices) != 2:
        listed = ", ".join(repr(h.text) for h in headers)
        found = ", ".join(repr(headers[i].text) for i in indices) or "none"
        raise DataError(
            f"{table.path}: a jump video needs the heights of two tracked points, the lower "
            f"and the upper mass (tmpopt's own layout: y1_m, y2_m); height columns found: "
            f"{found} (columns: {listed}). Name "
            'them with data: trajectories: {lower: "...", upper: "..."}, or give one file '
            "per mass"
        )
    columns, note = _height_columns(table, headers, indices, section)
    if note:
        notes.append(note)
    a, b = (Track(c, time, table) for c in columns)
    if section.lower is not None or section.upper is not None:
        lower, upper = (a, b) if section.lower is not None else (b, a)
        how = "as data.trajectories names them"
    elif _role(a) or _role(b):
        lower, upper = (a, b) if _role(a) == "lower" or _role(b) == "upper" else (b, a)
        how = "as their headers say"
    else:
        lower, upper = (
            (a, b) if np.nanmedian(a.column.values) <= np.nanmedian(b.column.values) else (b, a)
        )
        how = "by their median heights"
    if not _canonical(headers, indices):
        notes.append(f"lower mass: {lower.label!r}, upper mass: {upper.label!r} ({how})")
    extras = {}
    if "trial" in chosen:
        i = chosen["trial"]
        extras["trial"] = Column("trial", headers[i], i, None, "",
                                 numbers(table, i, headers[i], allow_missing=False))  # fmt: skip
    return lower, upper, extras


def _canonical(headers, indices) -> bool:
    return [headers[i].name for i in indices] == ["y1", "y2"]


def _canonical_file(headers: list[list[Header]]) -> bool:
    """Whether the file is in tmpopt's own layout (y1_m, y2_m): heights from the platform."""
    names = [h.name for h in headers[0]]
    return len(headers) == 1 and "y1" in names and "y2" in names


def _role(track: Track) -> str | None:
    words = track.column.header.words
    if any(w in _LOWER for w in words):
        return "lower"
    if any(w in _UPPER for w in words):
        return "upper"
    return None


def _one_track(table: RawTable, headers: list[Header], section, notes) -> Track:
    chosen = _extras(table, headers, section)
    time = _time(table, headers, chosen, section, notes)
    indices = _heights(table, headers, chosen, section)
    if len(indices) != 1:
        raise DataError(
            f"{table.path}: one file per mass holds one tracked point's heights; height "
            f"columns found: {', '.join(repr(headers[i].text) for i in indices) or 'none'}"
        )
    columns, note = _height_columns(table, headers, indices, section)
    if note:
        notes.append(note)
    return Track(columns[0], time, table)


def _merge(a: Track, b: Track, notes: list[str]):
    """The frames both files tracked, matched by their times (to a thousandth of a frame)."""
    ta, tb = a.time.values, b.time.values
    step = np.nanmedian(np.diff(ta))
    order = np.argsort(tb)
    pos = np.clip(np.searchsorted(tb[order], ta), 1, max(tb.size - 1, 1))
    left, right = order[pos - 1], order[np.minimum(pos, tb.size - 1)]
    nearest = np.where(np.abs(tb[left] - ta) <= np.abs(tb[right] - ta), left, right)
    matched = np.abs(tb[nearest] - ta) <= 1e-3 * step
    dropped = int(ta.size - matched.sum() + tb.size - matched.sum())
    if not matched.any():
        raise DataError(f"{a.table.path} and {b.table.path}: the two tracks share no frame time")
    if dropped:
        notes.append(f"{dropped} frames tracked in only one of the two files were dropped")
    rows = np.flatnonzero(matched)
    return ta[rows], a.column.values[rows], b.column.values[nearest[rows]], rows


def _drop_untracked(frame: dict, rows: np.ndarray, notes: list[str], strict: RawTable | None):
    """Frames where a point was not tracked are dropped, and said so; in tmpopt's own
    layout (``strict``, its table) an empty cell is an error naming its line."""
    keep = np.ones(rows.size, dtype=bool)
    for column in ("time_s", "y1_m", "y2_m"):
        bad = ~np.isfinite(frame[column])
        if strict is not None and bad.any():
            i = int(np.argmax(bad))
            raise DataError(
                f"{strict.path}, line {strict.lines[rows[i]]}, column {column}: is empty; "
                "expected a finite number"
            )
        keep &= ~bad
    if not keep.any():
        raise DataError("no frame has both points tracked")
    if not keep.all():
        notes.append(f"{int((~keep).sum())} frames with an untracked point were dropped")
        frame = {k: v[keep] for k, v in frame.items()}
        rows = rows[keep]
    return frame, rows


def _check_axis_up(frame: dict, table: RawTable) -> None:
    """Refuse a record whose two tracks both fall from their first frames' level: a
    jump rises from rest, so the tracker's vertical axis points down (image rows). Read
    as it is, the lower mass would be taken for the upper one."""
    rise = [float(np.mean(frame[c] - np.median(frame[c][:3]))) for c in ("y1_m", "y2_m")]
    if max(rise) < 0:
        raise DataError(
            f"{table.path}: both tracked points fall from where they start, by "
            f"{-rise[0] * 1e3:.1f} and {-rise[1] * 1e3:.1f} mm on average: the tracker's vertical "
            "axis seems to point down (image rows). Say which way it points in the problem "
            "file with data: trajectories: {height_sign: -1} (or 1), or --sign height=-1"
        )


def _origin(frame: dict, notes: list[str]) -> None:
    """Move an origin above the platform down to the lower mass's resting level."""
    rest = float(np.percentile(frame["y1_m"], 5))
    if rest < -ORIGIN_ABOVE_M:
        frame["y1_m"] = frame["y1_m"] - rest
        frame["y2_m"] = frame["y2_m"] - rest
        notes.append(
            f"heights: the tracker's origin lies {-rest * 1e3:.1f} mm above the lower mass's "
            "resting level; heights are taken from that level (the marker offsets absorb the "
            "rest)"
        )
