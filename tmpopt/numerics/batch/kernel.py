"""The whole two-phase jump as one compiled function, for batches of jumps.

:mod:`tmpopt.numerics.simulate` integrates one jump with Python between its compiled
batches of steps, at every terminal event and at every event it records (about twenty
a jump). For a batch (a screening, an NSGA-II population, a Monte Carlo) none of that
needs Python: the kernel built here advances one jump by up to :data:`KERNEL_ATTEMPTS`
step attempts, through the release, the lift-off and the flight to the landing, cutting
its steps at the force law's kinks and locating its events inside the compiled code, and
keeps only what a ranking or a statistic reads (lift-off, landing, the clearance and its
time, the peak fold state). :func:`tmpopt.numerics.batch.simulate_batch` maps it over a batch.

The arithmetic is the simulator's, operation for operation: the same DOP853 step and
step control, the same event functions and kink cuts, the same Illinois iterations on
steps of length tau, the same first step after lift-off. Both phases are one state
``[y1, v1, y2, v2, E_d]`` (:mod:`tmpopt.numerics.batch.equations`), so that both are the
simulator's too. ``tests/test_batch_simulate.py`` checks that a batch gives the
simulator's lift-off, landing, clearance and peak fold state to the last bit. What it
leaves out: the dense output, the energy ledger beyond the lift-off, and the events no
ranking reads (the lower mass's troughs, and the centre of mass's apex: in flight the
centre of mass is ballistic, so its apex follows from the lift-off).
"""

from __future__ import annotations

import functools
import math

import casadi as ca

from tmpopt.numerics.batch.equations import (
    CARRY,
    CARRY_AT,
    FOLDED_FLAT,
    FULL_EXTENSION,
    G_AT,
    LANDED,
    LIFTOFF_GUARD_S,
    NE,
    NG,
    NK,
    NO_LANDING,
    NO_LIFTOFF,
    NX,
    RUNNING,
    SIDES_AT,
    STEP,
    UNDERFLOW,
    JumpEquations,
    KernelSymbols,
    dop853_step,
    first_step,
    side_of,
)
from tmpopt.numerics.compiled_cache import native_all
from tmpopt.numerics.integrator import (
    sx_function,
)
from tmpopt.numerics.integrator.step_expressions import illinois_trial, illinois_update, step_sizes

#: Step attempts per call of the kernel (a screening jump takes about 300; the jumps of
#: a batch that have ended skip theirs).
KERNEL_ATTEMPTS = 64
#: Illinois passes per located event or kink (the simulator's Python loop allows 200;
#: they converge to :data:`~tmpopt.numerics.integrator.loop.EVENT_TIME_TOL` in about 8).
LOCATE_PASSES = 60
#: The ways on from an attempt: the step taken (or retried) plainly, events to resolve,
#: a kink to cut at first.
PLAIN, EVENTFUL, CUT = 0, 1, 2


def _kinks_crossed(sides, g_new) -> list:
    """Per kink, whether a step ending at ``g_new`` changed its side."""
    return [ca.fabs(side_of(g_new[NE + j]) - sides[j]) > 1 for j in range(NK)]


def _events_crossed(g, g_new) -> list:
    """Per event, whether it fell through zero from ``g`` to ``g_new``."""
    return [ca.logic_and(g[i] > 0, g_new[i] <= 0) for i in range(NE)]


