"""Planning the next experiment (``tmpopt plan``): the candidate experiments, what each
would record under each rival model, the two criteria, and the plan."""

from tmpopt.calibration.planning.criteria import Model, Precision
from tmpopt.calibration.planning.experiments import (
    Costs,
    CyclesExperiment,
    SummaryExperiment,
    VideoExperiment,
    candidates,
)
from tmpopt.calibration.planning.plan import (
    DECIDE_PROBABILITY,
    Assessment,
    answer,
    plan_experiments,
)
from tmpopt.calibration.planning.predictions import Noise, Predictor
from tmpopt.calibration.planning.rivals import Rivals, from_calibration, from_effects

__all__ = [
    "DECIDE_PROBABILITY",
    "Assessment",
    "Costs",
    "Model",
    "Noise",
    "Precision",
    "Predictor",
    "Rivals",
    "SummaryExperiment",
    "CyclesExperiment",
    "VideoExperiment",
    "answer",
    "candidates",
    "from_calibration",
    "from_effects",
    "plan_experiments",
]
