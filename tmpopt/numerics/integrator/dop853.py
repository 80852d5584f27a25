"""DOP853: the explicit Runge-Kutta method of order 8 with its embedded error estimators of
orders 5 and 3, as one compiled CasADi step (:func:`dop853_stepper`), and Hairer's first
step (:func:`initial_step`).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from tmpopt.numerics.integrator import dop853_tableau as tableau
from tmpopt.numerics.integrator.steps import crossed_symbolic, sx_function


def dop853_stepper(rhs: ca.Function, event_values: ca.Function, name: str, events, kinks):
    """One DOP853 step as a CasADi function.

    Parameters
    ----------
    rhs : casadi.Function
        ``(x, p) -> dx/dt`` (only the first output is used).
    event_values : casadi.Function
        ``(x, p) -> g``: the event functions at a state (a column).
    name : str
    events : sequence of EventSpec
        The events watched (their entries and directions).
    kinks : sequence of int
        The entries of ``g`` that are ``s - kink`` (unused ones NaN).

    Returns
    -------
    casadi.Function
        ``(x, h, p, rtol, atol, g_old, sides) -> (x_new, error_norm, g_new, alert)``:
        the error norm is infinite when the new state is not finite; ``alert`` is
        non-zero when an event crossed in the step (from ``g_old`` to ``g_new``) or a kink
        changed side (``sides``: +1/-1 per kink entry, 0 for an unused one), so that the
        caller inspects only such steps.
    """
    nx = rhs.size1_in(0)
    x = ca.SX.sym("x", nx)
    h = ca.SX.sym("h")
    p = ca.SX.sym("p", rhs.size1_in(1))
    rtol, atol = ca.SX.sym("rtol"), ca.SX.sym("atol")

    def f(state):
        return rhs(state, p)[0] if rhs.n_out() > 1 else rhs(state, p)

    stages, x_new = dop853_stages(f, x, h)
    error = dop853_error(stages, x, x_new, h, rtol, atol, nx)
    g = event_values(x_new, p)
    g_old = ca.SX.sym("g_old", g.numel())
    sides = ca.SX.sym("sides", len(kinks))
    alert = ca.SX(0)
    for e in events:
        alert += crossed_symbolic(g_old, g, e)
    for j, k in enumerate(kinks):
        side_new = ca.if_else(g[k] > 0, 1, -1)
        alert += ca.fabs(side_new - sides[j]) > 1
    return sx_function(name, [x, h, p, rtol, atol, g_old, sides], [x_new, error, g, alert])


def dop853_stages(f, x, h) -> tuple[list, ca.SX]:
    """DOP853's twelve stages from ``x`` over a step ``h``, the new state, and the
    derivative there appended as the thirteenth stage."""
    stages = [f(x)]
    for s in range(1, tableau.N_STAGES):
        increment = sum(a * stages[j] for j, a in enumerate(tableau.A[s]) if a != 0.0)
        stages.append(f(x + h * increment))
    x_new = x + h * sum(b * k for b, k in zip(tableau.B, stages, strict=True))
    stages.append(f(x_new))
    return stages, x_new


def dop853_error(stages, x, x_new, h, rtol, atol, n):
    """Hairer's error norm of a DOP853 step (as SciPy's ``solve_ivp``) over ``n`` states,
    infinite when the new state is not finite (a stage beyond the model's domain)."""
    scale = atol + ca.fmax(ca.fabs(x), ca.fabs(x_new)) * rtol
    err5 = sum(e * k for e, k in zip(tableau.E5, stages, strict=True) if e != 0.0) / scale
    err3 = sum(e * k for e, k in zip(tableau.E3, stages, strict=True) if e != 0.0) / scale
    err5_2, err3_2 = ca.sumsqr(err5), ca.sumsqr(err3)
    denominator = err5_2 + 0.01 * err3_2
    error = ca.if_else(denominator > 0, ca.fabs(h) * err5_2 / ca.sqrt(denominator * n), ca.SX(0.0))
    # (Not "total - total == 0" for finiteness: CasADi simplifies that to true.)
    return ca.if_else(ca.fabs(ca.sum1(x_new)) < ca.inf, error, ca.inf)


def initial_step(rhs, f0, x0, rtol, atol, t_span) -> float:
    """Hairer's first step size for an order-7 error estimator (as SciPy's
    ``selectinitial_step``)."""
    scale = atol + np.abs(x0) * rtol
    d0 = np.linalg.norm(x0 / scale) / math.sqrt(x0.size)
    d1 = np.linalg.norm(f0 / scale) / math.sqrt(x0.size)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, t_span)
    f1 = rhs(x0 + h0 * f0)
    d2 = np.linalg.norm((f1 - f0) / scale) / math.sqrt(x0.size) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100 * h0, h1, t_span)
