"""One solve of a trajectory fit from one start: its starting point, the stage that places
the bench's nuisances, the moves of the release and lift-off frames, and the check of the
integration steps.

:mod:`tmpopt.calibration.trajectory.fit` tries several starts and reports the best; each
is :func:`solve_from_start` here. The NLP is :mod:`tmpopt.calibration.trajectory.shooting`.
"""

from __future__ import annotations

import functools

import numpy as np

from tmpopt.calibration.trajectory.jump_dynamics import JumpDynamics
from tmpopt.calibration.trajectory.shooting import SUBSTEPS, ShootingNLP, TrialFrames
from tmpopt.calibration.trajectory.shooting_starts import fill_lengths, transfer
from tmpopt.calibration.trajectory.step_accuracy import refined_substeps
from tmpopt.calibration.trajectory.trials import Trial, release_guess, simulate_frames
from tmpopt.errors import SolveError
from tmpopt.numerics import ipopt

#: How a fit whose events are still moving when the moves run out begins its note.
MODEL_MISTIMES = "the model cannot time the jump as measured"
#: How a fit whose steps could not be made as accurate as the data ask begins its note.
STEPS_SHORT = "the fit's Runge-Kutta steps are coarser than the data ask"
#: The frames that place the nuisances reach this many pre-jump durations past the lift-off.
EARLY_FLIGHT = 1.0
#: The largest fold state s = h / (N d) a node is started at. A measured height within
#: noise of full extension, or beyond it, started at s = 1 - 1e-9 puts cos(theta_M) at
#: 4e-5 and the force of Eq. 2.1 at 2e4 times its size, and the first defects at 1e31
#: (measured on a linear jumper's video that reads 173.1 mm against N d = 172.8 mm).
MAX_NODE_FOLD_STATE = 0.99
#: The smallest fold state a node is started at (the bellow all but folded flat).
MIN_NODE_FOLD_STATE = 1e-3
#: A fit's integration steps must be accurate to this share of the tracking noise; a
#: fit whose steps are not is solved again with twice as many.
STEP_ERROR_NOISES = 0.1
#: How often the release or lift-off frame may be moved before the fit stops moving it
#: (in each stage: placing the nuisances, then the whole fit).
MAX_EVENT_MOVES = 12


@functools.lru_cache(maxsize=16)
def jump_dynamics(problem, effect_names: tuple[str, ...]) -> JumpDynamics:
    """The jump's dynamics with the named effects (built once per problem and effects)."""
    from tmpopt.calibration.effects import LIBRARY

    return JumpDynamics(problem, [LIBRARY[name] for name in effect_names])


@functools.lru_cache(maxsize=32)
def trajectory_nlp(problem, effect_names, keys, noise, substeps=SUBSTEPS) -> ShootingNLP:
    """The shooting NLP for frames and events ``keys`` (built once per shape)."""
    trials = [TrialFrames(np.array(k[0]), k[1], k[2]) for k in keys]
    return ShootingNLP(jump_dynamics(problem, effect_names), trials, noise, substeps)


def frames_for(trial: Trial, rows: np.ndarray) -> dict:
    """A trial's measured heights up to its landing and their weights (fitted rows: 1)."""
    keep = slice(0, trial.end)
    return {
        "y1": trial.y1[keep],
        "y2": trial.y2[keep],
        "weight": rows[trial.index[keep]].astype(float),
    }


def fold_angle(height, dynamics):
    """The main-fold angle of a bellow height (inside the model's domain)."""
    s = np.clip(np.asarray(height, float) / dynamics.full_height, MIN_NODE_FOLD_STATE,
                MAX_NODE_FOLD_STATE)  # fmt: skip
    return np.arcsin(s)


