"""The force law as numbers: a compiled CasADi function of one parameter vector, and the
fold states where it is not twice differentiable.

:mod:`tmpopt.model.forcelaw` writes Eq. 2.1-2.9 once, for floats and symbols alike; this
module packs a design and a crease model into the flat parameter vector that compiled
functions (the simulator's right-hand sides, sampled curves) take.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from tmpopt.model.forcelaw import Crease, ForceLaw, Geometry


def kink_fold_states(geometry: Geometry, crease: Crease) -> np.ndarray:
    """Fold states ``s`` in (0, 1) where a fold angle crosses a fold limit.

    The stiffening of Eq. 2.8/2.9 is C1 but not C2 at theta_1 and theta_2, for the
    main fold and the sub fold alike, so the force law has a jump in its second
    derivative there. A high-order integrator that steps across such a kink loses
    its order in that step while its error estimate may not notice (a property test
    found a 1.8e-6 relative energy error from one step at rtol 1e-11); the simulator
    stops and restarts at these states instead.

    Returns
    -------
    numpy.ndarray
        Sorted fold states [-]; empty when the crease model has no stiffening.
    """
    if not crease.stiffening:
        return np.zeros(0)
    states = []
    for limit in (crease.theta_1, crease.theta_2):
        if 0.0 < limit < math.pi / 2:
            states.append(math.sin(limit))  # main fold: theta_M = asin(s)
            # Sub fold: Eq. 2.3/2.4 solved for s at theta_S = limit, in closed form
            # (sin(theta_G / 2) = cos(limit) sin(alpha), tan(theta_G / 2) = tan(alpha)
            # cos(theta_M)): s = sin(limit) / sqrt(1 - cos^2(limit) sin^2(alpha)). It
            # replaces a root search, whose scipy import cost each forked worker 0.4-0.6 s.
            s_sub = math.sin(limit) / math.sqrt(
                1.0 - (math.cos(limit) * math.sin(geometry.alpha)) ** 2
            )
            if 0.0 < s_sub < 1.0:
                states.append(s_sub)
    return np.array(sorted(states))


#: Order of the entries of the parameter vector of :func:`force_function`.
PARAMETER_NAMES = ("N", "c", "d", "l", "m", "alpha", *Crease.FIELDS)


def pack_parameters(geometry: Geometry, crease: Crease) -> list:
    """The parameter vector of :func:`force_function` for a geometry and crease model."""
    return [
        geometry.N,
        geometry.c,
        geometry.d,
        geometry.l,
        geometry.m,
        geometry.alpha,
        *crease.to_vector(),
    ]


def unpack_parameters(p, stiffening: bool = True) -> tuple[Geometry, Crease]:
    """Inverse of :func:`pack_parameters` for a CasADi vector ``p``."""
    values = {name: p[i] for i, name in enumerate(PARAMETER_NAMES)}
    geometry = Geometry(**{k: values[k] for k in ("N", "c", "d", "l", "m", "alpha")})
    crease = Crease.from_vector([values[k] for k in Crease.FIELDS], stiffening)
    return geometry, crease


@functools.lru_cache(maxsize=2)
def force_function(stiffening: bool = True) -> ca.Function:
    """The force law as a compiled ``casadi.Function`` (built once, then cached).

    Signature ``(s, p) -> (F, F_main, F_sub, energy)`` where ``s`` is the fold
    state (a scalar, or a row vector to evaluate many states at once), ``p``
    the parameter vector of :data:`PARAMETER_NAMES` (angles in radians), ``F``
    and its parts in newtons and ``energy`` the stored energy in joules.

    Parameters
    ----------
    stiffening : bool
        Include the fold-limit stiffening Eq. 2.8/2.9.
    """
    s = ca.SX.sym("s")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    law = ForceLaw(*unpack_parameters(p, stiffening=stiffening))
    F_main, F_sub = law.components(s)
    energy = law.energy(s)
    return ca.Function(
        "tmp_force" if stiffening else "tmp_force_unstiffened",
        [s, p],
        [F_main + F_sub, F_main, F_sub, energy],
        ["s", "p"],
        ["F", "F_main", "F_sub", "energy"],
    )
