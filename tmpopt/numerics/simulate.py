"""The event-detecting two-phase jump simulator (Eq. 2.10-2.12, 3.3-3.5).

This is the reference every optimisation result is checked against, so it favours
accuracy: DOP853 at tight tolerances (:mod:`tmpopt.numerics.integrator.loop`, its steps
compiled by CasADi), with lift-off, landing, the apex of each mass and the bellow's
domain limits located as events on the steps themselves, and never a step across a
kink of the force law.

Phases
------
1. *Pre-jump*: the lower mass m1 rests on the ground (y1 = 0) and the upper mass m2
   rises, ``m2 y2'' = F - m2 g - C y2'``. The ground reaction on m1 is
   ``R = m1 g + F - C y2'`` (the bellow pushes m1 down with F and the damper pulls it up
   with C y2'); lift-off is the first time R falls to 0 (with C = 0: ``F = -m1 g``,
   Section 2.2).
2. *Flight*: both masses move, ``m1 y1'' = -F - m1 g + C (y2' - y1')`` and
   ``m2 y2'' = F - m2 g - C (y2' - y1')``, until the lower mass returns to the ground
   (y1 = 0). Air-time is landing minus lift-off; clearance is the largest height of the
   lower mass (Figure 2.3).

Heights are of the end masses above the ground [m], ``y2 - y1`` is the bellow height,
times in seconds.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from tmpopt.errors import SolveError
from tmpopt.model import compiled
from tmpopt.model.problem import Problem
from tmpopt.numerics.batch import jump_kernel, lane_kernel
from tmpopt.numerics.compiled_cache import compiler
from tmpopt.numerics.dynamics import FOLDED_FLAT_S, Phase, interpolant_of, phases, stepper_of
from tmpopt.numerics.integrator import Step, integrate
from tmpopt.numerics.integrator.compiled_loop import Batch
from tmpopt.numerics.integrator.dense_output import Dense
from tmpopt.numerics.jump_outcomes import (
    failed_jump,
    flight_stop,
    pre_jump_stop,
    refusal_before_release,
)
from tmpopt.numerics.jumpmodel import JumpModel, SimulationSettings, problem_variant
from tmpopt.numerics.per_thread import PerThread
from tmpopt.numerics.results import EnergyLedger, JumpResult, Trajectory

__all__ = [
    "JumpModel",
    "JumpResult",
    "SimulationSettings",
    "ballistic_scores",
    "mechanical_energy",
    "prepare",
    "simulate",
    "simulate_design",
    "simulate_model",
]

#: Whether the integrator runs its steps in compiled batches (the same points either way;
#: off only to compare the two). Without a C compiler the batch would run in CasADi's
#: virtual machine, slower than the Python loop (measured 13.2 ms against 11.6 ms a
#: verification jump), so it is used only compiled.
BATCHED = True
#: Events closer than this to lift-off are the lift-off itself, not a flight extremum [s].
LIFTOFF_EVENT_GUARD_S = 1e-7


class _Evaluator:
    """A phase's right-hand side with fixed parameters, through the buffer API."""

    def __init__(self, fn, p):
        self._x = np.zeros(fn.size1_in(0))
        self._p = np.asarray(p, float).copy()
        self._out = [np.zeros(fn.size1_out(i) * fn.size2_out(i)) for i in range(fn.n_out())]
        self._buffer, self._eval = fn.buffer()
        self._buffer.set_arg(0, memoryview(self._x))
        self._buffer.set_arg(1, memoryview(self._p))
        for i, out in enumerate(self._out):
            self._buffer.set_res(i, memoryview(out))

    def reset(self, p) -> None:
        self._p[:] = p

    def __call__(self, x) -> list[np.ndarray]:
        self._x[:] = x
        self._eval()
        return self._out

    def derivative(self, x) -> np.ndarray:
        return self(x)[0].copy()


def _buffers(phase: Phase) -> tuple:
    """``(step, batch, rhs)``: a phase's compiled functions with their buffers, made once
    per thread and reset for each simulation (making them anew cost about 0.35 ms of a
    3-4 ms screening jump, measured)."""
    p = np.zeros(phase.stepper.size1_in(2))  # placeholders until the first reset
    step = Step(phase.stepper, p, 1e-8, 1e-10)
    batch = Batch(phase.batch, p, 1e-8, 1e-10, step.nx, step.g.size, phase.locator)
    return step, batch, _Evaluator(phase.rhs, p)


_WORKSPACE = PerThread(_buffers)


def _workspace(phase: Phase, p, rtol: float, atol: float):
    """``(step, batch or None, rhs)`` of ``phase``, reset to ``p``, ``rtol``, ``atol``."""
    step, batch, rhs = _WORKSPACE.of(phase)
    step.reset(p, rtol, atol)
    batch.reset(p, rtol, atol)
    rhs.reset(p)
    return step, batch if BATCHED and compiler() is not None else None, rhs


def _outputs(phase: Phase, p, x) -> list[np.ndarray]:
    """Every output of ``phase.rhs`` at ``(x, p)``, flat, through the thread's buffers
    (the same evaluation as ``phase.rhs(x, p)``, which cost about 85 us a call here,
    twice a jump: 7 % of a screening jump, measured)."""
    _, _, rhs = _WORKSPACE.of(phase)
    rhs.reset(p)
    return [out.copy() for out in rhs(x)]


