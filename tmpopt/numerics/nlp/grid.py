"""The design NLP's discretisation: one solver is built per :class:`Grid`."""

from __future__ import annotations

from dataclasses import dataclass, replace

from tmpopt.numerics.jumpmodel import problem_variant


@dataclass(frozen=True)
class Grid:
    """The discretisation of the NLP; one solver is built per grid.

    Attributes
    ----------
    degree : int
        Radau collocation degree.
    intervals_prejump, intervals_rise, intervals_descent : int
        Number of equal intervals of each segment.
    max_fold_state : float
        Upper bound of ``s = h / (N d)``; full extension is ``s = 1``.
    stiffening : bool
        Whether the fold-limit stiffening (Eq. 2.8/2.9) is in the force law.
    slenderness : bool
        Whether the NLP has the rows of ``design.max_slenderness``. Only then: unbounded
        rows left in moved IPOPT's iterates enough to shift an optimum's clearance by
        1.4e-6 m (tests/test_pareto.py's ends), so a problem without a limit gets the
        NLP it always had.
    dissipative : bool
        Whether the NLP has hysteresis's and friction's terms (and parameters
        ``hysteresis_eta``, ``coulomb_friction``). Only then, for the same reason: with
        them at zero a start of the thesis problem took 101 iterations instead of 19.
    """

    degree: int = 3
    intervals_prejump: int = 20
    intervals_rise: int = 100
    intervals_descent: int = 100
    max_fold_state: float = 0.999
    stiffening: bool = True
    slenderness: bool = False
    dissipative: bool = False

    @classmethod
    def from_problem(cls, problem) -> Grid:
        """The grid a problem's ``solver:`` section asks for."""
        s = problem.solver
        rise = max(s.intervals_flight // 2, 1)
        return cls(
            degree=s.degree,
            intervals_prejump=s.intervals_prejump,
            intervals_rise=rise,
            intervals_descent=max(s.intervals_flight - rise, 1),
            max_fold_state=s.max_fold_state,
            stiffening=problem.crease.stiffening,
            slenderness=problem.design.max_slenderness is not None,
            dissipative=dissipative(problem),
        )

    def refined(self) -> Grid:
        """The same grid with every segment's intervals doubled."""
        return replace(
            self,
            intervals_prejump=2 * self.intervals_prejump,
            intervals_rise=2 * self.intervals_rise,
            intervals_descent=2 * self.intervals_descent,
        )

    @property
    def intervals_flight(self) -> int:
        """The flight's intervals: the rise's and the descent's [-]."""
        return self.intervals_rise + self.intervals_descent


def dissipative(problem) -> bool:
    """Whether the problem's jumper has hysteresis or friction (:func:`problem_variant`)."""
    return problem_variant(problem)[1]
