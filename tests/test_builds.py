"""``tmpopt scatter``: a batch of built jumpers, their population and its scatter.

The random-effects estimates are checked against their closed forms (equal standard
errors) and their coverage on the model's own data; the command against batches written
by the independent bench (:mod:`tests.independent.builds`: SciPy's integration of the
Appendix A force law, each bellow with its own stiffness and rest angle), with a known
population and with none."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import tmpopt
from tmpopt.calibration.builds import random_effects
from tmpopt.calibration.builds.population import between_correlation
from tmpopt.cli import main

from .conftest import PROBLEMS
from .independent.bench import NONLINEAR
from .independent.builds import Population, batch_of_builds

PROBLEM = PROBLEMS / "nonlinear_jumper.yaml"
#: The issue's population: kM and kS 10 %, the rest angle 2 deg.
TRUTH = {"kM_scale": 0.10, "kS_scale": 0.10, "delta_theta_M0": math.radians(2.0)}


def test_equal_errors_give_the_closed_forms():
    """With every s_j = s: REML's tau^2 = max(0, var(y) - s^2), the mean the plain mean
    with a t interval on var(y) / k, and Q(tau^2) = (k - 1) var(y) / (s^2 + tau^2), so the
    Q-profile limits are (k - 1) var(y) / chi2 - s^2."""
    y = np.array([1.02, 0.91, 1.13, 0.97, 1.21, 0.88, 1.05, 0.99])
    s, k = 0.03, y.size
    r = random_effects(y, np.full(k, s))
    var = y.var(ddof=1)
    assert r.sd == pytest.approx(math.sqrt(var - s**2), rel=1e-6)
    assert r.mean == pytest.approx(y.mean(), rel=1e-12)
    assert r.mean_half_width == pytest.approx(
        stats.t.ppf(0.975, k - 1) * math.sqrt(var / k), rel=1e-6
    )
    low = (k - 1) * var / stats.chi2.ppf(0.975, k - 1) - s**2
    high = (k - 1) * var / stats.chi2.ppf(0.025, k - 1) - s**2
    assert r.sd_low == pytest.approx(math.sqrt(low), rel=1e-6)
    assert r.sd_high == pytest.approx(math.sqrt(high), rel=1e-6)
    assert r.q_statistic == pytest.approx((k - 1) * var / s**2, rel=1e-12)
    # Errors larger than the spread: no scatter, and its interval reaches 0.
    none = random_effects(y, np.full(k, 0.5))
    assert none.sd == 0.0 and none.sd_low == 0.0 and not none.distinguishable


def test_the_intervals_cover_at_their_rate_on_the_models_own_data():
    """400 batches of 8 with unequal known errors: the sd's Q-profile interval is exact, the
    mean's Hartung-Knapp interval close; both must cover 95 % within 3 binomial sd."""
    rng = np.random.default_rng(7)
    n, tau = 400, 0.10
    sd_hits = mean_hits = 0
    for _ in range(n):
        s = rng.uniform(0.02, 0.08, 8)
        y = 1.0 + tau * rng.standard_normal(8) + s * rng.standard_normal(8)
        r = random_effects(y, s)
        sd_hits += r.sd_low <= tau <= r.sd_high
        mean_hits += abs(r.mean - 1.0) <= r.mean_half_width
    tolerance = 3 * math.sqrt(0.95 * 0.05 / n)
    assert abs(sd_hits / n - 0.95) < tolerance
    assert abs(mean_hits / n - 0.95) < tolerance


def test_the_between_correlation_removes_the_estimation_covariance():
    """Estimates whose errors are correlated but whose deviations are not: the raw
    correlation is large, the between-jumper one near zero (method of moments)."""
    rng = np.random.default_rng(3)
    k = 4000
    within = np.array([[0.04, 0.036], [0.036, 0.04]])  # error correlation 0.9
    deviations = 0.2 * rng.standard_normal((k, 2))
    errors = rng.multivariate_normal([0, 0], within, size=k)
    estimates = deviations + errors
    assert np.corrcoef(estimates, rowvar=False)[0, 1] > 0.4
    corr = between_correlation(estimates, np.repeat(within[None], k, axis=0), [0.2, 0.2])
    assert abs(corr[0, 1]) < 0.05
    assert np.isnan(between_correlation(estimates, np.repeat(within[None], k, 0), [0.2, 0])[0, 1])


