"""A TMP that behaves like an ideal linear spring (Section 2.5, Eq. 2.15), as a smooth NLP.

The ideal spring has the nonlinear reference TMP's final force F_f at its final
displacement u_f: F_ideal(u) = F_f u / u_f. The linear TMP (its own crease
stiffness, the design bounds of the problem) is compressed over the same
displacements u_i (``samples`` equally spaced from 0 to u_f, both ends included),
and its force F_TMP(u_i) is a CasADi expression of the design. The residuals
r_i = F_TMP(u_i) - F_ideal(u_i) are fitted in one of three norms:

* ``l1`` (Eq. 2.15, sum |r_i| [N]): slacks e_i >= +-r_i, minimise sum e_i;
* ``linf`` (max |r_i| [N]): one slack t >= +-r_i, minimise t;
* ``l2`` (sum r_i^2 [N^2]): minimised directly.

so the NLP stays smooth. N is enumerated (a parameter); Eq. 2.13/2.14 are
constraints, and the linear TMP's fold state at u_f is kept above
``linear_fit.min_fold_state`` so every sample lies inside the model's domain.

How Section 2.5's ambiguities are resolved (also in the README): the reference is
the problem's own design compressed as its ``compression:`` says; "the same final
displacement" is u_f of that compression (not the same folding ratio); the error of
Eq. 2.15 is the plain sum over the samples, in newtons, as Table 2.5 prints it.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np
import pandas as pd

from tmpopt.errors import ProblemError, SolveError
from tmpopt.model import compiled, forcelaw
from tmpopt.model import geometry as geo
from tmpopt.model.design import Design
from tmpopt.model.problem import Problem
from tmpopt.numerics import ipopt
from tmpopt.runtime.parallel import run_tasks

MM = 1e3  # the NLP works in millimetres: the lengths are then O(10)
NORMS = ("l1", "l2", "linf")
#: Table 2.5: the thesis's linear TMP designs (N = 8, alpha = 70 deg) and their printed
#: errors [N]; lengths [m].
THESIS_DESIGNS = {
    "thesis_powell": (8, Design(0.0340, 0.0216, 0.0317, 0.0391, 70.0), 205.1),
    "thesis_simplex": (8, Design(0.0396, 0.0211, 0.0200, 0.0400, 70.0), 206.5),
}


@dataclass(frozen=True)
class IdealSpring:
    """The target curve: by default the line through the origin and the reference's
    final point; ``target_N`` replaces it by any curve on the same displacements."""

    final_displacement_m: float
    final_force_N: float
    displacements_m: np.ndarray
    target_N: np.ndarray | None = None

    @property
    def forces_N(self) -> np.ndarray:
        """The target forces at the sample displacements [N]: the given ones, or the line
        through the origin and the final point."""
        if self.target_N is not None:
            return self.target_N
        return self.final_force_N * self.displacements_m / self.final_displacement_m


def energy_ratio(displacements_m, forces_N) -> float:
    """Table 3.5's nonlinearity measure of a sampled curve: the energy under it (trapezoid)
    over that of the ideal linear spring through its final point, 1/2 F_f u_f [-]."""
    u, F = np.asarray(displacements_m, float), np.asarray(forces_N, float)
    energy = float(np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(u)))
    return energy / (0.5 * F[-1] * u[-1])


def linear_crease(problem: Problem) -> forcelaw.Crease:
    """The linear TMP's crease model: ``linear_fit`` stiffness, the problem's fold limits."""
    fit = problem.linear_fit
    return replace(problem.crease_model(), kM_hat=fit.kM_hat, kS_hat=fit.kS_hat)


def ideal_spring(problem: Problem) -> IdealSpring:
    """The ideal linear spring of the problem's nonlinear reference design."""
    geometry, crease = problem.geometry(), problem.crease_model()
    u_f = problem.linear_fit.final_displacement_m or problem.compression_m()
    s_f = math.sin(crease.theta_M0) - u_f / (geometry.N * geometry.d)
    if s_f <= 0:
        raise ProblemError(
            f"{problem.name}: linear_fit.final_displacement_m = {u_f:.4g} m folds the reference "
            "TMP flat; choose a smaller displacement"
        )
    F_f = float(forcelaw.force(s_f, geometry, crease))
    u = np.linspace(0.0, u_f, problem.linear_fit.samples)
    return IdealSpring(u_f, F_f, u)


