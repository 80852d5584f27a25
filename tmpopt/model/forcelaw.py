"""The TMP bellow's force law: kinematics, crease stiffness, fold-limit stiffening.

This is the only module where Eq. 2.1-2.9 of the design document are written.
Every function is generic: its arguments may be Python floats, NumPy scalars
or CasADi ``SX``/``MX``/``DM`` expressions, so the same code serves the
simulator (numbers), the collocation NLP (symbols) and the plots.

Conventions
-----------
* Lengths in metres, angles in radians, forces in newtons, energies in joules.
* ``u`` is the compression of the bellow from its resting height (positive =
  compressed, negative = extended beyond rest).
* ``s = sin(theta_M) = h / (N d)`` is the dimensionless fold state, where ``h``
  is the bellow height (Eq. 2.2 rearranged). ``s`` lies in (0, 1); ``s = 1`` is
  full extension (theta_M = 90 deg), ``s -> 0`` is the flat-folded bellow.
* The force ``F`` is the bellow's reaction: positive pushes the two end masses
  apart (compression), negative pulls them together (tension).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

#: Numeric constant that Eq. 2.1 carries in front of both crease terms.
_VIRTUAL_WORK_FACTOR = 32.0


@dataclass(frozen=True)
class Geometry:
    """Geometric parameters of a TMP bellow (Figure 2.1).

    Parameters
    ----------
    N : int or casadi expression
        Number of unit cells [-].
    c, d, l, m : float or casadi expression
        Main-fold segment lengths c, l, m and unit-cell height d [m].
    alpha : float or casadi expression
        Sub-fold angle relative to the main folds [rad].
    """

    N: Any
    c: Any
    d: Any
    l: Any  # noqa: E741 - the thesis's name for this length
    m: Any
    alpha: Any


@dataclass(frozen=True)
class Crease:
    """Crease stiffness model (Eq. 2.5, 2.6, 2.8, 2.9).

    Parameters
    ----------
    kM_hat, kS_hat : float or casadi expression
        Per-unit-length torsional stiffness of the main- and sub-folds [N/rad]
        (N m/rad per metre of crease).
    theta_M0 : float or casadi expression
        Resting main-fold angle [rad].
    theta_1, theta_2 : float or casadi expression
        Lower and upper fold-angle limits where the stiffening starts [rad]
        (38 and 70 deg in the thesis).
    main_fold_factor : float
        Multiplier of the main-fold term: 1.0 as printed in Eq. 2.1, 0.4 as in
        the thesis's Appendix A code.
    stiffening : bool
        Whether Eq. 2.8/2.9 apply; ``False`` gives the unmodified Eq. 2.1
        (the dashed curves of Figure 2.2).
    """

    kM_hat: Any
    kS_hat: Any
    theta_M0: Any
    theta_1: Any
    theta_2: Any
    main_fold_factor: Any = 1.0
    stiffening: bool = True

    #: The order of the crease's numbers in every parameter vector that holds them (the
    #: compiled force law, the design NLP, the linear fit): :meth:`to_vector`.
    FIELDS = ("kM_hat", "kS_hat", "theta_M0", "theta_1", "theta_2", "main_fold_factor")

    def to_vector(self) -> list:
        """The crease's numbers in the order of :attr:`FIELDS` (``stiffening`` is not one)."""
        return [getattr(self, name) for name in self.FIELDS]

    @classmethod
    def from_vector(cls, values, stiffening: bool = True) -> Crease:
        """The crease of :meth:`to_vector`'s ``values`` (numbers or CasADi symbols)."""
        return cls(*values, stiffening=stiffening)


@dataclass(frozen=True)
class FoldAngles:
    """Fold angles of the bellow at one state [rad] (Eq. 2.2-2.4)."""

    theta_M: Any
    theta_G: Any
    theta_S: Any


def fold_state_from_displacement(u, geometry: Geometry, theta_M0):
    """Fold state ``s = sin(theta_M)`` at compression ``u`` (Eq. 2.2).

    Parameters
    ----------
    u : float or casadi expression
        Compression from the resting height [m].
    geometry : Geometry
    theta_M0 : float or casadi expression
        Resting main-fold angle [rad].

    Returns
    -------
    s : same type as ``u``
        ``sin(theta_M)`` [-]; the model's domain is 0 < s < 1.
    """
    return ca.sin(theta_M0) - u / (geometry.N * geometry.d)


def displacement_from_fold_state(s, geometry: Geometry, theta_M0):
    """Compression ``u`` [m] at fold state ``s`` (inverse of Eq. 2.2)."""
    return (ca.sin(theta_M0) - s) * geometry.N * geometry.d