# A cold start fits the bench's nuisances first, with the model held at its start and only
# the frames up to shortly after the lift-off weighted: with the release times and offsets
# right, the model's parameters are fitted from inside their basin (measured: the linear
# jumper's clean video otherwise ends in a local optimum trading kM_scale against kS_scale,
# at twice the noise). The early frames are where a model that lacks an effect is still
# close to the jump; fitted to the whole flight, the nuisances of a model short of 8 g of
# moving sheet drifted the release 12 frames early and the offsets 30 mm off, a basin the
# effect that explains the data could not leave.
def solve_from_start(problem, effects, dynamics, layout, trials, rows, noise, q0, patient=False):
    """Solve from one start (a parameter vector, the measured heights, or a warm
    ``solution``), moving the release and lift-off frames until each event lies inside
    its frame interval, and the steps until they are accurate to the data; ``patient``
    allows each solve :data:`~tmpopt.calibration.trajectory.shooting.PATIENT_ITERATIONS`.

    Returns ``(f, nlp, w, p, bounds, status, multipliers, notes)``; raises SolveError.
    """
    names = tuple(e.name for e in effects)
    frames = [frames_for(t, rows) for t in trials]
    held_out = [not f["weight"].any() for f in frames]
    heights = [(t.h0, t.off1, t.off2)  # a trial without fitted frames keeps these guesses
               for t in trials]  # fmt: skip
    nlp, w, warm = _start(problem, names, dynamics, trials, noise, q0)
    # A cold start is staged: the nuisances first (see the comment above the function).
    staged = warm is None
    max_moves, refine = _moves_allowed(warm), _refines(warm)
    q_start = w[: nlp.n_q].copy()
    last = placed = None  # the last whole fit; the last converged staged solve
    staged_moves = moves = 0
    # Whether the solve is one with finer steps than the last fit's: from its solution
    # and multipliers ("warm"), or with the steps' lengths filled in anew ("cold").
    refining = None
    while True:
        bounds = nlp.bounds(*((q_start, q_start) if staged else (layout.lower, layout.upper)),
                            held_out, heights)  # fmt: skip
        p = nlp.data(_early(frames, nlp) if staged else frames)
        solution, status = _solve_once(nlp, w, p, bounds, warm, patient)
        warm = None  # after an event moves, the next placement starts cold
        if not ipopt.converged(status) and staged and placed is not None:
            # A move of the nuisances' stage led to a start the dynamics cannot integrate
            # (measured: a linear jumper's clean video near full extension, whose lift-off
            # moved one frame, started at a defect of 1.6e17). Back to the last placement
            # that converged: the whole fit moves the events itself.
            (nlp, w), placed, staged = placed, None, False
            continue
        if not ipopt.converged(status) and refining == "warm":
            # The finer steps from the last fit's point, their lengths filled in anew.
            w, refining = fill_lengths(nlp, transfer(last[1], nlp, last[2], None)), "cold"
            continue
        if not ipopt.converged(status) and refining == "cold":
            return (*last, (_steps_short(status),))
        if not ipopt.converged(status) and last is not None:
            break  # a move of the whole fit failed: the last fit, its event on an edge
        if not ipopt.converged(status) and staged and _finite(solution):
            # The first placement did not converge (out of iterations, or stalled): the
            # whole fit goes on from its last iterate rather than failing (measured: the
            # declared model of a light jumper's video, far from the data, whose start was
            # rebuilt on the data past the model's fold-through).
            w, staged = np.asarray(solution["x"]).ravel(), False
            continue
        if not ipopt.converged(status):
            raise SolveError(status)
        w = np.asarray(solution["x"]).ravel()
        moved = nlp.moved_events(w)
        if staged:
            placed = (nlp, w)
            if moved is None or staged_moves >= MAX_EVENT_MOVES:
                # The nuisances are in place, or as near as the declared model can place
                # them (measured: a wide bellow's video with Coulomb friction, which the
                # declared model lacks, kept moving its release through every move).
                staged = False
                continue
            staged_moves += 1
        else:
            last = (float(solution["f"]), nlp, w, p, bounds, status, _multipliers(solution))
            finer = None if moved is not None or not refine else _finer_steps(nlp, w, noise)
            if moved is None and finer is None:
                return (*last, ())
            refining = "warm" if moved is None else None
            if refining:  # the same frames with more steps where they fall short
                nlp, warm = _finer(problem, names, noise, last, finer)
                continue
            if moves == max_moves:
                break
            moves += 1
        w, nlp = _moved(problem, names, dynamics, noise, nlp, w, moved)
    return (*last, (_mistimed(),))


def _moves_allowed(warm) -> int:
    """How often the whole fit may move an event: not at all in a fold started from a full
    fit whose event ended on an edge, which would move it again and end on the same edge
    (measured: a rest-angle candidate's folds, 7 s each of cold solves after a 5-iteration
    warm one), else :data:`MAX_EVENT_MOVES`."""
    return 0 if warm is not None and warm.get("mistimed") else MAX_EVENT_MOVES


