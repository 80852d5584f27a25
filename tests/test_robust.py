"""Robust design: the scatter section, the scenario NLP and the Monte Carlo check."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.optimize import minimize_scalar

import tmpopt
from tmpopt.cli import main
from tmpopt.design.robust.nlp import solve_robust
from tmpopt.design.robust.scatter import (
    TRUNCATE_SD,
    MonteCarlo,
    draw,
    monte_carlo,
    nominal_value,
    paired_quantile_difference,
    sample_statistic,
)
from tmpopt.design.search.nlp_inputs import nlp_parameters
from tmpopt.design.search.solve import solve_point
from tmpopt.model.design import Design
from tmpopt.numerics.ipopt import converged as ipopt_converged
from tmpopt.numerics.simulate import simulate_design

OPTIMUM = Design(0.02, 0.0370, 0.040, 0.02, 31.6)


@pytest.fixture(scope="module")
def scatter_problem():
    return tmpopt.load_problem("problems/thesis_optimum_scatter.yaml")


def test_with_zero_scatter_the_robust_optimum_is_the_nominal_one():
    """Two identical scenarios: the sample average is the nominal objective, so the
    robust NLP must find the nominal optimum (to 1e-6 s), and the design of the robust NLP
    of one scenario (to 1e-9 m).

    The design NLP leaves its rise/descent junction free, the robust NLP holds it at the
    lower mass's apex (its apex row): its collocation grid differs, and its design lies
    1.1 um of d from the design NLP's along Eq. 2.14, at the same simulated air-time
    (to 1e-9 s). So the design is compared with the one-scenario robust NLP's; the c, l and
    m bounds the nominal optimum sits on must be the same."""
    problem = tmpopt.load_problem("problems/thesis_optimum.yaml")
    nominal = solve_point(problem, 10, "airtime", OPTIMUM)
    robust = solve_robust(problem, 10, OPTIMUM, "mean", scenarios=[problem, problem])
    single = solve_robust(problem, 10, OPTIMUM, "mean", scenarios=[problem])
    assert robust.converged and single.converged and nominal.success
    # The optimum as tmpopt reports it: the simulator's air-time of the design.
    verified = simulate_design(problem, 10, robust.design).airtime_s
    assert verified == pytest.approx(nominal.airtime_s, abs=1e-6)
    assert robust.value == pytest.approx(verified, abs=problem.solver.verify_airtime_s)
    # Each scenario has its own trajectory variables, equal to the solver's tolerance.
    assert robust.scenario_values == pytest.approx([robust.value] * 2, abs=1e-6)
    for key in ("c", "d", "l", "m"):
        assert getattr(robust.design, key) == pytest.approx(getattr(single.design, key), abs=1e-9)
    assert robust.design.alpha_deg == pytest.approx(single.design.alpha_deg, abs=1e-7)
    for key in ("c", "l", "m"):
        assert getattr(robust.design, key) == pytest.approx(getattr(nominal.design, key), abs=1e-9)


@pytest.mark.parametrize(("statistic", "front"), [("mean", False), ("cvar", False),
                                                  ("mean", True)])  # fmt: skip
def test_the_assembled_hessian_is_casadis_own(scatter_problem, statistic, front):
    """The robust NLP's Hessian of the Lagrangian, assembled from each scenario's
    single-jump Hessian (and its apex row's, and for a front NLP its priced second
    objective's), equals CasADi's Hessian of the whole mapped graph, at a real start
    (three scattered scenarios, unequal weights) and random multipliers."""
    import casadi as ca

    from tmpopt.design.robust import nlp as robust
    from tmpopt.numerics.nlp.jump_nlp import Grid, problem_jump_nlp

    base = problem_jump_nlp(scatter_problem, Grid.from_problem(scatter_problem))
    scenarios = robust.scenarios_of(scatter_problem, 3)
    assembled = robust.build_scenarios_nlp(base, 3, statistic, 0.1, front=front)
    by_casadi = robust.build_scenarios_nlp(base, 3, statistic, 0.1, assembled=False, front=front)
    # The air-time is linear in the decision variables, its Hessian zero: the clearance is
    # the objective, or for a front the priced second objective.
    objective = "airtime" if front else "clearance"
    start = robust.scenarios_start(assembled, base, scatter_problem, 10, OPTIMUM, scenarios,
                          objective, 0.1, 0)  # fmt: skip
    weights = np.array([1.0, 0.5, 2.0])
    p = assembled.parameters(start.columns, weights, 3.0)
    hessian = assembled.solver.get_function("nlp_hess_l")
    multipliers = np.random.default_rng(3).normal(size=hessian.size1_in(3))
    # The objective's part alone: the constraints' second derivatives are 1e9 times its
    # own, so with every multiplier set it would not show. For cvar the objective's
    # scenario terms are in its last rows, the tail rows.
    objective_only = np.zeros_like(multipliers)
    if statistic == "cvar":
        objective_only[-3:] = multipliers[-3:]
    for lam_g in (multipliers, objective_only):
        ours = hessian(start.x0, p, 0.7, lam_g)
        theirs = by_casadi.solver.get_function("nlp_hess_l")(start.x0, p, 0.7, lam_g)
        scale = float(ca.norm_inf(theirs))  # sparse: the dense Hessian is 300 MB
        assert scale > 0 and float(ca.norm_inf(ours - theirs)) <= 1e-12 * scale


def test_with_zero_scatter_priced_robust_optima_are_points_of_the_nominal_front():
    """The robust front's NLP (the mean air-time plus a price times the mean clearance) on
    two identical scenarios, at prices 3 and 4 s/m: a maximiser at each price, so the
    chord between the two optima has a slope between the prices; and each optimum is the
    nominal front's point at its clearance (the design NLP's epsilon-constraint solve
    there, simulated air-time to 1e-6 s)."""
    problem = tmpopt.load_problem("problems/thesis_optimum.yaml")
    pair = [problem, problem]
    priced = [solve_robust(problem, 10, OPTIMUM, "mean", scenarios=pair, price=price)
              for price in (3.0, 4.0)]  # fmt: skip
    assert all(p.converged and p.price is not None for p in priced)
    airtime = [p.mean("airtime") for p in priced]
    clearance = [p.mean("clearance") for p in priced]
    assert clearance[1] > clearance[0] and airtime[1] < airtime[0]
    assert 3.0 <= (airtime[0] - airtime[1]) / (clearance[1] - clearance[0]) <= 4.0
    for point in priced:
        nominal = solve_point(problem, 10, "airtime", OPTIMUM, epsilon=point.mean("clearance"))
        jump = simulate_design(problem, 10, point.design)
        assert nominal.success
        assert jump.airtime_s == pytest.approx(nominal.airtime_s, abs=1e-6)
        assert jump.clearance_m == pytest.approx(nominal.clearance_m, abs=1e-6)


def test_a_scenario_held_at_the_extension_limit_is_discarded_and_frees_the_others():
    """A resting angle 4 deg above the nominal takes the nominal optimum beyond the
    extension limit. Kept, it holds the design back; discarded, the only scenario left is
    the nominal jumper, so the robust optimum must be the nominal one again (to 1e-6 s)."""
    problem = tmpopt.load_problem("problems/thesis_optimum.yaml")
    nominal = solve_point(problem, 10, "airtime", OPTIMUM)
    wider = problem.with_updates({"crease.theta_M0_deg": problem.crease.theta_M0_deg + 4.0})
    limit = problem.solver.max_fold_state
    assert simulate_design(wider, 10, nominal.design).max_fold_state > limit + 1e-4
    robust = solve_robust(problem, 10, OPTIMUM, "mean", scenarios=[problem, wider], discard=1)
    assert robust.converged and robust.discarded == (1,)
    verified = simulate_design(problem, 10, robust.design).airtime_s
    assert verified == pytest.approx(nominal.airtime_s, abs=1e-6)
    assert robust.value == pytest.approx(verified, abs=problem.solver.verify_airtime_s)
    # The discarded jumper is still a jump of the model, beyond the extension limit.
    assert limit < simulate_design(wider, 10, robust.design).max_fold_state < 1.0


def test_after_a_solve_the_kept_scenario_priced_highest_at_the_limit_is_discarded():
    """The post-solve half of ``scatter.discard`` on a hand-made point of a 3-scenario
    robust NLP: only kept scenarios whose peak fold state is within AT_LIMIT of the limit
    are candidates; of those, the one whose fold angles' upper-bound multipliers sum
    highest goes (lower-bound multipliers, negative, do not count). Discarding it zeroes
    its weight and moves its fold-angle bounds, and only those, to the model's own."""
    from tmpopt.design.robust.discard import (
        AT_LIMIT,
        DISCARDED_FOLD_STATE,
        discard_scenario,
        scenario_to_discard,
    )
    from tmpopt.design.robust.nlp import build_robust_nlp
    from tmpopt.numerics.nlp.jump_nlp import Grid, problem_jump_nlp

    problem = tmpopt.load_problem("problems/thesis_optimum.yaml")
    grid = Grid.from_problem(problem)
    robust = build_robust_nlp(problem_jump_nlp(problem, grid), 3, "mean", 0.1)
    n = robust.solver.size1_in(0)
    angles = robust.own_variables(np.arange(n))[robust.theta_rows]  # positions, per scenario
    at_limit = math.asin(grid.max_fold_state)
    x, lam = np.zeros(n), np.zeros(n)
    x[angles] = 0.5 * at_limit
    x[angles[5, 0]], lam[angles[5, 0]] = at_limit, 1.0  # held, priced 1
    x[angles[7, 1]], lam[angles[7, 1]] = at_limit, 3.0  # held, priced 3 - 2.5 if lower counted
    lam[angles[8, 1]] = -2.5
    lam[angles[:, 2]] = 10.0  # priced highest, but not held
    assert scenario_to_discard(robust, grid, x, lam, np.ones(3)) == 1
    assert scenario_to_discard(robust, grid, x, lam, np.array([1.0, 0.0, 1.0])) == 0  # 1 is gone
    x[angles[5, 0]] = math.asin(grid.max_fold_state - 2 * AT_LIMIT)
    assert scenario_to_discard(robust, grid, x, lam, np.array([1.0, 0.0, 1.0])) is None

    ubx, discarded = np.full(n, 9.0), []
    weights = discard_scenario(robust, 1, np.ones(3), ubx, discarded)
    assert discarded == [1] and weights.tolist() == [1.0, 0.0, 1.0]
    assert np.all(ubx[angles[:, 1]] == math.asin(DISCARDED_FOLD_STATE))
    others = np.ones(n, bool)
    others[angles[:, 1]] = False
    assert np.all(ubx[others] == 9.0)


