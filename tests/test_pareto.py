"""The air-time / clearance front of the design NLP: ends, non-dominance, infeasible
epsilons, reproducibility, and the Dask back-end."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.cli import main
from tmpopt.design.front import epsilon as eps_method
from tmpopt.design.front.results import FRONT_COLUMNS
from tmpopt.design.front.trace import trace_front
from tmpopt.design.robust.front import robust_front
from tmpopt.design.search.optimum import solve_design
from tmpopt.numerics.ipopt import converged as ipopt_converged

from .conftest import PROBLEMS

THESIS = PROBLEMS / "thesis_optimum.yaml"
#: A small but real sweep: N = 9 and 10, five clearance bounds, a tiny NSGA-II seeding.
SMALL = dict(points=5, population=12, generations=2, starts=1, screen=300)


@pytest.fixture(scope="module")
def problem():
    return tmpopt.load_problem(THESIS, {"design.N": [9, 10]})


@pytest.fixture(scope="module")
def front(problem):
    return trace_front(problem, workers=2, **SMALL)


def test_front_is_non_dominated_and_verified(front):
    values = np.array([[e.point.airtime_s, e.point.clearance_m] for e in front.front])
    assert len(values) == 5
    assert eps_method.non_dominated(values).all()
    assert np.all(np.diff(values[:, 1]) > 0) and np.all(np.diff(values[:, 0]) < 0)
    assert all(e.point.verified and e.outcome.optimal for e in front.front)
    for entry in front.front:  # each point meets its clearance bound (to the verify tolerance)
        assert entry.point.clearance_m >= entry.outcome.epsilon - 1e-4


@pytest.mark.slow
def test_ends_match_the_single_objective_optima(problem, front):
    for objective, other, index in (
        ("airtime_s", "clearance_m", 0),
        ("clearance_m", "airtime_s", -1),
    ):
        result = solve_design(problem, objective.split("_")[0], starts=3, workers=2)
        solved, end = result.selected, front.front[index].point
        assert getattr(end, objective) == pytest.approx(getattr(solved, objective), abs=1e-6)
        # The other objective is only as determined as the optimum's ridge: at the
        # air-time optimum, the solve's own three N = 10 starts end within 3e-9 s of
        # air-time but up to 1.1e-6 m apart in clearance (measured). So the end's other
        # value must lie among those of the optima the solve itself finds, to 1e-6.
        optima = [
            getattr(p, other)
            for p in result.points
            if p.N == solved.N and abs(getattr(p, objective) - getattr(solved, objective)) < 1e-6
        ]
        assert min(optima) - 1e-6 <= getattr(end, other) <= max(optima) + 1e-6


def test_epsilon_beyond_an_N_is_reported_infeasible_and_never_written(front):
    # N = 9 clears at most about 478 mm; every bound of the N = 10 front is above that.
    at_9 = [e for e in front.sweep if e.N == 9]
    assert len(at_9) == 5
    assert all(e.outcome.status == eps_method.INFEASIBLE for e in at_9)
    assert all("beyond N = 9" in e.outcome.message for e in at_9)
    table = front.front_frame()
    assert list(table.columns) == list(FRONT_COLUMNS)
    assert table["verified"].all()
    assert set(table.loc[table.source == "epsilon", "N"]) == {10}
    sweep = front.sweep_frame()
    assert (sweep.status == eps_method.INFEASIBLE).sum() == 5


def test_hypervolume_of_the_exact_front_beats_the_seeding(front):
    assert front.hypervolume_epsilon > front.hypervolume_nsga2 > 0


def _run_cli(out, *extra):
    args = ["pareto", str(THESIS), "--out", str(out), "--set", "design.N=[9, 10]"]
    args += ["--points", "5", "--population", "12", "--generations", "2", "--screen", "300"]
    assert main([*args, *extra]) == 0
    return (out / "front.csv").read_bytes()


def test_without_scatter_the_robust_front_is_the_nominal_one(problem, front):
    """A scatter of zero: every Monte Carlo jump is the nominal jumper's, so each design's
    robust statistics are its verified values (to the batch simulator's 1e-9 s and m at the
    verification tolerance, tests/test_batch_simulate.py), and the robust front is the
    front."""
    still = problem.with_updates(
        {"scatter": {"samples": 3, "parameters": {"crease.kM_hat": {"sd": 0.0}}}}
    )
    for statistic in ("mean", "quantile"):
        table = robust_front(still, front, statistic, 0.1, workers=1)
        assert len(table) == len(front.front) and (table.samples == 3).all()
        assert table.airtime_statistic_s.to_numpy() == pytest.approx(table.airtime_s, abs=1e-9)
        assert table.clearance_statistic_m.to_numpy() == pytest.approx(table.clearance_m, abs=1e-9)
        nominal = table[["airtime_s", "clearance_m"]].to_numpy()
        assert (
            table.robust_nondominated.tolist()
            == eps_method.non_dominated(nominal, keep_duplicates=True).tolist()
        )


def test_robust_dominance_keeps_ties_and_drops_nans():
    a = np.array([0.6, 0.5, 0.5, 0.4, np.nan, 0.7])
    b = np.array([0.1, 0.2, 0.2, 0.2, 0.9, 0.05])
    # 3 is beaten by 1 (same clearance, more air-time); 1 and 2 tie, neither beats the other.
    kept = eps_method.non_dominated(np.column_stack([a, b]), keep_duplicates=True)
    assert kept.tolist() == [True, True, True, False, False, True]
    # A front keeps only the first of the tie.
    front = eps_method.non_dominated(np.column_stack([a, b]))
    assert front.tolist() == [True, True, False, False, False, True]


def test_robust_front_without_scatter_is_refused_before_the_sweep(tmp_path, capsys):
    args = ["pareto", str(THESIS), "--out", str(tmp_path), "--robust"]
    assert main(args) == 2
    assert "--robust needs a scatter: section" in capsys.readouterr().err
    assert not (tmp_path / "front.csv").exists()
    scatter = "scatter={parameters: {crease.kM_hat: {relative_sd: 0.1}}}"
    assert main([*args, "--set", scatter, "--robust-points", "1"]) == 2
    assert "--robust-points must be 0 or at least 2, got 1" in capsys.readouterr().err
    assert not (tmp_path / "front.csv").exists()


@pytest.fixture(scope="module")
def cli_fronts(tmp_path_factory):
    """The small front traced by the CLI on 1 and on 2 local workers: each run once, for
    the three tests that compare other runs with them (one xdist group, so that they
    share it)."""
    base = tmp_path_factory.mktemp("cli_fronts")
    return {w: (_run_cli(base / f"workers{w}", "--workers", str(w)), base / f"workers{w}")
            for w in (1, 2)}  # fmt: skip


@pytest.mark.slow
@pytest.mark.xdist_group("cli_fronts")
def test_same_seed_gives_the_same_front_csv_with_any_worker_count(cli_fronts):
    (serial, folder), (parallel, _) = cli_fronts[1], cli_fronts[2]
    assert serial == parallel
    names = {p.name for p in folder.iterdir()}
    assert names == {
        "front.csv",
        "sweep.csv",
        "summary.csv",
        "nsga2_evaluations.csv",
        "front.png",
        "run.json",
    }
    summary = pd.read_csv(folder / "summary.csv")
    assert list(summary.front) == ["epsilon", "nsga2"]


@pytest.mark.slow
@pytest.mark.xdist_group("cli_fronts")
def test_dask_cluster_gives_the_same_front(tmp_path, cli_fronts):
    distributed = pytest.importorskip("distributed")
    local = cli_fronts[2][0]
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        on_dask = _run_cli(tmp_path / "dask", "--scheduler", cluster.scheduler_address)
    assert on_dask == local


def test_unreachable_scheduler_is_a_clear_input_error(tmp_path, capsys):
    pytest.importorskip("distributed")
    args = ["pareto", str(THESIS), "--out", str(tmp_path), "--set", "design.N=[10, 10]"]
    args += ["--points", "3", "--population", "4", "--generations", "1", "--screen", "10"]
    code = main([*args, "--scheduler", "tcp://127.0.0.1:1"])
    assert code == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert main([*args, "--scheduler", "tcp://127.0.0.1:port"]) == 2
    assert "not a scheduler address" in capsys.readouterr().err


@pytest.mark.slow
def test_linear_reference_beside_the_knee_and_the_robust_front(tmp_path):
    fit_out = tmp_path / "fit"
    assert (
        main(
            [
                "fit-linear",
                str(PROBLEMS / "linear_fit.yaml"),
                "--out",
                str(fit_out),
                "--set",
                "design.N=[8, 8]",
                "--set",
                "linear_fit.samples=100",
            ]
        )
        == 0
    )
    # The same run ranks its front under scatter (--robust): one row per front design; and
    # traces the robust NLP's front, at most 3 points per N, over 2 scenarios.
    scatter = ("scatter={samples: 4, scenarios: 2, parameters: "
               "{crease.kM_hat: {relative_sd: 0.1}}}")  # fmt: skip
    _run_cli(tmp_path / "front", "--linear-reference", str(fit_out / "linear_fit.csv"),
             "--robust", "--set", scatter, "--robust-points", "3")  # fmt: skip
    table = pd.read_csv(tmp_path / "front" / "linear_reference.csv")
    front = pd.read_csv(tmp_path / "front" / "front.csv")
    knee = front[front.knee].iloc[0]
    assert list(table.jumper) == ["knee of the front", "fitted linear TMP"]
    assert table.airtime_s[0] == pytest.approx(knee.airtime_s, abs=1e-12)
    assert table.N[1] == 8
    ranked = pd.read_csv(tmp_path / "front" / "robust_front.csv")
    on_front = front[front.source == "epsilon"]
    assert len(ranked) == len(on_front) and (ranked.samples == 4).all()
    assert ranked.airtime_s.tolist() == pytest.approx(on_front.airtime_s.tolist(), abs=1e-12)
    assert ranked.robust_nondominated.any()
    traced = pd.read_csv(tmp_path / "front" / "robust_nlp_front.csv")
    several = on_front.N.value_counts()
    assert sorted(traced.N.unique()) == sorted(several[several >= 2].index)
    for _, one in traced.groupby("N"):
        # The air-time end, then (when the front bulges beyond the ends' chord) the point
        # of the chord's slope as its price, then the clearance end: in order of clearance,
        # the mean air-time falling.
        ends = one.iloc[[0, -1]]
        assert ends.objective.tolist() == ["airtime", "clearance"] and len(one) <= 3
        assert (one.status.map(ipopt_converged)).all() and (one.samples == 4).all()
        assert np.all(np.diff(one.mean_clearance_m) > 0) and np.all(np.diff(one.mean_airtime_s) < 0)
        if len(one) == 3:
            chord = -np.diff(ends.mean_airtime_s).item() / np.diff(ends.mean_clearance_m).item()
            middle = one.iloc[1]
            assert middle.price_s_per_m == pytest.approx(chord, rel=1e-12)
            priced = one.mean_airtime_s + chord * one.mean_clearance_m
            assert priced.iloc[1] > priced.iloc[[0, 2]].max()
    record = json.loads((tmp_path / "front" / "run.json").read_text())
    assert record["status"] == "ok" and record["stage_times_s"]["robust_front"] > 0


@pytest.mark.slow
@pytest.mark.xdist_group("cli_fronts")
def test_interrupted_sweep_keeps_finished_points_and_resumes_to_the_same_front(
    tmp_path, cli_fronts
):
    import os
    import subprocess
    import sys

    from tmpopt.runtime.journal import INTERRUPT_AFTER_ENV

    out = tmp_path / "run"
    out.mkdir()
    (out / "front.csv").write_text("previous complete results\n")
    args = [
        sys.executable,
        "-m",
        "tmpopt",
        "pareto",
        str(THESIS),
        "--out",
        str(out),
        "--set",
        "design.N=[9, 10]",
        "--points",
        "5",
        "--population",
        "12",
        "--generations",
        "2",
        "--screen",
        "300",
        "--workers",
        "2",
    ]
    # The run sends itself a real SIGINT right after its fifth stored task (the seeding,
    # then the two screenings and the air-time solves as they finish: an N's solves start
    # when its own screening ends), whatever the machine's speed; the task still running
    # on the other worker is lost.
    interrupted = subprocess.run(
        args,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, INTERRUPT_AFTER_ENV: "5"},
    )
    assert interrupted.returncode == 130, interrupted.stderr
    assert "interrupted" in interrupted.stderr and "Traceback" not in interrupted.stderr
    partial = out / "partial"
    assert len(list(partial.glob("*.pkl"))) == 5
    assert (out / "front.csv").read_text() == "previous complete results\n"

    resumed = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming: 5 finished tasks" in resumed.stdout
    assert not partial.exists()  # removed once the results are written
    assert (out / "front.csv").read_bytes() == cli_fronts[1][0]  # the uninterrupted run


def test_a_chain_point_in_a_local_optimum_is_re_solved_from_the_design_dominating_it(problem):
    """Issue 17's seed-3 failure, rebuilt on purpose: an epsilon solve at N = 10 started
    on another landing branch stops at a local optimum with the constraint active
    (0.6261 s at clearance = epsilon), while the run has seen the air-time optimum
    (0.6278 s at 511.8 mm), which dominates it. The repair re-solves it from that design
    and the point it reports is no longer dominated."""
    from tmpopt.design.front import repair
    from tmpopt.design.front import trace as pareto
    from tmpopt.design.front.epsilon_solve import outcome_of
    from tmpopt.design.front.results import SweepEntry
    from tmpopt.design.search.solve import solve_point
    from tmpopt.model.design import Design

    epsilon = 0.5022
    other_branch = Design(0.02, 0.032888, 0.038482, 0.02, 30.0)
    local = solve_point(problem, 10, "airtime", other_branch, epsilon=epsilon)
    optimum = solve_point(problem, 10, "airtime", Design(0.02, 0.0370, 0.040, 0.02, 31.6))
    assert local.success and optimum.success
    seen = [repair.Seen(10, optimum.design, optimum.airtime_s, optimum.clearance_m, "end")]
    values = (local.airtime_s, local.clearance_m)
    assert repair.dominator(values, seen) is not None  # the local optimum is dominated
    sweep = [SweepEntry(10, outcome_of(local, epsilon))]
    run = pareto.Run(workers=1, scheduler=None, journal=None, progress=None)
    repaired, count = repair.resolve_dominated(problem, sweep, seen, {10: None}, run)
    assert count == 1
    entry = next(e for e in repaired if e.N == 10 and e.outcome.epsilon == epsilon)
    assert entry.outcome.optimal and "re-solved" in entry.outcome.message
    assert entry.outcome.primary >= optimum.airtime_s - 1e-6
    assert repair.dominator((entry.outcome.primary, entry.outcome.secondary), seen) is None


def test_dominance_uses_the_issue_tolerances():
    from tmpopt.design.front.epsilon import distinct_count
    from tmpopt.design.front.repair import dominates

    assert dominates((0.6, 0.5 + 2e-5), (0.6, 0.5))  # better by more than 1e-5 in one
    assert not dominates((0.6, 0.5 + 5e-6), (0.6, 0.5))  # better by less than 1e-5
    assert not dominates((0.6 - 2e-7, 0.6), (0.6, 0.5))  # worse by more than 1e-7 in one
    assert distinct_count([[0.6, 0.5], [0.6 + 5e-7, 0.5], [0.6, 0.5 + 2e-6]]) == 2
