"""``report.html``: one self-contained, offline page of a results folder.

plotly.js is embedded (no CDN, no server); the folder's data
(:func:`tmpopt.report.html_data.report_data`) is embedded as JSON and drawn by the
script in ``report.js`` beside this module. Every figure downloads as PNG (the camera of
its toolbar) or SVG (the button beside it).
"""

from __future__ import annotations

import html
import json
from importlib import resources
from pathlib import Path

from tmpopt.report.html_data import report_data

PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}: tmpopt report</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 0 auto; padding: 1em 2em;
       max-width: 1600px; color: #222; box-sizing: border-box; }}
header {{ border-bottom: 2px solid #1f77b4; margin-bottom: 1em; }}
h1 {{ font-size: 1.6em; margin: 0.2em 0; }} h2 {{ border-bottom: 1px solid #ccc; margin-top: 2em; }}
header .made {{ margin: 0.3em 0 0.6em; color: #444; }}
code {{ background: #f3f3f3; padding: 0 0.25em; }}
/* Figures fill their row: one alone takes the column, two share it, and they wrap below
   420 px each; plotly's responsive config redraws them as the window resizes. */
.row {{ display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }}
.plot {{ flex: 1 1 420px; min-width: 0; height: 420px; }}
.side {{ flex: 0 0 260px; }}
.row > .design {{ flex: 0 1 320px; }}
table {{ border-collapse: collapse; font-size: 0.85em; }}
td, th {{ border: 1px solid #ddd; padding: 2px 6px; text-align: right; }}
tr.selected {{ background: #fff3c4; font-weight: bold; }}
.design {{ font-family: monospace; background: #f6f6f6; padding: 0.5em; }}
.note {{ color: #555; font-size: 0.9em; }}
</style>
<script>{plotly}</script>
</head>
<body>
<header>
<h1>{title}</h1>
<p class="made">{what}{made}</p>
<p class="note">Folder <code>{folder}</code>. Hover a point for its design, click a point of
the front for its jump. Each figure downloads as PNG (camera) or SVG (the button beside
it).</p>
</header>
<div id="content"></div>
<script id="report-data" type="application/json">{data}</script>
<script>{script}</script>
</body>
</html>
"""


#: What each kind of results folder holds, as the page's header says it.
KIND_TITLES = {
    "solve": "the design optimum (tmpopt solve)",
    "pareto": "the air-time / clearance front (tmpopt pareto)",
    "calibrate": "a calibration against measurements (tmpopt calibrate)",
    "sweep": "a parametric study (tmpopt sweep)",
}


def render(data: dict) -> str:
    """The page of report data (see :func:`tmpopt.report.html_data.report_data`)."""
    from plotly.offline import get_plotlyjs

    script = resources.files("tmpopt.report").joinpath("report.js").read_text()
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False)
    run = data.get("run") or {}
    made = ""
    if run.get("command"):
        made = f", made by <code>{html.escape(run['command'])}</code>"
    if run.get("created_utc"):
        made += f" on {html.escape(run['created_utc'].replace('T', ' ').replace('+00:00', ' UTC'))}"
    return PAGE.format(
        title=html.escape(data.get("problem") or Path(data["folder"]).resolve().name),
        what=html.escape("; ".join(KIND_TITLES.get(k, k) for k in data["kinds"])).capitalize(),
        made=made,
        folder=html.escape(data["folder"]),
        plotly=get_plotlyjs(),
        data=payload.replace("</", "<\\/"),
        script=script,
    )


def write_report(folder, out=None) -> Path:
    """Write ``report.html`` of a results folder (default inside it); returns its path."""
    from tmpopt.runtime import files

    folder = Path(folder)
    path = Path(out) if out else folder / "report.html"
    page = render(report_data(folder))
    files.atomic_write(path, lambda p: p.write_text(page, encoding="utf-8"))
    return path
