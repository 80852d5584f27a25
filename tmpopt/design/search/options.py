"""How a design search runs: what it tries (starts, screening, seed, evolution) and where
it runs (workers, a Dask scheduler, the progress bars, the journal).

One :class:`SearchOptions` serves :func:`tmpopt.design.search.optimum.solve_design` and
:func:`tmpopt.design.front.trace.trace_front`, which passes it on to the front's ends.
Either takes the options as an object or as keywords of the same names (the keywords
override the object's fields).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, fields, replace
from typing import Any


@dataclass(frozen=True)
class SearchOptions:
    """The options of a design search.

    Attributes
    ----------
    starts : int
        NLP start designs per N (and objective, for a front's ends).
    screen : int
        Latin-hypercube designs screened per N (0: the middle of the bounds and a plain
        Latin hypercube).
    seed : int
        Seed of the samples (and of NSGA-II for a front).
    evolution : int
        Simulations of the differential evolution per N.
    quick : bool
        The one-branch search (starts ranked by the ballistic stand-in, no hops).
    N_values : tuple of int, optional
        The N searched (default: every N within ``design.N``).
    workers : int, optional
        Worker processes (default: the cores).
    scheduler : str, optional
        A Dask scheduler address to solve on.
    progress : ProgressFactory, optional
        The bars.
    journal : Journal, optional
        Stores each finished task and skips those it holds (``--resume``).
    """

    starts: int = 3
    screen: int = 300
    seed: int = 0
    evolution: int = 300
    quick: bool = False
    N_values: tuple[int, ...] | None = None
    workers: int | None = None
    scheduler: str | None = None
    progress: Any = None
    journal: Any = None

    def with_overrides(self, **overrides) -> SearchOptions:
        """These options with the given fields replaced (a ``None`` keeps the field)."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"unknown search option(s): {', '.join(unknown)}")
        given = {k: v for k, v in overrides.items() if v is not None}
        if isinstance(given.get("N_values"), Iterable):
            given["N_values"] = tuple(given["N_values"])
        return replace(self, **given)
