"""The one progress protocol of tmpopt.

A long computation takes a ``progress`` factory: ``progress(description, total)``
returns a bar with ``update(n=1)``, ``set_postfix_str(text)`` and ``close()`` (the
subset of ``tqdm`` it uses; ``total`` is None when the count is not known in advance).
The library never draws anything itself: :func:`silent` is the default, and the
command line passes :func:`tqdm_progress`.
"""

from __future__ import annotations

from typing import Protocol


class Bar(Protocol):
    """What a progress factory returns."""

    def update(self, n: int = 1) -> object:  # pragma: no cover - protocol
        """Advance by ``n`` finished units."""

    def set_postfix_str(self, text: str) -> object:  # pragma: no cover - protocol
        """Show what was finished last."""

    def close(self) -> object:  # pragma: no cover - protocol
        """The computation is over."""


class ProgressFactory(Protocol):
    """``progress(description, total) -> Bar``."""

    def __call__(self, description: str, total: int | None) -> Bar:  # pragma: no cover
        """A bar for ``total`` units of work (None: not known in advance)."""


class _SilentBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


def silent(description: str, total: int | None) -> _SilentBar:
    """A progress factory that shows nothing (the library's default)."""
    return _SilentBar()


def tqdm_progress(description: str, total: int | None):
    """A progress factory drawing a ``tqdm`` bar that disappears when done, on a terminal
    only: written to a file or a pipe (a log, ``tmpopt calibrate-batch``'s
    ``calibrate.txt``) its carriage-return redraws are a line of junk per update."""
    from tqdm import tqdm

    return tqdm(total=total, desc=description, leave=False, disable=None)
