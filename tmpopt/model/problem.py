"""Problem files: reading, validating and the frozen ``Problem``.

A problem file describes one TMP jumper (geometry, crease model, masses,
compression) and, for design commands, the bounds of the free parameters.
Everything is SI; keys ending in ``_deg`` are in degrees. Validation happens
here, at the boundary: every error names the key path and says what was
expected, and unknown keys are rejected.
"""

from __future__ import annotations

import copy
import itertools
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import ValidationError

from tmpopt.errors import DesignWarning, ProblemError
from tmpopt.model import geometry as geo
from tmpopt.model.fields import Spec
from tmpopt.model.forcelaw import Crease, Geometry
from tmpopt.model.schema import (
    CalibrateSpec,
    CompressionSpec,
    CreaseSpec,
    DataSpec,
    DesignBounds,
    JumperSpec,
    LinearFitSpec,
    ScatterSpec,
    SimulationSpec,
    SolverSpec,
    StartSpec,
    TMPSpec,
)


class Problem(Spec):
    """A validated, frozen TMP jumper problem.

    Build it with :func:`load_problem` or :func:`problem_from_dict`; the
    helper methods turn it into the model objects of :mod:`tmpopt.tmp`.
    """

    name: str
    description: str = ""
    tmp: TMPSpec
    crease: CreaseSpec
    jumper: JumperSpec
    compression: CompressionSpec
    design: DesignBounds = DesignBounds()
    objective: Literal["airtime", "clearance"] = "airtime"
    simulation: SimulationSpec = SimulationSpec()
    solver: SolverSpec = SolverSpec()
    start: StartSpec | None = None
    linear_fit: LinearFitSpec = LinearFitSpec()
    calibrate: CalibrateSpec = CalibrateSpec()
    scatter: ScatterSpec = ScatterSpec()
    data: DataSpec = DataSpec()

    # --- model objects ---------------------------------------------------------------------

    def geometry(self) -> Geometry:
        """The bellow geometry with alpha in radians."""
        t = self.tmp
        return Geometry(N=t.N, c=t.c, d=t.d, l=t.l, m=t.m, alpha=math.radians(t.alpha_deg))

    def crease_model(self) -> Crease:
        """The crease stiffness model with angles in radians."""
        c = self.crease
        return Crease(
            kM_hat=c.kM_hat,
            kS_hat=c.kS_hat,
            theta_M0=math.radians(c.theta_M0_deg),
            theta_1=math.radians(c.fold_limits_deg[0]),
            theta_2=math.radians(c.fold_limits_deg[1]),
            main_fold_factor=c.main_fold_factor,
            stiffening=c.stiffening,
        )

    def masses(self, geometry: Geometry | None = None) -> tuple[float, float]:
        """Lumped end masses ``(m1, m2)`` [kg] (Appendix C).

        ``geometry`` replaces the problem's own design (e.g. an optimiser's candidate).
        """
        j = self.jumper
        m1, m2 = geo.end_masses(
            geometry or self.geometry(),
            j.attached_mass_kg,
            j.sheet.thickness_m,
            j.sheet.density_kg_m3,
            j.sheet.mass_share,
        )
        return float(m1), float(m2)

    def violations(self, geometry: Geometry) -> list[geo.ConstraintViolation]:
        """What keeps a candidate design (with its N) from being built: Eq. 2.13, 2.14
        and the problem's ``design.max_slenderness`` at its resting angle."""
        return geo.fabrication_violations(
            geometry, self.crease_model().theta_M0, self.design.max_slenderness
        )

    def compression_m(self, geometry: Geometry | None = None) -> float:
        """Compression from the resting height at release [m].

        ``geometry`` replaces the problem's own design, as in :meth:`masses`.
        """
        if self.compression.displacement_m is not None:
            return self.compression.displacement_m
        return float(
            geo.compression_from_folding_ratio(
                geometry or self.geometry(),
                self.crease_model().theta_M0,
                self.compression.folding_ratio,
            )
        )

    def with_updates(self, updates: Mapping[str, Any]) -> Problem:
        """A new validated problem with dotted-key updates, e.g. ``{"tmp.N": 10}``."""
        raw = self.model_dump(mode="python")
        for key, value in updates.items():
            _set_dotted(raw, key, value)
        # raw is this call's own (a fresh dump), so it need not be copied before it is
        # validated: a Monte Carlo makes a problem per sample, and the copy was half of it.
        return problem_from_dict(raw, source=f"problem {self.name!r}", owned=True)


