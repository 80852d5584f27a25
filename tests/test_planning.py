"""``tmpopt plan``: the next experiment, judged by what it would tell the calibration.

The criteria are checked against closed forms (a parameter the force is linear in; the
noncentral chi-square of a nested linear model), and the plans against the tool itself
on files the plan did not write: the independent bench (:mod:`tests.independent.bench`:
SciPy's integration of the Appendix A force law) records the experiment the plan
proposes, once for each rival as the truth, and ``tmpopt calibrate`` reads it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

import tmpopt
from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.fitters import fitter_for
from tmpopt.calibration.planning import (
    Costs,
    CyclesExperiment,
    Model,
    Noise,
    Predictor,
    SummaryExperiment,
    VideoExperiment,
)
from tmpopt.calibration.planning.criteria import REPLICATES, Fit, decision, fit_to, precision
from tmpopt.calibration.planning.predictions import crosshead_path
from tmpopt.calibration.selection import select_effects
from tmpopt.cli import main
from tmpopt.errors import DataError

from .calibration_checks import assert_valid_json, bench_problem
from .conftest import PROBLEMS
from .independent import bench
from .independent.bench import NONLINEAR, WIDE, Effects

THESIS = PROBLEMS / "nonlinear_jumper_110mm.yaml"
THESIS_JUMPS = PROBLEMS / "data" / "nonlinear_jumper_jumps.csv"
#: The thesis calibration's estimates of the two rivals it could not tell apart.
VISCOUS, SHARE = 0.0957, 1.516


def test_costs_and_sentences_are_the_bench_minutes_written_out():
    costs = Costs()
    summaries = SummaryExperiment((0.07, 0.10, 0.13), 3)
    assert summaries.cost(costs) == pytest.approx(10 + 9 * 1.5)
    assert "release 3 jumps from each of 70, 100 and 130 mm compression" in summaries.describe()
    video = VideoExperiment((0.11,), 240.0, 3)
    assert video.cost(costs) == pytest.approx(30 + 3 * 4 + 3 * 240 * 0.8 / 1000)
    assert "film 3 jumps at 240 fps from 110 mm compression" in video.describe()
    pulled = CyclesExperiment(0.05, (0.005,), extension_m=0.01)
    assert pulled.cost(costs) == pytest.approx(15 + 2 + 2 * 0.06 / 0.005 / 60)
    assert "50 mm compression and back through rest to 10 mm extension" in pulled.describe()
    assert "force_sign" in pulled.instructions()
    assert Costs().overridden(["per_jump=2"]).per_jump == 2.0
    for bad, message in (("per_hop=2", "unknown cost"), ("per_jump=x", "not a number"),
                         ("per_jump=-1", "negative")):  # fmt: skip
        with pytest.raises(DataError, match=message):
            Costs().overridden([bad])


def test_a_pulled_tester_cycle_turns_at_its_depth_and_its_extension():
    u, rate = crosshead_path(0.05, 0.01, 1000.0, extension_m=0.02)
    assert u.size == math.floor((2 * 0.05 + 2 * 0.02) / 0.01 * 1000)
    assert u.max() == pytest.approx(0.05, abs=1e-5) and u.min() == pytest.approx(-0.02, abs=1e-5)
    assert abs(u[-1]) < 1e-5  # back at rest
    # Compressing while u rises, releasing while it falls (two samples of one run).
    same_run = rate[1:] == rate[:-1]
    assert same_run.sum() == u.size - 3  # two turns
    np.testing.assert_array_equal(np.sign(np.diff(u))[same_run], np.sign(rate[1:])[same_run])


def test_a_rate_proportional_force_has_the_closed_form_half_width():
    """The viscous force C * rate is linear in C, and the load cell's zero is estimated
    beside it: var(C) = sigma^2 / sum (rate - mean rate)^2, with Student's t on n - 2."""
    problem = bench_problem(WIDE, **{"calibrate.free": []})
    experiment = CyclesExperiment(0.06, (0.004, 0.016), sample_hz=20.0)
    noise = Noise(force_N=0.02)
    truth = Model(("viscous_damping",), (1.0, 1.0, 0.3), (0.0, 0.0, 0.0))
    predictor = Predictor(problem, experiment, noise, (truth.effects, truth.values))
    data = predictor(truth)[0]
    expected = precision(fit_to(predictor, truth, data, problem, exact=True), problem, False)
    rate = predictor.rate
    n = rate.size
    by_hand = stats.t.ppf(0.975, n - 2) * 0.02 / np.sqrt(np.sum((rate - rate.mean()) ** 2))
    assert expected.names == ("C",)
    assert expected.half_widths[0] == pytest.approx(by_hand, rel=1e-5)


