"""The design NLP: a closed-form linear-spring jump through the same transcription,
degree 3 against degree 5, grid refinement, constraints, failures."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.cli import main
from tmpopt.design.search.nlp_inputs import guess_from_simulation, nlp_parameters
from tmpopt.design.search.optimum import solve_design
from tmpopt.design.search.results import NO_EPSILON
from tmpopt.design.search.solve import solve_point
from tmpopt.model import geometry as geo
from tmpopt.model.design import Design
from tmpopt.numerics.nlp.jump_nlp import MM, Grid, build_jump_nlp

from .conftest import PROBLEMS
from .independent.closed_form import ClosedFormJump, LinearSpring

THESIS_START = Design(c=0.0211, d=0.0342, l=0.0399, m=0.0232, alpha_deg=30.0)


@pytest.fixture(scope="module")
def spring_problem():
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    return problem.with_updates(
        {"crease.theta_M0_deg": 45.0, "compression": {"displacement_m": 0.06}}
    )


def test_linear_spring_jump_matches_closed_form(spring_problem):
    problem = spring_problem
    N, design = 8, THESIS_START
    geometry = design.geometry(N)
    m1, m2 = (
        float(v)
        for v in geo.end_masses(geometry, problem.jumper.attached_mass_kg, 0.000127, 1383.9952, 1.0)
    )
    full = N * design.d
    h0 = full * math.sin(math.radians(45))
    exact = ClosedFormJump(LinearSpring.stiffness, m1, m2, 9.81, h0, 0.06)
    assert max(exact.h(np.linspace(0, exact.airtime, 2000))) < 0.99 * full  # inside the domain

    grid = Grid(degree=3, intervals_prejump=20, intervals_rise=60, intervals_descent=60)
    nlp = build_jump_nlp(grid, force_law=LinearSpring)
    x0 = guess_from_simulation(nlp, exact, N, design)
    lbx, ubx = nlp.variables.bounds()
    for name in ("lengths_mm", "alpha"):  # the design is fixed: only the trajectory is solved
        index = nlp.variables.index(name)
        lbx[index] = ubx[index] = x0[index]
    lbg, ubg = nlp.constraints.bounds()
    p = nlp_parameters(nlp, problem, N, "airtime", NO_EPSILON, ground_margin_m=0.0)
    solution = nlp.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    assert nlp.solver.stats()["return_status"] == "Solve_Succeeded"
    airtime = float(nlp.outputs(solution["x"], p)[0])
    blocks = nlp.variables.unpack(solution["x"])
    assert blocks["x_prejump"][2, -1] == pytest.approx(exact.t_lo, abs=1e-6)
    assert airtime == pytest.approx(exact.airtime, abs=1e-6)


@pytest.fixture(scope="module")
def thesis_problem():
    return tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")


@pytest.fixture(scope="module")
def degree3_point(thesis_problem):
    return solve_point(thesis_problem, 10, "airtime", THESIS_START)


def test_solution_is_verified_and_feasible(thesis_problem, degree3_point):
    point = degree3_point
    assert point.success, point.message
    # The simulator confirms the NLP's air-time to the verification tolerance.
    assert abs(point.nlp_airtime_s - point.airtime_s) <= 1e-4
    geometry = point.design.geometry(point.N)
    assert float(geo.crease_conflict_margin(geometry)) >= 0
    assert float(geo.main_fold_margin(geometry)) >= 0
    bounds = thesis_problem.design
    for key in ("c", "d", "l", "m", "alpha_deg"):
        low, high = getattr(bounds, key)
        assert low <= getattr(point.design, key) <= high
    # Optimising improves on the thesis's own design under the same model.
    assert point.airtime_s > tmpopt.simulate(thesis_problem).airtime_s


def test_hysteresis_and_friction_are_in_the_nlp_as_in_the_simulator(thesis_problem, degree3_point):
    # The NLP of a jumper with hysteresis and Coulomb friction (Grid.dissipative): its
    # optimum is confirmed by the simulator, which has the same forces
    # (tmpopt.model.motion), and the losses cost air-time.
    lossy = thesis_problem.with_updates(
        {"jumper.hysteresis_eta": 0.05, "jumper.coulomb_friction_N": 0.01}
    )
    point = solve_point(lossy, 10, "airtime", THESIS_START)
    assert point.success, point.message
    assert abs(point.nlp_airtime_s - point.airtime_s) <= 1e-5
    assert point.airtime_s < degree3_point.airtime_s - 0.01


def test_degree_5_agrees_with_degree_3(thesis_problem, degree3_point):
    grid5 = Grid(degree=5, intervals_prejump=12, intervals_rise=60, intervals_descent=60)
    point5 = solve_point(thesis_problem, 10, "airtime", THESIS_START, grid=grid5)
    assert point5.success
    assert point5.airtime_s == pytest.approx(degree3_point.airtime_s, abs=1e-4)
    assert point5.design.d == pytest.approx(degree3_point.design.d, abs=1e-4)
    assert point5.design.alpha_deg == pytest.approx(degree3_point.design.alpha_deg, abs=0.05)


def test_refining_the_grid_changes_airtime_less_than_the_error_estimate(thesis_problem):
    coarse = Grid(degree=3, intervals_prejump=10, intervals_rise=50, intervals_descent=50)
    problem = thesis_problem.with_updates({"solver.max_refinements": 0})
    a = solve_point(problem, 10, "airtime", THESIS_START, grid=coarse)
    b = solve_point(problem, 10, "airtime", THESIS_START, grid=coarse.refined())
    assert a.converged and b.converged
    # The reported air-time is the simulator's at the NLP's design; the error estimate is
    # how far the NLP's own air-time is from it.
    error_estimate = abs(a.nlp_airtime_s - a.airtime_s)
    assert 0 < abs(b.airtime_s - a.airtime_s) <= error_estimate
    assert abs(b.nlp_airtime_s - b.airtime_s) < error_estimate  # and the finer grid is better


def test_clearance_objective_is_the_true_maximum(thesis_problem):
    point = solve_point(thesis_problem, 10, "clearance", THESIS_START)
    assert point.success, point.message
    assert point.nlp_clearance_m == pytest.approx(point.clearance_m, abs=1e-4)


def test_bounds_without_a_feasible_design_name_the_constraint(thesis_problem):
    # l <= 21 mm with d >= 38 mm and alpha <= 32 deg cannot give l - d/(2 tan alpha) >= 10 mm.
    problem = thesis_problem.with_updates(
        {"design.l": [0.020, 0.021], "design.d": [0.038, 0.040], "design.alpha_deg": [30, 32]}
    )
    with pytest.raises(tmpopt.ProblemError, match=r"Eq\. 2\.14"):
        solve_design(problem, N_values=[8], workers=1)


def test_a_ctrl_c_inside_an_ipopt_solve_stops_the_program():
    """CasADi catches the KeyboardInterrupt of a Ctrl-C between IPOPT's iterations and
    returns the status NonIpopt_Exception_Thrown, as for a failed solve; ipopt.solve
    raises it again. The Ctrl-C is a SIGINT this process sends itself from the objective,
    at its third evaluation, under Python's own handler."""
    import os
    import signal

    import casadi as ca

    from tmpopt.numerics import ipopt

    class Objective(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.calls, self.interrupt_at = 0, 3
            self.construct("objective", {"enable_fd": True})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def eval(self, arg):
            self.calls += 1
            if self.calls == self.interrupt_at:
                os.kill(os.getpid(), signal.SIGINT)
            return [(arg[0] - 1) ** 2]

    objective = Objective()
    x = ca.MX.sym("x")
    options = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
               "hessian_approximation": "limited-memory"}}  # fmt: skip
    solver = ca.nlpsol("interrupted", "ipopt", {"x": x, "f": objective(x)}, options)
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        solver(x0=5.0)  # the premise: the plain call swallows the interrupt
        assert solver.stats()["return_status"] == "NonIpopt_Exception_Thrown"
        objective.calls = 0
        with pytest.raises(KeyboardInterrupt):
            ipopt.solve(solver, x0=5.0)
        objective.calls, objective.interrupt_at = 0, -1
        solution, stats = ipopt.solve(solver, x0=5.0)
        assert stats["return_status"] == "Solve_Succeeded"
        assert float(solution["x"]) == pytest.approx(1.0, abs=1e-6)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    finally:
        signal.signal(signal.SIGINT, handler)