def tmp_forces(N: int, design: Design, crease: forcelaw.Crease, displacements_m) -> np.ndarray:
    """A TMP's force at compressions ``displacements_m`` from its resting height [N]."""
    geometry = design.geometry(N)
    s = math.sin(crease.theta_M0) - np.asarray(displacements_m) / (N * design.d)
    fn = compiled.force_function(bool(crease.stiffening))
    p = compiled.pack_parameters(geometry, crease)
    return np.asarray(fn.map(s.size)(s, p)[0]).ravel()


@dataclass(frozen=True)
class FitEvaluation:
    """Eq. 2.15 and its companions for one design, evaluated directly (numpy)."""

    N: int
    design: Design
    error_N: float  # sum |r_i|, Eq. 2.15
    max_abs_error_N: float
    squared_error_N2: float
    energy_ratio_to_ideal: float  # Table 3.5's metric of the linear TMP's own curve
    final_displacement_m: float
    final_force_N: float
    n_samples: int
    feasible: bool

    def objective(self, norm: str) -> float:
        """The fit error under ``norm`` (``l1`` [N], ``l2`` [N^2] or ``linf`` [N])."""
        return {"l1": self.error_N, "l2": self.squared_error_N2, "linf": self.max_abs_error_N}[norm]


def evaluate_fit(problem: Problem, N: int, design: Design, ideal: IdealSpring) -> FitEvaluation:
    """Evaluate a linear-TMP design against the ideal spring, outside any NLP."""
    crease = linear_crease(problem)
    u = ideal.displacements_m
    F = tmp_forces(N, design, crease, u)
    r = F - ideal.forces_N
    geometry = design.geometry(N)
    s_f = math.sin(crease.theta_M0) - ideal.final_displacement_m / (N * design.d)
    energy = float(forcelaw.stored_energy(s_f, geometry, crease))
    feasible = not geo.check_design(geometry) and s_f >= problem.linear_fit.min_fold_state - 1e-9
    return FitEvaluation(
        N=N,
        design=design,
        error_N=float(np.sum(np.abs(r))),
        max_abs_error_N=float(np.max(np.abs(r))),
        squared_error_N2=float(np.sum(r**2)),
        energy_ratio_to_ideal=energy / (0.5 * F[-1] * u[-1]),
        final_displacement_m=float(u[-1]),
        final_force_N=float(F[-1]),
        n_samples=u.size,
        feasible=bool(feasible),
    )


# --- the NLP -------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitNLP:
    """The fitting NLP of one N: its IPOPT solver, sample count, norm and slack count."""

    solver: ca.Function
    n_samples: int
    norm: str
    n_slacks: int


@functools.lru_cache(maxsize=8)
def build_fit_nlp(n_samples: int, norm: str, stiffening: bool, tol: float = 1e-10) -> FitNLP:
    """The fit NLP for a sample count and norm; N, crease and target are parameters.

    Variables: c, d, l, m [mm], alpha [rad], then the slacks (``l1``: one per sample,
    ``linf``: one, ``l2``: none). Parameters: N, kM_hat, kS_hat, theta_M0, theta_1,
    theta_2, main_fold_factor (:meth:`Crease.to_vector`), u_f [m], min_fold_state, then the
    target force at each sample [N] (the ideal line, or any curve).
    """
    if norm not in NORMS:
        raise ProblemError(f"norm must be one of {', '.join(NORMS)}, got {norm!r}")
    lengths = ca.SX.sym("lengths_mm", 4)
    alpha = ca.SX.sym("alpha")
    P = ca.SX.sym("p", 9 + n_samples)
    N, *crease_values, u_f, s_min = ca.vertsplit(P[:9])
    target = P[9:]
    c, d, l, m = ca.vertsplit(lengths / MM)
    geometry = forcelaw.Geometry(N=N, c=c, d=d, l=l, m=m, alpha=alpha)
    crease = forcelaw.Crease.from_vector(crease_values, stiffening)
    theta_M0 = crease.theta_M0
    fraction = np.linspace(0.0, 1.0, n_samples)
    s = ca.sin(theta_M0) - u_f * ca.DM(fraction) / (N * d)
    law = forcelaw.ForceLaw(geometry, crease)
    residual = law.force(s) - target
    g = [
        geo.crease_conflict_margin(geometry) * MM,
        geo.main_fold_margin(geometry) * MM,
        (ca.sin(theta_M0) - u_f / (N * d)) - s_min,
    ]
    if norm == "l1":
        slack = ca.SX.sym("e", n_samples)
        objective = ca.sum1(slack)
        g += [slack - residual, slack + residual]
    elif norm == "linf":
        slack = ca.SX.sym("t")
        objective = slack
        g += [slack - residual, slack + residual]
    else:
        slack = ca.SX.sym("none", 0)
        objective = ca.sumsqr(residual)
    x = ca.vertcat(lengths, alpha, slack)
    solver = ca.nlpsol(
        "linear_tmp_fit",
        "ipopt",
        {"x": x, "p": P, "f": objective, "g": ca.vertcat(*g)},
        {
            "print_time": False,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": 3000},
        },
    )
    return FitNLP(solver, n_samples, norm, int(slack.numel()))


