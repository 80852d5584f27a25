"""The frame intervals of the trajectory fit's shooting NLP as point functions.

Between two frames of the same phase a node is joined to the next by the same
Runge-Kutta steps of the same model, at every frame interval of every trial: one
function of the interval's start node, the model parameters and its tau-length.
Written as placeholders in the NLP (:mod:`tmpopt.numerics.pointwise`), its Jacobian and
the Hessian of its weighted outputs are generated as C once per model and number of
substeps, with the substep's derivatives in all directions at once, mapped over the
intervals and put in place, instead of CasADi colouring the whole NLP's graph (measured
on a 150-frame video: 4.5 and 6.8 ms a Jacobian and a Hessian through the colouring,
1.3 and 3.3 ms mapped). The release and the lift-off interval, one of each per trial,
stay in the NLP's own graph.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from tmpopt.numerics.pointwise import PointFunction


class PhaseIntervals:
    """The frame intervals of one phase over every trial, as they are added.

    Parameters
    ----------
    dynamics : JumpDynamics
    phase : str
        ``"prejump"`` or ``"flight"``.
    count : int
        How many intervals the NLP has in this phase (the placeholder's columns).
    substeps : int
        Runge-Kutta substeps per interval.
    """

    def __init__(self, dynamics, phase: str, count: int, substeps: int):
        self.dynamics, self.phase, self.substeps = dynamics, phase, substeps
        self.placeholder = ca.MX.sym(f"step_{phase}", 3, count)
        self._columns: list[np.ndarray] = []  # per interval: w positions of its inputs

    @property
    def count(self) -> int:
        """How many intervals the NLP has in this phase."""
        return self.placeholder.size2()

    def defects(self, starts: list[int], lengths: list[int], ends: ca.MX, spans) -> list:
        """The continuity and time defects of intervals from the nodes at ``w`` positions
        ``starts`` (theta_M; its rate follows) with tau-length variables at ``lengths``,
        to the nodes ``ends`` (2 x m) over the time ``spans`` [s]; one column each."""
        if not starts:
            return []
        first = len(self._columns)
        n_q = len(self.dynamics.layout)
        for start, length in zip(starts, lengths, strict=True):
            self._columns.append(np.r_[start, start + 1, np.arange(n_q), length])
        z = self.placeholder[:, first : first + len(starts)]
        return [ca.vertcat(z[:2, :] - ends, z[2, :] - ca.DM(spans).T)]

    def point_function(self, frame: float) -> PointFunction:
        """The point function of the intervals added (at least one), with tau-lengths in
        units of ``frame`` [s] (a constant input: one compiled function for every video)."""
        if not self._columns or len(self._columns) != self.count:
            raise ValueError(f"{self.phase}: {len(self._columns)} intervals added, "
                             f"{self.count} declared")  # fmt: skip
        w, unit, state, value = template(self.dynamics, self.phase, self.substeps)
        return PointFunction(
            f"shooting_{self.phase}_{self.substeps}",
            w,
            state,
            np.column_stack(self._columns),
            self.placeholder,
            value=value,
            constants=unit,
            constant_values=np.array([frame]),
        )


@functools.lru_cache(maxsize=32)
def template(dynamics, phase: str, substeps: int):
    """``(w, frame, outputs, value)``: an interval's inputs ``(theta_M, v, q, L)``, the
    frame-interval symbol, its end state by the chained SX substeps and the same by the
    model's compiled step (what the outputs are evaluated with). Built once per model,
    phase and substeps, so that every NLP of the model reuses one set of compiled
    derivatives (:mod:`tmpopt.numerics.pointwise` keeps them by these symbols)."""
    n_q = len(dynamics.layout)
    w, unit = ca.MX.sym("w", 3 + n_q), ca.MX.sym("frame")
    start, q, length = ca.vertcat(w[0], w[1], 0), w[2 : 2 + n_q], w[2 + n_q] * unit
    substep, state = dynamics.substep_tau(phase), start
    for _ in range(substeps):
        state = substep(state, q, length / substeps)
    compiled = dynamics.step_tau(phase, substeps)
    name = f"shooting_{phase}_{substeps}_value"
    return w, unit, state, ca.Function(name, [w, unit], [compiled(start, q, length)])