def test_ipopt_failure_is_reported_not_written_as_a_result(tmp_path, capsys):
    code = main(
        [
            "solve",
            str(PROBLEMS / "thesis_optimum.yaml"),
            "--out",
            str(tmp_path),
            "--starts",
            "1",
            "--workers",
            "1",
            "--set",
            "solver.max_iter=2",
            "--set",
            "design.N=[8, 8]",
        ]
    )
    assert code == 3
    assert "no solve converged" in capsys.readouterr().err
    frame = pd.read_csv(tmp_path / "design.csv")
    assert list(frame["ipopt_status"]) == ["Maximum_Iterations_Exceeded"]
    assert not frame["selected"].any()
    assert not (tmp_path / "trajectory.csv").exists()


def test_solve_command_writes_design_table(tmp_path):
    code = main(
        [
            "solve",
            str(PROBLEMS / "thesis_optimum.yaml"),
            "--out",
            str(tmp_path),
            "--starts",
            "1",
            "--workers",
            "1",
            "--set",
            "design.N=[9, 10]",
        ]
    )
    assert code == 0
    frame = pd.read_csv(tmp_path / "design.csv")
    assert sorted(frame.loc[frame.origin == "screened start", "N"]) == [9, 10]
    assert frame["selected"].sum() == 1
    for column in (
        "c",
        "d",
        "l",
        "m",
        "alpha_deg",
        "airtime_s",
        "clearance_m",
        "verified",
        "ipopt_status",
        "iterations",
        "solve_time_s",
    ):
        assert column in frame.columns
    selected = frame[frame["selected"]].iloc[0]
    assert selected["airtime_s"] == frame["airtime_s"].max()
    # The certificate: the selected row holds it, run.json too, and no simulated design
    # the search saw beats the optimum.
    assert selected["certificate_simulated_designs"] > 100
    assert selected["certificate_margin"] >= -1e-4
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["certificate"]["margin"] == pytest.approx(selected["certificate_margin"])
    assert set(record["stage_times_s"]) >= {"build", "screen", "solve", "hop", "certify"}
    trajectory = pd.read_csv(tmp_path / "trajectory.csv")
    assert trajectory["y1_m"].iloc[-1] == pytest.approx(0.0, abs=1e-9)
    assert MM == 1e3


