"""Exact NLP derivatives assembled from small functions evaluated point by point.

A collocation NLP is mostly the same nonlinear function at every collocation point (the
force law, the right-hand side, the ground reaction), each call on a handful of decision
variables: the point's own states and the few shared ones (the design, a time scale).
Written out as one SX graph and differentiated by CasADi, that structure is lost: the
design NLP's exact Hessian became an SX graph of 838,538 nodes (74 MB serialised), which
took 1.3-2.4 s to derive, a new process every time, and 2.1 ms to evaluate in CasADi's
virtual machine.

Here the NLP's expressions are written with *placeholders* standing for those pointwise
outputs, linear in them, and the pointwise function once, on a template point
(:class:`PointFunction`). Then, with ``O(x)`` the outputs at every point,

* the constraints are ``g(x, O(x))``, their Jacobian ``g_x + g_O O_x``;
* the Hessian of the Lagrangian ``sigma f + lambda' g`` is the placeholder-free part's own
  plus, at every point, the Hessian of ``mu' phi`` on the point's variables, with
  ``mu = g_O' lambda`` its outputs' multipliers, put in place.

(The objective is written without placeholders: the design NLP's is a few global terms.)

The NLP may also be MX, its pointwise function a chain of calls of an SX function (the
trajectory fit's Runge-Kutta substeps, :mod:`tmpopt.calibration.trajectory.shooting`): its
Jacobian and Hessian are then generated as C with the SX function's multi-direction
derivatives inside, which share the primal sweep (measured on a fit's 140 frame
intervals: 3.3 ms a Hessian instead of 6.8 ms through CasADi's colouring of the NLP).

The pointwise function, its Jacobian and the Hessian of ``mu' phi`` are three small SX
functions compiled to C (:mod:`tmpopt.numerics.compiled_cache`) and mapped over the
points; the placement is one constant sparse matrix product. Nothing large is derived,
so the derivatives of any grid are ready in a fraction of a second, and they grow
linearly with the grid. Without a C compiler the three functions run in CasADi's virtual
machine: the same numbers, slower (the Hessian's map over the 660 points of the default
grid took 4.6 ms instead of 0.45 ms, measured).
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tmpopt.numerics.compiled_cache import CFLAGS_DERIVATIVES, native_all


@dataclass(frozen=True)
class PointFunction:
    """One nonlinear function of the NLP, evaluated at many points.

    Attributes
    ----------
    name : str
        A C identifier (the compiled functions are named after it).
    inputs : casadi.SX or casadi.MX
        The template point's variables ``w`` (distinct symbols, a column).
    outputs : casadi.SX or casadi.MX
        ``phi(w, p)``, a column of the point's outputs; ``p`` is the NLP's parameter vector.
    index : numpy.ndarray
        ``len(w) x points``: where each point's ``w`` sits in the NLP's decision vector
        (an entry may appear twice in a column: its derivatives are summed).
    placeholder : casadi.SX or casadi.MX
        ``len(phi) x points`` symbols standing for the outputs in the NLP's expressions.
    value : casadi.Function, optional
        ``(w, p) -> phi`` (``(w, constants)`` with ``constants``), already compiled, to
        evaluate the outputs with (default: ``phi`` itself, compiled with its derivatives).
    constants : casadi.SX or casadi.MX, optional
        Symbols of ``phi`` that are numbers of this NLP (``constant_values``), in place of
        ``p``: they are inputs of the compiled functions, so that one compiled function
        serves every value (a video's frame interval), and ``phi`` must not use ``p``.
    constant_values : numpy.ndarray, optional

    ``inputs``, ``outputs`` and ``constants`` are all SX, or all MX (then ``phi`` is a
    graph of calls of SX functions, which the generated C includes); ``placeholder`` is of
    the NLP's kind.
    """

    name: str
    inputs: ca.SX | ca.MX
    outputs: ca.SX | ca.MX
    index: np.ndarray
    placeholder: ca.SX | ca.MX
    value: ca.Function | None = None
    constants: ca.SX | ca.MX | None = None
    constant_values: np.ndarray | None = None

    def second_argument(self, p):
        """What the functions take after ``w``: the constants' symbols, or ``p``."""
        return p if self.constants is None else self.constants

    def second_value(self, p):
        """What they are called with: the constants' values, or ``p``."""
        return p if self.constants is None else ca.DM(self.constant_values)

    @property
    def points(self) -> int:
        """How many points the function is evaluated at."""
        return self.index.shape[1]


class PointwiseNLP:
    """An NLP whose derivatives are assembled point by point (:func:`pointwise_nlp`).

    Attributes
    ----------
    oracle : casadi.Function
        ``(x, p) -> (f, g)`` through the compiled pointwise functions: what ``nlpsol``
        evaluates ``f`` and ``g`` with.
    derivatives : dict
        ``nlpsol`` options ``grad_f``, ``jac_g`` and ``hess_lag``: the assembled functions.
    """

    def __init__(self, symbols, oracle, derivatives, point_values, value_functions):
        self._x, self._p, self._f, self._g, self._O = symbols
        self.oracle, self.derivatives = oracle, derivatives
        self._point_values = point_values  # (xm, pm, the compiled values of O)
        self._value_functions = value_functions  # (uncompiled value, PointFunction) pairs

    @functools.cached_property
    def _written_out(self):
        """The pointwise outputs as expressions of ``x`` and ``p`` (every point's function
        written out: built on first use, 40 ms on the design NLP's grid)."""
        return ca.vertcat(*(ca.vec(value.map(fn.points)(_gathered(self._x, fn),
                                                        fn.second_value(self._p)))
                            for value, fn in self._value_functions))  # fmt: skip

    @functools.cached_property
    def problem(self) -> dict:
        """``{"x", "p", "f", "g"}`` with the pointwise outputs written out, in the NLP's
        symbols (what other NLPs can be built from)."""
        (g,) = self.substitute([self._g])
        return {"x": self._x, "p": self._p, "f": self._f, "g": g}

    def substitute(self, expressions: list) -> list:
        """Expressions of ``x``, ``p`` and the placeholders as expressions of ``x`` and
        ``p``."""
        expand = ca.Function("expand", [self._x, self._O, self._p], expressions)
        return expand.call([self._x, self._written_out, self._p])

    def function(self, name: str, expressions: list, names: list) -> ca.Function:
        """``(x, p) -> expressions`` (of ``x``, ``p`` and the placeholders) evaluated
        through the compiled pointwise functions."""
        xm, pm, values = self._point_values
        expand = ca.Function(f"{name}_placeholders", [self._x, self._O, self._p], expressions)
        return ca.Function(name, [xm, pm], expand.call([xm, values, pm]), ["x", "p"], names)


def _assembly(n_rows: int, n_cols: int, rows: np.ndarray, cols: np.ndarray, keep=None):
    """The sparsity of a matrix with entries at ``(rows, cols)``, duplicates summed, and
    the constant matrix that maps the entries (in order) to its nonzeros; entries where
    ``keep`` is False are left out."""
    kept = np.arange(len(rows)) if keep is None else np.flatnonzero(keep)
    keys = cols[kept].astype(np.int64) * n_rows + rows[kept]  # CasADi's nonzero order
    unique, position = np.unique(keys, return_inverse=True)
    sparsity = ca.Sparsity.triplet(
        n_rows, n_cols, [int(k % n_rows) for k in unique], [int(k // n_rows) for k in unique]
    )
    summation = ca.DM.triplet(
        [int(i) for i in position], [int(i) for i in kept], ca.DM.ones(len(kept)),
        len(unique), len(rows),
    )  # fmt: skip
    return sparsity, summation


def _local_pattern(expr):
    """Rows, columns and nonzeros (a column) of a sparse SX or MX matrix."""
    rows, cols = expr.sparsity().get_triplet()
    return np.array(rows, dtype=int), np.array(cols, dtype=int), ca.vertcat(*expr.nonzeros())


def _gathered(x, fn: PointFunction):
    """Every point's variables ``w`` gathered from ``x``, one column per point."""
    return ca.reshape(x[fn.index.ravel(order="F").tolist()], fn.inputs.numel(), fn.points)


class _Compiled:
    """A point function's three functions, compiled, and the local patterns of its
    Jacobian and Hessian: everything but where its points are.

    ``value`` is ``phi``; ``with_jacobian`` is ``phi`` with the nonzeros of its Jacobian
    below it (the constraints and their Jacobian in one pass over the points);
    ``hessian`` gives the nonzeros of the Hessian of ``mu' phi``.
    """

    def __init__(self, fn: PointFunction, p):
        w, phi = fn.inputs, fn.outputs
        # Held so that the ids in a reuse key stay this function's (_compiled).
        self.template = (w, phi, fn.constants, fn.value)
        mu = type(phi).sym("mu", phi.numel())
        self.n_o = phi.numel()
        self.j_rows, self.j_cols, j_nz = _local_pattern(ca.jacobian(phi, w))
        self.h_rows, self.h_cols, h_nz = _local_pattern(ca.hessian(ca.dot(mu, phi), w)[0])
        if fn.constants is not None and ca.depends_on(phi, p):
            raise ValueError(f"{fn.name}: a point function with constants uses p")
        c = fn.second_argument(p)
        self.given_value = fn.value is not None
        self.value = fn.value or ca.Function(f"{fn.name}_value", [w, c], [phi])
        self.with_jacobian = ca.Function(f"{fn.name}_jacobian", [w, c], [ca.vertcat(phi, j_nz)])
        self.hessian = ca.Function(f"{fn.name}_hessian", [w, c, mu], [h_nz])
        self.uncompiled_value = self.value  # SX (or the given one): for written-out NLPs
        self._compile(isinstance(phi, ca.MX))

    def _compile(self, chain: bool) -> None:
        """Compile the functions (from the cache when they are there). The value gets its
        derivatives too: nlpsol derives the Lagrangian's gradient from the oracle once,
        for the bounds' and parameters' multipliers at the solution. A chain of calls
        (MX) is compiled at -O1: its code is large (the SX function's derivatives in many
        directions), and -O1 compiled a fit's in 1.7 s instead of 3.2 s at the same speed
        (measured)."""
        if not self.given_value:
            (self.value,) = native_all([self.value], derivatives=True)
        self.with_jacobian, self.hessian = native_all(
            [self.with_jacobian, self.hessian], flags=CFLAGS_DERIVATIVES if chain else None
        )


#: Compiled point functions free of the NLP's ``p`` (those with constants), kept for the
#: NLPs built after from the same template symbols: the trajectory fit builds one NLP per
#: event placement, with the same intervals' functions (deriving and hashing them again
#: took 150 ms a build, measured).
_REUSED: OrderedDict = OrderedDict()
_REUSED_SIZE = 32


def _compiled(fn: PointFunction, p) -> _Compiled:
    """The compiled functions of ``fn``: reused when built before from the same symbols."""
    if fn.constants is None:
        return _Compiled(fn, p)
    key = (fn.name, id(fn.inputs), id(fn.outputs), id(fn.constants), id(fn.value))
    if key not in _REUSED:
        _REUSED[key] = _Compiled(fn, p)
        while len(_REUSED) > _REUSED_SIZE:
            _REUSED.popitem(last=False)
    _REUSED.move_to_end(key)
    return _REUSED[key]


class _Points:
    """One point function's compiled functions (:class:`_Compiled`, ``compiled``) and
    where their nonzeros go."""

    def __init__(self, fn: PointFunction, p):
        self.fn, self.compiled = fn, _compiled(fn, p)

    def jacobian_entries(self, offset: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows (in the stacked outputs, from ``offset``) and columns (in ``x``) of the
        Jacobian's nonzeros of every point, in the order of the mapped call's output."""
        c = self.compiled
        points = np.arange(self.fn.points)[:, None]
        rows = offset + points * c.n_o + c.j_rows[None, :]
        return rows.ravel(), self.fn.index[c.j_cols, :].T.ravel()

    def hessian_entries(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows and columns (in ``x``) of the Hessian's nonzeros of every point."""
        index = self.fn.index
        return index[self.compiled.h_rows, :].T.ravel(), index[self.compiled.h_cols, :].T.ravel()


def _explicit_parts(x, p, f, g, O, g_x, g_O, name):
    """The placeholder-free parts of the derivatives as small functions (CasADi refuses
    one that depends on the placeholders): ``(f, grad f)``, ``g_x``, the Hessian of the
    Lagrangian in ``x``, ``g_O`` and the outputs' multipliers ``g_O' lambda``."""
    symbol = type(x)
    sigma, lam = symbol.sym("lam_f"), symbol.sym("lam_g", g_x.size1())
    f_x = ca.gradient(f, x)
    if symbol is ca.SX:
        # The Hessian as the Jacobian of the Lagrangian's gradient made of g_x (CasADi's
        # own hessian would differentiate all of g again: 0.059 s against 0.038 s).
        hessian = ca.triu(ca.jacobian(sigma * f_x + ca.mtimes(g_x.T, lam), x))
    else:
        # MX: by forward over adjoint, the second derivatives compiled functions have;
        # g is linear in the placeholders, so they do not enter its Hessian.
        explicit_g = ca.substitute(g, O, ca.MX.zeros(O.sparsity()))
        hessian = ca.triu(ca.hessian(sigma * f + ca.dot(lam, explicit_g), x)[0])
    return (
        ca.Function(f"{name}_grad_explicit", [x, p], [f, f_x]),
        ca.Function(f"{name}_jac_explicit", [x, p], [g_x]),
        ca.Function(f"{name}_hess_explicit", [x, p, sigma, lam], [hessian]),
        ca.Function(f"{name}_linear", [p], [g_O]),
        ca.Function(f"{name}_multipliers", [p, lam], [ca.mtimes(g_O.T, lam)]),
    )


def _placed(n_rows: int, n_cols: int, entries, values, upper: bool = False) -> ca.MX:
    """The sparse matrix with ``values`` at ``entries`` (rows, columns), summed where an
    entry repeats; with ``upper``, the entries below the diagonal are left out."""
    rows, cols = (np.concatenate(e) for e in zip(*entries, strict=True))
    sparsity, summation = _assembly(n_rows, n_cols, rows, cols, rows <= cols if upper else None)
    return ca.MX(sparsity, ca.mtimes(summation, ca.vertcat(*values)))


def pointwise_nlp(x, p, f, g, functions: list[PointFunction], name: str) -> PointwiseNLP:
    """The NLP ``min f(x) s.t. g(x, O(x))`` with its derivatives assembled per point.

    Parameters
    ----------
    x, p : casadi.SX or casadi.MX
        Decision and parameter vectors (columns of symbols).
    f, g : casadi.SX or casadi.MX
        Objective, in ``x`` and ``p``; constraints, in ``x``, ``p`` and the functions'
        placeholders, linear in the placeholders with coefficients that depend on ``p``
        only.
    functions : list of PointFunction
    name : str
        Prefix of the derivative functions' names.

    Returns
    -------
    PointwiseNLP

    Raises
    ------
    ValueError
        If ``f`` uses the placeholders or ``g`` is not linear in them.
    """
    O = ca.vertcat(*(ca.vec(fn.placeholder) for fn in functions))
    g_xO = ca.jacobian(g, ca.vertcat(x, O))  # one pass for both blocks
    g_x, g_O = g_xO[:, : x.numel()], g_xO[:, x.numel() :]
    if ca.depends_on(f, O) or ca.depends_on(g_O, ca.vertcat(x, O)):
        raise ValueError(f"{name}: f uses the pointwise outputs, or g is not linear in them")
    if isinstance(x, ca.MX):  # an MX derivative's graph still names the symbols it is free of
        xO = ca.vertcat(x, O)
        g_O = ca.substitute(g_O, xO, ca.MX.zeros(xO.sparsity()))
    gradient_part, jacobian_part, hessian_part, linear_part, multipliers = _explicit_parts(
        x, p, f, g, O, g_x, g_O, name
    )
    with_placeholders = ca.Function(f"{name}_placeholders", [x, O, p], [g])
    points = [_Points(fn, p) for fn in functions]
    value_functions = [(pt.compiled.uncompiled_value, pt.fn) for pt in points]

    xm, pm = ca.MX.sym("x", x.sparsity()), ca.MX.sym("p", p.sparsity())
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.numel())
    mu = multipliers(pm, lam_g)
    values, values_with_jac, jac_values, hess_values, jac_entries = [], [], [], [], []
    offset = 0
    for pt in points:
        n, made, n_o = pt.fn.points, pt.compiled, pt.compiled.n_o
        W, c = _gathered(xm, pt.fn), pt.fn.second_value(pm)
        values.append(ca.vec(made.value.map(n)(W, c)))
        both = made.with_jacobian.map(n)(W, c)
        values_with_jac.append(ca.vec(both[:n_o, :]))
        jac_values.append(ca.vec(both[n_o:, :]))
        Mu = ca.reshape(mu[offset : offset + n_o * n], n_o, n)
        hess_values.append(ca.vec(made.hessian.map(n)(W, c, Mu)))
        jac_entries.append(pt.jacobian_entries(offset))
        offset += n_o * n
    # O_x: each point's Jacobian put in place (an entry twice in a point's w: summed); the
    # points' Hessians in place, their upper triangle (the explicit part's is too).
    O_x = _placed(O.numel(), x.numel(), jac_entries, jac_values)
    hess_entries = [pt.hessian_entries() for pt in points]
    hess_points = _placed(x.numel(), x.numel(), hess_entries, hess_values, upper=True)
    jacobian = jacobian_part(xm, pm) + ca.mtimes(linear_part(pm), O_x)
    derivatives = {
        "grad_f": ca.Function(f"{name}_grad_f", [xm, pm], gradient_part(xm, pm), ["x", "p"],
                              ["f", "grad_f_x"]),
        "jac_g": ca.Function(f"{name}_jac_g", [xm, pm],
                             [with_placeholders(xm, ca.vertcat(*values_with_jac), pm), jacobian],
                             ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function(f"{name}_hess_l", [xm, pm, lam_f, lam_g],
                                [hessian_part(xm, pm, lam_f, lam_g) + hess_points],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }  # fmt: skip
    g_m = with_placeholders(xm, ca.vertcat(*values), pm)
    f_m = gradient_part(xm, pm)[0]  # the objective needs no pass over the points
    oracle = ca.Function(name, [xm, pm], [f_m, g_m], ["x", "p"], ["f", "g"])
    return PointwiseNLP(
        (x, p, f, g, O), oracle, derivatives, (xm, pm, ca.vertcat(*values)), value_functions
    )
