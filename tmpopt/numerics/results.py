"""What a simulated jump returns: the trajectory, the energy ledger, the events."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tmpopt.errors import SolveError


@dataclass(frozen=True)
class Trajectory:
    """A sampled jump. Arrays share one time axis; ``phase`` is "prejump" or "flight"."""

    time_s: np.ndarray
    y1_m: np.ndarray
    y2_m: np.ndarray
    v1_m_s: np.ndarray
    v2_m_s: np.ndarray
    force_N: np.ndarray
    dissipated_J: np.ndarray
    phase: np.ndarray

    def to_frame(self) -> pd.DataFrame:
        """The trajectory as a table with unit-suffixed columns."""
        return pd.DataFrame(
            {
                "time_s": self.time_s,
                "y1_m": self.y1_m,
                "y2_m": self.y2_m,
                "v1_m_s": self.v1_m_s,
                "v2_m_s": self.v2_m_s,
                "force_N": self.force_N,
                "phase": self.phase,
            }
        )


@dataclass(frozen=True)
class EnergyLedger:
    """Where the stored energy goes by lift-off [J].

    ``stored = com_kinetic + internal + gravity + dissipated`` up to the
    integration error; ``internal`` is the energy of the relative motion
    (kinetic plus elastic) that rings in the bellow during the flight.
    """

    stored_J: float
    com_kinetic_at_liftoff_J: float
    internal_at_liftoff_J: float
    gravity_gain_at_liftoff_J: float
    dissipated_before_liftoff_J: float

    @property
    def closure_error_J(self) -> float:
        """The stored energy minus the sum of its parts [J]; zero for an exact integration."""
        return self.stored_J - (
            self.com_kinetic_at_liftoff_J
            + self.internal_at_liftoff_J
            + self.gravity_gain_at_liftoff_J
            + self.dissipated_before_liftoff_J
        )


@dataclass(frozen=True)
class JumpResult:
    """Outcome of one simulated jump.

    Attributes
    ----------
    success : bool
        True when the jumper lifted off and landed within the time limit.
    status : str
        "landed", or why not: "no_jump", "no_liftoff", "no_landing",
        "full_extension", "folded_flat", "over_compressed" (compressed by more than the
        height at rest), "integration_failed" (the step size underflowed).
    message : str
        A one-line explanation.
    liftoff_time_s, landing_time_s, airtime_s : float
        Event times and their difference [s] (NaN when not reached).
    clearance_m : float
        Largest height of the lower mass during the flight [m].
    clearance_time_s : float
        When it is reached [s].
    max_com_height_m : float
        Largest height of the centre of mass [m].
    max_fold_state : float
        Largest fold state ``s = h / (N d)`` of the jump (1 is full extension): at the
        lift-off or at a peak of the flight's bellow extension, located as events [-].
    grazing_margin_m : float
        Smallest height of the lower mass at a local minimum during the flight,
        before the final descent [m]; NaN when the lower mass has no interior
        minimum. Small values warn that a nearby design lands a cycle earlier.
    release_force_N : float
        Bellow force at release [N].
    ledger : EnergyLedger
    trajectory : Trajectory
        The sampled jump (computed on first use).
    m1_kg, m2_kg : float
        The end masses used [kg].
    sampler : callable
        Makes the trajectory.
    dense : tuple
        The pre-jump and flight dense outputs
        (:class:`tmpopt.numerics.integrator.dense_output.Dense`).
    """

    success: bool
    status: str
    message: str
    liftoff_time_s: float
    landing_time_s: float
    airtime_s: float
    clearance_m: float
    clearance_time_s: float
    max_com_height_m: float
    grazing_margin_m: float
    release_force_N: float
    ledger: EnergyLedger
    m1_kg: float
    m2_kg: float
    sampler: object = field(repr=False, compare=False)
    dense: tuple = field(default=(), repr=False, compare=False)
    max_fold_state: float = float("nan")

    @property
    def com_kinetic_at_liftoff_J(self) -> float:
        """The centre of mass's kinetic energy at lift-off [J] (the ledger's), under the
        name a batch's jump has it."""
        return self.ledger.com_kinetic_at_liftoff_J

    @functools.cached_property
    def trajectory(self) -> Trajectory:
        """The jump sampled every ``sample_dt_s`` (made on first use)."""
        return self.sampler()

    def states_at(self, times, interpolate: bool = False) -> dict[str, np.ndarray]:
        """The exact (dense-output) states at arbitrary times within the jump.

        Parameters
        ----------
        times : array_like
            Times from release [s], between 0 and the landing.
        interpolate : bool
            By DOP853's continuous extension of the accepted steps (cheap for thousands
            of times, accurate to the integration's tolerance) instead of one step from
            the last accepted point before each time.

        Returns
        -------
        dict
            ``y1_m, v1_m_s, y2_m, v2_m_s`` arrays at ``times``.
        """
        if len(self.dense) != 2:
            raise SolveError("this result has no dense output (the jump did not complete)")
        times = np.asarray(times, dtype=float)
        pre, flight = self.dense
        before = times <= self.liftoff_time_s
        out = {k: np.zeros(times.shape) for k in ("y1_m", "v1_m_s", "y2_m", "v2_m_s")}
        if before.any():
            x = pre.interpolate(times[before]) if interpolate else pre(times[before])
            out["y2_m"][before], out["v2_m_s"][before] = x[0], x[1]
        if (~before).any():
            x = flight.interpolate(times[~before]) if interpolate else flight(times[~before])
            for i, key in enumerate(("y1_m", "v1_m_s", "y2_m", "v2_m_s")):
                out[key][~before] = x[i]
        return out

    def to_frame(self) -> pd.DataFrame:
        """A one-row summary table (the CLI's ``summary.csv``)."""
        row = {
            "success": self.success,
            "status": self.status,
            "airtime_s": self.airtime_s,
            "clearance_m": self.clearance_m,
            "liftoff_time_s": self.liftoff_time_s,
            "landing_time_s": self.landing_time_s,
            "clearance_time_s": self.clearance_time_s,
            "max_com_height_m": self.max_com_height_m,
            "grazing_margin_m": self.grazing_margin_m,
            "max_fold_state": self.max_fold_state,
            "release_force_N": self.release_force_N,
            "stored_energy_J": self.ledger.stored_J,
            "liftoff_com_kinetic_J": self.ledger.com_kinetic_at_liftoff_J,
            "liftoff_internal_J": self.ledger.internal_at_liftoff_J,
            "liftoff_gravity_gain_J": self.ledger.gravity_gain_at_liftoff_J,
            "liftoff_dissipated_J": self.ledger.dissipated_before_liftoff_J,
            "m1_kg": self.m1_kg,
            "m2_kg": self.m2_kg,
        }
        return pd.DataFrame([row])