def test_the_selection_statistics_are_the_mean_the_quantile_and_the_lower_tail_mean():
    """On 1..10 s (and a failed jump's NaN, which is left out): the mean 5.5 s, the 20 %
    quantile 2.8 s (numpy's linear interpolation: 1 + 0.2 * 9), the CVaR at 20 % the mean
    of the lowest two, 1.5 s."""
    values = np.r_[np.arange(10.0, 0.0, -1.0), np.nan]
    assert sample_statistic(values, "mean", 0.2) == pytest.approx(5.5)
    assert sample_statistic(values, "quantile", 0.2) == pytest.approx(2.8)
    assert sample_statistic(values, "cvar", 0.2) == pytest.approx(1.5)
    assert math.isnan(sample_statistic(np.array([np.nan]), "mean", 0.2))


@pytest.mark.parametrize("statistic", ["mean", "cvar"])
def test_the_scenario_nlp_of_linear_spring_jumps_has_their_closed_form_mean(statistic):
    """Three linear-spring jumpers of different end masses side by side, the design held:
    the robust NLP's scenario values are their closed-form air-times, its mean their mean
    (to 1e-6 s), and a scenario of weight zero leaves the mean of the others. The CVaR NLP
    at level 1/3 gives the lowest of them: one scenario in three is the tail (of the two
    kept ones, the tail is 2/3 of a scenario, the lowest again)."""
    from tmpopt.design.robust.nlp import build_robust_nlp
    from tmpopt.design.search.nlp_inputs import guess_from_simulation
    from tmpopt.design.search.results import NO_EPSILON
    from tmpopt.model import geometry as geo
    from tmpopt.numerics.nlp.jump_nlp import Grid, build_jump_nlp

    from .conftest import PROBLEMS
    from .independent.closed_form import ClosedFormJump, LinearSpring

    spring = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml").with_updates(
        {"crease.theta_M0_deg": 45.0, "compression": {"displacement_m": 0.06}}
    )
    N, design = 8, Design(c=0.0211, d=0.0342, l=0.0399, m=0.0232, alpha_deg=30.0)
    full = N * design.d
    base = build_jump_nlp(
        Grid(degree=3, intervals_prejump=10, intervals_rise=30, intervals_descent=30),
        force_law=LinearSpring,
    )
    scenarios, exact = [], []
    for attached in ([0.0177, 0.0176], [0.0150, 0.0200], [0.0200, 0.0160]):
        scenario = spring.with_updates({"jumper.attached_mass_kg": attached})
        m1, m2 = (float(v) for v in geo.end_masses(design.geometry(N), attached, 0.000127,
                                                    1383.9952, 1.0))  # fmt: skip
        scenarios.append(scenario)
        exact.append(ClosedFormJump(LinearSpring.stiffness, m1, m2, 9.81,
                                    full * math.sin(math.radians(45)), 0.06))  # fmt: skip
    S = len(scenarios)
    level = 1.0 / 3.0
    robust = build_robust_nlp(base, S, statistic, level)
    guesses = [guess_from_simulation(base, e, N, design) for e in exact]
    columns = np.column_stack([nlp_parameters(base, sc, N, "airtime", NO_EPSILON, 0.0)
                               for sc in scenarios])  # fmt: skip
    d, o = robust.design_index, robust.other_index
    x0 = np.concatenate([guesses[0][d], np.tile(guesses[0][d], S),
                         np.concatenate([g[o] for g in guesses])])  # fmt: skip
    lbx, ubx = base.variables.bounds()
    lb = np.concatenate([guesses[0][d], np.tile(guesses[0][d], S), np.tile(lbx[o], S)])
    ub = np.concatenate([guesses[0][d], np.tile(guesses[0][d], S), np.tile(ubx[o], S)])
    glb, gub = robust.row_bounds(*base.constraints.bounds())
    airtimes = np.array([e.airtime for e in exact])
    assert np.ptp(airtimes) > 1e-3  # the scenarios differ
    if statistic == "cvar":  # the threshold t and the shortfalls u, started off the optimum
        x0 = np.concatenate([x0, [airtimes.mean()], np.zeros(S)])
        lb = np.concatenate([lb, [-np.inf], np.zeros(S)])
        ub = np.concatenate([ub, [np.inf], np.full(S, np.inf)])
    for weights in (np.ones(S), np.array([1.0, 0.0, 1.0])):
        p = robust.parameters(columns, weights)
        solution = robust.solver(x0=x0, p=p, lbx=lb, ubx=ub, lbg=glb, ubg=gub)
        assert ipopt_converged(robust.solver.stats()["return_status"])
        values = np.asarray(robust.values(solution["x"], p)[0]).ravel()
        assert values == pytest.approx(airtimes, abs=1e-6)
        # The apex row: each scenario's rise/descent junction is its lower mass's apex, so
        # its clearance there is the closed form's highest y1 (the air-time alone would
        # leave the junction anywhere in the flight).
        x = np.asarray(solution["x"]).ravel()
        for s, jump in enumerate(exact):
            own = np.empty(base.problem["x"].numel())
            own[d], own[o] = x[: robust.n_design], robust.own_variables(x)[:, s]
            near_apex = (jump.apex - 2e-5, jump.apex + 2e-5)  # the closed form's grid apex
            highest = -minimize_scalar(lambda t, j=jump: -j.y1(t), bounds=near_apex,
                                       method="bounded", options={"xatol": 1e-12}).fun  # fmt: skip
            assert float(base.outputs(own, columns[:, s])[1]) == pytest.approx(highest, abs=1e-7)
        if statistic == "mean":
            expected = float(np.sum(weights * airtimes) / np.sum(weights))
        else:
            expected = float(airtimes[weights > 0].min())
        assert -float(solution["f"]) == pytest.approx(expected, abs=1e-6)


