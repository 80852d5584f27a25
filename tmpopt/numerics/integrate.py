"""An event-detecting DOP853 integrator whose steps are compiled CasADi functions.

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
* **Dense output** (:mod:`tmpopt.numerics.dense_output`) is a DOP853 step from the last
  accepted point before each requested time, so states anywhere in the jump are as
  accurate as the steps themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from tmpopt.numerics import dop853_tableau as tableau

if TYPE_CHECKING:
    from tmpopt.numerics.step_batch import Batch

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 8.0
#: Events are located to this fraction of a step (Illinois iterations stop there).
EVENT_TIME_TOL = 1e-14
#: At most this many steps in one integration: a guard, far above any jump.
MAX_STEPS = 2_000_000


def sx_function(name: str, inputs, outputs) -> ca.Function:
    """An SX function with its common subexpressions merged (``casadi.cse``).

    A step's thirteen right-hand sides each rebuild the design's own constants (the rest
    angles, the trigonometry of alpha), and the event functions rebuild the last stage's
    force; merged, each is computed once: the same operations on the same values, so the
    same numbers to the bit, in a quarter fewer instructions (the pre-jump step: 1814,
    now 1360).
    """
    return ca.Function(name, inputs, ca.cse(list(outputs)))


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


def crossed_symbolic(g_old, g_new, event) -> ca.SX:
    """Whether ``event`` crossed zero from ``g_old`` to ``g_new``, as a CasADi expression
    (:func:`_crossed` for numbers): non-zero when it did, in the event's direction."""
    rising = ca.logic_and(g_old[event.index] < 0, g_new[event.index] >= 0)
    falling = ca.logic_and(g_old[event.index] > 0, g_new[event.index] <= 0)
    if event.direction > 0:
        return rising
    return falling if event.direction < 0 else rising + falling


class Step:
    """Fast calls of a stepper with fixed parameters through its buffer API.

    A plain ``fn(...)`` call from Python costs tens of microseconds in argument
    conversion; the buffer API about one. ``g_old`` and ``sides`` are the stepper's
    inputs of the step's start (set them before a step).
    """

    def __init__(self, stepper: ca.Function, p, rtol: float, atol: float):
        self.nx = stepper.size1_in(0)
        self._x = np.zeros(self.nx)
        self._h = np.zeros(1)
        self._p = np.asarray(p, dtype=float).copy()
        self.rtol, self.atol = float(rtol), float(atol)
        self._rtol, self._atol = np.array([rtol]), np.array([atol])
        self.g_old = np.zeros(stepper.size1_in(5))
        self.sides = np.zeros(stepper.size1_in(6))
        self.x_new = np.zeros(self.nx)
        self._error = np.zeros(1)
        self.g = np.zeros(stepper.size1_out(2))
        self._alert = np.zeros(1)
        self._buffer, self._eval = stepper.buffer()
        inputs = (self._x, self._h, self._p, self._rtol, self._atol, self.g_old, self.sides)
        for i, arg in enumerate(inputs):
            self._buffer.set_arg(i, memoryview(arg))
        for i, res in enumerate((self.x_new, self._error, self.g, self._alert)):
            self._buffer.set_res(i, memoryview(res))

    def reset(self, p, rtol: float, atol: float) -> None:
        """Use the same buffers for other parameters and tolerances (creating them cost
        85 us a simulated phase, measured)."""
        self._p[:] = p
        self.rtol, self.atol = float(rtol), float(atol)
        self._rtol[0], self._atol[0] = rtol, atol

    def __call__(self, x, h: float) -> float:
        """Take a step; the new state and events are in ``x_new`` and ``g`` (reused
        buffers: copy what you keep). Returns the error norm."""
        self._x[:] = x
        self._h[0] = h
        self._eval()
        return float(self._error[0])

    @property
    def alert(self) -> bool:
        """Whether the last step crossed an event or changed a kink's side."""
        return self._alert[0] != 0.0


