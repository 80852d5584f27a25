"""Designs judged by the simulator alone: screening samples and probes around an optimum.

The air-time and the clearance are piecewise smooth in the design: each branch is one
way the flight ends (the lower mass lands on a different swing of the ringing bellow),
and the design NLP keeps the branch of its start. The simulator sees every branch. Two
uses here:

* **screening**: seeded Latin-hypercube designs simulated from release to landing at a
  screening tolerance (about 1.5 ms a jump), ranked by the objective itself;
* **probes**: each continuous variable stepped up and down from an optimum by fractions
  of its range, within the bounds and Eq. 2.13/2.14. A probe better than the optimum
  lies on another branch (or the optimum is not one): the NLP is restarted from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tmpopt.model import geometry as geo
from tmpopt.model.design import DESIGN_KEYS, Design, bounds_arrays
from tmpopt.numerics.batch import BatchJump, simulate_batch
from tmpopt.numerics.simulate import (
    JumpModel,
    JumpResult,
    SimulationSettings,
    simulate_design,
)

#: Screening tolerance: air-times within 4e-8 s of the verification tolerance's for half
#: the designs, 1.7e-6 s for 99 % and 1.1e-5 s at worst (1500 designs of the thesis
#: problem, N = 6-10), at a third of its cost; the same top 20 of 300 per N and a rank
#: correlation above 0.999 (``tests/test_batch_simulate.py``).
SCREEN_SETTINGS = SimulationSettings(rtol=1e-8, atol=1e-10, restart_at_kinks=False)
#: The screening tolerance's air-times are within this of the verification tolerance's
#: [s] (the worst of those 1500 designs on either of the batch's paths: 1.13e-5 s).
SCREEN_AIRTIME_ERROR_S = 2e-5
#: A simulated peak fold state this far above the extension limit still meets it (the
#: design NLP's own tolerance, :data:`tmpopt.design.search.solve.EXTENSION_TOLERANCE`).
EXTENSION_TOLERANCE = 1e-6
#: Steps of the branch-hopping probes, as fractions of each variable's range.
HOP_STEPS = (0.003, 0.01, 0.03, 0.1)
#: Step of the local-optimality check, as a fraction of each variable's range.
LOCAL_STEP = 0.003


@dataclass(frozen=True)
class Sample:
    """A design at N and its simulated jump (air-time [s], clearance [m]).

    ``source`` says where it came from: "screen", "probe" or "local check".
    ``verified`` is True when simulated at the problem's own (verification) tolerance.
    """

    N: int
    design: Design
    airtime_s: float
    clearance_m: float
    source: str
    verified: bool = False
    #: The ballistic stand-ins of the jump (:func:`ballistic_of`): the centre of mass's
    #: flight time back to its resting height [s] and its apex height [m].
    ballistic: tuple[float, float] = (math.nan, math.nan)

    def value(self, objective: str) -> float:
        """Air-time [s] or clearance [m]."""
        return self.airtime_s if objective == "airtime" else self.clearance_m

    def stand_in(self, objective: str) -> float:
        """The ballistic stand-in of the objective (smooth across the landing branches)."""
        return self.ballistic[0] if objective == "airtime" else self.ballistic[1]


def ballistic_of(model: JumpModel, result) -> tuple[float, float]:
    """The ballistic stand-ins of a simulated jump, from its centre of mass.

    In flight the centre of mass is ballistic: its apex is ``max_com_height_m`` and its
    speed at lift-off follows from its kinetic energy then. Its flight time back to its
    height at rest (``m2 h_rest / M``) ranks designs as
    :func:`tmpopt.numerics.simulate.ballistic_scores` does, free of the landing branch.
    ``result`` is a :class:`JumpResult` or a batch's :class:`BatchJump`.
    """
    total = model.m1 + model.m2
    v_com = math.sqrt(2.0 * result.com_kinetic_at_liftoff_J / total)
    rest = model.m2 * model.rest_height / total
    fall = max(result.max_com_height_m - rest, 0.0)
    return v_com / model.g + math.sqrt(2.0 * fall / model.g), result.max_com_height_m


def within_extension_limit(problem, result: JumpResult | BatchJump) -> bool:
    """Whether a completed jump stays within the extension limit (``solver.max_fold_state``
    on the simulated peak fold state), as the design NLP's optima do.

    Near full extension Eq. 2.1's force diverges and the air-time of a heavy jumper keeps
    rising as its bounces approach s = 1 (measured on benchmarks/design_problems/
    heavy_airtime.yaml: 0.7516 s at s <= 0.999 at the NLP's points, 0.8035 s at 0.99999):
    without a limit that every method shares there is no optimum, only a race to full
    extension, where the model does not hold.
    """
    return bool(result.max_fold_state <= problem.solver.max_fold_state + EXTENSION_TOLERANCE)


def within_slenderness_limit(problem, N: int, design: Design) -> bool:
    """Whether the design at N meets the problem's ``design.max_slenderness`` (if any)."""
    limit = problem.design.max_slenderness
    if limit is None:
        return True
    theta_M0 = problem.crease_model().theta_M0
    # a nanometre of tolerance, like the NLP's slack on its fabrication rows
    return float(geo.slenderness_margin(design.geometry(N), theta_M0, limit)) >= -1e-9


def sample_of(
    problem,
    N: int,
    design: Design,
    result: JumpResult | BatchJump,
    source: str,
    verified: bool,
    model=None,
):
    """The sample of a simulated jump, or None when the jump did not complete or went
    beyond the extension limit, or its design is more slender than ``design.max_slenderness``
    allows (``model`` gives the ballistic stand-ins too)."""
    if not result.success or not within_extension_limit(problem, result):
        return None
    if not within_slenderness_limit(problem, N, design):
        return None
    ballistic = ballistic_of(model, result) if model is not None else (math.nan, math.nan)
    return Sample(N, design, result.airtime_s, result.clearance_m, source, verified, ballistic)


def simulate_samples(problem, N: int, designs, source: str) -> list[Sample]:
    """The completed jumps among ``designs`` at N, at the screening tolerance."""
    return [s for s in screen_designs(problem, N, designs, source) if s is not None]


def screen_designs(problem, N: int, designs, source: str) -> list[Sample | None]:
    """Each of ``designs`` at N simulated at the screening tolerance, all in one batch
    (:func:`tmpopt.numerics.batch.simulate_batch`): its sample, or None where
    :func:`sample_of` has none."""
    settings = replace(SCREEN_SETTINGS, max_time_s=problem.simulation.max_time_s)
    models = [JumpModel.from_design(problem, N, design) for design in designs]
    jumps = simulate_batch(models, settings)
    return [
        sample_of(problem, N, design, jumps.jump(i), source, False, model)
        for i, (design, model) in enumerate(zip(designs, models, strict=True))
    ]


def verify(problem, sample: Sample) -> Sample | None:
    """The sample re-simulated at the problem's verification tolerance."""
    if sample.verified:
        return sample
    result = simulate_design(problem, sample.N, sample.design)
    return sample_of(problem, sample.N, sample.design, result, sample.source, True)


def perturbations(problem, design: Design, step: float) -> list[Design]:
    """``design`` with each continuous variable moved by ``step`` of its range, up and
    down. A move past a bound stops on it (a move along a bound it already sits on is
    none); moves that break Eq. 2.13/2.14 are left out."""
    lower, upper = bounds_arrays(problem)
    x = design.as_array()
    out = []
    for i in range(len(DESIGN_KEYS)):
        for sign in (1.0, -1.0):
            y = x.copy()
            y[i] = np.clip(y[i] + sign * step * (upper[i] - lower[i]), lower[i], upper[i])
            if abs(y[i] - x[i]) <= 1e-9 * (upper[i] - lower[i]):
                continue
            candidate = Design.from_values(y)
            if not candidate.violations():
                out.append(candidate)
    return out


def probe(problem, N: int, design: Design, steps=HOP_STEPS) -> list[Sample]:
    """The completed jumps of every perturbation of ``design`` by each of ``steps``."""
    designs = [d for step in steps for d in perturbations(problem, design, step)]
    unique = list({tuple(d.as_array()): d for d in designs}.values())  # clipped duplicates
    return simulate_samples(problem, N, unique, "probe")


def local_check(problem, N: int, design: Design, value: float, objective: str):
    """How much the best perturbation by :data:`LOCAL_STEP` of the range improves on
    ``value``, simulated at the verification tolerance.

    Returns
    -------
    gain : float
        Best perturbed value minus ``value`` [s or m]; negative when none improves,
        NaN when no perturbation completes a jump.
    best : Sample or None
        That perturbation.
    count : int
        The perturbations simulated.
    """
    designs = perturbations(problem, design, LOCAL_STEP)
    models = [JumpModel.from_design(problem, N, d) for d in designs]
    jumps = simulate_batch(models, SimulationSettings.from_problem(problem))
    samples = [
        sample_of(problem, N, d, jumps.jump(i), "local check", True) for i, d in enumerate(designs)
    ]
    samples = [s for s in samples if s is not None]
    if not samples:
        return math.nan, None, len(designs)
    best = max(samples, key=lambda s: s.value(objective))
    return best.value(objective) - value, best, len(designs)


def distinct(samples: list[Sample], count: int, problem, spacing: float = 0.1) -> list[Sample]:
    """Up to ``count`` of the (ranked) samples, each at least ``spacing`` (a fraction of
    the ranges, Euclidean) from those chosen before it: starts on different branches
    rather than three starts of one."""
    lower, upper = bounds_arrays(problem)
    chosen: list[Sample] = []
    for sample in samples:
        x = (sample.design.as_array() - lower) / (upper - lower)
        far = all(
            np.linalg.norm(x - (c.design.as_array() - lower) / (upper - lower)) >= spacing
            for c in chosen
        )
        if far:
            chosen.append(sample)
            if len(chosen) == count:
                break
    return chosen
