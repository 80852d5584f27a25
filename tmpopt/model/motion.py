"""The jump's equations of motion, written once (Eq. 2.10-2.12, 3.3-3.5).

Two end masses ``m1`` (lower) and ``m2`` (upper) [kg] and the bellow between them. Every
force of the model acts between the masses: ``F`` [N] is the bellow's total push on them
(positive apart), its elastic force (Eq. 2.1-2.9) less the damper's ``C v`` (``v`` the
rate at which the bellow lengthens) and plus any effect's term. Gravity ``g`` [m/s^2]
pulls both down; before lift-off the ground holds the lower mass.

* :func:`bellow_push`: ``F`` from the elastic force, the damping and the effects' terms;
* :func:`accelerations`: both masses in flight, ``a1 = (-F - m1 g) / m1`` and
  ``a2 = (F - m2 g) / m2``;
* :func:`relative_acceleration`: the bellow's ``h'' = a2 - a1 = F / mu`` with the reduced
  mass ``mu = m1 m2 / (m1 + m2)`` (gravity cancels: the centre of mass is ballistic);
* :func:`upper_acceleration`: the upper mass before lift-off, ``(F - m2 g) / m2``;
* :func:`ground_reaction`: the ground's push on the lower mass, ``m1 g + F``; lift-off
  where it reaches 0;
* :func:`dissipated_power`: the damper's ``C v^2`` [W].

Each is generic over floats, NumPy arrays and CasADi SX/MX, like the force law. The three
transcriptions build on them, each in its own states: the simulator's absolute heights
(:mod:`tmpopt.numerics.dynamics`), the design NLP's main-fold angle in Sundman time
(:mod:`tmpopt.numerics.nlp.jump_points`) and the trajectory fit's bellow height
(:mod:`tmpopt.calibration.trajectory.jump_dynamics`). Each equation is linear in
``(F, g)``, so a transcription in transformed time ``dt = cos(theta_M) dtau`` passes
``F cos`` and ``g cos`` and gets the acceleration times ``cos``, regular where ``F`` is not.
"""

from __future__ import annotations


def bellow_push(elastic, damping, extension_rate, terms=0.0):
    """The bellow's total push on the masses [N]: the elastic force less the damper's
    ``C v`` plus the effects' ``terms`` (positive apart)."""
    return elastic - damping * extension_rate + terms


def accelerations(F, g, m1, m2):
    """``(a1, a2)`` [m/s^2] of the lower and upper masses in flight, pushed apart by ``F``."""
    return (-F - m1 * g) / m1, (F - m2 * g) / m2


def reduced_mass(m1, m2):
    """``m1 m2 / (m1 + m2)`` [kg]."""
    return m1 * m2 / (m1 + m2)


def relative_acceleration(F, m1, m2):
    """The bellow's ``h'' = a2 - a1`` in flight [m/s^2]: ``F`` over the reduced mass."""
    return F / reduced_mass(m1, m2)


def upper_acceleration(F, g, m2):
    """The upper mass's acceleration before lift-off [m/s^2] (the lower one rests)."""
    return (F - m2 * g) / m2


def ground_reaction(F, g, m1):
    """The ground's push on the resting lower mass [N]: its weight and the bellow's push
    on it; lift-off where it reaches 0."""
    return m1 * g + F


def dissipated_power(damping, extension_rate):
    """The damper's dissipated power ``C v^2`` [W]."""
    return damping * extension_rate**2
