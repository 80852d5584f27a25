"""The jump as a trajectory fit sees it: the bellow's height and its rate, two states.

Every force of the model and of the library's effects acts between the two masses, so
in flight the centre of mass is ballistic whatever the bellow does, and only the
relative motion is integrated: ``h'' = F / mu``. Before the lift-off the lower mass
rests and ``h = y2``: ``h'' = (F - m2 g) / m2``, with the ground reaction
``R = m1 g + F``. ``F`` is the elastic force of Eq. 2.1 with the declared damping and the
effects' terms; the crease stiffness scales, the effects' angle changes and a changed
sheet-mass share are expressions of the parameter vector ``q`` (its layout is
:func:`tmpopt.calibration.layout.model_layout`).

The steps are the classical Runge-Kutta method with a fixed number of substeps, built
once as CasADi functions and mapped over the frame intervals by the shooting NLP. Near
full extension the force grows like ``1 / cos(theta_M)`` and the bellow bounces off it
within a fraction of a millisecond, where fixed steps in time go wrong (the linear
jumper, within 0.4 mm of full extension: 3 mm of error at 16 steps a frame). The steps of
the fit are therefore taken in a transformed time ``tau`` with ``dt = cos(theta_M) dtau``
(a Sundman transformation, as in the design NLP) on the state ``(theta_M, v, t)``, with
``h = N d sin(theta_M)``: the right-hand side is regular up to and at full extension,
and a step of ``tau``-length L covers whatever time its ``cos(theta_M)`` gives, densest
where the bounce is.
"""

from __future__ import annotations

import functools

import casadi as ca

from tmpopt.calibration.effects import fitted_crease
from tmpopt.calibration.layout import effect_slices, model_layout
from tmpopt.model import forcelaw, motion
from tmpopt.model import geometry as geo
from tmpopt.numerics.compiled_cache import compiler, native

#: The fold state is kept inside (0, 1) while IPOPT explores.
MIN_FOLD_STATE, MAX_FOLD_STATE = 1e-3, 1 - 1e-6