def fold_angles(s, alpha) -> FoldAngles:
    """Main-, G- and sub-fold angles at fold state ``s`` (Eq. 2.2-2.4).

    Parameters
    ----------
    s : float or casadi expression
        ``sin(theta_M)`` in (0, 1) [-].
    alpha : float or casadi expression
        Sub-fold angle [rad].

    Returns
    -------
    FoldAngles
        theta_M, theta_G, theta_S [rad].
    """
    return _angles(ca.asin(s), ca.sqrt(1 - s**2), alpha)


def fold_angles_at(theta_M, alpha) -> FoldAngles:
    """Fold angles at main-fold angle ``theta_M`` [rad] (Eq. 2.3, 2.4)."""
    return _angles(theta_M, ca.cos(theta_M), alpha)


def _angles(theta_M, cos_theta_M, alpha) -> FoldAngles:
    theta_G = 2 * ca.atan(ca.tan(alpha) * cos_theta_M)
    theta_S = ca.acos(ca.sin(theta_G / 2) / ca.sin(alpha))
    return FoldAngles(theta_M=theta_M, theta_G=theta_G, theta_S=theta_S)


def crease_stiffness(geometry: Geometry, crease: Crease):
    """Unmodified total crease stiffness of one unit cell (Eq. 2.5, 2.6).

    Returns
    -------
    kM0, kS0 : float or casadi expression
        Main-fold stiffness kM_hat (l + m + c) and sub-fold stiffness
        kS_hat d / sin(alpha) [N m/rad].
    """
    g = geometry
    kM0 = crease.kM_hat * (g.l + g.m + g.c)
    kS0 = crease.kS_hat * g.d / ca.sin(g.alpha)
    return kM0, kS0


def crease_lengths(geometry: Geometry):
    """Main-fold and sub-fold crease lengths of one unit cell [m] (Eq. 2.5, 2.6)."""
    g = geometry
    return g.l + g.m + g.c, g.d / ca.sin(g.alpha)


def _lower_rate(theta_1):
    return ca.pi / (3.5 * theta_1)


def _upper_rate(theta_2):
    return ca.pi / (2 * ca.pi - 3.5 * theta_2)


def stiffening_factor(theta, theta_1, theta_2):
    """Fold-limit stiffening multiplier k / k0 of Eq. 2.8/2.9, branch-free.

    ``1 / (cos^2(a1 min(theta - theta_1, 0)) cos^2(a2 max(theta - theta_2, 0)))``
    with ``a1 = pi / (3.5 theta_1)`` and ``a2 = pi / (2 pi - 3.5 theta_2)``.
    It equals the piecewise sec^2 law exactly, is C1 at both limits, and,
    unlike a CasADi ``if_else`` (which evaluates both branches), never
    evaluates the upper branch's sec^2 at small angles where it is singular
    (near 12.5 deg for theta_2 = 70 deg).

    Parameters
    ----------
    theta : float or casadi expression
        Fold angle [rad].
    theta_1, theta_2 : float or casadi expression
        Fold limits [rad].
    """
    below = ca.fmin(theta - theta_1, 0)
    above = ca.fmax(theta - theta_2, 0)
    return 1 / (
        ca.cos(_lower_rate(theta_1) * below) ** 2 * ca.cos(_upper_rate(theta_2) * above) ** 2
    )


def _stiffening(theta, crease: Crease):
    if not crease.stiffening:
        return 1.0
    return stiffening_factor(theta, crease.theta_1, crease.theta_2)


def rest_angles(geometry: Geometry, crease: Crease) -> FoldAngles:
    """Fold angles at the resting height (u = 0)."""
    return fold_angles(ca.sin(crease.theta_M0), geometry.alpha)


