"""What every command shares: loading the problem, output folders, printing, progress."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path


def load_problem(args):
    """The problem file of ``args.problem`` with the ``--set`` overrides applied."""
    from tmpopt.model.problem import load_problem as load
    from tmpopt.model.problem import parse_assignment

    overrides = dict(parse_assignment(text) for text in args.set or [])
    # solve and pareto search the design: bounds, and their tmp: design is a reference.
    return load(args.problem, overrides, reference_only=getattr(args, "design_reference", False))


def output_folder(problem, out: str | None, *sub: str) -> Path:
    """``--out``, or ``results/<problem name>/<sub...>``."""
    return Path(out) if out else Path("results", problem.name, *sub)


def print_rows(rows: Sequence[tuple[str, str]]) -> None:
    """Aligned ``name  value`` lines."""
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")


def open_journal(out: Path, resume: bool):
    """The task journal of an output folder: fresh, or the interrupted run's (--resume)."""
    from tmpopt.runtime.journal import Journal

    journal = Journal(out / "partial")
    if not resume:
        journal.clear()
    elif len(journal):
        print(f"resuming: {len(journal)} finished tasks in {journal.folder}")
    else:
        print(f"--resume: nothing to resume in {journal.folder}; starting afresh")
    return journal


def progress_bar(description: str, total: int | None):
    """The progress factory of the command line (:mod:`tmpopt.runtime.progress`): a tqdm
    bar on the terminal."""
    from tmpopt.runtime.progress import tqdm_progress

    return tqdm_progress(description, total)


class PipeTolerantStream:
    """stdout that stops writing, instead of failing, when its reader goes away.

    With ``tmpopt solve ... | head`` the pipe closes after a few lines; the command must
    still write its result files, which it does after printing.
    """

    def __init__(self, stream):
        self._stream = stream
        self._closed = False

    def write(self, text):
        if not self._closed:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._close()
        return len(text)

    def flush(self):
        if not self._closed:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._close()

    def _close(self):
        self._closed = True
        # Point the descriptor at devnull so that the interpreter's final flush is quiet.
        os.dup2(os.open(os.devnull, os.O_WRONLY), self._stream.fileno())

    def __getattr__(self, name):
        return getattr(self._stream, name)


#: The quantities ``--column`` and ``--unit`` name, by the ``data:`` entry they go to.
_COLUMNS = {
    "tester": ("time", "displacement", "force", "cycle"),
    "trajectories": ("time", "frame", "lower", "upper", "trial"),
    "summaries": ("airtime", "clearance", "airtime_std", "clearance_std", "trials",
                  "compression", "trial"),
}  # fmt: skip
_UNITS = {
    "tester": ("time", "displacement", "force"),
    "trajectories": ("time", "height"),
    "summaries": ("airtime", "clearance", "airtime_std", "clearance_std", "compression"),
}
_SIGNS = {"force": ("tester", "force_sign"), "displacement": ("tester", "displacement_sign"),
          "height": ("trajectories", "height_sign")}  # fmt: skip


def _pairs(option: str, values):
    from tmpopt.errors import ProblemError

    for text in values or []:
        key, sep, value = text.partition("=")
        if not sep or not key.strip():
            raise ProblemError(f"{option} expects QUANTITY=VALUE, got {text!r}")
        yield key.strip(), value.strip().strip("\"'")


def data_spec(args, problem=None):
    """The ``data:`` section to read measurements with: the problem file's, with the
    command line's ``--column``/``--unit``/``--sign``/``--zero``/``--frame-rate`` over it.
    A quantity two kinds share (time, trial) goes to both.

    Raises
    ------
    ProblemError
        For an option that is not ``QUANTITY=VALUE`` of a known quantity, or a value the
        section would refuse.
    """
    from tmpopt.errors import ProblemError
    from tmpopt.model.problem import data_spec_from_dict

    raw = problem.data.model_dump() if problem is not None else {}
    for section in _COLUMNS:
        raw.setdefault(section, {}).setdefault("units", {})
    for option, values, table, entry in (
        ("--column", args.column, _COLUMNS, None),
        ("--unit", args.unit, _UNITS, "units"),
    ):
        for key, value in _pairs(option, values):
            sections = [s for s, keys in table.items() if key in keys]
            if not sections:
                known = sorted({k for keys in table.values() for k in keys})
                raise ProblemError(
                    f"{option} {key}=...: not a quantity of a measurement file; choose from "
                    f"{', '.join(known)}"
                )
            for section in sections:
                (raw[section][entry] if entry else raw[section])[key] = value
    for key, value in _pairs("--sign", args.sign):
        if key not in _SIGNS:
            raise ProblemError(f"--sign {key}=...: choose from {', '.join(_SIGNS)}")
        section, entry = _SIGNS[key]
        try:
            raw[section][entry] = int(value)
        except ValueError:
            raise ProblemError(f"--sign {key}={value}: the sign is 1 or -1") from None
    if args.zero is not None:
        raw["tester"]["displacement_zero"] = args.zero
    if args.frame_rate is not None:
        raw["trajectories"]["frame_rate_hz"] = args.frame_rate
    source = "the data options" if problem is None else f"{problem.name}: data: with the options"
    return data_spec_from_dict(raw, source)


def measurement_files(paths: list[str]):
    """The ``data`` arguments: one file, or a tracker's two (one per mass)."""
    from tmpopt.errors import DataError

    if len(paths) > 2:
        raise DataError(
            f"give one measurement file, or a tracker's two (one per mass); got {len(paths)}"
        )
    return paths[0] if len(paths) == 1 else list(paths)