def _run(phase: Phase, model_p, x0, t0, t_end, settings, restart_at_kinks):
    step, batch, rhs = _workspace(phase, model_p, settings.rtol, settings.atol)
    step(x0, 0.0)  # a step of length zero returns the event functions at x0
    g0 = step.g.copy()
    kinks = list(phase.kinks) if restart_at_kinks else []
    return integrate(
        step, x0, t0, t_end, g0, list(phase.events), kinks, rhs.derivative, batch=batch
    )


class _Sampler:
    """The trajectory of a jump, sampled every ``dt`` on demand (picklable: it keeps the
    dense outputs and the parameters, never a compiled function)."""

    def __init__(self, variant, p, dense_pre, dense_flight, t_lo, t_end, dt):
        self.variant, self.p = variant, p
        self.dense_pre, self.dense_flight = dense_pre, dense_flight
        self.t_lo, self.t_end, self.dt = t_lo, t_end, dt

    def __call__(self) -> Trajectory:
        pre, flight = phases(*self.variant)
        first = _sample(self.dense_pre, pre, self.p, 0.0, self.t_lo, self.dt, prejump=True)
        if self.dense_flight is None:
            return first
        second = _sample(self.dense_flight, flight, self.p, self.t_lo, self.t_end, self.dt)
        return _concat(first, second)


def simulate_model(model: JumpModel, settings: SimulationSettings | None = None) -> JumpResult:
    """Simulate the two-phase jump of a numeric model.

    Parameters
    ----------
    model : JumpModel
    settings : SimulationSettings, optional

    Returns
    -------
    JumpResult
        ``success`` is False (with ``status`` and ``message``) when the jumper does not
        rise, does not lift off or land within ``max_time_s``, or the bellow reaches full
        extension (h = N d) or folds flat. Failures are returned, not raised;
        :func:`simulate` raises them.
    """
    settings = settings or SimulationSettings()
    variant = model.variant
    pre, flight = phases(*variant)
    p = model.parameters(model.kinks() if settings.restart_at_kinks else ())
    full = model.full_height
    y2_0 = model.rest_height - model.compression
    x0 = np.array([y2_0, 0.0, 0.0])
    _, F0, _, V0, _ = _outputs(pre, p, x0)
    F0, V0 = float(F0[0]), float(V0[0])
    fail = functools.partial(failed_jump, model, F0, V0)
    refused = refusal_before_release(model, y2_0, F0, full)
    if refused is not None:
        return fail(*refused, _empty_trajectory)

    # --- phase 1: pre-jump ---------------------------------------------------------------
    try:
        first = _run(pre, p, x0, 0.0, settings.max_time_s, settings, settings.restart_at_kinks)
    except RuntimeError as exc:  # the step size underflowed: no jump to report
        return fail("integration_failed", f"the integrator failed before lift-off: {exc}",
                    _empty_trajectory)  # fmt: skip
    dense_pre = _dense(variant, 0, p, settings, first)
    t_lo = first.t_end
    partial = _Sampler(variant, p, dense_pre, None, t_lo, t_lo, settings.sample_dt_s)
    stopped = pre_jump_stop(first.stopped_by, full, settings)
    if stopped is not None:
        return fail(*stopped, partial)
    ledger = _ledger(model, pre, p, first, V0, y2_0)

    # --- phase 2: flight -----------------------------------------------------------------
    x_lo = np.array([0.0, 0.0, *first.x_end])
    try:
        second = _run(
            flight, p, x_lo, t_lo, t_lo + settings.max_time_s, settings, settings.restart_at_kinks
        )
    except RuntimeError as exc:
        return fail("integration_failed", f"the integrator failed in flight: {exc}", partial,
                    liftoff_time_s=t_lo)  # fmt: skip
    dense_flight = _dense(variant, 1, p, settings, second)
    sampler = _Sampler(
        variant, p, dense_pre, dense_flight, t_lo, second.t_end, settings.sample_dt_s
    )
    known, landed = _flight_values(model, second, t_lo, float(first.x_end[0]))
    stopped = flight_stop(second, full, settings, landed)
    if stopped is not None:
        return fail(*stopped, sampler, **known)
    t_land = second.t_end
    return JumpResult(
        success=True,
        status="landed",
        message=f"landed after {t_land - t_lo:.4f} s of flight",
        landing_time_s=t_land,
        airtime_s=float(t_land - t_lo),
        release_force_N=F0,
        ledger=ledger,
        m1_kg=model.m1,
        m2_kg=model.m2,
        sampler=sampler,
        dense=(dense_pre, dense_flight),
        **known,
    )