@pytest.fixture(scope="module")
def measured_batch(tmp_path_factory):
    """``tmpopt scatter`` on eight tester files of the issue's population."""
    folder = tmp_path_factory.mktemp("batch")
    truth = batch_of_builds(NONLINEAR, folder / "files", 8, Population(), seed=0,
                            force_offset_N=0.02)  # fmt: skip
    out = folder / "out"
    code = main(["scatter", str(PROBLEM), *sorted(map(str, (folder / "files").glob("*.csv"))),
                 "--out", str(out), "--write-problem", str(folder / "new.yaml")])  # fmt: skip
    return code, out, folder / "new.yaml", truth


def test_a_batch_of_known_scatter_is_recovered_within_its_intervals(measured_batch):
    code, out, new, truth = measured_batch
    assert code == 0
    summary = json.loads((out / "scatter.json").read_text())
    assert summary["effects"] == ["rest_angle"]  # every bellow's rest angle is shifted
    population = {p["parameter"]: p for p in summary["population"]}
    for name, sd in TRUTH.items():
        p = population[name]
        assert p["sd_low"] <= sd <= p["sd_high"], name
        assert p["k"] == 8
    # Each jumper's own estimate is its bellow's, within its interval (the stiffness scales
    # and the rest-angle shift the bench put in).
    table = pd.read_csv(out / "scatter.csv")
    jumpers = table[table.row == "jumper"]
    for row in truth.itertuples():
        mine = jumpers[jumpers.jumper == row.file].set_index("parameter")
        for name, value in (("kS_scale", row.kS_scale),
                            ("delta_theta_M0", math.radians(row.delta_theta_M0_deg))):  # fmt: skip
            assert abs(mine.value[name] - value) <= 1.5 * mine.ci95_half_width[name], (row, name)
    assert (out / "scatter.png").stat().st_size > 10_000
    assert len(list((out / "jumpers").glob("jumper_0?.csv"))) == 8


def test_the_written_problem_holds_the_measured_scatter(measured_batch):
    _, out, new, _ = measured_batch
    summary = json.loads((out / "scatter.json").read_text())
    population = {p["parameter"]: p for p in summary["population"]}
    problem = tmpopt.load_problem(new)
    spreads = problem.scatter.spreads()
    declared = tmpopt.load_problem(PROBLEM)
    rest = population["delta_theta_M0"]
    assert rest["distinguishable"]
    assert spreads["crease.theta_M0_deg"].sd == pytest.approx(math.degrees(rest["sd"]), rel=1e-5)
    for name, key in (("kM_scale", "crease.kM_hat"), ("kS_scale", "crease.kS_hat")):
        p = population[name]
        expected = (
            p["sd"] / (p["mean"] if p["mean_differs"] else 1.0) if p["distinguishable"] else 0
        )
        assert spreads[key].relative_sd == pytest.approx(expected, rel=1e-5, abs=1e-6)
        moved = p["mean"] * getattr(declared.crease, key.split(".")[1])
        now = getattr(problem.crease, key.split(".")[1])
        assert now == pytest.approx(moved if p["mean_differs"] else now, rel=1e-9)
    assert "measured_scatter" in problem.name
    assert "# Written by tmpopt scatter" in new.read_text()


def test_identical_jumpers_have_no_measured_scatter_and_the_nominal_design(tmp_path):
    """Eight bellows built exactly to the design (only the bench's noise differs): every sd
    is not told apart from zero and written as 0, so every robust scenario is the nominal
    jumper (the robust design is then the nominal one)."""
    from tmpopt.design.robust.scatter import draw, nominal_value

    batch_of_builds(NONLINEAR, tmp_path / "files", 8, Population(0.0, 0.0, 0.0), seed=5)
    # Only the rest angle is tried: the other effects would cost time and test nothing here.
    code = main(["scatter", str(PROBLEM), *sorted(map(str, (tmp_path / "files").glob("*.csv"))),
                 "--out", str(tmp_path / "out"), "--write-problem", str(tmp_path / "new.yaml"),
                 "--candidates", "rest_angle"])  # fmt: skip
    assert code == 0
    summary = json.loads((tmp_path / "out" / "scatter.json").read_text())
    assert all(not p["distinguishable"] for p in summary["population"] if "sd" in p)
    problem = tmpopt.load_problem(tmp_path / "new.yaml")
    spreads = problem.scatter.spreads()
    assert spreads and all((s.sd or s.relative_sd or 0.0) == 0.0 for s in spreads.values())
    for values in draw(problem, 20, seed=0):
        for key, value in values.items():
            assert value == nominal_value(problem, key)


