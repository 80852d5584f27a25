"""The two phases of the jump as compiled functions: right-hand sides, events, steps.

Pre-jump state ``[y2, v2, E_d]``, flight state ``[y1, v1, y2, v2, E_d]``, where ``E_d`` is
the energy dissipated by the damper [J] (Eq. 2.10-2.12, 3.3-3.5). The parameter vector
is :meth:`tmpopt.numerics.jumpmodel.JumpModel.parameters`. Each phase has an event
vector, the functions whose zeros the simulator watches (:data:`PREJUMP_EVENTS`,
:data:`FLIGHT_EVENTS`, then the kinks), and a DOP853 step
(:func:`tmpopt.numerics.integrator.dop853_stepper`), compiled to C where a compiler is
at hand (:mod:`tmpopt.numerics.compiled_cache`). Everything is built once per process
and per stiffening switch.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from tmpopt.model import compiled, forcelaw, motion
from tmpopt.model import geometry as geo
from tmpopt.numerics.compiled_cache import native_all
from tmpopt.numerics.integrator import EventSpec, dop853_stepper
from tmpopt.numerics.integrator.compiled_loop import batch_stepper, event_locator
from tmpopt.numerics.integrator.dense_output import dop853_interpolant
from tmpopt.numerics.jumpmodel import EXTRA_PARAMETERS, MAX_KINKS

#: Fold state treated as full extension (theta_M = 90 deg) by the simulator's event.
FULL_EXTENSION_S = 1.0 - 1e-9
#: Fold state treated as folded flat (theta_M = 0).
FOLDED_FLAT_S = 1e-6
#: Offset of the landing event [m]: the lower mass starts the flight at exactly y1 = 0 with
#: zero velocity and acceleration, so round-off could otherwise "land" it at lift-off.
LANDING_OFFSET_M = 1e-12

#: The pre-jump phase's events (the kinks follow them in the event vector).
PREJUMP_EVENTS = (
    EventSpec("liftoff", 0, -1, terminal=True),
    EventSpec("full_extension", 1, -1, terminal=True),
    EventSpec("folded_flat", 2, -1, terminal=True),
)
#: The flight's events.
FLIGHT_EVENTS = (
    EventSpec("landing", 0, -1, terminal=True),
    EventSpec("lower_apex", 1, -1),
    EventSpec("lower_trough", 1, +1),
    EventSpec("com_apex", 2, -1),
    EventSpec("full_extension", 3, -1, terminal=True),
    EventSpec("folded_flat", 4, -1, terminal=True),
    # The bellow stops lengthening: a peak of the fold state s (how near full extension).
    EventSpec("bellow_peak", 5, -1),
)


@dataclass(frozen=True)
class Phase:
    """One phase's compiled functions.

    Attributes
    ----------
    rhs : casadi.Function
        ``(x, p) -> (dx/dt, F, s, V[, R])``: the right-hand side, the bellow force, the
        fold state, the stored energy (and the ground reaction before lift-off).
    stepper : casadi.Function
        One DOP853 step (see :mod:`tmpopt.numerics.integrator.loop`).
    events : tuple of EventSpec
    kinks : tuple of int
        The event vector's entries ``s - kink``.
    batch : casadi.Function
        The same step, up to
        :data:`~tmpopt.numerics.integrator.compiled_loop.BATCH_ATTEMPTS` times in one call
        (:func:`~tmpopt.numerics.integrator.batch_stepper`).
    locator : casadi.Function
        The location of an event crossed in a step
        (:func:`~tmpopt.numerics.integrator.compiled_loop.event_locator`).
    interpolant : casadi.Function
        The continuous extension's coefficients over a step
        (:func:`~tmpopt.numerics.integrator.dense_output.dop853_interpolant`).
    """

    rhs: ca.Function
    stepper: ca.Function
    events: tuple
    kinks: tuple
    batch: ca.Function
    locator: ca.Function
    interpolant: ca.Function


def stepper_of(variant: tuple, index: int):
    """The compiled step of phase ``index`` (0 pre-jump, 1 flight) of a model ``variant``
    (:attr:`~tmpopt.numerics.jumpmodel.JumpModel.variant`): what a
    :class:`tmpopt.numerics.integrator.dense_output.Dense` output asks for after a pickle."""
    return phases(*variant)[index].stepper


def interpolant_of(variant: tuple, index: int):
    """The compiled continuous extension of phase ``index`` (0 pre-jump, 1 flight)."""
    return phases(*variant)[index].interpolant


@dataclass(frozen=True)
class JumpSymbols:
    """The dynamics' parameter vector (:meth:`~tmpopt.numerics.jumpmodel.JumpModel.
    parameters`) as SX symbols, and what is built on them: the masses [kg], the damping
    [N s/m], gravity [m/s^2], hysteresis's loss factor [-], Coulomb friction [N], the kink
    fold states, the height at full extension N d [m] and the force law."""

    p: ca.SX
    m1: ca.SX
    m2: ca.SX
    C: ca.SX
    g: ca.SX
    eta: ca.SX | None
    F_c: ca.SX | None
    kinks: tuple
    full: ca.SX
    law: forcelaw.ForceLaw


def jump_symbols(stiffening: bool, dissipative: bool) -> JumpSymbols:
    """Fresh :class:`JumpSymbols` (the simulator's phases and the batch kernel alike).
    Without ``dissipative`` the hysteresis and friction entries of the parameter vector
    are left unused (``eta`` and ``F_c`` None): their terms cost a jump 5 % of its time."""
    n_force = len(compiled.PARAMETER_NAMES)
    p = ca.SX.sym("p", n_force + len(EXTRA_PARAMETERS) + MAX_KINKS)
    geometry, crease = compiled.unpack_parameters(p[:n_force], stiffening)
    m1, m2, C, g, eta, F_c = (p[n_force + i] for i in range(len(EXTRA_PARAMETERS)))
    if not dissipative:
        eta = F_c = None
    kinks = tuple(p[n_force + len(EXTRA_PARAMETERS) + i] for i in range(MAX_KINKS))
    full = geo.full_extension_height(geometry)
    law = forcelaw.ForceLaw(geometry, crease)
    return JumpSymbols(p, m1, m2, C, g, eta, F_c, kinks, full, law)


def accelerations(F, v1, v2, P: JumpSymbols):
    """``(a1, a2, dissipated power)`` of the end masses at elastic bellow force ``F`` [N]
    and speeds ``v1``, ``v2`` [m/s] (:mod:`tmpopt.model.motion`: the damper, hysteresis
    and Coulomb friction between the masses; ``v1 = 0`` before lift-off, where ``a1``
    does not apply)."""
    v_rel = v2 - v1
    terms = _dissipative_terms(F, v_rel, P)
    a1, a2 = motion.accelerations(motion.bellow_push(F, P.C, v_rel, terms), P.g, P.m1, P.m2)
    return a1, a2, motion.dissipated_power(P.C, v_rel, terms)


def ground_reaction(F, v2, P: JumpSymbols):
    """The ground's force on the lower mass at rest [N] (:func:`tmpopt.model.motion.
    ground_reaction`: its weight, the bellow pushing it down with ``F``, the damper pulling
    it up with ``C v2``, and the dissipative terms); lift-off where it is 0."""
    terms = _dissipative_terms(F, v2, P)
    return motion.ground_reaction(motion.bellow_push(F, P.C, v2, terms), P.g, P.m1)


def _dissipative_terms(F, extension_rate, P: JumpSymbols):
    """Hysteresis's and friction's terms (:func:`tmpopt.model.motion.dissipative_terms`),
    0 for a variant without them."""
    if P.eta is None:
        return 0.0
    return motion.dissipative_terms(F, extension_rate, P.eta, P.F_c)


@functools.lru_cache(maxsize=4)
def phases(stiffening: bool, dissipative: bool) -> tuple[Phase, Phase]:
    """The pre-jump and flight phases of one model variant (built once per process)."""
    P = jump_symbols(stiffening, dissipative)
    p, kinks, full, law = P.p, P.kinks, P.full, P.law

    x = ca.SX.sym("x_pre", 3)
    y2, v2 = x[0], x[1]
    s = y2 / full
    F, V = law.force(s), law.energy(s)
    reaction = ground_reaction(F, v2, P)
    _, a2, power = accelerations(F, 0, v2, P)
    dx = ca.vertcat(v2, a2, power)
    pre_rhs = ca.Function("prejump", [x, p], [dx, F, s, V, reaction])
    pre_g = ca.Function(
        "prejump_events",
        [x, p],
        [ca.vertcat(reaction, FULL_EXTENSION_S - s, s - FOLDED_FLAT_S, *[s - k for k in kinks])],
    )

    x = ca.SX.sym("x_flight", 5)
    y1, v1, y2, v2 = x[0], x[1], x[2], x[3]
    s = (y2 - y1) / full
    F, V = law.force(s), law.energy(s)
    v_rel = v2 - v1
    a1, a2, power = accelerations(F, v1, v2, P)
    dx = ca.vertcat(v1, a1, v2, a2, power)
    flight_rhs = ca.Function("flight", [x, p], [dx, F, s, V])
    flight_g = ca.Function(
        "flight_events",
        [x, p],
        [
            ca.vertcat(
                y1 + LANDING_OFFSET_M,
                v1,
                P.m1 * v1 + P.m2 * v2,
                FULL_EXTENSION_S - s,
                s - FOLDED_FLAT_S,
                v_rel,
                *[s - k for k in kinks],
            )
        ],
    )
    pre_kinks = tuple(range(len(PREJUMP_EVENTS), len(PREJUMP_EVENTS) + MAX_KINKS))
    first_kink = 1 + max(e.index for e in FLIGHT_EVENTS)  # the apex and trough share v1
    flight_kinks = tuple(range(first_kink, first_kink + MAX_KINKS))
    pre_step = dop853_stepper(pre_rhs, pre_g, "step_prejump", PREJUMP_EVENTS, pre_kinks)
    flight_step = dop853_stepper(flight_rhs, flight_g, "step_flight", FLIGHT_EVENTS, flight_kinks)
    pre_functions = (
        pre_step,
        batch_stepper(pre_step, PREJUMP_EVENTS, pre_kinks),
        event_locator(pre_step),
        dop853_interpolant(pre_rhs, "interpolant_prejump"),
    )
    flight_functions = (
        flight_step,
        batch_stepper(flight_step, FLIGHT_EVENTS, flight_kinks),
        event_locator(flight_step),
        dop853_interpolant(flight_rhs, "interpolant_flight"),
    )
    compiled_functions = native_all([*pre_functions, *flight_functions])
    return (
        Phase(pre_rhs, compiled_functions[0], PREJUMP_EVENTS, pre_kinks, *compiled_functions[1:4]),
        Phase(
            flight_rhs, compiled_functions[4], FLIGHT_EVENTS, flight_kinks, *compiled_functions[5:]
        ),  # fmt: skip
    )