@dataclass(frozen=True)
class FitPoint:
    """One solved fit (per N and start) with its direct evaluation."""

    source: str
    evaluation: FitEvaluation
    nlp_objective: float
    status: str
    iterations: int
    solve_time_s: float

    @property
    def converged(self) -> bool:
        """Whether IPOPT reported success (solved, or to the acceptable level)."""
        return self.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _parameters(problem: Problem, N: int, ideal: IdealSpring) -> np.ndarray:
    crease = linear_crease(problem)
    return np.array(
        [
            N,
            *crease.to_vector(),
            ideal.final_displacement_m,
            problem.linear_fit.min_fold_state,
            *ideal.forces_N,
        ]
    )


def solve_fit(problem: Problem, N: int, start: Design, ideal: IdealSpring, norm: str) -> FitPoint:
    """Fit the linear TMP at one N from one start design."""
    nlp = build_fit_nlp(ideal.displacements_m.size, norm, bool(problem.crease.stiffening))
    b = problem.design
    keys = ("c", "d", "l", "m")
    lbx = [getattr(b, k)[0] * MM for k in keys] + [math.radians(b.alpha_deg[0])]
    ubx = [getattr(b, k)[1] * MM for k in keys] + [math.radians(b.alpha_deg[1])]
    x0 = [getattr(start, k) * MM for k in keys] + [math.radians(start.alpha_deg)]
    residual0 = np.abs(
        tmp_forces(N, start, linear_crease(problem), ideal.displacements_m) - ideal.forces_N
    )
    if norm == "l1":
        x0 += list(residual0 + 1e-3)
    elif norm == "linf":
        x0 += [float(residual0.max()) + 1e-3]
    n_slack = nlp.n_slacks
    lbx += [0.0] * n_slack
    ubx += [np.inf] * n_slack
    began = time.perf_counter()
    sol, stats = ipopt.solve(nlp.solver, x0=x0, p=_parameters(problem, N, ideal), lbx=lbx,
                             ubx=ubx, lbg=0, ubg=np.inf)  # fmt: skip
    elapsed = time.perf_counter() - began
    x = np.clip(np.asarray(sol["x"]).ravel()[:5], lbx[:5], ubx[:5])
    design = Design(*(x[:4] / MM), alpha_deg=math.degrees(x[4]))
    return FitPoint(
        source="tmpopt",
        evaluation=evaluate_fit(problem, N, design, ideal),
        nlp_objective=float(sol["f"]),
        status=stats["return_status"],
        iterations=int(stats.get("iter_count", 0)),
        solve_time_s=elapsed,
    )


