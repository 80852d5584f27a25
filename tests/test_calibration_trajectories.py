"""Calibration against videos made as a camera records them (tests/independent/bench.py):
jumps integrated by SciPy's LSODA from the Appendix A force law, frames on the camera's
clock with some at rest before a release between two frames, marker offsets on both
masses, 2 % of the frames dropped, 0.5 mm of tracking noise (a resting mass reads below
the ground), frames after the landing."""

from __future__ import annotations

import numpy as np
import pytest

import tmpopt
from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.fitters import fitter_for
from tmpopt.calibration.selection import select_effects
from tmpopt.calibration.shooting import SUBSTEPS

from .calibration_checks import assert_recovered, assert_selected, video_truth
from .conftest import PROBLEMS
from .independent import bench
from .independent.bench import NONLINEAR, WIDE, Effects

NOISE_M = 0.5e-3


@pytest.fixture(scope="module")
def nonlinear():
    """The nonlinear jumper of the jump experiments, released from 0.110 m."""
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper_110mm.yaml")


@pytest.fixture(scope="module")
def wide():
    """A third design of Table 2.2 (N = 7, alpha = 40 deg), released from 0.090 m."""
    return tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml").with_updates(
        {
            "name": "wide",
            "tmp": {"N": 7, "c": 0.03, "d": 0.03, "l": 0.038, "m": 0.03, "alpha_deg": 40},
            "crease.kM_hat": 0.03,
            "crease.kS_hat": 0.07,
            "compression": {"displacement_m": 0.090},
        }
    )


def test_viscous_damping_and_every_nuisance_are_recovered_from_a_video(nonlinear, tmp_path):
    _, truth = bench.video_trajectories(
        NONLINEAR, tmp_path / "video.csv", effects=Effects(viscous=0.0657), seed=2
    )
    data = read_measurements(tmp_path / "video.csv")
    selection = select_effects(nonlinear, data, workers=2)
    assert_selected(selection, "viscous_damping", NOISE_M)
    final = selection.final
    assert_recovered(final, {"C": 0.0657})
    nuisances = video_truth(truth, final)
    assert len(nuisances) == 4
    assert_recovered(final, nuisances, relative=None)


def test_hysteresis_is_found_in_another_design(wide, tmp_path):
    _, truth = bench.video_trajectories(
        WIDE, tmp_path / "video.csv", compressions_m=(0.090,), effects=Effects(eta=0.1), seed=3
    )
    selection = select_effects(wide, read_measurements(tmp_path / "video.csv"), workers=2)
    assert_selected(selection, "hysteresis", NOISE_M)
    assert_recovered(selection.final, {"eta": 0.1})
    assert_recovered(selection.final, video_truth(truth, selection.final), relative=None)


def test_a_clean_video_gets_no_effect_and_its_nuisances(wide, tmp_path):
    _, truth = bench.video_trajectories(
        WIDE, tmp_path / "clean.csv", compressions_m=(0.090,), seed=6
    )
    selection = select_effects(wide, read_measurements(tmp_path / "clean.csv"), workers=2)
    assert_selected(selection, None, NOISE_M)
    assert_recovered(selection.final, video_truth(truth, selection.final), relative=None)


def test_noise_below_the_ground_and_beyond_full_extension_is_fitted_and_counted(tmp_path):
    """The Table 3.4 linear jumper bounces within a millimetre of full extension: with
    0.5 mm of noise its measured bellow height crosses N d, and the lower mass reads
    below the ground while it rests. Nothing is refused; both are counted."""
    from tmpopt.cli import main

    problem = tmpopt.load_problem(PROBLEMS / "linear_jumper.yaml").with_updates(
        {"compression": {"displacement_m": 0.090}}
    )
    table, truth = bench.video_trajectories(
        bench.LINEAR, tmp_path / "video.csv", compressions_m=(0.090,), offsets_m=0.0, seed=19
    )
    # This seed's noise carries 3 frames beyond N d = 172.8 mm (seeds 0-29: only 19 and 21).
    assert (table.y1_m < 0).any() and (table.y2_m - table.y1_m > 8 * 0.0216).sum() >= 2
    data = read_measurements(tmp_path / "video.csv")
    fit = fitter_for(data).fit(problem, data)
    # A least-squares fit of a model family that holds the truth ends at most at the
    # truth's residual on the same frames, unless its integration is too coarse: at 4
    # Runge-Kutta steps per frame the bounce at s = 0.998 misfit a clean video of this
    # jumper (seed 1 of the matrix) by 0.96 mm rms against 0.51 mm at the truth.
    jump = bench.simulate_jump(bench.LINEAR, 0.090)
    y1, y2 = jump["state"](table.time_s.to_numpy() - truth[0]["release_time"])
    truth_residual = np.r_[table.y1_m - y1, table.y2_m - y2]
    mask = np.isfinite(fit.residual)
    assert mask.sum() > 300
    truth_rmse = float(np.sqrt(np.mean(truth_residual[mask] ** 2)))
    assert fit.rmse <= truth_rmse * (1 + 1e-3), (fit.rmse, truth_rmse)
    assert fit.solution["substeps"] > SUBSTEPS  # the check asked for finer steps
    notes = " ".join(fit.notes)
    assert "below the ground" in notes and "beyond full extension" in notes
    assert main(["check-data", str(tmp_path / "video.csv")]) == 0


