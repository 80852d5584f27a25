"""The batch simulator against the simulator, jump for jump (issue 38's accuracy bar).

The kernel (tmpopt/numerics/jump_kernel.py) does the simulator's arithmetic operation for
operation, so the numbers a ranking or a Monte Carlo reads are asserted equal to the last
bit, not to a tolerance: lift-off, landing, air-time, clearance and its time, the peak
fold state and the release force, and the status of every jump, failures included.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import tmpopt
from tmpopt.design.search.samples import SCREEN_SETTINGS
from tmpopt.design.search.starts import sample_feasible
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model

from .conftest import PROBLEMS, ROOT

EXACT = (
    "liftoff_time_s",
    "landing_time_s",
    "airtime_s",
    "clearance_m",
    "clearance_time_s",
    "max_fold_state",
    "release_force_N",
)
DESIGN_PROBLEMS = sorted((ROOT / "benchmarks" / "design_problems").glob("*.yaml"))


def _models(problem, count: int, seed: int) -> list[JumpModel]:
    """``count`` Latin-hypercube designs within the bounds, N cycling through its range."""
    low, high = problem.design.N
    designs = sample_feasible(problem, count, seed)
    return [
        JumpModel.from_design(problem, low + i % (high - low + 1), d) for i, d in enumerate(designs)
    ]


def _assert_same_jumps(models, settings) -> None:
    batch = simulate_batch(models, settings)
    reference = [simulate_model(m, settings) for m in models]
    assert list(batch.status) == [r.status for r in reference]
    for name in EXACT:
        expected = np.array([getattr(r, name) for r in reference])
        np.testing.assert_array_equal(getattr(batch, name), expected, err_msg=name)
    # In flight the centre of mass is ballistic: the batch's apex from the lift-off
    # agrees with the simulator's, located as an event, to the integration's accuracy.
    landed = batch.success
    located = np.array([r.max_com_height_m for r in reference])
    np.testing.assert_allclose(batch.max_com_height_m[landed], located[landed], rtol=1e-8)
    assert np.isnan(batch.max_com_height_m[~landed]).all()
    kinetic = np.array([r.ledger.com_kinetic_at_liftoff_J for r in reference])
    np.testing.assert_allclose(batch.com_kinetic_at_liftoff_J[landed], kinetic[landed], rtol=1e-12)


def test_the_batch_is_the_simulator_at_the_verification_tolerance():
    # 200 designs across the thesis problem's bounds, every N, with the kink cuts on.
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    _assert_same_jumps(_models(problem, 200, 5), SimulationSettings.from_problem(problem))


@pytest.mark.parametrize("path", DESIGN_PROBLEMS, ids=lambda p: p.stem)
def test_the_batch_is_the_simulator_on_every_design_problem(path):
    # 20 designs a problem at the verification tolerance: damped, heavy, light, wide and
    # large-N jumpers, and the failures their bounds hold (no jump, full extension).
    problem = tmpopt.load_problem(path)
    _assert_same_jumps(_models(problem, 20, 2), SimulationSettings.from_problem(problem))


def test_the_batch_is_the_simulator_at_the_screening_tolerance():
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    settings = replace(SCREEN_SETTINGS, max_time_s=problem.simulation.max_time_s)
    _assert_same_jumps(_models(problem, 120, 9), settings)


def test_every_way_a_jump_ends_is_the_simulators():
    # Jumpers pushed out of their working range: compressed flat, too weak to lift the
    # upper mass, too little compressed to lift off, extended to N d, out of time; each
    # status as the simulator says it.
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    base = JumpModel.from_problem(problem)
    models = [
        base,
        replace(base, compression=base.rest_height * 1.01),  # folded flat or beyond
        replace(base, m2=base.m2 * 40),  # the force at release does not lift m2
        replace(base, compression=base.compression * 0.05),  # never lifts off
        # Compressed to 0.8 of the height at rest: extended to N d, with a heavy lower
        # mass before lift-off, with light ends in flight.
        replace(base, compression=0.8 * base.rest_height, m1=5 * base.m1),
        replace(base, compression=0.8 * base.rest_height, m1=base.m1 / 20, m2=base.m2 / 20),
    ]
    settings = SimulationSettings.from_problem(problem)
    _assert_same_jumps(models, settings)
    short = replace(settings, max_time_s=0.2)  # lands after 0.2 s of flight: no landing
    _assert_same_jumps(models, short)
    statuses = set(simulate_batch(models, settings).status) | set(
        simulate_batch(models, short).status
    )
    expected = {"landed", "over_compressed", "no_jump", "no_liftoff", "full_extension"}
    assert expected | {"no_landing"} <= statuses


def test_an_empty_batch_and_mixed_crease_models():
    assert len(simulate_batch([])) == 0
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    stiff = JumpModel.from_problem(problem)
    plain = replace(stiff, crease=replace(stiff.crease, stiffening=False))
    _assert_same_jumps([stiff, plain, stiff], SimulationSettings.from_problem(problem))


def test_the_screening_tolerance_ranks_as_the_verification_tolerance():
    # The bar for the screening tolerance: of 300 designs per N, the top 20 by
    # screened air-time are the top 20 at the verification tolerance, and the Spearman
    # rank correlation over all the completed jumps is at least 0.999.
    from scipy.stats import spearmanr

    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    screen = replace(SCREEN_SETTINGS, max_time_s=problem.simulation.max_time_s)
    verify = SimulationSettings.from_problem(problem)
    designs = sample_feasible(problem, 300, 13)
    low, high = problem.design.N
    for N in range(low, high + 1):
        models = [JumpModel.from_design(problem, N, d) for d in designs]
        fast, exact = simulate_batch(models, screen), simulate_batch(models, verify)
        assert list(fast.status) == list(exact.status)
        done = fast.success
        assert done.sum() >= 250
        a, b = fast.airtime_s[done], exact.airtime_s[done]
        assert set(np.argsort(-a)[:20]) == set(np.argsort(-b)[:20]), N
        assert spearmanr(a, b).statistic >= 0.999, N
