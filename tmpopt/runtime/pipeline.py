"""Stages of tasks per key, run as a pipeline: a key's next stage starts as soon as that
key's own tasks of the stage before are done, not when every key's are.

``tmpopt solve``'s search is per N: screen the N, solve its starts, hop from its best
optimum. Run stage by stage, the second core stood idle at the end of every stage while
the last N finished (measured on ``problems/thesis_optimum.yaml``: 1.3 s at the end of
the screen alone, the fifth N's). :func:`run_stages` hands the next stage's tasks of an N
to a free worker the moment the N's tasks before them are done.

The results are those of running the stages one after another: each task is built from
its key's results of the stages before, and each result is kept in its key's task order.
"""

from __future__ import annotations

import heapq
import multiprocessing
import time
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from tmpopt.runtime.parallel import default_workers, run_tasks, stop_pool
from tmpopt.runtime.progress import silent


@dataclass(frozen=True)
class Stage:
    """One stage of :func:`run_stages`.

    Attributes
    ----------
    name : str
        The stage's name (its key in the results and the times).
    function : callable
        ``function(task) -> result``, a module-level function (pickled for workers).
    tasks : callable
        ``tasks(key, done) -> list of tasks``: the stage's tasks of one key, from
        ``done``, that key's results of the stages before (``done[name]``: a list in
        task order). May be empty.
    description : str, optional
        The progress bar's label; None: no bar.
    remote : bool
        Whether the stage may run on a Dask scheduler (when one is given).
    journal_name : str, optional
        The stage's name in the journal's keys (default ``name``).
    """

    name: str
    function: Callable[[Any], Any]
    tasks: Callable[[Hashable, dict[str, list]], list]
    description: str | None = None
    remote: bool = True
    journal_name: str | None = None

    @property
    def journal_stage(self) -> str:
        """The stage's name in the journal's keys."""
        return self.journal_name or self.name


def run_stages(
    stages: Sequence[Stage],
    keys: Sequence[Hashable],
    workers: int | None = None,
    progress=None,
    scheduler: str | None = None,
    journal=None,
    meanwhile: Callable[[], object] | None = None,
    times: dict[str, float] | None = None,
) -> dict[str, dict[Hashable, list]]:
    """Run ``stages`` for every key; a key's stage begins when its stage before is done.

    Parameters
    ----------
    stages : sequence of Stage
    keys : sequence of hashable
        E.g. the N values.
    workers : int, optional
        Local worker processes (default: the cores). With more than one and no
        ``scheduler``, the stages overlap across keys; otherwise they run one after
        another, each through :func:`tmpopt.runtime.parallel.run_tasks`.
    progress, scheduler, journal : optional
        As for :func:`~tmpopt.runtime.parallel.run_tasks`.
    meanwhile : callable, optional
        Work for this process once the first stage's tasks are handed out, and before
        any later stage's task is: processes that run the later stages are forked after
        it and inherit what it builds.
    times : dict, optional
        Receives each stage's wall time [s], from its first task handed out to its last
        result (the stages overlap, so the times add up to more than the whole).

    Returns
    -------
    dict
        ``results[stage name][key]``: the key's results of that stage, in task order.
    """
    workers = default_workers() if workers is None else workers
    times = {} if times is None else times
    if workers > 1 and scheduler is None:
        return _Pipeline(stages, keys, workers, progress, journal, meanwhile, times).run()
    return _one_stage_after_another(
        stages, keys, workers, progress, scheduler, journal, meanwhile, times
    )


def _one_stage_after_another(stages, keys, workers, progress, scheduler, journal, meanwhile,
                             times):  # fmt: skip
    results: dict[str, dict] = {stage.name: {} for stage in stages}
    for index, stage in enumerate(stages):
        clock = time.perf_counter()
        per_key = {key: stage.tasks(key, _done(results, stages[:index], key)) for key in keys}
        flat = [task for key in keys for task in per_key[key]]
        outcomes = run_tasks(
            stage.function,
            flat,
            workers,
            progress if stage.description else None,
            scheduler if stage.remote else None,
            journal=journal,
            stage=stage.journal_stage,
            description=stage.description,
            meanwhile=meanwhile if index == 0 else None,
        )
        start = 0
        for key in keys:
            results[stage.name][key] = outcomes[start : start + len(per_key[key])]
            start += len(per_key[key])
        times[stage.name] = times.get(stage.name, 0.0) + time.perf_counter() - clock
    return results


def _done(results: dict, stages: Sequence[Stage], key) -> dict[str, list]:
    return {stage.name: results[stage.name][key] for stage in stages}


