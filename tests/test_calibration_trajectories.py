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
from tmpopt.calibration.trajectory.shooting import MAX_SUBSTEPS, SUBSTEPS
from tmpopt.calibration.trajectory.solve import STEP_ERROR_NOISES, trajectory_nlp
from tmpopt.calibration.trajectory.step_accuracy import interval_errors
from tmpopt.calibration.trajectory.trials import tracking_noise

from .calibration_checks import assert_recovered, assert_selected, video_truth
from .conftest import PROBLEMS
from .derivative_checks import assert_assembled_equal_casadis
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
    # The check asked for finer steps at the bounce, and only there: most frame
    # intervals keep the first count.
    counts = np.concatenate(fit.solution["substeps"])
    assert counts.max() > SUBSTEPS and np.mean(counts == SUBSTEPS) > 0.5, np.bincount(counts)
    # ... and with them every checked interval is within a tenth of the noise, integrated
    # again with 64 steps in time (or has the most substeps there are).
    nlp = trajectory_nlp(
        problem, (), fit.solution["keys"], tracking_noise(data), fit.solution["substeps"]
    )
    errors = np.concatenate(interval_errors(nlp, fit.solution["w"]))
    checked = ~np.isnan(errors) & (np.concatenate(nlp.steps) < MAX_SUBSTEPS)
    assert checked.sum() > 100
    assert errors[checked].max() <= STEP_ERROR_NOISES * tracking_noise(data)
    # A fold of cross-validation starts from the fit and keeps its steps, even steps that
    # fall short (folds that refined them again took 500 iterations each to no optimum on
    # a light jumper): from the fit at 4 steps everywhere, which the check refines, it
    # stays at 4.
    folds = fitter_for(data).folds(data)
    coarse = {**fit.solution, "substeps": SUBSTEPS}
    fold = fitter_for(data).fit(
        problem, data, fit_rows=~folds.held_out[0], covariance=False, warm=coarse
    )
    assert fold.solution["substeps"] == SUBSTEPS
    assert np.isfinite(fold.rss) and fold.rss < fit.rss  # fewer frames fitted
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
    # Its folds leave a trial out, whose nuisances are then guesses: solved, never
    # linearized (tmpopt.calibration.trajectory.held_out).
    assert fitter.linearized_held_out(nonlinear, data, full, fitter.folds(data)) is None
    # A prediction from the measured rest alone, with the marker offsets guessed equal: a
    # few millimetres, not the metres of a model that does not know the trial.
    assert abs(predicted[~(predicted != predicted)]).max() < 0.015
    # The fold's warm solver reuses the cold solver's assembled derivative functions
    # (tmpopt.calibration.trajectory.shooting_points); one that derives its own from the NLP
    # with the steps written in (nlpsol's default) must give the same fold: the same to rounding,
    # since the two are the same derivatives summed in another order (measured: 2.9e-16 m
    # on residuals of 1.2e-2 m; a wrong entry moves the optimum by far more).
    import casadi as ca

    from tmpopt.calibration.trajectory.shooting import ShootingNLP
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
    assert np.array_equal(np.isnan(again.residual), np.isnan(fold.residual))
    scale = np.nanmax(abs(fold.residual))
    assert np.nanmax(abs(again.residual - fold.residual)) <= 1e-12 * scale


def test_the_compiled_fit_step_and_its_hessian_are_the_written_out_runge_kutta(nonlinear):
    """The fit's steps are one compiled Runge-Kutta step called ``substeps`` times; the
    same steps written out in one SX function (the path without a C compiler) give the
    same state and the same second derivatives, which the fit's exact Hessian is made of."""
    import casadi as ca

    from tmpopt.calibration.effects import LIBRARY
    from tmpopt.calibration.trajectory.jump_dynamics import JumpDynamics, rk4_step

    dynamics = JumpDynamics(nonlinear, [LIBRARY["viscous_damping"]])
    n_q = len(dynamics.layout)
    for phase in ("prejump", "flight"):
        step = dynamics.step_tau(phase, 8)
        z, q, length = ca.SX.sym("z", 3), ca.SX.sym("q", n_q), ca.SX.sym("L")
        written = rk4_step(dynamics.rhs_tau[phase], z, q, length / 8, 8)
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