class ForceLaw:
    """The force law of one design, with its design-dependent parts computed once.

    Evaluating the law at many fold states (a trajectory, a collocation grid)
    through one ``ForceLaw`` shares the rest angles and crease stiffnesses
    between all states; in a CasADi graph this keeps the expression (and its
    derivatives) small.

    Parameters
    ----------
    geometry : Geometry
    crease : Crease
    """

    def __init__(self, geometry: Geometry, crease: Crease):
        self.geometry = geometry
        self.crease = crease
        self.rest = rest_angles(geometry, crease)
        self.kM0, self.kS0 = crease_stiffness(geometry, crease)

    def _reduced_components(self, theta_M, s, cos_theta_M):
        # Eq. 2.1 without its 1 / cos(theta_M) factor: regular up to full extension.
        g, crease = self.geometry, self.crease
        angles = _angles(theta_M, cos_theta_M, g.alpha)
        kM = self.kM0 * _stiffening(angles.theta_M, crease)
        kS = self.kS0 * _stiffening(angles.theta_S, crease)
        lead = -_VIRTUAL_WORK_FACTOR / g.d
        main = lead * crease.main_fold_factor * kM * (g.N - 1) / g.N * (theta_M - self.rest.theta_M)
        sub = (
            lead
            * kS
            * ca.cos(angles.theta_G / 2) ** 3
            * s
            / (ca.cos(g.alpha) * ca.sin(angles.theta_S))
            * (angles.theta_S - self.rest.theta_S)
        )
        return main, sub

    def components(self, s):
        """Main-fold and sub-fold terms of Eq. 2.1 at fold state ``s`` [N]."""
        cos_theta_M = ca.sqrt(1 - s**2)
        main, sub = self._reduced_components(ca.asin(s), s, cos_theta_M)
        return main / cos_theta_M, sub / cos_theta_M

    def force_times_cos_at(self, theta_M):
        """``F cos(theta_M)`` at main-fold angle ``theta_M`` [N].

        The force of Eq. 2.1 grows like 1 / cos(theta_M) towards full extension;
        this product is regular there, which is what a time transformation
        ``dt = cos(theta_M) dtau`` of the dynamics needs.
        """
        main, sub = self._reduced_components(theta_M, ca.sin(theta_M), ca.cos(theta_M))
        return main + sub

    def force(self, s):
        """Bellow force at fold state ``s`` [N]; positive pushes the end masses apart."""
        F_main, F_sub = self.components(s)
        return F_main + F_sub

    def energy(self, s):
        """Elastic energy stored at fold state ``s`` [J], zero at rest.

        Closed form of ``integral_0^u F du`` (see :func:`_stiffened_antiderivative`);
        positive for every state other than rest, in compression and in extension.
        """
        g, crease = self.geometry, self.crease
        angles = fold_angles(s, g.alpha)

        def crease_energy(theta, theta_ref):
            return _stiffened_antiderivative(theta, theta_ref, crease) - _stiffened_antiderivative(
                theta_ref, theta_ref, crease
            )

        main = (
            _VIRTUAL_WORK_FACTOR
            * crease.main_fold_factor
            * self.kM0
            * (g.N - 1)
            * crease_energy(angles.theta_M, self.rest.theta_M)
        )
        sub = (
            _VIRTUAL_WORK_FACTOR * self.kS0 * g.N * crease_energy(angles.theta_S, self.rest.theta_S)
        )
        return main + sub


def force_components(s, geometry: Geometry, crease: Crease):
    """Main-fold and sub-fold parts of the bellow force at fold state ``s`` (Eq. 2.1).

    Parameters
    ----------
    s : float or casadi expression
        ``sin(theta_M)`` in (0, 1) [-].
    geometry : Geometry
    crease : Crease

    Returns
    -------
    F_main, F_sub : float or casadi expression
        The two terms of Eq. 2.1 [N]; their sum is the bellow force. The
        main-fold term carries ``crease.main_fold_factor``.
    """
    return ForceLaw(geometry, crease).components(s)


def force(s, geometry: Geometry, crease: Crease):
    """Bellow force at fold state ``s`` [N] (Eq. 2.1 with Eq. 2.8/2.9).

    See :func:`force_components`; positive pushes the end masses apart.
    """
    return ForceLaw(geometry, crease).force(s)


def _stiffened_antiderivative(theta, theta_ref, crease: Crease):
    """An antiderivative in theta of ``k(theta)/k0 * (theta - theta_ref)``.

    Eq. 2.1 is the derivative of a crease energy: each term equals
    ``32 n k(theta) (theta - theta_0) dtheta/du`` (n = N - 1 main folds,
    n = N sub-folds), so the stored energy is the integral of
    ``k(theta) (theta - theta_0)`` over the fold angle. With the sec^2
    stiffening, ``int (x - x0) sec^2(a (x - xb)) dx
    = (x - x0) tan(a (x - xb)) / a + ln cos(a (x - xb)) / a^2``.
    """
    if not crease.stiffening:
        return 0.5 * (theta - theta_ref) ** 2
    t1, t2 = crease.theta_1, crease.theta_2
    a1, a2 = _lower_rate(t1), _upper_rate(t2)
    below = ca.fmin(theta - t1, 0)
    above = ca.fmax(theta - t2, 0)
    middle = ca.fmin(ca.fmax(theta, t1), t2)
    return (
        0.5 * (middle - theta_ref) ** 2
        + (t1 + below - theta_ref) * ca.tan(a1 * below) / a1
        + ca.log(ca.cos(a1 * below)) / a1**2
        + (t2 + above - theta_ref) * ca.tan(a2 * above) / a2
        + ca.log(ca.cos(a2 * above)) / a2**2
    )


def stored_energy(s, geometry: Geometry, crease: Crease):
    """Elastic energy stored in the bellow at fold state ``s`` [J], zero at rest.

    See :meth:`ForceLaw.energy`. Used for energy ledgers and conservation checks.
    """
    return ForceLaw(geometry, crease).energy(s)
