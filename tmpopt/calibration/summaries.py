"""Calibration against jump summaries: air-time and clearance per row (Table 3.7).

Each row's jumps are simulated at its own release compression (``compression_m``, or the
problem's) by the event-detecting simulator (a Jacobian's or a scan's parameter sets as
one batch, :func:`tmpopt.numerics.batch.simulate_batch`), with the declared model's
parameters and the candidate effects' as the problem-file values they stand for
(:func:`tmpopt.calibration.effects.problem_updates`), and the squared residuals in
standard errors are minimised by SciPy's trust-region reflective least squares:

    min 1/2 sum_i ((airtime_i - a_i) / sa_i)^2 + ((clearance_i - c_i) / sc_i)^2

The air-time is piecewise smooth in the parameters: each branch corresponds to the lower
mass landing at another point of its oscillation, and a collocated jump (the design NLP)
keeps the branch of its start. The simulator always finds the first landing, so the fit
starts from the best of a coarse scan of each effect's parameter and the least squares
only polishes it. Derivatives are forward differences of the simulation, whose own
error (rtol 1e-10) is far below the step.

From one compression, damping and a lighter moving mass cannot be told apart (two numbers,
two explanations); from several they can.

A declared model that cannot simulate the experiment at all (the linear jumper from
0.110 m reaches full extension in flight) starts the fit from the nearest parameters at
which every jump completes: the free declared scales moved down, or the effects' moved
into their range; the fit's notes say so.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tmpopt.calibration.effects import SCALES, SUMMARIES, check_applicable, problem_updates
from tmpopt.calibration.fit import ModelFit, assess, bounded_least_squares, without_intervals
from tmpopt.calibration.layout import model_layout
from tmpopt.errors import SolveError
from tmpopt.numerics.batch import simulate_batch
from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model

#: Uncertainty of a summary without a standard deviation: one video frame at 240 frames/s
#: for the air-time, 5 mm (a fifth of the 1-inch grid of Section 3.3) for the clearance.
DEFAULT_AIRTIME_STD_S = 1 / 240
DEFAULT_CLEARANCE_STD_M = 0.005
#: Fractions of the free parameters' way towards the ends of their ranges tried for a start
#: that the simulator can jump (the first that jumps is then bisected against the last
#: that does not, to the nearest such start).
START_FRACTIONS = (0.0, 1e-3, 1e-2, 3e-2, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9)
START_BISECTIONS = 12
#: Points of the coarse scan of each effect parameter that picks the landing branch.
SCAN_POINTS = 9
#: The simulation of a fit: tight enough that its error is far below a difference step.
FIT_SETTINGS = SimulationSettings(rtol=1e-10, atol=1e-12, restart_at_kinks=True)
#: Forward-difference step, relative to a parameter's scale.
DIFFERENCE_STEP = 1e-5
#: The residual of a parameter set whose jump does not complete, in standard errors.
FAILED_RESIDUAL = 1e3
#: The note of a fit whose intervals widen if the jumps' spread is a release scatter, and
#: by how much wider they must be for it.
RELEASE_SCATTER = "if the spread of single jumps is a hand release's scatter"
RELEASE_SCATTER_WIDER = 1.1
#: The note of a fit whose declared model could not simulate the experiment.
DECLARED_CANNOT_SIMULATE = "the declared model cannot simulate this experiment"


def compressions(problem, data) -> np.ndarray:
    """Each row's release compression [m]: its ``compression_m``, or the problem's."""
    if "compression_m" in data.frame:
        return data.frame.compression_m.to_numpy()
    return np.full(len(data.frame), problem.compression_m())


def changed_problem(problem, effects, names, values):
    """The declared problem with fitted parameter values put in (as ``--write-problem``)."""
    by_name = dict(zip(names, map(float, values), strict=True))
    return problem.with_updates(problem_updates(problem, effects, by_name))


class _Jumps:
    """Air-time and clearance at every distinct compression, as functions of the
    parameter vector (cached: the least squares asks for the same point twice). The
    jumps of several parameter sets (a Jacobian's, a scan's) are simulated as one batch
    (:func:`tmpopt.numerics.batch.simulate_batch`, within 1e-11 s of the simulator's at
    :data:`FIT_SETTINGS`, far below a difference step's change)."""

    def __init__(self, problem, effects, layout, distinct):
        self.problem, self.effects, self.layout = problem, effects, layout
        self.distinct = distinct
        self._cache: dict = {}
        for c in distinct:  # each compression validated once, as the problem file's would be
            problem.with_updates({"compression": {"displacement_m": float(c)}})

    def __call__(self, values) -> tuple[np.ndarray, np.ndarray, str]:
        return self.many([values])[0]

    def many(self, value_sets) -> list[tuple[np.ndarray, np.ndarray, str]]:
        """``(airtime, clearance, message)`` of each parameter set (``message`` why a jump
        did not complete, empty when all did), the ones not cached in one batch."""
        keys = [tuple(np.round(values, 15)) for values in value_sets]
        new = {}
        for key, values in zip(keys, value_sets, strict=True):
            if key not in self._cache:
                new.setdefault(key, values)
        if new:
            self._cache.update(zip(new, self._simulate(list(new.values())), strict=True))
        return [self._cache[key] for key in keys]

    def _simulate(self, value_sets) -> list[tuple[np.ndarray, np.ndarray, str]]:
        m = self.distinct.size
        models = []
        for values in value_sets:
            candidate = changed_problem(self.problem, self.effects, self.layout.names, values)
            # One validated problem per parameter set; the compressions replace the model's
            # own (a validated problem per compression cost 11 % of a several-heights fit).
            declared = JumpModel.from_problem(candidate)
            models += [dataclasses.replace(declared, compression=float(c)) for c in self.distinct]
        jumps = simulate_batch(models, FIT_SETTINGS)
        out = []
        for j in range(len(value_sets)):
            rows = slice(j * m, (j + 1) * m)
            failed = np.flatnonzero(~jumps.success[rows])
            if failed.size:  # the simulator's own words for why (the batch has a status)
                message = simulate_model(models[j * m + failed[0]], FIT_SETTINGS).message
                out.append((np.full(m, np.nan), np.full(m, np.nan), message))
            else:
                out.append((jumps.airtime_s[rows].copy(), jumps.clearance_m[rows].copy(), ""))
        return out


def _simulable_start(jumps: _Jumps, layout) -> tuple[np.ndarray, str]:
    """The nearest parameters to the declared model at which every jump completes, and
    what stopped the declared model (empty when it jumps).

    The free declared scales move down (less stored energy), the effects' parameters
    towards the far end of their range.
    """
    values = layout.start
    scale_names = np.array([n in SCALES for n in layout.names])
    towards = np.where(layout.free, np.where(scale_names, layout.lower, layout.upper), values)
    first_failure, last_failing = "", None
    for fraction in START_FRACTIONS:
        *_, message = jumps(values + fraction * (towards - values))
        if not message:
            break
        first_failure = first_failure or message
        last_failing = fraction
    else:
        raise SolveError(
            f"{jumps.problem.name}: no start of the fit can be simulated near the declared "
            f"model (the declared jump: {first_failure}); free a declared scale "
            "(calibrate: free:) or add an effect that can take the energy"
        )
    if last_failing is None:
        return values, ""
    low, high = last_failing, fraction
    for _ in range(START_BISECTIONS):
        middle = 0.5 * (low + high)
        if jumps(values + middle * (towards - values))[2]:
            low = middle
        else:
            high = middle
    return values + high * (towards - values), first_failure


def fit_summaries(problem, data, effects=(), fit_rows=None, start=None, held=None, warm=None,
                  covariance=True):  # fmt: skip
    """Weighted least-squares fit of the simulated jump to air-times and clearances.

    Parameters
    ----------
    problem : Problem
        The declared model; its ``tmp`` design is the jumper measured.
    data : Measurements
        Jump summaries; a row is weighted by its uncertainty (``airtime_std_s``,
        ``clearance_std_m``, default :data:`DEFAULT_AIRTIME_STD_S` and
        :data:`DEFAULT_CLEARANCE_STD_M`, over the root of ``trials``).
    effects : sequence of Effect
        Those that act through the jump model's parameters.
    fit_rows : boolean array, optional
        The rows fitted; the residual is reported for every row.
    start : dict, optional
        Parameter values to try as a start besides the scan (name -> value).
    held : dict, optional
        Parameters held at a value (name -> value).
    warm : object, optional
        The ``solution`` of a fit of the same model: the only start (a fold of
        cross-validation).
    covariance : bool
        Whether to estimate the intervals (one more Jacobian); a fold of cross-validation
        needs only the residual.

    Returns
    -------
    ModelFit
        ``residual``/``model``: air-time of every row [s], then clearance [m]; ``rss`` is
        the chi-square.
    """
    effects = check_applicable(data, SUMMARIES, "a summary fit", effects)
    frame = data.frame
    n_rows = len(frame)
    rows = np.ones(n_rows, bool) if fit_rows is None else np.asarray(fit_rows, bool)
    airtime, clearance = frame.airtime_s.to_numpy(), frame.clearance_m.to_numpy()
    trials = frame["trials"].to_numpy() if "trials" in frame else np.ones(n_rows)
    sa = _spread(frame, "airtime_std_s", DEFAULT_AIRTIME_STD_S) / np.sqrt(trials)
    sc = _spread(frame, "clearance_std_m", DEFAULT_CLEARANCE_STD_M) / np.sqrt(trials)
    per_row = compressions(problem, data)
    distinct = np.unique(per_row)
    group = np.searchsorted(distinct, per_row)
    layout = model_layout(problem, effects).holding(held or {})
    jumps = _Jumps(problem, effects, layout, distinct)
    free = layout.free
    fitted = np.concatenate([rows, rows])

    def full(x):
        values = layout.start.copy()
        values[free] = x
        return values

    def standardised(values):
        a, c, message = jumps(values)
        if message:
            return np.full(2 * n_rows, FAILED_RESIDUAL)
        return np.concatenate([(a[group] - airtime) / sa, (c[group] - clearance) / sc])

    def residual(x):
        return standardised(full(x))[fitted]

    simulable, declared_message = _simulable_start(jumps, layout)
    measured = (airtime, clearance)
    if not free.any():
        return _result(layout, effects, simulable, standardised, jumps, group, measured, fitted,
                       declared_message, "nothing to fit", covariance)  # fmt: skip
    if warm is not None:
        starts = [warm["values"]]
    else:
        starts = _starts(layout, simulable, start, residual, jumps.many)

    def jacobian(x):
        return _jacobian(standardised, full(x), np.flatnonzero(free), layout, jumps.many)[fitted]

    best = _best_least_squares(residual, jacobian, layout, starts, effects)
    return _result(layout, effects, full(best.x), standardised, jumps, group, measured, fitted,
                   declared_message, best.message, covariance)  # fmt: skip


def _best_least_squares(residual, jacobian, layout, starts, effects):
    """The least-cost converged trust-region solve over the starts; SolveError if none."""
    best = None
    for x0 in starts:
        solution = bounded_least_squares(residual, jacobian, layout, x0, 1e-10, 200)
        if solution.status > 0 and (best is None or solution.cost < best.cost):
            best = solution
    if best is None:
        label = ", ".join(e.name for e in effects) or "baseline"
        raise SolveError(f"the summary fit ({label}) did not converge from any start")
    return best


def _starts(layout, simulable, start, residual, prefetch):
    """The simulable declared model, a smaller model's optimum, and the best point of a
    coarse scan of each effect parameter (others neutral), which picks the branch."""
    candidates = [simulable]
    if start:
        given = simulable.copy()
        for name, value in start.items():
            if name in layout.names:
                given[layout.index(name)] = value
        candidates.append(given)
    free = layout.free
    scan = []
    for i in np.flatnonzero(free):
        if layout.names[i] in SCALES:
            continue
        lower, upper = layout.lower[i], layout.upper[i]
        if layout.start[i] == lower == 0.0:
            # A magnitude that starts at zero (a damping, a loss): decades up to its bound.
            values = np.geomspace(upper * 1e-5, upper, SCAN_POINTS)
        else:
            values = np.linspace(lower, upper, SCAN_POINTS)
        for value in values:
            point = simulable.copy()
            point[i] = value
            scan.append(point)
    if scan:
        prefetch(scan)  # the scan's jumps in one batch
        costs = [float(np.sum(residual(point[free]) ** 2)) for point in scan]
        candidates.append(scan[int(np.argmin(costs))])
    return candidates


def _result(
    layout,
    effects,
    values,
    standardised,
    jumps,
    group,
    measured,
    fitted,
    declared_message,
    status,
    covariance=True,
):
    airtime, clearance = measured
    a, c, _ = jumps(values)
    model_values = np.concatenate([a[group], c[group]])
    z = standardised(values)
    chi2 = float(z[fitted] @ z[fitted])
    free = np.flatnonzero(layout.free)
    n = int(fitted.sum())
    if free.size and not covariance:
        identification, ci95, correlation = without_intervals(free.size)
    elif free.size:
        G = _jacobian(standardised, values, free, layout, jumps.many)[fitted]
        identification, ci95, correlation = assess(
            G, values[free], layout.lower[free], layout.upper[free], chi2, n, known_noise=True
        )
    else:
        identification, ci95, correlation = (), np.zeros(0), np.zeros((0, 0))
    notes = (f"{DECLARED_CANNOT_SIMULATE}: {declared_message}",) if declared_message else ()
    if free.size and covariance:
        names = [layout.names[i] for i in free]
        notes += release_scatter_note(G, fitted, identification, ci95, names)
    return ModelFit(
        effects=tuple(e.name for e in effects),
        names=tuple(layout.names[i] for i in free),
        units=tuple(layout.units[i] for i in free),
        roles=tuple(layout.roles[i] for i in free),
        values=values[free],
        ci95=ci95,
        identification=identification,
        starts=layout.start[free],
        lower=layout.lower[free],
        upper=layout.upper[free],
        correlation=correlation,
        residual=np.concatenate([airtime, clearance]) - model_values,
        model=model_values,
        rss=chi2,
        n=n,
        status=str(status),
        unit="s|m",
        known_noise=True,
        notes=notes,
        solution={"values": values},
    )


def release_scatter_note(G, fitted, identification, ci95, names) -> tuple[str, ...]:
    """What the intervals would be if the jumps' spread were a hand release's scatter.

    The fit takes a row's air-time and clearance errors as independent. If the spread of
    single jumps comes from where each jump was released, both move with the release (both
    rise with the compression), so the row's two standardised errors are one and the same
    (their sds, in the file, are the same release's times the two slopes): correlation 1.
    The least-squares estimate then spreads by the sandwich ``H^-1 G'SG H^-1``. On 12 bench
    files of 20 jumps from each of three compressions, C's reported interval was 0.0068
    N s/m on average and its estimates spread 0.0093 (`tmpopt plan` models it).
    """
    estimated = [i for i, v in enumerate(identification) if v == "estimated"]
    if not estimated or not fitted.any():
        return ()
    g = G[:, estimated]
    # G's rows are the fitted rows' air-times, then the same rows' clearances (one mask
    # for both): with one error per row, G'SG = (G_a + G_c)'(G_a + G_c).
    m = g.shape[0] // 2
    paired = g[:m] + g[m:]
    inverse = np.linalg.inv(g.T @ g)
    widths = 1.96 * np.sqrt(np.diag(inverse @ paired.T @ paired @ inverse))
    wider = [
        f"{names[i]} +- {w:.3g} (not +- {ci95[i]:.3g})"
        for i, w in zip(estimated, widths, strict=True)
        if w > RELEASE_SCATTER_WIDER * ci95[i]
    ]
    if not wider:
        return ()
    return (
        f"{RELEASE_SCATTER}: a row's air-time and clearance errors then move together, and "
        f"the 95 % half-widths are {', '.join(wider)}; the intervals above take them as "
        "independent",
    )


def _moved(values, i, step, direction, layout) -> np.ndarray:
    """``values`` with entry ``i`` moved by ``direction`` steps, inside its bounds."""
    moved = values.copy()
    moved[i] = np.clip(values[i] + direction * step, layout.lower[i], layout.upper[i])
    return moved


def _jacobian(standardised, values, free, layout, prefetch) -> np.ndarray:
    """Derivatives of the standardised residuals by the free parameters, on the landing
    branch of the fit.

    Forward and backward differences are taken per residual. Where one side's jump does
    not complete (the model's domain ends there), the other is used; where they
    disagree, a step has crossed to another landing branch (the air-time jumps by a
    bellow oscillation), and the smaller one, that of the fit's own branch, is kept: the
    larger would claim a precision the data do not have. ``prefetch`` simulates every
    moved parameter set at once (one batch) before the differences are taken.
    """
    steps = {i: DIFFERENCE_STEP * max(abs(values[i]), 1e-3) for i in free}
    prefetch([values, *(_moved(values, i, steps[i], d, layout) for i in free for d in (1.0, -1.0))])
    base = standardised(values)
    columns = []
    for i in free:
        slopes = []
        for direction in (1.0, -1.0):
            moved = _moved(values, i, steps[i], direction, layout)
            if moved[i] == values[i]:
                continue
            shifted = standardised(moved)
            if np.all(shifted == FAILED_RESIDUAL):
                continue
            slopes.append((shifted - base) / (moved[i] - values[i]))
        if not slopes:
            columns.append(np.zeros_like(base))
            continue
        stacked = np.vstack(slopes)
        columns.append(stacked[np.argmin(np.abs(stacked), axis=0), np.arange(base.size)])
    return np.column_stack(columns)


def _spread(frame, column: str, default: float) -> np.ndarray:
    if column not in frame:
        return np.full(len(frame), default)
    values = frame[column].to_numpy()
    return np.where(values > 0, values, default)
