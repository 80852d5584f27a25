"""IPOPT through CasADi: one place for its options and for what its statuses mean.

Every NLP of tmpopt (the design NLP, the calibration fits, the linear-TMP fit) asks
IPOPT through :func:`options`, so that the printing, the limits and the warm-start
settings are the same everywhere, calls it through :func:`solve`, and reads the outcome
through :func:`converged`. The design NLP's and the trajectory fit's solvers are made by
:func:`nlpsol`, with a :class:`DivergenceGuard`.

Limits are counted in iterations, never in seconds: the same problem must give the
same answer on a fast machine and on a busy one. A wall-time limit is set only as a
guard against a hang, far above any solve, and a solve it stops is reported as such
(:data:`WALL_TIME_STATUS`).
"""

from __future__ import annotations

import signal
import threading

import casadi as ca
import numpy as np

#: The status of a solve that :class:`DivergenceGuard` stopped: its point is the last
#: acceptable iterate before the iterates diverged.
DIVERGED_STATUS = "Acceptable_Point_Before_Divergence"
#: IPOPT statuses whose point is a (local) optimum.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level", DIVERGED_STATUS)
#: An iterate is acceptable when IPOPT's primal and dual infeasibility (its statistics'
#: ``inf_pr`` and ``inf_du``) and its barrier parameter are at most this: IPOPT's own
#: ``acceptable_tol``.
ACCEPTABLE = 1e-6
#: After an acceptable iterate, a primal infeasibility above this is an iterate away from it.
DIVERGED = 1e-2
#: This many iterates away since the last acceptable one is divergence: the solve is
#: stopped. Logged over every solve of eight of the shipped and benchmark problems, the
#: solves that wandered off an acceptable point and came back had at most 19 such iterates
#: (one converged 136 iterations after its first acceptable point); the one that never came
#: back (:class:`DivergenceGuard`) had 94.
DIVERGED_ITERATIONS = 40
#: The status of a solve that :class:`DivergenceGuard` stopped because its iterate had
#: stopped moving: not an optimum, and the point IPOPT would have returned at its
#: iteration limit.
STALLED_STATUS = "Stalled_Iterate"
#: This many iterations in a row that leave the iterate and the barrier parameter exactly
#: as they were, with no acceptable iterate before them, is a stalled solve: it is stopped.
STALLED_ITERATIONS = 20
#: The status of a solve the wall-time guard stopped.
WALL_TIME_STATUS = "Maximum_WallTime_Exceeded"
#: The default wall-time guard [s]: a hang, not a slow solve (they take seconds at most).
WALL_TIME_GUARD_S = 600.0
#: IPOPT's warm start from a neighbouring primal-dual solution. By default IPOPT
#: ignores the multipliers it is given and pushes the start 1 % into the interior of
#: its bounds; at an optimum on the fold-state bound near full extension that push alone
#: breaks the dynamics (measured: a converged neighbour's start went from 1e-3 to 1.9
#: infeasibility, and the barrier then diverged with seconds of MUMPS refactorisation an
#: iteration). Starting on the neighbour, with its multipliers and a small barrier
#: parameter, keeps the start where it is.
WARM_START = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-5,
}


def options(
    *,
    tol: float,
    max_iter: int,
    max_wall_time_s: float = WALL_TIME_GUARD_S,
    warm: bool = False,
    **extra,
) -> dict:
    """``nlpsol`` options for IPOPT: silent, limited by iterations, guarded against hangs.

    Parameters
    ----------
    tol : float
        IPOPT's convergence tolerance.
    max_iter : int
        Iterations before a solve counts as failed.
    max_wall_time_s : float
        The hang guard [s]; keep it far above any normal solve.
    warm : bool
        Start from the given primal-dual point (:data:`WARM_START`).
    **extra
        Further IPOPT options (e.g. ``mu_strategy="adaptive"``).

    Returns
    -------
    dict
        For ``casadi.nlpsol(name, "ipopt", nlp, options)``.
    """
    ipopt = {
        "print_level": 0,
        "sb": "yes",
        "tol": tol,
        "max_iter": int(max_iter),
        "max_wall_time": float(max_wall_time_s),
        **(WARM_START if warm else {}),
        **extra,
    }
    return {"print_time": False, "ipopt": ipopt}


