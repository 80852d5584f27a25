"""What every calibration fit returns, and its confidence intervals under constraints.

A fit is a least-squares problem ``min 1/2 |r(w)|^2`` subject to ``c(w) = 0`` (the
dynamics of a collocation transcription, or nothing for the algebraic tester model).
Its parameters' covariance is the Gauss-Newton one of the residual as a function of
the parameters alone, the constraints eliminating the states by the implicit function
theorem (:func:`implicit_covariance`). For an unconstrained fit this is the familiar
``s^2 (J' J)^-1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.sparse
import scipy.sparse.linalg
from scipy import stats


@dataclass(frozen=True)
class ModelFit:
    """A least-squares fit of a model to measurements.

    Attributes
    ----------
    effects : tuple of str
        The candidate effects in the model (empty for the baseline).
    names : tuple of str
        The fitted parameters (declared scales, effect parameters, per-trial release
        heights of a trajectory fit).
    values, ci95 : numpy.ndarray
        Their values and 95 % confidence half-widths (units as :attr:`units`).
    correlation : numpy.ndarray
        Their correlation matrix.
    residual, model : numpy.ndarray
        Measured minus model, and the model, at every measured value (a prediction
        where a value was held out), in :attr:`unit`.
    rss : float
        Residual sum of squares over the fitted values [unit^2].
    n : int
        Number of fitted values.
    status : str
        IPOPT's return status.
    unit : str
        Unit of the residual: ``N`` (tester), ``m`` (trajectories), ``-`` (summaries,
        residuals in standard errors).
    units : tuple of str
        Unit of each parameter.
    known_noise : bool
        The residuals are in standard deviations given with the data (jump
        summaries), so ``rss`` is a chi-square.
    """

    effects: tuple[str, ...]
    names: tuple[str, ...]
    values: np.ndarray
    ci95: np.ndarray
    correlation: np.ndarray
    residual: np.ndarray
    model: np.ndarray
    rss: float
    n: int
    status: str
    unit: str = "N"
    units: tuple[str, ...] = ()
    known_noise: bool = False

    @property
    def k(self) -> int:
        return len(self.values)

    @property
    def rmse(self) -> float:
        """Root-mean-square residual over every measured value [unit]."""
        return float(np.sqrt(np.mean(self.residual**2))) if self.residual.size else math.nan

    @property
    def aicc(self) -> float:
        """Corrected Akaike information criterion of a Gaussian least-squares fit.

        With known noise (:attr:`known_noise`) it is ``chi^2 + 2 k``: the likelihood with
        the variance given, which needs no small-sample correction for its estimate.
        """
        n, k = self.n, self.k
        if self.known_noise:
            return self.rss + 2 * k
        return n * math.log(max(self.rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / max(n - k - 1, 1)

    def value(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame(
            {
                "parameter": self.names,
                "unit": self.units or ("",) * self.k,
                "value": self.values,
                "ci95_low": self.values - self.ci95,
                "ci95_high": self.values + self.ci95,
            }
        )


def implicit_covariance(
    residual_jacobian,
    constraint_jacobian,
    parameters,
    dependent,
    rss: float,
    n: int,
) -> np.ndarray:
    """Gauss-Newton covariance of the parameters of a constrained least-squares fit.

    The active constraints ``c(w) = 0`` make the dependent variables (states, event
    times) functions of the parameters; by the implicit function theorem
    ``dw_dep / dw_par = -A_dep^-1 A_par``, so the residual's total derivative is
    ``G = J_par + J_dep dw_dep / dw_par`` and ``cov = s^2 (G' G)^-1`` with
    ``s^2 = rss / (n - k)``.

    Parameters
    ----------
    residual_jacobian : (n, nw) scipy.sparse matrix or array
        Jacobian of the fitted residuals.
    constraint_jacobian : (m, nw) scipy.sparse matrix or array
        Jacobian of the active constraints (m = number of dependent variables).
    parameters, dependent : sequence of int
        Columns of the parameters and of the dependent variables.
    rss : float
    n : int
        Number of fitted values.

    Returns
    -------
    (k, k) array
        Infinite when the data do not determine some combination of the parameters.
    """
    J = scipy.sparse.csc_matrix(residual_jacobian)
    parameters, dependent = list(parameters), list(dependent)
    G = J[:, parameters].toarray()
    if dependent:
        A = scipy.sparse.csr_matrix(constraint_jacobian)
        # Rows that are identically zero (a constraint that holds by construction, such
        # as an apex bound at the apex itself) say nothing about the variables.
        A = A[np.flatnonzero(np.diff(A.indptr) > 0)].tocsc()
        A_dep, A_par = A[:, dependent], A[:, parameters].toarray()
        sensitivity = None
        if A_dep.shape[0] == A_dep.shape[1]:
            try:
                sensitivity = -scipy.sparse.linalg.splu(A_dep).solve(A_par)
            except RuntimeError:  # singular: fall back to least squares
                sensitivity = None
        if sensitivity is None:
            # Active inequalities besides the equalities, or a rank-deficient set: the
            # least-squares (minimum-norm) sensitivity.
            sensitivity = np.column_stack(
                [
                    -scipy.sparse.linalg.lsqr(A_dep, A_par[:, j], atol=1e-14, btol=1e-14)[0]
                    for j in range(A_par.shape[1])
                ]
            )
        G = G + J[:, dependent] @ sensitivity
    k = len(parameters)
    information = G.T @ G
    if k and (not np.all(np.isfinite(information)) or np.linalg.cond(information) > 1e14):
        return np.full((k, k), np.inf)
    return rss / max(n - k, 1) * np.linalg.inv(information)


def intervals(covariance: np.ndarray, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """95 % half-widths (Student t) and the correlation matrix of a covariance."""
    sd = np.sqrt(np.clip(np.diag(covariance), 0, None))
    if not np.all(np.isfinite(sd)):
        k = len(sd)
        return np.full(k, np.inf), np.full((k, k), np.nan)
    scale = np.where(sd > 0, sd, 1.0)
    return stats.t.ppf(0.975, max(dof, 1)) * sd, covariance / np.outer(scale, scale)


def as_scipy_sparse(matrix) -> scipy.sparse.csr_matrix:
    """A CasADi sparse matrix as a SciPy one (without densifying)."""
    import casadi as ca

    matrix = ca.DM(matrix)
    rows, cols = matrix.sparsity().get_triplet()
    return scipy.sparse.csr_matrix(
        (np.asarray(matrix.nonzeros()), (rows, cols)), shape=(matrix.size1(), matrix.size2())
    )
