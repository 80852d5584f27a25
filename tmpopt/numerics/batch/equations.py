"""The batch kernel's equations: the one state of both phases of the jump, its event
vector, the DOP853 step and the first step over it, and the carry a jump keeps between
step attempts.

Both phases are one state ``[y1, v1, y2, v2, E_d]``: before lift-off the lower mass is
held at rest and the error norm is taken over the pre-jump's three states, so that the
pre-jump's arithmetic is the three-state simulator's (:mod:`tmpopt.numerics.dynamics`)
operation for operation, and so is the flight's. :mod:`tmpopt.numerics.batch.kernel`
builds the compiled kernel on them.
"""

from __future__ import annotations

import casadi as ca

from tmpopt.numerics.dynamics import (
    FOLDED_FLAT_S,
    FULL_EXTENSION_S,
    LANDING_OFFSET_M,
    accelerations,
    ground_reaction,
    jump_symbols,
)
from tmpopt.numerics.integrator import dop853_error, dop853_stages
from tmpopt.numerics.jumpmodel import MAX_KINKS

#: Events closer than this to lift-off are the lift-off itself (as in the simulator) [s].
LIFTOFF_GUARD_S = 1e-7

#: How a jump of the batch stands: running, landed, and the ways it ends without a
#: landing (the simulator's statuses, :mod:`tmpopt.numerics.jump_outcomes`).
RUNNING, LANDED, FULL_EXTENSION, FOLDED_FLAT, NO_LIFTOFF, NO_LANDING, UNDERFLOW = range(7)
#: The status names of the codes, as :class:`~tmpopt.numerics.results.JumpResult` says them.
STATUS_NAMES = (
    "running", "landed", "full_extension", "folded_flat", "no_liftoff", "no_landing",
    "integration_failed",
)  # fmt: skip

NX = 5
#: The watched events, each falling through zero: the ground reaction (lift-off) or the
#: lower mass's height (landing), full extension, folded flat, the lower mass's speed
#: (its apex) and the bellow's lengthening (its peak); the first three end a phase.
EVENTS = ("main", "full", "flat", "apex", "peak")
NE, NK = len(EVENTS), MAX_KINKS
NG = NE + NK  # the event vector: the events, then s - kink for each kink (NaN: none)

#: The carry of one jump between attempts: the state, the integrator's own variables,
#: the event vector and the kinks' sides (+1/-1, 0 for none), and what the jump has shown
#: so far (NaN until known).
CARRY = (
    "y1", "v1", "y2", "v2", "E_d",
    "t", "h", "rejected", "stop", "phase",
    *(f"g_{name}" for name in EVENTS), *(f"g_kink{j}" for j in range(NK)),
    *(f"side{j}" for j in range(NK)),
    "t_liftoff", "y2_liftoff", "v2_liftoff", "E_d_liftoff",
    "clearance", "t_clearance", "max_s", "apexes", "t_landing",
)  # fmt: skip
CARRY_AT = {name: i for i, name in enumerate(CARRY)}
G_AT, SIDES_AT = CARRY_AT["g_main"], CARRY_AT["side0"]
#: What an attempt hands on: ``[h, h_next, x_new, g_new]`` of its step.
STEP = 2 + NX + NG


def carry_index(name: str) -> int:
    """The entry of ``name`` in the carry (:data:`CARRY`)."""
    return CARRY_AT[name]


def side_of(value):
    """+1 above zero, -1 at or below it, 0 for NaN (an unused kink), as the simulator
    keeps the sides of its kinks."""
    return ca.if_else(value > 0, 1, ca.if_else(value <= 0, -1, 0))


