"""Calibration against tracked jump trajectories, as a camera records them.

A video's clock is the camera's: there are frames at rest before the release, the release
falls between two frames, the tracked points are markers a few millimetres off the
masses, frames drop, and the tracking noise puts a resting mass below the ground and a
fully extended bellow beyond N d. Each trial's release time, release height and the two
markers' offsets are therefore nuisance parameters, estimated with the model's (the NLP
is :mod:`tmpopt.calibration.trajectory.shooting`); frames after the landing are outside the model.

Nuisance names, per trial j (numbered in the file's order): ``release_time_trial_{j}``
[s, the file's clock], ``release_height_trial_{j}`` [m], ``y1_offset_trial_{j}``,
``y2_offset_trial_{j}`` [m].
"""

from __future__ import annotations

import math

import numpy as np

from tmpopt.calibration.effects import TRAJECTORIES, check_applicable
from tmpopt.calibration.fit import ModelFit, assess, without_intervals
from tmpopt.calibration.layout import NUISANCE, ParameterLayout, Slot
from tmpopt.calibration.trajectory.solve import (
    MODEL_MISTIMES,
    frames_for,
    jump_dynamics,
    solve_from_start,
)
from tmpopt.calibration.trajectory.trials import Trial, check_limits, tracking_noise, trials_of
from tmpopt.errors import SolveError
from tmpopt.numerics.estimation import as_scipy_sparse, total_jacobian

#: A fit that moved the model's parameters and misfits by more than this many noise
#: levels (rms) gets two more passes (see ``best_of_starts``).
SECOND_PASS_NOISES = 1.2
#: The label of a fold's start from the full fit's solution.
FULL_FIT = "the full fit"
#: A candidate's start from the model it extends (the selection's forward rounds).
SMALLER_FIT = "the smaller model's fit"
#: A model's start from one with an effect more (backward elimination): tried first, then
#: the usual starts, and the best kept.
LARGER_FIT = "the larger model's fit"
#: The warm starts after which no other start is tried once they converge.
FINAL_WARM_STARTS = (FULL_FIT, SMALLER_FIT)


def fit_trajectories(
    problem,
    data,
    effects=(),
    fit_rows=None,
    covariance: bool = True,
    start=None,
    held=None,
    warm=None,
) -> ModelFit:
    """Least-squares fit of the jump model and the bench's nuisances to trajectories.

    Parameters
    ----------
    problem : Problem
        The declared model; its ``compression:`` is the first guess of every release
        height.
    data : Measurements
        Jump trajectories.
    effects : sequence of Effect
    fit_rows : boolean array, optional
        The frames fitted (default all up to each landing); a trial none of whose frames
        is fitted is predicted from its measured rest heights.
    covariance : bool
        Compute the intervals (cross-validation folds skip them).
    start : dict, optional
        Parameter values of a smaller model (name -> value), tried first.
    held : dict, optional
        Model parameters held at a value (name -> value), e.g. ones not identified.
    warm : object, optional
        The ``solution`` of a fit of the same data: of the same model (a fold starts from
        it, its events already placed, not from a simulation), or of a model with an
        effect less or more (tried first, :func:`extended_start`).

    Raises
    ------
    DataError, SolveError
    """
    effects = check_applicable(data, TRAJECTORIES, "a trajectory fit", effects)
    dynamics = jump_dynamics(problem, tuple(e.name for e in effects))
    layout = dynamics.layout.holding(held or {})
    frame = data.frame
    n_rows = len(frame)
    rows = np.ones(n_rows, bool) if fit_rows is None else np.asarray(fit_rows, bool)
    noise = tracking_noise(data)
    declared_h0 = (
        float(problem.geometry().N * problem.geometry().d)
        * math.sin(problem.crease_model().theta_M0)
        - problem.compression_m()
    )
    trials = [Trial(data, index, noise, declared_h0) for index in trials_of(data)]
    check_limits(data, trials, dynamics.full_height)
    starts = _starts(layout, effects, start, warm, held)
    best = best_of_starts(problem, effects, dynamics, layout, trials, rows, noise, starts)
    return _result(best, layout, effects, trials, rows, n_rows, noise, covariance)


