"""Calibration against tester logs made as a bench makes them (tests/independent/bench.py):
the Appendix A force law, an untared load cell, smooth turns of the crosshead, a clock
that does not start at zero, rates from 4 to 32 mm/s, three designs of Table 2.2."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import tmpopt
from tmpopt.calibration.data import compression_rates, read_measurements
from tmpopt.calibration.fitters import fitter_for
from tmpopt.calibration.notes import NUISANCE_LOOKALIKE
from tmpopt.calibration.selection import select_effects

from .calibration_checks import (
    assert_recovered,
    assert_selected,
    assert_valid_json,
    bench_problem,
)
from .conftest import PROBLEMS
from .independent import bench
from .independent.bench import LINEAR, NONLINEAR, WIDE, Effects

NOISE_N = 0.01


def test_the_linear_tmp_baseline_converges_on_clean_and_on_viscous_cycles(tmp_path):
    # The case: the linear TMP, 0.080 m at 4-32 mm/s, 0.01 N noise, an untared cell.
    problem = bench_problem(LINEAR)
    bench.tester_cycles(LINEAR, tmp_path / "clean.csv", force_offset_N=0.03, seed=11)
    clean = select_effects(problem, read_measurements(tmp_path / "clean.csv"), workers=2)
    assert_selected(clean, None, NOISE_N)
    assert "displacement_offset_m" not in clean.final.names  # the opt-in nuisance: not needed
    assert_recovered(clean.final, {"force_offset_N": 0.03}, relative=None)
    bench.tester_cycles(
        LINEAR,
        tmp_path / "viscous.csv",
        effects=Effects(viscous=20.0),
        force_offset_N=0.03,
        seed=12,
    )
    viscous = select_effects(problem, read_measurements(tmp_path / "viscous.csv"), workers=2)
    assert_selected(viscous, "viscous_damping", NOISE_N)
    assert_recovered(viscous.final, {"C": 20.0, "force_offset_N": 0.03})


CASES = {
    # effect: (design, calibrate.free, bench effects, truth [rad for angles])
    "hysteresis": (NONLINEAR, None, Effects(eta=0.05), {"eta": 0.05}),
    "coulomb_friction": (WIDE, None, Effects(friction=0.1), {"F_c": 0.1}),
    # Shifted fold limits and a plastic set look like a changed crease stiffness; with the
    # stiffness measured separately (free: []) they are told apart.
    "rest_angle": (NONLINEAR, [], Effects(rest_shift_deg=2.0), {"delta_theta_M0": math.radians(2)}),
}


@pytest.mark.parametrize("effect", list(CASES))
def test_an_undeclared_effect_is_found_in_bench_cycles(tmp_path, effect):
    bellow, free, effects, truth = CASES[effect]
    updates = {} if free is None else {"calibrate.free": free}
    problem = bench_problem(bellow, **updates)
    bench.tester_cycles(
        bellow, tmp_path / "log.csv", effects=effects, force_offset_N=-0.02, seed=21
    )
    selection = select_effects(problem, read_measurements(tmp_path / "log.csv"), workers=2)
    assert_selected(selection, effect, NOISE_N)
    assert_recovered(selection.final, {**truth, "force_offset_N": -0.02}, relative=None)
    assert_recovered(selection.final, truth)


def test_one_cycle_short_of_the_upper_limit_keeps_finite_intervals(tmp_path):
    """One cycle, an earlier fold-limit onset: the test never reaches theta_2, so its shift
    is reported as not identified and held, and every other interval stays finite; the
    held-out error comes from contiguous blocks of the one cycle."""
    problem = bench_problem(WIDE, **{"calibrate.free": []})
    effects = Effects(limit_shifts_deg=(-4.0, 0.0))
    bench.tester_cycles(WIDE, tmp_path / "one.csv", effects=effects, one_cycle=True, seed=31)
    data = read_measurements(tmp_path / "one.csv")
    selection = select_effects(problem, data, workers=2)
    assert selection.selected == ("fold_limit",)
    final = selection.final
    assert "delta_theta_2" in final.not_identified()
    assert "not identified" in final.ci_reason(final.names.index("delta_theta_2"))
    assert final.value("delta_theta_2") == 0.0  # held at its start
    assert_recovered(final, {"delta_theta_1": math.radians(-4.0)})
    assert (
        math.isfinite(selection.baseline_cv_rmse)
        and "contiguous blocks" in selection.cross_validation
    )


def test_one_cycle_pulled_beyond_rest_identifies_the_upper_limit(tmp_path):
    """The same bellow pulled 20.5 mm beyond rest (past theta_2 = 70 deg at 15.5 mm) at
    50 Hz: delta_theta_2 is estimated, its interval holds the true 0. The pull informs it
    only in the last of the five blocks of the held-out error; before the folds started
    from the full fit, the fold without that block moved the shift by 0.16 rad to fit the
    noise of the rest, the held-out error came out 0.070 N against the declared model's
    0.027, and the right effect was declined (seed 31)."""
    # The pull's tension outweighs the compression: the signs are declared, not detected.
    declared = bench_problem(WIDE, **{"calibrate.free": []})
    raw = declared.model_dump(mode="json")
    raw["data"] = {"tester": {"force_sign": 1, "displacement_sign": 1, "displacement_zero": 0}}
    problem = type(declared).model_validate(raw)
    bench.tester_cycles(WIDE, tmp_path / "pulled.csv", stroke_m=0.068, extension_m=0.0205,
                        rates_m_s=(0.008,), sample_hz=50.0, one_cycle=True,
                        effects=Effects(limit_shifts_deg=(-4.0, 0.0)), seed=31)  # fmt: skip
    data = read_measurements(tmp_path / "pulled.csv", problem.data)
    assert data.frame.displacement_m.min() == pytest.approx(-0.0205, abs=2e-4)
    selection = select_effects(problem, data, workers=2)
    assert selection.selected == ("fold_limit",)
    final = selection.final
    i = final.names.index("delta_theta_2")
    assert final.identification[i] == "estimated" and abs(final.values[i]) < final.ci95[i]
    assert_recovered(final, {"delta_theta_1": math.radians(-4.0)})


def test_the_report_is_strict_json_with_nulls_and_reasons(tmp_path):
    from tmpopt.cli import main

    bench.tester_cycles(
        WIDE, tmp_path / "one.csv", effects=Effects(limit_shifts_deg=(-4.0, 0.0)), one_cycle=True,
        seed=31,
    )  # fmt: skip
    problem_file = tmp_path / "wide.yaml"
    import yaml

    raw = bench_problem(WIDE, **{"calibrate.free": []}).model_dump(mode="json")
    problem_file.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    assert main(["calibrate", str(problem_file), str(tmp_path / "one.csv"), "--out", str(out)]) == 0
    report = assert_valid_json(out / "calibration.json")
    held = report["parameters"]["delta_theta_2"]
    assert held["ci95_half_width"] is None and "not identified" in held["ci95_reason"]
    assert report["nuisance"]["force_offset_N"]["ci95_half_width"] > 0
    models = pd.read_csv(out / "calibration.csv")
    assert not models.astype(str).apply(lambda c: c.str.contains("inf|nan", case=False)).any().any()


def test_a_displacement_zero_offset_is_estimated_when_asked(tmp_path):
    problem = bench_problem(NONLINEAR, **{"calibrate.nuisance": ["displacement_offset"]})
    bench.tester_cycles(NONLINEAR, tmp_path / "log.csv", displacement_offset_m=0.002, seed=41)
    data = read_measurements(tmp_path / "log.csv")
    fit = fitter_for(data).fit(problem, data)
    assert_recovered(fit, {"displacement_offset_m": 0.002})


PRELOADS = {
    # design, logged displacement minus true compression [m], log rate [Hz], seed: a
    # crosshead zeroed once the load cell reads a preload logs 0 a millimetre or two into
    # the stroke (negative); one zeroed early, before contact, logs 0 beyond it (positive).
    # (Seed 41 at 200 Hz fails the 1 % whiteness test with the true model and offset, on
    # every design alike, p = 0.007: the noise itself, the test's false-alarm rate.) Last,
    # whether a rest-angle shift fits as well (AICc within 10 of the offset's): at 20 Hz it
    # does, 2.3 above it; at 200 Hz it is 16 above, on the linear bellow 651.
    "nonlinear_preload_20Hz": (NONLINEAR, -0.0015, 20.0, 41, True),
    "nonlinear_early_zero_200Hz": (NONLINEAR, 0.002, 200.0, 43, False),
    "linear_preload_50Hz": (LINEAR, -0.0015, 50.0, 47, False),
}


@pytest.mark.parametrize("case", list(PRELOADS))
def test_a_tester_zeroed_at_a_preload_is_found_without_being_declared(tmp_path, case):
    # The case: without calibrate.nuisance declared, the declared model moved
    # kM_scale to 1.79 and the force offset to 10 times its truth, and said the data
    # hold an effect the library does not describe. The selection now tries the opt-in
    # nuisance like an effect and keeps it: no effect, the residual white, the offset and
    # the stiffness right.
    bellow, offset, hz, seed, lookalike = PRELOADS[case]
    bench.tester_cycles(
        bellow, tmp_path / "log.csv", displacement_offset_m=offset, force_offset_N=0.02,
        sample_hz=hz, seed=seed,
    )  # fmt: skip
    selection = select_effects(bench_problem(bellow), read_measurements(tmp_path / "log.csv"))
    assert_selected(selection, None, NOISE_N)
    assert_recovered(selection.final, {"force_offset_N": 0.02}, relative=None)
    truth = {"displacement_offset_m": offset, "kM_scale": 1.0, "kS_scale": 1.0}
    assert_recovered(selection.final, truth, relative=0.1)
    assert [n.kind for n in selection.notes].count("nuisance") == 1
    said = [n.text for n in selection.notes if n.kind == NUISANCE_LOOKALIKE]
    assert bool(said) == lookalike and all(t.startswith("rest_angle fits") for t in said)


def test_a_zero_offset_that_a_rest_angle_shift_fits_as_well_is_said():
    # A build of the shipped batch (tests/independent/builds.py): its rest angle 1.84 deg
    # below the design, its zero right. The zero offset is taken for it (-3.0 mm), and
    # kM_scale then ends at 1.60 +- 0.14 against its true 1.01; the rest-angle shift fits
    # 7 AICc better. The report must say that the data cannot tell the two apart.
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    selection = select_effects(problem, read_measurements(PROBLEMS / "data/builds/jumper_07.txt"))
    truth = pd.read_csv(PROBLEMS / "data/builds/truth.csv").set_index("file").loc["jumper_07.txt"]
    assert truth.delta_theta_M0_deg == pytest.approx(-1.84, abs=0.01)
    [said] = [n.text for n in selection.notes if n.kind == NUISANCE_LOOKALIKE]
    assert said.startswith("rest_angle fits these data as well as displacement_offset")
    assert "kM_scale, kS_scale are estimated with the nuisance as the cause" in said


def test_a_load_cell_drift_outside_the_library_is_not_forced_onto_an_effect(tmp_path):
    bench.tester_cycles(NONLINEAR, tmp_path / "drift.csv", drift_N=0.1, seed=51)
    selection = select_effects(
        bench_problem(NONLINEAR), read_measurements(tmp_path / "drift.csv"), workers=2
    )
    assert not selection.consistent_with_noise
    assert any(n.kind == "not_noise_outside_library" for n in selection.notes)


def test_a_crosshead_that_reverses_between_samples_keeps_its_rate_at_the_turn():
    # u = v t up to the turn at t = 1.013 s, then v (2 * 1.013 - t): sampled every 0.1 s,
    # the sample at 1.0 s moved at +v, the one at 1.1 s at -v. A central difference
    # across the turn reads (u(1.1) - u(0.9)) / 0.2 = 0.3 v at 1.0 s.
    v, turn = 0.004, 1.013
    t = np.arange(0.0, 2.0, 0.1)
    u = np.where(t < turn, v * t, v * (2 * turn - t))
    frame = pd.DataFrame({"time_s": t, "displacement_m": u, "force_N": 0.0, "cycle": 0})
    np.testing.assert_allclose(compression_rates(frame), np.where(t < turn, v, -v), rtol=1e-9)
    # Jitter about a hold is not a row of turns: the central difference is kept there.
    rng = np.random.default_rng(3)
    hold = pd.DataFrame({
        "time_s": t, "displacement_m": 1e-6 * rng.standard_normal(t.size), "force_N": 0.0,
        "cycle": 0,
    })  # fmt: skip
    np.testing.assert_array_equal(
        compression_rates(hold), np.gradient(hold["displacement_m"], hold["time_s"])
    )


def test_viscous_cycles_with_abrupt_reversals_are_fitted_to_the_noise(tmp_path):
    # The case: a stiff drive that reverses within 0.1 ms, so each turn falls
    # between two samples; a difference across it gave each reversal sample about half
    # its rate, an outlier of about C v that failed the whiteness test.
    bench.tester_cycles(
        LINEAR, tmp_path / "abrupt.csv", effects=Effects(viscous=20.0),
        force_offset_N=0.03, seed=12, turn_s=1e-4,
    )  # fmt: skip
    selection = select_effects(
        bench_problem(LINEAR), read_measurements(tmp_path / "abrupt.csv"), workers=2
    )
    assert_selected(selection, "viscous_damping", NOISE_N)
    assert_recovered(selection.final, {"C": 20.0, "force_offset_N": 0.03})


def test_a_parameter_on_its_bound_is_said_so_and_a_partial_model_is_reported_apart(tmp_path):
    # The declared main-fold stiffness 300 times the bench's: kM_scale would have to be
    # 1/300, below its bound of 0.01, and the misfit that remains is not noise (the issue's
    # case: a partial model's kM_scale at 0.010 with no interval and no note).
    from tmpopt.calibration.report import report

    bench.tester_cycles(NONLINEAR, tmp_path / "log.csv", seed=3)
    problem = bench_problem(NONLINEAR, **{"crease.kM_hat": NONLINEAR.km_pul * 300})
    data = read_measurements(tmp_path / "log.csv")
    selection = select_effects(problem, data, workers=2)
    assert not selection.consistent_with_noise
    out = report(problem, data, selection)
    entry = out["parameters"]["kM_scale"]
    i = selection.baseline.names.index("kM_scale")
    assert entry["at_bound"] == "lower"
    assert entry["value"] == pytest.approx(selection.baseline.lower[i], rel=1e-9)
    assert entry["ci95_half_width"] is None
    assert any(n.kind == "at_bound" and n.text.startswith("kM_scale") for n in selection.notes)
    assert "at_bound" not in out["parameters"]["kS_scale"]
    # An effect (a rest-angle shift) takes up part of the misfit: a partial model, so the
    # estimate reported is the declared model's refit, and the partial model stands apart.
    assert selection.selected and selection.final is not selection.baseline
    assert out["estimate"] == "declared model (baseline)"
    assert out["partial_model"]["effects"] == list(selection.selected)
    for name, value in zip(selection.baseline.names, selection.baseline.values, strict=True):
        reported = out["parameters"].get(name) or out["nuisance"][name]
        assert reported["value"] == value
    partial = out["partial_model"]["parameters"]["kM_scale"]
    assert partial["value"] == selection.final.values[selection.final.names.index("kM_scale")]


def test_a_misfit_with_candidates_that_did_not_converge_is_not_called_outside_the_library(
    tmp_path,
):
    # When candidate effects could not be fitted at all, a residual that is not noise says
    # nothing about whether the library describes it: the note says which failed.
    from tmpopt.calibration.notes import closing_notes
    from tmpopt.calibration.selection import Candidate

    bench.tester_cycles(NONLINEAR, tmp_path / "log.csv", seed=5)
    data = read_measurements(tmp_path / "log.csv")
    fit = fitter_for(data).fit(bench_problem(NONLINEAR), data)

    class NotNoise:  # the whiteness verdict of a residual that is not noise
        def whiteness(self, data, fit):
            return False, "a test"

    failed = Candidate(1, "rest_angle", None, math.nan, math.nan, False, (), "no", True)
    for tried, expected in (([failed], "not_noise_unfitted"), ([], "not_noise_outside_library")):
        notes = []
        closing_notes(NotNoise(), data, fit, fit, tried, [], [], notes)
        kinds = [n.kind for n in notes]
        assert (
            expected in kinds
            and len(set(kinds) & {"not_noise_unfitted", "not_noise_outside_library"}) == 1
        )