class JumpEquations:
    """The jump's equations over the one state of both phases, on the simulator's own
    parameter symbols and equations of motion (:func:`tmpopt.numerics.dynamics.
    jump_symbols`, :func:`~tmpopt.numerics.dynamics.accelerations`,
    :func:`~tmpopt.numerics.dynamics.ground_reaction`)."""

    def __init__(self, stiffening: bool, dissipative: bool):
        self.symbols = jump_symbols(stiffening, dissipative)
        self.p, self.full, self.kinks = self.symbols.p, self.symbols.full, self.symbols.kinks

    def force_at(self, x):
        """``(s, F)``: the fold state and the bellow force [N] at state ``x``."""
        s = (x[2] - x[0]) / self.full
        return s, self.symbols.law.force(s)

    def rhs(self, x, phase):
        """dx/dt; before lift-off (``phase`` 0) the lower mass stays at rest: the pre-jump
        simulator's equations, y2 - y1 = y2 and v2 - v1 = v2 exactly."""
        _, F = self.force_at(x)
        a1, a2, power = accelerations(F, x[1], x[3], self.symbols)
        flying = phase > 0
        return ca.vertcat(ca.if_else(flying, x[1], 0), ca.if_else(flying, a1, 0), x[3], a2, power)

    def events(self, x, phase):
        """The event vector (:data:`EVENTS`, then the kinks), as the simulator's phases
        compute it."""
        s, F = self.force_at(x)
        flying = phase > 0
        return ca.vertcat(
            ca.if_else(flying, x[0] + LANDING_OFFSET_M, ground_reaction(F, x[3], self.symbols)),
            FULL_EXTENSION_S - s,
            s - FOLDED_FLAT_S,
            ca.if_else(flying, x[1], 1),
            ca.if_else(flying, x[3] - x[1], 1),
            *[s - kink for kink in self.kinks],
        )


def dop853_step(model: JumpEquations, x, h, phase, rtol, atol):
    """A DOP853 step: ``(x_new, error_norm)`` as :func:`~tmpopt.numerics.integrator.loop.
    dop853_stepper` computes them (the norm over three states before lift-off)."""
    stages, x_new = dop853_stages(lambda state: model.rhs(state, phase), x, h)
    n = ca.if_else(phase > 0, NX, NX - 2)
    return x_new, dop853_error(stages, x, x_new, h, rtol, atol, n)


def first_step(model: JumpEquations, x, phase, rtol, atol, span):
    """Hairer's first step, as :func:`~tmpopt.numerics.integrator.initial_step` (norms over
    three states before lift-off, where y1 and v1 and their rates are 0)."""
    root_n = ca.sqrt(ca.if_else(phase > 0, NX, NX - 2))
    scale = atol + ca.fabs(x) * rtol
    f0 = model.rhs(x, phase)
    d0 = ca.norm_2(x / scale) / root_n
    d1 = ca.norm_2(f0 / scale) / root_n
    h0 = ca.if_else(ca.logic_or(d0 < 1e-5, d1 < 1e-5), 1e-6, 0.01 * d0 / d1)
    h0 = ca.fmin(h0, span)
    f1 = model.rhs(x + h0 * f0, phase)
    d2 = ca.norm_2((f1 - f0) / scale) / root_n / h0
    h1 = ca.if_else(
        ca.logic_and(d1 <= 1e-15, d2 <= 1e-15),
        ca.fmax(1e-6, h0 * 1e-3),
        (0.01 / ca.fmax(d1, d2)) ** (1.0 / 8.0),
    )
    return ca.fmin(ca.fmin(100 * h0, h1), span)


class KernelSymbols:
    """The kernel's symbols: a carry and the constants ``[p, rtol, atol, max_time]``
    (``p`` the model's own parameter symbols, so that no expression needs substituting,
    which would copy each output's graph apart)."""

    def __init__(self, model: JumpEquations):
        self.carry = ca.SX.sym("carry", len(CARRY))
        self.rtol, self.atol, self.max_time = (ca.SX.sym(n) for n in ("rtol", "atol", "t_max"))
        self.constants = ca.vertcat(model.p, self.rtol, self.atol, self.max_time)

    def __getitem__(self, name):
        return self.carry[CARRY_AT[name]]

    @property
    def x(self):
        """The state ``[y1, v1, y2, v2, E_d]``."""
        return self.carry[:NX]

    @property
    def g(self):
        """The event vector at the state."""
        return self.carry[G_AT : G_AT + NG]

    @property
    def sides(self):
        """The kinks' sides (+1/-1, 0 for none)."""
        return self.carry[SIDES_AT : SIDES_AT + NK]

    def t_end(self):
        """The phase's end time: the time limit after the release, then after lift-off."""
        return ca.if_else(self["phase"] > 0, self["t_liftoff"] + self.max_time, self.max_time)