def test_nsga2_baseline_is_seeded_and_respects_constraints(thesis_problem):
    from tmpopt.design.nsga2 import run_nsga2

    first = run_nsga2(thesis_problem, population=10, evaluations=30, seed=3)
    again = run_nsga2(thesis_problem, population=10, evaluations=30, seed=3)
    frame = first.to_frame()
    assert len(frame) == 30
    pd.testing.assert_frame_equal(frame, again.to_frame())
    assert set(frame["N"]) <= set(range(6, 11))
    for _, row in frame[frame["feasible"]].iterrows():
        design = Design(row["c"], row["d"], row["l"], row["m"], row["alpha_deg"])
        assert geo.check_design(design.geometry(int(row["N"]))) == []
    best = first.best("airtime")
    assert best.airtime_s == frame.loc[frame["feasible"], "airtime_s"].max()


def test_multistart_reports_every_local_optimum(thesis_problem):
    result = solve_design(thesis_problem, starts=2, N_values=[10], workers=1)
    frame = result.to_frame()
    assert list(frame.loc[frame.origin == "screened start", "start"]) == [0, 1]
    assert frame["best_for_N"].sum() == 1 and frame["selected"].sum() == 1
    assert result.selected.airtime_s == frame.loc[frame["success"], "airtime_s"].max()


def test_solve_design_resumes_from_its_journal_without_solving_again(
    thesis_problem, tmp_path, monkeypatch
):
    from tmpopt.design.search import optimum as design_module
    from tmpopt.runtime.journal import Journal

    problem = thesis_problem.with_updates({"design.N": [10, 10]})
    journal = Journal(tmp_path / "partial")
    first = solve_design(problem, starts=1, screen=20, workers=1, journal=journal)
    assert len(journal) == 3  # one screening, one solve, one branch hop

    def must_not_run(*args, **kwargs):
        raise AssertionError("a finished task was solved again")

    monkeypatch.setattr(design_module, "solve_point", must_not_run)
    monkeypatch.setattr(design_module, "screen_by_simulation", must_not_run)
    monkeypatch.setattr(design_module, "hop_task", must_not_run)
    again = solve_design(problem, starts=1, screen=20, workers=1, journal=journal)
    assert again.selected.airtime_s == first.selected.airtime_s
    assert again.selected.design == first.selected.design


def test_a_search_screened_for_both_objectives_starts_the_other_objectives_search(
    thesis_problem, monkeypatch
):
    # As tmpopt pareto's ends: the air-time search screens for both objectives, and the
    # clearance search starts from its screenings instead of screening again.
    from tmpopt.design.search import optimum as design_module

    problem = thesis_problem.with_updates({"design.N": [10, 10]})
    options = dict(starts=1, screen=20, evolution=30, workers=1)
    both = ("airtime", "clearance")
    airtime = solve_design(problem, "airtime", screen_objectives=both, **options)
    (screening,) = airtime.screenings
    assert screening.N == 10 and set(screening.starts) == set(both)
    screened_itself = solve_design(problem, "clearance", screen_objectives=both, **options)

    def must_not_run(*args, **kwargs):
        raise AssertionError("the clearance search screened again")

    monkeypatch.setattr(design_module, "screen_by_simulation", must_not_run)
    given = solve_design(problem, "clearance", screenings=airtime.screenings, **options)
    assert given.screenings == airtime.screenings
    assert given.selected.design == screened_itself.selected.design
    assert given.selected.clearance_m == screened_itself.selected.clearance_m


def test_search_options_as_an_object_or_as_keywords_give_the_same_search():
    """solve_design takes one SearchOptions or its fields as keywords over it: the two give
    the same optimum; an unknown option is refused by name."""
    from tmpopt.design.search import SearchOptions

    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    options = SearchOptions(starts=1, screen=20, N_values=(8,), workers=1)
    by_object = solve_design(problem, "airtime", options)
    by_keywords = solve_design(problem, "airtime", starts=1, screen=20, N_values=[8], workers=1)
    overridden = solve_design(problem, "airtime", SearchOptions(starts=5), starts=1, screen=20,
                              N_values=[8], workers=1)  # fmt: skip
    values = [r.selected.airtime_s for r in (by_object, by_keywords, overridden)]
    assert values[0] == values[1] == values[2]
    assert by_object.selected.design == by_keywords.selected.design
    with pytest.raises(TypeError, match="unknown search option"):
        options.with_overrides(stars=2)