def test_bad_batches_are_refused_naming_the_file(tmp_path, capsys):
    batch_of_builds(NONLINEAR, tmp_path, 3, Population(), seed=1)
    files = sorted(map(str, tmp_path.glob("jumper_*.csv")))
    assert main(["scatter", str(PROBLEM), *files[:2], "--out", str(tmp_path / "o")]) == 2
    assert "at least 3" in capsys.readouterr().err
    # A file whose metadata give another design.
    other = tmp_path / "other_design.csv"
    other.write_text("specimen, B7\nd (mm), 30.0\n" + (tmp_path / "jumper_02.csv").read_text())
    assert (
        main(["scatter", str(PROBLEM), *files[:2], str(other), "--out", str(tmp_path / "o")]) == 2
    )
    err = capsys.readouterr().err
    assert "other_design.csv" in err and "d = 0.03" in err
    # A file calibrate refuses.
    broken = tmp_path / "broken.csv"
    broken.write_text("time_s,displacement_m,force_N\n0,0,x\n")
    assert (
        main(["scatter", str(PROBLEM), *files[:2], str(broken), "--out", str(tmp_path / "o")]) == 2
    )
    assert "broken.csv" in capsys.readouterr().err
    # The problem's own design, in metres or millimetres, passes the check.
    from tmpopt.calibration.builds.pooled import check_design
    from tmpopt.calibration.data import read_measurements

    for text in ("d, 0.0342 m\nN, 8\n", "d [mm], 34.2\nalpha, 30 deg\n"):
        same = tmp_path / "same_design.csv"
        same.write_text(text + (tmp_path / "jumper_02.csv").read_text())
        check_design(tmpopt.load_problem(PROBLEM), read_measurements(same))


def test_the_batch_takes_the_best_pooled_effect_and_names_a_rival_as_good(monkeypatch):
    """The pooled choice on made-up fits: per file, rest_angle lowers the AICc by 100 and
    fold_limit by 98 (three files: -300 against -294, within the margin of 10), the rest
    raise it; the batch takes rest_angle, says fold_limit was as good, and stops when no
    second effect is decisive."""
    from pathlib import Path
    from types import SimpleNamespace

    from tmpopt.calibration.builds import pooled

    gains = {"rest_angle": -100.0, "fold_limit": -98.0}

    def fake(problem, datasets, effect_sets, smaller, workers, bar):
        out = []
        for effects in effect_sets:
            aicc = sum(gains.get(e, 2.0) if i == 0 else 2.0 for i, e in enumerate(effects))
            fit = SimpleNamespace(aicc=aicc, effects=tuple(effects))
            out.append([(fit, "") for _ in datasets])
        return out

    monkeypatch.setattr(pooled, "_fit_all", fake)
    files = [SimpleNamespace(kind="tester_cycles", path=Path(f"j{i}.csv")) for i in range(3)]
    batch = pooled.fit_batch(None, files)
    assert batch.effects == ("rest_angle",)
    first = {c.effect: c for c in batch.candidates if c.round == 1}
    assert first["rest_angle"].delta_aicc == -300.0 and first["fold_limit"].decisive
    assert first["viscous_damping"].per_file == (2.0, 2.0, 2.0)
    assert not any(c.decisive for c in batch.candidates if c.round == 2)
    assert len(batch.notes) == 1 and "fold_limit" in batch.notes[0]


def test_a_batch_softer_than_declared_moves_the_declared_stiffness(tmp_path):
    """Six bellows whose sub-fold creases are all 20 % softer than declared (kS 0.8, little
    scatter): the population mean's interval excludes 1, so the written problem's kS_hat is
    the declared one times the mean, and the file says it moved."""
    softer = Population(kM_sd=0.0, kS_sd=0.02, rest_sd_deg=0.0, kS_mean=0.8)
    batch_of_builds(NONLINEAR, tmp_path / "files", 6, softer, seed=9)
    new = tmp_path / "new.yaml"
    code = main(["scatter", str(PROBLEM), *sorted(map(str, (tmp_path / "files").glob("*.csv"))),
                 "--out", str(tmp_path / "out"), "--write-problem", str(new),
                 "--candidates", "rest_angle"])  # fmt: skip
    assert code == 0
    population = {p["parameter"]: p for p in json.loads((tmp_path / "out" / "scatter.json")
                                                        .read_text())["population"]}  # fmt: skip
    kS = population["kS_scale"]
    assert kS["mean_differs"] and abs(kS["mean"] - 0.8) <= kS["mean_half_width"]
    declared = tmpopt.load_problem(PROBLEM).crease.kS_hat
    assert tmpopt.load_problem(new).crease.kS_hat == pytest.approx(declared * kS["mean"], rel=1e-9)
    assert "crease.kS_hat: the batch's mean kS_scale" in new.read_text()