def test_the_paired_quantile_difference_of_a_shifted_copy_is_the_shift_without_error():
    """The same jumpers, every air-time 10 ms longer (and one failed jump in both): the
    quantile moves by the shift in every bootstrap resample, so its standard error is 0."""
    rng = np.random.default_rng(3)
    airtimes = rng.normal(0.6, 0.03, 200)
    status = np.where(np.arange(200) == 7, "failed", "landed")
    base = pd.DataFrame({"sample": np.arange(200), "status": status, "airtime_s": airtimes})
    later = base.assign(airtime_s=airtimes + 0.010)
    a, b = MonteCarlo(10, OPTIMUM, later), MonteCarlo(10, OPTIMUM, base)
    diff, se = paired_quantile_difference(a, b, 0.10)
    assert diff == pytest.approx(0.010, abs=1e-12) and se == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="same samples"):
        paired_quantile_difference(a, MonteCarlo(10, OPTIMUM, base.iloc[::-1]), 0.10)


def test_draws_are_seeded_truncated_and_scatter_only_the_declared_keys(scatter_problem):
    hash(scatter_problem)  # problems are hashable: solvers and fits are cached by them
    first = draw(scatter_problem, 500, seed=3)
    assert first == draw(scatter_problem, 500, seed=3)
    assert first != draw(scatter_problem, 500, seed=4)
    spec = scatter_problem.scatter.spreads()
    for key, spread in spec.items():
        centre = nominal_value(scatter_problem, key)
        sd = spread.sd if spread.sd is not None else spread.relative_sd * centre
        values = [d[key] for d in first]
        assert max(abs(v - centre) for v in values) <= TRUNCATE_SD * sd + 1e-15
        assert abs(sum(values) / len(values) - centre) < 4 * sd / len(values) ** 0.5
    assert all(set(d) == set(spec) for d in first)


