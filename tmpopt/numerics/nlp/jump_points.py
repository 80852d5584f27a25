"""The design NLP's pointwise functions: everything nonlinear at one collocation point.

At every collocation point the jump NLP (:mod:`tmpopt.numerics.nlp.jump_nlp`) needs the
right-hand side per unit of transformed time (``dt/dtau = S cos(theta_M)``) and, before
lift-off, the ground reaction times ``cos(theta_M)``; in flight, the lower mass's height
``y1`` and the ground margin's ramp. Each is a function of the point's state, its
segment's time scale and the design (and, in flight, of the lift-off state and the
landing time), written here once on a template point, so that the NLP's derivatives are
assembled point by point (:mod:`tmpopt.numerics.pointwise`).

State rows: 0 theta_M, 1 velocity (v2 before lift-off, v_rel in flight), 2 time t.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from tmpopt.model import motion
from tmpopt.numerics.nlp.collocation import Blocks
from tmpopt.numerics.pointwise import PointFunction


@dataclass(frozen=True)
class Jumper:
    """The jumper's symbols the pointwise functions use (expressions of the NLP's design
    variables and parameters).

    Attributes
    ----------
    full : casadi.SX
        Full-extension height N d [m].
    m1, m2 : casadi.SX
        Lower and upper end masses [kg].
    g, damping, eta, friction, ramp : casadi.SX
        Gravity [m/s^2], damping coefficient [N s/m], hysteresis's loss factor [-] and
        Coulomb friction [N] (None, both, in an NLP without them), ground-margin ramp [s].
    lower_height : callable
        ``lower_height(t, theta)``: the lower mass's height in flight [m].
    liftoff_and_landing : tuple
        The decision symbols theta_M, v2 and t at lift-off, and t at landing.
    """

    full: Any
    m1: Any
    m2: Any
    g: Any
    damping: Any
    eta: Any
    friction: Any
    ramp: Any
    lower_height: Callable
    liftoff_and_landing: tuple


def jump_point_functions(V: Blocks, law, jumper: Jumper) -> list[PointFunction]:
    """The pre-jump and the flight pointwise functions of a jump NLP's variables ``V``.

    Parameters
    ----------
    V : Blocks
        The NLP's decision variables, with blocks ``lengths_mm``, ``alpha``, ``S_<segment>``
        and ``x_<segment>`` for the segments prejump, rise and descent.
    law : object
        The force law on the design symbols (``force_times_cos_at(theta_M)``).
    jumper : Jumper

    Returns
    -------
    list of PointFunction
        The pre-jump one (outputs: three right-hand sides, the ground reaction times
        cos(theta_M)) at the pre-jump segment's collocation points, and the flight one
        (three right-hand sides, y1, the ramp factor) at the rise's and then the
        descent's.
    """
    J = jumper
    theta, velocity, t, scale = (ca.SX.sym(name) for name in ("theta", "v", "t", "S"))
    design = ca.vertcat(ca.vec(V.get("lengths_mm")), V.get("alpha"))
    t_land = J.liftoff_and_landing[3]
    c = ca.cos(theta)
    upper_c, reaction_c, relative_c = sundman_rates(law.force_times_cos_at(theta), c, velocity, J)
    prejump_phi = ca.vertcat(scale * (velocity / J.full), scale * upper_c, scale * c, reaction_c)
    flight_phi = ca.vertcat(
        scale * (velocity / J.full),
        scale * relative_c,
        scale * c,
        J.lower_height(t, theta),
        ca.fmin(1, (t_land - t) / J.ramp),
    )
    pre = V.positions("x_prejump")
    liftoff_and_landing = (pre[0, -1], pre[1, -1], pre[2, -1], V.positions("x_descent")[2, -1])
    prejump_index = _point_index(V, "prejump", rows=(0, 1))
    flight_index = np.hstack(
        [_point_index(V, s, (0, 1, 2), liftoff_and_landing) for s in ("rise", "descent")]
    )
    return [
        PointFunction(
            "tmp_prejump_point",
            ca.vertcat(theta, velocity, scale, design),
            prejump_phi,
            prejump_index,
            ca.SX.sym("phi_prejump", prejump_phi.numel(), prejump_index.shape[1]),
        ),
        PointFunction(
            "tmp_flight_point",
            ca.vertcat(theta, velocity, t, scale, design, *J.liftoff_and_landing),
            flight_phi,
            flight_index,
            ca.SX.sym("phi_flight", flight_phi.numel(), flight_index.shape[1]),
        ),
    ]


def sundman_rates(force_c, c, velocity, jumper: Jumper):
    """The equations of motion (:mod:`tmpopt.model.motion`) times ``c = cos(theta_M)``, as
    the NLP's transformed time ``dt = c dtau`` needs them: the push and gravity enter as
    ``F c`` and ``g c``, regular at full extension.

    Parameters
    ----------
    force_c : float or casadi expression
        The elastic force times ``c`` [N] (``force_times_cos_at``).
    c : float or casadi expression
    velocity : float or casadi expression
        ``v2`` before lift-off, ``v_rel`` in flight: the rate the bellow lengthens [m/s].
    jumper : Jumper

    Returns
    -------
    tuple
        The upper mass's acceleration before lift-off, the ground reaction [N] and the
        bellow's acceleration in flight, each times ``c``.
    """
    J = jumper
    # The dissipative terms are affine in (elastic, friction): times c, F c and F_c c.
    terms_c = 0.0
    if J.eta is not None:  # an NLP without hysteresis and friction leaves them out
        terms_c = motion.dissipative_terms(force_c, velocity, J.eta, J.friction * c)
    push_c = motion.bellow_push(force_c, J.damping, velocity * c, terms_c)
    return (
        motion.upper_acceleration(push_c, J.g * c, J.m2),
        motion.ground_reaction(push_c, J.g * c, J.m1),
        motion.relative_acceleration(push_c, J.m1, J.m2),
    )


def _point_index(V: Blocks, segment: str, rows, extra=()) -> np.ndarray:
    """Where the variables of each collocation point of a segment sit in the decision
    vector: its state ``rows``, the segment's scale, the design, then ``extra``."""
    states = V.positions(f"x_{segment}")[list(rows), 1:]
    n = states.shape[1]
    shared = [V.positions(f"S_{segment}")[0, 0], *V.positions("lengths_mm").ravel()]
    shared += [V.positions("alpha")[0, 0], *extra]
    return np.vstack([states, np.repeat(np.array(shared)[:, None], n, axis=1)])