def test_air_drag_is_outside_the_library_and_said_so(nonlinear, tmp_path):
    bench.video_trajectories(NONLINEAR, tmp_path / "drag.csv", effects=Effects(drag=0.02), seed=7)
    selection = select_effects(nonlinear, read_measurements(tmp_path / "drag.csv"), workers=2)
    assert not selection.consistent_with_noise
    assert any(
        n.kind in ("not_noise_outside_library", "not_noise_undecided") for n in selection.notes
    )


def test_a_held_out_trial_is_predicted_from_its_own_rest(nonlinear, tmp_path, monkeypatch):
    bench.video_trajectories(
        NONLINEAR, tmp_path / "two.csv", compressions_m=(0.110, 0.100), seed=8,
        effects=Effects(viscous=0.0657),
    )  # fmt: skip
    data = read_measurements(tmp_path / "two.csv")
    fitter = fitter_for(data)
    from tmpopt.calibration.effects import LIBRARY

    full = fitter.fit(nonlinear, data, (LIBRARY["viscous_damping"],))
    held_out = (data.frame.trial == 1).to_numpy()
    fold = fitter.fit(
        nonlinear, data, (LIBRARY["viscous_damping"],), fit_rows=~held_out, covariance=False,
        warm=full.solution,
    )  # fmt: skip
    predicted = fold.residual[fitter.value_rows(data, held_out)]
    # A prediction from the measured rest alone, with the marker offsets guessed equal: a
    # few millimetres, not the metres of a model that does not know the trial.
    assert abs(predicted[~(predicted != predicted)]).max() < 0.015
    # The fold's warm solver reuses the cold solver's derivative functions; one that
    # derives its own (nlpsol's default) must give the same fold to the bit.
    import casadi as ca

    from tmpopt.calibration.shooting import ShootingNLP
    from tmpopt.numerics import ipopt

    def own_derivatives(nlp):
        options = dict(nlp.options)
        options["ipopt"] = {**options["ipopt"], **ipopt.WARM_START}
        return ca.nlpsol("own_derivatives", "ipopt", nlp.problem, options)

    monkeypatch.setattr(ShootingNLP, "warm_solver", property(own_derivatives))
    again = fitter.fit(
        nonlinear, data, (LIBRARY["viscous_damping"],), fit_rows=~held_out, covariance=False,
        warm=full.solution,
    )  # fmt: skip
    assert np.array_equal(again.residual, fold.residual, equal_nan=True)


