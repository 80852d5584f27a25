"""Running independent tasks: in order, in forked local processes, or on a Dask cluster.

Every sweep in tmpopt (N values, start designs, epsilon chains) is a list of
independent tasks whose results are wanted in task order. The three back-ends
give the same results; only where the work runs differs.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

from tmpopt.errors import ProblemError


def default_workers() -> int:
    """Worker processes to use: the cores this process may run on."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:
        return max(os.cpu_count() or 1, 1)


def run_tasks(
    function: Callable,
    tasks: Sequence,
    workers: int = 1,
    progress=None,
    scheduler: str | None = None,
) -> list:
    """``[function(t) for t in tasks]``, possibly in parallel, in task order.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled for other processes).
    tasks : sequence
    workers : int
        Local worker processes; 1 runs in this process. Forked workers inherit
        the solvers the parent has already built.
    progress : callable, optional
        ``progress(iterable, total=n)`` wrapper, e.g. ``tqdm``; it advances as
        results arrive.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``) to run on
        instead of local processes; needs the ``tmpopt[cluster]`` extra.

    Returns
    -------
    list
        The results, in the order of ``tasks``.
    """
    tasks = list(tasks)
    if scheduler is not None:
        return _run_on_dask(function, tasks, scheduler, progress)
    if workers <= 1 or len(tasks) <= 1:
        iterator = map(function, tasks)
        return list(progress(iterator, total=len(tasks)) if progress else iterator)
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=context) as pool:
        iterator = pool.map(function, tasks)
        return list(progress(iterator, total=len(tasks)) if progress else iterator)


#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT_S = 10


def connect(address: str):
    """A Dask ``Client`` of the scheduler at ``address``; a ProblemError if there is none.

    Call it before long work to fail fast on a mistyped address.
    """
    try:
        from distributed import Client
    except ImportError as exc:
        raise ProblemError(
            "--scheduler needs dask.distributed: pip install 'tmpopt[cluster]'"
        ) from exc
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S)
    except OSError as exc:
        raise ProblemError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc


def _run_on_dask(function: Callable, tasks: list, address: str, progress) -> list:
    from distributed import as_completed

    with connect(address) as client:
        # pure=False: equal tasks are still separate work; each result keeps its position.
        futures = client.map(function, tasks, pure=False)
        position = {future.key: i for i, future in enumerate(futures)}
        results: list = [None] * len(tasks)
        finished = as_completed(futures)
        for future in progress(finished, total=len(tasks)) if progress else finished:
            results[position[future.key]] = future.result()
        return results
