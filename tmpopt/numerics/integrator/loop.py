"""An event-detecting DOP853 integrator whose steps are compiled CasADi functions: the loop.

One step of the explicit Runge-Kutta method of order 8 (DOP853, with its embedded
error estimators of orders 5 and 3) is one CasADi function of the state, the step
length and the model's parameters: it returns the new state, the error norm of
Hairer's code (as SciPy's ``solve_ivp`` computes it) and the event functions at the new
state. Python only keeps the step size and watches the event functions change sign, so
a jump takes a few thousand function calls instead of tens of thousands of Python
right-hand-side evaluations.

* **Step control** is Hairer's: ``h *= min(10, 0.9 err^(-1/8))`` after an accepted step,
  ``max(0.2, 0.9 err^(-1/8))`` after a rejected one, no growth right after a rejection.
* **Events** are located by the Illinois method on the step itself (``x(t0 + tau)`` is a
  DOP853 step of length tau from the step's start), to the last bits of the time.
* **Kinks** of the force law (where it is C1 but not C2, at the fold limits) are never
  stepped across: a step that would cross one is cut to end on it, and the integration
  continues from there, which keeps the method's order.
* **Dense output** (:mod:`tmpopt.numerics.integrator.dense_output`) is a DOP853 step from the last
  accepted point before each requested time, so states anywhere in the jump are as
  accurate as the steps themselves.
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.numerics.integrator.dop853 import initial_step
from tmpopt.numerics.integrator.steps import (
    ERROR_EXPONENT,
    MAX_FACTOR,
    MAX_STEPS,
    MIN_FACTOR,
    SAFETY,
    EventSpec,
    Path,
    Step,
    locate_event,
    record_events,
    step_kinks,
)


# Long: the integrator's loop (a step, its error control, the events, the kinks) kept in
# one piece: it runs once per step of every simulated jump, and its state (step size,
# event signs, the next kink) is shared by every part.
def integrate(
    step: Step,
    x0,
    t0: float,
    t_end: float,
    g0,
    events: list[EventSpec],
    kinks: list[int],
    rhs,
    first_step: float | None = None,
    batch=None,
) -> Path:
    """Integrate from ``(t0, x0)`` until ``t_end`` or a terminal event.

    Parameters
    ----------
    step : Step
        The compiled stepper with its parameters and tolerances.
    x0 : array
        Initial state.
    t0, t_end : float
        Time span [s].
    g0 : array
        The event functions at ``x0``.
    events : list of EventSpec
    kinks : list of int
        Indices of the event vector whose zero is a kink of the right-hand side (NaN
        entries are unused kinks).
    rhs : callable
        ``rhs(x) -> dx/dt`` (an array), for the first step size.
    first_step : float, optional
        The first step size to try (e.g. the one reached before a restart).
    batch : tmpopt.numerics.integrator.compiled_loop.Batch, optional
        The same stepper's compiled batch: the steps between events and kinks run in it,
        many to a call, instead of one Python pass each (the same points to the bit).

    Returns
    -------
    Path
    """
    rtol, atol = step.rtol, step.atol
    x = np.asarray(x0, float).copy()
    t = float(t0)
    g = np.asarray(g0, float).copy()
    path = Path(times=[t], states=[x.copy()], events={e.name: [] for e in events})
    h = first_step or initial_step(rhs, rhs(x), x, rtol, atol, t_end - t0)
    # Which side of each kink the state is on (+1/-1, 0 for an unused kink entry); a cut
    # step ends on the kink's far side, so the next crossing of it is the way back.
    all_kinks = list(step_kinks(step))
    sides = {k: (1.0 if g[k] > 0 else -1.0) for k in kinks if math.isfinite(g[k])}
    step.sides[:] = [sides.get(k, 0.0) for k in all_kinks]
    rejected = False
    accepted = 0
    while accepted < MAX_STEPS:
        if t >= t_end:
            return path
        step.g_old[:] = g
        if batch is not None:
            # Compiled attempts until a step Python must handle (or the end time).
            carry, records = batch(x, t, h, rejected, g, step.sides, t_end)
            accepted += batch.append_accepted(step, path, events, x, t, g, records)
            x, t, h, rejected, stop, g, h_next, batch_sides = batch.unpack(carry)
            step.sides[:] = batch_sides  # the batch's kink cuts changed sides
            if stop in (batch.RUNNING, batch.AT_END):
                continue
            if stop == batch.UNDERFLOW:
                raise RuntimeError(f"the step size fell below 1e-15 s at t = {t:.6g} s")
            # batch.TO_PYTHON: a step to handle here, with the sides the batch reached.
            sides = {k: batch_sides[all_kinks.index(k)] for k in sides}
            step.g_old[:] = g
            step(x, h)  # the step the batch left to Python: it crosses something
        else:
            rejected = False
            while True:
                h = min(h, t_end - t)
                error = step(x, h)
                if error < 1.0:
                    factor = (
                        MAX_FACTOR
                        if error == 0.0
                        else min(MAX_FACTOR, SAFETY * error**ERROR_EXPONENT)
                    )
                    h_next = h * (min(1.0, factor) if rejected else factor)
                    break
                factor = (
                    MIN_FACTOR
                    if not math.isfinite(error)
                    else max(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT)
                )
                h *= factor
                rejected = True
                if h < 1e-15:
                    raise RuntimeError(f"the step size fell below 1e-15 s at t = {t:.6g} s")
            if not step.alert:  # the common case: nothing happened in the step
                t += h
                x, g = step.x_new.copy(), step.g.copy()
                path.times.append(t)
                path.states.append(x)
                h = h_next
                accepted += 1
                continue
        rejected = False
        accepted += 1
        g_new = step.g.copy()
        x_new = step.x_new.copy()
        # A kink crossed inside the step: cut the step to end on the kink.
        crossing = [k for k in sides if (1.0 if g_new[k] > 0 else -1.0) != sides[k]]
        if crossing:
            fractions = [(locate_event(step, x, h, k, g[k], g_new[k]), k) for k in crossing]
            (tau, _), k = min(fractions, key=lambda item: item[0][0])
            step(x, tau)
            h_used, x_new, g_new = tau, step.x_new.copy(), step.g.copy()
            sides[k] = -sides[k]
            h_next = h  # continue with the step size reached, not the cut one
        else:
            h_used = h
        # Events inside the (possibly cut) step, in time order.
        locate = None if batch is None else batch.locate
        if record_events(step, path, events, t, x, h_used, g, g_new, locate):
            return path
        # A cut ends on the kink it was cut for, on the far side by construction; every
        # other kink keeps the side the step's end is on.
        for j in sides:
            if not (crossing and j == k):
                sides[j] = 1.0 if g_new[j] > 0 else -1.0
        step.sides[:] = [sides.get(k, 0.0) for k in all_kinks]
        t += h_used
        x, g = x_new, g_new
        path.times.append(t)
        path.states.append(x.copy())
        h = h_next
    raise RuntimeError(f"more than {MAX_STEPS} steps")
