"""The certificate of a design optimum: how it compares with every design the simulator saw.

A collocation NLP's optimum is local. The certificate puts it beside the evidence from
outside the NLP: the best of every simulated design of the search (screening samples and
branch-hopping probes), and a local check, each continuous variable moved by 0.3 % of its
range both ways (within the bounds and Eq. 2.13/2.14), simulated at the verification
tolerance. When a simulated design beats the NLP optimum, :func:`certify` selects it
instead, polishes it with the NLP on its own branch, and says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from tmpopt.design.search.branches import improvement_tolerance
from tmpopt.design.search.results import POLISHED, SIMULATED, DesignPoint
from tmpopt.design.search.samples import LOCAL_STEP, Sample, local_check, verify
from tmpopt.design.search.solve import solve_point

#: The local check fails when a perturbation improves by more than this [s or m]
#: (issue 21: 2e-4 s or 0.2 mm; twice the verification tolerance).
LOCAL_GAIN_LIMIT = {"airtime": 2e-4, "clearance": 2e-4}
#: NLP restarts from a better 0.3 % perturbation before the certificate reports the gain.
MAX_LOCAL_POLISHES = 2


@dataclass(frozen=True)
class Certificate:
    """The evidence beside a selected optimum.

    Attributes
    ----------
    objective : str
    selected_value : float
        The selected design's verified objective [s or m].
    simulated_designs : int
        Designs the search simulated outside the NLP (completed jumps).
    best_simulated : Sample or None
        The best of them, re-simulated at the verification tolerance.
    margin : float
        ``selected_value`` minus the best simulated value [s or m] (>= 0: the optimum
        is at least as good as everything the search saw).
    local_gain : float
        The best improvement of a 0.3 % perturbation [s or m] (<= the limit: locally
        optimal; NaN when no perturbation completes a jump).
    local_designs : int
        Perturbations simulated by the local check.
    locally_optimal : bool
    replaced : str
        "" when the NLP optimum stood, else what replaced it and why.
    """

    objective: str
    selected_value: float
    simulated_designs: int
    best_simulated: Sample | None
    margin: float
    local_gain: float
    local_designs: int
    locally_optimal: bool
    replaced: str = ""

    @property
    def unit(self) -> tuple[str, float]:
        """The unit the objective is reported in, and its factor from SI: ("s", 1) or ("mm",
        1000)."""
        return ("s", 1.0) if self.objective == "airtime" else ("mm", 1e3)

    def statement(self) -> str:
        """One line for the printout."""
        unit, scale = self.unit
        best = self.best_simulated
        against = (
            f"the best of {self.simulated_designs} simulated designs is "
            f"{best.value(self.objective) * scale:.5f} {unit} (N={best.N}, {best.source}): "
            f"margin {self.margin * scale:+.2e} {unit}"
            if best is not None
            else "no design was simulated outside the NLP"
        )
        local = (
            f"locally optimal (best 0.3 % perturbation {self.local_gain * scale:+.1e} {unit} "
            f"of {self.local_designs})"
            if self.locally_optimal
            else f"NOT locally optimal: a 0.3 % perturbation gains {self.local_gain * scale:.2e} "
            f"{unit}"
        )
        text = f"certificate: {against}; {local}"
        return f"{text}; {self.replaced}" if self.replaced else text

    def to_dict(self) -> dict:
        """For run.json (no NaN: a missing number is null)."""
        best = self.best_simulated

        def number(value):
            return None if value is None or not math.isfinite(value) else float(value)

        return {
            "objective": self.objective,
            "selected_value": number(self.selected_value),
            "simulated_designs": self.simulated_designs,
            "best_simulated": None
            if best is None
            else {
                "N": best.N,
                **best.design.as_dict(),
                "value": number(best.value(self.objective)),
                "source": best.source,
            },
            "margin": number(self.margin),
            "local_step_fraction": LOCAL_STEP,
            "local_gain": number(self.local_gain),
            "local_designs": self.local_designs,
            "locally_optimal": self.locally_optimal,
            "replaced": self.replaced,
        }

    def columns(self) -> dict:
        """The certificate as design.csv columns (on the selected row)."""
        best = self.best_simulated
        return {
            "certificate_simulated_designs": self.simulated_designs,
            "certificate_best_simulated": math.nan if best is None else best.value(self.objective),
            "certificate_best_simulated_N": math.nan if best is None else best.N,
            "certificate_margin": self.margin,
            "certificate_local_gain": self.local_gain,
            "certificate_locally_optimal": self.locally_optimal,
            "certificate_replaced": self.replaced,
        }


def point_from_sample(problem, sample: Sample, objective: str, message: str) -> DesignPoint:
    """A design point for a simulated design that no NLP optimum reached."""
    from tmpopt.numerics.simulate import simulate_design

    simulation = simulate_design(problem, sample.N, sample.design)
    nan = math.nan
    return DesignPoint(
        N=sample.N,
        design=sample.design,
        objective=objective,
        start_index=-1,
        epsilon=-1e3,
        airtime_s=simulation.airtime_s,
        clearance_m=simulation.clearance_m,
        nlp_airtime_s=nan,
        nlp_clearance_m=nan,
        verified=True,
        ipopt_status="not_solved",
        iterations=0,
        solve_time_s=0.0,
        build_time_s=0.0,
        degree=problem.solver.degree,
        intervals_flight=problem.solver.intervals_flight,
        max_defect=nan,
        grazing_margin_m=simulation.grazing_margin_m,
        message=message,
        origin=SIMULATED,
        simulation=simulation,
    )


def certify(problem, selected: DesignPoint, samples, objective: str):
    """Compare the selected optimum with the simulated designs; replace it when beaten.

    Parameters
    ----------
    problem : Problem
    selected : DesignPoint
        The best verified NLP optimum.
    samples : iterable of Sample
        Every completed jump the search simulated outside the NLP.
    objective : {"airtime", "clearance"}

    Returns
    -------
    selected : DesignPoint
        The optimum to report: the NLP's, or the polished (or bare) simulated design
        that beat it.
    extra : list of DesignPoint
        NLP solves the certificate made (the polish).
    certificate : Certificate
    """
    tol = improvement_tolerance(problem, objective)
    samples = list(samples)
    extra: list[DesignPoint] = []
    best = _best_verified(problem, samples, objective)
    replaced = ""
    if best is not None and best.value(objective) > selected.value(objective) + tol:
        selected, replaced = _replace_by_sample(problem, selected, best, objective, tol, extra)
    selected, gain, count, polish_notes = _polish_locally(problem, selected, objective, tol, extra)
    replaced = "; ".join(n for n in (replaced, *polish_notes) if n)
    certificate = Certificate(
        objective=objective,
        selected_value=selected.value(objective),
        simulated_designs=len(samples),
        best_simulated=best,
        margin=selected.value(objective) - best.value(objective) if best else math.nan,
        local_gain=gain,
        local_designs=count,
        locally_optimal=not gain > LOCAL_GAIN_LIMIT[objective],
        replaced=replaced,
    )
    return selected, extra, certificate


def _replace_by_sample(problem, selected, best, objective, tol, extra):
    """The simulated design ``best`` beat the NLP's optimum: polish it by the NLP on its
    own branch and select the polish, or the design as simulated when the polish lost it.
    Returns the new selection and what the certificate says of it; appends to ``extra``."""
    polished = replace(
        solve_point(problem, best.N, objective, best.design, start_index=-1), origin=POLISHED
    )
    extra.append(polished)
    unit, scale = ("s", 1.0) if objective == "airtime" else ("mm", 1e3)
    beaten = (
        f"the NLP optimum ({selected.value(objective) * scale:.5f} {unit}) lost to a "
        f"simulated design ({best.value(objective) * scale:.5f} {unit}, N={best.N})"
    )
    if polished.success and polished.value(objective) >= best.value(objective) - tol:
        return polished, f"{beaten}: selected it, polished by the NLP on its own branch"
    kept = point_from_sample(
        problem, best, objective, f"{beaten}; the NLP from it: {polished.message}"
    )
    return kept, f"{beaten}: selected it as simulated (the NLP polish did not keep it)"


def _polish_locally(problem, selected, objective, tol, extra):
    """The local check of the selection, polished from the better perturbation while one
    beats it (at most :data:`MAX_LOCAL_POLISHES` times). Returns the selection, the last
    check's gain and design count, and a note per polish; appends to ``extra``."""
    notes = []
    for _ in range(MAX_LOCAL_POLISHES + 1):
        gain, better, count = local_check(
            problem, selected.N, selected.design, selected.value(objective), objective
        )
        if better is None or not gain > tol or len(extra) > MAX_LOCAL_POLISHES:
            break
        # A 0.3 % step beats the optimum at the verification tolerance: the optimum sits
        # on a branch boundary, or the NLP stopped short. Polish from the better design.
        polished = replace(
            solve_point(problem, better.N, objective, better.design, start_index=-1),
            origin=POLISHED,
        )
        extra.append(polished)
        if polished.success and polished.value(objective) > better.value(objective) - tol:
            selected, how = polished, "polished by the NLP from it"
        else:
            message = (
                f"a 0.3 % perturbation of the NLP optimum; the NLP from it: {polished.message}"
            )
            selected, how = (
                point_from_sample(problem, better, objective, message),
                "kept as simulated",
            )
        notes.append(f"a 0.3 % perturbation of the optimum was better by {gain:.2e}: {how}")
    return selected, gain, count, notes


def _best_verified(problem, samples: list[Sample], objective: str, top: int = 3):
    """The best sample at the verification tolerance (the ``top`` screening-tolerance
    leaders are re-simulated: their order can change by a few microseconds)."""
    leaders = sorted(samples, key=lambda s: -s.value(objective))[:top]
    verified = [v for v in (verify(problem, s) for s in leaders) if v is not None]
    return max(verified, key=lambda s: s.value(objective)) if verified else None
