"""tmpopt.runtime.parallel: the results in task order, however the tasks are handed out."""

from __future__ import annotations

import os

from tmpopt.runtime.parallel import default_workers, run_tasks

TASKS = [(1, "a"), (5, "b"), (2, "c"), (5, "d"), (3, "e")]


def _square_in_a_process(task):
    return task[0] ** 2, os.getpid()


def test_the_longest_tasks_are_handed_out_first_and_the_results_keep_the_task_order():
    started = []

    def square(task):
        started.append(task[1])
        return task[0] ** 2

    results = run_tasks(square, TASKS, workers=1, longest_first=lambda task: task[0])
    assert results == [1, 25, 4, 25, 9]
    # Longest first; the two of equal length in task order.
    assert started == ["b", "d", "e", "c", "a"]
    assert run_tasks(square, TASKS, workers=1) == results
    assert started[5:] == ["a", "b", "c", "d", "e"]  # without it, in task order

    in_processes = run_tasks(
        _square_in_a_process, TASKS, workers=2, longest_first=lambda task: task[0]
    )
    assert [value for value, _ in in_processes] == results
    assert os.getpid() not in {pid for _, pid in in_processes}


def test_no_worker_count_means_the_available_cores():
    by_default = run_tasks(_square_in_a_process, TASKS, workers=None)
    assert [value for value, _ in by_default] == [1, 25, 4, 25, 9]
    in_parent = {pid for _, pid in by_default} == {os.getpid()}
    assert in_parent == (default_workers() == 1)


def test_the_command_line_runs_one_blas_thread_a_process_unless_told(monkeypatch):
    # The workers are the parallelism: each gets one BLAS thread (tmpopt/runtime/threads.py)
    # and a value the user set is theirs.
    from tmpopt.runtime.threads import THREAD_VARIABLES, one_blas_thread_per_process

    for name in THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    monkeypatch.setenv("MKL_NUM_THREADS", " ")  # blank counts as not set
    chosen = one_blas_thread_per_process()
    assert chosen == {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    assert os.environ["OPENBLAS_NUM_THREADS"] == "2" and os.environ["OMP_NUM_THREADS"] == "1"
    assert one_blas_thread_per_process() == {}