def test_the_assembled_fit_derivatives_equal_casadis_of_the_nlp_with_the_steps_written_in(
    wide,
):
    """Two trials of unequal length and events, a model whose masses and stiffness move
    with its parameters (distributed mass, viscous damping): at an arbitrary point (off the
    dynamics, so that every multiplier counts) the assembled Jacobian, Hessian of the
    Lagrangian, gradient and constraints equal CasADi's derivatives of the same NLP with
    every frame interval's steps written into its MX graph, to rounding; and the assembled
    sparsity holds every nonzero of CasADi's."""
    from tmpopt.calibration.effects import LIBRARY
    from tmpopt.calibration.trajectory import shooting_points
    from tmpopt.calibration.trajectory.jump_dynamics import JumpDynamics
    from tmpopt.calibration.trajectory.shooting import ShootingNLP, TrialFrames

    dynamics = JumpDynamics(wide, [LIBRARY["viscous_damping"], LIBRARY["distributed_mass"]])
    two_trials = [
        TrialFrames(np.arange(40) / 240.0, rest=5, liftoff=16),
        TrialFrames(0.7 + np.arange(31) / 240.0, rest=2, liftoff=9),
    ]
    # The second NLP reuses the first's compiled interval functions (other frames, another
    # frame interval, other events): its derivatives must be its own.
    one_trial = [TrialFrames(np.arange(28) / 300.0, rest=3, liftoff=7)]
    for trials in (two_trials, one_trial):
        hits = shooting_points.template.cache_info().hits
        nlp = ShootingNLP(dynamics, trials, NOISE_M, substeps=4)
        if trials is one_trial:
            assert shooting_points.template.cache_info().hits == hits + 2
        _check_assembled_derivatives(nlp, dynamics, trials)
    # Substeps per frame interval, as a fit refines them at the bounce: runs of 8 and 16
    # in both phases, the release's and the lift-off's intervals among them.
    plan = [np.full(t.times.size - 1, 4) for t in two_trials]
    plan[0][[5, 6, 7, 16, 17, 30, 31]] = (8, 8, 16, 16, 8, 16, 16)
    plan[1][[2, 9, 10, 11]] = (16, 8, 8, 16)
    nlp = ShootingNLP(dynamics, two_trials, NOISE_M, substeps=tuple(map(tuple, plan)))
    assert [list(s) for s in nlp.steps] == [list(s) for s in plan]
    _check_assembled_derivatives(nlp, dynamics, two_trials)


