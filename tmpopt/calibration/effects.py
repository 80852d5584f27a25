"""Candidate effects the declared model may lack: one class each.

An effect knows everything about itself: its parameters (name, start, bounds, unit), the
data kinds it can be fitted to, the force it adds between the masses, how it changes the
crease angles or the moving mass, and the problem-file keys that hold it (jump summaries
are simulated with them, ``--write-problem`` writes them). Adding an
effect is one class in this file, listed in :data:`LIBRARY`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

from typing_extensions import override

from tmpopt.model import motion

#: Declared parameters a calibration may free (``calibrate: free:``): multipliers of the
#: crease stiffness kM_hat and kS_hat, and their bounds when free.
SCALES = ("kM_scale", "kS_scale")
SCALE_BOUNDS = (0.01, 100.0)
_DEG = math.pi / 180

CYCLES, TRAJECTORIES, SUMMARIES = "tester_cycles", "jump_trajectories", "jump_summaries"


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: its name, neutral start, bounds and unit."""

    name: str
    start: float
    lower: float
    upper: float
    unit: str


class Effect:
    """The base of every candidate effect: no force, no change (override what applies).

    ``values`` is always the effect's own parameters in the order of :attr:`parameters`,
    as numbers or CasADi expressions.
    """

    name: ClassVar[str]
    description: ClassVar[str]
    parameters: ClassVar[tuple[Parameter, ...]]
    applies_to: ClassVar[tuple[str, ...]]
    #: Whether ``tmpopt solve`` has a term for it (a corrected problem file can hold it).
    in_design_model: ClassVar[bool] = True

    def force_term(self, values, elastic, extension_rate, direction):
        """Force [N] this effect adds between the masses (positive pushes them apart).

        ``elastic``: the model's elastic force; ``extension_rate``: the rate dh/dt at which
        the bellow lengthens [m/s] (the negative of a tester's compression rate, ``v2 -
        v1`` in a jump); ``direction``: its sign, +1 extending (unloading), -1 compressing
        (loading), smoothed in a jump. A dissipative force opposes the extension rate, so
        the bellow pushes harder while loaded and less while unloading.
        """
        return 0.0 * elastic

    def crease_angles(self, values, theta_M0, theta_1, theta_2):
        """The crease angles [rad] with this effect's changes."""
        return theta_M0, theta_1, theta_2

    def mass_share(self, values, declared):
        """The share of the sheet mass lumped at each end mass [-] (Appendix C: 1)."""
        return declared

    def problem_updates(self, values: dict, problem) -> dict:
        """Dotted problem-file updates that hold the fitted ``values`` (name -> value)."""
        return {}

    def defaults(self) -> tuple[float, ...]:
        """The neutral values (the declared model exactly)."""
        return tuple(p.start for p in self.parameters)


class _AddsToJumper(Effect):
    """An effect of one parameter that adds to a value of the problem's ``jumper:``
    section, :attr:`jumper_field`, whose term the simulator and the design NLP have."""

    jumper_field: ClassVar[str]

    @override
    def problem_updates(self, values, problem):
        (parameter,) = self.parameters
        declared = getattr(problem.jumper, self.jumper_field)
        return {f"jumper.{self.jumper_field}": declared + values[parameter.name]}


class ViscousDamping(_AddsToJumper):
    """A force proportional to the extension rate (Eq. 3.3-3.5)."""

    name = "viscous_damping"
    description = "force proportional to the compression rate (Eq. 3.3-3.5)"
    parameters = (Parameter("C", 0.0, 0.0, 100.0, "N s/m"),)
    applies_to = (CYCLES, TRAJECTORIES, SUMMARIES)
    jumper_field = "damping_Ns_m"

    @override
    def force_term(self, values, elastic, extension_rate, direction):
        return -values[0] * extension_rate


class Hysteresis(_AddsToJumper):
    """A rate-independent loss factor: elastic force times 1 + eta loading, 1 - eta
    unloading (:func:`tmpopt.model.motion.hysteresis_term`)."""

    name = "hysteresis"
    description = (
        "rate-independent loss factor: elastic force times (1 + eta) loading, "
        "(1 - eta) unloading; loop area independent of rate"
    )
    parameters = (Parameter("eta", 0.0, 0.0, 0.9, "-"),)
    applies_to = (CYCLES, TRAJECTORIES)
    jumper_field = "hysteresis_eta"

    @override
    def force_term(self, values, elastic, extension_rate, direction):
        return motion.hysteresis_term(values[0], elastic, direction)


class CoulombFriction(_AddsToJumper):
    """A constant-magnitude force opposing the motion
    (:func:`tmpopt.model.motion.coulomb_term`)."""

    name = "coulomb_friction"
    description = "constant-magnitude force opposing the motion"
    parameters = (Parameter("F_c", 0.0, 0.0, 10.0, "N"),)
    applies_to = (CYCLES, TRAJECTORIES)
    jumper_field = "coulomb_friction_N"

    @override
    def force_term(self, values, elastic, extension_rate, direction):
        return motion.coulomb_term(values[0], direction)


