"""The trajectory fit as one NLP: multiple shooting over the measured frames.

Every frame after the release is a node holding the bellow's main-fold angle and rate
``(theta_M, v)`` (its height is ``N d sin(theta_M)``)
(:mod:`tmpopt.calibration.trajectory.jump_dynamics`); consecutive nodes are joined by Runge-Kutta
steps of the model with the free parameters as decision variables. Within a phase, every
frame interval is a point of one function whose Jacobian and Hessian are compiled once
per model and mapped over the intervals (:mod:`tmpopt.calibration.trajectory.shooting_points`), so
that the NLP's size and its exact derivatives grow with the frames but their
construction does not. The steps are taken in the transformed time of
the Sundman transformation (``dt = cos(theta_M) dtau``): each interval has its
``tau``-length as a variable, and the physical time it covers is a constraint, so the
steps are short where the bellow bounces off full extension and long elsewhere. Per
trial the bench's nuisances are variables too:

* the release height ``h0`` and the release time ``T_rel``, between the last frame at
  rest ``r`` and the next one (a step of free length from ``T_rel`` to frame ``r + 1``);
* the lift-off time ``T_lo`` between frames ``a`` and ``a + 1`` (a pre-jump step to it,
  where the ground reaction vanishes, and a flight step on);
* the constant offsets of the two markers, ``off1`` and ``off2``.

Frames at rest read ``(off1, h0 + off2)``; before the lift-off the lower mass is on the
ground; in flight the centre of mass is ballistic from the lift-off state, so the heights
are algebra of the nodes. The measured heights and which frames are fitted (weights) are
NLP parameters: a fold of cross-validation reuses the built solver.

The Runge-Kutta substeps are chosen per frame interval (:func:`interval_substeps`): only
the intervals of the bounce off full extension need many, and a fit whose every interval
took the bounce's count spent 52 ms an iteration against 8 ms (measured on a light
jumper's video, 24 of its 200 intervals short at 4 substeps).
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tmpopt.calibration.trajectory.shooting_points import PhaseIntervals
from tmpopt.numerics import ipopt
from tmpopt.numerics.estimation import BOUND_TOLERANCE
from tmpopt.numerics.pointwise import pointwise_nlp

#: Classical Runge-Kutta substeps per frame interval, in transformed time (at 240
#: frames/s about 1 ms each away from full extension, a fraction of that at the bounce).
#: The first try: a fit whose steps are less accurate than the data is rebuilt with more
#: where they fall short (:mod:`tmpopt.calibration.trajectory.step_accuracy`), up to
#: :data:`MAX_SUBSTEPS`.
SUBSTEPS = 4
MAX_SUBSTEPS = 32
#: IPOPT iterations of one solve before it counts as failed.
MAX_ITERATIONS = 500
#: The same for the last start a fit has, when every other start failed: a declared model
#: that misfits a light jumper near full extension took 1000-3000 iterations from the
#: measured heights to its optimum, a misfit of 23 mm (tests/test_calibration_trajectories.py).
PATIENT_ITERATIONS = 3000


@dataclass(frozen=True)
class TrialFrames:
    """The frames of one trial the NLP is built for.

    Attributes
    ----------
    times : numpy.ndarray
        Frame times on the file's clock [s], up to the landing.
    rest : int
        The last frame at rest: the release falls between it and the next one.
    liftoff : int
        The last frame before the lift-off (> ``rest``).
    """

    times: np.ndarray
    rest: int
    liftoff: int

    @property
    def key(self) -> tuple:
        return (tuple(np.round(self.times, 12)), self.rest, self.liftoff)


def interval_substeps(substeps, trials: list[TrialFrames]) -> list[np.ndarray]:
    """Per trial, the Runge-Kutta substeps of each frame interval ``k -> k + 1`` (``n - 1``
    entries; those before the release are never stepped).

    Parameters
    ----------
    substeps : int or tuple of tuple of int
        One count for every interval, or a count per interval of each trial (the
        hashable form a fit's NLP is cached and warm-started by).
    trials : list of TrialFrames
    """
    if isinstance(substeps, int):
        return [np.full(t.times.size - 1, substeps, int) for t in trials]
    plan = [np.asarray(s, int) for s in substeps]
    if len(plan) != len(trials) or any(
        s.shape != (t.times.size - 1,) for s, t in zip(plan, trials, strict=True)
    ):
        raise ValueError("a substep count is needed for every frame interval of every trial")
    return plan


def substep_plan(steps: list[np.ndarray]):
    """The hashable form of per-interval substeps: one int where every interval of every
    trial has the same count (as a fit starts), else a tuple per trial."""
    counts = {int(c) for s in steps for c in s}
    if len(counts) == 1:
        return counts.pop()
    return tuple(tuple(int(c) for c in s) for s in steps)


class ShootingNLP:
    """One built trajectory-fit NLP for a model and the frames of every trial.

    Attributes
    ----------
    solver : casadi.Function
        ``nlpsol`` over ``w``; parameters ``p`` are the data and weights.
    blocks : list of dict
        Per trial, where its variables sit in ``w`` and its data in ``p``.
    n_q : int
        Length of the model parameter vector at the start of ``w``.
    """

    # Long: the multiple-shooting NLP built in one pass over the trials (variables, the
    # continuity and event constraints, the residual), each trial's blocks indexed as
    # they are made; split, every part would need the index bookkeeping of the others.
    def __init__(self, dynamics, trials: list[TrialFrames], noise_m: float, substeps=SUBSTEPS):
        self.dynamics, self.trials = dynamics, trials
        #: Per trial, the substeps of each frame interval; ``substeps`` their hashable form.
        self.steps = interval_substeps(substeps, trials)
        self.substeps = substep_plan(self.steps)
        n_q = self.n_q = len(dynamics.layout)
        #: The unit of the tau-length variables: the frames' median interval [s].
        self.frame = float(np.median(np.concatenate([np.diff(t.times) for t in trials])))
        q = ca.MX.sym("q", n_q)
        m1, m2 = dynamics.masses(q)
        total = m1 + m2
        variables, parameters = [q], []
        defects, reactions, residuals, weights = [], [], [], []
        # The frame intervals within a phase with the same substeps, as point functions
        # (shooting_points); the release and the lift-off interval are steps in the NLP's
        # own graph.
        counts = Counter()
        for trial, steps in zip(trials, self.steps, strict=True):
            r, a, n = trial.rest, trial.liftoff, trial.times.size
            counts.update(("prejump", int(steps[k])) for k in range(r + 1, a))
            counts.update(("flight", int(steps[k])) for k in range(a + 1, n - 1))
        # The pre-jump's first, as when a phase had one count (the Hessian's sums in the
        # same order: a fit at one count is the same to the bit).
        intervals = {
            key: PhaseIntervals(dynamics, key[0], count, key[1])
            for key, count in sorted(counts.items(), key=lambda kv: (kv[0][0] != "prejump", kv))
        }
        self.blocks = []
        offset, p_offset = n_q, 0
        for trial, steps in zip(trials, self.steps, strict=True):
            t, r, a = trial.times, trial.rest, trial.liftoff
            n = t.size
            h0, off1, off2, T_rel, T_lo = (
                ca.MX.sym(name) for name in ("h0", "o1", "o2", "tr", "tl")
            )
            X = ca.MX.sym("X", 2, n - r - 1)  # (theta_M, v) at frames r + 1 .. n - 1
            # tau-lengths: the release step, the frame intervals r+1..n-2, and the two
            # parts of the lift-off interval; the variables are in frame intervals (of
            # order 1 to 20), clear of IPOPT's absolute push of 0.01 off a zero bound.
            lengths_var = ca.MX.sym("L", n - r + 1)
            L = lengths_var * self.frame
            nodes_at, lengths_at = offset + 5, offset + 5 + 2 * (n - r - 1)

            def node(k, X=X, r=r):
                return X[:, k - r - 1]

            def mapped(phase, ks, nodes_at=nodes_at, lengths_at=lengths_at, X=X, r=r, t=t,
                       steps=steps):  # fmt: skip
                """The defects of the frame intervals ``k -> k + 1`` for ``k`` in ``ks``, in
                their order (a run of equal substeps at a time)."""
                parts = []
                for count, run in itertools.groupby(ks, key=lambda k: int(steps[k])):
                    run = list(run)
                    parts += intervals[phase, count].defects(
                        [nodes_at + 2 * (k - r - 1) for k in run],
                        [lengths_at + k - r for k in run],
                        X[:, [k - r for k in run]],
                        [t[k + 1] - t[k] for k in run],
                    )
                return parts

            def step(phase, k, steps=steps):
                """The Runge-Kutta steps of frame interval ``k`` in ``phase``."""
                return dynamics.step_tau(phase, int(steps[k]))

            y1_data, y2_data, w = ca.MX.sym("y1", n), ca.MX.sym("y2", n), ca.MX.sym("w", n)

            def joined(step, start, end, span, tau):
                z = step(ca.vertcat(start, 0), q, tau)
                return ca.vertcat(z[:2] - end, z[2] - span)

            theta0 = ca.asin(h0 / dynamics.full_height)
            release = step("prejump", r)
            parts = [joined(release, ca.vertcat(theta0, 0), node(r + 1), t[r + 1] - T_rel, L[0])]
            parts += mapped("prejump", range(r + 1, a))
            z_lo = step("prejump", a)(ca.vertcat(node(a), 0), q, L[-2])
            x_lo = z_lo[:2]
            parts.append(z_lo[2] - (T_lo - t[a]))
            parts.append(joined(step("flight", a), x_lo, node(a + 1), t[a + 1] - T_lo, L[-1]))
            parts += mapped("flight", range(a + 1, n - 1))
            defects.append(ca.vertcat(*[ca.vec(p) for p in parts], dynamics.reaction_c(x_lo, q)))
            reactions.append(
                ca.vertcat(*[dynamics.reaction_c(node(k), q) for k in range(r + 1, a + 1)])
            )
            # Model heights at every frame; the lift-off state's height and rate.
            h_nodes = dynamics.full_height * ca.sin(X[0, :].T)
            x_lo = ca.vertcat(dynamics.full_height * ca.sin(x_lo[0]), x_lo[1])
            tau = ca.DM(t[a + 1 :]) - T_lo
            y_com = (m2 * x_lo[0] + m2 * x_lo[1] * tau) / total - 0.5 * dynamics.g * tau**2
            h_flight = h_nodes[a - r :]
            y1_model = ca.vertcat(ca.repmat(off1, a + 1, 1), y_com - m2 * h_flight / total + off1)
            y2_model = ca.vertcat(
                ca.repmat(h0 + off2, r + 1, 1),
                h_nodes[: a - r] + off2,
                y_com + m1 * h_flight / total + off2,
            )
            residuals.append(ca.vertcat(y1_data - y1_model, y2_data - y2_model))
            weights.append(ca.vertcat(w, w))
            variables += [h0, off1, off2, T_rel, T_lo, ca.vec(X), lengths_var]
            parameters += [w, y1_data, y2_data]
            self.blocks.append(
                {
                    "h0": offset,
                    "off1": offset + 1,
                    "off2": offset + 2,
                    "release": offset + 3,
                    "liftoff": offset + 4,
                    "nodes": slice(nodes_at, lengths_at),
                    "lengths": slice(lengths_at, lengths_at + n - r + 1),
                    "weight": slice(p_offset, p_offset + n),
                    "y1": slice(p_offset + n, p_offset + 2 * n),
                    "y2": slice(p_offset + 2 * n, p_offset + 3 * n),
                }
            )
            offset = lengths_at + n - r + 1
            p_offset += 3 * n
        w_all, p_all = ca.vertcat(*variables), ca.vertcat(*parameters)
        residual, weight = ca.vertcat(*residuals), ca.vertcat(*weights)
        equalities, inequalities = ca.vertcat(*defects), ca.vertcat(*reactions)
        self.n_equalities, self.n_inequalities = equalities.numel(), inequalities.numel()
        self.n_w, self.n_p = w_all.numel(), p_all.numel()
        # In noise units the objective is of order the number of fitted values.
        objective = 0.5 * ca.dot(weight, residual**2) / noise_m**2
        points = [i.point_function(self.frame) for i in intervals.values() if i.count]
        self.pointwise = pointwise_nlp(
            w_all, p_all, objective, ca.vertcat(equalities, inequalities), points,
            f"trajectory_fit_{max(int(s.max()) for s in self.steps)}",
        )  # fmt: skip
        self.options = ipopt.options(
            tol=1e-9,
            max_iter=MAX_ITERATIONS,
            mu_strategy="adaptive",
            # Near the bounce at full extension the dynamics are so sensitive that a full
            # Newton step from a consistent start can put the nodes metres off; IPOPT's
            # default filter (10^4 x the start's infeasibility) accepts it and never
            # recovers. Capping the infeasibility at max(1, start) keeps the iterates
            # near the dynamics (measured: converges where the default fails).
            theta_max_fact=1.0,
        )
        # The parameters are data: their multipliers are never wanted.
        self.options["calc_lam_p"] = False
        # With a guard: a start after an event move can stall at IPOPT's regularisation
        # ceiling for hundreds of iterations (tmpopt.numerics.ipopt.DivergenceGuard).
        self.solver = ipopt.nlpsol(
            "trajectory_fit", self.pointwise.oracle, {**self.options, **self.pointwise.derivatives}
        )
        self._warm = self._patient = None
        self.residual_fn = ca.Function(
            "residual", [w_all, p_all], [residual, ca.jacobian(residual, w_all)]
        )
        self.constraint_jacobian = self.pointwise.derivatives["jac_g"]

    @property
    def problem(self) -> dict:
        """``{"x", "p", "f", "g"}`` as MX with the frame intervals' steps written in (for
        a solver that derives its own derivatives, as a check of the assembled ones)."""
        return self.pointwise.problem

    @property
    def warm_solver(self) -> ca.Function:
        """The same NLP with IPOPT's warm start, for a fold of cross-validation that starts
        from the full fit's primal-dual solution (built on first use)."""
        if self._warm is None:
            options = dict(self.options)
            options["ipopt"] = {**options["ipopt"], **ipopt.WARM_START}
            # The cold solver's assembled derivative functions, not a second derivation.
            options.update(self.pointwise.derivatives)
            self._warm = ipopt.nlpsol("trajectory_fit_warm", self.pointwise.oracle, options)
        return self._warm

    @property
    def patient_solver(self) -> ca.Function:
        """The same NLP allowed :data:`PATIENT_ITERATIONS`, for a fit's last start (built on
        first use)."""
        if self._patient is None:
            options = {**self.options, **self.pointwise.derivatives}
            options["ipopt"] = {**options["ipopt"], "max_iter": PATIENT_ITERATIONS}
            self._patient = ipopt.nlpsol("trajectory_fit_patient", self.pointwise.oracle, options)
        return self._patient

    def bounds(self, layout_lower, layout_upper, held_out: list[bool], heights: list):
        """Variable and constraint bounds.

        Parameters
        ----------
        layout_lower, layout_upper : arrays
            Bounds of the model parameters.
        held_out : list of bool
            Per trial, whether none of its frames is fitted: its release height and
            offsets are then those measured at rest (``heights``: (h0, off1, off2)),
            and it is predicted.
        heights : list of tuple
        """
        lbx, ubx = np.full(self.n_w, -np.inf), np.full(self.n_w, np.inf)
        lbx[: self.n_q], ubx[: self.n_q] = layout_lower, layout_upper
        for block, trial, out, guess in zip(
            self.blocks, self.trials, held_out, heights, strict=True
        ):
            t, r, a = trial.times, trial.rest, trial.liftoff
            lbx[block["release"]], ubx[block["release"]] = t[r], t[r + 1]
            lbx[block["liftoff"]], ubx[block["liftoff"]] = t[a], t[a + 1]
            lbx[block["h0"]] = 0.0
            ubx[block["h0"]] = self.dynamics.full_height * (1 - 1e-9)
            lbx[block["lengths"]] = 0.0
            nodes = np.arange(block["nodes"].start, block["nodes"].stop)
            lbx[nodes[0::2]], ubx[nodes[0::2]] = 1e-3, 0.5 * np.pi
            if out:
                for name, value in zip(("h0", "off1", "off2"), guess, strict=True):
                    lbx[block[name]] = ubx[block[name]] = value
        lbg = np.zeros(self.n_equalities + self.n_inequalities)
        ubg = np.concatenate([np.zeros(self.n_equalities), np.full(self.n_inequalities, np.inf)])
        return lbx, ubx, lbg, ubg

    def data(self, frames: list[dict]) -> np.ndarray:
        """The parameter vector: per trial the weights and measured heights."""
        p = np.zeros(self.n_p)
        for block, f in zip(self.blocks, frames, strict=True):
            p[block["weight"]], p[block["y1"]], p[block["y2"]] = f["weight"], f["y1"], f["y2"]
        return p

    def moved_events(self, w: np.ndarray) -> list[TrialFrames] | None:
        """The trials with the release or lift-off moved one frame where the optimum put
        it on the edge of its interval; None when every event is inside its interval.

        On the edge means what the report calls on a bound
        (:data:`tmpopt.numerics.estimation.BOUND_TOLERANCE` of the frame interval): IPOPT
        stops short of an active bound by about its tolerance (measured: a release 6e-11 s
        inside the end of its 1/240 s interval, 1.4e-8 of it, which a test at 1e-9 kept,
        and the fit ended 0.63 mm rms from the truth's 0.51 mm, reported on its bound)."""
        moved, changed = [], False
        for block, trial in zip(self.blocks, self.trials, strict=True):
            t, r, a = trial.times, trial.rest, trial.liftoff
            T_rel, T_lo = w[block["release"]], w[block["liftoff"]]
            edge = BOUND_TOLERANCE * float(np.min(np.diff(t)))
            new_r = r - 1 if (r > 0 and T_rel <= t[r] + edge) else r
            if T_rel >= t[r + 1] - edge and r + 2 < a:
                new_r = r + 1
            new_a = a
            if T_lo <= t[a] + edge and a - 1 > new_r:
                new_a = a - 1
            elif T_lo >= t[a + 1] - edge and a + 2 < t.size:
                new_a = a + 1
            changed |= (new_r, new_a) != (r, a)
            moved.append(TrialFrames(t, new_r, new_a))
        return moved if changed else None


def noise_floor(values: np.ndarray) -> float:
    """A robust estimate of white measurement noise in a smooth signal [its unit]: the
    median absolute second difference, which a smooth motion barely changes, scaled to
    the noise's standard deviation (a second difference of white noise has sd sqrt(6))."""
    second = np.diff(np.asarray(values, float), 2)
    if second.size == 0:
        return math.nan
    return float(np.median(np.abs(second)) / 0.6745 / math.sqrt(6.0))
