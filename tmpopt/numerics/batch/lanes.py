"""The batch kernel with one jump per SIMD lane: every running jump of a batch advances by
one step attempt in one compiled call.

:func:`tmpopt.numerics.batch.kernel.jump_kernel` runs each jump's attempts one jump after
another, with its own branches: CasADi's conditionals take a plain step, locate events
or cut at a kink. Here the same SX pieces (:func:`~tmpopt.numerics.batch.kernel.
kernel_pieces`) are compiled as lane code (:mod:`tmpopt.numerics.batch.lane_code`), and
the branches become index sets: each round, every running jump attempts a step (one
call); the jumps whose step crossed an event or a kink have the crossings located
together, each Illinois pass one call over every crossing still unresolved, and are
resolved together. Python runs once per call over the batch, never once per jump, and
the jumps that have ended drop out of the rounds.

The operations are the kernel's, in the same order for each jump, so its outcomes and
numbers are the kernel's up to the rounding of the vector maths library.
"""

from __future__ import annotations

import functools

import numpy as np

from tmpopt.numerics.batch.equations import CARRY, CARRY_AT, G_AT, NE, NG, NK, NX, RUNNING
from tmpopt.numerics.batch.kernel import CUT, EVENTFUL, LOCATE_PASSES, kernel_pieces
from tmpopt.numerics.batch.lane_code import lane_library

_STOP, _PHASE = CARRY_AT["stop"], CARRY_AT["phase"]
#: Plain step attempts per call, at most: a vector of lanes stops at the first lane whose
#: step crossed an event or a kink (then resolved over the batch).
ATTEMPTS = 64


class LaneKernel:
    """The jump kernel over lanes: :meth:`start` and :meth:`run` take one column per jump."""

    def __init__(self, functions: dict):
        self._f = functions

    def start(self, y2_0: np.ndarray, constants: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(carry, F0)`` of jumps released with the upper mass at ``y2_0`` [m]."""
        carry, force = self._f["start"](y2_0, constants)
        return carry, force[0]

    def run(self, carry: np.ndarray, constants: np.ndarray, calls: int) -> np.ndarray:
        """The carries after at most ``calls`` rounds of each running jump, each round
        up to :data:`ATTEMPTS` step attempts (a jump whose stop code is not
        :data:`RUNNING` is left as it is)."""
        carry = np.array(carry, dtype=float)
        live = np.flatnonzero(carry[_STOP] == RUNNING)
        for _ in range(calls):
            if not live.size:
                break
            k = constants[:, live]
            # A jump whose last attempt needs more comes back as it was before it.
            new, way, step = self._f["attempt"](carry[:, live], k)
            way = way[0]
            for code, resolve in ((EVENTFUL, self._eventful), (CUT, self._cut)):
                chosen = np.flatnonzero(way == code)
                if chosen.size:
                    new[:, chosen] = resolve(new[:, chosen], k[:, chosen], step[:, chosen])
            carry[:, live] = new
            live = live[new[_STOP] == RUNNING]
        return carry

    def _eventful(self, carry, k, step, cut=None) -> np.ndarray:
        """The carries after steps that crossed events, located and resolved (``cut``: the
        kink each step was cut at, -1 for none)."""
        n = carry.shape[1]
        crossed, _ = self._f["flags"](carry, step)
        x, phase, g = carry[:NX], carry[_PHASE], carry[G_AT : G_AT + NG]
        taus = np.full((NE, n), np.inf)
        x_events = np.repeat(x[np.newaxis], NE, axis=0)  # (event, state, jump)
        event, jump = np.nonzero(crossed != 0)
        if jump.size:
            tau, x_at = self._locate(
                x[:, jump], phase[jump], event, g[event, jump],
                step[2 + NX + event, jump], step[0, jump], k[:, jump],
            )  # fmt: skip
            taus[event, jump] = tau
            x_events[event, :, jump] = x_at.T
        cut = np.full(n, -1.0) if cut is None else cut
        # The resolver's x_events is NX x NE, its entries column by column.
        return self._f["resolve"](carry, k, step, taus, x_events.reshape(NE * NX, n), cut)[0]

    def _cut(self, carry, k, step) -> np.ndarray:
        """The carries after steps that crossed a kink: each step cut at the first kink
        crossed, then its events resolved."""
        n = carry.shape[1]
        _, kinks = self._f["flags"](carry, step)
        x, phase, g = carry[:NX], carry[_PHASE], carry[G_AT : G_AT + NG]
        taus = np.full((NK, n), np.inf)
        kink, jump = np.nonzero(kinks != 0)
        which = NE + kink
        taus[kink, jump] = self._locate(
            x[:, jump], phase[jump], which, g[which, jump],
            step[2 + NX + which, jump], step[0, jump], k[:, jump],
        )[0]  # fmt: skip
        tau, first = self._f["cut_point"](taus)
        x_cut, g_cut = self._f["state_at"](x, phase, tau[0], k)
        cut_step = np.vstack([tau, step[0], x_cut, g_cut])
        return self._eventful(carry, k, cut_step, first[0])

    def _locate(self, x, phase, which, g0, g1, h, k) -> tuple[np.ndarray, np.ndarray]:
        """``(tau, x_at)`` of each crossing: the first point past zero of entry ``which``
        of the event vector in the step of length ``h`` from ``x``, by up to
        :data:`~tmpopt.numerics.batch.kernel.LOCATE_PASSES` Illinois passes, all in one
        call (each lane keeps its interval once converged)."""
        zeros = np.zeros_like(h)
        state = np.vstack([zeros, h, g0, g1, zeros, zeros])
        state = self._f["illinois"](state, x, phase, which, h, k)[0]
        tau = state[1]
        return tau, self._f["state_at"](x, phase, tau, k)[0]


@functools.lru_cache(maxsize=2)
def lane_kernel(stiffening: bool) -> LaneKernel | None:
    """The lane kernel of one crease model (compiled on first use; None where this
    machine has no lane code, :func:`tmpopt.numerics.batch.lane_code.lane_library`)."""
    pieces = kernel_pieces(stiffening)
    repeated = {
        pieces["illinois"].name(): ("converged", 5, LOCATE_PASSES),  # entry 5: converged
        pieces["attempt"].name(): ("attempts", _STOP, ATTEMPTS),
    }
    compiled = lane_library(list(pieces.values()), repeated)
    if compiled is None:
        return None
    return LaneKernel(dict(zip(pieces, compiled, strict=True)))


__all__ = ["CARRY", "LaneKernel", "lane_kernel"]
