"""Measured data: the three CSV kinds of Chapter 3, read and checked before anything is fitted.

The kind of a file is recognised from its columns. tmpopt's own layout, below, is SI with
a header row; a file as an instrument exports it (units in the headers, metadata lines,
semicolons and decimal commas, a tension-positive load cell, a crosshead position, a
tracker's column groups or one file per mass) is read by :mod:`tmpopt.calibration.reading`
into that layout, at this boundary, and ``tmpopt check-data`` says how:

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
column; nothing is ever fitted to it. Line numbers are the file's own, as a spreadsheet or
editor shows them (a header on the first line makes the first row line 2).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from tmpopt.calibration.reading.export import Reading, read_export
from tmpopt.errors import DataError
from tmpopt.model.schema import DataSpec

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
        The numeric columns in SI, and for tester cycles a ``phase`` column
        (``loading``/``unloading``/``hold``) and ``cycle`` (0 when not given); for
        trajectories ``trial`` (0 when not given).
    reading : Reading, optional
        How the file was read: its columns, units, signs and what was converted.
    """

    kind: str
    path: Path
    frame: pd.DataFrame
    reading: Reading | None = field(default=None, compare=False, repr=False)

    @functools.cached_property
    def compression_rate_m_s(self) -> np.ndarray:
        """du/dt at each sample of tester cycles [m/s] (:func:`compression_rates`)."""
        return compression_rates(self.frame)

    def summary_rows(self) -> list[tuple[str, str]]:
        """What ``tmpopt check-data`` prints: ``(name, value)`` lines."""
        frame = self.frame
        rows = []
        if self.reading is not None:
            rows.append(("layout", self.reading.layout))
            rows += [(f"metadata: {k}", v) for k, v in self.reading.metadata]
            rows += [(f"read {c}", self.reading.describe(c)) for c in self.reading.sources]
            rows += [("converted", note) for note in self.reading.notes]
        rows.append(("groups", ", ".join(f"{g:g}" for g in self.groups)))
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


def read_measurements(path, data: DataSpec | None = None) -> Measurements:
    """Read and check a measurement file of any of the three kinds, as an instrument
    exported it or in tmpopt's own layout.

    Parameters
    ----------
    path : str, Path or list of them
        The file; for a tracker that writes one file per mass, the two files.
    data : DataSpec, optional
        The problem file's ``data:`` section: which column is which quantity, in which
        unit and sign, where the headers cannot say (:mod:`tmpopt.calibration.reading`).

    Raises
    ------
    DataError
        Naming the line and column of the first problem found.
    """
    reading = read_export(path, data)
    path = Path(path[0] if isinstance(path, list | tuple) else path)
    frame = reading.frame
    if frame.empty:
        raise DataError(f"{path}: has a header but no rows")
    lines, sources = reading.lines, reading.sources

    def where(column: str, index) -> str:
        source = sources.get(column, column)
        name = column if source == column else f"{source} ({column})"
        return f"{path}, line {lines[index]}, column {name}"

    for column, limit in PLAUSIBLE_MAX_M.items():
        if column in frame and (np.abs(frame[column]) > limit).any():
            index = (np.abs(frame[column]) > limit).idxmax()
            value = frame[column].loc[index]
            raise DataError(
                f"{where(column, index)}: {value:g} m is implausible for a TMP jumper "
                f"(millimetres? the column is read in metres: {value / 1e3:g})"
            )
    for column in ("y1_m", "y2_m"):
        if column in frame and (frame[column] < -BELOW_GROUND_LIMIT_M).any():
            index = (frame[column] < -BELOW_GROUND_LIMIT_M).idxmax()
            raise DataError(
                f"{where(column, index)}: {frame[column].loc[index]:g} m is more than "
                f"{BELOW_GROUND_LIMIT_M * 100:g} cm below the ground, which tracking noise "
                "cannot explain (is the height's zero the platform?)"
            )
    for column in ("airtime_s", "clearance_m", "airtime_std_s", "clearance_std_m"):
        if column in frame and (frame[column] < 0).any():
            index = (frame[column] < 0).idxmax()
            raise DataError(
                f"{where(column, index)}: {frame[column].loc[index]:g} is negative; times, "
                "clearances and spreads cannot be"
            )
    if "compression_m" in frame and (frame.compression_m <= 0).any():
        index = (frame.compression_m <= 0).idxmax()
        raise DataError(
            f"{where('compression_m', index)}: {frame.compression_m.loc[index]:g} is not a "
            "compression (a positive length)"
        )
    if "trials" in frame and ((frame.trials < 1) | (frame.trials != np.round(frame.trials))).any():
        index = ((frame.trials < 1) | (frame.trials != np.round(frame.trials))).idxmax()
        raise DataError(
            f"{where('trials', index)}: {frame.trials.loc[index]:g} is not a count of jumps "
            "(a whole number >= 1)"
        )
    kind = reading.kind
    if kind == "jump_trajectories" and (frame.y2_m < frame.y1_m - BELOW_GROUND_LIMIT_M).any():
        index = (frame.y2_m < frame.y1_m - BELOW_GROUND_LIMIT_M).idxmax()
        raise DataError(
            f"{path}, line {lines[index]}, columns y1_m/y2_m: the upper mass is far below the "
            "lower one (y2_m < y1_m); are the columns swapped?"
        )
    group = {"tester_cycles": "cycle", "jump_trajectories": "trial"}.get(kind)
    if group is not None:
        if group not in frame:
            frame[group] = 0.0
        _check_time(frame, group, where)
    if kind == "tester_cycles":
        frame["phase"] = _phases(frame)
    return Measurements(kind, path, frame, reading)


