"""Calibration against jump trajectories: data with an undeclared effect in it.

Each synthetic trajectory is 240 frames/s with 0.5 mm of tracking noise (Section 3.3),
made by a method other than the fit's (the reference simulator, or SciPy's DOP853 in
tests/synthetic.py). ``calibrate`` is run with the baseline problem that does not
declare the effect. The noise seed is the same (1) for every case: a 95 % interval
misses the truth in 1 of 20 realisations, and picking seeds per case would hide that.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import tmpopt
from tmpopt.calibration.selection import select_effects
from tmpopt.calibration.trajectories import fit_trajectories

from .conftest import PROBLEMS
from .synthetic import VIDEO_NOISE_M, integrated_trajectory, simulated_trajectory

SEED = 1


@pytest.fixture(scope="module")
def problem():
    """The nonlinear jumper released from 0.110 m, as in the jump experiments."""
    base = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    return base.with_updates({"compression": {"displacement_m": 0.110}})


def test_the_shooting_discretisation_is_far_below_the_video_noise(problem, tmp_path):
    """The fit's Runge-Kutta shooting against the DOP853 simulator on noiseless frames."""
    data = simulated_trajectory(problem, tmp_path / "clean.csv", noise=0.0)
    fit = fit_trajectories(problem.with_updates({"calibrate.free": []}), data)
    assert fit.names == ("release_height_trial_0",)
    assert fit.rmse < 0.05 * VIDEO_NOISE_M  # measured 12 um
    free = fit_trajectories(problem, data)
    np.testing.assert_allclose(free.values[:2], [1.0, 1.0], atol=0.01)


def _check_recovered(selection, effect, truth, noise=VIDEO_NOISE_M):
    assert selection.selected == (effect,), selection.notes
    assert selection.consistent_with_noise
    final = selection.final
    for name, value in truth.items():
        i = final.names.index(name)
        assert abs(final.values[i] - value) <= final.ci95[i], (name, final.values[i], value)
        assert abs(final.values[i] - value) <= 0.2 * abs(value)
    assert final.rmse <= 1.3 * noise
    assert selection.baseline.rmse > 2 * noise


