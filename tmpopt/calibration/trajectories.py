"""Calibration against jump trajectories: multiple shooting over the measured frames.

The jump of Section 2.2 (Eq. 2.10-2.12, 3.3-3.5) is fitted to tracked heights y1, y2
as one CasADi NLP solved by IPOPT, not by a loop over the simulator. Every measured
frame is a shooting node holding the state ``(y1, v1, y2, v2)``; consecutive nodes are
joined by ``SUBSTEPS`` classical Runge-Kutta steps of the model with the free
parameters (crease-stiffness scales and the candidate effects' parameters) as
decision variables, and the objective is the squared distance between the nodes'
heights and the measured ones.

The lift-off falls between two frames. For each trial the last frame before it is
fixed (from a first integration with the starting parameters); the lift-off time
``T_lo`` is a variable bounded between those two frames, with a Runge-Kutta step of
free length from the last pre-jump frame to ``T_lo`` (where the ground reaction must
vanish) and another from ``T_lo`` to the first flight frame. If the optimum puts
``T_lo`` on either bound, the frame is moved and the fit repeated.

The release height of each trial (y2 - y1 at t = 0) is a fitted parameter as well:
the first frame is as noisy as any other. Frames after the landing (the lower mass
back on the ground) are outside the model and are not fitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.signal import savgol_filter

from tmpopt.calibration.data import Measurements
from tmpopt.calibration.effects import SCALES, check_applicable, parameter_layout
from tmpopt.errors import DataError, SolveError
from tmpopt.model import forcelaw
from tmpopt.model import geometry as geo
from tmpopt.model.problem import Problem
from tmpopt.numerics.estimation import ModelFit, as_scipy_sparse, implicit_covariance, intervals

#: Classical Runge-Kutta steps per part of a frame interval. At 240 frames/s a step is
#: about 1 ms, short enough for the bounce near full extension; the discretisation error
#: against the DOP853 simulator is measured in tests/test_trajectory_fit.py.
SUBSTEPS = 4
#: Speed [m/s] over which the sign of the extension rate is smoothed (tanh) for the
#: direction-dependent effects, so that the dynamics stay differentiable.
SIGN_SMOOTHING_M_S = 0.05
#: How often the lift-off frame may be moved before the fit gives up.
MAX_LIFTOFF_MOVES = 12
#: IPOPT iterations of one fit before it counts as not converged.
MAX_ITERATIONS = 600
#: A guard against a hang only, far above any fit (they take seconds): an iteration limit
#: decides convergence, never the clock.
WALL_TIME_SAFETY_NET_S = 600.0


def landing_mask(data: Measurements) -> np.ndarray:
    """Rows of a trajectory up to the landing: once the lower mass has risen above 2 mm
    and comes back below 1 mm, the jump is over and later frames are not fitted."""
    keep = np.ones(len(data.frame), bool)
    for _, part in data.frame.groupby("trial", sort=False):
        rows = data.frame.index.get_indexer(part.index)
        y1 = part.y1_m.to_numpy()
        risen = np.flatnonzero(y1 > 2e-3)
        if risen.size:
            back = np.flatnonzero((y1 < 1e-3) & (np.arange(y1.size) > risen[0]))
            if back.size:
                keep[rows[back[0] + 1 :]] = False
    return keep


class _JumpModel:
    """The jump dynamics with some effects, as CasADi functions of the state and of the
    parameter vector q (the crease-stiffness scales, then the effects' parameters)."""

    def __init__(self, problem: Problem, effects):
        geometry, crease = problem.geometry(), problem.crease_model()
        jumper = problem.jumper
        self.effects = tuple(effects)
        layout = parameter_layout(problem, self.effects)
        self.names, self.units, self.neutral = layout.names, layout.units, layout.neutral
        self._bounds = layout.bounds
        q = ca.SX.sym("q", len(self.names))
        theta_M0, theta_1, theta_2 = crease.theta_M0, crease.theta_1, crease.theta_2
        share = jumper.sheet.mass_share
        offset, slices = len(SCALES), []
        for effect in self.effects:
            values = q[offset : offset + len(effect.parameters)]
            slices.append(values)
            offset += len(effect.parameters)
            angles = effect.crease_parameters(values, theta_M0, theta_1, theta_2)
            theta_M0, theta_1, theta_2 = angles
            share = effect.mass_share(values, share)
        scaled = forcelaw.Crease(
            kM_hat=crease.kM_hat * q[0],
            kS_hat=crease.kS_hat * q[1],
            theta_M0=theta_M0,
            theta_1=theta_1,
            theta_2=theta_2,
            main_fold_factor=crease.main_fold_factor,
            stiffening=crease.stiffening,
        )
        m1, m2 = geo.end_masses(
            geometry,
            jumper.attached_mass_kg,
            jumper.sheet.thickness_m,
            jumper.sheet.density_kg_m3,
            share,
        )
        g, C = jumper.g, jumper.damping_Ns_m
        law = forcelaw.ForceLaw(geometry, scaled)
        self.full_height = float(geometry.N * geometry.d)

        x = ca.SX.sym("x", 4)
        y1, v1, y2, v2 = x[0], x[1], x[2], x[3]
        # fmin/fmax keep the fold state inside (0, 1) while IPOPT explores.
        s = ca.fmin(ca.fmax((y2 - y1) / self.full_height, 1e-3), 1 - 1e-6)
        elastic = law.force(s)
        v_rel = v2 - v1
        direction = ca.tanh(v_rel / SIGN_SMOOTHING_M_S)
        force = elastic - C * v_rel
        for effect, values in zip(self.effects, slices, strict=True):
            force = force + effect.force_term(values, elastic, v_rel, direction)
        pre = ca.vertcat(0, 0, v2, (force - m2 * g) / m2)
        flight = ca.vertcat(v1, (-force - m1 * g) / m1, v2, (force - m2 * g) / m2)
        h = ca.SX.sym("h")
        self.rhs_prejump = ca.Function("rhs_prejump", [x, q], [pre])
        self.rhs_flight = ca.Function("rhs_flight", [x, q], [flight])
        self.step_prejump = _rk4("step_prejump", x, q, h, pre)
        self.step_flight = _rk4("step_flight", x, q, h, flight)
        self.reaction = ca.Function("reaction", [x, q], [m1 * g + force])

    def bounds(self) -> np.ndarray:
        """Bounds of q: a scale is held at 1 unless ``calibrate: free:`` lists it."""
        return self._bounds

    def simulate(self, times: np.ndarray, h0: float, q: np.ndarray):
        """The model's own jump on the frames, from rest at bellow height ``h0``.

        The same Runge-Kutta steps as the NLP, with the lift-off located by bisection
        on the ground reaction; a consistent starting point for the fit.

        Returns
        -------
        nodes : (n, 4) array
            ``y1, v1, y2, v2`` at the frames.
        liftoff_frame : int
            The last frame before the lift-off.
        liftoff_time : float
        """
        nodes = np.zeros((times.size, 4))
        nodes[0] = [0.0, 0.0, h0, 0.0]

        def pre(x, h):
            return np.asarray(self.step_prejump(x, q, h)).ravel()

        a = None
        for k in range(times.size - 1):
            x_next = pre(nodes[k], times[k + 1] - times[k])
            if float(self.reaction(x_next, q)) <= 0 or not np.all(np.isfinite(x_next)):
                a = k
                break
            nodes[k + 1] = x_next
        if a is None:
            raise DataError(
                "the model with the starting parameters does not lift off within the measured "
                f"{times[-1]:.3g} s; is t = 0 the release?"
            )
        low, high = 0.0, times[a + 1] - times[a]
        for _ in range(60):
            middle = 0.5 * (low + high)
            pushing = float(self.reaction(pre(nodes[a], middle), q)) > 0
            low, high = (middle, high) if pushing else (low, middle)
        t_lo = times[a] + low

        def flight(x, h):
            return np.asarray(self.step_flight(x, q, h)).ravel()

        nodes[a + 1] = flight(pre(nodes[a], low), times[a + 1] - t_lo)
        for k in range(a + 1, times.size - 1):
            nodes[k + 1] = flight(nodes[k], times[k + 1] - times[k])
        return nodes, a, t_lo


def _rk4(name, x, q, h, rhs) -> ca.Function:
    """``SUBSTEPS`` classical Runge-Kutta steps over a total time h."""
    f = ca.Function(f"{name}_rhs", [x, q], [rhs])
    dt = h / SUBSTEPS
    state = x
    for _ in range(SUBSTEPS):
        k1 = f(state, q)
        k2 = f(state + dt / 2 * k1, q)
        k3 = f(state + dt / 2 * k2, q)
        k4 = f(state + dt * k3, q)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(name, [x, q, h], [state])


class _ShootingNLP:
    """One built multiple-shooting NLP: a model, the frames of each trial and the frame
    after which each trial lifts off.

    The nodes are the states at the frames. Before the lift-off frame ``a`` only y2 and
    v2 move (y1 = v1 = 0 are fixed by bounds, and repeating them as constraints would
    make the equalities linearly dependent); the interval from frame ``a`` holds the
    lift-off at ``T_lo``, integrated as a pre-jump step to ``T_lo`` (where the ground
    reaction vanishes) and a flight step on; after it, flight. Each step is
    :data:`SUBSTEPS` Runge-Kutta steps. The fitted frames (weights) and the data are
    parameters, so every fold of cross-validation reuses the build.
    """

    def __init__(self, model: _JumpModel, times: list[np.ndarray], liftoff: tuple[int, ...]):
        self.model, self.times, self.liftoff = model, times, liftoff
        nq = len(model.names)
        q = ca.SX.sym("q", nq)
        variables, parameters = [q], []
        g_parts, residual_parts, weight_parts = [], [], []
        self.blocks = []
        offset, p_offset, g_offset = nq, 0, 0
        for t, a in zip(times, liftoff, strict=True):
            n = t.size
            X = ca.SX.sym("X", 4, n)
            T_lo = ca.SX.sym("T_lo")
            weight = ca.SX.sym("weight", n)  # 1: frame fitted
            measured = ca.SX.sym("y", 2 * n)  # y1 at every frame, then y2
            parts = []
            for k in range(a):
                step = model.step_prejump(X[:, k], q, t[k + 1] - t[k])
                parts.append(X[2:, k + 1] - step[2:])
            x_lo = model.step_prejump(X[:, a], q, T_lo - t[a])
            parts.append(X[:, a + 1] - model.step_flight(x_lo, q, t[a + 1] - T_lo))
            for k in range(a + 1, n - 1):
                parts.append(X[:, k + 1] - model.step_flight(X[:, k], q, t[k + 1] - t[k]))
            reaction = ca.vertcat(*[model.reaction(X[:, k], q) for k in range(1, a + 1)])
            equalities = ca.vertcat(*parts, model.reaction(x_lo, q))
            g_parts += [equalities, reaction]
            residual_parts.append(measured - ca.vertcat(X[0, :].T, X[2, :].T))
            weight_parts.append(ca.vertcat(weight, weight))
            variables += [ca.vec(X), T_lo]
            parameters += [weight, measured]
            self.blocks.append(
                {
                    "states": slice(offset, offset + 4 * n),
                    "liftoff": offset + 4 * n,
                    "weight": slice(p_offset, p_offset + n),
                    "measured": slice(p_offset + n, p_offset + 3 * n),
                    "reaction": slice(
                        g_offset + equalities.numel(), g_offset + equalities.numel() + a
                    ),
                }
            )
            offset += 4 * n + 1
            p_offset += 3 * n
            g_offset += equalities.numel() + a
        w, p = ca.vertcat(*variables), ca.vertcat(*parameters)
        g, r = ca.vertcat(*g_parts), ca.vertcat(*residual_parts)
        weights = ca.vertcat(*weight_parts)
        self.n_w, self.n_p, self.n_g = w.numel(), p.numel(), g.numel()
        self.solver = ca.nlpsol(
            "trajectory_fit",
            "ipopt",
            {"x": w, "p": p, "f": 0.5 * ca.sumsqr(ca.sqrt(weights) * r), "g": g},
            {
                "print_time": False,
                "ipopt": {
                    "print_level": 0,
                    "sb": "yes",
                    "tol": 1e-12,
                    "acceptable_tol": 1e-9,
                    # An iteration limit, not a clock, decides when a fit has failed, so the
                    # answer does not depend on the machine's speed: the slowest converged fit
                    # of the test cases took 591 iterations; the ones that do not converge
                    # (fold limits from a far start) wander for thousands.
                    "max_iter": MAX_ITERATIONS,
                    "max_wall_time": WALL_TIME_SAFETY_NET_S,
                    # Near the bounce at full extension the dynamics are so sensitive that
                    # a full Newton step from a consistent start can put the nodes metres
                    # off; the default filter (10^4 x the start's infeasibility) accepts
                    # it and never recovers. Capping the infeasibility at max(1, start)
                    # keeps the iterates near the dynamics (measured: converges where the
                    # default fails).
                    "theta_max_fact": 1.0,
                    # A quasi-Newton Hessian: the exact one of the nested Runge-Kutta steps
                    # takes 3-4 s to build and gives the same optima (measured on the
                    # synthetic trajectories), so it is not worth building.
                    "hessian_approximation": "limited-memory",
                },
            },
        )
        # The residual is linear in the nodes, so its Jacobian is cheap to build; the
        # constraints' Jacobian is the one IPOPT already has.
        self.residual_fn = ca.Function("residual", [w, p], [r, ca.jacobian(r, w)])
        self.constraint_jacobian = self.solver.get_function("nlp_jac_g")

    def node_index(self, block: dict, frame: int, component: int) -> int:
        """Position in the variable vector of a state component at a frame."""
        return block["states"].start + 4 * frame + component

    def initial(self, frame, trials, q0, from_data: bool = True) -> np.ndarray:
        """A starting point for the nodes.

        ``from_data``: the measured heights, with velocities from a Savitzky-Golay
        derivative; this keeps the iterates near the data, the usual strength of multiple
        shooting, and avoids the wrong basins a misfitting model falls into from its own
        trajectory. Otherwise the model's own jump with parameters ``q0`` from each
        trial's measured release height: consistent with the dynamics, the fallback when
        the first start fails.
        """
        w = np.zeros(self.n_w)
        w[: len(self.model.names)] = q0
        for block, index, a, t in zip(self.blocks, trials, self.liftoff, self.times, strict=True):
            h0 = frame.y2_m.to_numpy()[index[0]] - frame.y1_m.to_numpy()[index[0]]
            nodes, a_sim, t_lo = self.model.simulate(t, h0, q0)
            if from_data:
                nodes = _initial_nodes(frame, index, a)
            w[block["states"]] = nodes.ravel()
            w[block["liftoff"]] = t_lo if a_sim == a else 0.5 * (t[a] + t[a + 1])
        return w

    def inputs(self, frames: list[dict], held_out: list[bool]):
        """Parameter vector and bounds for the data, the fitted frames and held-out trials."""
        p = np.zeros(self.n_p)
        lbx = np.full(self.n_w, -np.inf)
        ubx = np.full(self.n_w, np.inf)
        bounds = self.model.bounds()
        lbx[: len(self.model.names)], ubx[: len(self.model.names)] = bounds[:, 0], bounds[:, 1]
        lbg, ubg = np.zeros(self.n_g), np.zeros(self.n_g)
        layout = zip(self.blocks, self.times, frames, self.liftoff, held_out, strict=True)
        for block, t, data, a, out in layout:
            p[block["weight"]] = data["weight"]
            p[block["measured"]] = np.concatenate([data["y1"], data["y2"]])
            start = block["states"].start
            # Up to the lift-off frame the lower mass rests on the ground; the first frame
            # starts at rest; a held-out trial starts at its measured height.
            pre = np.concatenate([start + 4 * np.arange(a + 1), start + 4 * np.arange(a + 1) + 1])
            lbx[pre] = ubx[pre] = 0.0
            lbx[start + 3] = ubx[start + 3] = 0.0
            if out:
                lbx[start + 2] = ubx[start + 2] = data["y2"][0] - data["y1"][0]
            lbx[block["liftoff"]], ubx[block["liftoff"]] = t[a], t[a + 1]
            # The ground pushes (reaction >= 0) at every frame up to the lift-off.
            lbg[block["reaction"]], ubg[block["reaction"]] = 0.0, np.inf
        return p, lbx, ubx, lbg, ubg


def fit_trajectories(
    problem: Problem,
    data: Measurements,
    effects=(),
    fit_rows=None,
    covariance: bool = True,
    start: dict | None = None,
) -> ModelFit:
    """Least-squares fit of the jump model to tracked trajectories by multiple shooting.

    Parameters
    ----------
    problem : Problem
        The declared model (design, crease, masses, damping).
    data : Measurements
        Jump trajectories.
    effects : sequence of tmpopt.effects.Effect
    fit_rows : boolean array, optional
        The frames fitted (default: every frame up to the landing). A trial none of whose
        frames is fitted is predicted from its measured release height.
    covariance : bool
        Compute confidence intervals (skipped in cross-validation, where only the
        prediction matters).
    start : dict, optional
        Parameter values of a smaller model fitted before (name -> value), tried first.

    Returns
    -------
    ModelFit
        ``residual`` and ``model`` hold y1 at every frame, then y2 at every frame [m]
        (NaN after the landing).

    Raises
    ------
    DataError, SolveError
    """
    effects = check_applicable(data, "jump_trajectories", "a trajectory fit", effects)
    frame = data.frame
    in_jump = landing_mask(data)
    rows = in_jump.copy() if fit_rows is None else (np.asarray(fit_rows, bool) & in_jump)
    trials = []
    for _, part in frame.groupby("trial", sort=True):
        index = frame.index.get_indexer(part.index)
        index = index[in_jump[index]]
        if index.size < 3:
            raise DataError(f"{data.path}: a trial has fewer than 3 frames before its landing")
        trials.append(index)
    model = _model(problem, effects)
    h_measured = (frame.y2_m - frame.y1_m).to_numpy()
    if h_measured.max() >= model.full_height:
        raise DataError(
            f"{data.path}: the measured bellow height reaches {h_measured.max() * 1e3:.1f} mm, "
            f"beyond full extension of the problem's design ({model.full_height * 1e3:.1f} mm)"
        )
    times = frame.time_s.to_numpy()
    frames = [
        {
            "y1": frame.y1_m.to_numpy()[i],
            "y2": frame.y2_m.to_numpy()[i],
            "weight": rows[i].astype(float),
        }
        for i in trials
    ]
    held_out = [not rows[i].any() for i in trials]
    trial_times = [times[i] for i in trials]
    liftoff = [
        model.simulate(t, h_measured[i[0]], model.neutral)[1]
        for t, i in zip(trial_times, trials, strict=True)
    ]
    # Starts, in order: the data's nodes with the parameters of a smaller model already
    # fitted (``start``: a nested fit's optimum, so the result is at least as good), the
    # data's nodes with the neutral parameters, the model's own jump.
    q_neutral = model.neutral
    starts = []
    if start:
        q_start = np.array([start.get(n, v) for n, v in zip(model.names, q_neutral, strict=True)])
        bounds = model.bounds()
        starts.append(
            ("the smaller model's optimum", np.clip(q_start, bounds[:, 0], bounds[:, 1]), True)
        )
    starts += [("the data", q_neutral, True), ("the model's own jump", q_neutral, False)]
    failures, best = [], None
    for label, q0, from_data in starts:
        try:
            fit = _solve(
                model, frame, trials, trial_times, frames, held_out, liftoff, q0, from_data
            )
        except SolveError as exc:
            failures.append(f"from {label}: {exc}")
            continue
        rss = _rss(fit, rows, trials)
        if best is None or rss < best[0]:
            best = (rss, fit)
        if from_data and label == "the data":
            # Both data starts tried (the nested optimum can sit in a poor basin that the
            # neutral start avoids, and the other way round); the model's own jump is
            # only the fallback when neither converged.
            break
    if best is None:
        label = ", ".join(e.name for e in effects) or "baseline"
        raise SolveError(f"the trajectory fit ({label}) did not converge: " + "; ".join(failures))
    return _result(best[1], frame, trials, rows, covariance)


def _rss(fit: _Solved, rows, trials) -> float:
    r = np.asarray(fit.nlp.residual_fn(fit.w, fit.p)[0]).ravel()
    fitted = np.concatenate([rows[i] for i in trials for _ in range(2)])
    return float(r[fitted] @ r[fitted])


def _solve(model, frame, trials, trial_times, frames, held_out, liftoff, q0, from_data):
    """Solve from one start, moving the lift-off frames until they are right."""
    liftoff = list(liftoff)
    nlp = _shooting_nlp(model, trial_times, tuple(liftoff))
    w = nlp.initial(frame, trials, q0, from_data)
    for _ in range(MAX_LIFTOFF_MOVES):
        p, lbx, ubx, lbg, ubg = nlp.inputs(frames, held_out)
        solution = nlp.solver(x0=np.clip(w, lbx, ubx), p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        status = nlp.solver.stats()["return_status"]
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            raise SolveError(status)
        w = np.asarray(solution["x"]).ravel()
        moved = list(liftoff)
        for j, (block, t, a) in enumerate(zip(nlp.blocks, trial_times, liftoff, strict=True)):
            t_lo = w[block["liftoff"]]
            if a > 0 and t_lo <= t[a] + 1e-9:
                moved[j] = a - 1
            elif a + 2 < t.size and t_lo >= t[a + 1] - 1e-9:
                moved[j] = a + 1
        if moved == liftoff:
            return _Solved(nlp, w, p, lbx, ubx, lbg, ubg, model.effects, status)
        # Rebuild for the new lift-off frames, starting from this solution.
        liftoff = moved
        previous = nlp
        nlp = _shooting_nlp(model, trial_times, tuple(liftoff))
        w = _transfer(previous, nlp, w)
    raise SolveError("the lift-off could not be placed between two frames")


def _transfer(old: _ShootingNLP, new: _ShootingNLP, w: np.ndarray) -> np.ndarray:
    """A solution of one lift-off placement as the start of another (same layout)."""
    out = np.zeros(new.n_w)
    nq = len(new.model.names)
    out[:nq] = w[:nq]
    for a, b in zip(old.blocks, new.blocks, strict=True):
        out[b["states"]] = w[a["states"]]
    for b, t, frame_ in zip(new.blocks, new.times, new.liftoff, strict=True):
        out[b["liftoff"]] = 0.5 * (t[frame_] + t[frame_ + 1])
    # The pre-jump frames of the new placement have the lower mass at rest.
    for b, frame_ in zip(new.blocks, new.liftoff, strict=True):
        start = b["states"].start
        for k in range(frame_ + 1):
            out[start + 4 * k : start + 4 * k + 2] = 0.0
    return out


@dataclass(frozen=True)
class _Solved:
    """An IPOPT solution with the inputs that produced it."""

    nlp: _ShootingNLP
    w: np.ndarray
    p: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    effects: tuple
    status: str


# Built models and NLPs, reused within a process: cross-validation and repeated fits of
# one data set build each once.
_MODELS: dict = {}
_NLPS: dict = {}


def _model(problem: Problem, effects) -> _JumpModel:
    key = (problem.model_dump_json(), tuple(e.name for e in effects))
    if key not in _MODELS:
        if len(_MODELS) >= 32:
            _MODELS.clear()
            _NLPS.clear()
        _MODELS[key] = _JumpModel(problem, effects)
    return _MODELS[key]


def _shooting_nlp(model: _JumpModel, times: list[np.ndarray], liftoff: tuple) -> _ShootingNLP:
    key = (id(model), tuple(tuple(np.round(t, 12)) for t in times), liftoff)
    if key not in _NLPS:
        if len(_NLPS) >= 32:
            _NLPS.clear()
        _NLPS[key] = _ShootingNLP(model, times, liftoff)
    return _NLPS[key]


def _initial_nodes(frame, index, liftoff) -> np.ndarray:
    """Starting node states from the data: heights as measured, velocities from a
    Savitzky-Golay derivative (a cubic over 9 frames, fewer in a short trial), which
    differentiates video noise far less than a difference quotient."""
    t = frame.time_s.to_numpy()[index]
    y1 = frame.y1_m.to_numpy()[index].copy()
    y2 = frame.y2_m.to_numpy()[index]
    y1[: liftoff + 1] = 0.0
    dt = float(np.median(np.diff(t)))
    window = min(9, t.size if t.size % 2 else t.size - 1)
    order = min(3, window - 1)
    v1 = savgol_filter(y1, window, order, deriv=1, delta=dt)
    v2 = savgol_filter(y2, window, order, deriv=1, delta=dt)
    v1[: liftoff + 1] = 0.0
    v2[0] = 0.0
    return np.column_stack([y1, v1, y2, v2])


def _result(fit: _Solved, frame, trials, rows, covariance: bool) -> ModelFit:
    nlp, w, model = fit.nlp, fit.w, fit.nlp.model
    r_fit, J = (np.asarray(v) for v in nlp.residual_fn(w, fit.p))
    r_fit = r_fit.ravel()
    fitted = np.concatenate([rows[i] for i in trials for _ in range(2)])
    n_rows = len(frame)
    residual = np.full(2 * n_rows, np.nan)
    measured = np.concatenate([frame.y1_m.to_numpy(), frame.y2_m.to_numpy()])
    position = 0
    for index in trials:
        for column in range(2):
            residual[column * n_rows + index] = r_fit[position : position + index.size]
            position += index.size
    # Reported parameters: the free scales and effect parameters, and each fitted trial's
    # release height.
    bounds = model.bounds()
    q_free = [i for i in range(len(model.names)) if bounds[i, 0] < bounds[i, 1]]
    heights = [
        (f"release_height_trial_{j}", nlp.node_index(block, 0, 2))
        for j, (block, index) in enumerate(zip(nlp.blocks, trials, strict=True))
        if rows[index].any()
    ]
    chosen = q_free + [column for _, column in heights]
    names = tuple(model.names[i] for i in q_free) + tuple(n for n, _ in heights)
    units = tuple(model.units[i] for i in q_free) + ("m",) * len(heights)
    rss = float(r_fit[fitted] @ r_fit[fitted])
    n = int(fitted.sum())
    k = len(chosen)
    if covariance:
        g, A = nlp.constraint_jacobian(w, fit.p)
        g = np.asarray(g).ravel()
        active = np.flatnonzero((np.abs(g - fit.lbg) < 1e-7) | (np.abs(g - fit.ubg) < 1e-7))
        free = np.flatnonzero(fit.lbx < fit.ubx)
        dependent = np.setdiff1d(free, chosen)
        cov = implicit_covariance(
            as_scipy_sparse(J)[np.flatnonzero(fitted)],
            as_scipy_sparse(A)[active],
            chosen,
            dependent,
            rss,
            n,
        )
        ci95, correlation = intervals(cov, n - k)
    else:
        ci95, correlation = np.full(k, math.nan), np.full((k, k), math.nan)
    return ModelFit(
        effects=tuple(e.name for e in model.effects),
        names=names,
        values=w[chosen],
        ci95=ci95,
        correlation=correlation,
        residual=residual,
        model=measured - residual,
        rss=rss,
        n=n,
        status=fit.status,
        unit="m",
        units=units,
    )
