"""The quantities each kind of measurement file holds, and the names instruments give
them.

A column is a quantity's **strong** match when its normalised name is one of the
quantity's names (``load``, ``standard force``), a **weak** one when it only contains one
of its words (``load cell force``). One strong match decides; several, or no strong and
several weak ones, leave the column undecided, and the reader says so.
"""

from __future__ import annotations

from dataclasses import dataclass

from tmpopt.calibration.reading.headers import Header


@dataclass(frozen=True)
class Quantity:
    """One column the fitters take.

    Attributes
    ----------
    column : str
        Its SI name in :class:`tmpopt.calibration.data.Measurements` (``force_N``).
    role : str
        Its key in the problem file's ``data:`` section (``force``).
    dimension : str or None
        ``length``, ``time`` or ``force``; None for counts and labels.
    names : tuple of str
        Normalised names that match strongly.
    words : tuple of str
        Words (or word sequences) that match weakly.
    without : tuple of str
        Words that rule a column out (a rate is not a displacement).
    required : bool
    """

    column: str
    role: str
    dimension: str | None
    names: tuple[str, ...]
    words: tuple[str, ...] = ()
    without: tuple[str, ...] = ()
    required: bool = False

    def strength(self, header: Header) -> int:
        """2 for a strong match, 1 for a weak one, 0 for none."""
        if any(w in header.words for w in self.without):
            return 0
        if header.name in self.names:
            return 2
        padded = f" {header.name} "
        return int(any(f" {w} " in padded for w in self.words))


#: Words that make a column a spread rather than a value.
SPREAD_WORDS = ("std", "sd", "stdev", "stddev", "deviation", "sigma", "spread", "error")

TIME = Quantity(
    "time_s",
    "time",
    "time",
    ("time", "t", "test time", "elapsed time", "total time", "running time", "time elapsed"),
    ("time",),
    ("rate", "cycle", "air", "flight"),
    required=True,
)
TESTER = (
    TIME,
    Quantity(
        "displacement_m",
        "displacement",
        "length",
        (
            "displacement",
            "extension",
            "compression",
            "compressive extension",
            "travel",
            "standard travel",
            "position",
            "crosshead",
            "crosshead position",
            "crosshead displacement",
            "deformation",
            "stroke",
            "deflection",
            "elongation",
        ),
        (
            "displacement",
            "extension",
            "compression",
            "travel",
            "position",
            "crosshead",
            "deformation",
            "stroke",
            "deflection",
        ),
        ("rate", "speed", "strain", "velocity"),
        required=True,
    ),
    Quantity(
        "force_N",
        "force",
        "force",
        ("force", "load", "standard force", "compressive load", "compressive force", "f"),
        ("force", "load"),
        ("rate", "max", "peak", "preload"),
        required=True,
    ),
    Quantity(
        "cycle",
        "cycle",
        None,
        ("cycle", "cycles", "cycle count", "cycle number", "cycle no", "loop", "cycle index"),
        ("cycle",),
        ("time",),
    ),
)
SUMMARIES = (
    Quantity(
        "airtime_s",
        "airtime",
        "time",
        ("airtime", "air time", "flight time", "time of flight", "time in air", "tof"),
        ("airtime", "air time", "flight"),
        SPREAD_WORDS,
        required=True,
    ),
    Quantity(
        "clearance_m",
        "clearance",
        "length",
        ("clearance", "max clearance", "clearance height"),
        ("clearance",),
        SPREAD_WORDS,
        required=True,
    ),
    Quantity(
        "airtime_std_s",
        "airtime_std",
        "time",
        ("airtime std", "air time std", "airtime sd", "air time sd", "flight time std"),
    ),
    Quantity(
        "clearance_std_m",
        "clearance_std",
        "length",
        ("clearance std", "clearance sd"),
    ),
    Quantity(
        "trials",
        "trials",
        None,
        ("n", "trials", "jumps", "count", "number of jumps", "number of trials", "repeats"),
        ("jumps", "repeats"),
        ("trial id",),
    ),
    Quantity(
        "compression_m",
        "compression",
        "length",
        ("compression", "release compression", "compression at release", "release"),
        ("compression",),
        SPREAD_WORDS,
    ),
    Quantity("trial", "trial", None, ("trial", "trial id", "trial no", "id", "set", "run")),
)
#: Trajectory files' columns besides the two heights (:mod:`.tracks` finds those).
TRAJECTORY_EXTRAS = (
    TIME,
    Quantity(
        "frame", "frame", None, ("frame", "frames", "frame number", "frame no", "frame index")
    ),
    Quantity("trial", "trial", None, ("trial", "trial id", "jump", "run", "take")),
)