def _attempt(model: JumpEquations) -> ca.Function:
    """One pass of the integrator's loop for one jump: ``(carry, constants) -> (carry,
    way, step)``. A step that crosses nothing is taken into the carry (or retried
    shorter); one that crosses an event or a kink is not: ``way`` says which
    (:data:`EVENTFUL`, :data:`CUT`) and ``step`` (:data:`STEP`) is what resolving it needs."""
    S = KernelSymbols(model)
    phase = S["phase"]
    t, h, rejected = S["t"], S["h"], S["rejected"]
    t_end = S.t_end()
    h1 = ca.fmin(h, t_end - t)
    x_new, error = dop853_step(model, S.x, h1, phase, S.rtol, S.atol)
    g_new = model.events(x_new, phase)
    # integrate's step control, operation for operation.
    h_next, h_shrunk = step_sizes(h1, error, rejected)
    events = ca.sum1(ca.vertcat(*_events_crossed(S.g, g_new))) > 0
    kinks = ca.sum1(ca.vertcat(*_kinks_crossed(S.sides, g_new))) > 0
    going = ca.logic_and(S["stop"] == RUNNING, t < t_end)
    accept = ca.logic_and(going, error < 1)
    clean = ca.logic_and(accept, ca.logic_not(ca.logic_or(events, kinks)))
    retry = ca.logic_and(going, ca.logic_not(error < 1))
    timed_out = ca.if_else(phase > 0, NO_LANDING, NO_LIFTOFF)
    stop = ca.if_else(
        S["stop"] != RUNNING, S["stop"],
        ca.if_else(t >= t_end, timed_out,
                   ca.if_else(ca.logic_and(retry, h_shrunk < 1e-15), UNDERFLOW, RUNNING)),
    )  # fmt: skip
    carry = ca.vertcat(
        ca.if_else(clean, x_new, S.x),
        ca.if_else(clean, t + h1, t),
        ca.if_else(clean, h_next, ca.if_else(retry, h_shrunk, h)),
        ca.if_else(clean, 0, ca.if_else(retry, 1, rejected)),
        stop,
        S.carry[CARRY_AT["phase"] :],
    )
    carry[G_AT : G_AT + NG] = ca.if_else(clean, g_new, S.g)
    way = ca.if_else(
        ca.logic_and(accept, kinks), CUT, ca.if_else(ca.logic_and(accept, events), EVENTFUL, PLAIN)
    )
    step = ca.vertcat(h1, h_next, x_new, g_new)
    return sx_function("jump_attempt", [S.carry, S.constants], [carry, way, step])


def _illinois(model: JumpEquations) -> ca.Function:
    """One pass of :func:`~tmpopt.numerics.integrator.locate_event`'s loop on entry ``which`` of
    the event vector: ``(state, x, phase, which, h, constants) -> state``, ``state =
    [lo, hi, f_lo, f_hi, side, done]``, each trial point a DOP853 step of length tau."""
    S = KernelSymbols(model)
    state, which, h = ca.SX.sym("state", 6), ca.SX.sym("which"), ca.SX.sym("h")
    x, phase = ca.SX.sym("x", NX), ca.SX.sym("phase")
    tau, converged = illinois_trial(state, h)
    g_tau = model.events(dop853_step(model, x, tau, phase, S.rtol, S.atol)[0], phase)
    f = sum((ca.if_else(which == i, g_tau[i], 0) for i in range(NG)), ca.SX(0))
    result = illinois_update(state, tau, converged, f)
    return sx_function("jump_illinois", [state, x, phase, which, h, S.constants], [result])


def _state_at(model: JumpEquations) -> ca.Function:
    """``(x, phase, tau, constants) -> (x(t + tau), g there)``: a DOP853 step of length
    ``tau`` and the event vector at its end."""
    S = KernelSymbols(model)
    x, phase, tau = ca.SX.sym("x", NX), ca.SX.sym("phase"), ca.SX.sym("tau")
    x_tau = dop853_step(model, x, tau, phase, S.rtol, S.atol)[0]
    return sx_function(
        "jump_state_at", [x, phase, tau, S.constants], [x_tau, model.events(x_tau, phase)]
    )


def _locator(model: JumpEquations, state_at: ca.Function) -> ca.Function:
    """``(flag, x, phase, which, g0, g1, h, constants) -> (tau, x_at)``: where entry
    ``which`` crosses zero in the step of length ``h`` from ``x`` (``tau`` the first point
    past zero, ``x_at`` the state there), by up to :data:`LOCATE_PASSES` Illinois passes,
    each skipped once converged; ``(inf, x)`` without computing anything when ``flag``
    is 0 (a switch, not an if_else, so that an event not crossed costs nothing)."""
    illinois = _illinois(model)
    inputs = [ca.MX.sym(f"i{i}", illinois.sparsity_in(i)) for i in range(illinois.n_in())]
    skip = ca.Function("jump_illinois_skip", inputs, [inputs[0]])
    iterate = ca.Function.conditional("jump_illinois_or_skip", [illinois], skip)
    state, x, phase = ca.MX.sym("state", 6), ca.MX.sym("x", NX), ca.MX.sym("phase")
    which, h, k = ca.MX.sym("which"), ca.MX.sym("h"), ca.MX.sym("k", illinois.size1_in(5))
    one = ca.Function(
        "jump_locate_pass", [state, x, phase, which, h, k],
        [iterate(state[5], state, x, phase, which, h, k)],
    )  # fmt: skip
    passes = one.mapaccum("jump_locate_passes", LOCATE_PASSES)
    g0, g1 = ca.MX.sym("g0"), ca.MX.sym("g1")
    tau = passes(ca.vertcat(0, h, g0, g1, 0, 0), x, phase, which, h, k)[1, -1]
    inputs = [x, phase, which, g0, g1, h, k]
    located = ca.Function("jump_locate", inputs, [tau, state_at(x, phase, tau, k)[0]])
    unlocated = ca.Function("jump_unlocated", inputs, [ca.MX(ca.inf), x])
    return ca.Function.conditional("jump_locate_if", [unlocated], located)