class _Pipeline:
    """The overlapping run: a queue of ready tasks, earlier stages first, and one pool of
    forked workers per stage, started when the stage's first task is handed out; at most
    ``workers`` tasks run at a time across the pools."""

    def __init__(self, stages, keys, workers, progress, journal, meanwhile, times):
        self.stages, self.keys, self.workers = list(stages), list(keys), workers
        self.progress, self.journal, self.times = progress or silent, journal, times
        self.meanwhile = meanwhile
        self.results: dict[str, dict] = {stage.name: {} for stage in stages}
        self.tasks: dict[tuple, list] = {}  # (stage index, key index) -> tasks
        self.journal_keys: dict[tuple, list] = {}  # the same -> their keys (with a journal)
        self.outstanding: dict[tuple, int] = {}  # (stage index, key index) -> not done
        self.ready: list[tuple] = []  # heap of (stage index, key index, task index)
        self.pools: dict[int, ProcessPoolExecutor] = {}
        self.running: dict = {}  # future -> (stage index, key index, task index)
        self.bars: dict[int, Any] = {}
        self.began: dict[int, float] = {}
        # Per stage: keys whose tasks are known, tasks to run (not in the journal), and
        # those finished; a stage's bar appears once its count is known.
        self.opened, self.to_run, self.ran = ([0] * len(self.stages) for _ in range(3))

    def run(self) -> dict[str, dict]:
        try:
            for k in range(len(self.keys)):
                self._open(0, k)
            self._hand_out()
            if self.meanwhile is not None:
                self.meanwhile()
                self.meanwhile = None
            while self.running or self.ready:
                self._hand_out()
                finished, _ = wait(list(self.running), return_when=FIRST_COMPLETED)
                for future in finished:
                    s, k, i = self.running.pop(future)
                    self._finish(s, k, i, future.result())
        except BaseException:
            for pool in self.pools.values():
                stop_pool(pool)
            raise
        finally:
            for bar in self.bars.values():
                bar.close()
        for pool in self.pools.values():
            pool.shutdown(wait=True)
        return self.results

    def _open(self, s: int, k: int) -> None:
        """Make stage ``s``'s tasks of key ``k`` ready (or the key's next stage, if none)."""
        key, stage = self.keys[k], self.stages[s]
        tasks = list(stage.tasks(key, _done(self.results, self.stages[:s], key)))
        self.tasks[(s, k)] = tasks
        self.results[stage.name][key] = [None] * len(tasks)
        self.outstanding[(s, k)] = len(tasks)
        if not tasks:
            self._stage_done_for_key(s, k)
        # A key pickles and hashes the task (problem and samples included): made once.
        keys = [] if self.journal is None else [
            self.journal.key(stage.journal_stage, task) for task in tasks
        ]  # fmt: skip
        self.journal_keys[(s, k)] = keys
        for i in range(len(tasks)):
            found, result = (False, None) if not keys else self.journal.get(keys[i])
            if found:
                self._finish(s, k, i, result, store=False)
            else:
                heapq.heappush(self.ready, (s, k, i))
                self.to_run[s] += 1
        self.opened[s] += 1
        if self.opened[s] == len(self.keys) and stage.description and self.to_run[s]:
            self.bars[s] = self.progress(stage.description, self.to_run[s])
            if self.ran[s]:
                self.bars[s].update(self.ran[s])

    def _hand_out(self) -> None:
        while self.ready and len(self.running) < self.workers:
            s, k, i = heapq.heappop(self.ready)
            if s > 0 and self.meanwhile is not None:
                self.meanwhile()  # before a later stage's pool forks
                self.meanwhile = None
            stage = self.stages[s]
            if s not in self.pools:
                # A forked pool starts all its processes at once: no more than the stage is
                # likely to use (the most tasks a key has had so far, for every key).
                per_key = max(len(t) for (stage_index, _), t in self.tasks.items()
                              if stage_index == s)  # fmt: skip
                size = min(self.workers, per_key * len(self.keys))
                context = multiprocessing.get_context("fork")
                self.pools[s] = ProcessPoolExecutor(size, mp_context=context)
                self.began[s] = time.perf_counter()
            future = self.pools[s].submit(stage.function, self.tasks[(s, k)][i])
            self.running[future] = (s, k, i)

    def _finish(self, s: int, k: int, i: int, result, store: bool = True) -> None:
        stage, key = self.stages[s], self.keys[k]
        self.results[stage.name][key][i] = result
        if store:  # a result just computed, not one read back from the journal
            if self.journal is not None:
                self.journal.put(self.journal_keys[(s, k)][i], result)
            self.ran[s] += 1
            if s in self.bars:
                self.bars[s].update()
        if s in self.began:
            self.times[stage.name] = time.perf_counter() - self.began[s]
        self.outstanding[(s, k)] -= 1
        if self.outstanding[(s, k)] == 0:
            self._stage_done_for_key(s, k)

    def _stage_done_for_key(self, s: int, k: int) -> None:
        if s + 1 < len(self.stages):
            self._open(s + 1, k)
