"""The jump's equations of motion, written once (Eq. 2.10-2.12, 3.3-3.5).

Two end masses ``m1`` (lower) and ``m2`` (upper) [kg] and the bellow between them. Every
force of the model acts between the masses: ``F`` [N] is the bellow's total push on them
(positive apart), its elastic force (Eq. 2.1-2.9) less the damper's ``C v`` (``v`` the
rate at which the bellow lengthens) and plus any effect's term. Gravity ``g`` [m/s^2]
pulls both down; before lift-off the ground holds the lower mass.

* :func:`bellow_push`: ``F`` from the elastic force, the damping and the effects' terms;
* :func:`dissipative_terms`: the terms of hysteresis (a loss factor ``eta`` on the
  elastic force) and Coulomb friction (a constant force ``F_c``), each opposing the
  motion, its direction the extension rate's sign smoothed over
  :data:`SIGN_SMOOTHING_M_S` (:func:`direction`), so that the equations stay
  differentiable;
* :func:`accelerations`: both masses in flight, ``a1 = (-F - m1 g) / m1`` and
  ``a2 = (F - m2 g) / m2``;
* :func:`relative_acceleration`: the bellow's ``h'' = a2 - a1 = F / mu`` with the reduced
  mass ``mu = m1 m2 / (m1 + m2)`` (gravity cancels: the centre of mass is ballistic);
* :func:`upper_acceleration`: the upper mass before lift-off, ``(F - m2 g) / m2``;
* :func:`ground_reaction`: the ground's push on the lower mass, ``m1 g + F``; lift-off
  where it reaches 0;
* :func:`dissipated_power`: the power the damper and those terms take, ``C v^2 - terms v``
  [W].

Each is generic over floats, NumPy arrays and CasADi SX/MX, like the force law. The three
transcriptions build on them, each in its own states: the simulator's absolute heights
(:mod:`tmpopt.numerics.dynamics`), the design NLP's main-fold angle in Sundman time
(:mod:`tmpopt.numerics.nlp.jump_points`) and the trajectory fit's bellow height
(:mod:`tmpopt.calibration.trajectory.jump_dynamics`). Each equation is linear in
``(F, g)``, so a transcription in transformed time ``dt = cos(theta_M) dtau`` passes
``F cos`` and ``g cos`` and gets the acceleration times ``cos``, regular where ``F`` is not.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Speed [m/s] over which the sign of the extension rate is smoothed (tanh) for the
#: direction-dependent forces, so that the equations stay differentiable.
SIGN_SMOOTHING_M_S = 0.05


def direction(extension_rate):
    """The sign of the extension rate [m/s], smoothed: ``tanh(v / SIGN_SMOOTHING_M_S)``
    (+1 extending, unloading; -1 compressing, loading)."""
    ratio = extension_rate / SIGN_SMOOTHING_M_S
    if isinstance(ratio, (ca.SX, ca.MX, ca.DM)):
        return ca.tanh(ratio)
    return np.tanh(ratio)


def hysteresis_term(loss_factor, elastic, sign):
    """Hysteresis's force [N]: the elastic force times ``1 + eta`` while the bellow is
    compressed (loading, ``sign`` -1) and ``1 - eta`` while it extends (unloading, +1)."""
    return -loss_factor * elastic * sign


def coulomb_term(friction, sign):
    """Coulomb friction's force [N]: ``F_c`` against the motion (``sign`` its direction)."""
    return -friction * sign


def dissipative_terms(elastic, extension_rate, loss_factor, friction):
    """Hysteresis's and Coulomb friction's terms [N] at elastic force ``elastic`` [N] and
    extension rate ``v`` [m/s] (:func:`direction` smooths its sign). Affine in ``(elastic,
    friction)``, so a transcription in transformed time passes ``F cos`` and ``F_c cos``."""
    sign = direction(extension_rate)
    return hysteresis_term(loss_factor, elastic, sign) + coulomb_term(friction, sign)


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


def dissipated_power(damping, extension_rate, terms=0.0):
    """The power [W] the damper and the dissipative ``terms`` (:func:`dissipative_terms`)
    take from the motion: ``C v^2 - terms v``."""
    return damping * extension_rate**2 - terms * extension_rate
