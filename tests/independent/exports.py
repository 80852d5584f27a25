"""Measurement files written as instruments export them, from the bench's SI tables:
nothing here calls tmpopt, and nothing here knows how tmpopt reads them.

Each writer takes a table of :mod:`tests.independent.bench` (SI columns) and writes the
same measurement in one instrument's dialect, with every value at full precision
(``repr``), so that a reader that converts right gets the SI values back to rounding.

* :func:`bluehill`: an Instron-like export: a block of metadata lines, quoted headers, a
  units row under them, load in kN.
* :func:`testxpert`: a ZwickRoell-like export: semicolons, decimal commas, units in
  brackets, metadata lines with semicolons.
* :func:`tension_positive`: a load cell that reads compression negative, and an extension
  that reads it negative too.
* :func:`crosshead`: the crosshead's position instead of the compression (it falls as the
  bellow is compressed), time in ms.
* :func:`tracker_groups`: a Tracker-like export: a row of track names over ``t, x, y``
  column groups, time in ms, positions in cm, the upper mass's track first.
* :func:`tracker_per_mass`: one Kinovea-like file per mass (semicolons, decimal commas,
  mm).
* :func:`tracker_image_rows`: a DLTdv-like export with frame numbers instead of time
  and heights counted down from the image's top edge.
* :func:`summary_sheet`: a spreadsheet of jump summaries in mm with ``Std`` columns.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

LBF_N = 4.4482216152605


def _fmt(value: float, comma: bool = False) -> str:
    text = repr(float(value))
    return text.replace(".", ",") if comma else text


def _write(path, lines: list[str]) -> None:
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write("\r\n".join(lines) + "\r\n")  # instruments on Windows end lines so


def _rows(table: pd.DataFrame):
    """Time, compression, force and the cycle (counted from 1, as testers count)."""
    cycles = table["cycle"] + 1 if "cycle" in table else np.ones(len(table), dtype=int)
    return zip(table.time_s, table.displacement_m, table.force_N, cycles, strict=True)


def bluehill(table: pd.DataFrame, path) -> None:
    """Metadata block, quoted header, units row, kN."""
    lines = [
        '"Results Table 1"',
        '"Specimen label","TMP bellow 3"',
        '"Test date","12/03/2026"',
        '"Method","TMP compression cycles.im_tens"',
        "",
        '"Time","Extension","Load","Cycle Count"',
        '"(s)","(mm)","(kN)",""',
    ]
    for t, u, f, k in _rows(table):
        lines.append(f'"{_fmt(t)}","{_fmt(u * 1e3)}","{_fmt(f / 1e3)}","{k}"')
    _write(path, lines)


def testxpert(table: pd.DataFrame, path) -> None:
    """Semicolons, decimal commas, units in square brackets."""
    lines = [
        "Prüfprogramm;Druckversuch TMP",
        "Probe;7",
        "Vorkraft;0,05;N",
        "Cycle;Test time [s];Standard travel [mm];Standard force [N]",
    ]
    for t, u, f, k in _rows(table):
        lines.append(";".join((str(k), _fmt(t, True), _fmt(u * 1e3, True), _fmt(f, True))))
    _write(path, lines)


def tension_positive(table: pd.DataFrame, path) -> None:
    """Compression reads negative in both the extension and the load."""
    lines = ["Time (s),Extension (mm),Load (N),Cycle"]
    for t, u, f, k in _rows(table):
        lines.append(",".join((_fmt(t), _fmt(-u * 1e3), _fmt(-f), str(k))))
    _write(path, lines)


def crosshead(table: pd.DataFrame, path, top_mm: float = 212.5) -> None:
    """The crosshead's height over the platen [mm] and time [ms], force in lbf."""
    lines = ["Cycle no\tTime (ms)\tCrosshead position (mm)\tForce (lbf)"]
    for t, u, f, k in _rows(table):
        lines.append("\t".join((str(k), _fmt(t * 1e3), _fmt(top_mm - u * 1e3), _fmt(f / LBF_N))))
    _write(path, lines)


def tracker_groups(table: pd.DataFrame, path, seed: int = 0) -> None:
    """Two column groups under a row of track names, upper mass first, ms and cm; x
    wanders a little, as a hand-placed axis does."""
    rng = np.random.default_rng(seed)
    x_a = 3.1 + 0.02 * rng.standard_normal(len(table))
    x_b = 3.3 + 0.02 * rng.standard_normal(len(table))
    lines = ["mass B,,,mass A,,", "t (ms),x (cm),y (cm),t (ms),x (cm),y (cm)"]
    for i, (t, y1, y2) in enumerate(zip(table.time_s, table.y1_m, table.y2_m, strict=True)):
        lines.append(",".join(_fmt(v) for v in (t * 1e3, x_b[i], y2 * 1e2, t * 1e3, x_a[i],
                                                 y1 * 1e2)))  # fmt: skip
    _write(path, lines)


def tracker_per_mass(table: pd.DataFrame, lower_path, upper_path) -> None:
    """One file per mass: time in s, height in mm, semicolons and decimal commas; the
    upper file misses two frames the lower one has."""
    for path, column, skip in ((lower_path, "y1_m", ()), (upper_path, "y2_m", (5, 9))):
        lines = ["Time (s);X (mm);Y (mm)"]
        for i, (t, y) in enumerate(zip(table.time_s, table[column], strict=True)):
            if i not in skip:
                lines.append(";".join((_fmt(t, True), _fmt(31.0, True), _fmt(y * 1e3, True))))
        _write(path, lines)


def summary_sheet(table: pd.DataFrame, path) -> None:
    """Compression, air-time, its spread, clearance, its spread, the count: mm and s."""
    lines = ["Release compression (mm),Air time (s),Std (s),Clearance (mm),Std (mm),n"]
    for _, row in table.iterrows():
        lines.append(",".join((
            _fmt(row.compression_m * 1e3), _fmt(row.airtime_s), _fmt(row.airtime_std_s),
            _fmt(row.clearance_m * 1e3), _fmt(row.clearance_std_m * 1e3), str(int(row.trials)),
        )))  # fmt: skip
    _write(path, lines)


def tracker_image_rows(table: pd.DataFrame, path, top_cm: float = 48.0) -> None:
    """A DLTdv-like export in image coordinates: a frame number and each point's x and
    y, y counted down from the frame's top edge (``top_cm`` above the platform), in cm."""
    step = float(np.median(np.diff(table.time_s)))
    frames = np.rint((table.time_s - table.time_s.iloc[0]) / step).astype(int)
    lines = ["frame,pt1_cam1_X,pt1_cam1_Y,pt2_cam1_X,pt2_cam1_Y"]
    for k, y1, y2 in zip(frames, table.y1_m, table.y2_m, strict=True):
        cells = (str(k), "12.0", _fmt(top_cm - y1 * 1e2), "12.5", _fmt(top_cm - y2 * 1e2))
        lines.append(",".join(cells))
    _write(path, lines)