def _refines(warm) -> bool:
    """Whether the fit may refine its steps: not in a fold of cross-validation, which keeps
    the full fit's (its held-out error is of the model as fitted, and a full fit whose
    finer steps did not converge left its folds to try them again, 500 iterations each to
    no optimum: measured, a light jumper's hysteresis candidate, 38 s of its folds' 39 s)."""
    return not (warm is not None and warm.get("fold"))


def _finer(problem, names, noise, last, substeps):
    """The NLP of the last fit's frames with ``substeps``, and its warm start.

    The same frames and events: the same variables and constraints in the same order, so
    the last fit's solution and multipliers start the finer NLP (measured: a light
    jumper's baseline, whose finer NLP started from lengths filled in anew at an invalid
    number, so that the coarse fit was kept, converged from there)."""
    nlp = trajectory_nlp(problem, names, _keys(last[1].trials), noise, substeps)
    return nlp, {"lam_x": last[6][0], "lam_g": last[6][1]}


def _mistimed() -> str:
    """The note of a fit still moving an event after every allowed move (or whose fit
    after a move failed): the model wants the event further than the frames it can be
    placed between, as a model that lacks an effect does (its jump too short or too long).
    The last fit is a least-squares optimum with the event on the edge of its interval,
    reported as such, not a failure that loses the fit."""
    return (
        f"{MODEL_MISTIMES}: the release or lift-off of a trial still sits on the edge of its "
        f"frame interval after {MAX_EVENT_MOVES} moves"
    )


def _steps_short(status: str) -> str:
    """The note of a fit whose finer steps did not converge (IPOPT's ``status``): the last
    fit, with the steps it had, is reported, said to be coarser than the data ask."""
    return (
        f"{STEPS_SHORT}: a solve with more steps where they fall short did not converge "
        f"({status}), so the fit with fewer is reported"
    )


def _finite(solution) -> bool:
    """Whether a solve's iterate is a point (every entry finite)."""
    return bool(np.all(np.isfinite(np.asarray(solution["x"]).ravel())))


def _keys(trials) -> tuple:
    return tuple(t.key for t in trials)


def _multipliers(solution) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(solution["lam_x"]).ravel(), np.asarray(solution["lam_g"]).ravel()


def _start(problem, names, dynamics, trials, noise, q0):
    """The NLP, its starting point and the warm solution (if any) of a start: a warm
    ``solution`` dict, a ``("data", q)`` tuple (nodes on the measured heights), or
    model parameters (the model's own jump)."""
    if isinstance(q0, dict):  # a warm start: the full fit's events and solution
        nlp = trajectory_nlp(problem, names, q0["keys"], noise, q0["substeps"])
        return nlp, q0["w"].copy(), q0
    if isinstance(q0, tuple):  # the model's events, the measured heights as nodes
        nlp, w = _start_from_simulation(problem, names, dynamics, trials, noise, q0[1])
        for block, trial, frames_ in zip(nlp.blocks, trials, nlp.trials, strict=True):
            measured = _measured_nodes(trial, frames_)
            measured[:, 0] = fold_angle(measured[:, 0], dynamics)
            w[block["nodes"]] = measured.ravel()
        return nlp, fill_lengths(nlp, w), None
    nlp, w = _start_from_simulation(problem, names, dynamics, trials, noise, q0)
    return nlp, w, None


