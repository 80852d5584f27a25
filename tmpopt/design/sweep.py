"""Parametric studies (Section 2.3, Table 2.1, Figure 2.4): one parameter at a time.

Each design parameter (N, c, d, l, m, alpha) is swept with the others fixed, by
default at the middle of the design bounds (the thesis's study), and each design is
compressed as the problem's ``compression:`` says (folding ratio 0.75 in Section
2.3). For each value the force-displacement curve, the stored energy, the final
force, Table 3.5's energy ratio and optionally the simulated jump are recorded.
Designs that violate Eq. 2.13 or 2.14 are evaluated too and marked, never dropped:
the model still gives their force, the fabrication constraint says they cannot be
folded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from tmpopt.errors import ProblemError
from tmpopt.model import forcelaw
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics.simulate import JumpModel, SimulationSettings, simulate_model
from tmpopt.numerics.simulate import prepare as prepare_simulator
from tmpopt.runtime.parallel import run_tasks

PARAMETERS = ("N", "c", "d", "l", "m", "alpha_deg")
#: Points of each force-displacement curve.
CURVE_SAMPLES = 200
#: A curve stops at this fold state if the compression would fold the design flat.
MIN_FOLD_STATE = 0.01


@dataclass(frozen=True)
class SweepPoint:
    """One value of one swept parameter: the design, its numbers and its force curve."""

    parameter: str
    value: float
    N: int
    design: Design
    violations: tuple[str, ...]
    displacements_m: np.ndarray
    forces_N: np.ndarray
    main_forces_N: np.ndarray
    sub_forces_N: np.ndarray
    stored_energy_J: float
    airtime_s: float
    clearance_m: float
    jump_status: str

    def to_row(self) -> dict:
        """The sweep value as one row of sweep.csv."""
        u_f, F_f = float(self.displacements_m[-1]), float(self.forces_N[-1])
        return {
            "parameter": self.parameter,
            "value": self.value,
            "N": self.N,
            **self.design.as_dict(),
            "violates": " ".join(self.violations),
            "final_displacement_m": u_f,
            "final_force_N": F_f,
            "final_main_fold_force_N": float(self.main_forces_N[-1]),
            "final_sub_fold_force_N": float(self.sub_forces_N[-1]),
            "stored_energy_J": self.stored_energy_J,
            "energy_ratio_to_ideal": self.stored_energy_J / (0.5 * F_f * u_f),
            "airtime_s": self.airtime_s,
            "clearance_m": self.clearance_m,
            "jump_status": self.jump_status,
        }


def base_design(problem: Problem, base: str = "mid") -> dict[str, float]:
    """The fixed values: the middle of the design bounds (``mid``, N rounded down) or the
    problem's own ``tmp`` design (``tmp``)."""
    if base == "tmp":
        t = problem.tmp
        return {"N": t.N, "c": t.c, "d": t.d, "l": t.l, "m": t.m, "alpha_deg": t.alpha_deg}
    if base != "mid":
        raise ProblemError(f"--base must be 'mid' or 'tmp', got {base!r}")
    b = problem.design
    values = {k: 0.5 * (getattr(b, k)[0] + getattr(b, k)[1]) for k in PARAMETERS}
    values["N"] = int(math.floor(values["N"]))
    return values


def default_values(problem: Problem, parameter: str, count: int = 5) -> list[float]:
    """``count`` values spanning the parameter's design bounds (whole numbers for N)."""
    if parameter not in PARAMETERS:
        raise ProblemError(f"--param must be one of {', '.join(PARAMETERS)}, got {parameter!r}")
    low, high = getattr(problem.design, parameter)
    values = np.linspace(low, high, count)
    if parameter == "N":
        return sorted({int(round(v)) for v in values})
    return [float(v) for v in values]


