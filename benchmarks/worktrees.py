"""What the benchmarks that time this tree against another share."""

from __future__ import annotations

import subprocess
from pathlib import Path


def short_commit(tree: Path) -> str:
    """The short hash of the commit a worktree has checked out ("" if it is none)."""
    command = ["git", "-C", str(tree), "rev-parse", "--short", "HEAD"]
    return subprocess.run(command, capture_output=True, text=True).stdout.strip()
