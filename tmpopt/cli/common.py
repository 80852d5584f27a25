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
    return load(args.problem, overrides)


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