def test_a_seeded_monte_carlo_is_the_same_on_any_number_of_workers(scatter_problem):
    one = monte_carlo(scatter_problem, 10, OPTIMUM, samples=40, seed=7, workers=1)
    two = monte_carlo(scatter_problem, 10, OPTIMUM, samples=40, seed=7, workers=2)
    assert one.frame.to_csv() == two.frame.to_csv()
    assert (one.frame.status == "landed").all()
    assert one.frame.airtime_s.std() > 0  # the scatter reaches the jump


@pytest.mark.parametrize(
    ("entry", "named"),
    [
        ({"tmp.c": {"sd": 0.001}}, "cannot scatter tmp.c"),
        ({"crease.kM_hat": {"sd": -0.1}}, "scatter.parameters.crease.kM_hat"),
        ({"crease.kS_hat": {"sd": 0.1, "relative_sd": 0.1}}, "exactly one of sd and relative_sd"),
        ({"discard": 16}, "discard (16) must be fewer than the scenarios (16)"),
        ({"discard": -1}, "scatter.discard"),
    ],
)
def test_bad_scatter_entries_are_input_errors_that_name_the_key(tmp_path, capsys, entry, named):
    raw = yaml.safe_load(open("problems/thesis_optimum_scatter.yaml"))
    if "discard" in entry:
        raw["scatter"].update(entry)
    else:
        raw["scatter"]["parameters"] = entry
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["check", str(path)]) == 2
    assert named in capsys.readouterr().err


