"""The divergence guard of IPOPT's solves (tmpopt.numerics.ipopt.DivergenceGuard).

Its decisions are checked on iterate histories recorded from real solves of the design
NLP (the statistics IPOPT gave the guard, iteration by iteration); its plumbing on a small
NLP; and the solve it was made for, end to end.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

import tmpopt
from tmpopt.design.search.solve import solve_point
from tmpopt.model.design import Design
from tmpopt.numerics import ipopt

ROOT = Path(__file__).resolve().parents[1]
ACCEPTABLE_ITERATE = (1.2e-7, 1.3e-8, 1e-11)  # (inf_pr, inf_du, mu)
#: After an acceptable iterate, the primal infeasibilities above 1e-2 of a solve that never
#: came back (benchmarks/design_problems/stiff_main_light_airtime.yaml, the start of the
#: last test; its first twelve, repeated) and of two that did: the thesis problem's N = 7,
#: and a solve of the same stiff problem (all of theirs), as IPOPT's statistics gave them.
NEVER_BACK = [7.09, 3.96, 2.55, 5.71, 2.43, 3.65, 4.94, 4.82, 4.82, 4.81, 4.81, 4.8] * 5
CAME_BACK_THESIS = [0.0766, 0.0174, 2.08, 0.207, 0.895, 0.0487]
CAME_BACK_STIFF = [12.3, 8.94, 7.55, 7.29, 6.4, 5.51, 4.49, 3.98, 9.84, 5.2, 0.688, 0.0224,
                   4.32, 2.97, 0.803]  # fmt: skip


class _Recorded:
    """A stand-in for the solver: its ``stats()`` hold the history so far."""

    def __init__(self):
        self.history = {"inf_pr": [], "inf_du": [], "mu": []}

    def stats(self):
        return {"iterations": self.history}


def _replay(iterates) -> tuple[ipopt.DivergenceGuard, list[int]]:
    """Feed ``(inf_pr, inf_du, mu)`` iterates to a guard, each at a point of its own;
    returns it and its answers."""
    return _replay_points([(*it, [float(k), 0.0]) for k, it in enumerate(iterates)])


def _replay_points(iterates) -> tuple[ipopt.DivergenceGuard, list[int]]:
    """Feed ``(inf_pr, inf_du, mu, x)`` iterates to a guard; returns it and its answers."""
    guard = ipopt.DivergenceGuard(2, 1, 0)
    guard.solver = _Recorded()
    answers = []
    for inf_pr, inf_du, mu, x in iterates:
        for name, value in zip(("inf_pr", "inf_du", "mu"), (inf_pr, inf_du, mu), strict=True):
            guard.solver.history[name].append(value)
        x = ca.DM(x)
        answers.append(int(guard.eval([x, ca.DM(0.0), ca.DM(0.0), x, ca.DM(0.0),
                                       ca.DM.zeros(0, 1)])[0]))  # fmt: skip
    return guard, answers


def _rosenbrock() -> ca.Function:
    """Rosenbrock's function with one linear constraint, as ``(x, p) -> (f, g)``."""
    x = ca.SX.sym("x", 2)
    return ca.Function("rosenbrock", [x, ca.SX.sym("p", 0)],
                       [(x[0] - 1) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, x[0] + x[1]],
                       ["x", "p"], ["f", "g"])  # fmt: skip


def _away(values, inf_du=0.1, mu=1e-11):
    return [(v, inf_du, mu) for v in values]


def test_the_guard_stops_a_solve_that_stays_away_from_its_acceptable_point():
    start = [(5.0, 1.0, 0.1), (1e-3, 1e-2, 1e-4), ACCEPTABLE_ITERATE]
    guard, answers = _replay(start + _away(NEVER_BACK))
    stop_at = len(start) + ipopt.DIVERGED_ITERATIONS - 1
    assert answers.index(1) == stop_at  # the 40th iterate away from it, not before
    assert guard.stopped and guard.acceptable_iteration == 2
    assert guard.acceptable["x"].ravel().tolist() == [2.0, 0.0]  # the acceptable one's point


def test_the_guard_lets_solves_that_come_back_converge():
    for came_back in (CAME_BACK_THESIS, CAME_BACK_STIFF):
        iterates = [ACCEPTABLE_ITERATE, *_away(came_back), (1e-12, 1e-10, 1e-11)]
        guard, answers = _replay(iterates)
        assert answers == [0] * len(iterates) and not guard.stopped
        assert guard.acceptable_iteration == len(iterates) - 1  # the converged one
    # Iterates far from feasible before any acceptable one are the solve's own business.
    guard, answers = _replay(_away(NEVER_BACK, inf_du=1.0, mu=0.1))
    assert not any(answers) and guard.acceptable is None


