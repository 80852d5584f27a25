"""No point of the front dominated by a design the run has seen, no point left failed.

An epsilon chain can fall into a local optimum with the constraint active (measured on
the thesis problem, seed 3: 0.6261 s at clearance = epsilon = 502.2 mm, while the same
run's air-time end was 0.6278 s at 511.8 mm). After the sweep, every front point is
compared with every verified design of the run: the ends, the other chains, NSGA-II's
population and the screening's jumps (the last two re-simulated at the verification
tolerance where they could matter). A dominated point, and a failed or unverified solve,
is re-solved from its neighbours on both sides and from the dominating (or best
reaching) design; only then is it reported as failed or dominated.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from tmpopt.design.front import epsilon as eps_method
from tmpopt.design.front.epsilon import distinct_count
from tmpopt.design.front.epsilon_solve import ResolveTask, resolve_task
from tmpopt.design.front.results import SweepEntry
from tmpopt.design.search.samples import Sample, verify
from tmpopt.model.design import Design

#: "At least as good" in both objectives, to this [s or m].
EQUAL_TOL = 1e-7
#: "Better" in one objective by more than this [s or m].
BETTER_TOL = 1e-5
#: Repair rounds (re-solve, rebuild the front, check again).
REPAIR_ROUNDS = 2
#: A sweep entry that stays dominated after its re-solves.
DOMINATED = "dominated"


@dataclass(frozen=True)
class Seen:
    """A verified design the run has seen: N, design, air-time [s], clearance [m]."""

    N: int
    design: Design
    airtime_s: float
    clearance_m: float
    source: str


def dominates(a, b) -> bool:
    """Whether (air-time, clearance) ``a`` dominates ``b`` (issue 17's tolerances)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.all(a >= b - EQUAL_TOL) and np.any(a > b + BETTER_TOL))


def dominator(value, seen: list[Seen]) -> Seen | None:
    """The seen design with the longest air-time among those dominating ``value``."""
    over = [s for s in seen if dominates((s.airtime_s, s.clearance_m), value)]
    return max(over, key=lambda s: s.airtime_s) if over else None


def seen_designs(problem, points, nsga2, samples) -> list[Seen]:
    """Every verified design of the run that could dominate a front point.

    ``points`` are verified design points (already at the verification tolerance);
    NSGA-II's feasible evaluations and the screening ``samples`` were simulated at a
    screening tolerance, so their non-dominated subset is re-simulated (a design that
    dominates a front point is dominated by, or is, one of those).
    """
    seen = [
        Seen(p.N, p.design, p.airtime_s, p.clearance_m, p.origin)
        for p in points
        if p.success and p.design is not None
    ]
    rough = [
        (e.N, e.design, e.airtime_s, e.clearance_m, "nsga2")
        for e in nsga2.evaluations
        if e.feasible
    ]
    rough += [(s.N, s.design, s.airtime_s, s.clearance_m, s.source) for s in samples]
    if rough:
        values = np.array([[r[2], r[3]] for r in rough])
        keep = eps_method.non_dominated(values)
        for (N, design, airtime, clearance, source), k in zip(rough, keep, strict=True):
            if not k:
                continue
            checked = verify(problem, Sample(N, design, airtime, clearance, source))
            if checked is not None:
                seen.append(Seen(N, design, checked.airtime_s, checked.clearance_m, source))
    return seen


def neighbours(sweep, N: int, epsilon: float):
    """The optimal entries at N just below and just above ``epsilon`` (None if none)."""
    at_N = sorted(
        (e for e in sweep if e.N == N and e.outcome.optimal), key=lambda e: e.outcome.epsilon
    )
    below = [e for e in at_N if e.outcome.epsilon < epsilon]
    above = [e for e in at_N if e.outcome.epsilon > epsilon]
    return (below[-1] if below else None), (above[0] if above else None)


def repair_front(problem, ends, sweep, nsga2, anchors, points, run):
    """Re-solve what a design of the run dominates or what failed, fill the gaps, mark
    what is still dominated. Returns the sweep, the repair and fill counts, and the
    designs seen."""
    solved = [p for r in ends.values() for p in r.points]
    samples = [s for r in ends.values() for s in r.samples]
    seen = seen_designs(problem, solved + _payloads(sweep), nsga2, samples)
    sweep, repairs = resolve_dominated(problem, sweep, seen, anchors, run)
    sweep, fills = fill_gaps(problem, sweep, points, run)
    sweep = mark_dominated(sweep, seen)
    return sweep, repairs, fills, seen


def value_of(entry: SweepEntry) -> tuple[float, float]:
    """(air-time [s], clearance [m]) of a sweep entry."""
    return entry.outcome.primary, entry.outcome.secondary


def _payloads(sweep) -> list:
    """The design points of the optimal entries."""
    return [e.point for e in sweep if e.outcome.optimal and e.point is not None]


def front_of(sweep) -> list[SweepEntry]:
    """The verified, non-dominated entries of all N, by rising clearance."""
    candidates = [e for e in sweep if e.outcome.optimal]
    values = np.array([value_of(e) for e in candidates]).reshape(-1, 2)
    keep = eps_method.non_dominated(values)
    front = [e for e, k in zip(candidates, keep, strict=True) if k]
    return sorted(front, key=lambda e: e.outcome.secondary)


def _better(new: eps_method.Outcome, old: eps_method.Outcome) -> bool:
    """Whether ``new`` replaces ``old``: optimal, and better unless ``old`` failed."""
    if not new.optimal:
        return False
    return not old.optimal or new.primary > old.primary + EQUAL_TOL


def _place(sweep, N, outcome, how: str) -> list[SweepEntry]:
    """The sweep with ``outcome`` at (N, its epsilon) when better than what is there."""
    epsilon = outcome.epsilon
    outcome = replace(outcome, message=f"{outcome.message} ({how})")
    for i, entry in enumerate(sweep):
        if entry.N == N and entry.outcome.epsilon == epsilon:
            if _better(outcome, entry.outcome):
                sweep[i] = SweepEntry(N, outcome)
            return sweep
    sweep.append(SweepEntry(N, outcome))
    return sweep


def resolve_dominated(problem, sweep, seen, anchors, run) -> tuple[list[SweepEntry], int]:
    """Re-solve dominated front points and failed solves (see tmpopt.design.front.repair)."""
    resolved = 0
    for round_ in range(REPAIR_ROUNDS):
        targets = []
        for entry in front_of(sweep):
            over = dominator(value_of(entry), seen)
            if over is not None:
                targets.append((entry.N, entry.outcome.epsilon, over))
        for entry in sweep:
            if entry.N in anchors and entry.outcome.status in (
                eps_method.FAILED, eps_method.NOT_VERIFIED,
            ):  # fmt: skip
                reaching = [s for s in seen if s.clearance_m >= entry.outcome.epsilon]
                best = max(reaching, key=lambda s: s.airtime_s) if reaching else None
                targets.append((entry.N, entry.outcome.epsilon, best))
        if not targets:
            break
        tasks = []
        for N, epsilon, over in targets:
            warm = tuple(
                (N, e.outcome.warm[0], e.outcome.warm[1])
                for e in neighbours(sweep, N, epsilon)
                if e is not None and e.outcome.warm is not None
            )
            cold = ((over.N, over.design),) if over is not None else ()
            tasks.append(ResolveTask(problem, float(epsilon), tuple(warm), tuple(cold)))
        results = run.tasks(resolve_task, tasks, f"repair-{round_}", "front repairs")
        for outcomes in results:
            resolved += 1
            for N_solved, outcome in outcomes:
                sweep = _place(sweep, N_solved, outcome, f"re-solved in repair round {round_ + 1}")
        seen = seen + [
            Seen(e.N, e.point.design, *value_of(e), "repair")
            for e in sweep
            if e.outcome.optimal and e.point is not None
        ]
    return sorted(sweep, key=lambda e: (e.N, e.outcome.epsilon)), resolved


def fill_gaps(problem, sweep, points, run) -> tuple[list[SweepEntry], int]:
    """While the front has fewer than ``points`` distinct points, give the widest gaps in
    clearance between neighbouring front points an epsilon of their own."""
    filled = 0
    for round_ in range(2):
        front = front_of(sweep)
        values = np.array([value_of(e) for e in front]).reshape(-1, 2)
        missing = points - distinct_count(values)
        if missing <= 0 or len(front) < 2:
            break
        gaps = sorted(
            range(len(front) - 1),
            key=lambda i: -(front[i + 1].outcome.secondary - front[i].outcome.secondary),
        )[:missing]
        tasks = []
        for i in gaps:
            left, right = front[i], front[i + 1]
            epsilon = 0.5 * (left.outcome.secondary + right.outcome.secondary)
            warm = tuple(
                (e.N, e.outcome.warm[0], e.outcome.warm[1])
                for e in (left, right)
                if e.outcome.warm is not None
            )
            tasks.append(ResolveTask(problem, float(epsilon), tuple(warm), ()))
        results = run.tasks(resolve_task, tasks, f"fill-{round_}", "front gaps")
        for outcomes in results:
            filled += 1
            for N_solved, outcome in outcomes:
                sweep = _place(sweep, N_solved, outcome, "an epsilon in a gap of the front")
    return sorted(sweep, key=lambda e: (e.N, e.outcome.epsilon)), filled


def mark_dominated(sweep, seen) -> list[SweepEntry]:
    """Front points still dominated by a seen design after the repair: not reported."""
    front = {id(e) for e in front_of(sweep)}
    out = []
    for entry in sweep:
        over = dominator(value_of(entry), seen) if id(entry) in front else None
        if over is not None:
            entry = SweepEntry(
                entry.N,
                replace(
                    entry.outcome,
                    status=DOMINATED,
                    message=f"dominated by a {over.source} design (N = {over.N}: "
                    f"{over.airtime_s:.6f} s, {over.clearance_m * 1e3:.4f} mm) even after "
                    "its re-solves",
                ),
            )
        out.append(entry)
    return out