def _starts(layout, effects, start, warm, held) -> list[tuple[str, object]]:
    """The starts of a fit, in the order they are tried, each with its label: a warm
    start (the full fit's, a smaller or a larger model's solution), a smaller model's
    optimum, the declared model, and the measured heights (a tuple: nodes on the data,
    tried only when no model start converged)."""
    starts = []
    if start:
        q0 = [start.get(n, v) for n, v in zip(layout.names, layout.start, strict=True)]
        starts.append(("the smaller model's optimum", np.clip(q0, layout.lower, layout.upper)))
    starts.append(("the declared model", layout.start))
    # Nodes on the measured heights keep the iterates near the data, the usual strength of
    # multiple shooting, where a misfitting model's own jump can lead into a wrong basin.
    starts.append(("the measured heights", ("data", layout.start)))
    names = tuple(e.name for e in effects)
    if warm is not None and warm["effects"] == names and not held:
        starts.insert(0, (FULL_FIT, {**warm, "fold": True}))
    elif warm is not None and set(warm["effects"]) < set(names) and not held:
        starts.insert(0, (SMALLER_FIT, extended_start(warm, names, layout)))
    elif warm is not None and set(warm["effects"]) > set(names) and not held:
        # Backward elimination: where the dropped effect sits at its null value, the larger
        # model's solution is this model's optimum already (measured: a light jumper's
        # video fitted to the noise by distributed mass with C at 0, whose model without
        # the damping, refitted from cold, ended at 18 mm and kept the damping).
        starts.insert(0, (LARGER_FIT, extended_start(warm, names, layout)))
    return starts


def extended_start(smaller: dict, names: tuple[str, ...], layout) -> dict:
    """The ``solution`` of a model with other effects as a warm start of this one: its
    trajectory, nuisances, events and multipliers as they are, the parameters it shares
    with this model at its values, the added effects' at their starts (every effect of the
    library starts at its null value, where the two models' jumps are the same), a dropped
    effect's left out (the same jump where it sat at its null value)."""
    old = smaller["names"]
    n_old = len(old)

    def widened(vector, fill):
        q = np.array([vector[old.index(n)] if n in old else f
                      for n, f in zip(layout.names, fill, strict=True)])  # fmt: skip
        return np.concatenate([q, vector[n_old:]])

    return {
        **smaller,
        "effects": names,
        "names": layout.names,
        "w": widened(smaller["w"], layout.start),
        "lam_x": widened(smaller["lam_x"], np.zeros(len(layout.names))),
        # A candidate's own fit, not a fold: its events may move as a cold start's do.
        "mistimed": False,
    }


def best_of_starts(problem, effects, dynamics, layout, trials, rows, noise, starts):
    """The best converged solve of the starts; SolveError naming every failure if none."""
    failures, best = [], None
    for label, q in starts:
        if best is not None and isinstance(q, tuple):
            break  # the measured heights are a fallback when no model start converged
        # The measured heights are the last start: if it is tried, every model start
        # failed, so its solves get the patience a misfitting model needs. Not a fold of
        # cross-validation (started from the full fit): a fold that fails is a NaN held-out
        # error, and its patient solves took 18 s of a 40 s selection (measured: a fold
        # limit candidate's fold on a wide bellow's video, 3000 iterations to no optimum).
        patient = isinstance(q, tuple) and not any(label == FULL_FIT for label, _ in starts)
        try:
            solved = solve_from_start(
                problem, effects, dynamics, layout, trials, rows, noise, q, patient
            )
        except SolveError as exc:
            failures.append(f"from {label}: {exc}")
            continue
        if best is None or solved[0] < best[0]:
            best = solved
        if isinstance(q, dict) and label in FINAL_WARM_STARTS:
            break  # a warm start that converged: the fold starts where the full fit ended
    if best is None:
        label = ", ".join(e.name for e in effects) or "baseline"
        raise SolveError(f"the trajectory fit ({label}) did not converge: " + "; ".join(failures))
    q_start = next(q for _, q in starts if isinstance(q, np.ndarray))
    warm = any(label in FINAL_WARM_STARTS for label, _ in starts)
    if not warm and _worth_a_second_pass(best, q_start, trials, rows):
        # The nuisances were placed with the model at its start; a fit that moved the
        # model's parameters and still misfits may owe it to that placement (measured: a
        # wide bellow's video with a 3 deg rest-angle shift fitted to 1.2 mm rms from the
        # declared model, to 0.50 mm, the noise, from the model's own jump at that
        # optimum), or to the side of the start it went to (another seed of the same video:
        # the shift fitted as -2.1 deg at 17 mm rms; the truth is +3 deg). Two more
        # passes: from the model's own jump at its optimum, and with the moved parameters
        # reflected about their start.
        q_fit = best[2][: best[1].n_q]
        tried = [q for _, q in starts if isinstance(q, np.ndarray)]
        for q in (q_fit, 2 * q_start - q_fit):
            q = np.clip(q, layout.lower, layout.upper)
            if any(np.array_equal(q, t) for t in tried):
                # A start already solved, to the bit (an effect moved off its bound at 0
                # reflects back onto it): the same solve again, a whole fit's time.
                continue
            tried.append(q)
            try:
                again = solve_from_start(problem, effects, dynamics, layout, trials, rows, noise, q)
            except SolveError:
                continue
            if again[0] < best[0]:
                best = again
    return best