def converged(status: str) -> bool:
    """Whether an IPOPT return status is a (local) optimum."""
    return status in CONVERGED


def status_message(status: str, max_wall_time_s: float = WALL_TIME_GUARD_S) -> str:
    """A one-line explanation of a status that is not an optimum."""
    if status == WALL_TIME_STATUS:
        return (
            f"IPOPT: {status}: the wall-time guard ({max_wall_time_s:g} s) stopped a solve "
            "that the iteration limit did not; this result depends on the machine's speed"
        )
    if status == STALLED_STATUS:
        return (
            f"IPOPT: {status}: the iterate had not moved for {STALLED_ITERATIONS} iterations "
            "before any acceptable one, and the solve was stopped"
        )
    return f"IPOPT: {status}"


class DivergenceGuard(ca.Callback):
    """IPOPT's iteration callback: stop a solve whose iterates diverge after an acceptable
    point, and keep that point.

    Measured (``benchmarks/design_problems/stiff_main_light_airtime.yaml``, N = 9, one of
    the screened starts with ``--seed 1 --screen 150 --evolution 150``): IPOPT reached a
    primal infeasibility of 1.2e-7 and a dual one of 1.3e-8 at iteration 12, short of its
    tolerance; its steps then grew threefold an iteration with shrinking Hessian
    regularisation, the infeasibility rose to 114 at iteration 17 and never came back,
    and MUMPS, asked for more and more memory for the wild iterates' factorisations,
    made the solve last minutes instead of about 1 s. IPOPT's own acceptable-level stop
    needs 15 acceptable iterations in a row (``acceptable_iter``), and a smaller number
    would stop healthy solves early. Some solves do wander off an acceptable point and
    come back to a better one, so the guard waits for :data:`DIVERGED_ITERATIONS`
    iterates away from it. It changes nothing in a solve that does not diverge: it only
    reads IPOPT's statistics and copies the acceptable iterates, which cost about 0.4 ms
    an iteration (7 ms, 3.7 %, of a 17-iteration solve at N = 10, measured).

    It also stops a solve that has stalled: :data:`STALLED_ITERATIONS` iterations in a row
    that leave the iterate and the barrier parameter bit for bit as they were, before any
    acceptable iterate. Measured on a trajectory fit (``problems/nonlinear_jumper.yaml``
    against the 150-frame video of ``benchmarks/bench_calibrate.py``, the ``rest_angle``
    candidate): a start after an event move, at a primal infeasibility of 4.7e15, had
    IPOPT's Hessian regularisation at its 1e20 ceiling and its step length at 0 from
    iteration 20 to its limit of 500, every iterate the same, and two such solves took
    20 s of the candidate's 100. Stopped, such a solve returns the point it would have
    returned at its limit, as not converged (:data:`STALLED_STATUS`).
    """

    def __init__(self, n_x: int, n_g: int, n_p: int):
        ca.Callback.__init__(self)
        self._sizes = {"x": n_x, "f": 1, "g": n_g, "lam_x": n_x, "lam_g": n_g, "lam_p": n_p}
        self.solver = None
        self.reset()
        self.construct("divergence_guard", {})

    def reset(self) -> None:
        """Forget the last solve."""
        #: The last acceptable iterate, ``{name: array}`` (by :func:`casadi.nlpsol_out`).
        self.acceptable: dict | None = None
        self.acceptable_iteration = -1
        self.away = 0  # iterates with a primal infeasibility above DIVERGED since then
        self.still = 0  # iterations in a row that left the iterate and mu as they were
        self._previous: tuple[np.ndarray, float] | None = None
        self.stopped = False
        self.stalled = False

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        history = self.solver.stats().get("iterations", {})
        if not history.get("inf_pr"):
            return [0]
        if len(history["inf_pr"]) == 1:
            self.reset()  # a new solve, whoever called it (not only :func:`solve`)
        inf_pr, inf_du, mu = (history[k][-1] for k in ("inf_pr", "inf_du", "mu"))
        if self._stalls(np.array(arg[0], float), mu):
            self.stalled = True
            return [1]
        if max(inf_pr, inf_du, mu) <= ACCEPTABLE:
            names = [ca.nlpsol_out(i) for i in range(ca.nlpsol_n_out())]
            self.acceptable = {n: np.array(a, float) for n, a in zip(names, arg, strict=True)}
            self.acceptable_iteration = len(history["inf_pr"]) - 1
            self.away = 0
        elif self.acceptable is not None and inf_pr > DIVERGED:
            self.away += 1
            if self.away >= DIVERGED_ITERATIONS:
                self.stopped = True
                return [1]
        return [0]

    def _stalls(self, x: np.ndarray, mu: float) -> bool:
        """Whether this iterate ends :data:`STALLED_ITERATIONS` in a row that changed
        nothing. After an acceptable iterate the divergence rule decides instead, so a
        solve that has found an acceptable point is never stopped as stalled."""
        previous, self._previous = self._previous, (x, mu)
        unchanged = previous is not None and previous[1] == mu and np.array_equal(previous[0], x)
        self.still = self.still + 1 if unchanged and self.acceptable is None else 0
        return self.still >= STALLED_ITERATIONS


