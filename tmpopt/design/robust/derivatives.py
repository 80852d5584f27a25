"""The robust NLP's Hessian of the Lagrangian, assembled from each scenario's own.

The robust NLP (:mod:`tmpopt.design.robust.nlp`) maps the single jump's NLP over its
scenarios. Its Lagrangian is a sum of the scenarios' Lagrangians beside linear rows (the
links of the design copies, the CVaR's tail rows). So its Hessian is the single jump NLP's
own sparse Hessian (assembled point by point, :mod:`tmpopt.numerics.pointwise`), mapped
over the scenarios and put in place, given to ``nlpsol`` as its ``hess_lag``. Left to
CasADi, the Hessian of the mapped MX graph takes a forward-over-adjoint sweep through a
whole scenario per colour of the matrix.

The constraint Jacobian was assembled the same way (equal to CasADi's to 5e-16 of its
largest entry at a start, 5.2 ms an evaluation at 4 scenarios against 21.8 ms), and left
out: from the same starts the solves took about twice the iterations (16 scenarios: 79
against 34 at N = 8, 49 against 24 at N = 9, 116 against 21 at N = 10), for reasons not
found.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def selection_matrix(n: int, rows: np.ndarray) -> ca.DM:
    """The sparse n x len(rows) matrix that puts entry j at row ``rows[j]``."""
    pattern = ca.Sparsity.triplet(n, len(rows), [int(r) for r in rows], list(range(len(rows))))
    return ca.DM(pattern, 1.0)


class ScenarioLayout:
    """Where each scenario's variables, parameters and constraint rows sit in the robust
    NLP, as symbols of its inputs: what the scenario-wise derivatives are assembled from.

    ``X`` and ``P`` are the scenarios' decision vectors and parameters (one column each);
    ``place(s)`` is the n x n_x selection of scenario ``s``'s variables in the robust
    decision vector, ``rows(s)`` the n_g x n_g_robust selection of its constraint rows.
    """

    def __init__(self, single, scenarios, statistic, design, other, scenario_rows, nlp,
                 front=False):  # fmt: skip
        S, n_d, n_o = scenarios, design.size, other.size
        self.single, self.S, self.statistic = single, S, statistic
        self.design, self.other, self.scenario_rows = design, other, scenario_rows
        self.front = front  # the second objective's mean in the objective, at a price
        self.n_x, self.n_gr = nlp["x"].numel(), nlp["g"].numel()
        # A scenario's rows: the single jump's and its apex row; ``single`` takes, for a
        # front, the second objective's weight after them.
        self.n, self.n_p = single.size1_in(0), single.size1_in(1)
        self.n_g = single.size1_in(3) - int(front)
        self.x, self.p = ca.MX.sym("x", self.n_x), ca.MX.sym("p", nlp["p"].numel())
        copies = ca.reshape(self.x[n_d : n_d + n_d * S], n_d, S)
        z = ca.reshape(self.x[n_d + n_d * S : n_d + (n_d + n_o) * S], n_o, S)
        self.X = ca.mtimes(selection_matrix(self.n, design), copies) + ca.mtimes(
            selection_matrix(self.n, other), z
        )
        self.P, self.weights = (
            ca.reshape(self.p[: self.n_p * S], self.n_p, S),
            self.p[self.n_p * S : self.n_p * S + S],
        )
        self.price = self.p[self.n_p * S + S] if front else None
        self.first = n_d * S  # scenario 0's rows (all of them), then the others' own rows
        self.rest = self.first + self.n_g
        self.tail = self.rest + len(scenario_rows) * (S - 1)  # the CVaR's rows, if any

    def place(self, s: int) -> ca.DM:
        """The n x n_x selection of scenario ``s``'s decision vector in the robust one."""
        n_d, n_o, S = self.design.size, self.other.size, self.S
        where = np.empty(self.n, dtype=int)
        where[self.design] = n_d + s * n_d + np.arange(n_d)
        where[self.other] = n_d + n_d * S + s * n_o + np.arange(n_o)
        return selection_matrix(self.n_x, where).T

    def rows(self, s: int) -> ca.DM:
        """The n_g x n_g_robust selection of scenario ``s``'s rows (scenario 0 has all of
        its rows; the others lack the design's own, Eq. 2.13/2.14, kept once)."""
        if s == 0:
            return selection_matrix(self.n_gr, self.first + np.arange(self.n_g)).T
        k = len(self.scenario_rows)
        robust_rows = self.rest + (s - 1) * k + np.arange(k)
        return ca.mtimes(
            selection_matrix(self.n_g, self.scenario_rows),
            selection_matrix(self.n_gr, robust_rows).T,
        )


