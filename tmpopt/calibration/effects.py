"""Candidate effects the declared model may lack: small, self-contained units.

Each effect has its parameters (name, start, bounds, unit), the data kinds it applies
to, and the term it contributes. For tester cycles the term changes the bellow force
at the measured samples, given the symbolic elastic force, the crease parameters and
the measured compression rate. Effects that act through the crease model
(``fold_limit``, ``rest_angle``) instead return replacements of the crease
parameters. ``distributed_mass`` acts only on jumps, where the moving mass matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Declared parameters a calibration may free (``calibrate: free:``): multipliers of the
#: crease stiffness kM_hat and kS_hat, and their bounds when free.
SCALES = ("kM_scale", "kS_scale")
SCALE_BOUNDS = (0.01, 100.0)


@dataclass(frozen=True)
class Parameter:
    name: str
    start: float
    lower: float
    upper: float
    unit: str


@dataclass(frozen=True)
class Effect:
    """One candidate effect.

    Attributes
    ----------
    name : str
    description : str
    parameters : tuple of Parameter
    applies_to : tuple of str
        Data kinds it can be fitted to.
    """

    name: str
    description: str
    parameters: tuple[Parameter, ...]
    applies_to: tuple[str, ...]

    def force_term(self, values, elastic, extension_rate, direction):
        """Force [N] this effect adds to the bellow force (positive pushes the ends apart).

        Symbolic in ``values``. ``elastic``: the model's elastic force; ``extension_rate``:
        the rate dh/dt at which the bellow lengthens [m/s] (the negative of a tester's
        compression rate; ``v2 - v1`` in a jump); ``direction``: its sign, +1 extending
        (unloading), -1 compressing (loading), smoothed in a jump. A dissipative force
        opposes the extension rate, so the bellow pushes harder while loaded and less
        while unloading.
        """
        if self.name == "viscous_damping":
            return -values[0] * extension_rate
        if self.name == "hysteresis":
            return -values[0] * elastic * direction
        if self.name == "coulomb_friction":
            return -values[0] * direction
        return 0.0 * elastic

    def mass_share(self, values, declared):
        """The share of the sheet mass lumped at each end mass [-] (Appendix C: 1)."""
        return values[0] if self.name == "distributed_mass" else declared

    def crease_parameters(self, values, theta_M0, theta_1, theta_2):
        """The crease angles [rad] with this effect's changes (identity for most)."""
        if self.name == "fold_limit":
            return theta_M0, theta_1 + values[0], theta_2 + values[1]
        if self.name == "rest_angle":
            return theta_M0 + values[0], theta_1, theta_2
        return theta_M0, theta_1, theta_2


_DEG = np.pi / 180
LIBRARY = {
    e.name: e
    for e in (
        Effect(
            "viscous_damping",
            "force proportional to the compression rate (Eq. 3.3-3.5)",
            (Parameter("C", 0.0, 0.0, 100.0, "N s/m"),),
            ("tester_cycles", "jump_trajectories", "jump_summaries"),
        ),
        Effect(
            "hysteresis",
            "rate-independent loss factor: elastic force times (1 + eta) loading, "
            "(1 - eta) unloading; loop area independent of rate",
            (Parameter("eta", 0.0, 0.0, 0.9, "-"),),
            ("tester_cycles", "jump_trajectories"),
        ),
        Effect(
            "coulomb_friction",
            "constant-magnitude force opposing the motion",
            (Parameter("F_c", 0.0, 0.0, 10.0, "N"),),
            ("tester_cycles", "jump_trajectories"),
        ),
        Effect(
            "fold_limit",
            "the stiffening onset angles theta_1, theta_2 differ from the declared ones",
            (
                Parameter("delta_theta_1", 0.0, -15 * _DEG, 15 * _DEG, "rad"),
                Parameter("delta_theta_2", 0.0, -15 * _DEG, 15 * _DEG, "rad"),
            ),
            ("tester_cycles", "jump_trajectories", "jump_summaries"),
        ),
        Effect(
            "rest_angle",
            "plastic set: the resting main-fold angle differs from the declared one",
            (Parameter("delta_theta_M0", 0.0, -20 * _DEG, 20 * _DEG, "rad"),),
            ("tester_cycles", "jump_trajectories", "jump_summaries"),
        ),
        Effect(
            "distributed_mass",
            "the share of the bellow's sheet mass that moves with each end mass (Appendix C "
            "lumps all of it at both ends: 1); jumps only",
            (Parameter("mass_share", 1.0, 0.0, 2.0, "-"),),
            ("jump_trajectories", "jump_summaries"),
        ),
    )
}


def check_applicable(data, kind: str, what: str, effects) -> tuple:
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
    declared kM_hat/kS_hat; ``C`` adds to ``jumper.damping_Ns_m``; ``mass_share`` sets
    ``jumper.sheet.mass_share``; the angle shifts move ``crease.fold_limits_deg`` and
    ``crease.theta_M0_deg``. Effects with no term in the design model add nothing.
    """
    import math

    names = set(effects)
    crease, model, jumper = problem.crease, problem.crease_model(), problem.jumper
    updates: dict = {}
    if "kM_scale" in values:
        updates["crease.kM_hat"] = crease.kM_hat * values["kM_scale"]
    if "kS_scale" in values:
        updates["crease.kS_hat"] = crease.kS_hat * values["kS_scale"]
    if "viscous_damping" in names:
        updates["jumper.damping_Ns_m"] = jumper.damping_Ns_m + values["C"]
    if "distributed_mass" in names:
        updates["jumper.sheet.mass_share"] = values["mass_share"]
    if "fold_limit" in names:
        updates["crease.fold_limits_deg"] = [
            math.degrees(model.theta_1 + values["delta_theta_1"]),
            math.degrees(model.theta_2 + values["delta_theta_2"]),
        ]
    if "rest_angle" in names:
        updates["crease.theta_M0_deg"] = math.degrees(model.theta_M0 + values["delta_theta_M0"])
    return updates


@dataclass(frozen=True)
class ParameterLayout:
    """The parameter vector of a fit: the crease scales, then each effect's parameters.

    Attributes
    ----------
    names, units : tuple of str
    bounds : (k, 2) array
        A scale is held at 1 unless ``calibrate: free:`` lists it.
    neutral : (k,) array
        The declared model exactly: scales 1, the declared sheet-mass share, every other
        effect at its start (no effect). A fit starts here.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    bounds: np.ndarray
    neutral: np.ndarray


def parameter_layout(problem, effects) -> ParameterLayout:
    """The :class:`ParameterLayout` of a problem with ``effects`` added."""
    free = set(problem.calibrate.free)
    parameters = [(e, p) for e in effects for p in e.parameters]
    declared_share = problem.jumper.sheet.mass_share
    return ParameterLayout(
        names=(*SCALES, *(p.name for _, p in parameters)),
        units=("-", "-", *(p.unit for _, p in parameters)),
        bounds=np.array(
            [SCALE_BOUNDS if n in free else (1.0, 1.0) for n in SCALES]
            + [(p.lower, p.upper) for _, p in parameters]
        ),
        neutral=np.array(
            [1.0, 1.0]
            + [declared_share if e.name == "distributed_mass" else p.start for e, p in parameters]
        ),
    )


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
