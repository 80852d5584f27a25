"""The force law against Eq. 2.1-2.9 written out by hand, a second method for the
energy, finite differences for the Jacobian, and the numbers quoted in the thesis."""

from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from tmpopt.model import compiled, forcelaw

REFERENCE = json.loads((Path(__file__).parent / "reference" / "design_md_values.json").read_text())

FIG22 = forcelaw.Geometry(N=8, c=0.03, d=0.03, l=0.03, m=0.03, alpha=math.radians(40))
FIG22_CREASE = forcelaw.Crease(
    kM_hat=0.005,
    kS_hat=0.005,
    theta_M0=math.radians(60),
    theta_1=math.radians(38),
    theta_2=math.radians(70),
)
NONLINEAR = forcelaw.Geometry(N=8, c=0.0211, d=0.0342, l=0.0399, m=0.0232, alpha=math.radians(30))
NONLINEAR_CREASE = forcelaw.Crease(
    0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70)
)


def hand_force(u, N, c, d, l, m, alpha_deg, kM_hat, kS_hat, thM0_deg, th1_deg, th2_deg, mff=1.0):
    """Eq. 2.1-2.9 exactly as printed, with the piecewise sec^2 of Eq. 2.8/2.9."""
    a = math.radians(alpha_deg)
    thM0, th1, th2 = (math.radians(x) for x in (thM0_deg, th1_deg, th2_deg))

    def angles(theta_M):
        theta_G = 2 * math.atan(math.tan(a) * math.cos(theta_M))  # Eq. 2.3
        theta_S = math.acos(math.sin(theta_G / 2) / math.sin(a))  # Eq. 2.4
        return theta_G, theta_S

    def inflate(k0, theta):  # Eq. 2.8 / 2.9
        if theta < th1:
            return k0 / math.cos(math.pi * (theta - th1) / (3.5 * th1)) ** 2
        if theta > th2:
            return k0 / math.cos(math.pi * (theta - th2) / (2 * math.pi - 3.5 * th2)) ** 2
        return k0

    theta_M = math.asin(math.sin(thM0) - u / (N * d))  # Eq. 2.2
    theta_G, theta_S = angles(theta_M)
    _, theta_S0 = angles(thM0)
    kM = inflate(kM_hat * (l + m + c), theta_M)  # Eq. 2.5
    kS = inflate(kS_hat * d / math.sin(a), theta_S)  # Eq. 2.6
    main = mff * kM * (N - 1) / N * (theta_M - thM0)
    sub = (
        kS
        * math.cos(theta_G / 2) ** 3
        * math.sin(theta_M)
        / (math.cos(a) * math.sin(theta_S))
        * (theta_S - theta_S0)
    )
    lead = -32 / (d * math.cos(theta_M))  # Eq. 2.1
    return lead * (main + sub), lead * main, lead * sub, theta_M, theta_S


def model_force(u, geometry, crease):
    s = forcelaw.fold_state_from_displacement(u, geometry, crease.theta_M0)
    return forcelaw.force_components(s, geometry, crease)


@pytest.mark.parametrize(
    "u",
    [-0.03, -0.01, 0.0, 0.02, 0.06, 0.10, 0.125],
    ids=lambda u: f"u={u}",
)
@pytest.mark.parametrize("mff", [1.0, 0.4])
def test_force_matches_equations_by_hand(u, mff):
    crease = forcelaw.Crease(
        0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70), mff
    )
    F_main, F_sub = model_force(u, NONLINEAR, crease)
    expected = hand_force(u, 8, 0.0211, 0.0342, 0.0399, 0.0232, 30, 0.0186, 0.0946, 60, 38, 70, mff)
    assert float(F_main) == pytest.approx(expected[1], rel=1e-12, abs=1e-12)
    assert float(F_sub) == pytest.approx(expected[2], rel=1e-12, abs=1e-12)


def test_hand_cases_cover_all_three_stiffening_regions():
    # Compressed far: theta_M below 38 deg; extended: theta_M above 70 deg.
    below = hand_force(0.125, 8, 0.0211, 0.0342, 0.0399, 0.0232, 30, 0.0186, 0.0946, 60, 38, 70)
    above = hand_force(-0.03, 8, 0.0211, 0.0342, 0.0399, 0.0232, 30, 0.0186, 0.0946, 60, 38, 70)
    assert math.degrees(below[3]) < 38 and math.degrees(above[3]) > 70


def test_force_is_zero_at_rest_and_pushes_when_compressed():
    F_rest = forcelaw.force(math.sin(math.radians(60)), NONLINEAR, NONLINEAR_CREASE)
    assert abs(float(F_rest)) < 1e-14
    s_compressed = forcelaw.fold_state_from_displacement(0.05, NONLINEAR, NONLINEAR_CREASE.theta_M0)
    s_extended = forcelaw.fold_state_from_displacement(-0.02, NONLINEAR, NONLINEAR_CREASE.theta_M0)
    assert float(forcelaw.force(s_compressed, NONLINEAR, NONLINEAR_CREASE)) > 0
    assert float(forcelaw.force(s_extended, NONLINEAR, NONLINEAR_CREASE)) < 0


