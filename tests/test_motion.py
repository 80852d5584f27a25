"""The jump's equations of motion are written once (:mod:`tmpopt.model.motion`), and the
three transcriptions built on them agree at random states: the simulator's absolute
heights (:mod:`tmpopt.numerics.dynamics`), the design NLP's main-fold angle in Sundman
time (:func:`tmpopt.numerics.nlp.sundman_rates`) and the trajectory fit's bellow height,
in time and in transformed time (:class:`tmpopt.calibration.trajectory.JumpDynamics`).

Every effect of the library that the design model holds is switched on: in the fit as the
effect's parameters, in the simulator and the NLP as the problem-file values it writes
(:func:`tmpopt.calibration.effects.problem_updates`, what ``--write-problem`` does), so
that an effect reaches all three from its one class.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import tmpopt
from tmpopt.calibration.effects import LIBRARY, problem_updates
from tmpopt.calibration.trajectory import JumpDynamics
from tmpopt.model import forcelaw, motion
from tmpopt.numerics.dynamics import phases
from tmpopt.numerics.jumpmodel import JumpModel
from tmpopt.numerics.nlp import Jumper, sundman_rates

from .conftest import PROBLEMS

#: Every effect the design model has a term for, at sizes well off neutral.
EFFECTS = [e for e in LIBRARY.values() if e.in_design_model]
VALUES = {"C": 0.08, "delta_theta_1": -0.05, "delta_theta_2": 0.03, "delta_theta_M0": -0.06,
          "mass_share": 1.4, "eta": 0.07, "F_c": 0.03}  # fmt: skip


def test_the_equations_by_hand():
    """Two masses pushed apart by F: a1 = -F/m1 - g, a2 = F/m2 - g, their difference
    F (1/m1 + 1/m2), the ground's push m1 g + F, the damper's C v^2."""
    F, g, m1, m2, C, v = 0.7, 9.81, 0.02, 0.03, 0.1, 1.5
    assert motion.accelerations(F, g, m1, m2) == pytest.approx((-F / m1 - g, F / m2 - g))
    assert motion.relative_acceleration(F, m1, m2) == pytest.approx(F / m1 + F / m2)
    assert motion.upper_acceleration(F, g, m2) == pytest.approx(F / m2 - g)
    assert motion.ground_reaction(F, g, m1) == pytest.approx(m1 * g + F)
    assert motion.dissipated_power(C, v) == pytest.approx(C * v * v)
    assert motion.bellow_push(F, C, v, 0.2) == pytest.approx(F - C * v + 0.2)
    # Hysteresis and friction oppose the motion: far from rest their direction is the
    # sign of v, so extending at 1.5 m/s the bellow pushes (1 - eta) F - F_c, compressed
    # at -1.5 m/s (1 + eta) F + F_c; the power they take is their force times |v|.
    eta, F_c = 0.1, 0.05
    assert motion.dissipative_terms(F, v, eta, F_c) == pytest.approx(-eta * F - F_c, rel=1e-12)
    assert motion.dissipative_terms(F, -v, eta, F_c) == pytest.approx(eta * F + F_c, rel=1e-12)
    assert motion.dissipative_terms(F, 0.0, eta, F_c) == 0.0  # at rest, smoothed through 0
    terms = motion.dissipative_terms(F, v, eta, F_c)
    assert motion.dissipated_power(C, v, terms) == pytest.approx(C * v * v + (eta * F + F_c) * v)


def test_three_transcriptions_agree_with_every_design_effect_on():
    base = tmpopt.load_problem(PROBLEMS / "nonlinear_jumper.yaml").with_updates(
        {"jumper.damping_Ns_m": 0.02}
    )
    names = [p.name for e in EFFECTS for p in e.parameters]
    assert set(names) == set(VALUES)  # every design effect's every parameter is on
    fit = JumpDynamics(base, EFFECTS)
    q = np.array([VALUES.get(n, 1.0) for n in fit.layout.names])
    problem = base.with_updates(problem_updates(base, EFFECTS, VALUES))
    model = JumpModel.from_problem(problem)
    p = model.parameters(model.kinks())
    pre, flight = (phase.rhs for phase in phases(True, True))
    law = forcelaw.ForceLaw(problem.geometry(), problem.crease_model())
    assert (model.hysteresis_eta, model.coulomb_friction_N) == (VALUES["eta"], VALUES["F_c"])
    jumper = Jumper(model.full_height, model.m1, model.m2, model.g, model.damping,
                    model.hysteresis_eta, model.coulomb_friction_N, 1.0, None, ())  # fmt: skip
    np.testing.assert_allclose(np.ravel(fit.masses(q)), [model.m1, model.m2], rtol=1e-14)

    rng = np.random.default_rng(4)
    for s, v, v1 in zip(rng.uniform(0.3, 0.97, 25), rng.uniform(-2, 2, 25), rng.uniform(-1, 1, 25),
                        strict=True):  # fmt: skip
        h = s * model.full_height
        theta = math.asin(s)
        c = math.cos(theta)
        upper_c, reaction_c, relative_c = (
            float(r) for r in sundman_rates(float(law.force_times_cos_at(theta)), c, v, jumper)
        )  # fmt: skip
        # Before lift-off: the upper mass's acceleration and the ground's push.
        dx, _, _, _, reaction = pre([h, v, 0.0], p)
        by_fit = float(fit.rhs["prejump"]([h, v], q)[1])
        by_tau = float(fit.rhs_tau["prejump"]([theta, v, 0.0], q)[1]) / c
        expected = float(dx[1])
        assert [by_fit, by_tau, upper_c / c] == pytest.approx([expected] * 3, rel=1e-9, abs=1e-9)
        assert float(fit.reaction([h, v], q)) == pytest.approx(float(reaction), rel=1e-9)
        assert float(fit.reaction_c([theta, v], q)) / c == pytest.approx(float(reaction), rel=1e-9)
        assert reaction_c / c == pytest.approx(float(reaction), rel=1e-9)
        # In flight: the bellow's acceleration is the difference of the masses'.
        dx, elastic, _, _ = flight([0.05, v1, 0.05 + h, v1 + v, 0.0], p)
        relative = float(dx[3] - dx[1])
        by_fit = float(fit.rhs["flight"]([h, v], q)[1])
        by_tau = float(fit.rhs_tau["flight"]([theta, v, 0.0], q)[1]) / c
        assert [by_fit, by_tau, relative_c / c] == pytest.approx([relative] * 3, rel=1e-9, abs=1e-9)
        # The power the damper, hysteresis and friction take: C v^2 - terms v.
        terms = motion.dissipative_terms(float(elastic), v, model.hysteresis_eta,
                                         model.coulomb_friction_N)  # fmt: skip
        power = model.damping * v**2 - terms * v
        assert float(dx[4]) == pytest.approx(power, rel=1e-12)
