"""Problem files written by the calibration commands (``--write-problem``): the user's
YAML with the changed keys set, written only once it loads back."""

from __future__ import annotations

from pathlib import Path

import yaml

from tmpopt.errors import ProblemError


def set_keys(raw: dict, updates: dict) -> None:
    """Set dotted ``updates`` (``crease.kM_hat`` -> value) in a problem file's mapping."""
    for key, value in updates.items():
        node = raw
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value


def write_checked(raw: dict, header: list[str], target: Path) -> None:
    """Write ``raw`` under the comment lines ``header`` to ``target``, through a temporary
    file that must load as a problem first, so a file that would not validate is never
    left behind.

    Raises
    ------
    ProblemError
        What the loader refused (nothing is written).
    """
    from tmpopt.model.problem import load_problem

    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(target.name + ".tmp")
    temporary.write_text("\n".join(header) + "\n" + yaml.safe_dump(raw, sort_keys=False))
    try:
        load_problem(temporary)
    except ProblemError:
        temporary.unlink()
        raise
    temporary.replace(target)
