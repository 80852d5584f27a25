"""Calibration against a compression tester's log (Section 3.1): an algebraic fit.

The bellow's force at each sample is the force law at the measured compression, plus the
candidate effects' terms at the measured rate. The load cell is not always tared: a
constant force offset ``force_offset_N`` is always estimated. A zero offset of the
displacement, ``displacement_offset_m`` (the true compression is the logged one minus
it), looks much like a changed rest angle and is estimated only when the problem asks
(``calibrate: {nuisance: [displacement_offset]}``).

The model is algebraic in its parameters, so the fit is a bounded nonlinear least-squares
problem: SciPy's trust-region reflective method on the residual and its exact Jacobian,
both one CasADi function mapped over the samples (built once per model and data length;
the measured values, the fitted samples and the start are inputs, never a reason to
rebuild). Such a fit has converged when it has reached the precision of its data; a fit
that has not is retried from other starts before it is reported failed.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from tmpopt.calibration.effects import CYCLES, LIBRARY, SCALES, check_applicable, fitted_crease
from tmpopt.calibration.fit import ModelFit, assess, bounded_least_squares
from tmpopt.calibration.layout import NUISANCE, ParameterLayout, Slot, effect_slices, model_layout
from tmpopt.calibration.trajectory.shooting import noise_floor
from tmpopt.errors import DataError, SolveError
from tmpopt.model import forcelaw

#: Evaluations of the residual before a start counts as failed.
MAX_EVALUATIONS = 300
#: Other starts of the declared scales tried when the first does not converge.
RETRY_SCALES = (0.5, 2.0, 0.2, 5.0)


def nuisance_slots(problem, data) -> list[Slot]:
    """The bench's nuisances of a tester log: the load cell's zero, and the crosshead's
    when the problem asks for it."""
    force = data.frame.force_N.to_numpy()
    span = float(np.ptp(force)) + 1.0
    slots = [Slot("force_offset_N", "N", -span, span, 0.0, NUISANCE)]
    if "displacement_offset" in problem.calibrate.nuisance:
        stroke = float(np.ptp(data.frame.displacement_m))
        slots.append(Slot("displacement_offset_m", "m", -0.5 * stroke, 0.5 * stroke, 0.0, NUISANCE))
    return slots


class _TesterModel:
    """The force at one sample as a CasADi function of the full parameter vector."""

    def __init__(self, problem, effect_names: tuple[str, ...], nuisances: tuple[str, ...]):
        effects = [LIBRARY[n] for n in effect_names]
        base = model_layout(problem, effects)
        geometry, crease = problem.geometry(), problem.crease_model()
        n_q = len(base) + len(nuisances)
        p = ca.SX.sym("p", n_q)
        u, rate = ca.SX.sym("u"), ca.SX.sym("rate")
        slices = effect_slices(base, effects)
        scaled = fitted_crease(crease, p, effects, slices)
        offsets = dict(
            zip(nuisances, (p[len(base) + i] for i in range(len(nuisances))), strict=True)
        )
        true_u = u - offsets.get("displacement_offset_m", 0.0)
        # fmax/fmin keep s inside (0, 1) while a rest-angle shift is being explored.
        s = ca.fmin(
            ca.fmax(ca.sin(scaled.theta_M0) - true_u / (geometry.N * geometry.d), 1e-3), 1 - 1e-9
        )
        elastic = forcelaw.ForceLaw(geometry, scaled).force(s)
        force = elastic
        for effect, where in zip(effects, slices, strict=True):
            force = force + effect.force_term(p[where], elastic, -rate, -ca.sign(rate))
        force = force + offsets.get("force_offset_N", 0.0)
        self.function = ca.Function("tester", [u, rate, p], [force, ca.jacobian(force, p)])

    @functools.lru_cache(maxsize=8)  # noqa: B019 - one per data length, per model
    def mapped(self, n: int) -> ca.Function:
        return self.function.map(n, "serial")


@functools.lru_cache(maxsize=32)
def _model(problem, effect_names, nuisances) -> _TesterModel:
    return _TesterModel(problem, effect_names, nuisances)


def fit_cycles(problem, data, effects=(), fit_rows=None, start=None, held=None) -> ModelFit:
    """Least-squares fit of the crease scales, the effects' parameters and the load cell's
    zero (and the crosshead's, if asked) to tester cycles.

    Parameters
    ----------
    problem : Problem
    data : Measurements
        Tester cycles.
    effects : sequence of Effect
    fit_rows : boolean array, optional
        The samples fitted (default all); the residual is reported at every sample.
    start : dict, optional
        Parameter values to start from (name -> value), e.g. a smaller model's optimum.
    held : dict, optional
        Parameters held at a value (name -> value).

    Raises
    ------
    DataError
        When the data are not tester cycles or compress beyond the model's domain.
    SolveError
        When no start converges.
    """
    effects = check_applicable(data, CYCLES, "a tester-cycle fit", effects)
    frame = data.frame
    u, measured = frame.displacement_m.to_numpy(), frame.force_N.to_numpy()
    rate = data.compression_rate_m_s
    geometry, crease = problem.geometry(), problem.crease_model()
    flat = geometry.N * geometry.d * math.sin(crease.theta_M0)
    if u.max() >= flat:
        raise DataError(
            f"{data.path}: the data compress the bellow by up to {u.max() * 1e3:.1f} mm, beyond "
            f"folding flat for the problem's design ({flat * 1e3:.1f} mm)"
        )
    extra = nuisance_slots(problem, data)
    layout = model_layout(problem, effects).with_slots(extra).holding(held or {})
    model = _model(problem, tuple(e.name for e in effects), tuple(s.name for s in extra))
    evaluate = model.mapped(len(u))
    rows = np.ones(len(u), bool) if fit_rows is None else np.asarray(fit_rows, bool)
    free = layout.free
    noise = _noise(data) or 0.01

    def full(x):
        values = layout.start.copy()
        values[free] = x
        return values

    def outputs(x):
        force, jacobian = evaluate(u, rate, full(x))
        # map() lays each sample's 1 x k Jacobian side by side.
        return np.asarray(force).ravel(), np.asarray(jacobian).reshape(len(u), len(layout))

    def residual(x):
        return (measured - outputs(x)[0])[rows] / noise

    def jacobian(x):
        return -outputs(x)[1][rows][:, free] / noise

    if not free.any():
        return _result(
            layout, effects, full(np.zeros(0)), outputs, measured, rows, "nothing to fit"
        )
    solution = _least_squares(residual, jacobian, layout, start)
    return _result(layout, effects, full(solution.x), outputs, measured, rows, solution.message)


def _least_squares(residual, jacobian, layout: ParameterLayout, start):
    """The first start from which SciPy's trust-region least squares converges, within
    the layout's bounds; SolveError when none does."""
    for x0 in _starts(layout, start):
        solution = bounded_least_squares(residual, jacobian, layout, x0, 1e-12, MAX_EVALUATIONS)
        if solution.status > 0:
            return solution
    label = ", ".join(layout.names)
    raise SolveError(f"the calibration fit ({label}) did not converge from any start")


def _starts(layout: ParameterLayout, start):
    """The neutral start (or a smaller model's optimum), then other declared scales."""
    first = layout.start.copy()
    for name, value in (start or {}).items():
        if name in layout.names:
            first[layout.index(name)] = value
    yield first
    for scale in RETRY_SCALES:
        other = first.copy()
        for name in SCALES:
            other[layout.index(name)] = scale
        yield other


def _noise(data) -> float:
    estimates = [
        noise_floor(part.force_N.to_numpy())
        for _, part in data.frame.groupby("cycle", sort=False)
        if len(part) > 3
    ]
    finite = [e for e in estimates if math.isfinite(e) and e > 0]
    return float(np.median(finite)) if finite else 0.0


def _result(layout, effects, values, outputs, measured, rows, status) -> ModelFit:
    force, jacobian = outputs(values[layout.free])
    residual = measured - force
    free = np.flatnonzero(layout.free)
    fitted = layout.slots
    rss = float(residual[rows] @ residual[rows])
    n = int(rows.sum())
    G = -jacobian[rows][:, free]
    identification, ci95, correlation = assess(
        G, values[free], layout.lower[free], layout.upper[free], rss, n
    )
    notes = []
    negative = measured[measured < 0]
    if negative.size:
        notes.append(
            f"{negative.size} of {measured.size} forces read below zero (down to "
            f"{negative.min():.4g} N): an untared load cell or noise, fitted with the force "
            "offset"
        )
    return ModelFit(
        effects=tuple(e.name for e in effects),
        names=tuple(fitted[i].name for i in free),
        units=tuple(fitted[i].unit for i in free),
        roles=tuple(fitted[i].role for i in free),
        values=values[free],
        ci95=ci95,
        identification=identification,
        starts=layout.start[free],
        lower=layout.lower[free],
        upper=layout.upper[free],
        correlation=correlation,
        residual=residual,
        model=force,
        rss=rss,
        n=n,
        status=str(status),
        unit="N",
        notes=tuple(notes),
        # A fold of cross-validation starts from these values (CyclesFitter.fit).
        solution=dict(zip((fitted[i].name for i in free), map(float, values[free]), strict=True)),
    )


def predicted_force(problem, effects, values, u, rate) -> np.ndarray:
    """The model's force [N] at compressions ``u`` [m] and compression rates ``rate``
    [m/s], with no load-cell offset: what a tester log of the model would read.

    ``values`` is the full parameter vector of :func:`~tmpopt.calibration.layout.
    model_layout` for ``effects`` (scales, then the effects' parameters).
    """
    model = _model(problem, tuple(e.name for e in effects), ("force_offset_N",))
    force, _ = model.mapped(len(u))(u, rate, np.append(np.asarray(values, float), 0.0))
    return np.asarray(force).ravel()