def _check_assembled_derivatives(nlp, dynamics, trials):
    rng = np.random.default_rng(5)
    x0 = np.zeros(nlp.n_w)
    x0[: nlp.n_q] = dynamics.layout.start * (1 + 0.1 * rng.standard_normal(nlp.n_q))
    for block, trial in zip(nlp.blocks, trials, strict=True):
        t = trial.times
        x0[block["h0"]], x0[block["off1"]], x0[block["off2"]] = 0.05, 0.002, -0.001
        x0[block["release"]] = t[trial.rest] + 0.3 / 240
        x0[block["liftoff"]] = t[trial.liftoff] + 0.6 / 240
        nodes = x0[block["nodes"]].reshape(-1, 2)
        nodes[:, 0] = rng.uniform(0.3, 1.3, len(nodes))
        nodes[:, 1] = rng.normal(0.0, 2.0, len(nodes))
        x0[block["nodes"]] = nodes.ravel()
        x0[block["lengths"]] = rng.uniform(0.5, 2.0, block["lengths"].stop - block["lengths"].start)
    p0 = rng.uniform(0.0, 0.1, nlp.n_p)
    lam_g = rng.standard_normal(nlp.n_equalities + nlp.n_inequalities)

    reference_g = assert_assembled_equal_casadis(nlp.pointwise, nlp.problem, x0, p0, lam_g)

    # The constraints as the docstring of tmpopt.calibration.trajectory.shooting states them,
    # step by step from the model's own compiled steps: the check that every interval's point
    # reads its own node, length and parameters (which the written-in NLP shares).
    q0, full = x0[: nlp.n_q], dynamics.full_height

    def step(phase, theta_v, length, count):
        stepped = dynamics.step_tau(phase, int(count))(np.r_[theta_v, 0.0], q0, length * nlp.frame)
        return np.asarray(stepped).ravel()

    equalities, inequalities = [], []
    for block, trial, counts in zip(nlp.blocks, trials, nlp.steps, strict=True):
        t, r, a = trial.times, trial.rest, trial.liftoff
        nodes, lengths = x0[block["nodes"]].reshape(-1, 2), x0[block["lengths"]]
        T_rel, T_lo = x0[block["release"]], x0[block["liftoff"]]
        z = step("prejump", [np.arcsin(x0[block["h0"]] / full), 0.0], lengths[0], counts[r])
        equalities.append(z - np.r_[nodes[0], t[r + 1] - T_rel])
        for k in range(r + 1, t.size - 1):
            if k != a:
                phase = "prejump" if k < a else "flight"
                z = step(phase, nodes[k - r - 1], lengths[k - r], counts[k])
                equalities.append(z - np.r_[nodes[k - r], t[k + 1] - t[k]])
            else:
                lift = step("prejump", nodes[a - r - 1], lengths[-2], counts[a])
                equalities.append([lift[2] - (T_lo - t[a])])
                z = step("flight", lift[:2], lengths[-1], counts[a])
                equalities.append(z - np.r_[nodes[a - r], t[a + 1] - T_lo])
        equalities.append(np.asarray(dynamics.reaction_c(lift[:2], q0)).ravel())
        inequalities += [np.asarray(dynamics.reaction_c(nodes[k - r - 1], q0)).ravel()
                         for k in range(r + 1, a + 1)]  # fmt: skip
    stated = np.concatenate(equalities + inequalities)
    assert np.abs(np.asarray(reference_g).ravel() - stated).max() <= 1e-13 * np.abs(stated).max()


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

    from tmpopt.calibration.trajectory import fit as trajectories

    layout = SimpleNamespace(lower=np.array([0.5, 0.0]), upper=np.array([2.0, 1.0]))
    declared = np.array([1.0, 0.0])  # kM_scale 1, an effect parameter at its bound 0
    starts = [("the declared model", declared), ("the measured heights", ("data", declared))]
    monkeypatch.setattr(trajectories, "_worth_a_second_pass", lambda *args: True)

    def passes(optimum):
        """The starts solved when every solve ends at ``optimum``, the first the best."""
        solved_from = []

        def solve(problem, effects, dynamics, layout_, trials, rows, noise, q, patient=False):
            solved_from.append(np.array(q).tolist())
            return (float(len(solved_from)), SimpleNamespace(n_q=2), np.array(optimum))

        monkeypatch.setattr(trajectories, "solve_from_start", solve)
        best = trajectories.best_of_starts(None, (), None, layout, [], None, 1e-3, starts)
        assert best[0] == 1.0
        return solved_from

    # the reflection (1, -0.3) clips to (1, 0), the declared start: not solved again
    assert passes([1.0, 0.3]) == [[1.0, 0.0], [1.0, 0.3]]
    # a reflection that lands elsewhere is solved: kM_scale at 1.2 reflects to 0.8
    assert passes([1.2, 0.3]) == [[1.0, 0.0], [1.2, 0.3], [0.8, 0.0]]


