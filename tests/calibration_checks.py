"""What every calibration test asserts about a fit, written once.

A 95 % interval misses its truth in one case of twenty. A test that asserts k parameters
each inside its own 95 % interval would fail by chance far more often than one in twenty,
so the intervals are widened for the family (Bonferroni: each at the 1 - 0.05 / k level)
and the claim tested is the honest one: every parameter inside its family-wise interval.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

import tmpopt

from .conftest import PROBLEMS


def family_factor(k: int) -> float:
    """How much wider than a 95 % interval the family-wise interval of k parameters is."""
    return float(stats.norm.ppf(1 - 0.025 / max(k, 1)) / stats.norm.ppf(0.975))


def assert_recovered(fit, truth: dict, relative: float | None = 0.2) -> None:
    """Every named parameter has a finite interval that holds its truth (family-wise), and
    is within ``relative`` of it (when given and the truth is not zero)."""
    factor = family_factor(len(truth))
    for name, value in truth.items():
        i = fit.names.index(name)
        half = fit.ci95[i]
        assert math.isfinite(half) and half > 0, (name, fit.ci_reason(i))
        assert abs(fit.values[i] - value) <= factor * half, (name, fit.values[i], value, half)
        if relative is not None and value != 0:
            assert abs(fit.values[i] - value) <= relative * abs(value), (name, fit.values[i], value)


def video_truth(truth: list[dict], fit) -> dict:
    """The nuisances a video generator put in, under the fit's names (fitted trials only)."""
    values = {}
    for j, trial in enumerate(truth):
        for name, key in (
            ("release_time", "release_time"),
            ("release_height", "release_height"),
            ("y1_offset", "y1_offset"),
            ("y2_offset", "y2_offset"),
        ):
            full = f"{name}_trial_{j}"
            if full in fit.names:
                values[full] = float(trial[key])
    return values


def assert_selected(selection, effect: str | None, noise: float) -> None:
    """The four claims of a case with an undeclared effect in it (or none): only that
    effect is selected, the residual is noise, the error after is near the noise and the
    error before was not."""
    expected = () if effect is None else (effect,)
    assert selection.selected == expected, [n.text for n in selection.notes]
    assert selection.consistent_with_noise, selection.whiteness_test
    assert selection.final.rmse <= 1.3 * noise
    if effect is not None:
        assert selection.baseline.rmse > 2 * noise


def assert_valid_json(path) -> dict:
    """A report that parses as strict JSON: no NaN, no Infinity."""
    import json

    def refuse(constant):
        raise AssertionError(f"{path} holds {constant}, which is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def no_bad_numbers(frame) -> bool:
    """No inf in a table (empty cells are fine; a NaN read back is an empty cell)."""
    numbers = frame.select_dtypes("number").to_numpy(dtype=float)
    return not np.isinf(numbers).any()


def bench_problem(bellow, **updates):
    """A problem file declaring ``bellow`` (its Table 2.2 design and crease stiffness)."""
    base = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml")
    return base.with_updates(
        {
            "name": "bench",
            "tmp": {
                "N": bellow.N,
                "c": bellow.c,
                "d": bellow.d,
                "l": bellow.l,
                "m": bellow.m,
                "alpha_deg": bellow.alpha_deg,
            },
            "crease.kM_hat": bellow.km_pul,
            "crease.kS_hat": bellow.ks_pul,
            "compression": {"displacement_m": 0.080},
            **updates,
        }
    )
