"""Direct collocation on Legendre-Gauss-Radau points, and named NLP blocks.

Two small tools the design NLPs are built from:

* :class:`Blocks` registers named blocks of symbols (decision variables,
  parameters or constraints) with their bounds, stacks them into one vector
  and unpacks a numeric vector by name, so no caller ever slices the
  decision vector by stride.
* :func:`collocate` transcribes one phase of an autonomous ODE with a free
  duration into collocation equations: ``n`` intervals of equal length, each
  with a Lagrange polynomial of degree ``K`` through the interval's start and
  its ``K`` Radau points (the last of which is the interval's end).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np


class Blocks:
    """An ordered set of named SX blocks with lower/upper bounds and initial values.

    Parameters
    ----------
    kind : str
        What the blocks are ("variable", "parameter", "constraint"); used in messages.
    """

    def __init__(self, kind: str):
        self.kind = kind
        self._names: list[str] = []
        self._exprs: list[ca.SX] = []
        self._lb: list[np.ndarray] = []
        self._ub: list[np.ndarray] = []
        self._init: list[np.ndarray] = []
        self._slices: dict[str, slice] = {}
        self._shapes: dict[str, tuple[int, int]] = {}
        self._size = 0

    def _register(self, name, expr, lb, ub, init):
        if name in self._slices:
            raise ValueError(f"{self.kind} block {name!r} registered twice")
        n = expr.numel()

        def spread(value):
            # Bounds may be scalars, one value per row (a column), or full matrices;
            # CasADi stacks matrices column by column, so flatten in Fortran order.
            full = np.broadcast_to(np.asarray(value, dtype=float), expr.shape)
            return full.reshape(-1, order="F").copy()

        self._names.append(name)
        self._exprs.append(ca.vec(expr))
        self._lb.append(spread(lb))
        self._ub.append(spread(ub))
        self._init.append(spread(init))
        self._slices[name] = slice(self._size, self._size + n)
        self._shapes[name] = expr.shape
        self._size += n
        return expr

    def symbol(self, name: str, rows: int = 1, cols: int = 1, lb=-np.inf, ub=np.inf, init=0.0):
        """A new block of symbols (variables or parameters) of shape ``rows x cols``."""
        return self._register(name, ca.SX.sym(name, rows, cols), lb, ub, init)

    def expression(self, name: str, expr, lb=0.0, ub=0.0):
        """A block of constraint expressions with bounds ``lb <= expr <= ub``."""
        return self._register(name, ca.SX(expr), lb, ub, 0.0)

    @property
    def size(self) -> int:
        """The number of scalar entries in the block."""
        return self._size

    def vector(self) -> ca.SX:
        """All blocks stacked in registration order."""
        return ca.vertcat(*self._exprs) if self._exprs else ca.SX(0, 1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Stacked lower and upper bounds."""
        return np.concatenate(self._lb), np.concatenate(self._ub)

    def initial(self) -> np.ndarray:
        """Stacked initial values."""
        return np.concatenate(self._init)

    def __contains__(self, name: str) -> bool:
        return name in self._slices

    def index(self, name: str) -> slice:
        """The slice of a named block in the stacked vector."""
        return self._slices[name]

    def positions(self, name: str) -> np.ndarray:
        """Where each entry of a named block sits in the stacked vector, in the block's
        shape (integers)."""
        where = self._slices[name]
        return np.arange(where.start, where.stop).reshape(self._shapes[name], order="F")

    def get(self, name: str):
        """The symbols (or expressions) of a named block, in its shape."""
        return ca.reshape(self._exprs[self._names.index(name)], *self._shapes[name])

    def unpack(self, values) -> dict[str, np.ndarray]:
        """A numeric stacked vector as ``{name: array of the block's shape}``."""
        values = np.asarray(values, dtype=float).ravel()
        if values.size != self._size:
            raise ValueError(f"{self.kind} vector has {values.size} entries, expected {self._size}")
        return {
            name: values[self._slices[name]].reshape(self._shapes[name], order="F")
            for name in self._names
        }

    def pack(self, blocks: dict[str, np.ndarray], base: np.ndarray | None = None) -> np.ndarray:
        """A stacked vector from named blocks; blocks not given keep ``base`` (or the initial)."""
        out = np.array(self.initial() if base is None else base, dtype=float)
        for name, value in blocks.items():
            piece = np.asarray(value, dtype=float)
            out[self._slices[name]] = piece.reshape(-1, order="F")
        return out


