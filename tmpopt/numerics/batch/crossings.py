"""Where a step of the lane kernel crosses its events and the force law's kinks, on
DOP853's continuous extension.

The simulator and CasADi's kernel locate a crossing by Illinois passes, each a DOP853
trial step of its own from the step's start (about eight, thirteen right-hand sides
each). At the verification tolerance a Monte Carlo jump crosses a kink about sixty times
and its events about twenty, and those trial steps were a third of its right-hand sides.
The lane kernel takes each crossing but the lift-off from the step's continuous
extension instead (order 7, three right-hand sides more than the step): along the step
each of these event functions is a polynomial, and a safeguarded Newton iteration on it
needs no step at all. The state there is then one real DOP853 step, as before, so only
the crossing's time moves, by the extension's error: at the verification tolerance the
jumps stay within 1e-11 s of the simulator's (``tests/test_batch_simulate.py``).
"""

from __future__ import annotations

import casadi as ca

from tmpopt.numerics.batch.equations import NE, NK, NX, JumpEquations, KernelSymbols
from tmpopt.numerics.integrator import sx_function
from tmpopt.numerics.integrator.dense_output import dop853_coefficients, interpolated

#: Iterations per crossing: Newton's from the chord's crossing, each kept inside the
#: bracket the iterates have shown and replaced by its midpoint when it would leave it
#: (the event functions are smooth within a step: Newton's reaches rounding in 3-4).
ITERATIONS = 8


def crossing_times(model: JumpEquations, entries: range, name: str) -> ca.Function:
    """``(x, phase, h, g0, g1, crossed, constants) -> taus``: for each of the event
    vector's ``entries`` crossed in the step of length ``h`` from ``x`` (``crossed`` 1 or
    0 per entry; ``g0``, ``g1`` the entries at the step's ends, of opposite signs where
    crossed), where it meets zero along the continuous extension [s into the step]; inf
    for the others."""
    S = KernelSymbols(model)
    n = len(entries)
    x, phase, h = ca.SX.sym("x", NX), ca.SX.sym("phase"), ca.SX.sym("h")
    g0, g1, crossed = ca.SX.sym("g0", n), ca.SX.sym("g1", n), ca.SX.sym("crossed", n)
    F = dop853_coefficients(lambda state: model.rhs(state, phase), x, h)
    theta = ca.SX.sym("theta")
    # The flight's event functions, each linear in the state, so a polynomial in theta:
    # the landing, full extension, folded flat, the lower mass's apex, the bellow's peak
    # and the kinks. (The lift-off's ground reaction holds the force law, whose kinks a
    # screening step may cross: it is located by Illinois passes, lane_driver.c.)
    along = model.events(interpolated(F, x, theta), 1)
    taus = []
    for i, entry in enumerate(entries):
        g, rate = along[entry], ca.jacobian(along[entry], theta)
        lo, hi = ca.SX(0), ca.SX(1)
        at = ca.fmin(ca.fmax(g0[i] / (g0[i] - g1[i]), 0), 1)  # the chord's crossing
        for _ in range(ITERATIONS):
            value, slope = (ca.substitute(e, theta, at) for e in (g, rate))
            near = (value > 0) == (g0[i] > 0)  # still on the step start's side
            lo, hi = ca.if_else(near, at, lo), ca.if_else(near, hi, at)
            newton = at - value / slope
            # (Not strictly inside: a converged iterate sits on the bracket's end.)
            at = ca.if_else(ca.logic_and(lo <= newton, newton <= hi), newton, 0.5 * (lo + hi))
        taus.append(ca.if_else(crossed[i] != 0, at * h, ca.inf))
    inputs = [x, phase, h, g0, g1, crossed, S.constants]
    return sx_function(name, inputs, [ca.vertcat(*taus)])


def event_times(model: JumpEquations) -> ca.Function:
    """:func:`crossing_times` of the events (the event vector's first ``NE`` entries)."""
    return crossing_times(model, range(NE), "jump_event_times")


def kink_times(model: JumpEquations) -> ca.Function:
    """:func:`crossing_times` of the kinks (the entries after the events)."""
    return crossing_times(model, range(NE, NE + NK), "jump_kink_times")
