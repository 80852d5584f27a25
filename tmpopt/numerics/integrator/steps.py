"""The integrator's shared pieces: step control constants, a compiled step's fast call
(:class:`Step`), events (:class:`EventSpec`), an integration's record (:class:`Path`), and the
location and recording of the events a step crossed.

Both loops use them: the Python one (:func:`tmpopt.numerics.integrator.loop.integrate`) and
the compiled batches of steps (:mod:`tmpopt.numerics.integrator.compiled_loop`); neither
imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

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


def crossed_symbolic(g_old, g_new, event) -> ca.SX:
    """Whether ``event`` crossed zero from ``g_old`` to ``g_new``, as a CasADi expression
    (:func:`crossed` for numbers): non-zero when it did, in the event's direction."""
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
        """The last accepted time [s]."""
        return self.times[-1]

    @property
    def x_end(self) -> np.ndarray:
        """The state there."""
        return self.states[-1]


def locate_event(step: Step, x0, h: float, index: int, g0: float, g1: float):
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


def crossed(g0: float, g1: float, direction: int) -> bool:
    """Whether an event function went across zero from ``g0`` to ``g1`` in ``direction``
    (+1 rising, -1 falling, 0 either)."""
    if direction >= 0 and g0 < 0.0 <= g1:
        return True
    return direction <= 0 and g0 > 0.0 >= g1


def record_events(
    step: Step, path: Path, events, t: float, x, h: float, g, g_new, locate=None
) -> bool:
    """Locate the events crossed in the step of length ``h`` from ``(t, x)`` and record
    them in time order; True (with the path ended there) at a terminal one.

    ``locate(x, h, index, g0, g1)``, when given, is :func:`locate_event` compiled
    (:meth:`tmpopt.numerics.integrator.Batch.locate`): ``(tau, state)``, or None for an event
    its iterations did not locate, which :func:`locate_event` then does."""
    hits = []
    for e in events:
        g0, g1 = g[e.index], g_new[e.index]
        if crossed(g0, g1, e.direction):
            found = None if locate is None else locate(x, h, e.index, g0, g1)
            tau, x_event = found if found is not None else locate_event(step, x, h, e.index, g0, g1)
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