@dataclass(frozen=True)
class RadauScheme:
    """Collocation coefficients of degree ``K`` on Legendre-Gauss-Radau points.

    Attributes
    ----------
    degree : int
    tau : numpy.ndarray
        ``K + 1`` normalised times in [0, 1]: 0 and the Radau points (ending at 1).
    derivative : numpy.ndarray
        ``(K + 1) x (K + 1)``; ``derivative[r, j]`` is the derivative at ``tau[j]``
        of the Lagrange basis polynomial of ``tau[r]`` (per unit of tau).
    """

    degree: int
    tau: np.ndarray
    derivative: np.ndarray

    @classmethod
    def of_degree(cls, degree: int) -> RadauScheme:
        """The Radau scheme of a degree: its points on [0, 1] (with 0) and differentiation
        matrix."""
        tau = np.array([0.0, *ca.collocation_points(degree, "radau")])
        n = degree + 1
        derivative = np.zeros((n, n))
        for r in range(n):
            coeffs = np.poly1d([1.0])
            for k in range(n):
                if k != r:
                    coeffs *= np.poly1d([1.0, -tau[k]]) / (tau[r] - tau[k])
            derivative[r, :] = np.polyder(coeffs)(tau)
        return cls(degree=degree, tau=tau, derivative=derivative)

    def basis(self, tau: float) -> np.ndarray:
        """Lagrange basis values at normalised time ``tau`` (to interpolate a state)."""
        n = self.degree + 1
        values = np.ones(n)
        for r in range(n):
            for k in range(n):
                if k != r:
                    values[r] *= (tau - self.tau[k]) / (self.tau[r] - self.tau[k])
        return values


@dataclass(frozen=True)
class CollocatedPhase:
    """The symbols and equations of one collocated phase.

    Attributes
    ----------
    states : casadi.SX
        ``nx x (n K + 1)`` states at the phase start and at every collocation point,
        in time order (the last column is the phase end).
    times : casadi.SX
        ``1 x (n K + 1)`` times of those columns relative to the phase start [s].
    defects : casadi.SX
        Collocation equations (zero when satisfied), per unit time, stacked point by
        point (all states of the first collocation point, then the next).
    """

    states: ca.SX
    times: ca.SX
    defects: ca.SX

    @property
    def start(self) -> ca.SX:
        """The state at the start of the phase."""
        return self.states[:, 0]

    @property
    def end(self) -> ca.SX:
        """The state at the end of the phase."""
        return self.states[:, -1]

    @property
    def interior(self) -> ca.SX:
        """All columns but the start (the collocation points, where path constraints go)."""
        return self.states[:, 1:]


def collocate(
    rhs: Callable[[ca.SX], ca.SX],
    states: ca.SX,
    duration,
    n_intervals: int,
    scheme: RadauScheme,
) -> CollocatedPhase:
    """Collocation equations of ``x' = rhs(x)`` over a phase of free ``duration``.

    Parameters
    ----------
    rhs : callable
        ``rhs(X) -> X'`` for a matrix of state columns (SX), column by column.
    states : casadi.SX
        ``nx x (n_intervals K + 1)`` state symbols: the phase start followed by the
        ``K`` collocation points of each interval; continuity between intervals is
        built in because each interval's last Radau point is the next one's start.
    duration : casadi.SX or float
        Phase duration [s].
    n_intervals : int
    scheme : RadauScheme

    Returns
    -------
    CollocatedPhase
    """
    K = scheme.degree
    h = duration / n_intervals
    # slopes = states @ D maps every interval's K + 1 columns to its K collocation slopes;
    # one sparse product and one vectorised call of rhs build all equations at once.
    rows, cols, values = [], [], []
    for i in range(n_intervals):
        for r in range(K + 1):
            for j in range(1, K + 1):
                rows.append(i * K + r)
                cols.append(i * K + j - 1)
                values.append(scheme.derivative[r, j])
    D = ca.DM.triplet(rows, cols, ca.DM(values), n_intervals * K + 1, n_intervals * K)
    slopes = ca.mtimes(states, D)
    defects = slopes / h - rhs(states[:, 1:])
    taus = [(i + scheme.tau[j]) for i in range(n_intervals) for j in range(1, K + 1)]
    times = ca.horzcat(ca.DM(0), h * ca.DM(taus).T)
    return CollocatedPhase(states=states, times=times, defects=ca.vec(defects))