def test_the_compiled_fit_step_and_its_hessian_are_the_written_out_runge_kutta(nonlinear):
    """The fit's steps are one compiled Runge-Kutta step called ``substeps`` times; the
    same steps written out in one SX function (the path without a C compiler) give the
    same state and the same second derivatives, which the fit's exact Hessian is made of."""
    import casadi as ca

    from tmpopt.calibration.effects import LIBRARY
    from tmpopt.calibration.jump_dynamics import JumpDynamics, _rk4

    dynamics = JumpDynamics(nonlinear, [LIBRARY["viscous_damping"]])
    n_q = len(dynamics.layout)
    for phase in ("prejump", "flight"):
        step = dynamics.step_tau(phase, 8)
        z, q, length = ca.SX.sym("z", 3), ca.SX.sym("q", n_q), ca.SX.sym("L")
        written = _rk4(dynamics.rhs_tau[phase], z, q, length / 8, 8)
        zm, qm, lm = ca.MX.sym("z", 3), ca.MX.sym("q", n_q), ca.MX.sym("L")
        weights = np.array([0.3, -1.7, 2.1])  # a multiplier of the three defects
        stepped = step(zm, qm, lm)
        hessian_mx = ca.hessian(ca.dot(weights, stepped), ca.vertcat(zm, qm, lm))[0]
        compiled = ca.Function("c", [zm, qm, lm], [stepped, hessian_mx])
        hessian_sx = ca.hessian(ca.dot(weights, written), ca.vertcat(z, q, length))[0]
        reference = ca.Function("r", [z, q, length], [written, hessian_sx])
        point = (np.array([0.6, -2.0, 0.0]), dynamics.layout.start, 3.0e-3)
        state, hessian = (np.asarray(v) for v in compiled(*point))
        state_ref, hessian_ref = (np.asarray(v) for v in reference(*point))
        assert np.abs(state - state_ref).max() <= 1e-14 * np.abs(state_ref).max()
        scale = np.abs(hessian_ref).max()
        assert scale > 0
        assert np.abs(hessian - hessian_ref).max() <= 1e-11 * scale


@pytest.mark.parametrize(
    ("m", "n", "rank"),
    [(120, 121, 120), (123, 120, 120), (120, 121, 118)],
    ids=["wide", "tall", "rank-deficient"],
)
def test_an_ill_conditioned_sensitivity_is_the_least_squares_minimum_norm_one(m, n, rank):
    """Active rows and dependent variables that do not match (a free event time, active
    inequalities besides the equalities, a rank-deficient set), condition 2e5 as in a
    video fit: the total Jacobian is J_par - J_dep pinv(A_dep) A_par, the implicit-function
    derivative with the least-squares, minimum-norm sensitivity, written out."""
    from tmpopt.numerics.estimation import total_jacobian

    rng = np.random.default_rng(5)
    k = 3  # parameters
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(n, n)))
    singular = np.zeros(min(m, n))
    singular[:rank] = np.logspace(0.0, -5.3, rank)
    A_dep = U[:, : singular.size] @ np.diag(singular) @ V[:, : singular.size].T
    # Consistent right-hand sides (the constraints hold at a solution).
    A_par = A_dep @ rng.normal(size=(n, k))
    J_dep, J_par = rng.normal(size=(40, n)), rng.normal(size=(40, k))
    G = total_jacobian(np.hstack([J_par, J_dep]), np.hstack([A_par, A_dep]), range(k),
                       range(k, k + n))  # fmt: skip
    expected = J_par - J_dep @ np.linalg.pinv(A_dep) @ A_par
    assert np.abs(G - expected).max() <= 1e-8 * np.abs(expected).max()


def test_a_second_pass_never_repeats_a_start_already_solved(monkeypatch):
    """A misfitting fit gets two more passes: from its own optimum and from the moved
    parameters reflected about the start. An effect that left its bound at 0 reflects
    back onto that bound, i.e. onto the start already solved: that pass is skipped (the
    solve is deterministic, so it could only repeat the first one)."""
    from types import SimpleNamespace

    from tmpopt.calibration import trajectories

    layout = SimpleNamespace(lower=np.array([0.5, 0.0]), upper=np.array([2.0, 1.0]))
    declared = np.array([1.0, 0.0])  # kM_scale 1, an effect parameter at its bound 0
    starts = [("the declared model", declared), ("the measured heights", ("data", declared))]
    monkeypatch.setattr(trajectories, "_worth_a_second_pass", lambda *args: True)

    def passes(optimum):
        """The starts solved when every solve ends at ``optimum``, the first the best."""
        solved_from = []

        def solve(problem, effects, dynamics, layout_, trials, rows, noise, q):
            solved_from.append(np.array(q).tolist())
            return (float(len(solved_from)), SimpleNamespace(n_q=2), np.array(optimum))

        monkeypatch.setattr(trajectories, "solve_from_start", solve)
        best = trajectories._best_of_starts(None, (), None, layout, [], None, 1e-3, starts)
        assert best[0] == 1.0
        return solved_from

    # the reflection (1, -0.3) clips to (1, 0), the declared start: not solved again
    assert passes([1.0, 0.3]) == [[1.0, 0.0], [1.0, 0.3]]
    # a reflection that lands elsewhere is solved: kM_scale at 1.2 reflects to 0.8
    assert passes([1.2, 0.3]) == [[1.0, 0.0], [1.2, 0.3], [0.8, 0.0]]