def test_the_robust_draws_follow_the_covariance_s_principal_axes():
    """Two correlated parameters (sd 0.01 and 0.02 rad, correlation 0.8): the draws are
    the estimate and +-2 sd along each eigenvector of the covariance, so every draw's
    offset d has d' Cov^-1 d = 4 and the offsets are the eigenvectors."""
    from tmpopt.calibration.planning.plan import robust_draws

    problem = bench_problem(WIDE)
    sd, rho = (0.01, 0.02), 0.8
    correlation = ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, rho), (0, 0, rho, 1))
    model = Model(
        ("fold_limit",), (1.0, 1.0, -0.05, 0.02), (0.0, 0.0, *sd), correlation=correlation
    )
    draws = robust_draws(model, problem)
    assert len(draws) == 5 and draws[0] is model
    covariance = np.array([[sd[0] ** 2, rho * sd[0] * sd[1]], [rho * sd[0] * sd[1], sd[1] ** 2]])
    offsets = np.array([np.subtract(d.values, model.values)[2:] for d in draws[1:]])
    for d in offsets:
        assert d @ np.linalg.solve(covariance, d) == pytest.approx(4.0)
    np.testing.assert_allclose(offsets[0], -offsets[1])
    assert abs(offsets[0] @ offsets[2]) < 1e-15  # the two axes are orthogonal


def test_the_probability_of_deciding_is_the_noncentral_chi_square():
    """Truth: one parameter along a unit direction a; rival: none, its misfit sqrt(lambda)
    a. With known noise AICc_rival - AICc_truth = (sqrt(lambda) + z)^2 - 2, a noncentral
    chi-square of one degree less 2: it reaches the margin 10 with ncx2.sf(12, 1, lambda)
    and its mean is lambda - 1."""
    n, lam = 40, 12.0
    a = np.zeros(n)
    a[3] = 1.0
    model = Model((), (1.0, 1.0), (0.0, 0.0))
    truth = Fit(model, np.ones(2), np.zeros(n), 0.0, np.zeros(n), a[:, None], 1, a[:, None])
    rival = Fit(model, np.ones(2), np.zeros(n), lam, math.sqrt(lam) * a, np.zeros((n, 0)), 0,
                np.zeros((n, 0)))  # fmt: skip
    outcome = decision(truth, [rival], known_noise=True)
    p = stats.ncx2.sf(12.0, 1, lam)
    assert abs(outcome["probability"] - p) < 3 * math.sqrt(p * (1 - p) / REPLICATES)
    mean = outcome["rivals"]["declared model"]["expected_delta_aicc"]
    assert abs(mean - (lam - 1)) < 3 * math.sqrt(2 * (1 + 2 * lam) / REPLICATES)


def _plan(tmp_path, problem_file, source, *extra) -> dict:
    out = tmp_path / "plan"
    argv = ["plan", str(problem_file), "--from", str(source), "--out", str(out), *extra]
    assert main(argv) == 0
    assert (out / "plan.png").stat().st_size > 0
    return assert_valid_json(out / "plan.json"), pd.read_csv(out / "plan.csv"), out


@pytest.fixture(scope="module")
def thesis_plan(tmp_path_factory):
    """The thesis's jump summaries calibrated, and the plan for summaries made from it."""
    tmp = tmp_path_factory.mktemp("thesis")
    calibration = tmp / "calibration"
    assert main(["calibrate", str(THESIS), str(THESIS_JUMPS), "--out", str(calibration)]) == 0
    return _plan(tmp, THESIS, calibration, "--kinds", "summaries")