def test_only_a_fit_of_its_own_gets_the_patient_last_start(monkeypatch):
    """Every start failing: a whole fit's last start (the measured heights) gets
    PATIENT_ITERATIONS, a fold of cross-validation (started from the full fit) does not."""
    from types import SimpleNamespace

    from tmpopt.calibration.trajectory import fit as trajectories
    from tmpopt.errors import SolveError

    layout = SimpleNamespace(lower=np.zeros(1), upper=np.ones(1))
    declared = np.array([0.5])
    whole = [("the declared model", declared), ("the measured heights", ("data", declared))]
    fold = [(trajectories.FULL_FIT, {"effects": ()}), *whole]

    def patience(starts):
        asked = []

        def solve(problem, effects, dynamics, layout_, trials, rows, noise, q, patient=False):
            asked.append(patient)
            raise SolveError("Maximum_Iterations_Exceeded")

        monkeypatch.setattr(trajectories, "solve_from_start", solve)
        with pytest.raises(SolveError, match="from the measured heights"):
            trajectories.best_of_starts(None, (), None, layout, [], None, 1e-3, starts)
        return asked

    assert patience(whole) == [False, True]
    assert patience(fold) == [False, False, False]


def test_an_event_ipopt_left_a_tolerance_short_of_its_frame_is_moved(nonlinear):
    """IPOPT stops short of an active bound by about its tolerance: a release 1.4e-8 of
    its frame interval before the next frame (6e-11 s at 240 frames/s, what a wide bellow's
    video fit ended at) is on the edge and moves one frame on, as the report calls it on
    its bound; a release a thousandth of the interval inside stays; a lift-off on the
    start of its interval moves one frame back."""
    from tmpopt.calibration.effects import LIBRARY
    from tmpopt.calibration.trajectory.jump_dynamics import JumpDynamics
    from tmpopt.calibration.trajectory.shooting import ShootingNLP, TrialFrames
    from tmpopt.numerics.estimation import BOUND_TOLERANCE

    dynamics = JumpDynamics(nonlinear, [LIBRARY["viscous_damping"]])
    times = 22.4 + np.arange(40) / 240.0
    nlp = ShootingNLP(dynamics, [TrialFrames(times, rest=15, liftoff=24)], NOISE_M)
    block, span = nlp.blocks[0], 1 / 240.0
    assert 1.4e-8 > BOUND_TOLERANCE / 10  # the case sits within the report's tolerance
    w = np.zeros(nlp.n_w)
    w[block["liftoff"]] = times[24] + 0.5 * span
    for inside, moved_to in ((1.4e-8, 16), (1e-3, None)):
        w[block["release"]] = times[16] - inside * span
        moved = nlp.moved_events(w)
        assert (moved[0].rest if moved else None) == moved_to
    w[block["release"]] = times[15] + 0.5 * span
    w[block["liftoff"]] = times[24] + 1e-8 * span
    (moved,) = nlp.moved_events(w)
    assert (moved.rest, moved.liftoff) == (15, 23)


# Seed 21406 is bench_calibrate_matrix's noise seed of that case: its declared model's own
# jump folds the bellow through flat in flight, a start at defects of 8.8e30, and the
# baseline failed from both starts (Restoration_Failed, then Maximum_Iterations_Exceeded)
# until the start went on on the data and the first placement's last iterate was kept.
@pytest.mark.parametrize("seed", [0, 21406])
def test_a_light_jumper_near_full_extension_gets_a_baseline_not_an_abort(tmp_path, seed):
    # The case: a linear-TMP video whose sheet mass rides half with the ends,
    # released from 0.100 m, so that the bellow bounces near full extension, with the
    # stiffness held. The declared model (the whole sheet mass at the ends) failed from
    # both its starts (Stalled_Iterate, Maximum_Iterations_Exceeded) and calibrate exited
    # 3. Its last start now has the patience a misfitting model needs: a misfit, reported.
    from tests.calibration_checks import bench_problem
    from tests.independent.bench import LINEAR

    bench.video_trajectories(
        LINEAR, tmp_path / "light.csv", effects=Effects(mass_share=0.5),
        compressions_m=(0.100,), seed=seed,
    )  # fmt: skip
    data = read_measurements(tmp_path / "light.csv")
    declared = bench_problem(
        LINEAR, **{"calibrate.free": [], "compression": {"displacement_m": 0.1}}
    )
    baseline = fitter_for(data).fit(declared, data)
    assert np.isfinite(baseline.rmse) and baseline.rmse > 10 * NOISE_M  # a misfit


