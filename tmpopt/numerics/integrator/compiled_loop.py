"""The integrator's loop as compiled batches of step attempts.

:func:`tmpopt.numerics.integrator.loop.integrate` runs one Python pass per step: a compiled
DOP853 step (a few microseconds) wrapped in as many microseconds of Python. Between
terminal events, nothing needs Python, so :func:`batch_stepper` compiles the loop's pass
itself, step control and the cut of a step at a kink included, and runs up to
:data:`BATCH_ATTEMPTS` of them in one call; the non-terminal events the batch flags are
located by the same Illinois iterations compiled (:func:`event_locator`), and Python takes
over at a terminal event.
The arithmetic is the Python loop's, operation for operation, so the accepted points are
the same to the last bit (``tests/test_simulate.py`` checks it across the design bounds).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tmpopt.numerics.integrator.step_expressions import illinois_trial, illinois_update, step_sizes
from tmpopt.numerics.integrator.steps import (
    Path,
    Step,
    crossed_symbolic,
    record_events,
    sx_function,
)

#: Step attempts per call of a compiled batch. A screening jump takes about 370 steps;
#: with 32 attempts a call it made 11.5 calls, each with its Python around it (128:
#: about 10 % less time a screening jump, measured; the code is the same size).
BATCH_ATTEMPTS = 128
#: Illinois passes a kink cut may take inside the batch (``steps.locate_event`` allows
#: 200; a cut that needs more is left to Python, which repeats it).
ILLINOIS_PASSES = 40


#: The batch's stop codes: still running (or out of attempts), at the end time, at a step
#: for Python (a terminal event, several kinks, or a cut not located in the batch), and
#: the step size below 1e-15 s.
RUNNING, AT_END, TO_PYTHON, UNDERFLOW = 0, 1, 2, 3


def _side(value):
    return ca.if_else(value > 0, 1, -1)


def _kink_value(values, which, kinks):
    """The entry of ``values`` of kink number ``which`` (an expression), exactly."""
    return sum((ca.if_else(which == j, values[k], 0) for j, k in enumerate(kinks)), ca.SX(0))


class _Layout:
    """Symbols of the carry ``[x, t, h, rejected, stop, g, h_next, sides]`` and of the
    constants ``[p, rtol, atol, t_end]`` of one stepper."""

    def __init__(self, stepper: ca.Function):
        self.nx, self.ng = stepper.size1_in(0), stepper.size1_out(2)
        self.nk = stepper.size1_in(6)
        self.carry = ca.SX.sym("carry", self.nx + 5 + self.ng + self.nk)
        self.constants = ca.SX.sym("constants", stepper.size1_in(2) + 3)
        c, nx, ng = self.carry, self.nx, self.ng
        self.x, self.g = c[:nx], c[nx + 4 : nx + 4 + ng]
        self.t, self.h, self.rejected, self.stop = c[nx], c[nx + 1], c[nx + 2], c[nx + 3]
        self.h_kept, self.sides = c[nx + 4 + ng], c[nx + 5 + ng :]
        k = self.constants
        self.p, (self.rtol, self.atol, self.t_end) = k[:-3], (k[-3], k[-2], k[-1])

    def pack(self, x, t, h, rejected, stop, g, h_kept, sides):
        return ca.vertcat(x, t, h, rejected, stop, g, h_kept, sides)

    def step(self, stepper, x, h):
        """``(x_new, error, g_new)`` of a step of length ``h`` from ``x``."""
        x_new, error, g_new, _ = stepper(x, h, self.p, self.rtol, self.atol, self.g, self.sides)
        return x_new, error, g_new


def _attempt(stepper: ca.Function, events, kinks) -> ca.Function:
    """One pass of the integrator's loop: ``(carry, constants) -> (carry, record, cut,
    cut_info)``; ``cut`` is 1 when the accepted step crossed exactly one kink and no
    terminal event, and ``cut_info = [kink number, g0, g1, h]`` is what locating it needs.
    """
    L = _Layout(stepper)
    h1 = ca.fmin(L.h, L.t_end - L.t)
    x_new, error, g_new = L.step(stepper, L.x, h1)
    # integrate's step control, operation for operation.
    h_next, h_shrunk = step_sizes(h1, error, L.rejected)
    terminal = sum((crossed_symbolic(L.g, g_new, e) for e in events if e.terminal), ca.SX(0))
    note = sum((crossed_symbolic(L.g, g_new, e) for e in events if not e.terminal), ca.SX(0)) > 0
    crossing = [ca.fabs(_side(g_new[k]) - L.sides[j]) > 1 for j, k in enumerate(kinks)]
    n_crossing = sum(crossing, ca.SX(0))
    which = sum((j * c for j, c in enumerate(crossing)), ca.SX(0))
    g0, g1 = _kink_value(L.g, which, kinks), _kink_value(g_new, which, kinks)

    going = ca.logic_and(L.stop == RUNNING, L.t < L.t_end)
    accept = ca.logic_and(going, error < 1)
    clean = ca.logic_and(accept, terminal + n_crossing == 0)
    cut = ca.logic_and(ca.logic_and(accept, terminal == 0), n_crossing == 1)
    retry = ca.logic_and(going, ca.logic_not(error < 1))
    stop = ca.if_else(
        L.stop != RUNNING, L.stop,
        ca.if_else(L.t >= L.t_end, AT_END,
                   ca.if_else(accept, ca.if_else(clean, RUNNING, TO_PYTHON),
                              ca.if_else(h_shrunk < 1e-15, UNDERFLOW, RUNNING))),
    )  # fmt: skip
    carry = L.pack(
        ca.if_else(clean, x_new, L.x),
        ca.if_else(clean, L.t + h1, L.t),
        ca.if_else(clean, h_next, ca.if_else(retry, h_shrunk, ca.if_else(accept, h1, L.h))),
        ca.if_else(clean, 0, ca.if_else(retry, 1, L.rejected)),
        stop,
        ca.if_else(clean, g_new, L.g),
        ca.if_else(accept, h_next, L.h_kept),
        L.sides,
    )
    record = ca.vertcat(clean, ca.logic_and(clean, note), L.t + h1, h1, x_new, g_new)
    return sx_function(
        "attempt", [L.carry, L.constants], [carry, record, cut, ca.vertcat(which, g0, g1, h1)]
    )


def _illinois_iteration(stepper: ca.Function, kinks) -> ca.Function:
    """One pass of ``steps.locate_event``'s loop for the kink ``which``: ``(state, carry,
    constants, which, h) -> state`` with ``state = [lo, hi, f_lo, f_hi, side, done]``."""
    L = _Layout(stepper)
    state, which, h = ca.SX.sym("state", 6), ca.SX.sym("which"), ca.SX.sym("h")
    tau, converged = illinois_trial(state, h)
    _, _, g_tau = L.step(stepper, L.x, tau)
    result = illinois_update(state, tau, converged, _kink_value(g_tau, which, kinks))
    return sx_function("illinois", [state, L.carry, L.constants, which, h], [result])


def _finish_cut(stepper: ca.Function, events, kinks) -> ca.Function:
    """The step cut to end on the kink, as ``integrate``'s loop continues after it:
    ``(carry, constants, which, h, tau, located) -> (carry, record)``; a cut that was not
    located within the batch's iterations, or that crosses a terminal event, is left to
    Python (:data:`TO_PYTHON`, the carry as at the step's start)."""
    L = _Layout(stepper)
    which, h, tau, located = (ca.SX.sym(n) for n in ("which", "h", "tau", "located"))
    x_cut, _, g_cut = L.step(stepper, L.x, tau)
    terminal = sum((crossed_symbolic(L.g, g_cut, e) for e in events if e.terminal), ca.SX(0))
    note = sum((crossed_symbolic(L.g, g_cut, e) for e in events if not e.terminal), ca.SX(0)) > 0
    ok = ca.logic_and(located != 0, terminal == 0)
    sides = ca.vertcat(*[
        ca.if_else(L.sides[j] == 0, 0, ca.if_else(which == j, -L.sides[j], _side(g_cut[k])))
        for j, k in enumerate(kinks)
    ])  # fmt: skip
    carry = L.pack(
        ca.if_else(ok, x_cut, L.x),
        ca.if_else(ok, L.t + tau, L.t),
        h,  # the step continues with the size reached (Python: h_next = h), or retries it
        0,
        ca.if_else(ok, RUNNING, TO_PYTHON),
        ca.if_else(ok, g_cut, L.g),
        h,
        ca.if_else(ok, sides, L.sides),
    )
    record = ca.vertcat(ok, ca.logic_and(ok, note), L.t + tau, tau, x_cut, g_cut)
    inputs = [L.carry, L.constants, which, h, tau, located]
    return sx_function("finish_cut", inputs, [carry, record])


def batch_stepper(stepper: ca.Function, events, kinks, attempts: int = BATCH_ATTEMPTS):
    """Up to ``attempts`` steps of the integrator's loop in one compiled call.

    Each attempt is what one pass of :func:`~tmpopt.numerics.integrator.loop.integrate`'s
    Python loop does: clip the step to the end time, take it, accept it (``error < 1``)
    and grow the step, or reject it and shrink the step; a step across one kink is cut
    to end on it (located by the same Illinois iterations). The batch stops, and lets
    Python take over, at the end time, on a step that crosses a terminal event or
    several kinks, and when the step size underflows. A step that crosses a non-terminal
    event is accepted and flagged; Python locates the event.

    Parameters
    ----------
    stepper : casadi.Function
        The SX step of :func:`~tmpopt.numerics.integrator.dop853_stepper` (inlined, so the
        batch compiles to loops around it).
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
    finish = _finish_cut(stepper, events, kinks)
    # Switches, not if_else, so that skipped work is not evaluated: the Illinois passes
    # after convergence (see _located), the cut when there is none, the attempts after a stop.
    carry, constants = ca.MX.sym("carry", attempt.size1_in(0)), ca.MX.sym("k", attempt.size1_in(1))
    info = ca.MX.sym("info", 4)
    located = _located(stepper, kinks, "illinois", carry, constants, info)
    cut_carry, cut_record = finish(carry, constants, info[0], info[3], located[1], located[5])
    cut_fn = ca.Function("cut", [carry, constants, info], [cut_carry, cut_record])
    plain_carry = ca.MX.sym("plain_carry", attempt.size1_out(0))
    plain_record = ca.MX.sym("plain_record", attempt.size1_out(1))
    inputs = [carry, constants, info, plain_carry, plain_record]
    keep = ca.Function("keep", inputs, [plain_carry, plain_record])
    cut_wrapped = ca.Function("cut_wrapped", inputs, cut_fn(carry, constants, info))
    cut_or_keep = ca.Function.conditional("cut_or_keep", [keep], cut_wrapped)
    c1, r1, is_cut, cut_info = attempt(carry, constants)
    full = ca.Function(
        "attempt_full", [carry, constants],
        cut_or_keep(is_cut, carry, constants, cut_info, c1, r1),
    )  # fmt: skip
    zeros = ca.MX.zeros(attempt.size1_out(1))
    skip = ca.Function("skip", [carry, constants], [carry, zeros])
    either = ca.Function.conditional("attempt_or_skip", [skip], full)
    nx = stepper.size1_in(0)
    step_mx = ca.Function(
        "attempt_if_running", [carry, constants], either(carry[nx + 3] == RUNNING, carry, constants)
    )
    accumulated = step_mx.mapaccum("attempts", attempts)
    carries, records = accumulated(carry, ca.repmat(constants, 1, attempts))
    return ca.Function(f"batch_{stepper.name()}", [carry, constants], [carries, records])


def event_locator(stepper: ca.Function) -> ca.Function:
    """``steps.locate_event`` compiled: the Illinois iterations on one entry of the event
    vector, as in :func:`batch_stepper`'s kink cuts.

    Returns
    -------
    casadi.Function
        ``(carry, constants, info) -> (state, x_at)`` with ``info = [event index, g0, g1,
        h]``: ``state = [lo, hi, f_lo, f_hi, side, done]`` after at most
        :data:`ILLINOIS_PASSES` passes (``done`` 0: not located, Python's 200 iterations
        must do it), and the state at ``hi``, the first point on the far side of zero.
    """
    L = _Layout(stepper)
    carry, constants = ca.MX.sym("carry", L.carry.numel()), ca.MX.sym("k", L.constants.numel())
    info = ca.MX.sym("info", 4)
    located = _located(stepper, range(stepper.size1_out(2)), "locate", carry, constants, info)
    tau = ca.SX.sym("tau")
    at = sx_function("state_at", [L.carry, L.constants, tau], [L.step(stepper, L.x, tau)[0]])
    return ca.Function(
        f"locate_{stepper.name()}", [carry, constants, info],
        [located, at(carry, constants, located[1])],
    )  # fmt: skip


def _located(stepper: ca.Function, entries, name: str, carry, constants, info) -> ca.MX:
    """``steps.locate_event``'s loop as :data:`ILLINOIS_PASSES` compiled passes on entry
    number ``info[0]`` of ``entries`` (of the event vector), crossing from ``info[1]`` to
    ``info[2]`` in the step of length ``info[3]`` from the carry's state: the final
    ``[lo, hi, f_lo, f_hi, side, done]`` (MX). A pass after convergence is a switch to the
    identity, so it is not evaluated."""
    illinois = _illinois_iteration(stepper, entries)
    iterate = ca.Function.conditional(f"{name}_or_skip", [illinois], _identity(illinois))
    state, which, h = ca.MX.sym("state", 6), ca.MX.sym("which"), ca.MX.sym("h")
    one_pass = ca.Function(
        f"{name}_pass", [state, carry, constants, which, h],
        [iterate(state[5], state, carry, constants, which, h)],
    )  # fmt: skip
    passes = one_pass.mapaccum(f"{name}_passes", ILLINOIS_PASSES)
    start = ca.vertcat(0, info[3], info[1], info[2], 0, 0)
    return passes(start, carry, constants, info[0], info[3])[:, -1]


def _identity(f: ca.Function) -> ca.Function:
    """A function with ``f``'s inputs that returns its first input (a skipped pass)."""
    inputs = [ca.MX.sym(f"i{i}", f.sparsity_in(i)) for i in range(f.n_in())]
    return ca.Function(f"{f.name()}_skip", inputs, [inputs[0]])


class Batch:
    """Calls of a compiled batch (:func:`batch_stepper`) through its buffer API.

    The carry is ``[x, t, h, rejected, stop, g, h_next, sides]``; ``stop`` is one of the
    module's stop codes (at :data:`TO_PYTHON` the step's accepted ``h`` and the next
    ``h_next`` are in the carry). A record per attempt is ``[accepted, noted, t_new, h,
    x_new, g_new]``.
    """

    RUNNING, AT_END, TO_PYTHON, UNDERFLOW = RUNNING, AT_END, TO_PYTHON, UNDERFLOW

    def __init__(self, batch: ca.Function, p, rtol: float, atol: float, nx: int, ng: int,
                 locator: ca.Function | None = None):  # fmt: skip
        self.nx, self.ng = nx, ng
        self.attempts = batch.size2_out(0)
        self._carry = np.zeros(batch.size1_in(0))
        self._constants = np.concatenate([np.asarray(p, float), [rtol, atol, 0.0]])
        self._carries = np.zeros(batch.size1_out(0) * self.attempts)
        self._records = np.zeros(batch.size1_out(1) * self.attempts)
        self._buffer, self._eval = batch.buffer()
        self._buffer.set_arg(0, memoryview(self._carry))
        self._buffer.set_arg(1, memoryview(self._constants))
        self._buffer.set_res(0, memoryview(self._carries))
        self._buffer.set_res(1, memoryview(self._records))
        self._locator = None
        if locator is not None:  # :func:`event_locator`'s buffers
            self._at_carry = np.zeros(batch.size1_in(0))
            self._info, self._located, self._x_at = np.zeros(4), np.zeros(6), np.zeros(nx)
            self._locator, self._locate = locator.buffer()
            for i, arg in enumerate((self._at_carry, self._constants, self._info)):
                self._locator.set_arg(i, memoryview(arg))
            self._locator.set_res(0, memoryview(self._located))
            self._locator.set_res(1, memoryview(self._x_at))

    def reset(self, p, rtol: float, atol: float) -> None:
        """Use the same buffers for other parameters and tolerances."""
        self._constants[:-1] = *p, rtol, atol

    def __call__(self, x, t: float, h: float, rejected: bool, g, sides, t_end: float):
        """Run the attempts; returns ``(carry, records)`` as arrays (copies): the carry
        after the last attempt, and one record row per attempt."""
        nx, ng = self.nx, self.ng
        self._carry[:nx] = x
        self._carry[nx : nx + 4] = t, h, float(rejected), 0.0
        self._carry[nx + 4 : nx + 4 + ng] = g
        self._carry[nx + 4 + ng] = 0.0
        self._carry[nx + 5 + ng :] = sides
        self._constants[-1] = t_end
        self._eval()
        carries = self._carries.reshape(self.attempts, -1)
        records = self._records.reshape(self.attempts, -1)
        return carries[-1].copy(), records.copy()

    def locate(self, x, h: float, index: int, g0: float, g1: float):
        """``steps.locate_event`` compiled, for the event vector's entry ``index`` crossing
        from ``g0`` to ``g1`` in the step of length ``h`` from ``x`` (the constants of the
        last call): ``(tau, state at tau)``, or None if its passes did not locate it (or
        the batch has no locator)."""
        if self._locator is None:
            return None
        self._at_carry[: self.nx] = x
        self._info[:] = index, g0, g1, h
        self._locate()
        if self._located[5] == 0.0:
            return None
        return float(self._located[1]), self._x_at.copy()

    def unpack(self, carry):
        """``(x, t, h, rejected, stop, g, h_next, sides)`` of a carry."""
        nx, ng = self.nx, self.ng
        t, h, rejected, stop = carry[nx : nx + 4]
        g = carry[nx + 4 : nx + 4 + ng]
        return carry[:nx], t, h, bool(rejected), stop, g, carry[nx + 4 + ng], carry[nx + 5 + ng :]

    def append_accepted(self, step: Step, path: Path, events, x, t: float, g, records) -> int:
        """Append a batch's accepted points to ``path``, from the start ``(t, x)`` with
        events ``g``, locating the non-terminal events flagged on the way; returns how many
        points were accepted."""
        nx = self.nx
        kept = records[records[:, 0] != 0.0]
        if not len(kept):
            return 0
        # The start of each accepted step: the batch's start, then the previous point.
        start_t = np.concatenate([[t], kept[:-1, 2]])
        start_x = np.vstack([x, kept[:-1, 4 : 4 + nx]])
        start_g = np.vstack([g, kept[:-1, 4 + nx :]])
        for i in np.flatnonzero(kept[:, 1]):
            h, g_new = kept[i, 3], kept[i, 4 + nx :]
            record_events(
                step, path, events, start_t[i], start_x[i], h, start_g[i], g_new, self.locate
            )
        path.times.extend(kept[:, 2].tolist())
        path.states.extend(kept[:, 4 : 4 + nx])
        return len(kept)