CASES = {
    # effect: (calibrate.free, how the data are made, the truth)
    "viscous_damping": (
        None,
        lambda p, path: simulated_trajectory(
            p.with_updates({"jumper.damping_Ns_m": 0.0657}), path, seed=SEED
        ),
        {"C": 0.0657},
    ),
    "hysteresis": (
        None,
        lambda p, path: integrated_trajectory(p, path, eta=0.05, seed=SEED),
        {"eta": 0.05},
    ),
    "coulomb_friction": (
        None,
        lambda p, path: integrated_trajectory(p, path, friction_N=0.1, seed=SEED),
        {"F_c": 0.1},
    ),
    # Shifted fold limits and a plastic set look like a changed crease stiffness in one
    # trajectory; with the stiffness measured separately (free: []) they are told apart.
    "fold_limit": (
        [],
        lambda p, path: simulated_trajectory(
            p.with_updates({"crease.fold_limits_deg": [33, 75]}), path, seed=SEED
        ),
        {"delta_theta_1": math.radians(-5), "delta_theta_2": math.radians(5)},
    ),
    "rest_angle": (
        [],
        lambda p, path: simulated_trajectory(
            p.with_updates({"crease.theta_M0_deg": 62}), path, seed=SEED
        ),
        {"delta_theta_M0": math.radians(2)},
    ),
    "distributed_mass": (
        [],
        lambda p, path: simulated_trajectory(
            p.with_updates({"jumper.sheet.mass_share": 0.8}), path, seed=SEED
        ),
        {"mass_share": 0.8},
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("effect", list(CASES))
def test_an_undeclared_effect_is_found_in_a_trajectory(problem, tmp_path, effect):
    free, make, truth = CASES[effect]
    declared = problem if free is None else problem.with_updates({"calibrate.free": free})
    data = make(problem, tmp_path / f"{effect}.csv")
    _check_recovered(select_effects(declared, data, workers=2), effect, truth)


@pytest.mark.slow
def test_a_clean_trajectory_gets_no_effect(problem, tmp_path):
    data = simulated_trajectory(problem, tmp_path / "clean.csv", seed=SEED)
    selection = select_effects(problem, data, workers=2)
    assert selection.selected == ()
    assert selection.consistent_with_noise
    assert selection.final.rmse <= 1.3 * VIDEO_NOISE_M


@pytest.mark.slow
def test_air_drag_is_outside_the_library_and_said_so(problem, tmp_path):
    """Drag on the masses slows the centre of mass, which no library effect can do."""
    data = integrated_trajectory(problem, tmp_path / "drag.csv", drag_kg_m=0.002, seed=SEED)
    selection = select_effects(problem, data, workers=2)
    assert not selection.consistent_with_noise
    assert any("not consistent with noise" in note for note in selection.notes)
    assert selection.final.rmse > 1.5 * VIDEO_NOISE_M


@pytest.mark.slow
def test_a_moving_mass_change_is_confounded_with_the_crease_stiffness(problem, tmp_path):
    """With the crease stiffness free, a smaller moving mass is absorbed by stiffer creases:
    the report says the two cannot be told apart instead of claiming the mass."""
    data = simulated_trajectory(
        problem.with_updates({"jumper.sheet.mass_share": 0.8}), tmp_path / "mass.csv", seed=SEED
    )
    selection = select_effects(problem, data, workers=2)
    assert selection.selected == ()
    mass = next(c for c in selection.candidates if c.effect == "distributed_mass")
    assert set(mass.confounded_with) & {"kM_scale", "kS_scale"}
    assert any("distributed_mass" in n and "cannot" in n for n in selection.notes)


def test_a_held_out_trial_is_predicted_from_its_measured_release_height(problem, tmp_path):
    """Two trials, the second held out: its prediction is the reference simulator's jump
    from its first frame's bellow height (a second method), to the shooting's accuracy."""
    import pandas as pd

    from tmpopt.calibration.data import read_measurements
    from tmpopt.numerics.simulate import SimulationSettings, simulate

    first = simulated_trajectory(problem, tmp_path / "a.csv", seed=2).frame
    second = simulated_trajectory(problem, tmp_path / "b.csv", seed=3).frame
    both = pd.concat([first.assign(trial=0), second.assign(trial=1)], ignore_index=True)
    both.to_csv(tmp_path / "both.csv", index=False)
    data = read_measurements(tmp_path / "both.csv")
    fixed = problem.with_updates({"calibrate.free": []})
    held_out = (data.frame.trial == 1).to_numpy()
    fit = fit_trajectories(fixed, data, fit_rows=~held_out)
    assert fit.names == ("release_height_trial_0",)  # the held-out trial is not fitted
    h0 = second.y2_m.iloc[0] - second.y1_m.iloc[0]
    rest = fixed.geometry().N * fixed.geometry().d * math.sin(fixed.crease_model().theta_M0)
    reference = simulate(
        fixed.with_updates({"compression": {"displacement_m": float(rest - h0)}}),
        SimulationSettings(rtol=1e-11, atol=1e-13),
    )
    times = second.time_s.to_numpy()
    inside = times < reference.landing_time_s
    expected = reference.states_at(times[inside])
    n = len(data.frame)
    rows = np.flatnonzero(held_out)[inside]
    predicted_y1, predicted_y2 = fit.model[rows], fit.model[n + rows]
    keep = np.isfinite(predicted_y1)
    assert keep.sum() > 100
    assert np.max(np.abs(predicted_y1 - expected["y1_m"])[keep]) < 0.1 * VIDEO_NOISE_M
    assert np.max(np.abs(predicted_y2 - expected["y2_m"])[keep]) < 0.1 * VIDEO_NOISE_M


def test_a_trajectory_too_short_to_fit_is_refused(problem, tmp_path):
    import pandas as pd

    from tmpopt.calibration.data import read_measurements

    path = tmp_path / "short.csv"
    pd.DataFrame({"time_s": [0.0, 0.004], "y1_m": [0.0, 0.0], "y2_m": [0.127, 0.128]}).to_csv(
        path, index=False
    )
    with pytest.raises(tmpopt.DataError, match="fewer than 3 frames"):
        fit_trajectories(problem, read_measurements(path))