def _resolve(model: JumpEquations) -> ca.Function:
    """An accepted step that crossed events, resolved as the simulator's ``record_events``
    does: ``(carry, constants, step, taus, x_events, cut) -> carry`` (``taus`` inf for
    the events not crossed; ``cut`` the kink the step was cut at, -1 for none).

    The events before the first terminal one count: an apex of the lower mass after the
    lift-off raises the clearance if higher, a peak of the fold state raises its maximum.
    The first terminal event ends the step there: the lift-off starts the flight (the
    lower mass at y1 = v1 = 0, the first step chosen anew), the landing or a domain
    limit ends the jump. Without a terminal event the step is taken whole, and the kinks
    keep the sides its end is on (the cut one its far side).
    """
    S = KernelSymbols(model)
    step, taus = ca.SX.sym("step", STEP), ca.SX.sym("taus", NE)
    x_events, cut = ca.SX.sym("x_events", NX, NE), ca.SX.sym("cut")
    h_used, h_next, x_new, g_new = step[0], step[1], step[2 : 2 + NX], step[2 + NX :]
    t, phase = S["t"], S["phase"]
    # The first terminal event (ties to the lower entry, as a stable sort by time does).
    tau_end = ca.fmin(ca.fmin(taus[0], taus[1]), taus[2])
    first = [taus[0] == tau_end]
    first.append(ca.logic_and(ca.logic_not(first[0]), taus[1] == tau_end))
    first.append(ca.logic_not(ca.logic_or(first[0], first[1])))
    ends = tau_end < ca.inf
    x_end = sum((ca.if_else(first[i], x_events[:, i], 0) for i in range(3)), ca.SX.zeros(NX))

    apex = ca.logic_and(taus[3] < tau_end, t + taus[3] > S["t_liftoff"] + LIFTOFF_GUARD_S)
    y1_apex = x_events[0, 3]
    higher = ca.logic_and(apex, ca.logic_or(S["apexes"] == 0, y1_apex > S["clearance"]))
    peak = taus[4] < tau_end
    s_peak = (x_events[2, 4] - x_events[0, 4]) / model.full

    liftoff = ca.logic_and(ends, ca.logic_and(phase == 0, first[0]))
    landing = ca.logic_and(ends, ca.logic_and(phase > 0, first[0]))
    stop = ca.if_else(
        ca.logic_not(ends), RUNNING,
        ca.if_else(first[0], ca.if_else(phase > 0, LANDED, RUNNING),
                   ca.if_else(first[1], FULL_EXTENSION, FOLDED_FLAT)),
    )  # fmt: skip
    t_stop = t + ca.if_else(ends, tau_end, h_used)
    x_flight = ca.vertcat(0, 0, x_end[2], x_end[3], x_end[4])
    x_after = ca.if_else(liftoff, x_flight, ca.if_else(ends, x_end, x_new))
    # The flight's first step, as the simulator's second integration chooses it.
    t_liftoff = ca.if_else(liftoff, t_stop, S["t_liftoff"])
    h_flight = first_step(model, x_flight, 1, S.rtol, S.atol, (t_liftoff + S.max_time) - t_liftoff)
    g_flight = model.events(x_flight, 1)
    g_after = ca.if_else(liftoff, g_flight, ca.if_else(ends, model.events(x_end, phase), g_new))
    sides = ca.vertcat(*[
        ca.if_else(liftoff, side_of(g_flight[NE + j]),
                   ca.if_else(S.sides[j] == 0, 0,
                              ca.if_else(cut == j, -S.sides[j], side_of(g_new[NE + j]))))
        for j in range(NK)
    ])  # fmt: skip
    max_s = ca.if_else(liftoff, x_end[2] / model.full, S["max_s"])
    values = {
        "t": t_stop,
        "h": ca.if_else(liftoff, h_flight, h_next),
        "rejected": 0,
        "stop": stop,
        "phase": ca.if_else(liftoff, 1, phase),
        "t_liftoff": t_liftoff,
        "y2_liftoff": ca.if_else(liftoff, x_end[2], S["y2_liftoff"]),
        "v2_liftoff": ca.if_else(liftoff, x_end[3], S["v2_liftoff"]),
        "E_d_liftoff": ca.if_else(liftoff, x_end[4], S["E_d_liftoff"]),
        "clearance": ca.if_else(higher, y1_apex, S["clearance"]),
        "t_clearance": ca.if_else(higher, t + taus[3], S["t_clearance"]),
        "max_s": ca.if_else(peak, ca.fmax(max_s, s_peak), max_s),
        "apexes": S["apexes"] + apex,
        "t_landing": ca.if_else(landing, t_stop, S["t_landing"]),
    }
    carry = ca.vertcat(
        x_after,
        *[values[name] for name in CARRY[NX:G_AT]],
        g_after,
        sides,
        *[values[name] for name in CARRY[SIDES_AT + NK :]],
    )
    inputs = [S.carry, S.constants, step, taus, x_events, cut]
    return sx_function("jump_resolve", inputs, [carry])


