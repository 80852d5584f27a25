"""How accurate a trajectory fit's Runge-Kutta steps are, frame interval by frame
interval, and the substeps that make them as accurate as the data ask.

A fit of :mod:`tmpopt.calibration.trajectory.shooting` starts at
:data:`~tmpopt.calibration.trajectory.shooting.SUBSTEPS` per interval. At its optimum each
interval is integrated again with many more steps (:func:`interval_errors`); where one
falls short of the data, :func:`refined_substeps` gives the intervals that need it more
(:mod:`tmpopt.calibration.trajectory.solve` solves again with them).
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.calibration.trajectory.shooting import MAX_SUBSTEPS, ShootingNLP, substep_plan
from tmpopt.calibration.trajectory.trials import FINE_SUBSTEPS


def interval_errors(nlp: ShootingNLP, w: np.ndarray) -> list[np.ndarray]:
    """Per trial, the error of each frame interval's Runge-Kutta steps at a solution, in
    bellow height [m] (``n - 1`` entries, NaN for the intervals not checked: those at
    rest, the release's and the lift-off's, whose phase changes inside them; infinite
    where the fine steps cannot be taken).

    Each frame interval between two nodes of the same phase is integrated again from its
    start node with ``trials.FINE_SUBSTEPS`` steps in time, over the interval's real
    duration, and compared with the end node. Near full extension the force of Eq. 2.1
    grows like ``1 / cos(theta_M)`` and a few steps per frame fall short (measured: a
    linear jumper reaching s = 0.998, fitted at 4 steps per frame, misfit its clean video
    by 0.96 mm rms against 0.51 mm at the truth; at 8 steps the fit reached the noise).
    """
    q = w[: nlp.n_q]
    full = nlp.dynamics.full_height
    errors = [np.full(t.times.size - 1, np.nan) for t in nlp.trials]
    starts, ends, spans, where = ({"prejump": [], "flight": []} for _ in range(4))
    for j, (block, trial) in enumerate(zip(nlp.blocks, nlp.trials, strict=True)):
        t, r, a = trial.times, trial.rest, trial.liftoff
        nodes = w[block["nodes"]].reshape(-1, 2)
        for k in range(r + 1, t.size - 1):
            if k == a:
                continue  # the lift-off interval changes phase inside it
            phase = "prejump" if k < a else "flight"
            starts[phase].append(nodes[k - r - 1])
            ends[phase].append(nodes[k - r, 0])
            spans[phase].append(t[k + 1] - t[k])
            where[phase].append((j, k))
    for phase, begun in starts.items():
        if not begun:
            continue
        # Nodes are (theta_M, height rate); the steps in time take (height, rate). Every
        # interval of the phase in one mapped call.
        begun = np.array(begun).T
        x = np.vstack([full * np.sin(begun[0]), begun[1]])
        step = nlp.dynamics.step(phase, FINE_SUBSTEPS).map(x.shape[1])
        reached = np.asarray(step(x, q, np.array(spans[phase])[None, :]))
        error = np.abs(reached[0] - full * np.sin(ends[phase]))
        error[~np.all(np.isfinite(reached), axis=0)] = np.inf
        for (j, k), e in zip(where[phase], error, strict=True):
            errors[j][k] = e
    return errors


def refined_substeps(nlp: ShootingNLP, w: np.ndarray, tolerance: float):
    """The substeps of a fit with a frame interval whose error (:func:`interval_errors`)
    exceeds ``tolerance`` [m], or None where none does (or every one that does has
    :data:`MAX_SUBSTEPS`); in the hashable form of :func:`substep_plan`.

    Every interval whose error exceeds a sixteenth of ``tolerance`` then gets the count
    its error asks for to reach that at the method's fourth order (a power of two, at least
    twice its count, at most :data:`MAX_SUBSTEPS`): what doubling every interval's steps
    did to them, where it was needed. Refined only to ``tolerance``, the intervals just
    inside it keep errors of one sign that add up over the bounce (measured: a linear
    jumper's clean video fitted to 0.515 mm rms so, 0.496 mm with the sixteenth and
    0.498 mm with every interval doubled). The others keep theirs; the intervals that are
    not checked take their neighbours': the release's its next interval's, the lift-off's
    the larger of the two beside it.
    """
    errors = interval_errors(nlp, w)
    flat, counts = np.concatenate(errors), np.concatenate(nlp.steps)
    if not np.any((flat > tolerance) & (counts < MAX_SUBSTEPS)):
        return None
    target = tolerance / 16
    plan = []
    for steps, error, trial in zip(nlp.steps, errors, nlp.trials, strict=True):
        steps = steps.copy()
        short = (error > target) & (steps < MAX_SUBSTEPS)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            factor = np.where(np.isfinite(error), (error / target) ** 0.25, np.inf)
        doublings = np.ceil(np.log2(np.maximum(factor[short], 2.0)))
        wanted = steps[short] * 2.0 ** np.minimum(doublings, math.log2(MAX_SUBSTEPS))
        steps[short] = np.minimum(wanted, MAX_SUBSTEPS).astype(int)
        r, a, n = trial.rest, trial.liftoff, trial.times.size
        if r + 1 < a:
            steps[r] = max(steps[r], steps[r + 1])
        steps[a] = max([steps[a], *(steps[k] for k in (a - 1, a + 1) if r < k < n - 1)])
        plan.append(steps)
    return substep_plan(plan)
