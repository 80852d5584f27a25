"""The batch simulator against the simulator, jump for jump (issue 38's accuracy bar).

Each test runs on both of the batch's paths (the ``path`` fixture):

* ``kernel``, CasADi's compiled kernel (tmpopt/numerics/batch/kernel.py), does the
  simulator's arithmetic operation for operation, so the numbers a ranking or a Monte
  Carlo reads are asserted equal to the last bit: lift-off, landing, air-time, clearance
  and its time, the peak fold state and the release force, and the status of every jump,
  failures included;
* ``lanes``, the same kernel with a jump per SIMD lane (tmpopt/numerics/batch/lanes.py),
  does the same operations with the vector maths library's transcendental functions
  (4 ulp), so at the verification tolerance its numbers are asserted within 1e-9 s and
  1e-9 m of the simulator's (issue 38's bar), the statuses equal. At the screening
  tolerance a jump's steps follow its rounding, so there both paths are held to the
  screening tolerance's accuracy against the verification tolerance instead.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import tmpopt
from tmpopt.design.search.samples import SCREEN_AIRTIME_ERROR_S, SCREEN_SETTINGS
from tmpopt.design.search.starts import sample_feasible
from tmpopt.numerics.batch import simulate as batch_simulate
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model

from .conftest import PROBLEMS, ROOT, lane_code_here

EXACT = (
    "liftoff_time_s",
    "landing_time_s",
    "airtime_s",
    "clearance_m",
    "clearance_time_s",
    "max_fold_state",
    "release_force_N",
)
#: The lane path's bound at the verification tolerance [s] and [m] (issue 38).
LANE_TOLERANCE = 1e-9
DESIGN_PROBLEMS = sorted((ROOT / "benchmarks" / "design_problems").glob("*.yaml"))


@pytest.fixture(params=["kernel", "lanes"])
def path(request, monkeypatch):
    """The batch's path for the test: CasADi's kernel, or the lane kernel."""
    lanes = request.param == "lanes"
    if lanes and not lane_code_here():
        pytest.skip("no lane code on this machine (x86-64 AVX2, a C compiler, libmvec)")
    monkeypatch.setattr(batch_simulate, "LANES", lanes)
    return request.param


def _models(problem, count: int, seed: int) -> list[JumpModel]:
    """``count`` Latin-hypercube designs within the bounds, N cycling through its range."""
    low, high = problem.design.N
    designs = sample_feasible(problem, count, seed)
    return [
        JumpModel.from_design(problem, low + i % (high - low + 1), d) for i, d in enumerate(designs)
    ]


def _assert_same_jumps(models, settings, path: str) -> None:
    batch = simulate_batch(models, settings)
    reference = [simulate_model(m, settings) for m in models]
    assert list(batch.status) == [r.status for r in reference]
    for name in EXACT:
        expected = np.array([getattr(r, name) for r in reference])
        if path == "kernel":
            np.testing.assert_array_equal(getattr(batch, name), expected, err_msg=name)
        elif name == "release_force_N":
            # The force law's terms cancel where the bellow is far compressed, which turns
            # the vector maths' 4 ulp into 6e-12 of the force (seen); held to 1e-9 of it.
            np.testing.assert_allclose(getattr(batch, name), expected, rtol=LANE_TOLERANCE)
        else:
            np.testing.assert_allclose(
                getattr(batch, name), expected, rtol=0, atol=LANE_TOLERANCE, err_msg=name
            )
    # In flight the centre of mass is ballistic: the batch's apex from the lift-off
    # agrees with the simulator's, located as an event, to the integration's accuracy.
    landed = batch.success
    located = np.array([r.max_com_height_m for r in reference])
    np.testing.assert_allclose(batch.max_com_height_m[landed], located[landed], rtol=1e-8)
    assert np.isnan(batch.max_com_height_m[~landed]).all()
    kinetic = np.array([r.ledger.com_kinetic_at_liftoff_J for r in reference])
    # (The lane path's speed at lift-off moves at the level of its rounding, 1e-12.)
    rtol = 1e-12 if path == "kernel" else LANE_TOLERANCE
    np.testing.assert_allclose(batch.com_kinetic_at_liftoff_J[landed], kinetic[landed], rtol=rtol)


def test_the_batch_is_the_simulator_at_the_verification_tolerance(path):
    # 200 designs across the thesis problem's bounds, every N, with the kink cuts on.
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    _assert_same_jumps(_models(problem, 200, 5), SimulationSettings.from_problem(problem), path)


@pytest.mark.parametrize("problem_file", DESIGN_PROBLEMS, ids=lambda p: p.stem)
def test_the_batch_is_the_simulator_on_every_design_problem(problem_file, path):
    # 20 designs a problem at the verification tolerance: damped, heavy, light, wide and
    # large-N jumpers, and the failures their bounds hold (no jump, full extension).
    problem = tmpopt.load_problem(problem_file)
    _assert_same_jumps(_models(problem, 20, 2), SimulationSettings.from_problem(problem), path)


def test_the_batch_is_the_simulator_with_hysteresis_and_friction(path):
    # The two dissipative forces of tmpopt.model.motion, declared in the problem file.
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml").with_updates(
        {"jumper.hysteresis_eta": 0.06, "jumper.coulomb_friction_N": 0.015}
    )
    _assert_same_jumps(_models(problem, 20, 3), SimulationSettings.from_problem(problem), path)


def test_the_batch_at_the_screening_tolerance(path):
    problem = tmpopt.load_problem(PROBLEMS / "thesis_optimum.yaml")
    settings = replace(SCREEN_SETTINGS, max_time_s=problem.simulation.max_time_s)
    models = _models(problem, 120, 9)
    if path == "kernel":
        _assert_same_jumps(models, settings, path)
        return
    # The lane path's steps follow its own rounding: its screening errors against the
    # verification tolerance are the screening tolerance's, as the kernel's are.
    fast = simulate_batch(models, settings)
    exact = [simulate_model(m, SimulationSettings.from_problem(problem)) for m in models]
    assert list(fast.status) == [r.status for r in exact]
    landed = fast.success
    error = np.abs(fast.airtime_s - [r.airtime_s for r in exact])[landed]
    assert error.max() <= SCREEN_AIRTIME_ERROR_S


def test_every_way_a_jump_ends_is_the_simulators(path):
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
    _assert_same_jumps(models, settings, path)
    short = replace(settings, max_time_s=0.2)  # lands after 0.2 s of flight: no landing
    _assert_same_jumps(models, short, path)
    statuses = set(simulate_batch(models, settings).status) | set(
        simulate_batch(models, short).status
    )
    expected = {"landed", "over_compressed", "no_jump", "no_liftoff", "full_extension"}
    assert expected | {"no_landing"} <= statuses


def test_an_empty_batch_and_mixed_crease_models(path):
    assert len(simulate_batch([])) == 0
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    stiff = JumpModel.from_problem(problem)
    plain = replace(stiff, crease=replace(stiff.crease, stiffening=False))
    _assert_same_jumps([stiff, plain, stiff], SimulationSettings.from_problem(problem), path)


def test_the_screening_tolerance_ranks_as_the_verification_tolerance(path):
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
