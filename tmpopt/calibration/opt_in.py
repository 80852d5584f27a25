"""The opt-in nuisances in the selection: the bench's conditions a problem file may leave
off, tried like effects (:mod:`tmpopt.calibration.selection`), and when one is taken."""

from __future__ import annotations

import numpy as np

from tmpopt.calibration.effects import LIBRARY
from tmpopt.calibration.notes import AICC_MARGIN

#: Nuisances a problem file may leave off that the selection tries like effects, per data
#: kind, with their parameters: a tester zeroed at a preload logs displacement 0 a
#: millimetre or two into the compression (``calibrate: nuisance:`` declares them always).
OPT_IN_NUISANCES = {"tester_cycles": {"displacement_offset": ("displacement_offset_m",)}}


def nuisance_stands(candidate, data) -> bool:
    """Whether a decisive opt-in nuisance (a selection ``Candidate``) is taken although it
    correlates with the declared scales: its own interval excludes zero, so the data tell
    it from none. (A zero offset of a tester log correlates with kM_scale and kS_scale
    above 0.95 on the Table 3.4 nonlinear design, and is still found to 2 % with the
    scales right.)"""
    if candidate.effect in LIBRARY:
        return False
    fit = candidate.fit
    indices = [fit.names.index(n) for n in OPT_IN_NUISANCES[data.kind][candidate.effect]]
    return all(np.isfinite(fit.ci95[i]) and fit.ci95[i] < abs(fit.values[i]) for i in indices)


def with_nuisance(problem, name: str):
    """The problem with the opt-in nuisance ``name`` declared (``calibrate.nuisance``)."""
    return problem.with_updates({"calibrate.nuisance": [*problem.calibrate.nuisance, name]})


def lookalike(results, nuisance):
    """The effect of a round's fitted candidates ``results`` that fits the data as well as
    the opt-in ``nuisance`` taken or better (AICc within
    :data:`~tmpopt.calibration.notes.AICC_MARGIN`), decisive or not, the best such; None
    when there is none. Measured: a build's rest angle 1.84 deg low, its zero right, fitted
    7 AICc better by the rest-angle shift, not decisive on its own held-out error, while the
    zero offset taken for it put kM_scale at 1.60 +- 0.14 against its true 1.01."""
    like = [c for c in results
            if c.effect in LIBRARY and c.fit.aicc - nuisance.fit.aicc < AICC_MARGIN]  # fmt: skip
    return min(like, key=lambda c: c.fit.aicc, default=None)