def _named(problem, experiment, tmp_path, truth: Effects, seed: int) -> tuple:
    """What the calibration names on the bench's summaries of ``experiment``."""
    path = tmp_path / f"jumps_{seed}.csv"
    # A hand release scattered by 4 mm gives single jumps the thesis's spread (14 ms).
    bench.jump_summaries(
        NONLINEAR, path, compressions_m=experiment["compressions_m"], effects=truth,
        jumps=experiment["jumps"], scatter_m=0.004, seed=seed,
    )  # fmt: skip
    return select_effects(problem, read_measurements(path), workers=2).selected


@pytest.mark.xdist_group("thesis_plan")
def test_the_thesis_plan_decides_between_damping_and_a_heavier_sheet(thesis_plan, tmp_path):
    """The thesis's one summary cannot tell viscous damping from a distributed sheet mass
    or a rest angle; the plan's summaries can, and the calibration of the bench's files
    then names the true effect each time; the plan's last-ranked experiment does not."""
    summary, table, out = thesis_plan
    assert {r["model"] for r in summary["rivals"]} == {
        "viscous_damping", "rest_angle", "distributed_mass"
    }  # fmt: skip
    assert "principal axes" in summary["robustness"]
    chosen = summary["answer"]["decides"]
    assert chosen is not None and chosen["probability_decides"] >= 0.9
    settings = chosen["settings"]
    assert len(settings["compressions_m"]) >= 2  # one compression cannot decide
    problem = tmpopt.load_problem(THESIS)
    for truth, effect in ((Effects(viscous=VISCOUS), "viscous_damping"),
                          (Effects(mass_share=SHARE), "distributed_mass")):  # fmt: skip
        assert _named(problem, settings, tmp_path, truth, seed=3) == (effect,)
    last = summary["answer"]["last"]
    assert last["probability_decides"] < 0.5
    named = [
        _named(problem, last["settings"], tmp_path, truth, seed=4)
        for truth in (Effects(viscous=VISCOUS), Effects(mass_share=SHARE))
    ]
    assert named != [("viscous_damping",), ("distributed_mass",)]
    # The record to fill in is a summaries file calibrate reads.
    record = pd.read_csv(out / "record_decides.csv")
    assert list(record.compression_m) == pytest.approx(settings["compressions_m"])
    record[["airtime_s", "clearance_m", "airtime_std_s", "clearance_std_m"]] = 0.4, 0.25, 0.01, 0.01
    record.to_csv(tmp_path / "filled.csv", index=False)
    assert read_measurements(tmp_path / "filled.csv").kind == "jump_summaries"
    assert len(table) == summary["candidates"] and table["rank"].tolist() == list(
        range(1, len(table) + 1)
    )


@pytest.fixture(scope="module")
def pulled_plan(tmp_path_factory):
    """A one-cycle tester log that never reaches theta_2, calibrated, and its plan."""
    tmp = tmp_path_factory.mktemp("wide")
    problem_file = tmp / "wide.yaml"
    raw = bench_problem(WIDE, **{"calibrate.free": []}).model_dump(mode="json")
    problem_file.write_text(yaml.safe_dump(raw))
    bench.tester_cycles(WIDE, tmp / "one.csv", effects=Effects(limit_shifts_deg=(-4.0, 0.0)),
                        one_cycle=True, seed=31)  # fmt: skip
    calibration = tmp / "calibration"
    assert (
        main(["calibrate", str(problem_file), str(tmp / "one.csv"), "--out", str(calibration)]) == 0
    )
    assert (
        "delta_theta_2" in json.loads((calibration / "calibration.json").read_text())["parameters"]
    )
    raw["data"] = {"tester": {"force_sign": 1, "displacement_sign": 1, "displacement_zero": 0.0}}
    return _plan(tmp, problem_file, calibration, "--kinds", "tester") + (raw,)


