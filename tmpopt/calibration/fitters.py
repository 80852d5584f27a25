"""One fitter per data kind, behind one protocol.

Everything that differs between tester cycles, jump trajectories and jump summaries is
here, once: how the model is fitted, how a per-row mask maps onto the fitted values, how
the data are split for cross-validation, how the residual is read and tested for
whiteness, what the error is called, and how ``residuals.csv`` is laid out. The
selection (:mod:`tmpopt.calibration.selection`) and the report only ask the fitter of
their data (:func:`fitter_for`). Adding a data kind is one fitter class.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from tmpopt.calibration import residuals
from tmpopt.calibration.effects import CYCLES, SUMMARIES, TRAJECTORIES
from tmpopt.calibration.fit import unfitted

#: Contiguous blocks a single cycle or trial is split into for cross-validation.
BLOCKS = 5


@dataclass(frozen=True)
class Folds:
    """The cross-validation of a data set: per fold the rows held out, or why there is none."""

    held_out: tuple[np.ndarray, ...]
    description: str

    @property
    def available(self) -> bool:
        return bool(self.held_out)


class Fitter:
    """The protocol: override every method of this base for a new data kind."""

    kind: str
    label: str  # the data kind's name in calibration.json
    unit: str  # the unit of its errors, as printed
    group_column: str | None
    #: Whether :meth:`fit` can start from the ``solution`` of a smaller model (one with
    #: fewer effects) passed as ``warm``: the selection then starts each candidate there.
    nested_warm_start = False

    def fit(self, problem, data, effects=(), *, fit_rows=None, covariance=True, start=None,
            held=None, warm=None):  # fmt: skip
        """A :class:`tmpopt.calibration.fit.ModelFit` of the model plus ``effects``.

        ``fit_rows`` masks the rows fitted; ``covariance`` asks for intervals; ``start``
        gives parameter values to start from (name -> value), ``held`` parameters to
        hold; ``warm`` is the ``solution`` of a fit of the same model and data (a
        fold of cross-validation starts from it) or, where :attr:`nested_warm_start`,
        of a model with fewer effects.
        """
        raise NotImplementedError

    def value_rows(self, data, rows: np.ndarray) -> np.ndarray:
        """A per-row mask as a mask of the fitted values."""
        return np.concatenate([rows, rows])

    def unfitted(self, data, note: str):
        """The :func:`~tmpopt.calibration.fit.unfitted` model of these data."""
        n_values = int(self.value_rows(data, np.ones(len(data.frame), bool)).size)
        return unfitted(n_values, self.unit, self.kind == SUMMARIES, note)

    def folds(self, data) -> Folds:
        """Leave one cycle or trial out; with one only, contiguous blocks of it."""
        frame = data.frame
        groups = data.groups
        if len(groups) >= 2:
            return Folds(
                tuple((frame[self.group_column] == g).to_numpy() for g in groups),
                f"leave one {self.group_column} out ({len(groups)} folds)",
            )
        n = len(frame)
        if n < 4 * BLOCKS:
            return Folds((), f"n/a: one {self.group_column} of {n} rows is too short to split")
        order = np.argsort(frame.time_s.to_numpy(), kind="stable")
        held = []
        for block in np.array_split(order, BLOCKS):
            mask = np.zeros(n, bool)
            mask[block] = True
            held.append(mask)
        return Folds(
            tuple(held),
            f"one {self.group_column} only: leave one of {BLOCKS} contiguous blocks out",
        )

    def linearized_held_out(self, problem, data, full, folds) -> float | None:
        """The held-out RMSE of ``folds`` from the full fit's linearization where it is
        checked to hold, or None: then every fold is fitted (the default)."""
        return None

    def report(self, data, residual) -> dict:
        """:mod:`tmpopt.calibration.residuals` statistics of a residual."""
        raise NotImplementedError

    def whiteness(self, data, fit) -> tuple[bool, str]:
        """Whether a fit's residual looks like measurement noise, and the test that says so:
        Ljung-Box on each cycle's or trial's series, Bonferroni-combined."""
        series = []
        n_rows = len(data.frame)
        offsets = (0, n_rows) if fit.residual.size == 2 * n_rows else (0,)
        for group in data.groups:
            rows = np.flatnonzero((data.frame[self.group_column] == group).to_numpy())
            rows = rows[np.argsort(data.frame.time_s.to_numpy()[rows], kind="stable")]
            for offset in offsets:
                r = fit.residual[rows + offset]
                series.append(r[np.isfinite(r)])
        return residuals.whiteness(series)

    def error(self, data, fit):
        """The fit's RMSE in the data's unit."""
        return fit.rmse

    def error_text(self, error) -> str:
        """An error of :meth:`error` as text."""
        return f"{error:.4g} {self.unit}"

    def residuals_frame(self, data, columns: dict) -> pd.DataFrame:
        """``residuals.csv``: the data with the models' values and residuals beside them."""
        raise NotImplementedError


