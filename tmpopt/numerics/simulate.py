"""The event-detecting two-phase jump simulator (Eq. 2.10-2.12, 3.3-3.5).

This is the reference every optimisation result is checked against, so it
favours accuracy over speed: an explicit 8th-order Runge-Kutta method (DOP853)
at tight tolerances, with lift-off, landing, the apex of each mass and the
bellow's domain limits located as root-finding events on the dense output.

Phases
------
1. *Pre-jump*: the lower mass m1 rests on the ground (y1 = 0) and the upper
   mass m2 rises, ``m2 y2'' = F - m2 g - C y2'``. The ground reaction on m1 is
   ``R = m1 g + F - C y2'`` (the bellow pushes m1 down with F and the damper
   pulls it up with C y2'); lift-off is the first time R falls to 0 (with
   C = 0: ``F = -m1 g``, Section 2.2).
2. *Flight*: both masses move, ``m1 y1'' = -F - m1 g + C (y2' - y1')`` and
   ``m2 y2'' = F - m2 g - C (y2' - y1')``, until the lower mass returns to the
   ground (y1 = 0). Air-time is landing minus lift-off; clearance is the
   largest height of the lower mass (Figure 2.3).

Heights are of the end masses above the ground [m], ``y2 - y1`` is the bellow
height, times in seconds.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pandas as pd
from scipy.integrate import OdeSolution, solve_ivp

from tmpopt.errors import SolveError
from tmpopt.model import compiled, forcelaw
from tmpopt.model import geometry as geo
from tmpopt.model.problem import Problem

#: Fold state treated as full extension (theta_M = 90 deg) by the simulator's event.
FULL_EXTENSION_S = 1.0 - 1e-9
#: Fold state treated as folded flat (theta_M = 0).
FOLDED_FLAT_S = 1e-6
#: Offset of the landing event [m]: the lower mass starts the flight at exactly y1 = 0 with
#: zero velocity and acceleration, so round-off could otherwise "land" it at lift-off.
_LANDING_OFFSET_M = 1e-12
#: Events closer than this to lift-off are the lift-off itself, not a flight extremum [s].
_LIFTOFF_EVENT_GUARD_S = 1e-7
#: Fold-state offset of a kink event after a restart on that kink (see
#: :func:`_integrate_across_kinks`), and a bound on the pieces of one integration.
_KINK_OFFSET = 1e-12
_MAX_PIECES = 100_000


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
    """

    geometry: forcelaw.Geometry
    crease: forcelaw.Crease
    m1: float
    m2: float
    damping: float
    g: float
    compression: float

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

    def parameters(self) -> np.ndarray:
        """The parameter vector of the compiled dynamics functions."""
        force_p = compiled.pack_parameters(self.geometry, self.crease)
        return np.array([*force_p, self.m1, self.m2, self.damping, self.g], dtype=float)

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

    ``restart_at_kinks`` stops and restarts the integration wherever a fold angle
    crosses a fold limit (:func:`tmpopt.tmp.kink_fold_states`), which keeps DOP853's
    accuracy where the force law is not C2. It costs 50-70 restarts a jump (about
    twice the time); screening runs that only rank designs at rtol 1e-7 or 1e-8 turn
    it off.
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
        """stored minus the sum of its parts; zero for an exact integration."""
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
        "full_extension", "folded_flat".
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
    grazing_margin_m : float
        Smallest height of the lower mass at a local minimum during the flight,
        before the final descent [m]; NaN when the lower mass has no interior
        minimum. Small values warn that a nearby design lands a cycle earlier.
    release_force_N : float
        Bellow force at release [N].
    ledger : EnergyLedger
    trajectory : Trajectory
    m1_kg, m2_kg : float
        The end masses used [kg].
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
    trajectory: Trajectory = field(repr=False)
    dense: tuple = field(default=(), repr=False, compare=False)

    def states_at(self, times) -> dict[str, np.ndarray]:
        """The exact (dense-output) states at arbitrary times within the jump.

        Parameters
        ----------
        times : array_like
            Times from release [s], between 0 and the landing.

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
            x = pre(times[before])
            out["y2_m"][before], out["v2_m_s"][before] = x[0], x[1]
        if (~before).any():
            x = flight(times[~before])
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


# --- compiled dynamics --------------------------------------------------------------------


@functools.lru_cache(maxsize=2)
def _dynamics_functions(stiffening: bool = True) -> tuple[ca.Function, ca.Function]:
    """Pre-jump and flight right-hand sides as compiled CasADi functions (built once).

    Pre-jump state ``[y2, v2, E_d]``, flight state ``[y1, v1, y2, v2, E_d]``
    where ``E_d`` is the energy dissipated by the damper [J]. Both functions
    also return the bellow force, the fold state and the stored energy; the
    pre-jump one returns the ground reaction on m1.
    """
    p = ca.SX.sym("p", len(compiled.PARAMETER_NAMES) + 4)
    geometry, crease = compiled.unpack_parameters(p[: len(compiled.PARAMETER_NAMES)], stiffening)
    m1, m2, C, g = (p[len(compiled.PARAMETER_NAMES) + i] for i in range(4))
    full = geo.full_extension_height(geometry)

    law = forcelaw.ForceLaw(geometry, crease)
    x_pre = ca.SX.sym("x_pre", 3)
    y2, v2 = x_pre[0], x_pre[1]
    s = y2 / full
    F = law.force(s)
    V = law.energy(s)
    reaction = m1 * g + F - C * v2
    dx_pre = ca.vertcat(v2, (F - m2 * g - C * v2) / m2, C * v2**2)
    pre = ca.Function("prejump", [x_pre, p], [dx_pre, F, s, V, reaction])

    x_fl = ca.SX.sym("x_flight", 5)
    y1, v1, y2, v2 = x_fl[0], x_fl[1], x_fl[2], x_fl[3]
    s = (y2 - y1) / full
    F = law.force(s)
    V = law.energy(s)
    v_rel = v2 - v1
    dx_fl = ca.vertcat(
        v1,
        (-F - m1 * g + C * v_rel) / m1,
        v2,
        (F - m2 * g - C * v_rel) / m2,
        C * v_rel**2,
    )
    flight = ca.Function("flight", [x_fl, p], [dx_fl, F, s, V])
    return pre, flight


def _as_array(value) -> np.ndarray:
    return np.asarray(value, dtype=float).ravel()


class _FastEvaluator:
    """Calls a CasADi function with a fixed parameter vector through its buffer API.

    A plain ``fn(x, p)`` call from Python costs about 30 us in argument conversion;
    the buffer API costs about 1 us, which makes the integrator's right-hand side
    cheap enough for sampling-based optimisers.
    """

    def __init__(self, fn: ca.Function, p: np.ndarray):
        self._x = np.zeros(fn.size1_in(0))
        self._p = np.array(p, dtype=float)
        self._out = [np.zeros(fn.size1_out(i) * fn.size2_out(i)) for i in range(fn.n_out())]
        self._buffer, self._eval = fn.buffer()
        self._buffer.set_arg(0, memoryview(self._x))
        self._buffer.set_arg(1, memoryview(self._p))
        for i, out in enumerate(self._out):
            self._buffer.set_res(i, memoryview(out))

    def __call__(self, x) -> list[np.ndarray]:
        """All outputs at state ``x`` (views into reused buffers: copy what you keep)."""
        self._x[:] = x
        self._eval()
        return self._out


@dataclass
class _PiecewiseSolution:
    """What the simulator reads from ``solve_ivp``, for a run restarted at kinks."""

    t: np.ndarray
    t_events: list[np.ndarray]
    y_events: list[np.ndarray]
    sol: OdeSolution | None


def _integrate_across_kinks(
    fun, t_span, x0, events, kinks, fold_state_of, settings, dense: bool
) -> _PiecewiseSolution:
    """``solve_ivp(DOP853)`` that stops and restarts where the force law has a kink.

    Parameters
    ----------
    fun, t_span, x0, events
        As for :func:`scipy.integrate.solve_ivp`; a terminal event ends the run.
    kinks : numpy.ndarray
        Fold states where the right-hand side is C1 but not C2
        (:func:`tmpopt.tmp.kink_fold_states`).
    fold_state_of : callable
        ``s = fold_state_of(x)`` [-].
    settings : SimulationSettings
    dense : bool
        Whether to return the dense output (stitched across the restarts).

    Returns
    -------
    _PiecewiseSolution
        Events in time order over all pieces, the final time, the dense output.
    """
    # After crossing kink k in direction d (+1 rising), the next crossing of it must be
    # in direction -d. The restart starts exactly on the kink, where the event function
    # is zero up to rounding and a sign test could fire again at once; shifting the
    # event by d * KINK_OFFSET puts the restart safely on the right side, and the next
    # crossing is then detected KINK_OFFSET (1e-12 of the fold state) late.
    last_crossing = [0.0] * len(kinks)

    def kink_event(k):
        offset = last_crossing[k] * _KINK_OFFSET

        def crossing(t, x):
            return fold_state_of(x) - kinks[k] + offset

        crossing.terminal = True
        crossing.direction = -last_crossing[k]
        return crossing

    t0, t_end = t_span
    x = np.asarray(x0, dtype=float)
    t_events = [[] for _ in events]
    y_events = [[] for _ in events]
    ts, interpolants = [], []
    first_step = None
    pieces = 0
    while True:
        pieces += 1
        if pieces > _MAX_PIECES:  # each piece moves s by >= _KINK_OFFSET: cannot happen
            raise RuntimeError(f"the integration restarted {_MAX_PIECES} times at kinks")
        kink_events = [kink_event(k) for k in range(len(kinks))]
        sol = solve_ivp(
            fun,
            (t0, t_end),
            x,
            method="DOP853",
            rtol=settings.rtol,
            atol=settings.atol,
            events=(*events, *kink_events),
            dense_output=dense,
            first_step=None if first_step is None else min(first_step, t_end - t0),
        )
        n = len(events)
        for i in range(n):
            t_events[i].extend(sol.t_events[i])
            y_events[i].extend(sol.y_events[i])
        if dense:
            ts.extend(sol.sol.ts if not ts else sol.sol.ts[1:])
            interpolants.extend(sol.sol.interpolants)
        hit = [k for k in range(len(kinks)) if sol.t_events[n + k].size]
        stopped_by_own_event = any(
            getattr(e, "terminal", False) and sol.t_events[i].size for i, e in enumerate(events)
        )
        if sol.status != 1 or not hit or stopped_by_own_event:
            break
        k = min(hit, key=lambda j: sol.t_events[n + j][0])
        t0, x = float(sol.t_events[n + k][0]), np.array(sol.y_events[n + k][0])
        rising = fold_state_of(x + 1e-6 * fun(t0, x)) > fold_state_of(x)  # the sign of ds/dt
        last_crossing[k] = 1.0 if rising else -1.0
        # Continue with the step size the integrator had reached: solve_ivp's own first
        # step guess after a restart is far too bold here (one step from one kink to the
        # next, with 5e-7 relative energy error in its dense output).
        if sol.t.size >= 3:  # a piece of one step says nothing new about the step size
            first_step = float(sol.t[-2] - sol.t[-3])

    def stack(values, width):
        return np.array(values) if values else np.zeros((0, width))

    return _PiecewiseSolution(
        t=sol.t,
        t_events=[np.array(v) for v in t_events],
        y_events=[stack(v, x.size) for v in y_events],
        sol=OdeSolution(np.array(ts), interpolants) if dense else None,
    )


def _kinks(model: JumpModel, settings: SimulationSettings) -> np.ndarray:
    if not settings.restart_at_kinks:
        return np.zeros(0)
    return compiled.kink_fold_states(model.geometry, model.crease)


def _domain_events(fold_state_of):
    def full_extension(t, x):
        return FULL_EXTENSION_S - fold_state_of(x)

    def folded_flat(t, x):
        return fold_state_of(x) - FOLDED_FLAT_S

    for event in (full_extension, folded_flat):
        event.terminal = True
        event.direction = -1
    return full_extension, folded_flat


def simulate_model(model: JumpModel, settings: SimulationSettings | None = None) -> JumpResult:
    """Simulate the two-phase jump of a numeric model.

    Parameters
    ----------
    model : JumpModel
    settings : SimulationSettings, optional

    Returns
    -------
    JumpResult
        ``success`` is False (with ``status`` and ``message``) when the jumper
        does not rise, does not lift off or land within ``max_time_s``, or the
        bellow reaches full extension (h = N d) or folds flat. Failures are
        returned, not raised; :func:`simulate` raises them.
    """
    settings = settings or SimulationSettings()
    pre_fn, flight_fn = _dynamics_functions(bool(model.crease.stiffening))
    p = model.parameters()
    full = model.full_height
    total_mass = model.m1 + model.m2

    y2_0 = model.rest_height - model.compression
    x0 = np.array([y2_0, 0.0, 0.0])
    F0, _, V0, _ = (float(v) for v in pre_fn(x0, p)[1:])
    nan = math.nan

    def fail(status: str, message: str, traj: Trajectory, **known) -> JumpResult:
        values = dict(
            liftoff_time_s=nan,
            landing_time_s=nan,
            airtime_s=nan,
            clearance_m=nan,
            clearance_time_s=nan,
            max_com_height_m=nan,
            grazing_margin_m=nan,
        )
        values.update(known)
        return JumpResult(
            success=False,
            status=status,
            message=message,
            release_force_N=F0,
            ledger=EnergyLedger(V0, nan, nan, nan, nan),
            m1_kg=model.m1,
            m2_kg=model.m2,
            trajectory=traj,
            **values,
        )

    if F0 <= model.m2 * model.g:
        return fail(
            "no_jump",
            f"the bellow force at release ({F0:.4g} N) does not exceed the upper mass's weight "
            f"({model.m2 * model.g:.4g} N): nothing jumps",
            _empty_trajectory(),
        )

    # --- phase 1: pre-jump ---------------------------------------------------------------
    kinks = _kinks(model, settings)
    sol1 = _integrate_prejump(pre_fn, p, x0, full, kinks, settings, dense=True)
    t_lo = float(sol1.t[-1])
    traj_pre = _sample_prejump(sol1, 0.0, t_lo, settings.sample_dt_s, pre_fn, p)
    if sol1.t_events[1].size:
        return fail(
            "full_extension",
            f"the bellow reached full extension (h = N d = {full:.4g} m) before lift-off; "
            "the model does not hold beyond it",
            traj_pre,
        )
    if sol1.t_events[2].size:
        return fail("folded_flat", "the bellow folded flat (theta_M = 0) before lift-off", traj_pre)
    if not sol1.t_events[0].size:
        return fail(
            "no_liftoff",
            f"the lower mass did not lift off within {settings.max_time_s:g} s "
            "(the bellow never pulls harder than the lower mass's weight)",
            traj_pre,
        )

    y2_lo, v2_lo, ed_lo = (float(v) for v in sol1.y_events[0][0])
    V_lo = float(pre_fn(sol1.y_events[0][0], p)[3])
    v_com = model.m2 * v2_lo / total_mass
    reduced_mass = model.m1 * model.m2 / total_mass
    ledger = EnergyLedger(
        stored_J=V0,
        com_kinetic_at_liftoff_J=0.5 * total_mass * v_com**2,
        internal_at_liftoff_J=0.5 * reduced_mass * v2_lo**2 + V_lo,
        gravity_gain_at_liftoff_J=model.m2 * model.g * (y2_lo - y2_0),
        dissipated_before_liftoff_J=ed_lo,
    )

    # --- phase 2: flight -----------------------------------------------------------------
    flight_eval = _FastEvaluator(flight_fn, p)

    def rhs_flight(t, x):
        return flight_eval(x)[0].copy()

    def landing(t, x):
        return x[0] + _LANDING_OFFSET_M

    def lower_apex(t, x):
        return x[1]

    def lower_trough(t, x):
        return x[1]

    def com_apex(t, x):
        return model.m1 * x[1] + model.m2 * x[3]

    landing.terminal, landing.direction = True, -1
    lower_apex.direction = -1
    lower_trough.direction = 1
    com_apex.direction = -1
    flight_domain = _domain_events(lambda x: (x[2] - x[0]) / full)

    x_lo = np.array([0.0, 0.0, y2_lo, v2_lo, ed_lo])
    sol2 = _integrate_across_kinks(
        rhs_flight,
        (t_lo, t_lo + settings.max_time_s),
        x_lo,
        (landing, lower_apex, lower_trough, com_apex, *flight_domain),
        kinks,
        lambda x: (x[2] - x[0]) / full,
        settings,
        dense=True,
    )
    t_end = float(sol2.t[-1])
    traj = _concat(traj_pre, _sample_flight(sol2, t_lo, t_end, settings.sample_dt_s, flight_fn, p))

    def after_liftoff(times, states):
        keep = times > t_lo + _LIFTOFF_EVENT_GUARD_S
        return times[keep], states[keep]

    apex_t, apex_x = after_liftoff(sol2.t_events[1], sol2.y_events[1])
    trough_t, trough_x = after_liftoff(sol2.t_events[2], sol2.y_events[2])
    com_t, com_x = after_liftoff(sol2.t_events[3], sol2.y_events[3])
    known = {"liftoff_time_s": t_lo}
    if apex_t.size:
        best = int(np.argmax(apex_x[:, 0]))
        known.update(clearance_m=float(apex_x[best, 0]), clearance_time_s=float(apex_t[best]))
    if com_t.size:
        com_heights = (model.m1 * com_x[:, 0] + model.m2 * com_x[:, 2]) / total_mass
        known["max_com_height_m"] = float(np.max(com_heights))
    known["grazing_margin_m"] = float(np.min(trough_x[:, 0])) if trough_t.size else nan

    if sol2.t_events[4].size:
        return fail(
            "full_extension",
            f"the bellow reached full extension (h = N d = {full:.4g} m) in flight at "
            f"t = {sol2.t_events[4][0]:.4g} s; the model does not hold beyond it",
            traj,
            **known,
        )
    if sol2.t_events[5].size:
        return fail("folded_flat", "the bellow folded flat (theta_M = 0) in flight", traj, **known)
    if not sol2.t_events[0].size or not apex_t.size:
        return fail(
            "no_landing",
            f"the jumper did not land within {settings.max_time_s:g} s of lift-off",
            traj,
            **known,
        )
    t_land = float(sol2.t_events[0][0])
    return JumpResult(
        success=True,
        status="landed",
        message=f"landed after {t_land - t_lo:.4f} s of flight",
        landing_time_s=t_land,
        airtime_s=t_land - t_lo,
        release_force_N=F0,
        ledger=ledger,
        m1_kg=model.m1,
        m2_kg=model.m2,
        trajectory=traj,
        dense=(sol1.sol, sol2.sol),
        **known,
    )


def _integrate_prejump(pre_fn, p, x0, full, kinks, settings: SimulationSettings, dense: bool):
    """Integrate the pre-jump phase until lift-off, full extension or folding flat.

    Returns scipy's solution; ``t_events`` are (lift-off, full extension, folded flat).
    """
    pre_eval = _FastEvaluator(pre_fn, p)

    def rhs_pre(t, x):
        return pre_eval(x)[0].copy()

    def liftoff(t, x):
        return float(pre_eval(x)[4][0])

    liftoff.terminal = True
    liftoff.direction = -1
    return _integrate_across_kinks(
        rhs_pre,
        (0.0, settings.max_time_s),
        x0,
        (liftoff, *_domain_events(lambda x: x[0] / full)),
        kinks,
        lambda x: x[0] / full,
        settings,
        dense,
    )


def ballistic_scores(model: JumpModel, settings: SimulationSettings | None = None):
    """Cheap, smooth stand-ins for air-time and clearance: the pre-jump phase only.

    The centre of mass flies ballistically from lift-off. Its flight time back to its
    resting height ``m2 h0 / (m1 + m2)`` stands in for the air-time, and its apex height
    for the clearance. The real values differ by where the ringing bellow is at the
    landing and at the apex, which is what makes them rugged; these scores rank designs
    for start-point screening without those ripples.

    Returns
    -------
    flight_time_s, apex_height_m : float
        NaN when the jumper does not lift off.
    """
    settings = settings or SimulationSettings()
    pre_fn, _ = _dynamics_functions(bool(model.crease.stiffening))
    p = model.parameters()
    y2_0 = model.rest_height - model.compression
    kinks = _kinks(model, settings)
    sol = _integrate_prejump(
        pre_fn, p, np.array([y2_0, 0.0, 0.0]), model.full_height, kinks, settings, dense=False
    )
    if not sol.t_events[0].size:
        return math.nan, math.nan
    y2, v2, _ = sol.y_events[0][0]
    total = model.m1 + model.m2
    v_com = model.m2 * v2 / total
    y_com = model.m2 * y2 / total
    drop = y_com - model.m2 * model.rest_height / total
    flight = (v_com + math.sqrt(v_com**2 + 2 * model.g * max(drop, 0.0))) / model.g
    return flight, y_com + v_com**2 / (2 * model.g)


def simulate(problem: Problem, settings: SimulationSettings | None = None) -> JumpResult:
    """Simulate the jump of a problem; raise if it does not complete.

    Parameters
    ----------
    problem : Problem
    settings : SimulationSettings, optional
        Defaults to the problem's ``simulation:`` section.

    Returns
    -------
    JumpResult
        A successful jump.

    Raises
    ------
    SolveError
        When the jump does not complete (the message says why).

    Examples
    --------
    >>> import tmpopt
    >>> problem = tmpopt.load_problem("problems/nonlinear_jumper.yaml")
    >>> result = tmpopt.simulate(problem)
    >>> round(result.airtime_s, 3)
    0.579
    """
    settings = settings or SimulationSettings.from_problem(problem)
    result = simulate_model(JumpModel.from_problem(problem), settings)
    if not result.success:
        raise SolveError(f"{problem.name}: simulation {result.status}: {result.message}")
    return result


def simulate_design(problem: Problem, N: int, design) -> JumpResult:
    """Simulate a design at N with the problem's simulator settings (failures are returned).

    Parameters
    ----------
    problem : Problem
    N : int
    design : tmpopt.model.design.Design
    """
    return simulate_model(
        JumpModel.from_design(problem, N, design), SimulationSettings.from_problem(problem)
    )


# --- sampling -----------------------------------------------------------------------------


def _grid(t0: float, t1: float, dt: float) -> np.ndarray:
    n = max(int(math.floor((t1 - t0) / dt)), 0)
    times = t0 + dt * np.arange(n + 1)
    if times[-1] < t1:
        times = np.append(times, t1)
    return times


def _sample_prejump(sol, t0, t1, dt, pre_fn, p) -> Trajectory:
    times = _grid(t0, t1, dt)
    states = sol.sol(times)
    forces = _as_array(pre_fn.map(times.size)(states, p)[1])
    zeros = np.zeros_like(times)
    return Trajectory(
        time_s=times,
        y1_m=zeros,
        y2_m=states[0],
        v1_m_s=zeros.copy(),
        v2_m_s=states[1],
        force_N=forces,
        dissipated_J=states[2],
        phase=np.full(times.size, "prejump", dtype=object),
    )


def _sample_flight(sol, t0, t1, dt, flight_fn, p) -> Trajectory:
    times = _grid(t0, t1, dt)
    states = sol.sol(times)
    forces = _as_array(flight_fn.map(times.size)(states, p)[1])
    return Trajectory(
        time_s=times,
        y1_m=states[0],
        y2_m=states[2],
        v1_m_s=states[1],
        v2_m_s=states[3],
        force_N=forces,
        dissipated_J=states[4],
        phase=np.full(times.size, "flight", dtype=object),
    )


def _concat(first: Trajectory, second: Trajectory) -> Trajectory:
    # The flight starts where the pre-jump ends: keep that instant once, as pre-jump.
    skip = (
        1
        if first.time_s.size and second.time_s.size and second.time_s[0] <= first.time_s[-1]
        else 0
    )
    return Trajectory(
        **{
            name: np.concatenate([getattr(first, name), getattr(second, name)[skip:]])
            for name in Trajectory.__dataclass_fields__
        }
    )


def _empty_trajectory() -> Trajectory:
    empty = np.zeros(0)
    return Trajectory(empty, empty, empty, empty, empty, empty, empty, np.zeros(0, dtype=object))


def mechanical_energy(model: JumpModel, traj: Trajectory) -> np.ndarray:
    """Total mechanical energy plus dissipated energy along a trajectory [J].

    ``1/2 m1 v1^2 + 1/2 m2 v2^2 + g (m1 y1 + m2 y2) + V(h) + E_d``: constant
    for an exact solution of Eq. 3.3-3.5 (and of Eq. 2.10-2.12 with C = 0).
    """
    s = (traj.y2_m - traj.y1_m) / model.full_height
    p = compiled.pack_parameters(model.geometry, model.crease)
    energy = _as_array(compiled.force_function(bool(model.crease.stiffening)).map(s.size)(s, p)[3])
    return (
        0.5 * model.m1 * traj.v1_m_s**2
        + 0.5 * model.m2 * traj.v2_m_s**2
        + model.g * (model.m1 * traj.y1_m + model.m2 * traj.y2_m)
        + energy
        + traj.dissipated_J
    )