def _pulled_log(path, settings, seed):
    rates = tuple(settings["rates_m_s"])
    return bench.tester_cycles(
        WIDE, path, stroke_m=settings["depth_m"], extension_m=settings["extension_m"],
        rates_m_s=rates, sample_hz=settings["sample_hz"], one_cycle=len(rates) == 1,
        effects=Effects(limit_shifts_deg=(-4.0, 0.0)), seed=seed,
    )  # fmt: skip


@pytest.mark.xdist_group("pulled_plan")
def test_a_pulled_cycle_identifies_the_upper_fold_limit(pulled_plan, tmp_path):
    """theta_2 is an extension limit: the fold angles fall as the bellow is compressed, so
    no compression cycle identifies delta_theta_2, and the plan says a pulled one does.
    The bench's log of it, calibrated, estimates delta_theta_2 with an interval that
    holds its true 0."""
    summary, table, _, raw = pulled_plan
    assert summary["unidentified"] == ["delta_theta_2"]
    compression_only = table[~table.experiment.str.contains("extension")]
    assert compression_only["ci95_delta_theta_2"].isna().all()
    chosen = summary["answer"]["identifies"]
    assert chosen["settings"]["extension_m"] > 0
    assert chosen["expected_half_widths"]["delta_theta_2"] > 0
    problem = tmpopt.Problem.model_validate(raw)
    _pulled_log(tmp_path / "pulled.csv", chosen["settings"], seed=31)
    selection = select_effects(problem, read_measurements(tmp_path / "pulled.csv", problem.data))
    assert selection.selected == ("fold_limit",)
    final = selection.final
    i = final.names.index("delta_theta_2")
    assert final.identification[i] == "estimated"
    assert abs(final.values[i]) < final.ci95[i]


