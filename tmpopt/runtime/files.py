"""Result files: atomic CSV, JSON and figure writes, and the run record.

A results folder is only ever updated with complete files: each file is first
written to a temporary name in the same folder and then renamed over the old
one, so an interrupted or failed run leaves the previous results intact.
Callers compute everything before they write anything.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from tmpopt.errors import TmpoptError


class OutputError(TmpoptError):
    """A result file could not be written."""

    exit_code = 4


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Write a file through a temporary sibling and rename it into place.

    Parameters
    ----------
    path : str or Path
        Final file name; its folder is created if needed.
    write : callable
        ``write(tmp_path)`` writes the complete file to ``tmp_path``.

    Returns
    -------
    Path
        The final path.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent
        )
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    tmp_path = Path(tmp_name)
    try:
        write(tmp_path)
        os.replace(tmp_path, path)
    except BaseException as exc:
        tmp_path.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        raise
    return path


def write_csv(path: str | Path, frame: pd.DataFrame) -> Path:
    """Write a table as CSV (no index; floats as their shortest exact repr), atomically."""
    return atomic_write(path, lambda p: frame.to_csv(p, index=False))


def write_json(path: str | Path, data: Any) -> Path:
    """Write JSON (indented, NaN as null), atomically."""

    def clean(value):
        if isinstance(value, float) and value != value:
            return None
        if isinstance(value, dict):
            return {str(k): clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    text = json.dumps(clean(data), indent=2, sort_keys=False, default=str) + "\n"
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_figure(path: str | Path, figure) -> Path:
    """Save a matplotlib figure as PNG, atomically, and close it."""
    import matplotlib.pyplot as plt

    try:
        return atomic_write(path, lambda p: figure.savefig(p, dpi=120, format="png"))
    finally:
        plt.close(figure)


def package_versions() -> dict[str, str]:
    """Versions of tmpopt and the numerical packages, for the run record."""
    versions = {"python": platform.python_version()}
    for name in ("tmpopt", "casadi", "numpy", "scipy", "pymoo", "pandas", "pydantic"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    # IPOPT ships inside the casadi wheel and reports no version of its own through it.
    versions["ipopt"] = f"bundled with casadi {versions['casadi']}"
    return versions


def run_record(command: Sequence[str] | None, problem=None, **extra: Any) -> dict[str, Any]:
    """The content of a results folder's ``run.json``.

    Parameters
    ----------
    command : sequence of str, optional
        The command line; defaults to ``sys.argv``.
    problem : Problem, optional
        The resolved problem (after ``--set`` overrides).
    **extra
        Anything else worth recording (seed, statuses, settings).
    """
    record: dict[str, Any] = {
        "command": list(command if command is not None else sys.argv),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": package_versions(),
    }
    if problem is not None:
        record["problem"] = problem.model_dump(mode="json")
    record.update(extra)
    return record