def test_design_md_reference_forces():
    for key, geometry, crease in (
        ("nonlinear", NONLINEAR, NONLINEAR_CREASE),
        (
            "linear",
            forcelaw.Geometry(N=8, c=0.034, d=0.0216, l=0.0317, m=0.0391, alpha=math.radians(50)),
            forcelaw.Crease(0.0946, 0.0186, math.radians(60), math.radians(38), math.radians(70)),
        ),
    ):
        ref = REFERENCE[key]["force_at_0.110_N"]
        F = sum(float(x) for x in model_force(0.110, geometry, crease))
        assert F == pytest.approx(ref["value"], abs=ref["tol"])


def test_figure_2_2_crease_lengths():
    main, sub = forcelaw.crease_lengths(FIG22)
    assert float(main) * 1e3 == pytest.approx(90.0, abs=1e-9)
    # The thesis quotes 46.6 mm; d / sin(40 deg) = 46.67 mm.
    assert float(sub) * 1e3 == pytest.approx(46.6, abs=0.1)


def test_stiffening_factor_equals_piecewise_sec2():
    th1, th2 = math.radians(38), math.radians(70)
    for deg in np.linspace(1, 89, 177):
        theta = math.radians(deg)
        if theta < th1:
            expected = 1 / math.cos(math.pi * (theta - th1) / (3.5 * th1)) ** 2
        elif theta > th2:
            expected = 1 / math.cos(math.pi * (theta - th2) / (2 * math.pi - 3.5 * th2)) ** 2
        else:
            expected = 1.0
        assert float(forcelaw.stiffening_factor(theta, th1, th2)) == pytest.approx(
            expected, rel=1e-13
        )


def test_stiffening_is_c1_at_both_limits():
    th1, th2 = math.radians(38), math.radians(70)
    theta = ca.SX.sym("theta")
    k = forcelaw.stiffening_factor(theta, th1, th2)
    dk = ca.Function("dk", [theta], [ca.jacobian(k, theta)])
    for limit in (th1, th2):
        left, right = float(dk(limit - 1e-9)), float(dk(limit + 1e-9))
        assert abs(left - right) < 1e-6
        assert float(forcelaw.stiffening_factor(limit, th1, th2)) == pytest.approx(1.0)


def test_symbolic_force_has_no_nan_where_if_else_would():
    # The upper-branch sec^2 is singular near 12.5 deg; the branch-free form must stay finite.
    fn = compiled.force_function()
    p = compiled.pack_parameters(NONLINEAR, NONLINEAR_CREASE)
    s_values = np.sin(np.radians(np.linspace(5, 89.9, 2000)))
    F = np.asarray(fn.map(s_values.size)(s_values, p)[0]).ravel()
    assert np.all(np.isfinite(F))
    s = ca.SX.sym("s")
    grad = ca.Function("g", [s], [ca.jacobian(forcelaw.force(s, NONLINEAR, NONLINEAR_CREASE), s)])
    assert math.isfinite(float(grad(math.sin(math.radians(12.5)))))


def test_casadi_function_agrees_with_direct_numeric_evaluation():
    fn = compiled.force_function()
    p = compiled.pack_parameters(FIG22, FIG22_CREASE)
    for s in (0.3, 0.5, 0.8, 0.95):
        F, F_main, F_sub, _ = (float(v) for v in fn(s, p))
        main, sub = forcelaw.force_components(s, FIG22, FIG22_CREASE)
        assert F_main == pytest.approx(float(main), rel=1e-14)
        assert F_sub == pytest.approx(float(sub), rel=1e-14)
        assert F == pytest.approx(float(main) + float(sub), rel=1e-14)


