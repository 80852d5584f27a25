"""The sections of a problem file (the YAML schema): one pydantic model each.

SI units throughout; keys ending in ``_deg`` are degrees. The whole file is
:class:`tmpopt.model.problem.Problem`; the README's YAML reference documents every key.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BeforeValidator, model_validator

from tmpopt.model.fields import (
    AcuteAngleDeg,
    CellCount,
    Length,
    LossFactor,
    NonNegative,
    Positive,
    Spec,
    UnitInterval,
    bounds_of,
    collocation_degree,
    interval_count,
    non_negative,
    not_bool,
    sample_count,
    strictly_increasing_limits,
    unit_interval,
)
from tmpopt.model.units import canonical_unit, dimension, symbols


class TMPSpec(Spec):
    """The bellow geometry (Figure 2.1): N [-], lengths [m], alpha [deg]."""

    N: CellCount
    c: Length
    d: Length
    l: Length  # noqa: E741 - the thesis's name
    m: Length
    alpha_deg: AcuteAngleDeg


class CreaseSpec(Spec):
    """Crease stiffness per unit length [N/rad], rest angle and fold limits [deg]."""

    kM_hat: Positive
    kS_hat: Positive
    theta_M0_deg: AcuteAngleDeg = 60.0
    fold_limits_deg: Annotated[
        tuple[AcuteAngleDeg, AcuteAngleDeg], AfterValidator(strictly_increasing_limits)
    ] = (38.0, 70.0)
    main_fold_factor: Positive = 1.0
    stiffening: bool = True


class SheetSpec(Spec):
    """The PET sheet whose mass is lumped at the ends (Appendix C)."""

    thickness_m: Length = 0.000127
    density_kg_m3: Positive = 1383.9952
    mass_share: NonNegative = 1.0


class JumperSpec(Spec):
    """End masses [kg], sheet, viscous damping C [N s/m] and gravity [m/s^2]; hysteresis's
    loss factor eta [-] (the elastic force times 1 + eta loading, 1 - eta unloading) and
    Coulomb friction F_c [N] (against the motion) between the masses, as calibration's
    effects of those names write them."""

    attached_mass_kg: tuple[Positive, Positive]
    sheet: SheetSpec = SheetSpec()
    damping_Ns_m: NonNegative = 0.0
    g: Positive = 9.81
    hysteresis_eta: LossFactor = 0.0
    coulomb_friction_N: NonNegative = 0.0


class CompressionSpec(Spec):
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


class DesignBounds(Spec):
    """Bounds of the free design parameters (Table 2.2 by default)."""

    N: bounds_of(CellCount) = (6, 10)
    c: bounds_of(Length) = (0.020, 0.040)
    d: bounds_of(Length) = (0.020, 0.040)
    l: bounds_of(Length) = (0.020, 0.040)  # noqa: E741
    m: bounds_of(Length) = (0.020, 0.040)
    alpha_deg: bounds_of(AcuteAngleDeg) = (30.0, 70.0)
    #: Upper limit of the bellow's slenderness, rest height over the smaller footprint
    #: dimension (:func:`tmpopt.model.geometry.slenderness`); None: no limit.
    max_slenderness: Positive | None = None


class SimulationSpec(Spec):
    """Settings of the event-detecting simulator.

    At rtol 1e-10 a property test found a design (N = 9, alpha = 30 deg) whose energy
    drifted by 1.1e-6 relative over one bounce near full extension; rtol 1e-11 holds it
    to 3e-8 at about 15 % more time.
    """

    rtol: Annotated[float, BeforeValidator(not_bool), AfterValidator(unit_interval)] = 1e-11
    atol: Positive = 1e-13
    max_time_s: Positive = 5.0
    sample_dt_s: Positive = 0.0005


class SolverSpec(Spec):
    """Settings of the collocation design NLP (``tmpopt solve``).

    ``intervals_flight`` is split evenly between the rise to the apex and the
    descent. The flight rings at a period of about 0.08 s, so the default 200
    degree-3 intervals give about 25 intervals per period.
    """

    degree: Annotated[int, BeforeValidator(not_bool), AfterValidator(collocation_degree)] = 3
    intervals_prejump: Annotated[int, BeforeValidator(not_bool), AfterValidator(interval_count)] = (
        20
    )
    intervals_flight: Annotated[int, BeforeValidator(not_bool), AfterValidator(interval_count)] = (
        200
    )
    max_fold_state: UnitInterval = 0.999
    min_ground_margin_m: NonNegative = 0.001
    ground_margin_ramp_s: Positive = 0.02
    tol: Positive = 1e-8
    max_iter: Annotated[int, BeforeValidator(not_bool), AfterValidator(interval_count)] = 1000
    #: A guard against a hang only: ``max_iter`` decides when a solve has failed, so that
    #: the same problem gives the same answer on a fast or a busy machine. A solve that
    #: reaches this limit is reported as such.
    max_wall_time_s: Positive = 600.0
    max_refinements: Annotated[int, BeforeValidator(not_bool), AfterValidator(non_negative)] = 2
    verify_airtime_s: Positive = 1e-4
    verify_clearance_m: Positive = 1e-4


class StartSpec(Spec):
    """A start design for the NLP (N comes from the enumeration)."""

    c: Length
    d: Length
    l: Length  # noqa: E741
    m: Length
    alpha_deg: AcuteAngleDeg


class LinearFitSpec(Spec):
    """The linear-TMP fit of Section 2.5 (Eq. 2.15), for ``tmpopt fit-linear``.

    The problem's own ``tmp``, ``crease`` and ``compression`` are the nonlinear
    reference; the ideal linear spring has its final force and displacement. The
    linear TMP gets this crease stiffness (Section 2.5: weak sub-folds, stiff main
    folds) and the problem's fold limits, and its design searches ``design:``.
    """

    kM_hat: Positive = 0.0946
    kS_hat: Positive = 0.0186
    samples: Annotated[int, BeforeValidator(not_bool), AfterValidator(sample_count)] = 2000
    norm: Literal["l1", "l2", "linf"] = "l1"
    #: None: the reference's compression (Section 2.5); otherwise this displacement [m].
    final_displacement_m: Positive | None = None
    #: The linear TMP's fold state at the final displacement stays at or above this, so the
    #: whole sampled range is inside the model's domain (s = 0 is folded flat).
    min_fold_state: UnitInterval = 0.05


class CalibrateSpec(Spec):
    """What ``tmpopt calibrate`` may change of the declared model.

    ``free`` lists the declared parameters fitted to the data: ``kM_scale`` and
    ``kS_scale`` multiply the crease stiffness. ``free: []`` fixes them all (e.g. when the
    crease stiffness was measured separately, Section 3.1.2); the candidate effects'
    parameters are always free.

    ``nuisance`` switches on bench nuisances that are off by default:
    ``displacement_offset`` estimates a zero offset of a tester's displacement
    (``displacement_offset_m``), off because it looks like a changed rest angle. The
    load cell's zero (``force_offset_N``) and a video's release times and marker offsets
    are always estimated.
    """

    free: tuple[Literal["kM_scale", "kS_scale"], ...] = ("kM_scale", "kS_scale")
    nuisance: tuple[Literal["displacement_offset"], ...] = ()


#: The problem keys ``scatter:`` may scatter: what a hand-made bellow gets wrong.
SCATTERABLE = (
    "crease.kM_hat",
    "crease.kS_hat",
    "crease.theta_M0_deg",
    "jumper.sheet.thickness_m",
    "jumper.sheet.density_kg_m3",
    "jumper.attached_mass_kg.0",
    "jumper.attached_mass_kg.1",
    "jumper.damping_Ns_m",
    "compression.folding_ratio",
    "compression.displacement_m",
)


class ScatterParameter(Spec):
    """The scatter of one key: a normal distribution around the key's value, with a
    standard deviation absolute (``sd``, in the key's unit) or relative to the value
    (``relative_sd``), truncated at 3 sd and to the key's valid range."""

    sd: NonNegative | None = None
    relative_sd: NonNegative | None = None

    @model_validator(mode="after")
    def _one_spread(self):
        if (self.sd is None) == (self.relative_sd is None):
            raise ValueError("give exactly one of sd and relative_sd")
        return self


class ScatterSpec(Spec):
    """Fabrication scatter for robust design (``tmpopt solve --robust``): ``scenarios``
    jumps side by side in the robust NLP, ``samples`` fresh Monte Carlo jumps per design
    for its check, drawn with ``seed``; up to ``discard`` scenarios held at the extension
    limit may be dropped from the robust statistic (:mod:`tmpopt.design.robust.nlp`). Without
    ``--robust`` nothing here changes a result."""

    scenarios: Annotated[int, BeforeValidator(not_bool), AfterValidator(interval_count)] = 16
    samples: Annotated[int, BeforeValidator(not_bool), AfterValidator(sample_count)] = 2000
    seed: Annotated[int, BeforeValidator(not_bool), AfterValidator(non_negative)] = 0
    #: how many scenarios held at the extension limit the robust NLP may discard
    discard: Annotated[int, BeforeValidator(not_bool), AfterValidator(non_negative)] = 0
    parameters: dict[str, ScatterParameter] = {}

    def spreads(self) -> dict[str, ScatterParameter]:
        """The scattered keys and their spreads, in the file's order."""
        return dict(self.parameters)

    def __hash__(self) -> int:
        # A problem is hashable (its solvers and fits are cached by it); a dict field is
        # not, so the section hashes its pairs.
        return hash((self.scenarios, self.samples, self.seed, self.discard,
                     tuple(self.parameters.items())))  # fmt: skip

    @model_validator(mode="after")
    def _discard_fewer_than_scenarios(self):
        if self.discard >= self.scenarios:
            raise ValueError(
                f"discard ({self.discard}) must be fewer than the scenarios ({self.scenarios})"
            )
        return self

    @model_validator(mode="after")
    def _known_keys(self):
        unknown = sorted(set(self.spreads()) - set(SCATTERABLE))
        if unknown:
            raise ValueError(
                f"cannot scatter {', '.join(unknown)}: choose from {', '.join(SCATTERABLE)}"
            )
        return self


# --- data: how a measurement file's columns map to the tool's quantities -----------------


def _unit_of(dim: str):
    """A validator of a unit symbol of one dimension (:data:`tmpopt.model.units.UNITS`)."""

    def check(value):
        symbol = canonical_unit(value) if isinstance(value, str) else None
        if symbol is None or dimension(symbol) != dim:
            raise ValueError(f"must be a unit of {dim} ({', '.join(symbols(dim))}), got {value!r}")
        return symbol

    return Annotated[str, BeforeValidator(check)]


LengthUnit = _unit_of("length")
TimeUnit = _unit_of("time")
ForceUnit = _unit_of("force")
Sign = Literal[1, -1]
Column = Annotated[str, AfterValidator(lambda v: v.strip())]


class TesterUnits(Spec):
    """Units of a tester export's columns, where its header does not give them."""

    time: TimeUnit | None = None
    displacement: LengthUnit | None = None
    force: ForceUnit | None = None


class TesterColumns(Spec):
    """A tester export: which column is which quantity, its unit and its sign.

    Columns are named as in the file's header, with or without the unit in it
    (``Standard force`` names ``Standard force (N)``). ``force_sign: -1`` says the load
    cell reads compression negative. ``displacement_sign: -1`` says the column decreases
    as the bellow is compressed (a crosshead position, or an extension that reads
    compression negative); ``displacement_zero`` is the column's reading, in its unit, at
    zero compression (default: 0 for a displacement, the first sample for a position).
    Each sign not given is detected, and ``check-data`` says what it found.
    """

    time: Column | None = None
    displacement: Column | None = None
    force: Column | None = None
    cycle: Column | None = None
    units: TesterUnits = TesterUnits()
    force_sign: Sign | None = None
    displacement_sign: Sign | None = None
    displacement_zero: float | None = None


class TrajectoryUnits(Spec):
    """Units of a tracker export's time and heights."""

    time: TimeUnit | None = None
    height: LengthUnit | None = None


class TrajectoryColumns(Spec):
    """A tracker export: the time, the lower and upper masses' height columns, the trial.

    ``height_sign: -1`` says the tracker's vertical axis points down (image rows);
    ``frame_rate_hz`` gives the time from a frame-number column (``frame``) where the file
    has no time.
    """

    time: Column | None = None
    frame: Column | None = None
    lower: Column | None = None
    upper: Column | None = None
    trial: Column | None = None
    units: TrajectoryUnits = TrajectoryUnits()
    height_sign: Sign | None = None
    frame_rate_hz: Positive | None = None


class SummaryUnits(Spec):
    """Units of a summary sheet's columns."""

    airtime: TimeUnit | None = None
    clearance: LengthUnit | None = None
    airtime_std: TimeUnit | None = None
    clearance_std: LengthUnit | None = None
    compression: LengthUnit | None = None


class SummaryColumns(Spec):
    """A spreadsheet of jump summaries: which column is which quantity, and units."""

    airtime: Column | None = None
    clearance: Column | None = None
    airtime_std: Column | None = None
    clearance_std: Column | None = None
    trials: Column | None = None
    compression: Column | None = None
    trial: Column | None = None
    units: SummaryUnits = SummaryUnits()


class DataSpec(Spec):
    """How measurement files are read where their headers cannot say it
    (:mod:`tmpopt.calibration.reading`): one entry per kind of file. Empty by default:
    the headers and the values decide, and a file they cannot decide is refused."""

    tester: TesterColumns = TesterColumns()
    trajectories: TrajectoryColumns = TrajectoryColumns()
    summaries: SummaryColumns = SummaryColumns()
