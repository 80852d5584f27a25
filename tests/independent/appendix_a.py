"""The TMP force law as the thesis's Appendix A computes it, in NumPy, with Eq. 2.1's
main-fold factor as a parameter (Appendix A's code has 0.4; Eq. 2.1 as printed, 1).

Written from the thesis, line by line, independently of tmpopt's branch-free form: the
stiffening of Eq. 2.8/2.9 is the piecewise sec^2 law, angles are handled in degrees as
the MATLAB code does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Bellow:
    """A TMP bellow: N cells, lengths [m], alpha [deg], crease stiffness per length [N/rad]."""

    N: int
    c: float
    d: float
    l: float  # noqa: E741 - the thesis's name
    m: float
    alpha_deg: float
    km_pul: float
    ks_pul: float
    theta_M0_deg: float = 60.0
    theta_1_deg: float = 38.0
    theta_2_deg: float = 70.0
    main_fold_factor: float = 1.0

    @property
    def rest_height(self) -> float:
        return self.N * self.d * math.sin(math.radians(self.theta_M0_deg))

    @property
    def full_height(self) -> float:
        return self.N * self.d

    def sheet_mass(self, thickness=0.000127, density=1383.9952) -> float:
        """Appendix C: thickness (c + l + m) 2 d N density."""
        return thickness * (self.c + self.l + self.m) * 2 * self.d * self.N * density


def _inflate(k0, theta, theta_1, theta_2):
    """Eq. 2.8/2.9 in radians, by branch."""
    if theta < theta_1:
        return k0 / math.cos(math.pi * (theta - theta_1) / (3.5 * theta_1)) ** 2
    if theta > theta_2:
        return k0 / math.cos(math.pi * (theta - theta_2) / (2 * math.pi - 3.5 * theta_2)) ** 2
    return k0


def force(bellow: Bellow, u: float) -> float:
    """Bellow force [N] at compression u [m] from rest (positive pushes the ends apart)."""
    b = bellow
    alpha = math.radians(b.alpha_deg)
    theta_M0 = math.radians(b.theta_M0_deg)
    t1, t2 = math.radians(b.theta_1_deg), math.radians(b.theta_2_deg)
    theta_G0 = 2 * math.atan(math.tan(alpha) * math.cos(theta_M0))
    theta_S0 = math.acos(math.sin(0.5 * theta_G0) / math.sin(alpha))
    theta_M = math.asin(math.sin(theta_M0) - u / (b.N * b.d))
    theta_G = 2 * math.atan(math.tan(alpha) * math.cos(theta_M))
    theta_S = math.acos(math.sin(0.5 * theta_G) / math.sin(alpha))
    km = b.km_pul * (b.l + b.m + b.c)
    ks = b.ks_pul * (b.d / math.sin(alpha))
    ls = (-32 * math.cos(0.5 * theta_G) ** 3 * math.sin(theta_M)) / (
        b.d * math.cos(theta_M) * math.cos(alpha) * math.sin(theta_S)
    )
    fs = ls * _inflate(ks, theta_S, t1, t2) * (theta_S - theta_S0)
    lm = (-32 * (b.N - 1) * b.main_fold_factor) / (b.N * b.d * math.cos(theta_M))
    fm = lm * _inflate(km, theta_M, t1, t2) * (theta_M - theta_M0)
    return fm + fs


def force_at_height(bellow: Bellow, h: float) -> float:
    """Bellow force [N] at bellow height h [m]."""
    return force(bellow, bellow.rest_height - h)


def forces(bellow: Bellow, u) -> np.ndarray:
    """:func:`force` at every compression of an array [N]."""
    return np.array([force(bellow, float(x)) for x in np.ravel(u)])