def _solve_once(nlp: ShootingNLP, w, p, bounds, warm, patient=False):
    """One IPOPT solve of the placement; returns its solution and status."""
    lbx, ubx, lbg, ubg = bounds
    args = {"x0": np.clip(w, lbx, ubx), "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    solver = nlp.patient_solver if patient else nlp.solver
    if warm is not None:
        solver = nlp.warm_solver
        args.update(lam_x0=warm["lam_x"], lam_g0=warm["lam_g"])
    solution, stats = ipopt.solve(solver, **args)
    return solution, stats["return_status"]


def _moved(problem, names, dynamics, noise, nlp, w, moved):
    """The NLP of the moved events and the solution carried over to it."""
    new = trajectory_nlp(problem, names, _keys(moved), noise, nlp.substeps)

    def model_state(j, k):
        # A frame that becomes a node: the old release state (a frame that was at rest).
        return np.array([fold_angle(w[nlp.blocks[j]["h0"]], dynamics), 0.0])

    return fill_lengths(new, transfer(nlp, new, w, model_state)), new


def _finer_steps(nlp: ShootingNLP, w: np.ndarray, noise: float):
    """The substeps of a fit whose Runge-Kutta steps are off by more than
    :data:`STEP_ERROR_NOISES` of the tracking noise in some frame interval (more there,
    the others as they are), or None where they are not (or cannot be made finer)."""
    return refined_substeps(nlp, w, STEP_ERROR_NOISES * noise)


def _early(frames: list[dict], nlp: ShootingNLP) -> list[dict]:
    """The frames with only those up to :data:`EARLY_FLIGHT` pre-jump durations after each
    lift-off weighted (the stage that places the nuisances)."""
    out = []
    for f, trial in zip(frames, nlp.trials, strict=True):
        end = trial.liftoff + 1 + max(round(EARLY_FLIGHT * (trial.liftoff - trial.rest)), 4)
        weight = f["weight"].copy()
        weight[end:] = 0.0
        out.append({**f, "weight": weight})
    return out


def _start_from_simulation(problem, names, dynamics, trials, noise, q0):
    """The NLP and a start from the model's own jump with parameters ``q0``."""
    guesses, plan = [], []
    for trial in trials:
        times = trial.t[: trial.end]
        t_rel = release_guess(dynamics, trial, q0)
        nodes, r, a, t_lo = simulate_frames(dynamics, times, trial.h0, t_rel, q0)
        nodes = within_domain(nodes, trial, dynamics)
        guesses.append((nodes, t_rel, t_lo))
        plan.append(TrialFrames(times, r, a))
    nlp = trajectory_nlp(problem, names, _keys(plan), noise)
    w = np.zeros(nlp.n_w)
    w[: nlp.n_q] = q0
    for block, trial, (nodes, t_rel, t_lo), p in zip(
        nlp.blocks, trials, guesses, plan, strict=True
    ):
        w[block["h0"]], w[block["off1"]], w[block["off2"]] = trial.h0, trial.off1, trial.off2
        w[block["release"]], w[block["liftoff"]] = t_rel, t_lo
        angles = np.column_stack([fold_angle(nodes[:, 0], dynamics), nodes[:, 1]])
        w[block["nodes"]] = angles[p.rest + 1 :].ravel()
    return nlp, fill_lengths(nlp, w)


def _measured_nodes(trial: Trial, frames: TrialFrames) -> np.ndarray:
    """Nodes on the measured bellow heights from the frame after the release on."""
    return measured_states(trial)[frames.rest + 1 :]


def measured_states(trial: Trial) -> np.ndarray:
    """The measured bellow heights (less the guessed offsets) and their rates by a
    Savitzky-Golay derivative (a cubic over 9 frames, fewer in a short trial), which
    differentiates video noise far less than a difference quotient, at every frame up to
    the landing."""
    # Imported here: scipy.signal imports scipy.stats, 0.7 s that a fit from a model start
    # (the usual case) does not need.
    from scipy.signal import savgol_filter

    times = trial.t[: trial.end]
    heights = (trial.y2 - trial.y1)[: trial.end] - (trial.off2 - trial.off1)
    window = min(9, times.size if times.size % 2 else times.size - 1)
    rates = savgol_filter(
        heights, window, min(3, window - 1), deriv=1, delta=float(np.median(np.diff(times)))
    )
    return np.column_stack([heights, rates])


def within_domain(nodes: np.ndarray, trial: Trial, dynamics) -> np.ndarray:
    """The model's own jump up to where it leaves the model's domain, the measured heights
    from there on.

    A model far from the data can fold its bellow through flat in flight: the declared
    model of a light jumper's video (half its sheet mass with the ends) bounced at full
    extension, then went to a height of -3.96 N d, and the shooting NLP started there at
    defects of 8.8e30. Nodes past that point on the data instead keep the start inside the
    domain, where IPOPT can move it."""
    s = nodes[:, 0] / dynamics.full_height
    outside = ~np.all(np.isfinite(nodes), axis=1) | (s <= MIN_NODE_FOLD_STATE) | (s >= 1.0)
    if not outside.any():
        return nodes
    first = int(np.argmax(outside))
    nodes = nodes.copy()
    nodes[first:] = measured_states(trial)[first:]
    return nodes