def _check_time(frame: pd.DataFrame, group: str, where) -> None:
    for _, part in frame.groupby(group, sort=False):
        steps = np.diff(part["time_s"].to_numpy())
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0)) + 1
            index = part.index[i]
            raise DataError(
                f"{where('time_s', index)}: {part.time_s.iloc[i]:g} s does not "
                f"come after {part.time_s.iloc[i - 1]:g} s (time must increase within each "
                f"{group}; shuffled or duplicated rows?)"
            )


#: Differences of one sign on each side of a sign change that make it a reversal.
REVERSAL_RUN = 3


def compression_rates(frame: pd.DataFrame) -> np.ndarray:
    """The compression rate du/dt at each sample of tester cycles, cycle by cycle [m/s].

    A central difference within a loading or unloading run, one-sided at a cycle's ends
    (0 in a cycle of one sample). At a reversal sample, the one where the compression
    stops growing and starts to shrink (or the other way round), a central difference
    spans the turn and reads about half the speed: a crosshead that reverses between two
    samples moved at full speed up to the turn, so the sample takes the one-sided
    difference of its own side, the larger of the two in size, and so does its neighbour
    across the turn. A smooth turn over many samples leaves these one-sided differences
    close to the rate there.
    A reversal is a sign change of the difference between two runs of at least
    :data:`REVERSAL_RUN` differences of one sign each, so that jitter of the displacement
    in a hold or a slow crawl is not taken for turns.
    """
    rate = np.zeros(len(frame))
    for _, part in frame.groupby("cycle", sort=False):
        if len(part) > 1:
            u, t = part["displacement_m"].to_numpy(), part["time_s"].to_numpy()
            rate[frame.index.get_indexer(part.index)] = _rates_of_one_cycle(u, t)
    return rate


def _rates_of_one_cycle(u: np.ndarray, t: np.ndarray) -> np.ndarray:
    """:func:`compression_rates` of one cycle's samples (at least two)."""
    rate = np.gradient(u, t)
    if len(u) < 3:
        return rate
    slope = np.diff(u) / np.diff(t)  # slope[j] between samples j and j + 1
    backward, forward = slope[:-1], slope[1:]  # of samples 1 .. n - 2
    turns = np.flatnonzero(
        (backward * forward < 0) & _between_runs(np.sign(slope), REVERSAL_RUN)
    ) + 1  # fmt: skip
    for i in turns:
        # The turn lies in the interval with the smaller slope: the samples on either
        # side of it take the slope of their own side.
        if abs(slope[i - 1]) >= abs(slope[i]):  # between samples i and i + 1
            rate[i] = slope[i - 1]
            if i + 1 < len(u) - 1:
                rate[i + 1] = slope[i + 1]
        else:  # between samples i - 1 and i
            rate[i] = slope[i]
            if i - 1 > 0:
                rate[i - 1] = slope[i - 2]
    return rate


def _between_runs(signs: np.ndarray, length: int) -> np.ndarray:
    """For each point between two consecutive entries of ``signs``: whether the run of
    equal signs ending at the first and the run starting at the second are each at least
    ``length`` long (NaN, unequal to itself, is a run of its own)."""
    n = len(signs)
    starts = np.flatnonzero(np.r_[True, signs[1:] != signs[:-1]])
    runs = np.diff(np.r_[starts, n])
    run_of = np.repeat(np.arange(len(starts)), runs)
    position = np.arange(n) - starts[run_of]
    before, after = position + 1, runs[run_of] - position  # equal entries up to, from here
    return (before[:-1] >= length) & (after[1:] >= length)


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
