"""The building blocks of the problem schema: checked field types and the section base.

Each validator raises ``ValueError`` with the text that follows the key path in the
message (``tmp.alpha_deg must be an angle in (0, 90) degrees, got 95``).
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict


def not_bool(value):
    # YAML reads yes/no/true/false as booleans, and pydantic would take them as 1 and 0
    # (a fuzz test found theta_M0_deg: true accepted as 1 degree).
    if isinstance(value, bool):
        raise ValueError(f"must be a number, got {value!r}")
    return value


def positive(value: float) -> float:
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"must be a positive number, got {value!r}")
    return value


def non_negative(value: float) -> float:
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"must be zero or positive, got {value!r}")
    return value


def length(value: float) -> float:
    positive(value)
    if value >= 1.0:
        raise ValueError(
            f"must be a length in metres below 1 m, got {value!r} "
            f"(millimetres? write {value / 1e3:g})"
        )
    return value


def acute_angle(value: float) -> float:
    if not math.isfinite(value) or not 0 < value < 90:
        raise ValueError(f"must be an angle in (0, 90) degrees, got {value!r}")
    return value


def cell_count(value: int) -> int:
    if value < 2:
        raise ValueError(f"must be a whole number of unit cells >= 2, got {value!r}")
    return value


def unit_interval(value: float) -> float:
    if not math.isfinite(value) or not 0 < value < 1:
        raise ValueError(f"must be in (0, 1), got {value!r}")
    return value


def loss_factor(value: float) -> float:
    if not math.isfinite(value) or not 0 <= value < 1:
        raise ValueError(f"must be in [0, 1), got {value!r}")
    return value


def increasing_pair(pair: tuple) -> tuple:
    if not pair[0] <= pair[1]:
        raise ValueError(f"must be [lower, upper] with lower <= upper, got {list(pair)!r}")
    return pair


def strictly_increasing_limits(pair: tuple) -> tuple:
    if not pair[0] < pair[1]:
        raise ValueError(f"must be [theta_1, theta_2] with theta_1 < theta_2, got {list(pair)!r}")
    return pair


Positive = Annotated[float, BeforeValidator(not_bool), AfterValidator(positive)]
NonNegative = Annotated[float, BeforeValidator(not_bool), AfterValidator(non_negative)]
Length = Annotated[float, BeforeValidator(not_bool), AfterValidator(length)]
AcuteAngleDeg = Annotated[float, BeforeValidator(not_bool), AfterValidator(acute_angle)]
CellCount = Annotated[int, BeforeValidator(not_bool), AfterValidator(cell_count)]
UnitInterval = Annotated[float, BeforeValidator(not_bool), AfterValidator(unit_interval)]
#: A loss factor: 0 (none) up to, not including, 1 (the unloading force would vanish).
LossFactor = Annotated[float, BeforeValidator(not_bool), AfterValidator(loss_factor)]


class Spec(BaseModel):
    """A section of a problem file: unknown keys are errors, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def bounds_of(validator):
    """A ``[lower, upper]`` pair of ``validator`` values with lower <= upper."""
    return Annotated[tuple[validator, validator], AfterValidator(increasing_pair)]


def collocation_degree(value: int) -> int:
    if not 1 <= value <= 9:
        raise ValueError(f"must be a collocation degree from 1 to 9, got {value!r}")
    return value


def interval_count(value: int) -> int:
    if not 1 <= value <= 100_000:
        raise ValueError(f"must be a number of intervals from 1 to 100000, got {value!r}")
    return value


def sample_count(value: int) -> int:
    if not 2 <= value <= 100_000:
        raise ValueError(f"must be a number of samples from 2 to 100000, got {value!r}")
    return value
