"""The batch kernel with one jump per SIMD lane: a whole batch of jumps to their ends in
one compiled call.

:func:`tmpopt.numerics.batch.kernel.jump_kernel` runs each jump's attempts one jump after
another, with its own branches: CasADi's conditionals take a plain step, locate events
or cut at a kink. Here the same SX pieces (:func:`~tmpopt.numerics.batch.kernel.
kernel_pieces`) are compiled as lane code (:mod:`tmpopt.numerics.batch.lane_code`), and
a driver in C (``lane_driver.c``, compiled with them) turns the branches into index
sets: each round, every running jump attempts up to :data:`ATTEMPTS` plain steps (one
call over the batch); the jumps whose step crossed an event or a kink are gathered and
resolved together, their crossings located on the steps' continuous extensions
(:mod:`tmpopt.numerics.batch.crossings`; the lift-off by up to
:data:`~tmpopt.numerics.batch.kernel.LOCATE_PASSES` Illinois passes, in one call over
the jumps lifting off); the jumps that have ended drop out of the rounds. Python calls
it once per batch.

Each jump runs the same operations in the same order whichever jumps share its vector,
so its numbers do not depend on how a batch is cut (the Monte Carlo's statistics are
the same on 1 and 2 workers, ``tests/test_lane_code.py``). They are the kernel's up to
the vector maths library's rounding and the crossings' times on the continuous
extension: within 1e-11 of the simulator's at the verification tolerance
(``tests/test_batch_simulate.py``).
"""

from __future__ import annotations

import ctypes
import functools
from importlib import resources

import numpy as np

from tmpopt.numerics.batch.crossings import event_times, kink_times
from tmpopt.numerics.batch.equations import (
    CARRY,
    CARRY_AT,
    G_AT,
    NE,
    NG,
    NK,
    NX,
    RUNNING,
    STEP,
    JumpEquations,
)
from tmpopt.numerics.batch.kernel import CUT, EVENTFUL, LOCATE_PASSES, kernel_pieces
from tmpopt.numerics.batch.lane_code import LaneLibrary, recorded_lane_library

_STOP, _PHASE = CARRY_AT["stop"], CARRY_AT["phase"]
#: Plain step attempts per round, at most: a vector of lanes stops at the first lane
#: whose step crossed an event or a kink (then resolved with the others').
ATTEMPTS = 64


class LaneKernel:
    """The jump kernel over lanes: :meth:`start` and :meth:`run` take one column per jump."""

    def __init__(self, compiled: LaneLibrary):
        self._start = compiled.functions["jump_start"]
        self._run = compiled.library.jump_run
        self._run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_long]
        self._run.restype = ctypes.c_long

    def start(self, y2_0: np.ndarray, constants: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(carry, F0)`` of jumps released with the upper mass at ``y2_0`` [m]."""
        carry, force = self._start(y2_0, constants)
        return carry, force[0]

    def run(self, carry: np.ndarray, constants: np.ndarray, rounds: int) -> np.ndarray:
        """The carries after every running jump has ended, or after ``rounds`` rounds of
        up to :data:`ATTEMPTS` attempts each (a jump whose stop code is not
        :data:`RUNNING` is left as it is)."""
        carry = np.array(carry, dtype=float, order="C")
        constants = np.ascontiguousarray(constants, dtype=float)
        n = carry.shape[1]
        if n:
            self._run(carry.ctypes.data, constants.ctypes.data, n, rounds)
        return carry


@functools.lru_cache(maxsize=4)
def lane_kernel(stiffening: bool, dissipative: bool) -> LaneKernel | None:
    """The lane kernel of one model variant (:attr:`~tmpopt.numerics.jumpmodel.JumpModel.
    variant`; compiled on first use, then found by its record without building its SX
    functions, :func:`~tmpopt.numerics.batch.lane_code.recorded_lane_library`; None where
    this machine has no lane code)."""
    recipe = f"lane_kernel(stiffening={stiffening}, dissipative={dissipative})"
    compiled = recorded_lane_library(recipe, lambda: _kernel_code(stiffening, dissipative))
    return None if compiled is None else LaneKernel(compiled)


def _kernel_code(stiffening: bool, dissipative: bool) -> tuple[list, dict, str]:
    """The lane kernel's ``(functions, repeated, appendix)`` for
    :func:`~tmpopt.numerics.batch.lane_code.lane_library`: its SX pieces, their passes,
    and the driver with the layout of the carry."""
    model = JumpEquations(stiffening, dissipative)  # one set of symbols for every piece
    pieces = kernel_pieces(model)
    # The crossings but the lift-off are located on the continuous extension.
    pieces |= {"event_times": event_times(model), "kink_times": kink_times(model)}
    repeated = {
        pieces["illinois"].name(): ("converged", 5, LOCATE_PASSES),  # entry 5: converged
        pieces["attempt"].name(): ("attempts", _STOP, ATTEMPTS),
    }
    layout = {
        "NC": len(CARRY), "NKC": pieces["attempt"].nnz_in(1), "NX": NX, "NE": NE, "NK": NK,
        "NG": NG, "G_AT": G_AT, "STOP": _STOP, "PHASE": _PHASE, "STEP": STEP,
        "RUNNING": RUNNING, "EVENTFUL": EVENTFUL, "CUT": CUT,
    }  # fmt: skip
    driver = resources.files("tmpopt.numerics.batch").joinpath("lane_driver.c").read_text()
    defines = "".join(f"#define {name} {value}\n" for name, value in layout.items())
    return list(pieces.values()), repeated, defines + driver