class JumpDynamics:
    """The two phases' right-hand sides, reaction and masses as functions of ``(x, q)``.

    Parameters
    ----------
    problem : Problem
        The declared model.
    effects : sequence of Effect
    """

    def __init__(self, problem, effects):
        self.effects = tuple(effects)
        self.layout = model_layout(problem, self.effects)
        geometry, crease, jumper = problem.geometry(), problem.crease_model(), problem.jumper
        q = ca.SX.sym("q", len(self.layout))
        share = jumper.sheet.mass_share
        slices = effect_slices(self.layout, self.effects)
        for effect, where in zip(self.effects, slices, strict=True):
            share = effect.mass_share(q[where], share)
        scaled = fitted_crease(crease, q, self.effects, slices)
        m1, m2 = geo.end_masses(
            geometry,
            jumper.attached_mass_kg,
            jumper.sheet.thickness_m,
            jumper.sheet.density_kg_m3,
            share,
        )
        self.g = jumper.g
        self.full_height = float(geo.full_extension_height(geometry))
        law = forcelaw.ForceLaw(geometry, scaled)
        x = ca.SX.sym("x", 2)
        h, v = x[0], x[1]
        s = ca.fmin(ca.fmax(h / self.full_height, MIN_FOLD_STATE), MAX_FOLD_STATE)
        elastic = law.force(s)
        direction = motion.direction(v)
        # The declared hysteresis and friction, as the simulator and the design NLP have
        # them (tmpopt.model.motion), then the effects'.
        declared = (jumper.hysteresis_eta, jumper.coulomb_friction_N)
        terms = motion.dissipative_terms(elastic, v, *declared)
        for effect, where in zip(self.effects, slices, strict=True):
            terms = terms + effect.force_term(q[where], elastic, v, direction)
        # The equations of motion (tmpopt.model.motion) in the bellow's height.
        F = motion.bellow_push(elastic, jumper.damping_Ns_m, v, terms)
        self.rhs = {
            "prejump": ca.Function(
                "rhs_prejump", [x, q], [ca.vertcat(v, motion.upper_acceleration(F, self.g, m2))]
            ),
            "flight": ca.Function(
                "rhs_flight", [x, q], [ca.vertcat(v, motion.relative_acceleration(F, m1, m2))]
            ),
        }
        # In transformed time, with the main-fold angle as the state (as in the design
        # NLP): theta' = v / (N d), v' = F cos / mass, t' = cos, regular up to and at full
        # extension. The effects' terms are affine in the elastic force: a term times cos
        # is the term of the regular elastic force (F cos) plus cos times its rest.
        z = ca.SX.sym("z", 3)
        theta, v_z = z[0], z[1]
        c = ca.cos(theta)
        elastic_c = law.force_times_cos_at(theta)
        direction_z = motion.direction(v_z)
        terms_c = motion.dissipative_terms(elastic_c, v_z, declared[0], declared[1] * c)
        for effect, where in zip(self.effects, slices, strict=True):
            rest = effect.force_term(q[where], 0.0, v_z, direction_z)
            with_elastic = effect.force_term(q[where], elastic_c, v_z, direction_z)
            terms_c = terms_c + (with_elastic - rest) + c * rest
        # The equations of motion times cos: the push and gravity as F cos and g cos.
        F_c = motion.bellow_push(elastic_c, jumper.damping_Ns_m, v_z * c, terms_c)
        g_c = self.g * c
        self.rhs_tau = {
            "prejump": ca.Function(
                "rhs_tau_prejump",
                [z, q],
                [ca.vertcat(v_z / self.full_height, motion.upper_acceleration(F_c, g_c, m2), c)],
            ),
            "flight": ca.Function(
                "rhs_tau_flight",
                [z, q],
                [ca.vertcat(v_z / self.full_height, motion.relative_acceleration(F_c, m1, m2), c)],
            ),
        }
        # The ground reaction times cos(theta_M), regular where the reaction itself is not.
        self.reaction_c = ca.Function(
            "reaction_c", [z[:2], q], [motion.ground_reaction(F_c, g_c, m1)]
        )
        self.reaction = ca.Function("reaction", [x, q], [motion.ground_reaction(F, self.g, m1)])
        self.masses = ca.Function("masses", [q], [m1, m2])
        self.elastic_force = ca.Function("elastic", [x, q], [elastic])

    @functools.lru_cache(maxsize=16)  # noqa: B019 - one per (phase, substeps): small, per model
    def step(self, phase: str, substeps: int) -> ca.Function:
        """``(x, q, dt) -> x(t + dt)`` by ``substeps`` classical Runge-Kutta steps."""
        # Compiled: the simulations of a fit call it per frame, from Python.
        return _runge_kutta(f"step_{phase}", self.rhs[phase], 2, len(self.layout), substeps)

    @functools.lru_cache(maxsize=16)  # noqa: B019 - one per (phase, substeps): small, per model
    def step_tau(self, phase: str, substeps: int) -> ca.Function:
        """``(z, q, L) -> z(tau + L)``: ``substeps`` Runge-Kutta steps in transformed time
        of the state ``z = (theta_M, v, t)``."""
        # Compiled with its derivatives: the fit's exact Hessian is mostly this step's
        # second derivatives, mapped over the frames (measured on a 120-frame video at 4
        # substeps: 8.0 ms a Hessian in CasADi's virtual machine, 4.4 ms compiled; the
        # whole fit 2.9 s, 2.4 s; a video's effect selection 31 s, 21 s).
        return _runge_kutta(
            f"step_tau_{phase}", self.rhs_tau[phase], 3, len(self.layout), substeps, True
        )

    @functools.lru_cache(maxsize=4)  # noqa: B019 - one per phase: small, per model
    def substep_tau(self, phase: str) -> ca.Function:
        """``(z, q, h) -> z(tau + h)``: one classical Runge-Kutta step in transformed time,
        as SX (not compiled): what the shooting NLP's frame intervals chain, and compile
        with their derivatives (:mod:`tmpopt.calibration.trajectory.shooting_points`)."""
        z, q, h = ca.SX.sym("z", 3), ca.SX.sym("q", len(self.layout)), ca.SX.sym("h")
        return ca.Function(
            f"substep_tau_{phase}", [z, q, h], [rk4_step(self.rhs_tau[phase], z, q, h, 1)]
        )


def _runge_kutta(
    name: str, rhs: ca.Function, size: int, n_q: int, substeps: int, derivatives: bool = False
) -> ca.Function:
    """``(x, q, length) -> x`` after ``substeps`` classical Runge-Kutta steps of
    ``x' = rhs(x, q)``, named ``{name}_{substeps}``.

    With a C compiler, one step is compiled (:func:`tmpopt.numerics.compiled_cache.native`,
    with its ``derivatives`` when asked) and called ``substeps`` times: the same compiled
    code serves every number of substeps and compiles in a fraction of a second (the
    substeps written out and compiled with derivatives: 1.7 MB of code and minutes at 32
    substeps). Without one, the substeps are written out in one SX function, which the
    virtual machine evaluates faster than a chain of calls.
    """
    x, q, h = ca.SX.sym("x", size), ca.SX.sym("q", n_q), ca.SX.sym("h")
    if compiler() is None:
        state = rk4_step(rhs, x, q, h / substeps, substeps)
        return ca.Function(f"{name}_{substeps}", [x, q, h], [state])
    one = native(ca.Function(f"{name}_rk4", [x, q, h], [rk4_step(rhs, x, q, h, 1)]), derivatives)
    x, q, length = ca.MX.sym("x", size), ca.MX.sym("q", n_q), ca.MX.sym("L")
    state = x
    for _ in range(substeps):
        state = one(state, q, length / substeps)
    return ca.Function(f"{name}_{substeps}", [x, q, length], [state])


def rk4_step(f, state, q, h, substeps: int):
    """``substeps`` classical Runge-Kutta steps of length ``h`` of ``state' = f(state, q)``
    (symbolic: the steps are written out)."""
    for _ in range(substeps):
        k1 = f(state, q)
        k2 = f(state + h / 2 * k1, q)
        k3 = f(state + h / 2 * k2, q)
        k4 = f(state + h * k3, q)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state
