"""The integrator's step control and the Illinois pass as CasADi expressions.

:func:`tmpopt.numerics.integrator.loop.integrate` runs them in Python; the simulator's compiled
batch (:mod:`tmpopt.numerics.integrator.compiled_loop`) and the batch kernel
(:mod:`tmpopt.numerics.batch.kernel`) run them compiled, operation for operation, each
with its own state and its own way of evaluating an event at a trial point, and both build
them from these functions.
"""

from __future__ import annotations

import casadi as ca

from tmpopt.numerics.integrator.steps import (
    ERROR_EXPONENT,
    EVENT_TIME_TOL,
    MAX_FACTOR,
    MIN_FACTOR,
    SAFETY,
)


def step_sizes(h, error, rejected):
    """``(h_next, h_shrunk)`` after a step of length ``h`` with error norm ``error``:
    Hairer's control as :func:`~tmpopt.numerics.integrator.loop.integrate` has it, the next
    step after an acceptance (no growth right after a rejection) and the retry after a
    rejection."""
    grow = ca.if_else(error == 0, MAX_FACTOR, ca.fmin(MAX_FACTOR, SAFETY * error**ERROR_EXPONENT))
    h_next = h * ca.if_else(rejected != 0, ca.fmin(1.0, grow), grow)
    shrink = ca.if_else(
        ca.fabs(error) < ca.inf, ca.fmax(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT), MIN_FACTOR
    )
    return h_next, h * shrink


def illinois_trial(state, h):
    """The trial fraction of an Illinois pass of ``steps.locate_event``'s loop over ``state =
    [lo, hi, f_lo, f_hi, side, done]`` (CasADi expressions), and whether the bracket has
    converged to :data:`EVENT_TIME_TOL` of the step ``h``: ``(tau, converged)``."""
    lo, hi, f_lo, f_hi = (state[i] for i in range(4))
    converged = hi - lo <= EVENT_TIME_TOL * ca.fmax(h, 1e-300)
    tau = ca.if_else(f_hi != f_lo, (lo * f_hi - hi * f_lo) / (f_hi - f_lo), 0.5 * (lo + hi))
    return ca.if_else(ca.logic_and(lo < tau, tau < hi), tau, 0.5 * (lo + hi)), converged


def illinois_update(state, tau, converged, f):
    """The state after an Illinois pass with the event's value ``f`` at the trial ``tau``
    (:func:`illinois_trial`), operation for operation as ``steps.locate_event`` does it; a
    converged or finished state is kept."""
    lo, hi, f_lo, f_hi, side, done = (state[i] for i in range(6))
    same = (f > 0) == (f_lo > 0)
    moved = ca.vertcat(
        ca.if_else(same, tau, lo),
        ca.if_else(same, hi, tau),
        ca.if_else(same, f, ca.if_else(side == 1, f_lo * 0.5, f_lo)),
        ca.if_else(same, ca.if_else(side == -1, f_hi * 0.5, f_hi), f),
        ca.if_else(same, -1, 1),
        0,
    )
    stepped = ca.if_else(f == 0, ca.vertcat(tau, tau, f_lo, f_hi, side, 1), moved)
    finished = ca.vertcat(lo, hi, f_lo, f_hi, side, 1)
    return ca.if_else(ca.logic_or(done != 0, converged), finished, stepped)
