"""The jumper in the design NLP's symbols.

:func:`symbolic_jumper` writes the geometry, crease model and end masses as expressions
of the NLP's design variables (lengths in millimetres, alpha in radians) and parameters.
"""

from __future__ import annotations

from tmpopt.model import forcelaw
from tmpopt.model import geometry as geo
from tmpopt.numerics.nlp.collocation import Blocks

#: Decision lengths are in millimetres (metres times MM), so that all variables are of
#: order 1-100.
MM = 1e3


def symbolic_jumper(P: Blocks, V: Blocks, stiffening: bool):
    """Geometry, crease model and masses as expressions of the design variables."""
    lengths = V.symbol("lengths_mm", 4)
    alpha = V.symbol("alpha")
    N = P.symbol("N")
    geometry = forcelaw.Geometry(
        N=N,
        c=lengths[0] / MM,
        d=lengths[1] / MM,
        l=lengths[2] / MM,
        m=lengths[3] / MM,
        alpha=alpha,
    )
    crease = forcelaw.Crease.from_vector([P.symbol(n) for n in forcelaw.Crease.FIELDS], stiffening)
    attached = (P.symbol("attached_m1"), P.symbol("attached_m2"))
    m1, m2 = geo.end_masses(
        geometry,
        attached,
        P.symbol("sheet_thickness"),
        P.symbol("sheet_density"),
        P.symbol("mass_share"),
    )
    return geometry, crease, m1, m2