def _cut_point() -> ca.Function:
    """``taus -> (tau, kink)``: the first kink a step crosses, among those located at
    ``taus`` (inf where not crossed), and its number."""
    taus = ca.SX.sym("taus", NK)
    tau = taus[0]
    for j in range(1, NK):
        tau = ca.fmin(tau, taus[j])
    kink, found = ca.SX(-1), ca.SX(0)
    for j in range(NK):  # the first of equal times, as min() over a list takes it
        this = ca.logic_and(ca.logic_not(found), taus[j] == tau)
        kink, found = ca.if_else(this, j, kink), ca.logic_or(found, this)
    return sx_function("jump_cut_point", [taus], [tau, kink])


def _flags(model: JumpEquations) -> ca.Function:
    """``(carry, step) -> (events crossed, kinks crossed)``, 1 or 0 each, of a step."""
    S = KernelSymbols(model)
    step = ca.SX.sym("step", STEP)
    return sx_function(
        "jump_flags", [S.carry, step],
        [ca.vertcat(*_events_crossed(S.g, step[2 + NX :])),
         ca.vertcat(*_kinks_crossed(S.sides, step[2 + NX :]))],
    )  # fmt: skip


def kernel_pieces(model: JumpEquations) -> dict[str, ca.Function]:
    """The kernel's SX functions of ``model`` by name, for code that drives them itself
    (:mod:`tmpopt.numerics.batch.lanes`): ``start``, ``attempt``, ``flags``,
    ``illinois``, ``state_at``, ``cut_point`` and ``resolve``."""
    return {
        "start": _start(model), "attempt": _attempt(model), "flags": _flags(model),
        "illinois": _illinois(model), "state_at": _state_at(model),
        "cut_point": _cut_point(), "resolve": _resolve(model),
    }  # fmt: skip


def _ways(model: JumpEquations) -> tuple[ca.Function, ca.Function]:
    """``(eventful, cut)``, each ``(carry, constants, step) -> carry``: the two ways on
    that need events located, an eventful step and a step cut at a kink first (its
    events then located in the cut step, as the simulator does)."""
    flags, state_at = _flags(model), _state_at(model)
    locate, resolve, cut_point = _locator(model, state_at), _resolve(model), _cut_point()
    constants = KernelSymbols(model).constants
    carry, k = ca.MX.sym("carry", len(CARRY)), ca.MX.sym("k", constants.numel())
    step = ca.MX.sym("step", STEP)
    x, phase, g = carry[:NX], carry[CARRY_AT["phase"]], carry[G_AT : G_AT + NG]

    def resolved(step, cut):
        crossed, _ = flags(carry, step)
        taus, x_events = [], []
        for i in range(NE):
            tau, x_at = locate(crossed[i], x, phase, i, g[i], step[2 + NX + i], step[0], k)
            taus.append(tau)
            x_events.append(x_at)
        return resolve(carry, k, step, ca.vertcat(*taus), ca.horzcat(*x_events), cut)

    eventful = ca.Function("jump_eventful", [carry, k, step], [resolved(step, -1)])
    _, kinks = flags(carry, step)
    taus = [
        locate(kinks[j], x, phase, NE + j, g[NE + j], step[2 + NX + NE + j], step[0], k)[0]
        for j in range(NK)
    ]
    tau, kink = cut_point(ca.vertcat(*taus))
    x_cut, g_cut = state_at(x, phase, tau, k)
    # The cut step: its length tau, then the step size reached (Python: h_next = h).
    cut_step = ca.vertcat(tau, step[0], x_cut, g_cut)
    cut = ca.Function("jump_cut", [carry, k, step], [resolved(cut_step, kink)])
    return eventful, cut