def _ledger(model, pre, p, first, V0, y2_0) -> EnergyLedger:
    """Where the stored energy went by the lift-off."""
    total_mass = model.m1 + model.m2
    y2_lo, v2_lo, ed_lo = (float(v) for v in first.x_end)
    V_lo = float(_outputs(pre, p, first.x_end)[3][0])
    v_com = model.m2 * v2_lo / total_mass
    reduced_mass = model.m1 * model.m2 / total_mass
    return EnergyLedger(
        stored_J=V0,
        com_kinetic_at_liftoff_J=0.5 * total_mass * v_com**2,
        internal_at_liftoff_J=0.5 * reduced_mass * v2_lo**2 + V_lo,
        gravity_gain_at_liftoff_J=model.m2 * model.g * (y2_lo - y2_0),
        dissipated_before_liftoff_J=ed_lo,
    )


def _flight_values(model, second, t_lo: float, y2_lo: float) -> tuple[dict, bool]:
    """What the flight's events say (clearance and its time, the highest centre of mass,
    the grazing margin, the peak fold state), and whether the lower mass had an apex."""

    def after_liftoff(name):
        return [(t, x) for t, x in second.events[name] if t > t_lo + LIFTOFF_EVENT_GUARD_S]

    total_mass = model.m1 + model.m2
    apexes, troughs = after_liftoff("lower_apex"), after_liftoff("lower_trough")
    com = after_liftoff("com_apex")
    known = {"liftoff_time_s": t_lo}
    if apexes:
        t_best, x_best = max(apexes, key=lambda item: item[1][0])
        known.update(clearance_m=float(x_best[0]), clearance_time_s=float(t_best))
    if com:
        known["max_com_height_m"] = max(
            (model.m1 * x[0] + model.m2 * x[2]) / total_mass for _, x in com
        )
    known["grazing_margin_m"] = min(float(x[0]) for _, x in troughs) if troughs else math.nan
    full = model.full_height
    peaks = [(x[2] - x[0]) / full for _, x in second.events["bellow_peak"]]
    known["max_fold_state"] = float(max([y2_lo / full, *peaks]))
    return known, bool(apexes)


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
        NaN when the jumper does not lift off, or the integrator fails before it does.
    """
    settings = settings or SimulationSettings()
    pre, _ = phases(*model.variant)
    kinks = model.kinks() if settings.restart_at_kinks else ()
    p = model.parameters(kinks)
    y2_0 = model.rest_height - model.compression
    if y2_0 <= FOLDED_FLAT_S * model.full_height:
        return math.nan, math.nan  # compressed flat or beyond: nothing to integrate
    x0 = np.array([y2_0, 0.0, 0.0])
    try:
        path = _run(pre, p, x0, 0.0, settings.max_time_s, settings, settings.restart_at_kinks)
    except RuntimeError:  # the step size underflowed (measured on a wide, stiff design)
        return math.nan, math.nan
    if path.stopped_by != "liftoff":
        return math.nan, math.nan
    y2, v2, _ = path.x_end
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


def _dense(variant: tuple, index: int, p, settings: SimulationSettings, path) -> Dense:
    """The dense output of phase ``index``'s integration ``path`` (picklable: the compiled
    functions are looked up again where it is used)."""
    return Dense(
        functools.partial(stepper_of, variant, index), p, settings.rtol, settings.atol, path,
        functools.partial(interpolant_of, variant, index),
    )  # fmt: skip


def prepare(problem: Problem) -> None:
    """Compile (or load from the cache) the simulator's functions for ``problem``'s model
    variant in this process. Call it before forking workers that simulate: each would
    otherwise compile the same six functions at once (with an empty cache, the search's two
    screening workers did), and make the batch kernel (lanes, or CasADi's) anew."""
    variant = problem_variant(problem)
    phases(*variant)
    if lane_kernel(*variant) is None:
        jump_kernel(*variant)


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


def _sample(dense, phase: Phase, p, t0, t1, dt, prejump=False) -> Trajectory:
    times = _grid(t0, t1, dt)
    states = dense(times)
    forces = np.asarray(phase.rhs.map(times.size)(states, p)[1]).ravel()
    if prejump:
        zeros = np.zeros_like(times)
        y1, v1, y2, v2, dissipated = zeros, zeros.copy(), states[0], states[1], states[2]
    else:
        y1, v1, y2, v2, dissipated = states
    return Trajectory(
        time_s=times,
        y1_m=y1,
        y2_m=y2,
        v1_m_s=v1,
        v2_m_s=v2,
        force_N=forces,
        dissipated_J=dissipated,
        phase=np.full(times.size, "prejump" if prejump else "flight", dtype=object),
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

    ``1/2 m1 v1^2 + 1/2 m2 v2^2 + g (m1 y1 + m2 y2) + V(h) + E_d``: constant for an exact
    solution of Eq. 3.3-3.5 (and of Eq. 2.10-2.12 with C = 0).
    """
    s = (traj.y2_m - traj.y1_m) / model.full_height
    p = compiled.pack_parameters(model.geometry, model.crease)
    energy = np.asarray(
        compiled.force_function(bool(model.crease.stiffening)).map(s.size)(s, p)[3]
    ).ravel()
    return (
        0.5 * model.m1 * traj.v1_m_s**2
        + 0.5 * model.m2 * traj.v2_m_s**2
        + model.g * (model.m1 * traj.y1_m + model.m2 * traj.y2_m)
        + energy
        + traj.dissipated_J
    )