def evaluate(problem: Problem, parameter: str, value: float, base: dict, jump: bool) -> SweepPoint:
    """Force curve, energy and (optionally) the jump of the base design with one value."""
    values = {**base, parameter: value}
    N = int(values["N"])
    if N != values["N"] or N < 2:
        raise ProblemError(f"N must be a whole number >= 2, got {value!r}")
    design = Design(*(float(values[k]) for k in ("c", "d", "l", "m", "alpha_deg")))
    geometry = design.geometry(N)
    crease = problem.crease_model()
    violations = [v.label for v in problem.violations(geometry)]
    u_f = problem.compression_m(geometry)
    u_flat = N * design.d * (math.sin(crease.theta_M0) - MIN_FOLD_STATE)
    if u_f > u_flat:  # a fixed displacement that would fold this design flat
        violations.append("folds flat (curve truncated)")
        u_f = u_flat
    violations = tuple(violations)
    u = np.linspace(0.0, u_f, CURVE_SAMPLES)
    s = math.sin(crease.theta_M0) - u / (N * design.d)
    main, sub = forcelaw.force_components(s, geometry, crease)
    main, sub = np.asarray(main, float).ravel(), np.asarray(sub, float).ravel()
    energy = float(forcelaw.stored_energy(float(s[-1]), geometry, crease))
    airtime = clearance = math.nan
    status = "not simulated"
    if jump:
        result = simulate_model(
            JumpModel.from_problem(problem, geometry), SimulationSettings.from_problem(problem)
        )
        status = result.status
        if result.success:
            airtime, clearance = result.airtime_s, result.clearance_m
    return SweepPoint(
        parameter=parameter,
        value=float(value),
        N=N,
        design=design,
        violations=violations,
        displacements_m=u,
        forces_N=main + sub,
        main_forces_N=main,
        sub_forces_N=sub,
        stored_energy_J=energy,
        airtime_s=airtime,
        clearance_m=clearance,
        jump_status=status,
    )


def _evaluate_task(task) -> SweepPoint:
    return evaluate(*task)


def run_sweep(
    problem: Problem,
    values: dict[str, list[float]],
    *,
    response: str = "force",
    base: str = "mid",
    workers: int = 1,
    progress=None,
) -> list[SweepPoint]:
    """Sweep each parameter of ``values`` over its values, the others at ``base``.

    Parameters
    ----------
    problem : Problem
    values : dict
        Parameter name -> values (lengths in metres, alpha in degrees, N whole).
    response : {"force", "jump"}
        ``jump`` also simulates every design.
    base : {"mid", "tmp"}
        See :func:`base_design`.
    workers : int
        Local processes over the values.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        Shows the designs as they finish.

    Returns
    -------
    list of SweepPoint
        In the order of the parameters and values given.
    """
    if response not in ("force", "jump"):
        raise ProblemError(f"--response must be 'force' or 'jump', got {response!r}")
    fixed = base_design(problem, base)
    tasks = []
    for parameter, chosen in values.items():
        if parameter not in PARAMETERS:
            raise ProblemError(f"--param must be one of {', '.join(PARAMETERS)}, got {parameter!r}")
        tasks += [(problem, parameter, v, fixed, response == "jump") for v in chosen]
    if response == "jump":
        prepare_simulator(problem)  # compiled once here, not in each forked worker
    return run_tasks(_evaluate_task, tasks, workers, progress, description="designs")


def sweep_frame(points: list[SweepPoint]) -> pd.DataFrame:
    """``sweep.csv``: one row per value."""
    return pd.DataFrame([p.to_row() for p in points])


def parse_values(
    problem: Problem,
    parameter: str | None,
    values: str | None,
    value_range: str | None,
    every: bool,
) -> dict[str, list[float]]:
    """The values to sweep, from the command line's ``--param/--values/--range/--all``.

    Parameters
    ----------
    problem : Problem
    parameter : str, optional
        One of :data:`PARAMETERS`.
    values : str, optional
        Comma-separated values (metres, degrees).
    value_range : str, optional
        ``LOW:HIGH:COUNT``.
    every : bool
        Every parameter over its bounds (Table 2.1).

    Raises
    ------
    ProblemError
        Naming the option that is wrong and what it expects.
    """
    if every:
        if parameter or values or value_range:
            raise ProblemError("--all sweeps every parameter: leave out --param/--values/--range")
        return {p: default_values(problem, p) for p in PARAMETERS}
    if not parameter:
        raise ProblemError("give --param NAME (one of N, c, d, l, m, alpha_deg) or --all")
    if parameter not in PARAMETERS:
        raise ProblemError(f"--param must be one of {', '.join(PARAMETERS)}, got {parameter!r}")
    if values and value_range:
        raise ProblemError("give --values or --range, not both")
    try:
        if values:
            chosen = [float(v) for v in values.split(",")]
        elif value_range:
            low, high, count = value_range.split(":")
            chosen = list(np.linspace(float(low), float(high), int(count)))
        else:
            return {parameter: default_values(problem, parameter)}
    except ValueError:
        raise ProblemError(
            "--values is a comma-separated list (e.g. 0.02,0.03) and --range is LOW:HIGH:COUNT "
            f"(e.g. 0.02:0.04:5), got {values or value_range!r}"
        ) from None
    if parameter == "N":
        if any(v != int(v) for v in chosen):
            raise ProblemError(f"N takes whole numbers, got {chosen}")
        chosen = [int(v) for v in chosen]
    return {parameter: chosen}
