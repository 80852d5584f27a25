"""The integrator's loop as compiled batches of step attempts.

:func:`tmpopt.numerics.integrate.integrate` runs one Python pass per step: a compiled
DOP853 step (a few microseconds) wrapped in as many microseconds of Python. Between the
events and kinks, nothing needs Python, so :func:`batch_stepper` compiles the loop's pass
itself, step control included, and runs up to :data:`BATCH_ATTEMPTS` of them in one call.
The arithmetic is the Python loop's, operation for operation, so the accepted points are
the same to the last bit (``tests/test_simulate.py`` checks it across the design bounds).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tmpopt.numerics.integrate import (
    ERROR_EXPONENT,
    MAX_FACTOR,
    MIN_FACTOR,
    SAFETY,
    Path,
    Step,
    record_events,
)

#: Step attempts per call of a compiled batch.
BATCH_ATTEMPTS = 32


def _attempt(stepper: ca.Function, events, kinks) -> ca.Function:
    """One pass of the integrator's loop on ``(carry, constants)`` (:class:`Batch`)."""
    nx, ng, nk = stepper.size1_in(0), stepper.size1_out(2), stepper.size1_in(6)
    x, g = ca.SX.sym("x", nx), ca.SX.sym("g", ng)
    t, h, rejected, stop, h_kept = (ca.SX.sym(n) for n in ("t", "h", "rej", "stop", "hk"))
    p = ca.SX.sym("p", stepper.size1_in(2))
    rtol, atol, t_end, sides = (
        ca.SX.sym("rtol"),
        ca.SX.sym("atol"),
        ca.SX.sym("t_end"),
        ca.SX.sym("sides", nk),
    )
    h1 = ca.fmin(h, t_end - t)
    x_new, error, g_new, _ = stepper(x, h1, p, rtol, atol, g, sides)
    grow = ca.if_else(error == 0, MAX_FACTOR, ca.fmin(MAX_FACTOR, SAFETY * error**ERROR_EXPONENT))
    h_next = h1 * ca.if_else(rejected != 0, ca.fmin(1.0, grow), grow)
    shrink = ca.if_else(
        ca.fabs(error) < ca.inf, ca.fmax(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT), MIN_FACTOR
    )
    h_shrunk = h1 * shrink

    def crossed(e):
        rising = ca.logic_and(g[e.index] < 0, g_new[e.index] >= 0)
        falling = ca.logic_and(g[e.index] > 0, g_new[e.index] <= 0)
        return rising if e.direction > 0 else falling if e.direction < 0 else rising + falling

    halt = sum((crossed(e) for e in events if e.terminal), ca.SX(0))
    for j, k in enumerate(kinks):
        halt += ca.fabs(ca.if_else(g_new[k] > 0, 1, -1) - sides[j]) > 1
    note = sum((crossed(e) for e in events if not e.terminal), ca.SX(0)) > 0

    running = stop == 0
    at_end = t >= t_end
    accept = ca.logic_and(ca.logic_and(running, ca.logic_not(at_end)), error < 1)
    clean = ca.logic_and(accept, halt == 0)
    retry = ca.logic_and(ca.logic_and(running, ca.logic_not(at_end)), ca.logic_not(error < 1))
    new_stop = ca.if_else(
        ca.logic_not(running), stop,
        ca.if_else(at_end, 1,
                   ca.if_else(accept, ca.if_else(halt == 0, 0, 2),
                              ca.if_else(h_shrunk < 1e-15, 3, 0))),
    )  # fmt: skip
    carry = ca.vertcat(
        ca.if_else(clean, x_new, x),
        ca.if_else(clean, t + h1, t),
        ca.if_else(clean, h_next, ca.if_else(retry, h_shrunk, ca.if_else(accept, h1, h))),
        ca.if_else(clean, 0, ca.if_else(retry, 1, rejected)),
        new_stop,
        ca.if_else(clean, g_new, g),
        ca.if_else(accept, h_next, h_kept),
    )
    record = ca.vertcat(clean, ca.logic_and(clean, note), t + h1, h1, x_new, g_new)
    inputs = [
        ca.vertcat(x, t, h, rejected, stop, g, h_kept),
        ca.vertcat(p, rtol, atol, t_end, sides),
    ]
    return ca.Function("attempt", inputs, [carry, record])


