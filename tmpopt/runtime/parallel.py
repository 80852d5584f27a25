"""Running independent tasks: in order, in forked local processes, or on a Dask cluster.

Every sweep in tmpopt (N values, start designs, epsilon chains) is a list of
independent tasks whose results are wanted in task order. The three back-ends
give the same results; only where the work runs differs.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from tmpopt.errors import ProblemError
from tmpopt.runtime.progress import silent


def default_workers() -> int:
    """Worker processes to use: the cores this process may run on."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:
        return max(os.cpu_count() or 1, 1)


def run_tasks(
    function: Callable,
    tasks: Sequence,
    workers: int | None = 1,
    progress=None,
    scheduler: str | None = None,
    journal=None,
    stage: str = "tasks",
    description: str | None = None,
    meanwhile: Callable[[], object] | None = None,
    longest_first: Callable[[object], float] | None = None,
    on_result: Callable[[int, object], object] | None = None,
) -> list:
    """``[function(t) for t in tasks]``, possibly in parallel, in task order.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled for other processes).
    tasks : sequence
    workers : int or None
        Local worker processes; 1 runs in this process, None uses the available cores
        (:func:`default_workers`). Forked workers inherit the solvers the parent has
        already built.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        Shows the tasks still to run as their results arrive.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``) to run on
        instead of local processes; needs the ``tmpopt[cluster]`` extra.
    journal : tmpopt.journal.Journal, optional
        Each result is stored in it as it arrives, and tasks it already holds are
        not run again (``--resume``).
    stage : str
        Name of this task list in the journal's keys.
    description : str, optional
        The progress bar's label (default: ``stage``).
    meanwhile : callable, optional
        Work for this process while the workers run the tasks: called once the tasks are
        handed to them (so forked workers do not inherit what it builds), or first when
        the tasks run here.
    longest_first : callable, optional
        ``longest_first(task)``: an estimate of how long a task takes (any unit). The
        tasks are handed out longest first, so that a long one does not start last while
        the other workers stand idle; the results stay in task order.
    on_result : callable, optional
        ``on_result(index, result)``, called here as each task's result arrives (in the
        order they finish, not in task order), e.g. to print it or write it at once; not
        called for the results a journal already held.

    Returns
    -------
    list
        The results, in the order of ``tasks``.
    """
    tasks = list(tasks)
    workers = default_workers() if workers is None else workers
    results, keys, todo = _journalled(tasks, journal, stage)

    def finished(i, result):
        results[i] = result
        if journal is not None:
            journal.put(keys[i], result)
        if on_result is not None:
            on_result(i, result)

    if longest_first is not None:
        todo.sort(key=lambda i: -longest_first(tasks[i]))  # stable: ties keep their order
    meanwhile = meanwhile or (lambda: None)
    if not todo:
        meanwhile()
        return results
    completions = _completions(function, tasks, todo, workers, scheduler, meanwhile)
    bar = (progress or silent)(description or stage, len(todo))
    try:
        for i, result in completions:
            finished(i, result)
            bar.update()
    finally:
        bar.close()
    return results


def _completions(function, tasks, todo, workers, scheduler, meanwhile):
    """``(index, result)`` pairs of the tasks ``todo`` as they finish: on Dask, here, or in
    forked workers."""
    if scheduler is not None:
        return _completions_on_dask(function, tasks, todo, scheduler, meanwhile)
    if workers <= 1 or len(todo) <= 1:
        meanwhile()
        return ((i, function(tasks[i])) for i in todo)
    return _completions_in_processes(function, tasks, todo, workers, meanwhile)


def _journalled(tasks: list, journal, stage: str) -> tuple[list, list, list]:
    """``(results, keys, todo)``: the results the journal holds (None for the others), the
    tasks' journal keys (none without a journal) and the indices of the tasks to run."""
    results: list = [None] * len(tasks)
    keys = [journal.key(stage, task) for task in tasks] if journal is not None else []
    todo = []
    for i in range(len(tasks)):
        found, result = journal.get(keys[i]) if journal is not None else (False, None)
        if found:
            results[i] = result
        else:
            todo.append(i)
    return results, keys, todo


def _completions_in_processes(function, tasks, todo, workers, meanwhile):
    """``(index, result)`` pairs as forked workers finish them (``meanwhile`` run here
    once they have the tasks)."""
    context = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=context)
    try:
        futures = {pool.submit(function, tasks[i]): i for i in todo}
        meanwhile()
        for future in as_completed(futures):
            yield futures[future], future.result()
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """After Ctrl-C or a failed task: drop the tasks that have not started and stop the
    workers now (the results already received are kept by the caller's journal)."""
    pool.shutdown(wait=False, cancel_futures=True)
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()


def _completions_on_dask(function, tasks, todo, address, meanwhile):
    from distributed import as_completed as dask_completed

    with connect(address) as client:
        # pure=False: equal tasks are still separate work; each result keeps its position.
        futures = client.map(function, [tasks[i] for i in todo], pure=False)
        position = {future.key: i for future, i in zip(futures, todo, strict=True)}
        meanwhile()
        for future in dask_completed(futures):
            yield position[future.key], future.result()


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
    _check_reachable(address)
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S)
    except OSError as exc:
        raise ProblemError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc


def _check_reachable(address: str) -> None:
    """A ProblemError at once when nothing listens at a ``tcp://host:port`` address, or
    when its port is not a number.

    Dask's client retries a refused connection until its timeout, so a mistyped port
    took :data:`CONNECT_TIMEOUT_S` to report; one socket connection says it at once (the
    same timeout where the host does not answer). Other addresses are left to Dask.
    """
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(address)
    try:
        host, port = parts.hostname, parts.port
    except ValueError as exc:  # Dask's client raised it too, an internal error
        raise ProblemError(f"not a scheduler address (tcp://host:port): {address}") from exc
    if parts.scheme != "tcp" or host is None or port is None:
        return
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise ProblemError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
