"""Confidence intervals of a least-squares fit, honest about what the data cannot say.

A fit is ``min 1/2 |r(w)|^2`` subject to ``c(w) = 0`` (the dynamics of a shooting or
collocation transcription, or nothing for an algebraic model). The parameters'
covariance is the Gauss-Newton one of the residual as a function of the parameters
alone: the active constraints eliminate the dependent variables by the implicit
function theorem (:func:`total_jacobian`); for an unconstrained fit this is the familiar
``s^2 (J' J)^-1``.

Before any interval is computed, :func:`identify` sorts the parameters: one on a bound is
reported as on its bound (its interval would be one-sided), one the data do not inform
(a direction of the information matrix the data cannot see) as not identified. Neither
erases the intervals of the others, which are computed from the rest.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from scipy import special  # the quantiles scipy.stats computes with, bit for bit (see below)

ESTIMATED = "estimated"
LOWER_BOUND = "on_lower_bound"
UPPER_BOUND = "on_upper_bound"
NOT_IDENTIFIED = "not_identified"
#: The data do not inform a combination of the parameters when the information matrix,
#: scaled to unit diagonal, has an eigenvalue this far below its largest (a 95 % interval
#: of 1e6 times the parameter's own scale).
IDENTIFIABLE_CONDITION = 1e12
#: A parameter within this fraction of its range of a bound is on it.
BOUND_TOLERANCE = 1e-7
#: The augmented system of a sensitivity counts as singular (its matrix rank-deficient)
#: when its smallest LU pivot is below this share of its largest.
RANK_PIVOT_RATIO = 1e-12
#: Dependent variables up to which a rank-deficient sensitivity is solved by a dense SVD
#: least squares (exact; 0.01 s at 300, a few seconds at this size), beyond which by LSQR.
DENSE_SENSITIVITY_MAX = 3000


def total_jacobian(
    residual_jacobian, constraint_jacobian, parameters, dependent, with_sensitivity=False
):
    """The derivative of the fitted residuals by the parameters alone.

    The active constraints ``c(w) = 0`` make the dependent variables (states, event
    times) functions of the parameters; by the implicit function theorem
    ``dw_dep / dw_par = -A_dep^-1 A_par``, so the residual's total derivative is
    ``G = J_par + J_dep dw_dep / dw_par``.

    Parameters
    ----------
    residual_jacobian : (n, nw) scipy.sparse matrix or array
        Jacobian of the fitted residuals.
    constraint_jacobian : (m, nw) scipy.sparse matrix or array, or None
        Jacobian of the active constraints (None without constraints).
    parameters, dependent : sequence of int
        Columns of the parameters and of the dependent variables.
    with_sensitivity : bool
        Also return ``dw_dep / dw_par``.

    Returns
    -------
    G : (n, k) array
    sensitivity : (len(dependent), k) array
        With ``with_sensitivity`` only.
    """
    J = scipy.sparse.csc_matrix(residual_jacobian)
    parameters, dependent = list(parameters), list(dependent)
    G = J[:, parameters].toarray()
    if not dependent:
        return (G, np.zeros((0, G.shape[1]))) if with_sensitivity else G
    A = scipy.sparse.csr_matrix(constraint_jacobian)
    # Rows that are identically zero (a constraint that holds by construction) say nothing.
    A = A[np.flatnonzero(np.diff(A.indptr) > 0)].tocsc()
    A_dep, A_par = A[:, dependent], A[:, parameters].toarray()
    sensitivity = None
    if A_dep.shape[0] == A_dep.shape[1]:
        try:
            sensitivity = -scipy.sparse.linalg.splu(A_dep).solve(A_par)
        except RuntimeError:  # singular: fall back to least squares
            sensitivity = None
    if sensitivity is None:
        sensitivity = -_least_squares(A_dep, A_par)
    G = G + J[:, dependent] @ sensitivity
    return (G, sensitivity) if with_sensitivity else G


def _least_squares(A, B: np.ndarray) -> np.ndarray:
    """The least-squares, minimum-norm solution ``X`` of ``A X = B`` for a sparse ``A``
    with more columns than rows or more rows than columns (active inequalities besides
    the equalities, or a free dependent variable).

    A full-rank ``A`` is solved exactly through its augmented system by sparse LU:
    ``[[I, A'], [A, 0]] [X; Y] = [0; B]`` (minimum norm) when it is wide,
    ``[[I, A], [A', 0]] [R; X] = [B; 0]`` (least squares) when it is tall; a
    rank-deficient one, whose augmented system is singular, by a dense SVD up to
    :data:`DENSE_SENSITIVITY_MAX` columns and by LSQR beyond. LSQR alone stopped short on
    a video fit (302 x 303, condition 1.9e5) at a residual of 6 % of the right-hand side,
    with total-Jacobian entries off by up to 7 times their size. The LU runs in one
    thread: a dense SVD in forked workers that share two cores with BLAS's threads cost
    a 150-frame calibration a second.
    """
    m, n = A.shape
    wide = n > m
    size = n if wide else m
    identity = scipy.sparse.identity(size, format="csc")
    other = A if wide else A.T
    augmented = scipy.sparse.bmat([[identity, other.T], [other, None]], format="csc")
    right = np.zeros((size + other.shape[0], B.shape[1]))
    right[size if wide else 0 : (size + m if wide else m)] = B
    try:
        lu = scipy.sparse.linalg.splu(augmented)
        pivots = np.abs(lu.U.diagonal())
        # A rank-deficient A leaves pivots at rounding level (measured: 3e-17 of the
        # largest with two zero singular values, 3e-5 at full rank and condition 2e5).
        if pivots.min() > RANK_PIVOT_RATIO * pivots.max():
            solution = lu.solve(right)
            return solution[:n] if wide else solution[size:]
    except RuntimeError:  # exactly singular
        pass
    if n <= DENSE_SENSITIVITY_MAX:
        return np.linalg.lstsq(A.toarray(), B, rcond=None)[0]
    return np.column_stack(
        [
            scipy.sparse.linalg.lsqr(A, B[:, j], atol=1e-14, btol=1e-14, iter_lim=20 * n)[0]
            for j in range(B.shape[1])
        ]
    )


def identify(G: np.ndarray, values, lower, upper) -> list[str]:
    """What the data say about each parameter: estimated, on a bound, or not identified.

    Parameters
    ----------
    G : (n, k) array
        Total Jacobian of the fitted residuals by the parameters (:func:`total_jacobian`).
    values, lower, upper : (k,) arrays
        The fitted values and their bounds.

    Returns
    -------
    list of str
        :data:`ESTIMATED`, :data:`LOWER_BOUND`, :data:`UPPER_BOUND` or
        :data:`NOT_IDENTIFIED` per parameter. The not identified ones are found one at a
        time: the parameter that dominates the direction the data see least, until the
        rest is well conditioned.
    """
    values, lower, upper = (np.asarray(a, float) for a in (values, lower, upper))
    k = values.size
    status = [ESTIMATED] * k
    span = np.where(np.isfinite(upper - lower), upper - lower, np.abs(values) + 1.0)
    for i in range(k):
        if values[i] - lower[i] <= BOUND_TOLERANCE * span[i]:
            status[i] = LOWER_BOUND
        elif upper[i] - values[i] <= BOUND_TOLERANCE * span[i]:
            status[i] = UPPER_BOUND
    G = np.asarray(G, float)
    while True:
        active = [i for i in range(k) if status[i] == ESTIMATED]
        if not active:
            return status
        columns = G[:, active]
        norms = np.linalg.norm(columns, axis=0)
        if not np.all(np.isfinite(columns)):
            for i in active:
                status[i] = NOT_IDENTIFIED
            return status
        if norms.max() == 0 or norms.min() <= norms.max() / IDENTIFIABLE_CONDITION**0.5:
            status[active[int(np.argmin(norms))]] = NOT_IDENTIFIED
            continue
        scaled = columns / norms
        information = scaled.T @ scaled
        eigenvalues, eigenvectors = np.linalg.eigh(information)
        if eigenvalues[0] * IDENTIFIABLE_CONDITION >= eigenvalues[-1]:
            return status
        status[active[int(np.argmax(np.abs(eigenvectors[:, 0])))]] = NOT_IDENTIFIED


def intervals(
    G: np.ndarray, status, rss: float, n: int, k: int, known_noise: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """95 % half-widths and correlations of the estimated parameters.

    Parameters
    ----------
    G : (n, k) array
        Total Jacobian (:func:`total_jacobian`).
    status : sequence of str
        :func:`identify`'s verdicts; only :data:`ESTIMATED` parameters get an interval.
    rss : float
        Residual sum of squares (a chi-square with ``known_noise``).
    n, k : int
        Fitted values and fitted parameters (for the degrees of freedom).
    known_noise : bool
        The residuals are in standard deviations given with the data: the covariance is
        ``(G'G)^-1`` and the quantile normal.

    Returns
    -------
    ci95 : (k,) array
        NaN where the parameter is not estimated.
    correlation : (k, k) array
        NaN in the rows and columns of parameters that are not estimated.
    """
    size = len(status)
    ci95 = np.full(size, np.nan)
    correlation = np.full((size, size), np.nan)
    active = [i for i, s in enumerate(status) if s == ESTIMATED]
    if not active:
        return ci95, correlation
    columns = np.asarray(G, float)[:, active]
    # A pseudo-inverse through the SVD: identify() has left a well-conditioned set.
    _, sigma, vt = scipy.linalg.svd(columns, full_matrices=False)
    covariance = (vt.T / sigma**2) @ vt
    dof = max(n - k, 1)
    # ndtri and stdtrit are what scipy.stats' norm.ppf and t.ppf call; importing
    # scipy.stats would cost every calibration 0.5-0.9 s.
    if known_noise:
        quantile = special.ndtri(0.975)
    else:
        covariance = covariance * rss / dof
        quantile = special.stdtrit(dof, 0.975)
    sd = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    ci95[active] = quantile * sd
    scale = np.where(sd > 0, sd, 1.0)
    correlation[np.ix_(active, active)] = covariance / np.outer(scale, scale)
    return ci95, correlation


def as_scipy_sparse(matrix) -> scipy.sparse.csr_matrix:
    """A CasADi sparse matrix as a SciPy one (without densifying)."""
    import casadi as ca

    matrix = ca.DM(matrix)
    rows, cols = matrix.sparsity().get_triplet()
    return scipy.sparse.csr_matrix(
        (np.asarray(matrix.nonzeros()), (rows, cols)), shape=(matrix.size1(), matrix.size2())
    )