class CyclesFitter(Fitter):
    """Tester cycles (:mod:`tmpopt.calibration.cycles`)."""

    kind, label, unit, group_column = CYCLES, "cycles", "N", "cycle"

    def fit(self, problem, data, effects=(), *, fit_rows=None, covariance=True, start=None,
            held=None, warm=None):  # fmt: skip
        from tmpopt.calibration.cycles import fit_cycles

        # ``warm`` is the full fit's values (a fold of cross-validation): the fold starts
        # there, so that a parameter its rows do not inform stays where the full data put
        # it instead of being moved to fit the noise of the rows kept.
        start = {**(warm or {}), **(start or {})}
        return fit_cycles(problem, data, effects, fit_rows, start=start, held=held)

    def value_rows(self, data, rows):
        return rows

    def report(self, data, residual):
        return residuals.cycles_report(data, residual)

    def residuals_frame(self, data, columns):
        return data.frame.assign(**columns)


class TrajectoriesFitter(Fitter):
    """Jump trajectories (:mod:`tmpopt.calibration.trajectory.fit`)."""

    kind, label, unit, group_column = TRAJECTORIES, "trajectory", "m", "trial"
    nested_warm_start = True

    def fit(self, problem, data, effects=(), *, fit_rows=None, covariance=True, start=None,
            held=None, warm=None):  # fmt: skip
        from tmpopt.calibration.trajectory.fit import fit_trajectories

        return fit_trajectories(problem, data, effects, fit_rows, covariance, start, held, warm)

    def linearized_held_out(self, problem, data, full, folds):
        from tmpopt.calibration.trajectory.held_out import linearized_held_out_rmse

        return linearized_held_out_rmse(problem, data, full, folds)

    def report(self, data, residual):
        return residuals.trajectories_report(data, residual)

    def residuals_frame(self, data, columns):
        return _two_quantities(data, ("y1_m", "y2_m"), columns)


class SummariesFitter(Fitter):
    """Jump summaries (:mod:`tmpopt.calibration.summaries`)."""

    kind, label, unit, group_column = SUMMARIES, "jumps", "s, m", "trial"

    def fit(self, problem, data, effects=(), *, fit_rows=None, covariance=True, start=None,
            held=None, warm=None):  # fmt: skip
        from tmpopt.calibration.summaries import fit_summaries

        return fit_summaries(problem, data, effects, fit_rows, start=start, held=held,
                             warm=warm, covariance=covariance)  # fmt: skip

    def folds(self, data):
        n = len(data.frame)
        if n < 2:
            return Folds((), "n/a: one row of summaries cannot be split")
        return Folds(tuple(np.arange(n) == i for i in range(n)), f"leave one row out ({n} folds)")

    def report(self, data, residual):
        return residuals.summaries_report(data, residual)

    def whiteness(self, data, fit):
        """Summaries have no time series: the chi-square of the residuals in standard
        errors."""
        return residuals.chi_square(fit.rss, fit.n - fit.k)

    def error(self, data, fit):
        report = self.report(data, fit.residual)
        return {"airtime_s": report["rmse_airtime_s"], "clearance_m": report["rmse_clearance_m"]}

    def error_text(self, error):
        return f"{error['airtime_s'] * 1e3:.2f} ms, {error['clearance_m'] * 1e3:.2f} mm"

    def residuals_frame(self, data, columns):
        return _two_quantities(data, ("airtime_s", "clearance_m"), columns)


def _two_quantities(data, quantities, columns) -> pd.DataFrame:
    n = len(data.frame)
    frame = data.frame.reset_index(drop=True)
    parts = []
    for i, q in enumerate(quantities):
        part = frame.assign(quantity=q, measured=frame[q].to_numpy())
        for key, values in columns.items():
            part[key] = values[i * n : (i + 1) * n]
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


#: The fitter of each data kind.
FITTERS: dict[str, Fitter] = {
    f.kind: f for f in (CyclesFitter(), TrajectoriesFitter(), SummariesFitter())
}


def fitter_for(data) -> Fitter:
    """The fitter of a measurement file's kind."""
    return FITTERS[data.kind]