def _kernel(model: JumpEquations, attempts: int) -> ca.Function:
    """``(carry, constants) -> carry``: up to ``attempts`` attempts of one jump, each
    skipped once the jump has ended."""
    attempt = _attempt(model)
    eventful, cut = _ways(model)
    carry, k = ca.MX.sym("carry", len(CARRY)), ca.MX.sym("k", attempt.size1_in(1))
    after, way, step = attempt(carry, k)
    s_after = ca.MX.sym("after", len(CARRY))
    s_step = ca.MX.sym("step", STEP)
    inputs = [carry, k, s_after, s_step]
    plain = ca.Function("jump_plain", inputs, [s_after])
    resolved = ca.Function("jump_eventful_call", inputs, [eventful(carry, k, s_step)])
    cut_first = ca.Function("jump_cut_call", inputs, [cut(carry, k, s_step)])
    onwards = ca.Function.conditional("jump_onwards", [plain, resolved], cut_first)
    one = ca.Function("jump_attempt_full", [carry, k], [onwards(way, carry, k, after, step)])
    skip = ca.Function("jump_ended", [carry, k], [carry])
    running = ca.Function.conditional("jump_attempt_if_running", [skip], one)
    step_mx = ca.Function(
        "jump_attempt_if_running_call", [carry, k],
        [running(carry[CARRY_AT["stop"]] == RUNNING, carry, k)],
    )  # fmt: skip
    accumulated = step_mx.mapaccum("jump_attempts", attempts)
    final = accumulated(carry, ca.repmat(k, 1, attempts))[:, -1]
    return ca.Function(f"jump_kernel_{attempts}", [carry, k], [final])


def _start(model: JumpEquations) -> ca.Function:
    """``(y2_0, constants) -> (carry, F0)``: a jump at its release, the upper mass at
    height ``y2_0``, its first step chosen as the simulator chooses it, and the force at
    the release."""
    S = KernelSymbols(model)
    y2_0 = ca.SX.sym("y2_0")
    x0 = ca.vertcat(0, 0, y2_0, 0, 0)
    g0 = model.events(x0, 0)
    nan = math.nan
    values = {
        "t": 0, "h": first_step(model, x0, 0, S.rtol, S.atol, S.max_time), "rejected": 0,
        "stop": RUNNING, "phase": 0,
        "t_liftoff": nan, "y2_liftoff": nan, "v2_liftoff": nan, "E_d_liftoff": nan,
        "clearance": nan, "t_clearance": nan, "max_s": nan, "apexes": 0, "t_landing": nan,
    }  # fmt: skip
    carry = ca.vertcat(
        x0,
        *[values[name] for name in CARRY[NX:G_AT]],
        g0,
        *[side_of(g0[NE + j]) for j in range(NK)],
        *[values[name] for name in CARRY[SIDES_AT + NK :]],
    )
    return sx_function("jump_start", [y2_0, S.constants], [carry, model.force_at(x0)[1]])


@functools.lru_cache(maxsize=4)
def jump_kernel(
    stiffening: bool, dissipative: bool, attempts: int = KERNEL_ATTEMPTS
) -> tuple[ca.Function, ca.Function]:
    """``(start, kernel)`` compiled (from the per-user cache when they were built before).

    ``start(y2_0, constants) -> (carry, F0)`` starts a jump at the release;
    ``kernel(carry, constants) -> carry`` advances it by up to ``attempts`` step
    attempts. ``constants = [p, rtol, atol, max_time]`` with ``p`` the simulator's
    parameter vector (:meth:`tmpopt.numerics.jumpmodel.JumpModel.parameters`, with the
    kinks to cut steps at, NaN for none). Map either over a batch with ``Function.map``.
    """
    model = JumpEquations(stiffening, dissipative)
    start, kernel = native_all([_start(model), _kernel(model, attempts)])
    return start, kernel