@pytest.mark.xdist_group("pulled_plan")
def test_expected_half_widths_agree_with_replicates(pulled_plan, tmp_path):
    """Over 20 of the bench's noisy logs of the proposed cycle, the spread of the fitted
    fold-limit shifts is the plan's expected half-width within 30 % (measured: 0.96 and
    0.77 of it)."""
    summary, _, _, raw = pulled_plan
    chosen = summary["answer"]["identifies"]
    problem = tmpopt.Problem.model_validate(raw)
    estimates = []
    for seed in range(20):
        _pulled_log(tmp_path / "r.csv", chosen["settings"], seed=100 + seed)
        data = read_measurements(tmp_path / "r.csv", problem.data)
        fit = fitter_for(data).fit(problem, data, (LIBRARY["fold_limit"],), covariance=False)
        estimates.append([fit.value("delta_theta_1"), fit.value("delta_theta_2")])
    spread = 1.96 * np.std(estimates, axis=0, ddof=1)
    expected = [chosen["expected_half_widths"][n] for n in ("delta_theta_1", "delta_theta_2")]
    np.testing.assert_allclose(spread, expected, rtol=0.30)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--effects", "viscous_dampin"], "unknown effect viscous_dampin"),
        (["--effects", "viscous_damping"], "--values C=VALUE"),
        (["--effects", "viscous_damping", "--values", "C=0.1", "--kinds", "radar"], "unknown kind"),
        (["--effects", "viscous_damping", "--values", "C=abc"], "NAME=NUMBER"),
        (["--effects", "viscous_damping", "--values", "C=0.1", "--noise", "hum=1"], "hum"),
        (
            ["--effects", "viscous_damping", "--values", "C=0.1", "--noise", "force_N=0"],
            "must be positive",
        ),  # fmt: skip
        (["--effects", "viscous_damping", "--values", "C=0.1", "--budget", "-5"], "--budget"),
        (["--effects", "viscous_damping", "--values", "mass_share=1.5"], "--values C=VALUE"),
        (["--from", "nowhere"], "no calibration.json"),
    ],
)
def test_bad_input_is_refused_with_a_clear_message(tmp_path, capsys, extra, message):
    assert main(["plan", str(THESIS), "--out", str(tmp_path / "p"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "p").exists()


@pytest.mark.xdist_group("thesis_plan")
def test_a_calibration_of_another_problem_is_refused(thesis_plan, tmp_path, capsys):
    summary, _, out = thesis_plan
    source = out.parent / "calibration"
    other = PROBLEMS / "linear_jumper_110mm.yaml"
    assert main(["plan", str(other), "--from", str(source), "--out", str(tmp_path / "p")]) == 2
    assert "plan with the problem that was calibrated" in capsys.readouterr().err


def test_effects_named_on_the_command_line_plan_at_their_sizes(tmp_path):
    out = tmp_path / "plan"
    argv = ["plan", str(THESIS), "--effects", "viscous_damping,distributed_mass",
            "--values", f"C={VISCOUS}", "--values", f"mass_share={SHARE}", "--kinds", "summaries",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    summary = assert_valid_json(out / "plan.json")
    assert summary["robustness"].startswith("at the point estimate only")
    assert summary["rivals"][0]["parameters"]["C"]["value"] == VISCOUS


def test_the_crease_scales_widths_agree_with_replicates(tmp_path):
    """With the crease scales free (``calibrate: free``), the plan's expected half-widths of
    kM_scale, kS_scale and a viscous C on its cheapest deciding tester cycle agree within
    30 % with the spread of the fits to 20 of the bench's logs of that cycle (measured:
    the spreads 0.74, 0.73 and 0.89 of the plan's; the bench's crosshead lingers in its
    turns, where the force says most about the stiffness, and the plan's turns at once)."""
    out = tmp_path / "plan"
    argv = ["plan", str(PROBLEMS / "nonlinear_jumper.yaml"), "--effects", "viscous_damping",
            "--values", "C=0.3", "--kinds", "tester", "--out", str(out),
            "--set", "calibrate.free=[kM_scale, kS_scale]"]  # fmt: skip
    assert main(argv) == 0
    chosen = assert_valid_json(out / "plan.json")["answer"]["decides"]
    expected = chosen["expected_half_widths"]
    assert set(expected) == {"kM_scale", "kS_scale", "C"}
    settings = chosen["settings"]
    problem = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml").with_updates(
        {"calibrate.free": ["kM_scale", "kS_scale"]}
    )
    estimates = []
    for seed in range(20):
        bench.tester_cycles(
            NONLINEAR, tmp_path / "log.csv", stroke_m=settings["depth_m"],
            rates_m_s=tuple(settings["rates_m_s"]), sample_hz=settings["sample_hz"],
            one_cycle=len(settings["rates_m_s"]) == 1, effects=Effects(viscous=0.3),
            seed=400 + seed,
        )  # fmt: skip
        data = read_measurements(tmp_path / "log.csv")
        fit = fitter_for(data).fit(problem, data, (LIBRARY["viscous_damping"],))
        estimates.append([fit.value(n) for n in expected])
    spread = 1.96 * np.std(estimates, axis=0, ddof=1)
    np.testing.assert_allclose(spread, list(expected.values()), rtol=0.30)


def test_the_calibration_s_data_is_found_from_its_folder(tmp_path, monkeypatch):
    """A calibration records its data file as it was given (relative to where it ran):
    planned from elsewhere, the file is found from the calibration's folder up, and the
    spread of its jumps read as a release scatter."""
    import shutil

    from tmpopt.calibration.planning import from_calibration

    repo = tmp_path / "repo"
    (repo / "problems" / "data").mkdir(parents=True)
    shutil.copy(THESIS_JUMPS, repo / "problems" / "data" / THESIS_JUMPS.name)
    folder = repo / "results" / "calibration"
    monkeypatch.chdir(repo)
    argv = ["calibrate", str(THESIS), f"problems/data/{THESIS_JUMPS.name}", "--out", str(folder)]
    assert main(argv) == 0
    monkeypatch.chdir(tmp_path)
    rivals = from_calibration(tmpopt.load_problem(THESIS), folder)
    assert rivals.noise.release_scatter_m == pytest.approx(0.00415, abs=5e-5)
    assert any("release scatter of 4.2 mm" in note for note in rivals.notes)