class FoldLimit(Effect):
    """The stiffening onset angles theta_1, theta_2 differ from the declared ones."""

    name = "fold_limit"
    description = "the stiffening onset angles theta_1, theta_2 differ from the declared ones"
    parameters = (
        Parameter("delta_theta_1", 0.0, -15 * _DEG, 15 * _DEG, "rad"),
        Parameter("delta_theta_2", 0.0, -15 * _DEG, 15 * _DEG, "rad"),
    )
    applies_to = (CYCLES, TRAJECTORIES, SUMMARIES)

    @override
    def crease_angles(self, values, theta_M0, theta_1, theta_2):
        return theta_M0, theta_1 + values[0], theta_2 + values[1]

    @override
    def problem_updates(self, values, problem):
        crease = problem.crease_model()
        return {
            "crease.fold_limits_deg": [
                math.degrees(crease.theta_1 + values["delta_theta_1"]),
                math.degrees(crease.theta_2 + values["delta_theta_2"]),
            ]
        }


class RestAngle(Effect):
    """Plastic set: the resting main-fold angle differs from the declared one."""

    name = "rest_angle"
    description = "plastic set: the resting main-fold angle differs from the declared one"
    parameters = (Parameter("delta_theta_M0", 0.0, -20 * _DEG, 20 * _DEG, "rad"),)
    applies_to = (CYCLES, TRAJECTORIES, SUMMARIES)

    @override
    def crease_angles(self, values, theta_M0, theta_1, theta_2):
        return theta_M0 + values[0], theta_1, theta_2

    @override
    def problem_updates(self, values, problem):
        theta = problem.crease_model().theta_M0 + values["delta_theta_M0"]
        return {"crease.theta_M0_deg": math.degrees(theta)}


class DistributedMass(Effect):
    """How much of Appendix C's sheet term moves with each end mass (jumps only)."""

    name = "distributed_mass"
    description = (
        "the multiple of Appendix C's sheet term (half the bellow's PET) that moves with "
        "each end mass (Appendix C: 1); jumps only"
    )
    parameters = (Parameter("mass_share", 1.0, 0.0, 2.0, "-"),)
    applies_to = (TRAJECTORIES, SUMMARIES)

    @override
    def mass_share(self, values, declared):
        return values[0]

    @override
    def problem_updates(self, values, problem):
        return {"jumper.sheet.mass_share": values["mass_share"]}


#: Every candidate effect, by name.
LIBRARY: dict[str, Effect] = {
    e.name: e
    for e in (
        ViscousDamping(),
        Hysteresis(),
        CoulombFriction(),
        FoldLimit(),
        RestAngle(),
        DistributedMass(),
    )
}


def effect_of(parameter: str) -> str | None:
    """The library effect a fitted parameter belongs to (``delta_theta_M0`` ->
    ``rest_angle``), or None for a declared scale or a nuisance."""
    for effect in LIBRARY.values():
        if any(p.name == parameter for p in effect.parameters):
            return effect.name
    return None


def fitted_crease(crease, values, effects, slices):
    """The declared crease with a fit's parameters in: the scales (``values`` at
    :data:`SCALES`) multiply kM_hat and kS_hat, each effect moves the angles it moves
    (:meth:`Effect.crease_angles`, its parameters at ``values[slice]``). Symbolic or numeric.

    Returns
    -------
    tmpopt.model.forcelaw.Crease
    """
    angles = (crease.theta_M0, crease.theta_1, crease.theta_2)
    for effect, where in zip(effects, slices, strict=True):
        angles = effect.crease_angles(values[where], *angles)
    return replace(
        crease,
        kM_hat=crease.kM_hat * values[SCALES.index("kM_scale")],
        kS_hat=crease.kS_hat * values[SCALES.index("kS_scale")],
        theta_M0=angles[0],
        theta_1=angles[1],
        theta_2=angles[2],
    )


def check_applicable(data, kind: str, what: str, effects) -> tuple[Effect, ...]:
    """The effects as a tuple, once the data are of ``kind`` and every effect applies.

    Raises
    ------
    DataError
        Naming the file and what it holds, or the effect that does not apply.
    """
    from tmpopt.errors import DataError

    if data.kind != kind:
        raise DataError(f"{data.path}: {what} takes {kind.replace('_', ' ')}, not {data.kind}")
    effects = tuple(effects)
    for effect in effects:
        if data.kind not in effect.applies_to:
            raise DataError(f"{effect.name} does not apply to {data.kind}")
    return effects


def problem_updates(problem, effects, values: dict) -> dict:
    """Dotted problem-file updates that put fitted values in (see ``--write-problem``).

    ``values`` maps parameter names to values: ``kM_scale``/``kS_scale`` multiply the
    declared kM_hat/kS_hat; each effect adds its own keys
    (:meth:`Effect.problem_updates`). Effects with no term in the design model add nothing.
    """
    crease = problem.crease
    updates: dict = {}
    if "kM_scale" in values:
        updates["crease.kM_hat"] = crease.kM_hat * values["kM_scale"]
    if "kS_scale" in values:
        updates["crease.kS_hat"] = crease.kS_hat * values["kS_scale"]
    for effect in effects:
        effect = LIBRARY[effect] if isinstance(effect, str) else effect
        updates.update(effect.problem_updates(values, problem))
    return updates


def parse_candidates(text: str | None) -> list[str] | None:
    """``--candidates a,b`` as a list of library effect names (None: the whole library).

    Raises
    ------
    ProblemError
        Naming the unknown effects and the library's.
    """
    from tmpopt.errors import ProblemError

    if not text:
        return None
    names = [c.strip() for c in text.split(",") if c.strip()]
    unknown = [c for c in names if c not in LIBRARY]
    if unknown:
        raise ProblemError(
            f"unknown effect(s) {', '.join(unknown)}; the library has {', '.join(LIBRARY)}"
        )
    return names