# --- loading -----------------------------------------------------------------------------


def _set_dotted(raw: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = raw
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            path = ".".join(parts[: i + 1])
            raise ProblemError(f"cannot set {key}: {path} is not a section")
        node = child
    node[parts[-1]] = value


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse a ``KEY=VALUE`` override; VALUE is read as YAML (``10``, ``0.02``, ``[38, 70]``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ProblemError(f"--set expects KEY=VALUE (e.g. tmp.N=10), got {text!r}")
    try:
        return key.strip(), yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise ProblemError(
            f"--set {key.strip()}: value {value!r} is not valid YAML: {exc}"
        ) from None


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _format_error(error: Mapping[str, Any]) -> str:
    path = ".".join(str(part) for part in error["loc"])
    kind = error["type"]
    given = error.get("input")
    if kind == "missing" and isinstance(error["loc"][-1], int):
        parent = ".".join(str(part) for part in error["loc"][:-1])
        return f"{parent} must be a list of two values, got too few"
    if kind == "missing":
        return f"{path} is required"
    if kind == "extra_forbidden":
        return f"{path} is not a known key (check the spelling; see the README's YAML reference)"
    if kind in ("int_from_float", "int_parsing", "int_type"):
        return f"{path} must be a whole number, got {_describe(given)}"
    if kind in ("float_parsing", "float_type", "finite_number"):
        return f"{path} must be a number, got {_describe(given)}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return (
            f"{path or 'the problem'} must be a mapping of keys to values, got {_describe(given)}"
        )
    if kind in ("tuple_type", "too_short", "too_long"):
        count = error.get("ctx", {}).get("max_length", 2)
        return f"{path} must be a list of {count} values, got {_describe(given)}"
    message = str(error.get("msg", "is invalid"))
    message = message.removeprefix("Value error, ")
    if kind == "literal_error":
        return f"{path} {message.replace('Input should be', 'must be')}, got {_describe(given)}"
    if kind == "value_error" and error["loc"] and not message.startswith("must"):
        return f"{path}: {message}"  # a check across the keys of a section
    return f"{path} {message}" if path else message


def _check_given_design(problem: Problem, reference_only: bool) -> None:
    """The ``tmp:`` design against Eq. 2.13 and 2.14, as a written-down design.

    Within :data:`tmpopt.model.geometry.GIVEN_DESIGN_TOLERANCE_M` it is accepted; within
    :data:`~tmpopt.model.geometry.FABRICATION_ACCURACY_M`, accepted with a
    :class:`~tmpopt.errors.DesignWarning`; beyond, refused, unless it is only the
    reference of a design problem (``reference_only``) whose bounds hold a feasible
    design, which is warned of. The design NLP's own constraints stay exact.
    """
    violations = [
        v for v in geo.check_design(problem.geometry())
        if -v.margin_m > geo.GIVEN_DESIGN_TOLERANCE_M
    ]  # fmt: skip
    if not violations:
        return
    details = "; ".join(v.message() for v in violations)
    worst = max(-v.margin_m for v in violations)
    if worst <= geo.FABRICATION_ACCURACY_M:
        warnings.warn(
            f"tmp: the design {details}: accepted, within the "
            f"{geo.FABRICATION_ACCURACY_M * 1e3:g} mm a bellow can be folded to, and used as "
            "written",
            DesignWarning,
            stacklevel=4,
        )
    elif reference_only and _bounds_hold_a_feasible_design(problem.design):
        warnings.warn(
            f"tmp: the reference design {details}; the design: bounds hold feasible designs, "
            "which the search keeps to",
            DesignWarning,
            stacklevel=4,
        )
    else:
        raise ProblemError(f"tmp: the design {details}")


def _bounds_hold_a_feasible_design(bounds) -> bool:
    """Whether a grid of 4 values per bound (c, d, l, m, alpha) holds a design that
    satisfies Eq. 2.13 and 2.14 (N plays no part in either)."""
    axes = [np.linspace(*getattr(bounds, k), 4) for k in ("c", "d", "l", "m", "alpha_deg")]
    for c, d, l, m, alpha in itertools.product(*axes):  # noqa: E741
        geometry = Geometry(N=bounds.N[0], c=c, d=d, l=l, m=m, alpha=math.radians(alpha))
        if not geo.check_design(geometry):
            return True
    return False


def _check_consistency(problem: Problem, reference_only: bool = False) -> None:
    """Cross-field checks the schema cannot express; raise ProblemError naming the key."""
    geometry = problem.geometry()
    _check_given_design(problem, reference_only)
    theta_M0 = problem.crease_model().theta_M0
    rest = float(geo.rest_height(geometry, theta_M0))
    u0 = problem.compression_m()
    if problem.compression.displacement_m is not None:
        if u0 >= rest:
            raise ProblemError(
                f"compression.displacement_m = {u0:g} m reaches the fold limit: the bellow's "
                f"resting height is {rest:.4g} m, so theta_M would reach 0 (folded flat)"
            )
    elif u0 <= 0:
        fr_rest = 1 - problem.crease.theta_M0_deg / 90
        raise ProblemError(
            f"compression.folding_ratio = {problem.compression.folding_ratio:g} does not compress "
            f"the bellow: at theta_M0 = {problem.crease.theta_M0_deg:g} deg it must exceed "
            f"{fr_rest:.4g} (Eq. 2.7)"
        )


def problem_from_dict(
    raw: Any, source: str = "problem", reference_only: bool = False, owned: bool = False
) -> Problem:
    """Validate a parsed problem mapping.

    Parameters
    ----------
    raw : mapping
        The parsed YAML document.
    source : str
        Where it came from, for the error message.
    reference_only : bool
        The ``tmp:`` design is only the reference of a design problem (``solve``,
        ``pareto``): a violation of Eq. 2.13/2.14 is warned of, not refused, when the
        ``design:`` bounds hold feasible designs.
    owned : bool
        ``raw`` belongs to the caller alone and may be validated in place (else a deep
        copy is validated, so that nothing of the caller's mapping is kept).

    Raises
    ------
    ProblemError
        With every invalid key path and what was expected.
    """
    if not isinstance(raw, Mapping):
        raise ProblemError(f"{source}: expected a mapping of keys, got {_describe(raw)}")
    try:
        problem = Problem.model_validate(dict(raw) if owned else copy.deepcopy(dict(raw)))
    except ValidationError as exc:
        messages = [_format_error(e) for e in exc.errors()]
        raise ProblemError(f"{source}: " + "; ".join(messages)) from None
    try:
        _check_consistency(problem, reference_only)
    except ProblemError as exc:
        raise ProblemError(f"{source}: {exc}") from None
    return problem


def load_problem(
    path: str | Path, overrides: Mapping[str, Any] | None = None, reference_only: bool = False
) -> Problem:
    """Read, override and validate a YAML problem file.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    overrides : mapping of str to value, optional
        Dotted-key replacements applied before validation (``--set``).
    reference_only : bool
        As in :func:`problem_from_dict`.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemError
        If the file is missing, is not valid YAML or does not validate.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemError(f"{path}: no such problem file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError(f"{path}: cannot read the problem file ({exc})") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem_text = getattr(exc, "problem", None) or "syntax error"
        raise ProblemError(f"{path}: not valid YAML{where}: {problem_text}") from None
    if isinstance(raw, dict):
        for key, value in (overrides or {}).items():
            _set_dotted(raw, key, value)
    return problem_from_dict(raw, source=str(path), reference_only=reference_only)


def data_spec_from_dict(raw: Any, source: str) -> DataSpec:
    """Validate a ``data:`` mapping given apart from a problem file (the command line's
    ``--column``/``--unit``/``--sign`` options), with the same messages as the section.

    Raises
    ------
    ProblemError
        With every invalid key path, under ``source``.
    """
    try:
        return DataSpec.model_validate(copy.deepcopy(dict(raw)))
    except ValidationError as exc:
        messages = [_format_error(e) for e in exc.errors()]
        raise ProblemError(f"{source}: " + "; ".join(messages)) from None
