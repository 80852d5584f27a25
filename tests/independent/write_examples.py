"""The example exports of the docs' "Measurement files" page, one per instrument family,
written by the independent bench and :mod:`tests.independent.exports` (nothing here calls
tmpopt)::

    python -m tests.independent.write_examples problems/data/exports

The tester files hold one cycle of the Table 3.4 bellow at 8 mm/s, logged at 20 Hz by an
untared load cell, with a 4 % hysteresis loss; the tracker files a jump released from
110 mm filmed at 120 fps; the summary sheet three jumps at each of two compressions.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from tests.independent import bench, exports


def write(folder: Path) -> list[Path]:
    """Write every example into ``folder``; return their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp())
    tester = bench.tester_cycles(
        bench.NONLINEAR, scratch / "t.csv", rates_m_s=(0.008,), sample_hz=20.0,
        effects=bench.Effects(eta=0.04), force_offset_N=0.05, seed=5,
    )  # fmt: skip
    video, _ = bench.video_trajectories(bench.NONLINEAR, scratch / "v.csv", fps=120.0, seed=6)
    jumps = bench.jump_summaries(
        bench.NONLINEAR, scratch / "j.csv", compressions_m=(0.09, 0.12), jumps=3, seed=7
    )
    written = {
        "instron_bluehill.csv": lambda p: exports.bluehill(tester, p),
        "zwick_testxpert.txt": lambda p: exports.testxpert(tester, p),
        "tension_positive.csv": lambda p: exports.tension_positive(tester, p),
        "crosshead_position.txt": lambda p: exports.crosshead(tester, p),
        "tracker_two_masses.csv": lambda p: exports.tracker_groups(video, p),
        "dltdv_xypts.csv": lambda p: exports.tracker_image_rows(video, p),
        "jump_summaries.csv": lambda p: exports.summary_sheet(jumps, p),
    }
    paths = []
    for name, writer in written.items():
        writer(folder / name)
        paths.append(folder / name)
    exports.tracker_per_mass(video, folder / "kinovea_lower.csv", folder / "kinovea_upper.csv")
    return [*paths, folder / "kinovea_lower.csv", folder / "kinovea_upper.csv"]


if __name__ == "__main__":
    for path in write(Path(sys.argv[1] if len(sys.argv) > 1 else "problems/data/exports")):
        print(path)
