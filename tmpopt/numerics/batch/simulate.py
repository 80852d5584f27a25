"""Jumps by the batch: many jumpers simulated together.

:func:`simulate_batch` starts every jump of a batch at its release and runs them to
their ends on the lane kernel (:mod:`tmpopt.numerics.batch.lanes`: a jump per SIMD
lane, the whole batch in one call), or, where this machine has no lane code, on CasADi's
compiled kernel (:func:`tmpopt.numerics.batch.kernel.jump_kernel`) mapped over chunks of
the batch, one call per stretch of steps. Either way Python runs once per call, never
once per jump or per step. It returns what a ranking reads (lift-off, landing,
air-time, clearance, the peak fold state, the status of each jump) as arrays, in a
:class:`JumpBatch`; a single jump to plot or verify stays with
:func:`tmpopt.numerics.simulate.simulate_model`.

CasADi's kernel does the simulator's arithmetic to the bit; the lane kernel the same
operations with the vector maths library's transcendental functions, within 1e-11 at
the verification tolerance. ``tests/test_batch_simulate.py`` checks both against
:func:`simulate_model` jump for jump, outcomes included.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tmpopt.numerics.batch.equations import (
    CARRY,
    LANDED,
    NO_LANDING,
    RUNNING,
    STATUS_NAMES,
    carry_index,
)
from tmpopt.numerics.batch.kernel import KERNEL_ATTEMPTS, jump_kernel
from tmpopt.numerics.batch.lanes import lane_kernel
from tmpopt.numerics.jump_outcomes import refusal_before_release
from tmpopt.numerics.jumpmodel import JumpModel, SimulationSettings

#: Jumps per compiled call: the kernel is mapped over this many (a batch is cut into
#: chunks of it, the last padded). Larger chunks share the call's overhead more widely
#: but run the attempts of jumps that ended beside those still running.
CHUNK = 64
#: Whether batches run on the lane kernel where the machine has one (off only to compare).
LANES = True
#: Kernel calls a jump may take before it is given up as not landing (64 attempts each:
#: far beyond any jump within the time limit at the tolerances used).
MAX_CALLS = 4000


@dataclass(frozen=True)
class JumpBatch:
    """What the jumps of a batch did, one entry per jump, in the order given.

    Attributes
    ----------
    status : ndarray of str
        "landed", or why not, as :class:`~tmpopt.numerics.results.JumpResult` says it
        ("no_jump", "over_compressed", "no_liftoff", "no_landing", "full_extension",
        "folded_flat", "integration_failed").
    liftoff_time_s, landing_time_s, airtime_s : ndarray
        [s], NaN where not reached.
    clearance_m, clearance_time_s : ndarray
        The lower mass's highest apex after lift-off [m] and its time [s].
    max_fold_state : ndarray
        The largest fold state, at lift-off or at a peak of the flight's bellow [-].
    max_com_height_m : ndarray
        The centre of mass's apex [m] of a jump that landed (NaN for the others): in
        flight it is ballistic (the bellow's forces are internal), so it follows from its
        height and speed at lift-off.
    com_kinetic_at_liftoff_J : ndarray
        The centre of mass's kinetic energy at lift-off [J].
    release_force_N : ndarray
        The bellow's force at the release [N].
    """

    status: np.ndarray
    liftoff_time_s: np.ndarray
    landing_time_s: np.ndarray
    airtime_s: np.ndarray
    clearance_m: np.ndarray
    clearance_time_s: np.ndarray
    max_fold_state: np.ndarray
    max_com_height_m: np.ndarray
    com_kinetic_at_liftoff_J: np.ndarray
    release_force_N: np.ndarray

    @property
    def success(self) -> np.ndarray:
        """Whether each jump landed (after an apex of the lower mass)."""
        return self.status == "landed"

    def __len__(self) -> int:
        return len(self.status)

    def jump(self, i: int) -> BatchJump:
        """Jump number ``i``, as a record with :class:`JumpResult`'s names for it."""
        values = {name: getattr(self, name)[i] for name in self.__dataclass_fields__}
        values = {k: v if k == "status" else float(v) for k, v in values.items()}
        return BatchJump(success=values["status"] == "landed", **values)

    def to_frame(self) -> pd.DataFrame:
        """One row per jump."""
        return pd.DataFrame({name: getattr(self, name) for name in self.__dataclass_fields__})


@dataclass(frozen=True)
class BatchJump:
    """One jump of a :class:`JumpBatch` (the attributes are its arrays' entries)."""

    success: bool
    status: str
    liftoff_time_s: float
    landing_time_s: float
    airtime_s: float
    clearance_m: float
    clearance_time_s: float
    max_fold_state: float
    max_com_height_m: float
    com_kinetic_at_liftoff_J: float
    release_force_N: float


def simulate_batch(
    models: Sequence[JumpModel], settings: SimulationSettings | None = None
) -> JumpBatch:
    """Simulate the two-phase jumps of ``models`` together.

    Parameters
    ----------
    models : sequence of JumpModel
        The jumpers (designs of any N, or scatter samples of one design).
    settings : SimulationSettings, optional
        Tolerances, the time limit and whether steps are cut at the force law's kinks,
        as for :func:`~tmpopt.numerics.simulate.simulate_model` (its defaults too).

    Returns
    -------
    JumpBatch
    """
    settings = settings or SimulationSettings()
    n = len(models)
    carries = np.full((len(CARRY), n), np.nan)
    constants = np.zeros((0, n))
    release = np.full(n, np.nan)
    refused = np.full(n, "", dtype=object)
    if n:
        constants = np.column_stack([_constants(m, settings) for m in models])
    for variant in sorted({m.variant for m in models}):  # one compiled kernel each
        chosen = [i for i, m in enumerate(models) if m.variant == variant]
        _run_group(variant, models, chosen, constants, carries, release, refused)
    return _batch_of(models, carries, release, refused)


def _constants(model: JumpModel, settings: SimulationSettings) -> np.ndarray:
    kinks = model.kinks() if settings.restart_at_kinks else ()
    return np.concatenate(
        [model.parameters(kinks), [settings.rtol, settings.atol, settings.max_time_s]]
    )


def _run_group(variant, models, chosen, constants, carries, release, refused) -> None:
    """Start and advance the jumps ``chosen`` (one model variant, :attr:`JumpModel.
    variant`): all together, one per SIMD lane, where this machine has lane code, else
    chunk by chunk."""
    lanes = lane_kernel(*variant) if LANES else None
    if lanes is not None:
        _run_lanes(lanes, models, chosen, constants, carries, release, refused)
        return
    start, kernel = jump_kernel(*variant)
    start_map, kernel_map = start.map(CHUNK), kernel.map(CHUNK)
    stop = carry_index("stop")
    for first in range(0, len(chosen), CHUNK):
        rows = chosen[first : first + CHUNK]
        padded = rows + [rows[-1]] * (CHUNK - len(rows))
        k = constants[:, padded]
        y2_0 = np.array([[m.rest_height - m.compression for m in (models[i] for i in padded)]])
        carry, F0 = (np.asarray(out) for out in start_map(y2_0, k))
        _released(models, rows, y2_0[0], F0[0], carry, release, refused)
        carry[stop, len(rows) :] = -1.0  # padding
        for _ in range(MAX_CALLS):
            if not np.any(carry[stop] == RUNNING):
                break
            carry = np.asarray(kernel_map(carry, k))
        else:
            carry[stop, carry[stop] == RUNNING] = NO_LANDING
        carries[:, rows] = carry[:, : len(rows)]


def _run_lanes(lanes, models, chosen, constants, carries, release, refused) -> None:
    """:func:`_run_group` on the lane kernel (:mod:`tmpopt.numerics.batch.lanes`)."""
    stop = carry_index("stop")
    k = constants[:, chosen]
    y2_0 = np.array([models[i].rest_height - models[i].compression for i in chosen])
    carry, F0 = lanes.start(y2_0, k)
    _released(models, chosen, y2_0, F0, carry, release, refused)
    carry = lanes.run(carry, k, MAX_CALLS * KERNEL_ATTEMPTS)
    carry[stop, carry[stop] == RUNNING] = NO_LANDING
    carries[:, chosen] = carry


def _released(models, rows, y2_0, F0, carry, release, refused) -> None:
    """Record the release force ``F0`` [N] of the jumps ``rows`` (started at ``y2_0`` [m],
    their carries the first columns of ``carry``), and stop before their first step those
    the simulator refuses to start (``refused`` says why)."""
    release[rows] = F0[: len(rows)]
    for j, i in enumerate(rows):
        refusal = refusal_before_release(models[i], y2_0[j], F0[j], models[i].full_height)
        if refusal is not None:
            refused[i] = refusal[0]
            carry[carry_index("stop"), j] = -1.0  # never run


def _batch_of(models, carries, release, refused) -> JumpBatch:
    """The :class:`JumpBatch` of the final carries."""
    at = {name: carries[carry_index(name)] for name in CARRY}
    codes = at["stop"]
    status = np.array(
        [refused[i] or _status(int(codes[i]), at["apexes"][i]) for i in range(len(models))],
        dtype=object,
    )
    landed = status == "landed"
    m1 = np.array([m.m1 for m in models])
    m2 = np.array([m.m2 for m in models])
    g = np.array([m.g for m in models])
    total = m1 + m2
    v_com = m2 * at["v2_liftoff"] / total
    y_com = m2 * at["y2_liftoff"] / total
    # The lift-off's values, the clearance and the peak fold state are NaN in the carry
    # until the jump shows them; a landing counts only with an apex of the lower mass.
    landing = np.where(landed, at["t_landing"], math.nan)
    return JumpBatch(
        status=status,
        liftoff_time_s=at["t_liftoff"],
        landing_time_s=landing,
        airtime_s=landing - at["t_liftoff"],
        clearance_m=at["clearance"],
        clearance_time_s=at["t_clearance"],
        max_fold_state=at["max_s"],
        max_com_height_m=np.where(landed, y_com + v_com**2 / (2 * g), math.nan),
        com_kinetic_at_liftoff_J=0.5 * total * v_com**2,
        release_force_N=release,
    )


def _status(code: int, apexes: float) -> str:
    """The status name of a kernel's stop code (a landing without an apex of the lower
    mass is no landing, as the simulator says)."""
    if code == LANDED and apexes == 0:
        return "no_landing"
    return STATUS_NAMES[code]
