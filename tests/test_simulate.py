"""The event-detecting simulator: conservation laws, free fall, event accuracy,
the lift-off condition, and the reference values of DESIGN.md."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import tmpopt
from tmpopt.model import forcelaw
from tmpopt.model import geometry as geo
from tmpopt.numerics.simulate import (
    JumpModel,
    SimulationSettings,
    mechanical_energy,
    simulate_model,
)

REFERENCE = json.loads((Path(__file__).parent / "reference" / "design_md_values.json").read_text())


def test_design_md_reference_jump(nonlinear_result):
    ref = REFERENCE["nonlinear"]
    assert nonlinear_result.success
    for key in ("liftoff_time_s", "airtime_s", "clearance_m"):
        assert getattr(nonlinear_result, key) == pytest.approx(
            ref[key]["value"], abs=ref[key]["tol"]
        )


def test_energy_is_conserved_without_damping(nonlinear_problem, nonlinear_result):
    model = JumpModel.from_problem(nonlinear_problem)
    energy = mechanical_energy(model, nonlinear_result.trajectory)
    initial = energy[0]
    assert np.max(np.abs(energy - initial)) / initial < 1e-6
    flight = nonlinear_result.trajectory.phase == "flight"
    assert np.ptp(energy[flight]) / initial < 1e-6


def test_damped_jump_conserves_energy_plus_dissipation(nonlinear_problem):
    problem = nonlinear_problem.with_updates({"jumper.damping_Ns_m": 0.0657})
    result = tmpopt.simulate(problem)
    model = JumpModel.from_problem(problem)
    energy = mechanical_energy(model, result.trajectory)
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-6
    assert result.trajectory.dissipated_J[-1] > 0.01  # the damper really takes energy out
    assert result.airtime_s < 0.5786
    assert abs(result.ledger.closure_error_J) < 1e-7


def test_hysteresis_and_friction_conserve_energy_plus_dissipation(nonlinear_problem):
    # Hysteresis (eta) and Coulomb friction (F_c) take energy out as the damper does: the
    # energy they take (their force times the extension rate, tmpopt.model.motion) closes
    # the balance, and the jump is lower for it.
    plain = tmpopt.simulate(nonlinear_problem)
    problem = nonlinear_problem.with_updates(
        {"jumper.hysteresis_eta": 0.08, "jumper.coulomb_friction_N": 0.02}
    )
    result = tmpopt.simulate(problem)
    model = JumpModel.from_problem(problem)
    assert (model.hysteresis_eta, model.coulomb_friction_N) == (0.08, 0.02)
    energy = mechanical_energy(model, result.trajectory)
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-6
    assert result.trajectory.dissipated_J[-1] > 0.005
    assert result.airtime_s < plain.airtime_s - 0.005
    assert abs(result.ledger.closure_error_J) < 1e-7


def test_energy_ledger_closes(nonlinear_result):
    ledger = nonlinear_result.ledger
    assert abs(ledger.closure_error_J) < 1e-7 * ledger.stored_J
    # Section 2.2: the lift-off splits the stored energy between the flight of the centre of
    # mass and the internal oscillation; neither part is negligible for this design.
    assert 0.3 < ledger.com_kinetic_at_liftoff_J / ledger.stored_J < 0.7


@pytest.mark.parametrize("damping", [0.0, 0.0657])
def test_centre_of_mass_is_in_free_fall_during_flight(nonlinear_problem, damping):
    problem = nonlinear_problem.with_updates({"jumper.damping_Ns_m": damping})
    result = tmpopt.simulate(problem)
    t = result.trajectory
    flight = t.time_s >= result.liftoff_time_s  # the lift-off instant and the flight
    M = result.m1_kg + result.m2_kg
    y = (result.m1_kg * t.y1_m + result.m2_kg * t.y2_m)[flight] / M
    v = (result.m1_kg * t.v1_m_s + result.m2_kg * t.v2_m_s)[flight] / M
    tau = t.time_s[flight] - result.liftoff_time_s
    g = problem.jumper.g
    ballistic = y[0] + v[0] * tau - 0.5 * g * tau**2
    assert np.max(np.abs(y - ballistic)) < 1e-8
    # The centre-of-mass apex is the ballistic one.
    assert result.max_com_height_m == pytest.approx(y[0] + v[0] ** 2 / (2 * g), abs=1e-9)


def test_liftoff_happens_when_the_bellow_pulls_with_the_lower_weight(nonlinear_problem):
    result = tmpopt.simulate(nonlinear_problem)
    model = JumpModel.from_problem(nonlinear_problem)
    prejump = result.trajectory.phase == "prejump"
    assert result.trajectory.time_s[prejump][-1] == result.liftoff_time_s
    h = result.trajectory.y2_m[prejump][-1]
    F = float(forcelaw.force(h / model.full_height, model.geometry, model.crease))
    assert F == pytest.approx(-model.m1 * model.g, rel=1e-8)


def test_event_times_converge_with_tolerance(nonlinear_problem):
    model = JumpModel.from_problem(nonlinear_problem)
    results = [
        simulate_model(model, SimulationSettings(rtol=rtol, atol=rtol * 1e-2))
        for rtol in (1e-8, 1e-11, 1e-13)  # 1e-11: the default
    ]
    coarse, medium, fine = results
    for key in ("liftoff_time_s", "landing_time_s"):
        assert abs(getattr(medium, key) - getattr(fine, key)) < 1e-9
        assert abs(getattr(coarse, key) - getattr(fine, key)) < 1e-6
    assert abs(medium.clearance_m - fine.clearance_m) < 1e-8


def test_full_extension_is_a_reported_failure(linear_problem):
    # Compressed to 0.110 m the linear TMP stores so much energy that the bellow reaches
    # h = N d in flight, where the model stops holding; it must not take a real part.
    problem = linear_problem.with_updates({"compression": {"displacement_m": 0.110}})
    result = simulate_model(JumpModel.from_problem(problem))
    assert not result.success and result.status == "full_extension"
    with pytest.raises(tmpopt.SolveError, match="full extension"):
        tmpopt.simulate(problem)


def test_too_heavy_an_upper_mass_does_not_jump(nonlinear_problem):
    problem = nonlinear_problem.with_updates({"jumper.attached_mass_kg": [0.0177, 2.0]})
    result = simulate_model(JumpModel.from_problem(problem))
    assert result.status == "no_jump" and "weight" in result.message


def test_summary_frame_has_documented_columns(nonlinear_result):
    frame = nonlinear_result.to_frame()
    for column in (
        "airtime_s",
        "clearance_m",
        "liftoff_time_s",
        "max_com_height_m",
        "stored_energy_J",
    ):
        assert column in frame.columns
    traj = nonlinear_result.trajectory.to_frame()
    assert list(traj.columns) == ["time_s", "y1_m", "y2_m", "v1_m_s", "v2_m_s", "force_N", "phase"]
    assert np.all(np.diff(traj["time_s"]) > 0)
    assert (traj["y1_m"] >= -1e-9).all()


def test_energy_is_conserved_where_the_jump_crosses_the_fold_limits_many_times():
    # Found by the property test before the simulator restarted at the fold-limit kinks of
    # the force law: one DOP853 step across theta_M = 70 deg lost 1.8e-6 of the energy.
    geometry = forcelaw.Geometry(
        9, 0.02361444305387889, 0.03007426706145723, 0.02361444305387889, 0.02, 0.6343130981293016
    )
    crease = forcelaw.Crease(0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70))
    m1, m2 = geo.end_masses(geometry, (0.017713, 0.017615), 0.000127, 1383.9952, 1.0)
    model = JumpModel(
        geometry=geometry,
        crease=crease,
        m1=float(m1),
        m2=float(m2),
        damping=0.0,
        g=9.81,
        compression=float(geo.compression_from_folding_ratio(geometry, crease.theta_M0, 0.75)),
    )
    for atol in (1e-13, 2e-13, 5e-14):  # the error used to depend on such details
        result = simulate_model(model, SimulationSettings(atol=atol))
        assert result.success
        energy = mechanical_energy(model, result.trajectory)
        # The property test's bound; this design broke it (1.8e-6) before the restarts.
        assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-6


def test_cuts_at_kinks_keep_the_solution_and_always_progress():
    # x'' = -x from x = 1: x = cos t, with kinks at +-0.5 and just inside the turning
    # points.
    import casadi as ca

    from tmpopt.numerics.integrator import Step, dop853_stepper, integrate
    from tmpopt.numerics.integrator.dense_output import Dense

    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    rhs = ca.Function("oscillator", [x, p], [ca.vertcat(x[1], -x[0])])
    kinks = (0, 1, 2, 3)
    events = ca.Function("kinks", [x, p], [ca.vertcat(*[x[0] - p[k] for k in kinks])])
    stepper = dop853_stepper(rhs, events, "oscillator_step", (), kinks)
    values = np.array([-0.999999, -0.5, 0.5, 0.999999])
    step = Step(stepper, values, 1e-11, 1e-13)
    x0 = np.array([1.0, 0.0])
    path = integrate(
        step, x0, 0.0, 20.0, x0[0] - values, [], list(kinks), lambda z: np.array([z[1], -z[0]])
    )
    assert path.t_end == 20.0 and path.stopped_by is None
    # Each of the 13 crossings of x = +-0.5 before t = 20 (cos t = 0.5 at pi/3 + 2 pi k and
    # 5 pi/3 + 2 pi k, -0.5 at 2 pi/3 + 2 pi k and 4 pi/3 + 2 pi k) ended a step on the
    # kink, to the last digits of x. (Near the turning points a step can cross +-0.999999
    # twice; a sign test cannot see that, as in any event detection on step ends.)
    halves = [z[0] for z in path.states if np.min(np.abs(np.abs(z[0]) - 0.5)) < 1e-12]
    assert len(halves) == 13
    times = np.linspace(0.0, 20.0, 401)
    dense = Dense(lambda: stepper, values, 1e-11, 1e-13, path)
    assert np.max(np.abs(dense(times)[0] - np.cos(times))) < 1e-9


def test_a_design_compressed_flat_scores_nan_instead_of_crashing_the_screening():
    """A wide, short-celled design of benchmarks/design_problems/wide_clearance.yaml that
    its 0.1 m compression folds flat (found by sampling the bounds): the ballistic stand-in
    of ``tmpopt solve --quick`` integrated it anyway, its step size underflowed and the
    command died with an internal error. Now both it and the simulator refuse it."""
    import math

    from tmpopt.model.design import Design
    from tmpopt.numerics.dynamics import FOLDED_FLAT_S
    from tmpopt.numerics.simulate import JumpModel, ballistic_scores, simulate_model

    problem = tmpopt.load_problem("benchmarks/design_problems/wide_clearance.yaml")
    design = Design(c=0.060639219190295655, d=0.015547500844401057, l=0.03507753867670489,
                    m=0.019324652044110192, alpha_deg=57.63072881683192)  # fmt: skip
    model = JumpModel.from_design(problem, 6, design)
    assert all(math.isnan(v) for v in ballistic_scores(model))
    assert model.rest_height - model.compression <= FOLDED_FLAT_S * model.full_height
    result = simulate_model(model)
    assert not result.success and result.status == "over_compressed"


def test_compiled_batches_take_the_same_steps_as_the_python_loop():
    """The oscillator of the test above, with kinks and a non-terminal event (the turning
    points): the batched loop stops for every kink and locates every event as the Python
    loop does, to the last bit of every point."""
    import casadi as ca

    from tmpopt.numerics.compiled_cache import native
    from tmpopt.numerics.integrator import EventSpec, Step, dop853_stepper, integrate
    from tmpopt.numerics.integrator.compiled_loop import Batch, batch_stepper, event_locator

    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    rhs = ca.Function("oscillator", [x, p], [ca.vertcat(x[1], -x[0])])
    turns = (EventSpec("turn", 0, 0),)
    kinks = (1, 2, 3, 4)
    g = ca.Function("g", [x, p], [ca.vertcat(x[1], *[x[0] - p[k - 1] for k in kinks])])
    stepper = dop853_stepper(rhs, g, "oscillator_events_step", turns, kinks)
    values = np.array([-0.999999, -0.5, 0.5, 0.999999])
    x0 = np.array([1.0, 0.0])
    g0 = np.concatenate([[0.0], x0[0] - values])

    def run(batch):
        step = Step(stepper, values, 1e-11, 1e-13)
        return integrate(
            step, x0, 0.0, 20.0, g0, list(turns), list(kinks),
            lambda z: np.array([z[1], -z[0]]), batch=batch,
        )  # fmt: skip

    python = run(None)
    batched = run(Batch(batch_stepper(stepper, turns, kinks), values, 1e-11, 1e-13, 2, 5))
    # The events located by the compiled Illinois iterations instead of Python's.
    locator = native(event_locator(stepper))
    located = run(Batch(batch_stepper(stepper, turns, kinks), values, 1e-11, 1e-13, 2, 5, locator))
    assert len(located.events["turn"]) == 6
    for (t_c, x_c), (t_p, x_p) in zip(located.events["turn"], batched.events["turn"], strict=True):
        assert t_c == t_p and np.array_equal(x_c, x_p)
    assert located.times == batched.times
    assert python.times == batched.times
    assert np.array_equal(np.array(python.states), np.array(batched.states))
    # cos t turns at k pi: 6 turns in (0, 20], each located in both.
    assert len(python.events["turn"]) == 6
    assert [t for t, _ in python.events["turn"]] == [t for t, _ in batched.events["turn"]]
    assert [t for t, _ in python.events["turn"]] == pytest.approx(
        [k * math.pi for k in range(1, 7)], abs=1e-9
    )


@pytest.mark.parametrize("settings", ["verify", "fit", "screen"])
def test_batched_jumps_equal_the_python_loop_across_the_design_bounds(settings):
    """Latin-hypercube designs of the Table 2.2 bounds at N = 6..10, damped, simulated at
    the verification, calibration and screening tolerances (with and without the kink
    restarts): the batched integrator's jumps are the Python loop's, bit for bit."""
    from tmpopt.design.search.starts import start_designs
    from tmpopt.numerics import simulate as sim
    from tmpopt.numerics.jumpmodel import SimulationSettings

    chosen = {
        "verify": SimulationSettings(),
        "fit": SimulationSettings(rtol=1e-10, atol=1e-12, restart_at_kinks=True),
        "screen": SimulationSettings(rtol=1e-8, atol=1e-10, restart_at_kinks=False),
    }[settings]
    problem = tmpopt.load_problem(Path(__file__).parents[1] / "problems" / "thesis_optimum.yaml")
    problem = problem.with_updates({"jumper.damping_Ns_m": 0.05})
    designs = start_designs(problem, 5, seed=11)
    completed = 0
    for N, design in zip(range(6, 11), designs, strict=True):
        model = sim.JumpModel.from_design(problem, N, design)
        results = []
        for batched in (False, True):
            sim.BATCHED = batched
            try:
                results.append(sim.simulate_model(model, chosen))
            finally:
                sim.BATCHED = True
        python, fast = results
        assert python.status == fast.status
        for name in ("airtime_s", "clearance_m", "max_fold_state", "liftoff_time_s"):
            assert getattr(python, name) == getattr(fast, name) or (
                math.isnan(getattr(python, name)) and math.isnan(getattr(fast, name))
            )
        if python.success:
            completed += 1
            assert python.trajectory.to_frame().equals(fast.trajectory.to_frame())
    assert completed >= 4


def test_continuous_extension_is_of_order_seven_on_the_harmonic_oscillator():
    """DOP853's continuous extension over one step of x'' = -x from (1, 0): halving the
    step divides the error inside it by 2^8 (local error of order 8, an interpolant of
    order 7), against the exact cos/sin."""
    import casadi as ca

    from tmpopt.numerics.integrator.dense_output import dop853_interpolant

    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    coefficients = dop853_interpolant(ca.Function("oscillator", [x, p], [ca.vertcat(x[1], -x[0])]),
                                      "oscillator_interpolant")  # fmt: skip

    def error(h, theta):
        F = np.array(coefficients([1.0, 0.0], h, 0.0))
        y = np.zeros(2)
        for i in range(6, -1, -1):
            y = (y + F[:, i]) * (theta if (6 - i) % 2 == 0 else 1 - theta)
        exact = np.array([math.cos(theta * h), -math.sin(theta * h)])
        return np.max(np.abs(y + [1.0, 0.0] - exact))

    for theta in (0.3, 0.5, 0.9):
        ratio = error(0.5, theta) / error(0.25, theta)
        assert 2**7.5 < ratio < 2**8.5, (theta, ratio)
        assert error(0.25, theta) < 2e-11


def test_interpolated_states_agree_with_the_step_dense_output(nonlinear_result):
    """The continuous extension of a jump's accepted steps agrees with the dense output
    that takes one step to each time, to well within the steps' tolerance-level error
    (measured on the thesis problem: 5e-9 m, 2.4e-6 m/s); at the accepted points both
    give the path's own states."""
    result = nonlinear_result
    times = np.linspace(0.0, result.landing_time_s, 3001)
    stepped, interpolated = result.states_at(times), result.states_at(times, interpolate=True)
    for key in ("y1_m", "y2_m"):
        np.testing.assert_allclose(interpolated[key], stepped[key], rtol=0, atol=2e-8)
    for key in ("v1_m_s", "v2_m_s"):
        np.testing.assert_allclose(interpolated[key], stepped[key], rtol=0, atol=1e-5)
    flight = result.dense[1]
    at_points = flight.interpolate(flight.times[:-1])
    np.testing.assert_allclose(at_points, flight.states[:-1].T, rtol=1e-14, atol=1e-14)


def test_a_failed_compilation_leaves_the_function_as_it_is_and_nothing_in_the_cache(
    tmp_path, monkeypatch
):
    """A compiler that writes part of its output and fails: the function comes back
    uncompiled, computing the same numbers, and the cache holds no partial file."""
    import casadi as ca

    from tmpopt.numerics import compiled_cache

    failing = tmp_path / "failing-cc"
    failing.write_text(
        '#!/bin/sh\nfor a; do [ "$p" = -o ] && echo partial > "$a"; p=$a; done\nexit 1\n'
    )
    failing.chmod(0o755)
    cache = tmp_path / "cache"
    monkeypatch.setenv("TMPOPT_CACHE_DIR", str(cache))
    monkeypatch.setenv("CC", str(failing))
    compiled_cache.compiler.cache_clear()
    try:
        x = ca.SX.sym("x")
        function = ca.Function("failing_compile_check", [x], [ca.sin(x) * x])
        result = compiled_cache.native(function)
    finally:
        compiled_cache.compiler.cache_clear()
    assert result is function
    assert float(result(0.3)) == math.sin(0.3) * 0.3
    assert list(cache.iterdir()) == []
