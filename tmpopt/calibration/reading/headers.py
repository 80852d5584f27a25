"""Column headers as instruments write them: a name and, often, a unit.

``Time (s)``, ``Extension [mm]``, ``force_N``, ``Load kN``, ``Standard force in N``: each
is split into a name, normalised for matching (lower case, words separated by single
spaces: ``standard force``), and the unit's symbol of :data:`tmpopt.model.units.UNITS`.
A unit written in brackets that tmpopt does not know (``Load (furlongs)``) is kept as
text, so that a column used as a quantity can be refused by name rather than read at the
wrong scale.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from tmpopt.model.units import canonical_unit

_BRACKETED = re.compile(r"^(?P<name>.*?)\s*[\(\[\{]\s*(?P<unit>[^\(\)\[\]\{\}]*?)\s*[\)\]\}]\s*$")
_WORDS = re.compile(r"[^0-9a-zµ]+")


@dataclass(frozen=True)
class Header:
    """One column's header, parsed.

    Attributes
    ----------
    text : str
        As written in the file.
    name : str
        Normalised: lower case, words joined by single spaces, the unit removed.
    unit : str or None
        The unit's symbol, when the header gives a known one.
    unknown_unit : str or None
        The text of a bracketed unit tmpopt does not know.
    """

    text: str
    name: str
    unit: str | None = None
    unknown_unit: str | None = None

    @property
    def words(self) -> tuple[str, ...]:
        """The name's words."""
        return tuple(self.name.split())


def normalise(text: str) -> str:
    """Lower case, words of letters and digits separated by single spaces."""
    return " ".join(_WORDS.sub(" ", text.casefold()).split())


def parse_unit_cell(cell: str) -> str | None:
    """The unit of a units-row cell (``(mm)``, ``[kN]``, ``s``), or None."""
    text = cell.strip().strip("\"'")
    match = re.fullmatch(r"[\(\[\{]\s*(.*?)\s*[\)\]\}]", text)
    return canonical_unit(match.group(1) if match else text)


def parse_header(text: str) -> Header:
    """Split a header into its normalised name and its unit (see the module)."""
    raw = text.strip().strip("\"'")
    match = _BRACKETED.match(raw)
    if match and match.group("name").strip():
        unit_text = match.group("unit")
        unit = canonical_unit(unit_text)
        name = normalise(match.group("name"))
        if unit is not None:
            return Header(text, _without_in(name), unit)
        if unit_text and not _looks_like_a_name(unit_text):
            return Header(text, name, None, unit_text)
        return Header(text, normalise(raw))
    # name_unit: time_s, force_N, y1_m, Load_kN
    head, sep, tail = raw.rpartition("_")
    if sep and head.strip() and canonical_unit(tail) is not None and " " not in tail:
        return Header(text, normalise(head), canonical_unit(tail))
    # a unit as the last word: "Extension mm", "Load in N"
    words = raw.split()
    if len(words) > 1 and words[-1].casefold() not in ("in", "min"):
        unit = canonical_unit(words[-1])
        if unit is not None:
            return Header(text, _without_in(normalise(" ".join(words[:-1]))), unit)
    return Header(text, normalise(raw))


def _without_in(name: str) -> str:
    """``load in`` (from "Load in N") -> ``load``."""
    return name[:-3] if name.endswith(" in") else name


def _looks_like_a_name(text: str) -> bool:
    """Bracketed words that qualify a name rather than give a unit: "(corrected)",
    "(mass A)". A unit is short and has no spaces; a compound unit (mm/min) is a unit."""
    return " " in text.strip() or (len(text) > 8 and "/" not in text)