def test_without_a_scatter_section_robust_is_refused(tmp_path, capsys):
    code = main(["solve", "problems/thesis_optimum.yaml", "--robust", "--out", str(tmp_path)])
    assert code == 2
    assert "scatter" in capsys.readouterr().err


def test_the_monte_carlo_on_a_real_dask_cluster_is_byte_identical(scatter_problem, tmp_path):
    """A scheduler and a worker as separate processes, as on a cluster."""
    from distributed import Client

    scheduler_file = tmp_path / "scheduler.json"
    bin_dir = str(tmp_path)
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    worker = [sys.executable, "-m", "distributed.cli.dask_worker"]
    procs = [
        subprocess.Popen(
            [*dask, "--scheduler-file", str(scheduler_file), "--port", "0", "--no-dashboard"],
            cwd=bin_dir,
        ),  # fmt: skip
    ]
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists():  # the file appears once the scheduler listens
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        start_worker = [*worker, "--scheduler-file", str(scheduler_file), "--nthreads", "1",
                        "--no-dashboard"]  # fmt: skip
        procs.append(subprocess.Popen(start_worker, cwd=bin_dir))
        address = json.loads(scheduler_file.read_text())["address"]
        with Client(address) as client:
            client.wait_for_workers(1, timeout=120)
        local = monte_carlo(scatter_problem, 10, OPTIMUM, samples=30, seed=11, workers=1)
        remote = monte_carlo(scatter_problem, 10, OPTIMUM, samples=30, seed=11, scheduler=address)
        assert remote.frame.to_csv() == local.frame.to_csv()
    finally:
        for proc in reversed(procs):
            proc.terminate()
            proc.wait(timeout=60)