def test_a_stopped_solve_returns_the_acceptable_iterate(monkeypatch):
    nlp = _rosenbrock()
    options = ipopt.options(tol=1e-10, max_iter=100)
    free = ipopt.solve(ipopt.nlpsol("free", nlp, options), x0=[-1, 1], lbg=-10, ubg=10)[0]
    # Thresholds under which the start (inf_du 2.7, mu 0.1) is the only acceptable iterate
    # and every later one is away from it: the guard stops the second iterate after it.
    monkeypatch.setattr(ipopt, "ACCEPTABLE", 3.0)
    monkeypatch.setattr(ipopt, "DIVERGED", -1.0)
    monkeypatch.setattr(ipopt, "DIVERGED_ITERATIONS", 2)
    solver = ipopt.nlpsol("guarded", nlp, options)
    solution, stats = ipopt.solve(solver, x0=[-1, 1], lbg=-10, ubg=10)
    assert stats["return_status"] == ipopt.DIVERGED_STATUS
    assert ipopt.converged(ipopt.DIVERGED_STATUS)
    assert stats["acceptable_iteration"] == 0 and stats["iter_count"] == 2
    assert np.array(solution["x"]).ravel().tolist() == [-1.0, 1.0]
    assert float(solution["f"]) == 4.0  # the start's objective, worked out by hand
    assert np.allclose(np.array(free["x"]).ravel(), [1.0, 1.0])  # unguarded, it converges
    # The same solver, guard reset, runs as if unguarded once the thresholds are back.
    monkeypatch.undo()
    again = ipopt.solve(solver, x0=[-1, 1], lbg=-10, ubg=10)[0]
    assert np.array(again["x"]).ravel().tolist() == np.array(free["x"]).ravel().tolist()


def test_the_solve_that_never_came_back_ends_at_its_acceptable_point():
    """The screened start (``--seed 1 --screen 150 --evolution 150``, N = 9) whose solve ran
    for minutes inside MUMPS: here the guard stops it at its 55th iteration and the point
    it keeps verifies in the simulator. Without the guard it is hundreds of iterations."""
    problem = tmpopt.load_problem(ROOT / "benchmarks/design_problems/stiff_main_light_airtime.yaml")
    start = Design(c=0.039740332275413, d=0.020030744544229057, l=0.03759821790128022,
                   m=0.03996264441150916, alpha_deg=33.17845585999367)  # fmt: skip
    point = solve_point(problem, 9, "airtime", start, start_index=1)
    assert point.success and point.converged
    assert point.iterations < 100


#: A stalled trajectory fit's iterates (problems/nonlinear_jumper.yaml, the rest_angle
#: candidate on benchmarks/bench_calibrate.py's video, after an event move): from its
#: 20th iteration to its 500th, IPOPT's statistics were these, and the iterate never moved.
STALLED = (9.38e14, 1.64e13, 6.2e8)


def test_the_guard_stops_a_solve_whose_iterate_no_longer_moves():
    moving = [(4.71e15, 101.0, 1.0, [0.0, 0.0]), (1e15, 1e3, 10.0, [0.5, 0.1])]
    still = [(*STALLED, [0.7, 0.2])] * (ipopt.STALLED_ITERATIONS + 5)
    guard, answers = _replay_points(moving + still)
    # The first of the still iterates is a move; the STALLED_ITERATIONS-th after it stops.
    assert answers.index(1) == len(moving) + ipopt.STALLED_ITERATIONS
    assert guard.stalled and not guard.stopped


def test_the_guard_lets_a_solve_that_pauses_go_on():
    paused = [(*STALLED, [0.7, 0.2])] * ipopt.STALLED_ITERATIONS  # one short of a stop
    moved_on = [(1.0, 1.0, 0.1, [0.7, 0.2 + 1e-16])]
    guard, answers = _replay_points(paused + moved_on + paused)
    assert not any(answers) and not guard.stalled
    # The barrier parameter changing is progress too, with the iterate where it was.
    mus = [(*STALLED[:2], 10.0**-k, [0.7, 0.2]) for k in range(2 * ipopt.STALLED_ITERATIONS)]
    assert not any(_replay_points(mus)[1])
    # After an acceptable iterate, the divergence rule decides, not this one.
    acceptable = [(*ACCEPTABLE_ITERATE, [0.7, 0.2])]
    close = [(1e-3, 1e-3, 1e-11, [0.7, 0.2])] * (3 * ipopt.STALLED_ITERATIONS)
    guard, answers = _replay_points(acceptable + close)
    assert not any(answers) and not guard.stalled


def test_a_stalled_solve_returns_its_iterate_as_not_converged(monkeypatch):
    nlp = _rosenbrock()
    options = ipopt.options(tol=1e-10, max_iter=3)
    limited = ipopt.solve(ca.nlpsol("limited", "ipopt", nlp, options), x0=[-1, 1], lbg=-10,
                          ubg=10)  # fmt: skip
    # A stand-in for a stall: every iterate counts as unchanged, so with a limit of three
    # the guard stops the solve at its third iteration, where IPOPT's limit would stop it.
    monkeypatch.setattr(ipopt, "STALLED_ITERATIONS", 3)
    monkeypatch.setattr(np, "array_equal", lambda a, b: True)
    solver = ipopt.nlpsol("stalled", nlp, options)
    solution, stats = ipopt.solve(solver, x0=[-1, 1], lbg=-10, ubg=10)
    assert stats["return_status"] == ipopt.STALLED_STATUS
    assert not ipopt.converged(ipopt.STALLED_STATUS)
    assert stats["iter_count"] == limited[1]["iter_count"] == 3
    assert np.array(solution["x"]).ravel().tolist() == np.array(limited[0]["x"]).ravel().tolist()
    assert "had not moved for 3 iterations" in ipopt.status_message(stats["return_status"])
