"""tmpopt: optimal design of Tachi-Miura polyhedron (TMP) origami spring jumpers.

The public API mirrors the command line::

    import tmpopt
    problem = tmpopt.load_problem("problems/nonlinear_jumper.yaml")
    result = tmpopt.simulate(problem)
    print(result.airtime_s, result.clearance_m)
    result.to_frame()          # one-row summary table
"""

from tmpopt.damping import equivalent_damping
from tmpopt.errors import DataError, ModelDomainError, ProblemError, SolveError, TmpoptError
from tmpopt.forcecurve import ForceCurve, force_curve
from tmpopt.problem import Problem, load_problem, problem_from_dict
from tmpopt.simulate import JumpModel, JumpResult, SimulationSettings, simulate, simulate_model

__version__ = "0.1.0"

__all__ = [
    "DataError",
    "ForceCurve",
    "JumpModel",
    "JumpResult",
    "ModelDomainError",
    "Problem",
    "ProblemError",
    "SimulationSettings",
    "SolveError",
    "TmpoptError",
    "__version__",
    "equivalent_damping",
    "force_curve",
    "load_problem",
    "problem_from_dict",
    "simulate",
    "simulate_model",
]
