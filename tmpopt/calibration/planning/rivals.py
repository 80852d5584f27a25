"""Where a plan's rival models, their values and the bench's noise come from.

With ``--from`` they are a calibration's (its ``calibration.json``): the selected model,
every effect of the first round whose AICc came within
:data:`~tmpopt.calibration.notes.AICC_MARGIN` of the best (the rivals the data could not
tell apart), the parameters it could not identify, each model's values and their
intervals, and the noise of the data it was fitted to. Without it they are the effects
named by ``--effects``, each at a size given with ``--values`` (an effect at its neutral
value predicts what the declared model does, and no experiment tells it apart).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tmpopt.calibration.data import read_measurements
from tmpopt.calibration.effects import CYCLES, LIBRARY, SUMMARIES, TRAJECTORIES
from tmpopt.calibration.notes import AICC_MARGIN
from tmpopt.calibration.planning.criteria import Model
from tmpopt.calibration.planning.predictions import Noise, release_slopes
from tmpopt.errors import DataError


@dataclass(frozen=True)
class Rivals:
    """The models a plan must tell apart, the one whose parameters it must pin.

    Attributes
    ----------
    models : tuple of Model
        Rival explanations of the data (at least one).
    favoured : Model
        The model whose parameters the precision criterion is about: the calibration's
        selected model, else its best rival.
    noise : Noise
    unidentified : tuple of str
        Parameters the calibration could not identify.
    source : str
        Where all this came from, as reported.
    notes : tuple of str
    """

    models: tuple[Model, ...]
    favoured: Model
    noise: Noise
    unidentified: tuple[str, ...] = ()
    source: str = ""
    notes: tuple[str, ...] = field(default=())


def model_of(problem, effects, values: dict, half_widths: dict | None = None,
             strict: bool = True, correlation: dict | None = None) -> Model:  # fmt: skip
    """A :class:`Model` of ``effects`` at ``values`` (name -> value, the rest neutral),
    its standard deviations from 95 % ``half_widths`` (name -> half-width) and the
    ``correlation`` of a report (``{"names", "matrix"}``, null where none). ``strict``
    refuses a value of no parameter of the model (a report's nuisances are skipped)."""
    layout = Model(tuple(effects), (), ()).layout(problem)
    unknown = set(values) - set(layout.names)
    if unknown and strict:
        model = " + ".join(effects) or "the declared model"
        raise DataError(
            f"{', '.join(sorted(unknown))}: not a parameter of {model} "
            f"(its parameters: {', '.join(layout.names)})"
        )
    vector = tuple(float(values.get(n, s)) for n, s in zip(layout.names, layout.start, strict=True))
    widths = half_widths or {}
    sd = tuple(
        float(widths[n]) / 1.96 if widths.get(n) is not None and math.isfinite(widths[n]) else 0.0
        for n in layout.names
    )
    return Model(tuple(effects), vector, sd, correlation=_correlation(layout.names, correlation))


def _correlation(names, report: dict | None):
    """A report's correlations among ``names`` (0 where it has none, 1 on the diagonal);
    None without a report."""
    if not report or not report.get("names"):
        return None
    index = {n: i for i, n in enumerate(report["names"])}
    matrix = report["matrix"]

    def entry(a, b):
        if a == b:
            return 1.0
        if a not in index or b not in index:
            return 0.0
        value = matrix[index[a]][index[b]]
        return 0.0 if value is None or not math.isfinite(value) else float(value)

    return tuple(tuple(entry(a, b) for b in names) for a in names)


def from_effects(problem, effects: list[str], values: dict, noise: Noise) -> Rivals:
    """Rivals named on the command line, at the sizes given (name -> value)."""
    unknown = [e for e in effects if e not in LIBRARY]
    if unknown:
        raise DataError(
            f"--effects: unknown effect {', '.join(unknown)}; the library has {', '.join(LIBRARY)}"
        )
    if not effects:
        raise DataError("--effects: name at least one effect (or plan --from a calibration)")
    models = []
    for name in effects:
        effect = LIBRARY[name]
        own = {p.name: values[p.name] for p in effect.parameters if p.name in values}
        missing = [p.name for p in effect.parameters if p.name not in values]
        if missing:
            raise DataError(
                f"--effects {name}: give its size with --values {missing[0]}=VALUE (at its "
                f"neutral value it predicts what the declared model does)"
            )
        scales = {k: v for k, v in values.items() if k in ("kM_scale", "kS_scale")}
        models.append(model_of(problem, (name,), {**scales, **own}))
    return Rivals(
        tuple(models), models[0], noise, source="--effects " + ",".join(effects),
        notes=("no covariance was given: the plan is made at the values given only",),
    )  # fmt: skip


def _data_path(data: str, directory) -> Path:
    """The calibration's data file: as the calibration was given it (relative to where it
    ran), else found from the calibration folder up (a repository's results/ folder beside
    its problems/)."""
    given = Path(data)
    if given.is_absolute() or given.exists():
        return given
    for parent in Path(directory).resolve().parents:
        if (parent / given).exists():
            return parent / given
    return given


def _noise_of(report: dict, base: Noise, notes: list, problem, favoured: Model,
              directory) -> Noise:  # fmt: skip
    """The noise the calibration's data showed, in the plan's terms.

    A summaries file gives the spread of single jumps; read as a release scatter, it is
    that spread over the favoured model's derivative in the compression (each row's air-
    time and clearance averaged).
    """
    kind = report.get("reading", {}).get("kind")
    residual = report.get("residual_after") or {}
    rmse = residual.get("rmse")
    if kind == CYCLES and rmse:
        return replace(base, force_N=float(rmse))
    if kind == TRAJECTORIES and rmse:
        return replace(base, marker_m=float(rmse))
    if kind != SUMMARIES:
        return base
    try:
        frame = read_measurements(_data_path(report["data"], directory)).frame
    except (OSError, DataError, KeyError) as error:
        notes.append(f"the jumps' spread was not read ({error}); the default noise is used")
        return base
    if "airtime_std_s" not in frame or "clearance_std_m" not in frame:
        return base
    compressions = (
        frame.compression_m if "compression_m" in frame
        else [problem.compression_m()] * len(frame)
    )  # fmt: skip
    ratios = []
    for c, sa, sc in zip(compressions, frame.airtime_std_s, frame.clearance_std_m, strict=True):
        slope_a, slope_c = release_slopes(problem, favoured.effects, favoured.values, float(c))
        ratios += [sa / abs(slope_a), sc / abs(slope_c)]
    scatter = float(np.nanmean(ratios))
    if not np.isfinite(scatter):
        return base
    notes.append(
        f"the spread of single jumps in {report['data']} is a release scatter of "
        f"{1e3 * scatter:.1f} mm under {favoured.name} (from the air-times "
        f"{1e3 * np.nanmean(ratios[0::2]):.1f} mm, from the clearances "
        f"{1e3 * np.nanmean(ratios[1::2]):.1f} mm)"
    )
    return replace(base, release_scatter_m=scatter)


def from_calibration(problem, directory, base_noise: Noise | None = None) -> Rivals:
    """The rivals of a calibration's ``calibration.json`` in ``directory``; the noise of a
    data kind it did not see is ``base_noise``'s (default :class:`Noise`)."""
    base_noise = base_noise or Noise()
    path = Path(directory) / "calibration.json"
    try:
        report = json.loads(path.read_text())
    except OSError as error:
        raise DataError(
            f"--from {directory}: no calibration.json there ({error.strerror})"
        ) from None
    except json.JSONDecodeError as error:
        raise DataError(f"--from {path}: not a calibration report ({error})") from None
    if report.get("problem") != problem.name:
        raise DataError(
            f"--from {path}: a calibration of problem {report.get('problem')!r}, not of "
            f"{problem.name!r}: plan with the problem that was calibrated"
        )
    notes: list[str] = []

    def values_of(entry):
        parameters = entry.get("parameters") or {}
        return (
            {n: p["value"] for n, p in parameters.items() if p.get("value") is not None},
            {n: p.get("ci95_half_width") for n, p in parameters.items()},
        )

    models, selected = [], tuple(report.get("selected_effects") or ())
    if selected:
        models.append(model_of(problem, selected, *values_of(report), strict=False,
                               correlation=report.get("correlation")))  # fmt: skip
    first = [
        c for c in report.get("candidates", []) if c.get("round") == 1 and c.get("aicc") is not None
    ]
    best = min((c["aicc"] for c in first), default=math.nan)
    for c in first:
        close = c["aicc"] <= best + AICC_MARGIN or c["effect"] in (report.get("rivals") or ())
        if close and (c["effect"],) != selected and c["effect"] in LIBRARY:
            models.append(model_of(problem, (c["effect"],), *values_of(c), strict=False))
    if not models:
        raise DataError(
            f"--from {path}: the calibration neither selected an effect nor left rivals: "
            f"name the effects to plan for with --effects"
        )
    unidentified = tuple(
        n for n, p in (report.get("parameters") or {}).items()
        if "not identified" in str(p.get("ci95_reason", ""))
    )  # fmt: skip
    # The favoured model is the selected one, else the first round's best.
    order = {c["effect"]: c["aicc"] for c in first}
    favoured = (
        models[0] if selected else min(models, key=lambda m: order.get(m.effects[0], math.inf))
    )
    noise = _noise_of(report, base_noise, notes, problem, favoured, directory)
    return Rivals(
        tuple(models), favoured, noise, unidentified, source=f"--from {directory}",
        notes=tuple(notes),
    )  # fmt: skip
