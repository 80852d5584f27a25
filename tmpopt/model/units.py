"""The units a measurement file may be written in, and their factors to SI.

Instruments export lengths in mm, cm or inches, times in ms, forces in kN or lbf. A
measurement is converted to SI once, where it is read
(:mod:`tmpopt.calibration.reading`); the problem file's ``data:`` section names units from
this table, and the schema validates them against it.
"""

from __future__ import annotations

#: Each known unit symbol: (dimension, factor to the SI unit of that dimension).
UNITS: dict[str, tuple[str, float]] = {
    "m": ("length", 1.0),
    "cm": ("length", 1e-2),
    "mm": ("length", 1e-3),
    "um": ("length", 1e-6),
    "µm": ("length", 1e-6),
    "in": ("length", 0.0254),
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "min": ("time", 60.0),
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
    "mN": ("force", 1e-3),
    "lbf": ("force", 4.4482216152605),
}
#: Spellings of the symbols above that exports use ("sec", "mm." or capitals).
ALIASES: dict[str, str] = {
    "sec": "s",
    "secs": "s",
    "second": "s",
    "seconds": "s",
    "msec": "ms",
    "millisecond": "ms",
    "milliseconds": "ms",
    "mm.": "mm",
    "millimetre": "mm",
    "millimeter": "mm",
    "millimetres": "mm",
    "millimeters": "mm",
    "centimetre": "cm",
    "centimeter": "cm",
    "centimetres": "cm",
    "centimeters": "cm",
    "metre": "m",
    "meter": "m",
    "metres": "m",
    "meters": "m",
    "inch": "in",
    "inches": "in",
    "newton": "N",
    "newtons": "N",
    "kilonewton": "kN",
    "kilonewtons": "kN",
    "lbs": "lbf",
    "lb": "lbf",
}
#: The SI unit of each dimension, as the fitters take it.
SI = {"length": "m", "time": "s", "force": "N"}


def canonical_unit(text: str) -> str | None:
    """The symbol of :data:`UNITS` that ``text`` spells, or None when it spells none.

    Exact symbols first (``mN`` is a millinewton), then case-insensitive ones where the
    spelling leaves no doubt (``MM``, ``Kn``, ``SEC``); ``MN`` (meganewtons) is not taken
    for ``mN``.
    """
    word = text.strip()
    if word in UNITS:
        return word
    if word in ALIASES:
        return ALIASES[word]
    folded = word.casefold()
    for symbol in UNITS:
        if symbol.casefold() == folded and symbol not in ("mN",):
            return symbol
    return ALIASES.get(folded)


def factor(symbol: str) -> float:
    """The factor that turns a value in ``symbol`` into SI."""
    return UNITS[symbol][1]


def dimension(symbol: str) -> str:
    """``length``, ``time`` or ``force``."""
    return UNITS[symbol][0]


def symbols(dim: str) -> list[str]:
    """The known symbols of one dimension, for messages."""
    return [s for s, (d, _) in UNITS.items() if d == dim and s != "µm"]