def test_a_candidate_started_from_the_smaller_model_starts_on_its_jump_and_fits_as_cold(
    nonlinear, tmp_path
):
    """The selection starts each candidate from the current model's solution with the
    added effect at its null value. There the candidate's NLP must be the smaller model's
    jump exactly (the same residual and the same constraint values), and the fit from it
    must reach the optimum a cold fit reaches."""
    from tmpopt.calibration.effects import LIBRARY
    from tmpopt.calibration.trajectory.fit import extended_start, fit_trajectories
    from tmpopt.calibration.trajectory.solve import jump_dynamics, trajectory_nlp
    from tmpopt.calibration.trajectory.trials import tracking_noise

    bench.video_trajectories(
        NONLINEAR, tmp_path / "video.csv", effects=Effects(viscous=0.0657), seed=4
    )
    data = read_measurements(tmp_path / "video.csv")
    smaller = fit_trajectories(nonlinear, data, covariance=False).solution
    names = ("viscous_damping",)
    layout = jump_dynamics(nonlinear, names).layout
    start = extended_start(smaller, names, layout)
    noise = tracking_noise(data)
    old = trajectory_nlp(nonlinear, (), smaller["keys"], noise, smaller["substeps"])
    new = trajectory_nlp(nonlinear, names, start["keys"], noise, start["substeps"])
    assert new.n_w == old.n_w + 1 and start["w"].size == new.n_w
    p = old.data([{"weight": np.ones(b["weight"].stop - b["weight"].start),
                   "y1": np.zeros(b["y1"].stop - b["y1"].start),
                   "y2": np.zeros(b["y2"].stop - b["y2"].start)} for b in old.blocks])  # fmt: skip
    r_old = np.asarray(old.residual_fn(smaller["w"], p)[0]).ravel()
    r_new = np.asarray(new.residual_fn(start["w"], p)[0]).ravel()
    np.testing.assert_allclose(r_new, r_old, rtol=0, atol=1e-12)
    g_old = np.asarray(old.constraint_jacobian(smaller["w"], p)[0]).ravel()
    g_new = np.asarray(new.constraint_jacobian(start["w"], p)[0]).ravel()
    np.testing.assert_allclose(g_new, g_old, rtol=0, atol=1e-12)
    effects = [LIBRARY[n] for n in names]
    warm = fit_trajectories(nonlinear, data, effects, warm=smaller)
    cold = fit_trajectories(nonlinear, data, effects)
    i = warm.names.index("C")
    assert abs(warm.values[i] - cold.values[i]) < 0.1 * warm.ci95[i]
    assert warm.rss == pytest.approx(cold.rss, rel=1e-6)


def test_a_start_whose_jump_folds_through_flat_goes_on_on_the_data(monkeypatch):
    """The model's own jump is a start up to where it leaves the model's domain (the bellow
    through folded flat or past full extension, or not finite); the nodes from there on
    are the measured heights, so the start stays inside the domain."""
    from types import SimpleNamespace

    from tmpopt.calibration.trajectory import solve as trajectory_solve

    dynamics = SimpleNamespace(full_height=0.2)
    frames = 12
    measured = np.column_stack([np.linspace(0.05, 0.15, frames), np.full(frames, 0.3)])
    monkeypatch.setattr(trajectory_solve, "measured_states", lambda trial: measured)
    nodes = np.column_stack([np.linspace(0.05, 0.18, frames), np.ones(frames)])
    assert trajectory_solve.within_domain(nodes, None, dynamics) is nodes  # all inside
    broken = nodes.copy()
    broken[7, 0] = -0.8  # through folded flat at frame 7
    broken[9] = np.nan
    mixed = trajectory_solve.within_domain(broken, None, dynamics)
    np.testing.assert_array_equal(mixed[:7], nodes[:7])
    np.testing.assert_array_equal(mixed[7:], measured[7:])
