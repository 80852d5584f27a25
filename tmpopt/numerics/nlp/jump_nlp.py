"""The two-phase jump as one symbolic NLP: geometry, trajectory and objective together.

Decision variables are the design (c, d, l, m in millimetres, alpha in radians),
a time scale per segment and the collocated states. Everything a sweep changes
(N, crease model, masses, damping, hysteresis and friction, compression, the objective
switch, the epsilon bound, the ground margin) is an NLP *parameter*, so one IPOPT solver
serves every N, both objectives and a whole epsilon-constraint sweep.

Coordinates and time
--------------------
The bellow state is the main-fold angle theta_M, bounded inside (0, 90 deg)
(equivalently ``s = sin(theta_M) = h / (N d)``), and a velocity. Near full
extension the force of Eq. 2.1 grows like ``1 / cos(theta_M)`` and the bellow
bounces off it within a millisecond, which a uniform time grid resolves only
with thousands of points. Each segment is therefore collocated in a
transformed time ``tau`` in [0, 1] with ``dt/dtau = S cos(theta_M)`` (a Sundman
transformation; ``S`` is the segment's scale variable and physical time ``t``
a state): in ``tau`` the dynamics ``dtheta/dtau = S v / (N d)``,
``dv/dtau = S (F cos(theta_M) - ...) / mass`` are regular up to and at full
extension, and the grid is automatically densest where the bounce is.

Segments
--------
* *pre-jump*, state ``(theta_M, v2, t)``: the lower mass on the ground; ground
  reaction ``R = m1 g + F - C v2 >= 0`` on the collocation points (multiplied
  by cos(theta_M) > 0) and ``R = 0`` at the end (lift-off).
* *rise* (lift-off to the apex of the lower mass) and *descent* (apex to
  landing), state ``(theta_M, v_rel, t)`` with ``v_rel = v2 - v1``. In flight the
  centre of mass moves ballistically whatever the bellow does (bellow and damper
  forces are internal), so only the relative motion is integrated,
  ``h'' = (F - C v_rel) / mu``, and ``y1 = y_com(t) - m2 h / M`` is exact
  algebra. The split at a free apex makes clearance = ``y1`` at the junction, an
  exact objective or epsilon bound (maximising ``y1`` at a free time maximises
  its maximum). Landing is ``y1 = 0`` at the end; ``y1 >= 0`` on the rise and
  ``y1 >= margin * min(1, (t_land - t) / ramp)`` on the descent.

The epsilon bound is elastic: ``other objective + slack >= epsilon`` with ``slack >= 0``
and ``EPSILON_PENALTY * slack`` in the objective. The penalty is exact (the slack is
zero at the optimum) wherever the bound can be met, since it exceeds the bound's price
(about 6.5 s of air-time per metre of clearance on the thesis's front). Where the
branch of the start cannot reach epsilon, the solve still converges, to the branch's
nearest point, with the slack saying by how much it falls short; a hard bound would
instead leave IPOPT's multipliers diverging, with seconds of MUMPS refactorisation an
iteration (measured on a sweep that had reached the end of a branch).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from tmpopt.model import forcelaw
from tmpopt.model import geometry as geo
from tmpopt.numerics import ipopt
from tmpopt.numerics.nlp.collocation import Blocks, RadauScheme, collocate
from tmpopt.numerics.nlp.grid import Grid, dissipative
from tmpopt.numerics.nlp.jump_points import Jumper, jump_point_functions
from tmpopt.numerics.nlp.symbolic_jumper import MM, symbolic_jumper
from tmpopt.numerics.pointwise import PointwiseNLP, pointwise_nlp

#: Names of the four length variables, in the order of the ``lengths_mm`` block.
LENGTHS = ("c", "d", "l", "m")
#: Lower bound of the main-fold angle [rad]: the bellow never folds flat.
MIN_FOLD_ANGLE = 1e-3
#: Velocity bounds that no jump of this size reaches [m/s].
MAX_SPEED = 50.0
#: Margin [mm] by which the NLP over-satisfies the fabrication constraints 2.13/2.14.
GEOMETRY_SLACK_MM = 1e-6
#: Upper bound of every time and time scale [s].
MAX_TIME = 5.0
#: The outputs of :attr:`JumpNLP.outputs`.
OUTPUT_NAMES = ["airtime", "clearance", "y1", "max_defect", "epsilon_slack", "apex_rate"]
#: Price of the elastic epsilon bound's slack, in objective units per unit of the other
#: objective (s/m when air-time is maximised, m/s for clearance).
EPSILON_PENALTY = 1000.0


@dataclass(frozen=True)
class JumpNLP:
    """A built design NLP: the IPOPT solver and the named blocks of its vectors.

    Attributes
    ----------
    grid : Grid
    scheme : RadauScheme
    solver : casadi.Function
        ``nlpsol`` with inputs x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0, for a start
        from a simulated trajectory (a cold start).
    variables, parameters, constraints : Blocks
        Named layouts of the decision, parameter and constraint vectors.
    outputs : casadi.Function
        ``(x, p) -> (airtime, clearance, y1 at every flight point, max defect,
        epsilon slack, apex rate)``, numerically (through the compiled pointwise
        functions); :attr:`symbolic_outputs` is the same as SX.
    constraint_values : casadi.Function
        ``(x, p) -> g``, to say which named constraint a point violates.
    build_time_s : float
    pointwise : PointwiseNLP
        The NLP with its assembled derivatives (:mod:`tmpopt.numerics.pointwise`).
    """

    grid: Grid
    scheme: RadauScheme
    solver: ca.Function
    variables: Blocks
    parameters: Blocks
    constraints: Blocks
    outputs: ca.Function
    constraint_values: ca.Function
    build_time_s: float
    pointwise: PointwiseNLP = field(repr=False, compare=False)
    solver_options: dict = field(repr=False, compare=False, default_factory=dict)
    _output_expressions: list = field(repr=False, compare=False, default_factory=list)
    _made: dict = field(repr=False, compare=False, default_factory=dict)  # built on first use

    @property
    def problem(self) -> dict:
        """``{"x", "p", "f", "g"}`` written out as SX (for NLPs built from this one, such
        as the robust NLP's scenarios; made on first use)."""
        return self.pointwise.problem

    @property
    def symbolic_outputs(self) -> ca.Function:
        """:attr:`outputs` as an SX function, callable on symbols (made on first use)."""
        if "outputs" not in self._made:
            x, p = self.problem["x"], self.problem["p"]
            expressions = self.pointwise.substitute(self._output_expressions)
            self._made["outputs"] = ca.Function("jump_outputs_sx", [x, p], expressions,
                                                ["x", "p"], OUTPUT_NAMES)  # fmt: skip
        return self._made["outputs"]

    @property
    def warm_solver(self) -> ca.Function:
        """The same NLP with IPOPT's warm start (:data:`tmpopt.ipopt.WARM_START`), for a
        start from a neighbouring solution and its multipliers; built on first use."""
        if "solver" not in self._made:
            options = dict(self.solver_options)
            options["ipopt"] = {**options["ipopt"], **ipopt.WARM_START}
            # The cold solver's assembled derivative functions (tmpopt.numerics.pointwise).
            options.update(self.pointwise.derivatives)
            self._made["solver"] = ipopt.nlpsol(
                "tmp_jump_design_warm", self.pointwise.oracle, options
            )
        return self._made["solver"]


# Long: the NLP written down in the order of the module's description (variables,
# segments, constraints, objective, solver), one block per part; split, each part would
# need the dozen symbols the others make.
def build_jump_nlp(
    grid: Grid,
    tol: float = 1e-8,
    max_iter: int = 1000,
    force_law=forcelaw.ForceLaw,
    max_wall_time_s: float = 60.0,
) -> JumpNLP:
    """Build the design NLP for a grid (see the module docstring for its structure).

    Parameters
    ----------
    grid : Grid
    tol : float
        IPOPT's convergence tolerance.
    max_iter : int
        IPOPT's iteration limit.
    max_wall_time_s : float
        IPOPT's wall-time limit per solve [s]: a guard against a hang, far above any
        solve (they take well under a second). ``max_iter`` decides when a solve has
        failed, so that results do not depend on the machine's speed.
    force_law : callable, optional
        ``force_law(geometry, crease)`` returning an object with
        ``force_times_cos_at(theta_M)``; the TMP law of :class:`tmpopt.tmp.ForceLaw`
        by default. Another law (e.g. a linear spring) lets the tests check the
        transcription against closed-form jumps.

    Returns
    -------
    JumpNLP
    """
    start = time.perf_counter()
    scheme = RadauScheme.of_degree(grid.degree)
    K = grid.degree
    P, V, G = Blocks("parameter"), Blocks("variable"), Blocks("constraint")
    geometry, crease, m1, m2 = symbolic_jumper(P, V, grid.stiffening)
    C = P.symbol("damping")
    g = P.symbol("g")
    eta = friction = None
    if grid.dissipative:
        eta, friction = P.symbol("hysteresis_eta"), P.symbol("coulomb_friction")
    folding_ratio_mode = P.symbol("folding_ratio_mode")  # 1: folding ratio, 0: displacement
    folding_ratio = P.symbol("folding_ratio")
    displacement = P.symbol("displacement")
    maximize_airtime = P.symbol("maximize_airtime")  # 1: air-time, 0: clearance
    epsilon = P.symbol("epsilon")
    margin = P.symbol("ground_margin")
    ramp = P.symbol("ground_margin_ramp")

    M = m1 + m2
    full = geo.full_extension_height(geometry)
    law = force_law(geometry, crease)
    theta_max = float(np.arcsin(grid.max_fold_state))
    state_lb = np.array([[MIN_FOLD_ANGLE], [-MAX_SPEED], [0.0]])
    state_ub = np.array([[theta_max], [MAX_SPEED], [MAX_TIME]])

    def segment(name, n, scale_init):
        scale = V.symbol(f"S_{name}", lb=1e-4, ub=MAX_TIME, init=scale_init)
        states = V.symbol(f"x_{name}", 3, n * K + 1, state_lb, state_ub)
        return scale, states

    S_pre, X_pre = segment("prejump", grid.intervals_prejump, 0.05)
    S_rise, X_rise = segment("rise", grid.intervals_rise, 0.5)
    S_descent, X_descent = segment("descent", grid.intervals_descent, 0.5)
    theta_lo, v2_lo, t_lo = X_pre[0, -1], X_pre[1, -1], X_pre[2, -1]
    t_land = X_descent[2, -1]
    y_com0 = m2 * full * ca.sin(theta_lo) / M
    v_com0 = m2 * v2_lo / M

    def lower_height(t, theta):
        tf = t - t_lo
        return y_com0 + v_com0 * tf - 0.5 * g * tf**2 - m2 * full * ca.sin(theta) / M

    # Everything nonlinear at a collocation point is one pointwise function of the point's
    # variables (tmpopt.numerics.nlp.jump_points); O_pre and O_flight stand for their values.
    point_functions = jump_point_functions(
        V,
        law,
        Jumper(
            full, m1, m2, g, C, eta, friction, ramp, lower_height, (theta_lo, v2_lo, t_lo, t_land)
        ),
    )
    O_pre, O_flight = (fn.placeholder for fn in point_functions)
    n_rise = grid.intervals_rise * K
    pre = collocate(lambda _: O_pre[:3, :], X_pre, 1.0, grid.intervals_prejump, scheme)
    rise = collocate(lambda _: O_flight[:3, :n_rise], X_rise, 1.0, grid.intervals_rise, scheme)
    descent = collocate(
        lambda _: O_flight[:3, n_rise:], X_descent, 1.0, grid.intervals_descent, scheme
    )

    theta_release = folding_ratio_mode * geo.final_main_fold_angle(folding_ratio) + (
        1 - folding_ratio_mode
    ) * ca.asin(ca.sin(crease.theta_M0) - displacement / full)

    # Flight kinematics: the centre of mass is ballistic from its lift-off state, so the
    # lower mass's height y1 is exact algebra (lower_height).
    airtime = t_land - t_lo
    y1_rise, y1_descent = O_flight[3, :n_rise], O_flight[3, n_rise:]
    y1 = O_flight[3, :]
    clearance = lower_height(rise.end[2], rise.end[0])
    # d y1 / dt at the rise/descent junction [m/s] (dh/dt = v_rel in flight): zero when the
    # junction is the lower mass's apex.
    apex_rate = v_com0 - g * (rise.end[2] - t_lo) - m2 * rise.end[1] / M
    # The ground margin guards the troughs of the descent, where an early touch-down
    # threatens; it ramps to zero at the landing. During the rise the lower mass only has to
    # stay above ground: right after lift-off it rises like t^3, slower than any fixed margin.
    ramp_factor = O_flight[4, n_rise:]
    reaction_times_cos = O_pre[3, :]

    G.expression("release_state", pre.start - ca.vertcat(theta_release, 0, 0))
    G.expression("prejump_defects", pre.defects)
    G.expression("ground_reaction", reaction_times_cos[:, :-1].T, 0, np.inf)
    G.expression("liftoff", reaction_times_cos[:, -1])
    G.expression("liftoff_continuity", rise.start - pre.end)
    G.expression("rise_defects", rise.defects)
    G.expression("apex_continuity", descent.start - rise.end)
    G.expression("descent_defects", descent.defects)
    # The last flight point is the landing, held at y1 = 0 below; the margin ramps to 0 there.
    G.expression("ground_clearance_rise", y1_rise.T, 0, np.inf)
    G.expression(
        "ground_clearance_descent",
        (y1_descent[:, :-1] - margin * ramp_factor[:, :-1]).T,
        0,
        np.inf,
    )
    G.expression("landing", y1_descent[:, -1])
    # The slack is a variable in milli-units (mm or ms), so that its price and its bound's
    # multiplier are of order 1 like the rest of the NLP.
    slack = V.symbol("epsilon_slack_milli", lb=0.0, ub=np.inf, init=0.0) / MM
    G.expression(
        "epsilon",
        maximize_airtime * (clearance - epsilon)
        + (1 - maximize_airtime) * (airtime - epsilon)
        + slack,
        0,
        np.inf,
    )
    # A nanometre of slack keeps IPOPT's constraint tolerance on the feasible side.
    G.expression("eq_2_13", MM * geo.crease_conflict_margin(geometry), GEOMETRY_SLACK_MM, np.inf)
    G.expression("eq_2_14", MM * geo.main_fold_margin(geometry), GEOMETRY_SLACK_MM, np.inf)
    # design.max_slenderness as two smooth rows, limit * width - h0 and limit * depth - h0
    # [mm], instead of one with min(width, depth).
    max_slenderness = P.symbol("max_slenderness")
    if grid.slenderness:
        rest = geo.rest_height(geometry, crease.theta_M0)
        footprint = ca.vertcat(*geo.footprint(geometry, crease.theta_M0))
        margins = MM * (max_slenderness * footprint - rest)
        G.expression("slenderness", margins, GEOMETRY_SLACK_MM, np.inf)

    # A smooth surrogate of the air-time for a first, global-ish stage: the ballistic flight
    # time of the centre of mass from lift-off until it is back at its resting height
    # m2 h0 / M. The true air-time differs from it by where the ringing bellow is at the
    # landing, the source of the many local optima of the air-time.
    y_com_rest = m2 * geo.rest_height(geometry, crease.theta_M0) / M
    com_flight_time = (v_com0 + ca.sqrt(v_com0**2 + 2 * g * ca.fmax(y_com0 - y_com_rest, 0))) / g
    surrogate = P.symbol("surrogate")  # 1: maximise com_flight_time instead
    exact = maximize_airtime * airtime + (1 - maximize_airtime) * clearance
    objective = -((1 - surrogate) * exact + surrogate * com_flight_time) + EPSILON_PENALTY * slack
    x, p = V.vector(), P.vector()
    pointwise = pointwise_nlp(x, p, objective, G.vector(), point_functions, "tmp_jump")
    # Measured on the shipped problems: the adaptive barrier update needs 3-10x fewer
    # iterations than the monotone default on this NLP. Its probing oracle (Mehrotra's
    # predictor) instead of the quality function, measured over 33 solves (N = 6, 8, 10,
    # the middle of the bounds and 10 Latin-hypercube starts each): 60.6 iterations on
    # average instead of 70.6, IPOPT time 19.2 s instead of 23.4 s, all 33 verified either
    # way, and better local optima (summed air-time 18.495 s instead of 17.992 s).
    # MUMPS's orderings: its automatic choice, kept. QAMD (for quasi-dense rows, which the
    # design variables and time scales give the KKT matrix) took the same iterates on the
    # default grid with 10-25 % less IPOPT time, and 1.8 s instead of 3.0-3.5 s a solve at
    # 8x the intervals, but one solve of benchmarks/design_problems/wide_clearance.yaml
    # then ran for more than 8 minutes, inside MUMPS's factorisation when sampled
    # (py-spy), against 1-33 s for every other solve of that problem.
    options = ipopt.options(
        tol=tol, max_iter=max_iter, max_wall_time_s=max_wall_time_s, mu_strategy="adaptive",
        mu_oracle="probing",
    )  # fmt: skip
    solver = ipopt.nlpsol("tmp_jump_design", pointwise.oracle, {**options, **pointwise.derivatives})
    defects = ca.vertcat(pre.defects, rise.defects, descent.defects)
    output_expressions = [airtime, clearance, y1, ca.mmax(ca.fabs(defects)), slack, apex_rate]
    return JumpNLP(
        grid=grid,
        scheme=scheme,
        solver=solver,
        variables=V,
        parameters=P,
        constraints=G,
        outputs=pointwise.function("jump_outputs", output_expressions, OUTPUT_NAMES),
        constraint_values=pointwise.function("jump_constraints", [G.vector()], ["g"]),
        build_time_s=time.perf_counter() - start,
        pointwise=pointwise,
        solver_options=options,
        _output_expressions=output_expressions,
    )


@functools.lru_cache(maxsize=8)
def cached_jump_nlp(
    grid: Grid, tol: float = 1e-8, max_iter: int = 1000, max_wall_time_s: float = 60.0
) -> JumpNLP:
    """:func:`build_jump_nlp`, built once per grid and process (a pure memo)."""
    return build_jump_nlp(grid, tol, max_iter, max_wall_time_s=max_wall_time_s)


def problem_jump_nlp(problem, grid: Grid | None = None) -> JumpNLP:
    """The cached design NLP with a problem's ``solver:`` settings (default grid: its own)."""
    settings = problem.solver
    grid = grid or Grid.from_problem(problem)
    if problem.design.max_slenderness is not None and not grid.slenderness:
        grid = replace(grid, slenderness=True)  # an explicit grid still gets the limit
    if dissipative(problem) and not grid.dissipative:
        grid = replace(grid, dissipative=True)  # and the problem's hysteresis and friction
    return cached_jump_nlp(
        grid,
        settings.tol,
        settings.max_iter,
        settings.max_wall_time_s,
    )


def segment_taus(n_intervals: int, scheme: RadauScheme) -> np.ndarray:
    """Normalised times tau in [0, 1] of a collocated segment's state columns."""
    K = scheme.degree
    taus = [0.0]
    for i in range(n_intervals):
        taus.extend((i + scheme.tau[j]) / n_intervals for j in range(1, K + 1))
    return np.array(taus)


def segments(nlp: JumpNLP) -> dict[str, tuple[str, int]]:
    """Each segment's state block name and interval count."""
    g = nlp.grid
    return {
        "prejump": ("x_prejump", g.intervals_prejump),
        "rise": ("x_rise", g.intervals_rise),
        "descent": ("x_descent", g.intervals_descent),
    }
