"""The listing of ``tmpopt calibrate-batch``: one ``tmpopt calibrate`` per row of a CSV.

A listing is a spreadsheet a person writes: a header row, then one row per calibration::

    problem,data,name,options
    bellow_a.yaml,a/jumps.csv,,
    bellow_a.yaml,a/lower.csv;a/upper.csv,a_video,--frame-rate 240
    bellow_b.yaml,b/tester.csv,b_tester,--candidates hysteresis --unit force=kN

``problem`` and ``data`` are required; ``data`` holds one file, or a tracker's two (one per
mass) separated by ``;``. ``name`` names the run and its output folder (default: the data
file's name without its extension, made unique); ``out`` is the run's output folder
(default ``OUT/<name>/``); ``options`` are ``tmpopt calibrate`` options as typed on the
command line. Every path, in the options too, is relative to the listing's folder (each run
runs there). Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import dataclasses
import os
import shlex
from dataclasses import dataclass
from pathlib import Path

from tmpopt.errors import ProblemError

#: The listing's columns: required, then optional.
REQUIRED = ("problem", "data")
OPTIONAL = ("name", "out", "options")


@dataclass(frozen=True)
class Run:
    """One row of a listing: a ``tmpopt calibrate`` command.

    Attributes
    ----------
    line : int
        The row's line in the listing file (1 is the header), for messages.
    name : str
        The run's name, unique in the listing.
    problem : Path
    data : tuple of Path
        One measurement file, or a tracker's two.
    out : Path
        The run's output folder.
    options : tuple of str
        Further ``tmpopt calibrate`` options.
    folder : Path
        The listing's folder, where the run runs (its options' paths are relative to it).
    """

    line: int
    name: str
    problem: Path
    data: tuple[Path, ...]
    out: Path
    options: tuple[str, ...]
    folder: Path

    def argv(self, workers: int) -> list[str]:
        """The run's ``tmpopt calibrate`` arguments, to run in :attr:`folder`, its
        candidates on ``workers`` processes unless its options say otherwise (argparse
        keeps the last)."""
        files = [shown(f, self.folder) for f in (self.problem, *self.data)]
        return ["calibrate", *files, "--out", shown(self.out, self.folder),
                "--workers", str(workers), *self.options]  # fmt: skip


def shown(path: Path, start: Path) -> str:
    """``path`` relative to the folder ``start`` where they share more than the root (the
    records a run writes then hold no machine's absolute paths), else absolute."""
    if os.path.commonpath([path, start]) == path.anchor:
        return str(path)
    return os.path.relpath(path, start)


def read_listing(path: str | Path, out: Path) -> list[Run]:
    """The runs of a listing file, every problem with them said at once.

    Parameters
    ----------
    path : str or Path
        The listing (CSV, see the module).
    out : Path
        The batch's output folder: a run without ``out`` writes to ``out/<name>/``.

    Raises
    ------
    ProblemError
        For a listing that cannot be read, a missing column, an unknown column, an empty
        cell where a file is needed, a file that does not exist, options that cannot be
        split or that give ``--out``, and names or output folders given twice.
    """
    import pandas as pd

    path = Path(path)
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, comment="#",
                            skipinitialspace=True)  # fmt: skip
    except (OSError, ValueError) as exc:  # pandas' parser errors are ValueErrors
        raise ProblemError(f"{path}: cannot read the listing: {exc}") from None
    frame.columns = [str(c).strip().lower() for c in frame.columns]
    missing = [c for c in REQUIRED if c not in frame.columns]
    unknown = [c for c in frame.columns if c not in REQUIRED + OPTIONAL]
    if missing or unknown:
        pairs = (("missing", missing), ("unknown", unknown))
        wrong = [f"{what} {', '.join(columns)}" for what, columns in pairs if columns]
        raise ProblemError(
            f"{path}: a listing has the columns {', '.join(REQUIRED)} and optionally "
            f"{', '.join(OPTIONAL)}; " + "; ".join(wrong)
        )
    if frame.empty:
        raise ProblemError(f"{path}: the listing has no runs")
    folder, out = path.resolve().parent, Path(out).resolve()
    problems: list[str] = []
    runs = [
        _run(folder, out, line, {c: str(row.get(c, "")).strip() for c in frame.columns},
             problems)
        for line, (_, row) in zip(_data_lines(path), frame.iterrows(), strict=False)
    ]  # fmt: skip
    runs = _unique_names(runs)
    for label, key in (("name", lambda r: r.name), ("output folder", lambda r: r.out)):
        seen: dict = {}
        for run in runs:
            if key(run) in seen:
                problems.append(
                    f"line {run.line}: the {label} {key(run)} is line {seen[key(run)]}'s too"
                )
            seen.setdefault(key(run), run.line)
    if problems:
        hint = " (the name column names a run)" if any("is line" in p for p in problems) else ""
        raise ProblemError(f"{path}: " + "; ".join(problems) + hint)
    return runs


def _data_lines(path: Path):
    """The file's line numbers of its data rows (after the header, without blank lines
    and comments), as pandas reads them."""
    lines = path.read_text(encoding="utf-8-sig").splitlines()
    numbered = [k for k, text in enumerate(lines, 1) if text.strip() and not
                text.lstrip().startswith("#")]  # fmt: skip
    return numbered[1:]


def _run(folder: Path, out: Path, line: int, row: dict, problems: list[str]) -> Run:
    """One row as a :class:`Run`; what is wrong with it goes to ``problems``."""

    def here(text: str) -> Path:
        return Path(text) if Path(text).is_absolute() else folder / text

    for column in REQUIRED:
        if not row[column]:
            problems.append(f"line {line}: no {column} given")
    problem = here(row["problem"])
    data = tuple(here(p.strip()) for p in row["data"].split(";") if p.strip())
    if len(data) > 2:
        problems.append(f"line {line}: one data file, or a tracker's two; got {len(data)}")
    for file in (problem, *data) if row["problem"] else data:
        if not file.is_file():
            problems.append(f"line {line}: no file {file}")
    try:
        options = tuple(shlex.split(row.get("options", "")))
    except ValueError as exc:
        problems.append(f"line {line}: options: {exc}")
        options = ()
    if any(o == "--out" or o.startswith("--out=") for o in options):
        problems.append(f"line {line}: give the output folder in the out column, not --out")
    name = row.get("name", "") or (data[0].stem if data else f"line{line}")
    target = here(row["out"]) if row.get("out") else out / name
    return Run(line, name, problem, data, target, options, folder)


def _unique_names(runs: list[Run]) -> list[Run]:
    """Default names made unique: a data file's name that recurs gets its folder's name
    before it (``a/jumps.csv`` and ``b/jumps.csv`` are ``a_jumps`` and ``b_jumps``)."""
    from collections import Counter

    counts = Counter(run.name for run in runs)
    renamed = []
    for run in runs:
        if (
            counts[run.name] > 1
            and run.data
            and run.name == run.data[0].stem
            and (run.out.name == run.name)
        ):
            name = f"{run.data[0].parent.name}_{run.name}"
            run = dataclasses.replace(run, name=name, out=run.out.parent / name)
        renamed.append(run)
    return renamed
