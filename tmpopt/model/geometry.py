"""Fabrication constraints, heights, compression and masses of a TMP jumper.

Generic over floats and CasADi expressions like :mod:`tmpopt.tmp`. Lengths in
metres, angles in radians, masses in kilograms.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from tmpopt.model.forcelaw import Geometry

#: Minimum main-fold margin of Eq. 2.14 [m].
MAIN_FOLD_MARGIN_M = 0.01


def crease_conflict_margin(geometry: Geometry):
    """Left side of Eq. 2.13, ``2 l - d cot(alpha) + 2 m cos(alpha)`` [m].

    Non-negative when the crease lines of the unit cell do not conflict.
    """
    g = geometry
    return 2 * g.l - g.d / ca.tan(g.alpha) + 2 * g.m * ca.cos(g.alpha)


def main_fold_margin(geometry: Geometry):
    """Eq. 2.14 as a margin, ``l - d / (2 tan(alpha)) - 0.01 m`` [m].

    Eq. 2.14 reads ``d / (2 tan(alpha)) - l <= -0.01 m``; this margin is
    non-negative exactly when it holds.
    """
    g = geometry
    return g.l - g.d / (2 * ca.tan(g.alpha)) - MAIN_FOLD_MARGIN_M


@dataclass(frozen=True)
class ConstraintViolation:
    """One violated fabrication constraint.

    Attributes
    ----------
    equation : str
        "2.13", "2.14" or "slenderness" (``design.max_slenderness``).
    description : str
        The constraint as printed in the thesis.
    margin_m : float
        The (negative) margin by which it is violated [m].
    """

    equation: str
    description: str
    margin_m: float

    @property
    def label(self) -> str:
        """The constraint as named in messages: Eq. 2.13, Eq. 2.14 or slenderness."""
        return f"Eq. {self.equation}" if self.equation[0].isdigit() else self.equation

    def message(self) -> str:
        """A one-line explanation with the size of the violation."""
        return f"violates {self.label} ({self.description}) by {-self.margin_m * 1e3:.3g} mm"


#: A written-down design satisfies Eq. 2.13 and 2.14 to within this [m]: a micrometre.
#: Writing a design to the precision a builder can fold, lengths to 1 um and angles to
#: 0.001 deg, moves the margins by up to about 1 um (at the thesis optimum,
#: d (2 sin^2 alpha)^-1 = 0.067 m/rad times 0.0005 deg is 0.6 um, and the rounding of d
#: another 0.4 um); folding is accurate to a tenth of a millimetre at best.
GIVEN_DESIGN_TOLERANCE_M = 1e-6
#: A written-down design that violates Eq. 2.13 or 2.14 by more than the tolerance but at
#: most this is accepted with a warning [m]: the accuracy of cutting and folding PET sheet
#: by hand (the sheet itself is 0.127 mm thick).
FABRICATION_ACCURACY_M = 1e-4


def check_design(geometry: Geometry) -> list[ConstraintViolation]:
    """Which of the fabrication constraints 2.13 and 2.14 a numeric design violates.

    Parameters
    ----------
    geometry : Geometry
        A design with numeric values.

    Returns
    -------
    list of ConstraintViolation
        Empty when the design satisfies both.
    """
    checks = (
        ("2.13", "2 l - d cot(alpha) + 2 m cos(alpha) >= 0", crease_conflict_margin(geometry)),
        ("2.14", "d / (2 tan(alpha)) - l <= -0.01 m", main_fold_margin(geometry)),
    )
    return [
        ConstraintViolation(equation, text, float(margin))
        for equation, text, margin in checks
        if float(margin) < 0
    ]


def slenderness_margin(geometry: Geometry, theta_M0, limit):
    """``limit * min(width, depth) - rest height`` [m]: non-negative when the slenderness
    is at most ``limit``; its size is the rest height still to spare."""
    width, depth = footprint(geometry, theta_M0)
    return limit * ca.fmin(width, depth) - rest_height(geometry, theta_M0)


def fabrication_violations(geometry: Geometry, theta_M0, limit) -> list[ConstraintViolation]:
    """Eq. 2.13, 2.14 and, with a ``limit``, the slenderness limit a numeric design
    violates (:func:`check_design` plus ``design.max_slenderness``)."""
    violations = check_design(geometry)
    if limit is not None:
        margin = float(slenderness_margin(geometry, theta_M0, limit))
        if margin < 0:
            violations.append(
                ConstraintViolation("slenderness", f"rest height / footprint <= {limit:g}", margin)
            )
    return violations


def rest_height(geometry: Geometry, theta_M0):
    """Resting bellow height ``N d sin(theta_M0)`` [m]."""
    return geometry.N * geometry.d * ca.sin(theta_M0)


def side_face_turn(alpha, theta_M):
    """Plan angle ``theta_G = 2 atan(tan(alpha) cos(theta_M))`` of the side face (Eq. 2.3) [rad]."""
    return 2 * ca.atan(ca.tan(alpha) * ca.cos(theta_M))


def footprint(geometry: Geometry, theta_M):
    """The bellow's two horizontal dimensions at main-fold angle ``theta_M`` [m].

    Every main fold is a horizontal hexagon in plan (the docs' "Buildability" page has
    the figure): per sheet the centre face ``2 l`` along x, a side face ``m`` on each side
    turned by ``theta_G`` (Eq. 2.3) towards the other sheet, and the flange ``c``
    parallel to the centre face, glued to the other sheet's. So

    * width (along the centre faces) ``2 (l + m cos(theta_G) + c)``;
    * depth (across the two sheets) ``2 m sin(theta_G)``.

    The depth vanishes at full extension (``theta_G = 0``, two flat sheets) and is largest
    folded flat (``theta_G = 2 alpha``): a small alpha gives the thin footprint of the
    thesis's Chapter 3. This is the section at a main fold: the accordion's zig-zag of the
    facets between main folds (they lean by ``90 deg - theta_M``, up to ``d cos(theta_M)
    / 2`` out of plumb) is left out, so the depth is the section's, not the envelope's.
    The slenderness limit of ``problems/buildable_optimum.yaml`` is set on this same
    measure.

    Returns
    -------
    width, depth : float or casadi expression
        [m].
    """
    g = geometry
    theta_G = side_face_turn(g.alpha, theta_M)
    return 2 * (g.l + g.m * ca.cos(theta_G) + g.c), 2 * g.m * ca.sin(theta_G)


def slenderness(geometry: Geometry, theta_M0):
    """Rest height over the smaller footprint dimension, ``N d sin(theta_M0) / min(w, D)``.

    A column's proneness to buckle under compression: the thesis's N = 10, alpha = 30 deg
    bellow (12.0) buckled, its N = 8 rebuild (9.6) and the alpha = 50 deg linear TMP (2.2)
    did not (Table 3.4).
    """
    width, depth = footprint(geometry, theta_M0)
    return rest_height(geometry, theta_M0) / ca.fmin(width, depth)


def full_extension_height(geometry: Geometry):
    """Bellow height at full extension ``N d`` (theta_M = 90 deg) [m]."""
    return geometry.N * geometry.d


def final_main_fold_angle(folding_ratio):
    """Final main-fold angle from the folding ratio, Eq. 2.7 [rad]."""
    return ca.pi / 2 * (1 - folding_ratio)


def compression_from_folding_ratio(geometry: Geometry, theta_M0, folding_ratio):
    """Compression ``u`` that reaches the folding ratio FR (Eq. 2.7) [m].

    ``u = N d (sin(theta_M0) - sin(theta_Mf))`` with ``theta_Mf = 90 deg (1 - FR)``.
    """
    return (
        geometry.N * geometry.d * (ca.sin(theta_M0) - ca.sin(final_main_fold_angle(folding_ratio)))
    )


def folding_ratio_from_compression(geometry: Geometry, theta_M0, u):
    """Folding ratio reached at compression ``u`` (inverse of Eq. 2.7) [-]."""
    theta_Mf = ca.asin(ca.sin(theta_M0) - u / (geometry.N * geometry.d))
    return 1 - theta_Mf / (ca.pi / 2)


def sheet_mass(geometry: Geometry, thickness_m, density_kg_m3):
    """Appendix C's sheet term of each end mass [kg]: half the bellow's PET.

    ``thickness * density * 2 (c + l + m) d N``. The flat pattern
    (:mod:`tmpopt.model.pattern`) has two sheets of ``2 (l + m + c)`` by ``N d`` each, so
    the bellow weighs twice this (0.159 N and 0.125 N for the two jumpers of Table 3.4,
    which the thesis weighed at 0.17 N and 0.12 N): with ``mass_share`` 1 each end mass
    carries half of the bellow, and the bellow's mass is counted once.
    """
    g = geometry
    return thickness_m * density_kg_m3 * 2 * (g.c + g.l + g.m) * g.d * g.N


def end_masses(geometry: Geometry, attached_kg, thickness_m, density_kg_m3, mass_share):
    """Lumped end masses ``m_i = attached_i + share * sheet mass`` [kg] (Appendix C).

    Appendix C lumps the whole sheet mass at each end (``mass_share = 1``).

    Returns
    -------
    m1, m2 : float or casadi expression
        Lower and upper end masses [kg].
    """
    sheet = sheet_mass(geometry, thickness_m, density_kg_m3)
    return attached_kg[0] + mass_share * sheet, attached_kg[1] + mass_share * sheet