def scenario_hessian(base, extra: list) -> ca.Function:
    """One scenario's Hessian of the Lagrangian: the single jump NLP's own (``hess_lag``) with
    the second derivatives of the ``extra`` expressions (of the single jump's ``x`` and
    ``p``: its apex row, and for a front NLP its second objective) added, each weighted.

    Returns
    -------
    casadi.Function
        ``(x, p, lam_f, lam_g) -> triu(H)``, ``lam_g`` the single jump's rows' multipliers
        and then the extra expressions' weights.
    """
    x, p = base.problem["x"], base.problem["p"]
    lam_extra = type(x).sym("lam_extra", len(extra))
    weighted = ca.dot(lam_extra, ca.vertcat(*extra))
    extra_hessian = ca.Function("extra_hess", [x, p, lam_extra],
                                [ca.triu(ca.hessian(weighted, x)[0])])  # fmt: skip
    single = base.pointwise.derivatives["hess_lag"]  # the single jump's assembled Hessian
    n_g = single.size1_in(3)
    X, P = ca.MX.sym("x", x.numel()), ca.MX.sym("p", p.numel())
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g + len(extra))
    H = single(X, P, lam_f, lam_g[:n_g]) + extra_hessian(X, P, lam_g[n_g:])
    return ca.Function("scenario_hess_l", [X, P, lam_f, lam_g], [H])


def lagrangian_hessian(layout: ScenarioLayout) -> ca.Function:
    """The robust NLP's Hessian of the Lagrangian, assembled from each scenario's own.

    The robust Lagrangian is a sum over the scenarios of the single jump's Lagrangian, at
    the scenario's decision vector and parameters, with its objective weighted (its share
    of the mean; for ``cvar``, minus the multiplier of its tail row) and its constraint
    rows' multipliers; the link rows and the CVaR's rows are linear. So its Hessian is the
    single jump NLP's own (sparse, assembled point by point) mapped over the scenarios
    and put in place. CasADi's Hessian of the mapped graph instead takes a
    forward-over-adjoint sweep of a whole scenario per colour of the Hessian (measured at
    4 scenarios: 34.7 ms an evaluation against 9.9 ms, and 4.0 s to build against 1.2 s).

    Returns
    -------
    casadi.Function
        ``(x, p, lam_f, lam_g) -> triu(H)``, as nlpsol's ``hess_lag`` option.
    """
    L, S, n = layout, layout.S, layout.n
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", L.n_gr)
    multipliers = ca.horzcat(*[ca.mtimes(L.rows(s), lam_g) for s in range(S)])
    if L.front:  # the objective's - price * (weighted mean of the second objectives)
        second_weights = -lam_f * L.price * L.weights.T / ca.sum1(L.weights)
        multipliers = ca.vertcat(multipliers, second_weights)
    if L.statistic == "mean":
        objective_weights = lam_f * L.weights.T / ca.sum1(L.weights)
    else:  # each f_s enters its tail row u_s - t - f_s >= 0
        objective_weights = -lam_g[L.tail : L.tail + S].T
    blocks = L.single.map(S, "thread", 2)(L.X, L.P, objective_weights, multipliers)
    total = ca.MX(L.n_x, L.n_x)
    for s in range(S):
        block = blocks[:, s * n : (s + 1) * n]
        full = block + block.T - ca.diag(ca.diag(block))  # the triangle made symmetric
        T = L.place(s)
        total += ca.mtimes([T.T, full, T])
    return ca.Function(
        "robust_hess_l", [L.x, L.p, lam_f, lam_g], [ca.triu(total)],
        ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"],
    )  # fmt: skip