@dataclass(frozen=True)
class LinearFitResult:
    """tmpopt's best fit per N, the thesis's designs under the same objective, the target."""

    norm: str
    ideal: IdealSpring
    fits: tuple[FitPoint, ...]
    thesis: tuple[FitPoint, ...]
    wall_time_s: float

    @property
    def best(self) -> FitPoint | None:
        """The converged, feasible fit of least error under the run's norm; None if there is
        none."""
        ok = [f for f in self.fits if f.converged and f.evaluation.feasible]
        return min(ok, key=lambda f: f.evaluation.objective(self.norm)) if ok else None

    def to_frame(self, crease: forcelaw.Crease | None = None) -> pd.DataFrame:
        """``linear_fit.csv``: one row per design (with the linear crease stiffness, so
        that the file alone defines the linear TMP)."""
        best = self.best
        rows = []
        for point in (*self.fits, *self.thesis):
            e = point.evaluation
            rows.append(
                {
                    "source": point.source,
                    "N": e.N,
                    **e.design.as_dict(),
                    "norm": self.norm,
                    "error_N": e.error_N,
                    "max_abs_error_N": e.max_abs_error_N,
                    "squared_error_N2": e.squared_error_N2,
                    "energy_ratio_to_ideal": e.energy_ratio_to_ideal,
                    "final_displacement_m": e.final_displacement_m,
                    "final_force_N": e.final_force_N,
                    "n_samples": e.n_samples,
                    "kM_hat": crease.kM_hat if crease else math.nan,
                    "kS_hat": crease.kS_hat if crease else math.nan,
                    "feasible": e.feasible,
                    "ipopt_status": point.status,
                    "iterations": point.iterations,
                    "solve_time_s": point.solve_time_s,
                    "best": point is best,
                }
            )
        return pd.DataFrame(rows)


def fit_linear(problem: Problem, norm: str | None = None, progress=None, workers=None
               ) -> LinearFitResult:  # fmt: skip
    """Fit the linear TMP for every N within ``design.N`` (Section 2.5).

    Each N starts from the middle of the bounds and from both Table 2.5 designs;
    the best converged, feasible fit per N is kept.

    Parameters
    ----------
    problem : Problem
        The nonlinear reference and the ``linear_fit:`` settings.
    norm : {"l1", "l2", "linf"}, optional
        Defaults to ``linear_fit.norm``.
    progress : tmpopt.runtime.progress.ProgressFactory, optional
        Shows the fits as they finish.
    workers : int, optional
        Processes over the fits (default: the available cores); the same fits either way.

    Returns
    -------
    LinearFitResult

    Raises
    ------
    SolveError
        When no fit converges for any N.
    """
    began = time.perf_counter()
    norm = norm or problem.linear_fit.norm
    if norm not in NORMS:
        raise ProblemError(f"--norm must be one of {', '.join(NORMS)}, got {norm!r}")
    ideal = ideal_spring(problem)
    b = problem.design
    middle = Design(
        *(0.5 * (getattr(b, k)[0] + getattr(b, k)[1]) for k in ("c", "d", "l", "m", "alpha_deg"))
    )
    starts = [middle] + [design for _, design, _ in THESIS_DESIGNS.values()]
    N_values = range(b.N[0], b.N[1] + 1)
    tasks = [(problem, N, s, ideal, norm) for N in N_values for s in starts]
    by_N: dict[int, FitPoint] = {}
    points = run_tasks(_fit_task, tasks, workers, progress, description="fits")
    for (_, N, *_), point in zip(tasks, points, strict=True):
        if not (point.converged and point.evaluation.feasible):
            continue
        value = point.evaluation.objective(norm)
        if N not in by_N or value < by_N[N].evaluation.objective(norm):
            by_N[N] = point
    if not by_N:
        raise SolveError(f"{problem.name}: no linear-TMP fit converged for any N")
    thesis = tuple(
        FitPoint(name, evaluate_fit(problem, N, design, ideal), math.nan, "thesis", 0, 0.0)
        for name, (N, design, _) in THESIS_DESIGNS.items()
    )
    return LinearFitResult(
        norm=norm,
        ideal=ideal,
        fits=tuple(by_N[N] for N in sorted(by_N)),
        thesis=thesis,
        wall_time_s=time.perf_counter() - began,
    )


def _fit_task(task) -> FitPoint:
    """:func:`solve_fit` of ``(problem, N, start, ideal, norm)``, a task for the workers."""
    return solve_fit(*task)
