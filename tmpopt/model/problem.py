"""Problem files: the YAML schema, its validation and the frozen ``Problem``.

A problem file describes one TMP jumper (geometry, crease model, masses,
compression) and, for design commands, the bounds of the free parameters.
Everything is SI; keys ending in ``_deg`` are in degrees. Validation happens
here, at the boundary: every error names the key path and says what was
expected, and unknown keys are rejected.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    ValidationError,
    model_validator,
)

from tmpopt.errors import ProblemError
from tmpopt.model import geometry as geo
from tmpopt.model.forcelaw import Crease, Geometry

# --- field validators: each raises ValueError with the text that follows the key path ------


def _not_bool(value):
    # YAML reads yes/no/true/false as booleans, and pydantic would take them as 1 and 0
    # (a fuzz test found theta_M0_deg: true accepted as 1 degree).
    if isinstance(value, bool):
        raise ValueError(f"must be a number, got {value!r}")
    return value


def _positive(value: float) -> float:
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"must be a positive number, got {value!r}")
    return value


def _non_negative(value: float) -> float:
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"must be zero or positive, got {value!r}")
    return value


def _length(value: float) -> float:
    _positive(value)
    if value >= 1.0:
        raise ValueError(
            f"must be a length in metres below 1 m, got {value!r} "
            f"(millimetres? write {value / 1e3:g})"
        )
    return value


def _acute_angle(value: float) -> float:
    if not math.isfinite(value) or not 0 < value < 90:
        raise ValueError(f"must be an angle in (0, 90) degrees, got {value!r}")
    return value


def _cell_count(value: int) -> int:
    if value < 2:
        raise ValueError(f"must be a whole number of unit cells >= 2, got {value!r}")
    return value


def _unit_interval(value: float) -> float:
    if not math.isfinite(value) or not 0 < value < 1:
        raise ValueError(f"must be in (0, 1), got {value!r}")
    return value


def _increasing_pair(pair: tuple) -> tuple:
    if not pair[0] <= pair[1]:
        raise ValueError(f"must be [lower, upper] with lower <= upper, got {list(pair)!r}")
    return pair


def _strictly_increasing_limits(pair: tuple) -> tuple:
    if not pair[0] < pair[1]:
        raise ValueError(f"must be [theta_1, theta_2] with theta_1 < theta_2, got {list(pair)!r}")
    return pair


Positive = Annotated[float, BeforeValidator(_not_bool), AfterValidator(_positive)]
NonNegative = Annotated[float, BeforeValidator(_not_bool), AfterValidator(_non_negative)]
Length = Annotated[float, BeforeValidator(_not_bool), AfterValidator(_length)]
AcuteAngleDeg = Annotated[float, BeforeValidator(_not_bool), AfterValidator(_acute_angle)]
CellCount = Annotated[int, BeforeValidator(_not_bool), AfterValidator(_cell_count)]
UnitInterval = Annotated[float, BeforeValidator(_not_bool), AfterValidator(_unit_interval)]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class TMPSpec(_Spec):
    """The bellow geometry (Figure 2.1): N [-], lengths [m], alpha [deg]."""

    N: CellCount
    c: Length
    d: Length
    l: Length  # noqa: E741 - the thesis's name
    m: Length
    alpha_deg: AcuteAngleDeg


class CreaseSpec(_Spec):
    """Crease stiffness per unit length [N/rad], rest angle and fold limits [deg]."""

    kM_hat: Positive
    kS_hat: Positive
    theta_M0_deg: AcuteAngleDeg = 60.0
    fold_limits_deg: Annotated[
        tuple[AcuteAngleDeg, AcuteAngleDeg], AfterValidator(_strictly_increasing_limits)
    ] = (38.0, 70.0)
    main_fold_factor: Positive = 1.0
    stiffening: bool = True


class SheetSpec(_Spec):
    """The PET sheet whose mass is lumped at the ends (Appendix C)."""

    thickness_m: Length = 0.000127
    density_kg_m3: Positive = 1383.9952
    mass_share: NonNegative = 1.0


class JumperSpec(_Spec):
    """End masses [kg], sheet, viscous damping C [N s/m] and gravity [m/s^2]."""

    attached_mass_kg: tuple[Positive, Positive]
    sheet: SheetSpec = SheetSpec()
    damping_Ns_m: NonNegative = 0.0
    g: Positive = 9.81


class CompressionSpec(_Spec):
    """How far the bellow is compressed before release: a folding ratio or a displacement."""

    folding_ratio: UnitInterval | None = None
    displacement_m: Length | None = None

    @model_validator(mode="after")
    def _exactly_one(self):
        given = [k for k in ("folding_ratio", "displacement_m") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                "give exactly one of folding_ratio or displacement_m, got "
                + (" and ".join(given) if given else "neither")
            )
        return self


def _bounds(validator):
    return Annotated[tuple[validator, validator], AfterValidator(_increasing_pair)]


class DesignBounds(_Spec):
    """Bounds of the free design parameters (Table 2.2 by default)."""

    N: _bounds(CellCount) = (6, 10)
    c: _bounds(Length) = (0.020, 0.040)
    d: _bounds(Length) = (0.020, 0.040)
    l: _bounds(Length) = (0.020, 0.040)  # noqa: E741
    m: _bounds(Length) = (0.020, 0.040)
    alpha_deg: _bounds(AcuteAngleDeg) = (30.0, 70.0)


class SimulationSpec(_Spec):
    """Settings of the event-detecting simulator.

    At rtol 1e-10 a property test found a design (N = 9, alpha = 30 deg) whose energy
    drifted by 1.1e-6 relative over one bounce near full extension; rtol 1e-11 holds it
    to 3e-8 at about 15 % more time.
    """

    rtol: Annotated[float, BeforeValidator(_not_bool), AfterValidator(_unit_interval)] = 1e-11
    atol: Positive = 1e-13
    max_time_s: Positive = 5.0
    sample_dt_s: Positive = 0.0005


def _degree(value: int) -> int:
    if not 1 <= value <= 9:
        raise ValueError(f"must be a collocation degree from 1 to 9, got {value!r}")
    return value


def _interval_count(value: int) -> int:
    if not 1 <= value <= 100_000:
        raise ValueError(f"must be a number of intervals from 1 to 100000, got {value!r}")
    return value


class SolverSpec(_Spec):
    """Settings of the collocation design NLP (``tmpopt solve``).

    ``intervals_flight`` is split evenly between the rise to the apex and the
    descent. The flight rings at a period of about 0.08 s, so the default 200
    degree-3 intervals give about 25 intervals per period.
    """

    degree: Annotated[int, BeforeValidator(_not_bool), AfterValidator(_degree)] = 3
    intervals_prejump: Annotated[
        int, BeforeValidator(_not_bool), AfterValidator(_interval_count)
    ] = 20
    intervals_flight: Annotated[
        int, BeforeValidator(_not_bool), AfterValidator(_interval_count)
    ] = 200
    max_fold_state: UnitInterval = 0.999
    min_ground_margin_m: NonNegative = 0.001
    ground_margin_ramp_s: Positive = 0.02
    tol: Positive = 1e-8
    max_iter: Annotated[int, BeforeValidator(_not_bool), AfterValidator(_interval_count)] = 1000
    #: A guard against a hang only: ``max_iter`` decides when a solve has failed, so that
    #: the same problem gives the same answer on a fast or a busy machine. A solve that
    #: reaches this limit is reported as such.
    max_wall_time_s: Positive = 600.0
    max_refinements: Annotated[int, BeforeValidator(_not_bool), AfterValidator(_non_negative)] = 2
    verify_airtime_s: Positive = 1e-4
    verify_clearance_m: Positive = 1e-4


class StartSpec(_Spec):
    """A start design for the NLP (N comes from the enumeration)."""

    c: Length
    d: Length
    l: Length  # noqa: E741
    m: Length
    alpha_deg: AcuteAngleDeg


def _sample_count(value: int) -> int:
    if not 2 <= value <= 100_000:
        raise ValueError(f"must be a number of samples from 2 to 100000, got {value!r}")
    return value


class LinearFitSpec(_Spec):
    """The linear-TMP fit of Section 2.5 (Eq. 2.15), for ``tmpopt fit-linear``.

    The problem's own ``tmp``, ``crease`` and ``compression`` are the nonlinear
    reference; the ideal linear spring has its final force and displacement. The
    linear TMP gets this crease stiffness (Section 2.5: weak sub-folds, stiff main
    folds) and the problem's fold limits, and its design searches ``design:``.
    """

    kM_hat: Positive = 0.0946
    kS_hat: Positive = 0.0186
    samples: Annotated[int, BeforeValidator(_not_bool), AfterValidator(_sample_count)] = 2000
    norm: Literal["l1", "l2", "linf"] = "l1"
    #: None: the reference's compression (Section 2.5); otherwise this displacement [m].
    final_displacement_m: Positive | None = None
    #: The linear TMP's fold state at the final displacement stays at or above this, so the
    #: whole sampled range is inside the model's domain (s = 0 is folded flat).
    min_fold_state: UnitInterval = 0.05


class CalibrateSpec(_Spec):
    """What ``tmpopt calibrate`` may change of the declared model.

    ``free`` lists the declared parameters fitted to the data: ``kM_scale`` and
    ``kS_scale`` multiply the crease stiffness. ``free: []`` fixes them all (e.g. when the
    crease stiffness was measured separately, Section 3.1.2); the candidate effects'
    parameters are always free.
    """

    free: tuple[Literal["kM_scale", "kS_scale"], ...] = ("kM_scale", "kS_scale")


class Problem(_Spec):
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
        return problem_from_dict(raw, source=f"problem {self.name!r}")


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


def _check_consistency(problem: Problem) -> None:
    """Cross-field checks the schema cannot express; raise ProblemError naming the key."""
    geometry = problem.geometry()
    violations = geo.check_design(geometry)
    if violations:
        details = "; ".join(v.message() for v in violations)
        raise ProblemError(f"tmp: the design {details}")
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


def problem_from_dict(raw: Any, source: str = "problem") -> Problem:
    """Validate a parsed problem mapping.

    Parameters
    ----------
    raw : mapping
        The parsed YAML document.
    source : str
        Where it came from, for the error message.

    Raises
    ------
    ProblemError
        With every invalid key path and what was expected.
    """
    if not isinstance(raw, Mapping):
        raise ProblemError(f"{source}: expected a mapping of keys, got {_describe(raw)}")
    try:
        problem = Problem.model_validate(copy.deepcopy(dict(raw)))
    except ValidationError as exc:
        messages = [_format_error(e) for e in exc.errors()]
        raise ProblemError(f"{source}: " + "; ".join(messages)) from None
    try:
        _check_consistency(problem)
    except ProblemError as exc:
        raise ProblemError(f"{source}: {exc}") from None
    return problem


def load_problem(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Problem:
    """Read, override and validate a YAML problem file.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    overrides : mapping of str to value, optional
        Dotted-key replacements applied before validation (``--set``).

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
    return problem_from_dict(raw, source=str(path))