def test_solve_robust_end_to_end_selects_the_best_candidate_and_reports_its_monte_carlo(
    tmp_path,
):
    """``tmpopt solve --robust`` on a small version of the shipped scatter problem (N = 10
    only, 2 scenarios, 40 jumpers): it exits 0 and writes its five files; the robust design
    is the candidate with the best selection statistic; the mean and the 10 % quantile in
    robust.csv are those of the landed air-times in montecarlo.csv, recomputed here."""
    spec = yaml.safe_load(open("problems/thesis_optimum_scatter.yaml"))
    spec["name"] = "small_scatter"
    spec["design"]["N"] = [10, 10]
    spec["scatter"].update(scenarios=2, samples=40, discard=0)
    path = tmp_path / "small_scatter.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "robust"
    assert main(["solve", str(path), "--robust", "--out", str(out), "--workers", "2"]) == 0
    for name in ("robust.csv", "montecarlo.csv", "robust.png", "robust_selection.csv",
                 "robust_solves.csv"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    table = pd.read_csv(out / "robust.csv")
    selection = pd.read_csv(out / "robust_selection.csv")
    best = selection.loc[selection.value.idxmax()]
    robust = table[table.design == "robust"].iloc[0]
    for key in ("c", "d", "l", "m", "alpha_deg"):
        assert robust[key] == pytest.approx(best[key], rel=1e-12)
    jumps = pd.read_csv(out / "montecarlo.csv")
    for design in ("robust", "nominal"):
        rows = jumps[jumps.design == design] if (jumps.design == design).any() else jumps
        landed = rows.airtime_s[rows.status == "landed"].to_numpy()
        value = table[table.design == design].set_index("statistic").value
        assert value["samples"] == len(rows) == 40
        assert value["mean"] == pytest.approx(np.mean(landed), rel=1e-12)
        assert value["q10"] == pytest.approx(np.quantile(landed, 0.10), rel=1e-12)


def test_the_robust_front_restarts_an_end_from_the_other_ends_design(monkeypatch):
    """The robust front's tracing on stubbed robust solves: the air-time end's start does
    not jump (a ProblemError), so the clearance end's design starts the air-time end again;
    the chord between the ends (0.63 s, 500 mm) and (0.60 s, 520 mm) has a slope of
    1.5 s/m, the priced solve there lands 12.5 ms beyond it and is kept, and with three
    points the tracing stops, the points in order of clearance."""
    from types import SimpleNamespace

    from tmpopt.design.robust import nlp as robust
    from tmpopt.design.robust import nlp_front as robust_front
    from tmpopt.errors import ProblemError
    from tmpopt.runtime.progress import silent

    def point(design, airtime, clearance, objective, price=None):
        means = {"airtime": airtime, "clearance": clearance}
        return SimpleNamespace(design=design, converged=True, status="Solve_Succeeded",
                               solve_time_s=1.0, objective=objective, price=price,
                               mean=means.__getitem__)  # fmt: skip

    calls = []

    def solve(problem, N, start, statistic, objective, price=None):
        calls.append((start, objective, price))
        if start == "A":
            raise ProblemError("the start design does not jump within the extension limit")
        if objective == "clearance":
            return point("B", 0.60, 0.520, objective)
        if price is None:
            return point("B2", 0.63, 0.500, objective)
        return point("M", 0.62, 0.515, objective, price)

    monkeypatch.setattr(robust, "solve_robust", solve)
    traced = robust_front.trace_one_N(None, 10, "A", "B", 3, silent("solves", 7))
    assert [p.design for p in traced] == ["B2", "M", "B"]
    assert calls[:3] == [("A", "airtime", None), ("B", "clearance", None), ("B", "airtime", None)]
    assert calls[3][:2] == ("B2", "airtime") and calls[3][2] == pytest.approx(1.5)
    assert len(calls) == 4
