"""Measured data: the three CSV kinds of Chapter 3, read and checked before anything is fitted.

The kind of a file is recognised from its columns (SI units, a header row):

* **tester cycles** (a compression tester's log, Section 3.1): ``time_s,
  displacement_m, force_N``, optional ``cycle``. Displacement is the compression from
  the resting height (positive = compressed), force the compressive load (positive =
  the bellow pushes back). Loading and unloading are told apart from the time series.
* **jump trajectories** (video tracking, Section 3.3): ``time_s, y1_m, y2_m``, optional
  ``trial``; the time on the camera's clock (frames at rest before the release are
  welcome, and frames may drop); y1, y2 are the heights of markers on the lower and upper
  masses above the platform (a marker's constant offset from its mass is estimated).
* **jump summaries** (Table 3.7): ``airtime_s, clearance_m``, optional ``trial``,
  ``airtime_std_s``, ``clearance_std_m`` (the spread of single jumps), ``trials`` (how
  many jumps a row averages; its uncertainty is then std / sqrt(trials)) and
  ``compression_m`` (the release compression of the row's jumps; default the problem's).

Measurements scatter across physical limits, and that is not an error: tracking noise puts
a resting mass a fraction of a millimetre below the ground, an untared load cell reads a
force at zero compression. Only what noise cannot explain is refused: a height more than
:data:`BELOW_GROUND_LIMIT_M` below the ground, an upper marker that far below the lower one.
Bad data (a missing column, NaN, text in a numeric column, time that does not increase,
values that are obviously millimetres) raises :class:`DataError` naming the line and the
column; nothing is ever fitted to it. Line numbers count the header as line 1, as a
spreadsheet or editor shows them.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from tmpopt.errors import DataError

KINDS = {
    "tester_cycles": (("time_s", "displacement_m", "force_N"), ("cycle",)),
    "jump_trajectories": (("time_s", "y1_m", "y2_m"), ("trial",)),
    "jump_summaries": (
        ("airtime_s", "clearance_m"),
        ("trial", "airtime_std_s", "clearance_std_m", "trials", "compression_m"),
    ),
}
#: How far below the ground a tracked height may read before it cannot be noise [m]:
#: centimetres, against a tracking noise of a millimetre.
BELOW_GROUND_LIMIT_M = 0.03
#: Largest plausible value of each length column [m]: a TMP bellow is well under a metre
#: tall, and a jump of it well under 5 m. Larger values are taken for millimetres.
PLAUSIBLE_MAX_M = {
    "displacement_m": 1.0,
    "y1_m": 5.0,
    "y2_m": 5.0,
    "clearance_m": 5.0,
    "clearance_std_m": 5.0,
    "compression_m": 1.0,
}


@dataclass(frozen=True)
class Measurements:
    """A checked measurement file.

    Attributes
    ----------
    kind : str
        ``tester_cycles``, ``jump_trajectories`` or ``jump_summaries``.
    path : Path
    frame : pandas.DataFrame
        The numeric columns, and for tester cycles a ``phase`` column
        (``loading``/``unloading``/``hold``) and ``cycle`` (0 when not given); for
        trajectories ``trial`` (0 when not given).
    """

    kind: str
    path: Path
    frame: pd.DataFrame

    @functools.cached_property
    def compression_rate_m_s(self) -> np.ndarray:
        """du/dt at each sample of tester cycles [m/s] (:func:`compression_rates`)."""
        return compression_rates(self.frame)

    def summary_rows(self) -> list[tuple[str, str]]:
        """What ``tmpopt check-data`` prints: ``(name, value)`` lines."""
        frame = self.frame
        rows = [("groups", ", ".join(f"{g:g}" for g in self.groups))]
        if "time_s" in frame:
            rows.append(("time", f"{frame.time_s.min():g} to {frame.time_s.max():g} s"))
        for column in ("y1_m", "y2_m"):
            if column in frame and (frame[column] < 0).any():
                low = frame[column][frame[column] < 0]
                rows.append(
                    (
                        f"{column} below ground",
                        f"{low.size} of {len(frame)} samples, down to {low.min() * 1e3:.2f} mm "
                        "(within tracking noise: accepted)",
                    )
                )
        if self.kind == "jump_trajectories":
            steps = np.concatenate(
                [np.diff(part.time_s.to_numpy()) for _, part in frame.groupby("trial")]
            )
            if steps.size:
                nominal = float(np.median(steps))
                dropped = int(np.sum(np.round(steps / nominal) - 1))
                rows.append(("frame rate", f"{1 / nominal:.4g} frames/s, {dropped} dropped"))
        if self.kind == "tester_cycles":
            counts = frame.phase.value_counts()
            rows.append(
                (
                    "samples",
                    ", ".join(f"{counts.get(k, 0)} {k}" for k in ("loading", "unloading", "hold")),
                )
            )
            rows.append(("max compression", f"{frame.displacement_m.max() * 1e3:.2f} mm"))
        return rows

    @property
    def groups(self) -> list:
        """The cycles (tester) or trials (trajectories, summaries) present."""
        column = "cycle" if self.kind == "tester_cycles" else "trial"
        if column not in self.frame:
            return [0]
        return sorted(self.frame[column].unique().tolist())


def recognise(columns, path) -> str:
    """The kind of a file from its header, or a DataError saying what is missing."""
    present = set(columns)
    for kind, (required, _) in KINDS.items():
        if set(required) <= present:
            return kind
    best = min(KINDS, key=lambda k: len(set(KINDS[k][0]) - present))
    missing = [c for c in KINDS[best][0] if c not in present]
    raise DataError(
        f"{path}: not a measurement file tmpopt knows: closest is {best.replace('_', ' ')}, "
        f"which is missing column(s) {', '.join(missing)} (columns found: "
        f"{', '.join(map(str, columns)) or 'none'})"
    )


def _line(index) -> int:
    return int(index) + 2  # the header is line 1


def _numeric(frame: pd.DataFrame, column: str, path) -> np.ndarray:
    values = pd.to_numeric(frame[column], errors="coerce")
    bad = values.isna() | ~np.isfinite(values.astype(float))
    if bad.any():
        index = bad.idxmax()
        raw = frame[column].loc[index]
        what = "is empty" if pd.isna(raw) or str(raw).strip() == "" else f"is {raw!r}"
        raise DataError(
            f"{path}, line {_line(index)}, column {column}: {what}; expected a finite number"
        )
    return values.to_numpy(dtype=float)


def read_measurements(path: str | Path) -> Measurements:
    """Read and check a measurement CSV of any of the three kinds.

    Raises
    ------
    DataError
        Naming the line and column of the first problem found.
    """
    path = Path(path)
    try:
        raw = pd.read_csv(path, dtype=str, skipinitialspace=True)
    except FileNotFoundError:
        raise DataError(f"{path}: no such data file") from None
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"{path}: cannot read it as CSV: {str(exc).strip()}") from None
    raw.columns = [str(c).strip() for c in raw.columns]
    kind = recognise(list(raw.columns), path)
    required, optional = KINDS[kind]
    if raw.empty:
        raise DataError(f"{path}: has a header but no rows")
    frame = pd.DataFrame(index=raw.index)
    for column in (*required, *(c for c in optional if c in raw.columns)):
        frame[column] = _numeric(raw, column, path)
    for column, limit in PLAUSIBLE_MAX_M.items():
        if column in frame and (np.abs(frame[column]) > limit).any():
            index = (np.abs(frame[column]) > limit).idxmax()
            value = frame[column].loc[index]
            raise DataError(
                f"{path}, line {_line(index)}, column {column}: {value:g} m is implausible "
                f"for a TMP jumper (millimetres? the column is in metres: {value / 1e3:g})"
            )
    for column in ("y1_m", "y2_m"):
        if column in frame and (frame[column] < -BELOW_GROUND_LIMIT_M).any():
            index = (frame[column] < -BELOW_GROUND_LIMIT_M).idxmax()
            raise DataError(
                f"{path}, line {_line(index)}, column {column}: {frame[column].loc[index]:g} m "
                f"is more than {BELOW_GROUND_LIMIT_M * 100:g} cm below the ground, which "
                "tracking noise cannot explain (is the height's zero the platform?)"
            )
    for column in ("airtime_s", "clearance_m", "airtime_std_s", "clearance_std_m"):
        if column in frame and (frame[column] < 0).any():
            index = (frame[column] < 0).idxmax()
            raise DataError(
                f"{path}, line {_line(index)}, column {column}: {frame[column].loc[index]:g} is "
                "negative; times, clearances and spreads cannot be"
            )
    if "compression_m" in frame and (frame.compression_m <= 0).any():
        index = (frame.compression_m <= 0).idxmax()
        raise DataError(
            f"{path}, line {_line(index)}, column compression_m: "
            f"{frame.compression_m.loc[index]:g} is not a compression (a positive length)"
        )
    if "trials" in frame and ((frame.trials < 1) | (frame.trials != np.round(frame.trials))).any():
        index = ((frame.trials < 1) | (frame.trials != np.round(frame.trials))).idxmax()
        raise DataError(
            f"{path}, line {_line(index)}, column trials: {frame.trials.loc[index]:g} is not a "
            "count of jumps (a whole number >= 1)"
        )
    if kind == "jump_trajectories" and (frame.y2_m < frame.y1_m - BELOW_GROUND_LIMIT_M).any():
        index = (frame.y2_m < frame.y1_m - BELOW_GROUND_LIMIT_M).idxmax()
        raise DataError(
            f"{path}, line {_line(index)}, columns y1_m/y2_m: the upper mass is far below the "
            "lower one (y2_m < y1_m); are the columns swapped?"
        )
    group = {"tester_cycles": "cycle", "jump_trajectories": "trial"}.get(kind)
    if group is not None:
        if group not in frame:
            frame[group] = 0.0
        _check_time(frame, group, path)
    if kind == "tester_cycles":
        frame["phase"] = _phases(frame)
    return Measurements(kind, path, frame)


def _check_time(frame: pd.DataFrame, group: str, path) -> None:
    for _, part in frame.groupby(group, sort=False):
        steps = np.diff(part["time_s"].to_numpy())
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0)) + 1
            index = part.index[i]
            raise DataError(
                f"{path}, line {_line(index)}, column time_s: {part.time_s.iloc[i]:g} s does not "
                f"come after {part.time_s.iloc[i - 1]:g} s (time must increase within each "
                f"{group}; shuffled or duplicated rows?)"
            )


def compression_rates(frame: pd.DataFrame) -> np.ndarray:
    """The compression rate du/dt at each sample of tester cycles, cycle by cycle [m/s].

    A central difference, one-sided at a cycle's ends, so that each sample gets a rate
    (0 in a cycle of one sample).
    """
    rate = np.zeros(len(frame))
    for _, part in frame.groupby("cycle", sort=False):
        if len(part) > 1:
            rate[frame.index.get_indexer(part.index)] = np.gradient(
                part["displacement_m"].to_numpy(), part["time_s"].to_numpy()
            )
    return rate


def _phases(frame: pd.DataFrame) -> np.ndarray:
    """Loading where the compression grows, unloading where it shrinks, else hold."""
    rate = compression_rates(frame)
    phases = np.empty(len(frame), dtype=object)
    for _, part in frame.groupby("cycle", sort=False):
        rows = frame.index.get_indexer(part.index)
        # "Hold" below a millionth of the cycle's mean rate.
        scale = max(float(np.ptp(part["displacement_m"])), 1e-12) / max(
            float(np.ptp(part["time_s"])), 1e-12
        )
        phases[rows] = np.where(
            rate[rows] > 1e-6 * scale,
            "loading",
            np.where(rate[rows] < -1e-6 * scale, "unloading", "hold"),
        )
    return phases