def _worth_a_second_pass(best, q_start, trials, rows) -> bool:
    """Whether a converged fit moved the model's parameters from ``q_start`` and misfits
    the data by more than :data:`SECOND_PASS_NOISES` of the noise."""
    f, nlp, w = best[0], best[1], best[2]
    if nlp.n_q == 0 or np.allclose(w[: nlp.n_q], q_start, rtol=1e-3, atol=1e-6):
        return False
    fitted = 2 * sum(float(frames_for(t, rows)["weight"].sum()) for t in trials)
    return fitted > 0 and math.sqrt(2 * f / fitted) > SECOND_PASS_NOISES


def _result(solved, layout, effects, trials, rows, n_rows, noise, covariance) -> ModelFit:
    """The ModelFit of a solved trajectory NLP: residuals by row of the file, the free
    model parameters and each fitted trial's nuisances, and their intervals."""
    _, nlp, w, p, bounds, status, (lam_x, lam_g), edge_notes = solved
    # The Jacobian stays CasADi's sparse matrix: made dense, it and its conversion back to
    # sparse took 1.2 s of a 300-frame video's 12.5 s of fits (measured in one process).
    r_fit, J = nlp.residual_fn(w, p)
    r_fit = np.asarray(r_fit).ravel()
    at = _value_rows(trials, n_rows)
    residual, fitted, measured_by_row = _by_row(r_fit, at, trials, rows, n_rows)
    columns, fit_layout = _fitted_columns(nlp, layout, trials, rows, w, bounds[0], bounds[1])
    values = w[columns]
    rss = float(r_fit[fitted] @ r_fit[fitted])
    n = int(fitted.sum())
    linearization = None
    if covariance:
        identification, ci95, correlation, linearization = _intervals(
            nlp, w, p, J, bounds, fitted, columns, fit_layout, values, rss, n
        )
        linearization.update(residual=r_fit[fitted], at=at[fitted], fitted=fitted)
    else:
        identification, ci95, correlation = without_intervals(len(values))
    notes = _limit_notes(trials, nlp, w) + tuple(edge_notes)
    return ModelFit(
        effects=tuple(e.name for e in effects),
        names=fit_layout.names,
        units=fit_layout.units,
        roles=fit_layout.roles,
        values=values,
        ci95=ci95,
        identification=identification,
        starts=fit_layout.start,
        lower=fit_layout.lower,
        upper=fit_layout.upper,
        correlation=correlation,
        residual=residual,
        model=measured_by_row - residual,
        rss=rss,
        n=n,
        status=status,
        unit="m",
        notes=notes,
        solution={
            "effects": tuple(e.name for e in effects),
            "names": layout.names,
            # A fit that ends with an event on the edge of its frame interval: a fold
            # started from it does not move the event again (the same edge, refitted).
            "mistimed": any(n.startswith(MODEL_MISTIMES) for n in edge_notes),
            "keys": tuple(t.key for t in nlp.trials),
            "substeps": nlp.substeps,
            "w": w,
            "lam_x": lam_x,
            "lam_g": lam_g,
            # The fit's first-order response to its parameters (_intervals), with its
            # fitted residuals, their entries of the file's values and which of the NLP's
            # residuals they are: for the held-out errors of the folds
            # (tmpopt.calibration.trajectory.held_out); a full fit's only.
            "linearization": linearization,
        },
    )