def nlpsol(name: str, oracle: ca.Function, options: dict) -> ca.Function:
    """``casadi.nlpsol(name, "ipopt", oracle, options)`` with a :class:`DivergenceGuard`
    as its iteration callback (:func:`solve` returns the guard's acceptable point when it
    stops a diverging solve, and names a stalled one). ``oracle`` is ``(x, p) -> (f, g)``."""
    guard = DivergenceGuard(oracle.nnz_in(0), oracle.nnz_out(1), oracle.nnz_in(1))
    solver = ca.nlpsol(name, "ipopt", oracle, {**options, "iteration_callback": guard})
    guard.solver = solver
    solver.divergence_guard = guard  # the solver holds the callback, the guard its solver
    return solver


def solve(solver, **arguments) -> tuple[dict, dict]:
    """``solver(**arguments)`` and its ``stats()``, with Ctrl-C stopping the program.

    CasADi checks for a Ctrl-C between IPOPT's iterations and, when Python's SIGINT
    handler raises KeyboardInterrupt there, catches it and returns the status
    ``NonIpopt_Exception_Thrown``: the command went on to its next solve, as if this one
    had failed (measured: a robust solve interrupted this way, and the command ran on to
    its end). A handler that notes the signal before Python's raises it is set for the
    call, and the interrupt is raised again after it. (Where Python does not handle
    SIGINT, in a thread other than the main one or a process that ignores it, the call is
    made as it is.)

    A solver made by :func:`nlpsol` that its :class:`DivergenceGuard` stopped returns the
    guard's last acceptable iterate, with the status :data:`DIVERGED_STATUS` and the
    iterate's number as ``stats["acceptable_iteration"]``; one it stopped as stalled
    returns the stalled iterate, with the status :data:`STALLED_STATUS`.

    Parameters
    ----------
    solver : casadi.Function
        An ``nlpsol``.
    **arguments
        Its inputs (``x0``, ``p``, ``lbx``, ...).

    Returns
    -------
    solution, stats : dict
    """
    guard = getattr(solver, "divergence_guard", None)
    if guard is not None:
        guard.reset()  # a solve that fails before its first iteration leaves no stop behind
    solution, stats = _interruptible(solver, arguments)
    if guard is not None and guard.stopped:
        solution = {name: ca.DM(value) for name, value in guard.acceptable.items()}
        stats = {**stats, "return_status": DIVERGED_STATUS,
                 "acceptable_iteration": guard.acceptable_iteration}  # fmt: skip
    elif guard is not None and guard.stalled:
        stats = {**stats, "return_status": STALLED_STATUS}  # IPOPT's point: the stalled one
    return solution, stats


def _interruptible(solver, arguments: dict) -> tuple[dict, dict]:
    """``solver(**arguments)`` and its ``stats()``, Ctrl-C raised after the call."""
    interrupted = []
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.getsignal(signal.SIGINT)
    if not callable(previous):
        return solver(**arguments), solver.stats()

    def noted(signum, frame):
        interrupted.append(signum)
        previous(signum, frame)

    signal.signal(signal.SIGINT, noted)
    try:
        solution = solver(**arguments)
    finally:
        signal.signal(signal.SIGINT, previous)
    if interrupted:
        raise KeyboardInterrupt
    return solution, solver.stats()
