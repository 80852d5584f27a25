"""Property-based checks of the force law and the simulator over random designs
within the Table 2.2 bounds."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tmpopt.model import compiled, forcelaw
from tmpopt.model import geometry as geo
from tmpopt.numerics.simulate import (
    JumpModel,
    SimulationSettings,
    mechanical_energy,
    simulate_model,
)

CREASE = forcelaw.Crease(0.0186, 0.0946, math.radians(60), math.radians(38), math.radians(70))

designs = st.builds(
    lambda N, c, d, l, m, alpha: forcelaw.Geometry(N, c, d, l, m, math.radians(alpha)),
    st.integers(6, 10),
    st.floats(0.02, 0.04),
    st.floats(0.02, 0.04),
    st.floats(0.02, 0.04),
    st.floats(0.02, 0.04),
    st.floats(30, 70),
)


@settings(max_examples=200, deadline=None)
@given(designs)
def test_force_is_finite_monotone_and_zero_at_rest(geometry):
    fn = compiled.force_function()
    p = compiled.pack_parameters(geometry, CREASE)
    # From folding ratio 0.9 (theta_M = 9 deg) to 99.9 % of full extension.
    s = np.linspace(math.sin(math.radians(9)), 0.999, 400)
    F = np.asarray(fn.map(s.size)(s, p)[0]).ravel()
    assert np.all(np.isfinite(F))
    assert np.all(np.diff(F) < 0)  # a stiffening spring: the force falls as the bellow extends
    rest = float(fn(math.sin(CREASE.theta_M0), p)[0])
    assert abs(rest) < 1e-12


@settings(max_examples=20, deadline=None)
@given(designs)
def test_simulator_conserves_energy_for_random_designs(geometry):
    m1, m2 = geo.end_masses(geometry, (0.017713, 0.017615), 0.000127, 1383.9952, 1.0)
    model = JumpModel(
        geometry=geometry,
        crease=CREASE,
        m1=float(m1),
        m2=float(m2),
        damping=0.0,
        g=9.81,
        compression=float(geo.compression_from_folding_ratio(geometry, CREASE.theta_M0, 0.75)),
    )
    result = simulate_model(model, SimulationSettings(sample_dt_s=0.005))
    if result.status == "full_extension":
        return  # a reported limit of the model, not an energy question
    assert result.success, result.message
    energy = mechanical_energy(model, result.trajectory)
    assert np.max(np.abs(energy - energy[0])) / energy[0] < 1e-6
