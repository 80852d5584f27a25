"""The global design search: simulated screening, branch hops, the extension limit, and the
certificate that no simulated design beats the selected optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tmpopt
from tmpopt.design.search.branches import hop
from tmpopt.design.search.certificate import certify
from tmpopt.design.search.samples import (
    Sample,
    local_check,
    perturbations,
    simulate_samples,
    within_extension_limit,
)
from tmpopt.design.search.solve import solve_point
from tmpopt.model.design import Design, bounds_arrays
from tmpopt.numerics.simulate import simulate_design

from .conftest import PROBLEMS, ROOT

HEAVY = ROOT / "benchmarks" / "design_problems" / "heavy_airtime.yaml"
#: Two N = 6 optima of the thesis problem on different landing branches (both found by
#: the NLP from different starts): 0.52405 s and 0.52704 s.
WORSE_N6 = Design(0.02, 0.0380, 0.040, 0.02, 32.3)
BETTER_N6 = Design(0.02, 0.03464101466429402, 0.04, 0.02, 30.0)


@pytest.fixture(scope="module")
def thesis():
    return tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")


@pytest.fixture(scope="module")
def worse_optimum(thesis):
    point = solve_point(thesis, 6, "airtime", WORSE_N6)
    assert point.success, point.message
    return point


def test_the_peak_fold_state_is_the_largest_of_the_finely_sampled_jump(thesis):
    result = simulate_design(thesis, 10, BETTER_N6)
    full = 10 * BETTER_N6.d

    def fold_state(times):
        states = result.states_at(times)
        return (states["y2_m"] - states["y1_m"]) / full

    coarse = np.linspace(0.0, result.landing_time_s, 20001)
    t_peak = coarse[np.argmax(fold_state(coarse))]
    fine = np.linspace(t_peak - 1e-4, t_peak + 1e-4, 20001)  # 10 ns apart
    sampled = fold_state(fine).max()
    # The event value is the true maximum: at least the samples', and above them by no
    # more than the bounce moves in 10 ns.
    assert sampled <= result.max_fold_state + 1e-12
    assert result.max_fold_state - sampled < 1e-9


def test_a_compression_beyond_the_height_at_rest_is_reported_not_integrated(thesis):
    # The problem's own bellow (0.296 m at rest) takes 0.2 m; six cells of this design
    # (0.180 m at rest) do not: a design space can hold both.
    problem = thesis.with_updates({"compression": {"displacement_m": 0.2}})
    result = simulate_design(problem, 6, BETTER_N6)
    assert not result.success and result.status == "over_compressed"


def test_a_better_simulated_design_replaces_the_nlp_optimum_and_is_polished(thesis, worse_optimum):
    rival = simulate_design(thesis, 6, BETTER_N6)
    assert rival.airtime_s > worse_optimum.airtime_s + 1e-3  # another branch, 3 ms better
    samples = [Sample(6, BETTER_N6, rival.airtime_s, rival.clearance_m, "screen")]
    selected, extra, certificate = certify(thesis, worse_optimum, samples, "airtime")
    assert selected.airtime_s >= rival.airtime_s - 1e-4
    assert selected.success and selected.origin == "polish" and extra
    assert "lost to a simulated design" in certificate.replaced
    assert certificate.margin >= -1e-4 and certificate.locally_optimal


def test_an_optimum_no_sample_beats_keeps_its_place_with_a_certificate(thesis, worse_optimum):
    lower, upper = bounds_arrays(thesis)
    rng = np.random.default_rng(1)
    designs = [Design.from_values(rng.uniform(lower, upper)) for _ in range(40)]
    samples = simulate_samples(thesis, 6, [d for d in designs if not d.violations()], "screen")
    worse = [s for s in samples if s.airtime_s < worse_optimum.airtime_s]
    selected, extra, certificate = certify(thesis, worse_optimum, worse, "airtime")
    assert selected is worse_optimum and not extra and not certificate.replaced
    assert certificate.margin == pytest.approx(
        worse_optimum.airtime_s - max(s.airtime_s for s in worse), abs=1e-5
    )
    assert certificate.simulated_designs == len(worse)


def test_hopping_restarts_the_nlp_from_a_better_design_it_has_seen(thesis, worse_optimum):
    rival = simulate_design(thesis, 6, BETTER_N6)
    seen = [Sample(6, BETTER_N6, rival.airtime_s, rival.clearance_m, "screen")]
    outcome = hop(thesis, worse_optimum, "airtime", seen)
    assert outcome.points and outcome.points[0].origin == "branch hop"
    assert outcome.best.airtime_s >= rival.airtime_s - 1e-4


def test_the_local_check_moves_each_variable_by_three_permille_of_its_range(thesis):
    lower, upper = bounds_arrays(thesis)
    inside = Design.from_values(0.5 * (lower + upper))
    moves = perturbations(thesis, inside, 0.003)
    assert len(moves) == 10
    steps = np.array([np.abs(m.as_array() - inside.as_array()).max() for m in moves])
    np.testing.assert_allclose(sorted(steps), sorted(np.repeat(0.003 * (upper - lower), 2)))
    # On a bound, the move past it is none: BETTER_N6 sits on four bounds.
    assert len(perturbations(thesis, BETTER_N6, 0.003)) < 10


def test_the_heavy_jumper_optimum_stays_within_the_extension_limit():
    """Issue 21's heavy jumper: its best N = 10 designs bounce into full extension. The
    NLP's bound at its collocation points let the simulated peak reach s = 0.99914; the
    tightened bound holds the simulated peak at the limit, which the random search and the
    certificate apply too."""
    problem = tmpopt.load_problem(HEAVY)
    start = Design(c=0.05, d=0.0312567, l=0.06, m=0.05, alpha_deg=30.0)
    beyond = simulate_design(problem, 10, start)
    assert beyond.success and not within_extension_limit(problem, beyond)  # s = 0.999998
    point = solve_point(problem, 10, "airtime", Design(0.05, 0.035, 0.06, 0.05, 30.0))
    assert point.success, point.message
    peak = point.simulation.max_fold_state
    assert problem.solver.max_fold_state - 1e-4 < peak <= problem.solver.max_fold_state + 1e-6
    gain, _, count = local_check(problem, 10, point.design, point.airtime_s, "airtime")
    assert count > 0 and (math.isnan(gain) or gain <= 2e-4)


def test_the_latin_hypercube_is_scipys_to_the_bit():
    """tmpopt's Latin hypercube (written out to spare forked workers scipy.stats) draws what
    scipy.stats.qmc.LatinHypercube draws from the same seed, call after call, and the
    feasible samples are the scaled rows of scipy's in order."""
    from scipy.stats import qmc

    from tmpopt.design.search.starts import latin_hypercube, sample_feasible

    for seed in (0, 3, 7919):
        reference, rng = qmc.LatinHypercube(d=5, seed=seed), np.random.default_rng(seed)
        for n in (16, 1200, 37):
            assert np.array_equal(latin_hypercube(rng, n, 5), reference.random(n))
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    lower, upper = bounds_arrays(problem)
    rows = qmc.scale(qmc.LatinHypercube(d=5, seed=11).random(4 * 40), lower, upper)
    expected = [d for d in (Design(*map(float, r)) for r in rows) if not d.violations()][:40]
    assert sample_feasible(problem, 40, 11) == expected