@dataclass(frozen=True)
class EventSpec:
    """An event: an entry of the stepper's event vector crossing zero.

    ``direction`` +1 counts rising crossings only, -1 falling ones, 0 both; a
    ``terminal`` event ends the integration at its first crossing.
    """

    name: str
    index: int
    direction: int
    terminal: bool = False


@dataclass
class Path:
    """An integration: its accepted points, the events met, and why it stopped.

    Attributes
    ----------
    times, states : list
        Accepted points (the start included), in time order.
    events : dict
        Event name -> list of (time, state) at each crossing.
    stopped_by : str or None
        The terminal event that ended it, or None at the time limit.
    """

    times: list = field(default_factory=list)
    states: list = field(default_factory=list)
    events: dict = field(default_factory=dict)
    stopped_by: str | None = None

    @property
    def t_end(self) -> float:
        return self.times[-1]

    @property
    def x_end(self) -> np.ndarray:
        return self.states[-1]


def _initial_step(rhs, f0, x0, rtol, atol, t_span) -> float:
    """Hairer's first step size for an order-7 error estimator (as SciPy's
    ``select_initial_step``)."""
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


def _locate(step: Step, x0, h: float, index: int, g0: float, g1: float):
    """The fraction of a step where event ``index`` crosses zero (Illinois method), and the
    state there."""
    lo, hi, f_lo, f_hi = 0.0, h, g0, g1
    side = 0
    for _ in range(200):
        if hi - lo <= EVENT_TIME_TOL * max(h, 1e-300):
            break
        tau = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        if not lo < tau < hi:
            tau = 0.5 * (lo + hi)
        step(x0, tau)
        f = float(step.g[index])
        if f == 0.0:
            lo = hi = tau
            break
        if (f > 0) == (f_lo > 0):
            lo, f_lo = tau, f
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = tau, f
            if side == 1:
                f_lo *= 0.5
            side = 1
    tau = hi  # the first point on the far side of zero
    step(x0, tau)
    return tau, step.x_new.copy()


def _crossed(g0: float, g1: float, direction: int) -> bool:
    if direction >= 0 and g0 < 0.0 <= g1:
        return True
    return direction <= 0 and g0 > 0.0 >= g1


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
    batch: Batch | None = None,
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
    batch : tmpopt.numerics.step_batch.Batch, optional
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
    h = first_step or _initial_step(rhs, rhs(x), x, rtol, atol, t_end - t0)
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
            fractions = [(_locate(step, x, h, k, g[k], g_new[k]), k) for k in crossing]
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


def record_events(
    step: Step, path: Path, events, t: float, x, h: float, g, g_new, locate=None
) -> bool:
    """Locate the events crossed in the step of length ``h`` from ``(t, x)`` and record
    them in time order; True (with the path ended there) at a terminal one.

    ``locate(x, h, index, g0, g1)``, when given, is :func:`_locate` compiled
    (:meth:`tmpopt.numerics.step_batch.Batch.locate`): ``(tau, state)``, or None for an
    event its iterations did not locate, which :func:`_locate` then does."""
    hits = []
    for e in events:
        g0, g1 = g[e.index], g_new[e.index]
        if _crossed(g0, g1, e.direction):
            found = None if locate is None else locate(x, h, e.index, g0, g1)
            tau, x_event = found if found is not None else _locate(step, x, h, e.index, g0, g1)
            hits.append((tau, e, x_event))
    hits.sort(key=lambda item: item[0])
    for tau, e, x_event in hits:
        path.events[e.name].append((t + tau, x_event))
        if e.terminal:
            path.times.append(t + tau)
            path.states.append(x_event)
            path.stopped_by = e.name
            return True
    return False


def step_kinks(step: Step) -> range:
    """The kink entries of a stepper's event vector: the last ``len(sides)`` entries."""
    return range(step.g.size - step.sides.size, step.g.size)
