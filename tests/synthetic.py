"""Synthetic measurements with known effects in them, for the calibration tests.

Trajectories come from tmpopt's reference simulator (DOP853 with events, a method
independent of the fit's Runge-Kutta shooting) wherever the simulator has the effect
as a problem setting (damping, sheet-mass share, fold limits, rest angle). Hysteresis,
Coulomb friction and the out-of-library air drag are integrated here with SciPy from
the force law, written out independently of :mod:`tmpopt.trajectory_fit`.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from tmpopt.calibration.data import read_measurements
from tmpopt.model import compiled
from tmpopt.numerics.simulate import SimulationSettings, simulate

#: The video of Section 3.3: 240 frames per second, tracking noise ~0.5 mm.
FPS = 240
VIDEO_NOISE_M = 0.5e-3
#: The width of the smoothed sign in the fit's direction-dependent forces [m/s].
SIGN_SMOOTHING = 0.05


def write_trajectory(path, t, y1, y2, noise, seed):
    rng = np.random.default_rng(seed)
    y1 = np.abs(y1 + noise * rng.standard_normal(t.size))  # a height is never negative
    y2 = y2 + noise * rng.standard_normal(t.size)
    pd.DataFrame({"time_s": t, "y1_m": y1, "y2_m": y2}).to_csv(path, index=False)
    return read_measurements(path)


def simulated_trajectory(problem, path, noise=VIDEO_NOISE_M, seed=0):
    """Frames at 240/s from release to landing of the reference simulator's jump."""
    result = simulate(problem, SimulationSettings(rtol=1e-11, atol=1e-13))
    t = np.arange(0.0, result.landing_time_s, 1 / FPS)
    states = result.states_at(t)
    return write_trajectory(path, t, states["y1_m"], states["y2_m"], noise, seed)


def integrated_trajectory(
    problem, path, *, eta=0.0, friction_N=0.0, drag_kg_m=0.0, noise=VIDEO_NOISE_M, seed=0
):
    """Frames of a jump with a loss factor ``eta`` (force times 1 - eta sgn(dh/dt)), a
    Coulomb force ``friction_N`` opposing dh/dt (both with the sign smoothed by
    tanh(v / 0.01 m/s)), and/or air drag ``drag_kg_m v|v|`` on each mass (outside the
    library: it acts on the centre of mass)."""
    geometry, crease = problem.geometry(), problem.crease_model()
    m1, m2 = problem.masses()
    g = problem.jumper.g
    full = geometry.N * geometry.d
    force = compiled.force_function(crease.stiffening)
    p = compiled.pack_parameters(geometry, crease)

    def bellow(h, v_rel):
        elastic = float(force(h / full, p)[0])
        direction = math.tanh(v_rel / SIGN_SMOOTHING)
        return elastic * (1 - eta * direction) - friction_N * direction

    def pre(t, x):
        y2, v2 = x
        F = bellow(y2, v2)
        return [v2, (F - m2 * g - drag_kg_m * v2 * abs(v2)) / m2]

    def liftoff(t, x):
        return m1 * g + bellow(x[0], x[1])

    liftoff.terminal, liftoff.direction = True, -1

    def flight(t, x):
        y1, v1, y2, v2 = x
        F = bellow(y2 - y1, v2 - v1)
        return [
            v1,
            (-F - m1 * g - drag_kg_m * v1 * abs(v1)) / m1,
            v2,
            (F - m2 * g - drag_kg_m * v2 * abs(v2)) / m2,
        ]

    def landing(t, x):
        return x[0] + 1e-12

    landing.terminal, landing.direction = True, -1
    h0 = float(geometry.N * geometry.d * math.sin(crease.theta_M0)) - problem.compression_m()
    options = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-13, "dense_output": True}
    first = solve_ivp(pre, (0, 1), [h0, 0.0], events=liftoff, **options)
    t_lo = float(first.t_events[0][0])
    y2_lo, v2_lo = first.y_events[0][0]
    second = solve_ivp(
        flight, (t_lo, t_lo + 2), [0.0, 0.0, y2_lo, v2_lo], events=landing, **options
    )
    t_land = float(second.t_events[0][0])
    t = np.arange(0.0, t_land, 1 / FPS)
    before = t <= t_lo
    y1 = np.zeros(t.size)
    y2 = np.zeros(t.size)
    y2[before] = first.sol(t[before])[0]
    later = second.sol(t[~before])
    y1[~before], y2[~before] = later[0], later[2]
    return write_trajectory(path, t, y1, y2, noise, seed)
