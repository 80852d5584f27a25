"""Header spellings, units, separators and signs drawn at random: a tester export is read
at the scale it was written in, or refused with exit 2 and one message; never read at a
wrong scale, never a traceback."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tmpopt.calibration.data import read_measurements
from tmpopt.cli import main
from tmpopt.errors import DataError

#: The truth, in SI: a triangle compression to 80 mm over 30 s, 40 samples, a force
#: that rises to about 3 N and lags on unloading.
T = np.linspace(1.0, 31.0, 40)
U = 0.08 * (1 - np.abs(2 * (T - 1.0) / 30.0 - 1))
F = 35.0 * U * np.where(np.gradient(U) > 0, 1.1, 0.9) + 0.02
SCALE = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "in": 0.0254, "s": 1.0, "ms": 1e-3,
         "N": 1.0, "kN": 1e3, "mN": 1e-3, "lbf": 4.4482216152605}  # fmt: skip
NAMES = {
    "time": ["Time", "Test time", "t", "time", "Elapsed Time", "TIME"],
    "displacement": ["Extension", "Standard travel", "Displacement", "Crosshead", "Compression",
                     "Deformation", "Stroke"],
    "force": ["Load", "Standard force", "Force", "LOAD", "Compressive load"],
}  # fmt: skip
UNITS = {"time": ["s", "ms"], "displacement": ["m", "cm", "mm", "in"],
         "force": ["N", "kN", "mN", "lbf"]}  # fmt: skip
STYLES = ["({})", "[{}]", "_{}", " {}", " in {}", "units row", "none"]
#: The examples that were read (not refused), to show the property is not vacuous.
READ: list = []


@st.composite
def exports(draw):
    columns = []
    units_row = False
    for quantity in ("time", "displacement", "force"):
        unit = draw(st.sampled_from(UNITS[quantity]))
        style = draw(st.sampled_from(STYLES))
        name = draw(st.sampled_from(NAMES[quantity]))
        units_row |= style == "units row"
        columns.append((quantity, name, unit, style))
    order = draw(st.permutations(range(3)))
    separator = draw(st.sampled_from([",", ";", "\t"]))
    comma = separator != "," and draw(st.booleans())
    metadata = draw(st.integers(0, 3))
    force_sign = draw(st.sampled_from([1, -1]))
    extension_sign = draw(st.sampled_from([1, -1]))
    return columns, order, separator, comma, metadata, force_sign, extension_sign, units_row


def _text(export) -> str:
    columns, order, sep, comma, metadata, force_sign, extension_sign, units_row = export
    values = {"time": T, "displacement": extension_sign * U, "force": force_sign * F}
    lines = [f"Specimen{sep}TMP {k}{sep}" for k in range(metadata)]
    header, units = [], []
    for i in order:
        quantity, name, unit, style = columns[i]
        written = name if style in ("units row", "none") else name + style.format(unit)
        header.append(written)
        units.append(f"({unit})" if style == "units row" else "")
    lines.append(sep.join(header))
    if units_row:
        lines.append(sep.join(units))
    for row in range(T.size):
        cells = []
        for i in order:
            quantity, _, unit, _ = columns[i]
            text = repr(float(values[quantity][row] / SCALE[unit]))
            cells.append(text.replace(".", ",") if comma else text)
        lines.append(sep.join(cells))
    return "\n".join(lines) + "\n"


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(export=exports())
def test_a_tester_export_is_read_at_its_scale_or_refused(export, tmp_path, capsys):
    path = tmp_path / "export.csv"
    path.write_text(_text(export))
    capsys.readouterr()
    code = main(["check-data", str(path)])
    err = capsys.readouterr().err
    assert code in (0, 2) and "Traceback" not in err and "internal error" not in err
    try:
        data = read_measurements(path)
    except DataError:
        assert code == 2
        return
    assert code == 0
    frame = data.frame
    np.testing.assert_allclose(frame.time_s, T, rtol=1e-12)
    np.testing.assert_allclose(frame.force_N, F, rtol=1e-12)
    # An extension that reads compression negative is negated back.
    np.testing.assert_allclose(frame.displacement_m, U, rtol=1e-12, atol=1e-15)
    READ.append(export)


HEADER_TEXT = st.text(
    alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\r\n\x00"),
    max_size=24,
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(headers=st.lists(HEADER_TEXT, min_size=1, max_size=5), rows=st.integers(0, 4))
def test_any_header_spelling_gives_an_answer_not_a_traceback(headers, rows, tmp_path, capsys):
    import csv

    path = tmp_path / "odd.csv"
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(headers)
        for k in range(rows):
            writer.writerow([f"{k * 0.1 + j:.3f}" for j in range(len(headers))])
    capsys.readouterr()
    code = main(["check-data", str(path)])
    err = capsys.readouterr().err
    assert code in (0, 2), err
    assert "Traceback" not in err and "internal error" not in err
