"""tmpopt: optimal design of Tachi-Miura polyhedron (TMP) origami spring jumpers.

The public API mirrors the command line::

    import tmpopt
    problem = tmpopt.load_problem("problems/nonlinear_jumper.yaml")
    result = tmpopt.simulate(problem)
    print(result.airtime_s, result.clearance_m)
    result.to_frame()          # one-row summary table

The package is layered (each layer imports only those below it, checked by
import-linter): ``cli``; ``report`` and ``calibration``; ``design``; ``numerics`` and
``runtime``; ``model``. The names below are loaded on first use, so that
``import tmpopt`` stays cheap.
"""

from __future__ import annotations

import importlib

from tmpopt.errors import DataError, ModelDomainError, ProblemError, SolveError, TmpoptError

__version__ = "0.2.0"

#: Public name -> the module that defines it.
_PUBLIC = {
    "equivalent_damping": "tmpopt.model.damping",
    "Problem": "tmpopt.model.problem",
    "load_problem": "tmpopt.model.problem",
    "problem_from_dict": "tmpopt.model.problem",
    "Design": "tmpopt.model.design",
    "ForceCurve": "tmpopt.numerics.forcecurve",
    "force_curve": "tmpopt.numerics.forcecurve",
    "JumpModel": "tmpopt.numerics.simulate",
    "JumpResult": "tmpopt.numerics.simulate",
    "SimulationSettings": "tmpopt.numerics.simulate",
    "simulate": "tmpopt.numerics.simulate",
    "simulate_model": "tmpopt.numerics.simulate",
}

__all__ = [
    "DataError",
    "ModelDomainError",
    "ProblemError",
    "SolveError",
    "TmpoptError",
    "__version__",
    *sorted(_PUBLIC),
]


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'tmpopt' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