def _by_row(r_fit, at, trials, rows, n_rows):
    """The fitted residual laid out by the file's rows (y1 rows, then y2 rows; NaN after
    each landing), which of its entries were fitted, and the measured heights likewise
    (``at``: :func:`_value_rows`)."""
    residual = np.full(2 * n_rows, np.nan)
    residual[at] = r_fit
    fitted = np.concatenate([rows, rows])[at]
    measured = np.concatenate(
        [np.concatenate([t.y1 for t in trials]), np.concatenate([t.y2 for t in trials])]
    )
    order = np.concatenate([t.index for t in trials])
    measured_by_row = np.empty(2 * n_rows)
    measured_by_row[order] = measured[:n_rows]
    measured_by_row[n_rows + order] = measured[n_rows:]
    return residual, fitted, measured_by_row


def _fitted_columns(nlp, layout, trials, rows, w, lbx, ubx):
    """The NLP variables reported as parameters: the free model parameters, then each
    fitted trial's nuisances; and their layout."""
    free = [i for i in range(nlp.n_q) if layout.free[i]]
    columns, slots = list(free), [layout.slots[i] for i in free]
    for j, (block, trial) in enumerate(zip(nlp.blocks, trials, strict=True)):
        if not rows[trial.index].any():
            continue
        for name, key, unit, lo, hi in (
            ("release_time", "release", "s", lbx[block["release"]], ubx[block["release"]]),
            ("release_height", "h0", "m", 0.0, math.inf),
            ("y1_offset", "off1", "m", -math.inf, math.inf),
            ("y2_offset", "off2", "m", -math.inf, math.inf),
        ):
            index = block[key]
            columns.append(index)
            slots.append(Slot(f"{name}_trial_{j}", unit, lo, hi, float(w[index]), NUISANCE))
    return columns, ParameterLayout(tuple(slots))


def _intervals(nlp, w, p, J, bounds, fitted, columns, fit_layout, values, rss, n):
    """Identification, 95 % intervals and correlations of the reported parameters, with
    the other variables eliminated through the active constraints (total Jacobian); and
    the fit's linearization: the total Jacobian ``G`` of the fitted residuals, the
    dependent variables' ``sensitivity`` to the parameters, which variables those are,
    the point, the data and the bounds (for :mod:`tmpopt.calibration.trajectory.held_out`)."""
    lbx, ubx, lbg, ubg = bounds
    g, A = nlp.constraint_jacobian(w, p)
    g = np.asarray(g).ravel()
    active = np.flatnonzero((np.abs(g - lbg) < 1e-7) | (np.abs(g - ubg) < 1e-7))
    dependent = np.setdiff1d(np.flatnonzero(lbx < ubx), columns)
    G, sensitivity = total_jacobian(
        as_scipy_sparse(J)[np.flatnonzero(fitted)], as_scipy_sparse(A)[active], columns,
        dependent, with_sensitivity=True,
    )  # fmt: skip
    linearization = {
        "G": G, "sensitivity": sensitivity, "columns": np.asarray(columns), "dependent": dependent,
        "w": w, "p": np.asarray(p).ravel(), "bounds": bounds, "active": active,
    }  # fmt: skip
    return (*assess(G, values, fit_layout.lower, fit_layout.upper, rss, n), linearization)


def _value_rows(trials, n_rows) -> np.ndarray:
    """The entry of the file's values (y1 rows, then y2 rows) that each residual of the
    NLP is (its order: per trial, y1 then y2 up to the landing)."""
    return np.concatenate([
        np.concatenate([t.index[: t.end], n_rows + t.index[: t.end]]) for t in trials
    ])  # fmt: skip


def _limit_notes(trials, nlp, w) -> tuple[str, ...]:
    """How many measured heights lie beyond a physical limit, and by how much."""
    full = nlp.dynamics.full_height
    notes = []
    below = np.concatenate([t.y1 for t in trials])
    low = below[below < 0]
    if low.size:
        notes.append(
            f"{low.size} of {below.size} lower-marker heights read below the ground (down to "
            f"{low.min() * 1e3:.2f} mm): tracking noise, fitted as measured"
        )
    heights = []
    for block, trial in zip(nlp.blocks, trials, strict=True):
        offset = w[block["off2"]] - w[block["off1"]]
        heights.append(trial.y2 - trial.y1 - offset)
    heights = np.concatenate(heights)
    beyond = heights[heights > full]
    if beyond.size:
        notes.append(
            f"{beyond.size} of {heights.size} measured bellow heights (less the marker "
            f"offsets) lie beyond full extension N d = {full * 1e3:.1f} mm, by up to "
            f"{(beyond.max() - full) * 1e3:.2f} mm: tracking noise, fitted as measured"
        )
    return tuple(notes)
