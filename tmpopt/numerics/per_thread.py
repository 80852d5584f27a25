"""Objects kept per thread and per owner: buffers of compiled functions, made once and
reused, one set per thread because a Dask worker may run tasks on several."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any


class PerThread(threading.local):
    """The calling thread's object for an owner, made by ``make(owner)`` on first use.

    The owner (a compiled function or a simulator phase) is held with its object and
    compared by identity, so an owner that was dropped and whose ``id`` was reused gets a
    new object, never another owner's.
    """

    def __init__(self, make: Callable[[Any], Any]):
        self._make = make
        self._kept: dict[int, tuple[Any, Any]] = {}

    def of(self, owner) -> Any:
        """The object of ``owner`` in this thread (made on first use)."""
        kept = self._kept.get(id(owner))
        if kept is None or kept[0] is not owner:
            kept = self._kept[id(owner)] = (owner, self._make(owner))
        return kept[1]
