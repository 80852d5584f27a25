"""Equivalent viscous damping from measured hysteresis (Eq. 3.6-3.8).

Section 3.4 of the design document replaces the bellow's structural damping by
a viscous damper C: the energy lost in a quasi-static compression cycle gives
an equivalent damping ratio (Blandon's method), and the two-mass natural
frequency of an ideal linear spring turns it into C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tmpopt.errors import ProblemError


@dataclass(frozen=True)
class EquivalentDamping:
    """Result of :func:`equivalent_damping`.

    Attributes
    ----------
    zeta_eq : float
        Equivalent damping ratio, E_dissipated / (4 pi E_stored) [-] (Eq. 3.6).
    omega_n_rad_s : float
        Natural frequency of the two-mass linear system [rad/s] (Eq. 3.7).
    stiffness_N_m : float
        Stiffness k of the ideal linear spring used [N/m].
    damping_Ns_m : float
        The viscous damping constant C = 2 (m1 + m2) zeta_eq omega_n [N s/m] (Eq. 3.8).
    """

    zeta_eq: float
    omega_n_rad_s: float
    stiffness_N_m: float
    damping_Ns_m: float


def equivalent_damping(
    m1: float,
    m2: float,
    stiffness_N_m: float,
    *,
    efficiency: float | None = None,
    dissipated_over_stored: float | None = None,
) -> EquivalentDamping:
    """Viscous damping equivalent to a measured hysteresis loop (Eq. 3.6-3.8).

    Parameters
    ----------
    m1, m2 : float
        End masses [kg].
    stiffness_N_m : float
        Stiffness of the ideal linear spring, final force / final displacement [N/m].
    efficiency : float, optional
        Energy efficiency eta = E_expansion / E_compression (Eq. 3.1) [-]; the
        dissipated energy is then (1 - eta) of the stored (compression) energy.
    dissipated_over_stored : float, optional
        E_dissipated / E_stored directly; give exactly one of the two.

    Returns
    -------
    EquivalentDamping
    """
    if (efficiency is None) == (dissipated_over_stored is None):
        raise ProblemError("give exactly one of efficiency or dissipated_over_stored")
    if efficiency is not None:
        if not 0 < efficiency <= 1:
            raise ProblemError(f"efficiency must be in (0, 1], got {efficiency!r}")
        dissipated_over_stored = 1.0 - efficiency
    if dissipated_over_stored < 0:
        raise ProblemError(f"dissipated_over_stored must be >= 0, got {dissipated_over_stored!r}")
    if min(m1, m2, stiffness_N_m) <= 0:
        raise ProblemError("masses and stiffness must be positive")
    zeta = dissipated_over_stored / (4 * math.pi)
    omega = math.sqrt(stiffness_N_m * (m1 + m2) / (m1 * m2))
    return EquivalentDamping(
        zeta_eq=zeta,
        omega_n_rad_s=omega,
        stiffness_N_m=stiffness_N_m,
        damping_Ns_m=2 * (m1 + m2) * zeta * omega,
    )
