"""Equivalent viscous damping, Eq. 3.6-3.8, against the formulas evaluated by hand."""

from __future__ import annotations

import math

import pytest

from tmpopt import ProblemError, equivalent_damping


def test_eq_3_6_to_3_8_by_hand():
    m1, m2, k, eta = 0.0258, 0.0257, 43.07, 0.878
    result = equivalent_damping(m1, m2, k, efficiency=eta)
    zeta = (1 - eta) / (4 * math.pi)
    omega = math.sqrt(k * (m1 + m2) / (m1 * m2))
    assert result.zeta_eq == pytest.approx(zeta, rel=1e-14)
    assert result.omega_n_rad_s == pytest.approx(omega, rel=1e-14)
    assert result.damping_Ns_m == pytest.approx(2 * (m1 + m2) * zeta * omega, rel=1e-14)


def test_perfect_efficiency_means_no_damping_and_inputs_are_checked():
    assert equivalent_damping(0.02, 0.02, 50.0, efficiency=1.0).damping_Ns_m == 0.0
    same = equivalent_damping(0.02, 0.02, 50.0, dissipated_over_stored=0.2)
    assert same.damping_Ns_m == pytest.approx(
        equivalent_damping(0.02, 0.02, 50.0, efficiency=0.8).damping_Ns_m
    )
    with pytest.raises(ProblemError, match="exactly one"):
        equivalent_damping(0.02, 0.02, 50.0)
    with pytest.raises(ProblemError, match="efficiency"):
        equivalent_damping(0.02, 0.02, 50.0, efficiency=1.5)