def test_jacobian_matches_finite_differences():
    u = ca.SX.sym("u")
    design = ca.SX.sym("x", 5)  # c, d, l, m, alpha
    geometry = forcelaw.Geometry(
        N=8, c=design[0], d=design[1], l=design[2], m=design[3], alpha=design[4]
    )
    s = forcelaw.fold_state_from_displacement(u, geometry, NONLINEAR_CREASE.theta_M0)
    F = forcelaw.force(s, geometry, NONLINEAR_CREASE)
    args = ca.vertcat(u, design)
    f = ca.Function("f", [args], [F])
    J = ca.Function("J", [args], [ca.jacobian(F, args)])
    x0 = np.array([0.1, 0.0211, 0.0342, 0.0399, 0.0232, math.radians(30)])
    analytic = np.asarray(J(x0)).ravel()
    for i in range(x0.size):
        h = 1e-6 * max(abs(x0[i]), 1e-3)
        step = np.zeros_like(x0)
        step[i] = h
        fd = (float(f(x0 + step)) - float(f(x0 - step))) / (2 * h)
        assert analytic[i] == pytest.approx(fd, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("u_end", [0.132, 0.05, -0.03])
@pytest.mark.parametrize("stiffening", [True, False])
def test_closed_form_energy_matches_quadrature_of_force(u_end, stiffening):
    crease = forcelaw.Crease(
        0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70), 0.4, stiffening
    )

    def F(u):
        return sum(float(x) for x in model_force(u, NONLINEAR, crease))

    by_quadrature, _ = quad(
        F, 0.0, u_end, epsabs=1e-13, epsrel=1e-12, limit=200, points=[0.0, u_end]
    )
    s = forcelaw.fold_state_from_displacement(u_end, NONLINEAR, crease.theta_M0)
    closed = float(forcelaw.stored_energy(s, NONLINEAR, crease))
    assert closed == pytest.approx(by_quadrature, rel=1e-9)
    assert closed > 0


def test_main_fold_factor_scales_only_the_main_fold_term():
    s = 0.5
    full = forcelaw.force_components(s, NONLINEAR, NONLINEAR_CREASE)
    crease = forcelaw.Crease(
        0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70), 0.4
    )
    scaled = forcelaw.force_components(s, NONLINEAR, crease)
    assert float(scaled[0]) == pytest.approx(0.4 * float(full[0]), rel=1e-14)
    assert float(scaled[1]) == pytest.approx(float(full[1]), rel=1e-14)


def test_kink_fold_states_are_where_a_fold_angle_meets_a_limit():
    geometry = forcelaw.Geometry(9, 0.0236, 0.0300, 0.0236, 0.020, 0.6343)
    crease = forcelaw.Crease(0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70))
    kinks = compiled.kink_fold_states(geometry, crease)
    angles = [forcelaw.fold_angles(s, geometry.alpha) for s in kinks]
    hits = sorted(
        round(math.degrees(float(getattr(a, name))), 9)
        for a in angles
        for name in ("theta_M", "theta_S")
        if abs(math.degrees(float(getattr(a, name))) - 38) < 1e-9
        or abs(math.degrees(float(getattr(a, name))) - 70) < 1e-9
    )
    assert hits == [38.0, 38.0, 70.0, 70.0]  # each fold meets each limit once
    assert np.all(np.diff(kinks) > 0)
    unstiffened = forcelaw.Crease(
        0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70), stiffening=False
    )
    assert compiled.kink_fold_states(geometry, unstiffened).size == 0


def test_the_sub_fold_kink_is_the_root_of_eq_2_4_across_the_alpha_range():
    """The closed-form sub-fold kink s = sin(L) / sqrt(1 - cos^2(L) sin^2(alpha)) against a
    root search of theta_S(s) = L on Eq. 2.3/2.4 themselves, over alpha of Table 2.2 and
    beyond and limits from 5 to 85 deg: the same state to 1e-14."""
    from scipy.optimize import brentq

    rng = np.random.default_rng(4)
    for alpha, limit in zip(rng.uniform(0.35, 1.4, 60), rng.uniform(0.09, 1.48, 60), strict=True):

        def gap(s, alpha=alpha, limit=limit):
            return float(forcelaw.fold_angles(s, alpha).theta_S) - limit

        root = brentq(gap, 1e-6, 1 - 1e-12, xtol=1e-15, rtol=1e-15)
        geometry = forcelaw.Geometry(9, 0.0236, 0.0300, 0.0236, 0.020, float(alpha))
        crease = forcelaw.Crease(0.0186, 0.0946, math.radians(60), float(limit), 1.5)
        kinks = compiled.kink_fold_states(geometry, crease)
        assert kinks.size == 4
        assert np.min(np.abs(kinks - root)) < 1e-14


def test_a_crease_is_its_vector_in_one_order_everywhere():
    """Crease.to_vector/from_vector round-trip, and the compiled force law's parameter
    vector holds the crease in that order after the geometry."""
    from tmpopt.model import compiled
    from tmpopt.model.forcelaw import Crease, Geometry

    crease = Crease(0.0186, 0.0946, 1.05, 0.66, 1.22, 0.4, stiffening=False)
    assert Crease.from_vector(crease.to_vector(), stiffening=False) == crease
    assert crease.to_vector() == [0.0186, 0.0946, 1.05, 0.66, 1.22, 0.4]
    geometry = Geometry(8, 0.02, 0.03, 0.04, 0.02, 0.5)
    packed = compiled.pack_parameters(geometry, crease)
    assert packed[6:] == crease.to_vector()
    assert compiled.PARAMETER_NAMES[6:] == Crease.FIELDS
