"""The check that an NLP's assembled derivatives (tmpopt.numerics.pointwise) are CasADi's
own of the same NLP written out, shared by the design NLP's and the trajectory fit's tests."""

from __future__ import annotations

import casadi as ca
import numpy as np


def relative(a, b) -> float:
    """The largest entry of ``a - b`` over the largest of ``b``."""
    difference = float(ca.norm_inf(ca.densify(ca.DM(a) - ca.DM(b))))
    return difference / float(ca.norm_inf(ca.densify(ca.DM(b))))


def assert_assembled_equal_casadis(pointwise, written: dict, x0, p0, lam_g, sigma=0.7):
    """At ``(x0, p0)`` with multipliers ``(sigma, lam_g)``: the assembled Jacobian, Hessian
    of the Lagrangian, gradient and constraints equal CasADi's derivatives of ``written``
    (``{"x", "p", "f", "g"}``, SX or MX) to 1e-13 relative, and the assembled sparsity
    holds every nonzero of CasADi's. Returns CasADi's constraint values at the point."""
    x, p = written["x"], written["p"]
    symbol = type(x)
    s, lam = symbol.sym("sigma"), symbol.sym("lam", np.size(lam_g))
    lagrangian = s * written["f"] + ca.dot(lam, written["g"])
    reference_jacobian = ca.Function("J", [x, p], [ca.jacobian(written["g"], x)])(x0, p0)
    reference_hessian = ca.Function("H", [x, p, s, lam], [ca.triu(ca.hessian(lagrangian, x)[0])])(
        x0, p0, sigma, lam_g
    )
    reference_gradient = ca.Function("df", [x, p], [ca.gradient(written["f"], x)])(x0, p0)
    reference_g = ca.Function("g", [x, p], [written["g"]])(x0, p0)

    derivatives = pointwise.derivatives
    g_value, jacobian = derivatives["jac_g"](x0, p0)
    hessian = derivatives["hess_lag"](x0, p0, sigma, lam_g)
    assert relative(jacobian, reference_jacobian) < 1e-13
    assert relative(hessian, reference_hessian) < 1e-13
    assert relative(derivatives["grad_f"](x0, p0)[1], reference_gradient) < 1e-13
    assert relative(g_value, reference_g) < 1e-13
    assert relative(pointwise.oracle(x0, p0)[1], reference_g) < 1e-13
    for mine, theirs in ((jacobian, reference_jacobian), (hessian, reference_hessian)):
        union = ca.DM(mine).sparsity() + ca.DM(theirs).sparsity()
        assert union.nnz() == ca.DM(mine).nnz()
    return reference_g