def batch_stepper(stepper: ca.Function, events, kinks, attempts: int = BATCH_ATTEMPTS):
    """Up to ``attempts`` steps of the integrator's loop in one compiled call.

    Each attempt is what one pass of :func:`~tmpopt.numerics.integrate.integrate`'s
    Python loop does: clip the step to the end time, take it, accept it (``error < 1``)
    and grow the step, or reject it and shrink the step. The batch stops, and lets Python
    take over, at the end time, on a step that crosses a terminal event or changes a
    kink's side (Python cuts or ends it), and when the step size underflows. A step that
    crosses a non-terminal event is accepted and flagged; Python locates the event.

    Parameters
    ----------
    stepper : casadi.Function
        The SX step of :func:`~tmpopt.numerics.integrate.dop853_stepper` (inlined, so the
        batch compiles to one loop).
    events : sequence of EventSpec
    kinks : sequence of int
        The stepper's kink entries.
    attempts : int

    Returns
    -------
    casadi.Function
        ``(carry, constants) -> (carries, records)`` (see :class:`Batch` for the layouts).
    """
    attempt = _attempt(stepper, events, kinks)
    nx = stepper.size1_in(0)
    # After the batch stopped, the remaining attempts skip the step altogether (a switch,
    # not an if_else, which would evaluate both sides).
    carry_sx = ca.SX.sym("carry", attempt.size1_in(0))
    constants_sx = ca.SX.sym("constants", attempt.size1_in(1))
    zeros = ca.SX.zeros(attempt.size1_out(1))
    skip = ca.Function("skip", [carry_sx, constants_sx], [carry_sx, zeros])
    either = ca.Function.conditional("attempt_or_skip", [skip], attempt)
    carry_in = ca.MX.sym("carry", attempt.size1_in(0))
    constants_in = ca.MX.sym("constants", attempt.size1_in(1))
    running_mx = carry_in[nx + 3] == 0
    step_mx = ca.Function(
        "attempt_if_running", [carry_in, constants_in], either(running_mx, carry_in, constants_in)
    )
    accumulated = step_mx.mapaccum("attempts", attempts)
    carry0 = ca.MX.sym("carry", attempt.size1_in(0))
    constants = ca.MX.sym("constants", attempt.size1_in(1))
    carries, records = accumulated(carry0, ca.repmat(constants, 1, attempts))
    return ca.Function(f"batch_{stepper.name()}", [carry0, constants], [carries, records])


class Batch:
    """Calls of a compiled batch (:func:`batch_stepper`) through its buffer API.

    The carry is ``[x, t, h, rejected, stop, g, h_next]``; ``stop`` is 0 while running
    (and when the attempts ran out), 1 at the end time, 2 at a step for Python (its
    accepted ``h`` and the next ``h_next`` are in the carry), 3 when the step size fell
    below 1e-15 s. A record per attempt is ``[accepted, noted, t_new, h, x_new, g_new]``.
    """

    def __init__(self, batch: ca.Function, p, rtol: float, atol: float, nx: int, ng: int):
        self.nx, self.ng = nx, ng
        self.attempts = batch.size2_out(0)
        self._carry = np.zeros(batch.size1_in(0))
        self._constants = np.zeros(batch.size1_in(1))
        n_p = len(p)
        self._constants[:n_p] = p
        self._constants[n_p : n_p + 2] = rtol, atol
        self._t_end_index = n_p + 2
        self._sides = slice(n_p + 3, None)
        self._carries = np.zeros(batch.size1_out(0) * self.attempts)
        self._records = np.zeros(batch.size1_out(1) * self.attempts)
        self._buffer, self._eval = batch.buffer()
        self._buffer.set_arg(0, memoryview(self._carry))
        self._buffer.set_arg(1, memoryview(self._constants))
        self._buffer.set_res(0, memoryview(self._carries))
        self._buffer.set_res(1, memoryview(self._records))

    def __call__(self, x, t: float, h: float, rejected: bool, g, sides, t_end: float):
        """Run the attempts; returns ``(final carry, records)`` as arrays (copies), the
        records one row per attempt."""
        nx, ng = self.nx, self.ng
        self._carry[:nx] = x
        self._carry[nx : nx + 4] = t, h, float(rejected), 0.0
        self._carry[nx + 4 : nx + 4 + ng] = g
        self._carry[-1] = 0.0
        self._constants[self._t_end_index] = t_end
        self._constants[self._sides] = sides
        self._eval()
        carries = self._carries.reshape(self.attempts, -1)
        records = self._records.reshape(self.attempts, -1)
        return carries[-1].copy(), records.copy()

    def append_accepted(self, step: Step, path: Path, events, x, t: float, g, records) -> int:
        """Append a batch's accepted points to ``path``, from the start ``(t, x)`` with
        events ``g``, locating the non-terminal events flagged on the way; returns how many
        points were accepted."""
        nx = x.size
        kept = records[records[:, 0] != 0.0]
        for row in kept:
            t_new, h = row[2], row[3]
            x_new, g_new = row[4 : 4 + nx], row[4 + nx :]
            if row[1] != 0.0:
                record_events(step, path, events, t, x, h, g, g_new)
            path.times.append(t_new)
            path.states.append(x_new.copy())
            x, t, g = x_new, t_new, g_new
        return len(kept)
