"""tmpopt.runtime.pipeline: stages per key, overlapping across keys, with the results of
running them one after another."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

import tmpopt
from tmpopt.runtime.journal import Journal
from tmpopt.runtime.pipeline import Stage, run_stages

from .conftest import PROBLEMS

#: Set by ``meanwhile`` in the parent; read by the later stage's forked workers.
BUILT = {"value": False}


def _square(task):
    key, value = task
    return key, value * value, os.getpid()


def _add_squares(task):
    key, squares = task
    return key, sum(squares), BUILT["value"], os.getpid()


def _squares_then_sum() -> list[Stage]:
    def first(key, done):
        return [(key, v) for v in range(key)]  # key 0 has no tasks

    def second(key, done):
        return [(key, tuple(square for _, square, _ in done["square"]))]

    return [Stage("square", _square, first), Stage("sum", _add_squares, second)]


def _build():
    BUILT["value"] = True


def test_overlapping_stages_give_the_results_of_one_stage_after_another():
    keys = [3, 0, 5, 2]
    BUILT["value"] = False
    serial = run_stages(_squares_then_sum(), keys, workers=1)
    BUILT["value"] = False
    times: dict[str, float] = {}
    overlapped = run_stages(_squares_then_sum(), keys, workers=2, meanwhile=_build, times=times)
    BUILT["value"] = False
    for key in keys:
        squares = [(k, s) for k, s, _ in overlapped["square"][key]]
        assert squares == [(key, v * v) for v in range(key)]
        assert squares == [(k, s) for k, s, _ in serial["square"][key]]
        (k, total, built, pid), = overlapped["sum"][key]  # fmt: skip
        assert (k, total) == (key, sum(v * v for v in range(key)))
        assert serial["sum"][key][0][:2] == (k, total)
        # The second stage's workers were forked after ``meanwhile``: they see its work.
        assert built and pid != os.getpid()
    assert {pid for r in overlapped["square"].values() for _, _, pid in r} - {os.getpid()}
    assert set(times) == {"square", "sum"} and all(t >= 0 for t in times.values())


def _wait_for_flag(task):
    """Key "slow": wait for the flag key "fast"'s second stage writes; "fast": at once."""
    key, flag = task
    if key == "fast":
        return "done"
    deadline = time.monotonic() + 60.0
    while not Path(flag).exists():
        if time.monotonic() > deadline:
            return "the flag never came"
        time.sleep(0.01)
    return "saw the flag"


def _write_flag(task):
    key, flag = task
    Path(flag).write_text(key)
    return "wrote the flag"


def test_a_key_moves_on_while_another_is_still_in_its_first_stage(tmp_path):
    # The slow key's first task ends only when the fast key's second task has run: one
    # stage after another it would wait out its deadline; overlapped, it sees the flag.
    flag = str(tmp_path / "flag")
    stages = [
        Stage("first", _wait_for_flag, lambda key, done: [(key, flag)]),
        Stage("second", _write_flag, lambda key, done: [(key, flag)] if key == "fast" else []),
    ]
    results = run_stages(stages, ["slow", "fast"], workers=2)
    assert results["first"] == {"slow": ["saw the flag"], "fast": ["done"]}
    assert results["second"] == {"slow": [], "fast": ["wrote the flag"]}


class _Recorder:
    """A progress factory that keeps every bar's description, total, updates and close."""

    def __init__(self):
        self.bars = []

    def __call__(self, description, total):
        bar = {"description": description, "total": total, "done": 0, "closed": False}
        self.bars.append(bar)

        class Bar:
            def update(self, n=1):
                bar["done"] += n

            def set_postfix_str(self, text):
                pass

            def close(self):
                bar["closed"] = True

        return Bar()


def test_each_stage_shows_one_bar_of_its_tasks_to_run(tmp_path):
    stages = [
        Stage(stage.name, stage.function, stage.tasks, f"{stage.name}s")
        for stage in _squares_then_sum()
    ]
    for workers in (1, 2):
        progress = _Recorder()
        run_stages(stages, [3, 0, 2], workers=workers, progress=progress)
        # 3 + 0 + 2 squares, one sum per key; every bar full and closed.
        assert progress.bars == [
            {"description": "squares", "total": 5, "done": 5, "closed": True},
            {"description": "sums", "total": 3, "done": 3, "closed": True},
        ]
    journal = Journal(tmp_path / "partial")
    run_stages(stages[:1], [3], workers=2, journal=journal)  # key 3's squares, journalled
    progress = _Recorder()
    run_stages(stages, [3, 2], workers=2, progress=progress, journal=journal)
    # Only what is left to run is shown: key 2's two squares and both sums.
    assert [(b["total"], b["done"]) for b in progress.bars] == [(2, 2), (2, 2)]


def _refuse(task):
    raise AssertionError(f"ran {task}, which the journal holds")


def test_tasks_the_journal_holds_are_not_run_again(tmp_path):
    journal = Journal(tmp_path / "partial")
    keys = [2, 3]
    first = run_stages(_squares_then_sum(), keys, workers=2, journal=journal)
    assert len(journal) == 2 + 3 + 2  # every task of both stages, as it finished
    refusing = [Stage(stage.name, _refuse, stage.tasks) for stage in _squares_then_sum()]
    for workers in (1, 2):
        again = run_stages(refusing, keys, workers=workers, journal=journal)
        assert again == first


def test_a_failed_task_stops_the_run():
    def boom(key, done):
        return [(key, "not a number")]

    with pytest.raises(TypeError):
        run_stages([Stage("square", _square, boom)], [1, 2], workers=2)


def _children(pid: int) -> set[str]:
    """The child processes of ``pid`` (Linux's /proc)."""
    return set(Path(f"/proc/{pid}/task/{pid}/children").read_text().split())


def _children_of_parent(task):
    return _children(os.getppid())


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_a_stage_forks_no_more_workers_than_it_has_tasks():
    # A forked pool starts all its processes at once: two tasks, eight workers allowed.
    before = _children(os.getpid())  # processes other tests may have left running
    stage = Stage("count", _children_of_parent, lambda key, done: [key])
    results = run_stages([stage], ["a", "b"], workers=8)
    for (children,) in results["count"].values():
        assert 1 <= len(children - before) <= 2


def test_a_task_object_built_twice_has_one_journal_key_and_hashes():
    """The search's tasks are frozen dataclasses: two built from equal values (the second
    from the problem file loaded again, as a resumed run builds it) have the same journal
    key and hash, and a task that differs in one field gets another key."""
    from tmpopt.design.search import ScreenTask, SolveTask
    from tmpopt.model.design import Design
    from tmpopt.runtime.journal import Journal

    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    design = Design(0.02, 0.037, 0.04, 0.02, 31.6)
    one = SolveTask(problem, 10, "airtime", 0, design, (design,), "screened start")
    again = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    fresh = Design(0.02, 0.037, 0.04, 0.02, 31.6)
    two = SolveTask(again, 10, "airtime", 0, fresh, (fresh,), "screened start")
    assert Journal.key("solve", one) == Journal.key("solve", two)
    assert hash(one) == hash(two) and one == two
    other = SolveTask(problem, 10, "airtime", 1, design, (design,), "screened start")
    assert Journal.key("solve", other) != Journal.key("solve", one)
    screen = ScreenTask(problem, 10, ("airtime",), 3, 300, 0, 300)
    assert Journal.key("screen", screen) == Journal.key(
        "screen", ScreenTask(again, 10, ("airtime",), 3, 300, 0, 300)
    )
