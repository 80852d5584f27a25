"""Held-out errors of a trajectory fit's folds from the full fit's linearization, where
it holds.

A fold of cross-validation refits the model with a block of frames held out and predicts
the block. Near the full fit's optimum that refit is one Gauss-Newton step: with ``r``
the fitted residuals, ``G`` their total Jacobian by the reported parameters (the nodes,
step lengths and lift-off moved with them through the active constraints) and ``K`` the
frames kept, the fold moves the parameters by ``d = argmin |r_K + G_K d|`` within their
bounds, and the held-out residuals are those of the model there.

The step is only taken where it is checked to be the fold's optimum: the whole point
``w + dw`` (parameters and dependent variables) is evaluated in the shooting NLP itself,
and the step is kept where

* every variable stays inside its bounds and no release time newly reaches an end of its
  frame interval (the exact fold would move the event to the next frame);
* no inequality inactive at the full fit is violated (a mass would leave the ground
  earlier: another phase, which the linearization does not follow);
* the constraints hold to second order: the largest defect is at most
  :data:`DEFECT_NOISES` tracking noises, read in the NLP's own units (a fold angle in
  radians, its rate, a step's time in seconds);
* the residual there is the linear prediction to :data:`PREDICTION_SHARE` of its rms.

The held-out errors are then the residuals of the model at that point, not the linear
prediction. Where a check fails (and for files of several trials, whose folds leave a
trial out and predict it from its measured rest heights) every fold is solved as a
nonlinear fit (:func:`tmpopt.calibration.identified.cross_validation_rmse`).

Measured on the 141 models with held-out errors of the 32 videos of
``benchmarks/bench_calibrate_matrix.py``: the checks took 43, whose held-out errors
were the solved folds' to 0.14 % (the solved folds of those 43 took 41 s of the 222 s
that all the folds took). Without the defect check, 60 were taken, one of them 15 % off
(a fold-limit candidate on a viscous video, whose residual was its linear prediction to
0.5 %: the limit's contact is a kink); without any check, the linearized errors of the
models misfitting by 40-80 noises (a bellow without the effect in the data) were up to
41 % off.
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.calibration.trajectory.solve import trajectory_nlp
from tmpopt.calibration.trajectory.trials import tracking_noise
from tmpopt.numerics.estimation import BOUND_TOLERANCE

#: The largest constraint defect at the linearized fold's point, in tracking noises.
DEFECT_NOISES = 3.0
#: The largest rms difference between the residual at the linearized fold's point and its
#: linear prediction, as a share of the prediction's rms.
PREDICTION_SHARE = 0.01


def linearized_held_out_rmse(problem, data, full, folds) -> float | None:
    """The held-out RMSE of ``folds`` [m] from ``full``'s linearization, or None where a
    fold's step fails a check (see the module docstring) and the folds must be solved.

    Parameters
    ----------
    problem : Problem
    data : Measurements
        Jump trajectories (one trial: folds of contiguous frames).
    full : ModelFit
        The fit to all the frames, with its intervals (its ``solution`` carries the
        linearization).
    folds : Folds
        Per fold, the file's rows held out.
    """
    steps = fold_steps(problem, data, full, folds)
    if steps is None:
        return None
    noise = tracking_noise(data)
    squared = []
    for held_out, checks in steps:
        if not accepted(checks, noise):
            return None
        squared.append(held_out**2)
    joined = np.concatenate(squared)
    return float(np.sqrt(np.mean(joined))) if joined.size else math.nan


def accepted(checks: dict, noise: float) -> bool:
    """Whether a fold's linearized step passes the checks of the module docstring."""
    return (
        checks["inside"]
        and checks["same_active"]
        and checks["defect"] <= DEFECT_NOISES * noise
        and checks["prediction_miss"] <= PREDICTION_SHARE
    )


def fold_steps(problem, data, full, folds) -> list[tuple[np.ndarray, dict]] | None:
    """Per fold, the held-out residuals at its linearized step [m] and the step's checks
    (``inside``, ``same_active``, ``defect`` in the NLP's units, ``prediction_miss`` as a
    share); None where ``full`` has no linearization or the data have several trials."""
    from scipy.optimize import lsq_linear

    solution = full.solution or {}
    lin = solution.get("linearization")
    if lin is None or len(solution["keys"]) != 1 or not folds.available:
        return None
    nlp = trajectory_nlp(problem, solution["effects"], solution["keys"], tracking_noise(data),
                         solution["substeps"])  # fmt: skip
    G, r, at = lin["G"], lin["residual"], lin["at"]
    w, columns, dependent = lin["w"], lin["columns"], lin["dependent"]
    lbx, ubx, lbg, ubg = lin["bounds"]
    out = []
    for held in folds.held_out:
        rows = np.concatenate([held, held])[at]
        step = lsq_linear(G[~rows], -r[~rows], bounds=(lbx[columns] - w[columns],
                          ubx[columns] - w[columns]), method="bvls")  # fmt: skip
        moved = w.copy()
        moved[columns] += step.x
        moved[dependent] += lin["sensitivity"] @ step.x
        predicted = r + G @ step.x
        residual = np.asarray(nlp.residual_fn(moved, lin["p"])[0]).ravel()[lin["fitted"]]
        g = np.asarray(nlp.pointwise.oracle(moved, lin["p"])[1]).ravel()
        checks = {
            "inside": _inside(moved, lbx, ubx, nlp, w),
            "same_active": _same_active(g, lbg, ubg, lin["active"]),
            "defect": float(np.max(np.maximum(lbg - g, g - ubg), initial=0.0)),
            "prediction_miss": math.sqrt(np.mean((residual - predicted) ** 2))
            / max(math.sqrt(np.mean(predicted**2)), np.finfo(float).tiny),
        }
        out.append((residual[rows], checks))
    return out


def _inside(moved, lbx, ubx, nlp, w) -> bool:
    """Whether the linearized fold's point lies inside the variables' bounds, with no
    release time newly at an end of its frame interval (within what the fit's event moves
    call the edge, :meth:`~tmpopt.calibration.trajectory.shooting.ShootingNLP.moved_events`)."""
    if not (np.all(moved >= lbx) and np.all(moved <= ubx)):
        return False
    for block, trial in zip(nlp.blocks, nlp.trials, strict=True):
        index = block["release"]
        edge = BOUND_TOLERANCE * float(np.min(np.diff(trial.times)))
        at_end = min(moved[index] - lbx[index], ubx[index] - moved[index]) <= edge
        was = min(w[index] - lbx[index], ubx[index] - w[index]) <= edge
        if at_end and not was:
            return False
    return True


def _same_active(g, lbg, ubg, active) -> bool:
    """Whether no inequality inactive at the full fit is violated at the point (one that
    becomes active changes the phase of the jump, which the linearization does not
    follow)."""
    inactive = np.ones(g.size, bool)
    inactive[active] = False
    inactive &= lbg < ubg
    return bool(np.all((g[inactive] >= lbg[inactive]) & (g[inactive] <= ubg[inactive])))
