"""The design NLP: the two-phase jump by collocation, the jumper in the NLP's symbols, the
pointwise functions.

* :mod:`~tmpopt.numerics.nlp.collocation`: direct collocation on Legendre-Gauss-Radau
  points, and named NLP blocks.
* :mod:`~tmpopt.numerics.nlp.grid`: the NLP's discretisation (one solver per grid).
* :mod:`~tmpopt.numerics.nlp.jump_nlp`: the two-phase jump as one symbolic NLP: geometry,
  trajectory and objective together.
* :mod:`~tmpopt.numerics.nlp.jump_points`: the design NLP's pointwise functions: everything
  nonlinear at one collocation point.
* :mod:`~tmpopt.numerics.nlp.symbolic_jumper`: the jumper in the design NLP's symbols.
"""

from tmpopt.numerics.nlp.collocation import (
    Blocks,
    CollocatedPhase,
    RadauScheme,
    collocate,
)
from tmpopt.numerics.nlp.jump_nlp import (
    Grid,
    JumpNLP,
    build_jump_nlp,
    cached_jump_nlp,
    problem_jump_nlp,
    segment_taus,
    segments,
)
from tmpopt.numerics.nlp.jump_points import Jumper, jump_point_functions, sundman_rates
from tmpopt.numerics.nlp.symbolic_jumper import symbolic_jumper

__all__ = [
    "Blocks",
    "CollocatedPhase",
    "Grid",
    "JumpNLP",
    "Jumper",
    "RadauScheme",
    "build_jump_nlp",
    "cached_jump_nlp",
    "collocate",
    "jump_point_functions",
    "sundman_rates",
    "problem_jump_nlp",
    "segment_taus",
    "segments",
    "symbolic_jumper",
]
