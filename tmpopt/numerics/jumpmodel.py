"""The jump to simulate: the numbers of one jumper, and the integrator's settings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tmpopt.model import compiled, forcelaw
from tmpopt.model import geometry as geo
from tmpopt.model.problem import Problem

#: Entries of the dynamics' parameter vector after the force law's: the masses, the
#: damping, gravity, hysteresis's loss factor and Coulomb friction; then up to four kink
#: fold states (NaN where there is none).
EXTRA_PARAMETERS = ("m1", "m2", "damping", "g", "hysteresis_eta", "coulomb_friction_N")
MAX_KINKS = 4


def variant_of(stiffening, hysteresis_eta: float, coulomb_friction_N: float) -> tuple:
    """``(stiffening, dissipative)``: the compiled dynamics a jumper needs, with or without
    the stiffening of Eq. 2.8/2.9, and with hysteresis's and friction's terms only where
    either is not zero (the others leave them out, a twentieth of a jump's time)."""
    return bool(stiffening), bool(hysteresis_eta != 0 or coulomb_friction_N != 0)


def problem_variant(problem: Problem) -> tuple:
    """:func:`variant_of` a problem's crease model and jumper."""
    j = problem.jumper
    return variant_of(problem.crease.stiffening, j.hysteresis_eta, j.coulomb_friction_N)


@dataclass(frozen=True)
class JumpModel:
    """Numeric description of one jumper, ready to simulate.

    Parameters
    ----------
    geometry : forcelaw.Geometry
    crease : forcelaw.Crease
    m1, m2 : float
        Lower and upper end masses [kg].
    damping : float
        Viscous damping C between the masses [N s/m].
    g : float
        Gravitational acceleration [m/s^2].
    compression : float
        Compression of the bellow at release [m].
    hysteresis_eta : float
        Hysteresis's loss factor between the masses [-] (:func:`tmpopt.model.motion.
        dissipative_terms`).
    coulomb_friction_N : float
        Coulomb friction between the masses [N].
    """

    geometry: forcelaw.Geometry
    crease: forcelaw.Crease
    m1: float
    m2: float
    damping: float
    g: float
    compression: float
    hysteresis_eta: float = 0.0
    coulomb_friction_N: float = 0.0

    @classmethod
    def from_problem(cls, problem: Problem, geometry: forcelaw.Geometry | None = None) -> JumpModel:
        """The jump model of a validated problem.

        Parameters
        ----------
        problem : Problem
        geometry : forcelaw.Geometry, optional
            Replaces the problem's ``tmp`` design. It is not validated against
            Eq. 2.13/2.14, so that an optimum touching them within the solver's
            tolerance can still be simulated.
        """
        geometry = geometry or problem.geometry()
        m1, m2 = problem.masses(geometry)
        return cls(
            geometry=geometry,
            crease=problem.crease_model(),
            m1=m1,
            m2=m2,
            damping=problem.jumper.damping_Ns_m,
            g=problem.jumper.g,
            compression=problem.compression_m(geometry),
            hysteresis_eta=problem.jumper.hysteresis_eta,
            coulomb_friction_N=problem.jumper.coulomb_friction_N,
        )

    @classmethod
    def from_design(cls, problem: Problem, N: int, design) -> JumpModel:
        """The model of a design at N under a problem's crease model and masses.

        Parameters
        ----------
        problem : Problem
        N : int
        design : tmpopt.model.design.Design
        """
        return cls.from_problem(problem, design.geometry(N))

    def parameters(self, kinks=()) -> np.ndarray:
        """The parameter vector of the compiled dynamics functions: the force law's, then
        :data:`EXTRA_PARAMETERS` and the kink fold states (NaN where none)."""
        force_p = compiled.pack_parameters(self.geometry, self.crease)
        padded = list(kinks)[:MAX_KINKS] + [np.nan] * (MAX_KINKS - len(kinks))
        extra = [getattr(self, name) for name in EXTRA_PARAMETERS]
        return np.array([*force_p, *extra, *padded], dtype=float)

    @property
    def variant(self) -> tuple[bool, bool]:
        """Which compiled dynamics simulate this jumper (:func:`variant_of`)."""
        return variant_of(self.crease.stiffening, self.hysteresis_eta, self.coulomb_friction_N)

    def kinks(self) -> np.ndarray:
        """Fold states where the force law is C1 but not C2 (the fold limits)."""
        return compiled.kink_fold_states(self.geometry, self.crease)

    @property
    def full_height(self) -> float:
        """Bellow height at full extension N d [m]."""
        return float(geo.full_extension_height(self.geometry))

    @property
    def rest_height(self) -> float:
        """Resting bellow height [m]."""
        return float(geo.rest_height(self.geometry, self.crease.theta_M0))


@dataclass(frozen=True)
class SimulationSettings:
    """Integrator settings: relative/absolute tolerance, time limit [s], output step [s].

    ``restart_at_kinks`` never steps across a fold state where a fold angle crosses a
    fold limit (:func:`tmpopt.model.compiled.kink_fold_states`): each step that would is
    cut to end on the kink, which keeps DOP853's accuracy where the force law is not C2.
    Screening runs that only rank designs at rtol 1e-7 or 1e-8 turn it off.
    """

    rtol: float = 1e-11
    atol: float = 1e-13
    max_time_s: float = 5.0
    sample_dt_s: float = 0.0005
    restart_at_kinks: bool = True

    @classmethod
    def from_problem(cls, problem: Problem) -> SimulationSettings:
        s = problem.simulation
        return cls(rtol=s.rtol, atol=s.atol, max_time_s=s.max_time_s, sample_dt_s=s.sample_dt_s)
