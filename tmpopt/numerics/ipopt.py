"""IPOPT through CasADi: one place for its options and for what its statuses mean.

Every NLP of tmpopt (the design NLP, the calibration fits, the linear-TMP fit) asks
IPOPT through :func:`options`, so that the printing, the limits and the warm-start
settings are the same everywhere, calls it through :func:`solve`, and reads the outcome
through :func:`converged`.

Limits are counted in iterations, never in seconds: the same problem must give the
same answer on a fast machine and on a busy one. A wall-time limit is set only as a
guard against a hang, far above any solve, and a solve it stops is reported as such
(:data:`WALL_TIME_STATUS`).
"""

from __future__ import annotations

import signal
import threading

#: IPOPT statuses whose point is a (local) optimum.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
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
    return f"IPOPT: {status}"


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
