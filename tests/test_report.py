"""``tmpopt report``: the page of a results folder, opened in a real headless Chromium.

The browser is the system's (Debian's ``chromium``; ``.ci/run`` installs it), driven by
Playwright. The folder is the repository's own front (``results/thesis_optimum/pareto``,
written by ``tmpopt pareto``), copied so that the report is written beside a copy.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from tmpopt.cli import main
from tmpopt.report.html_data import report_data

ROOT = Path(__file__).resolve().parents[1]
FRONT = ROOT / "results" / "thesis_optimum" / "pareto"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def front_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("front") / "pareto"
    shutil.copytree(FRONT, folder)
    assert main(["report", str(folder)]) == 0
    return folder / "report.html", pd.read_csv(folder / "front.csv")


def _front_points(front: pd.DataFrame) -> pd.DataFrame:
    points = front[(front.source == "epsilon") & front.verified.astype(bool)]
    return points.sort_values("clearance_m").reset_index(drop=True)


def test_a_21_point_front_fits_in_5_mb_and_embeds_every_points_jump(front_report):
    page, front = front_report
    assert page.stat().st_size <= 5_000_000
    text = page.read_text()
    assert "cdn" not in text.lower().split("<script>", 1)[0]  # nothing fetched
    data = json.loads(text.split('id="report-data" type="application/json">')[1].split(
        "</script>")[0].replace("<\\/", "</"))  # fmt: skip
    points = _front_points(front)
    assert len(data["pareto"]["points"]) == len(points) == 21
    for shown, (_, row) in zip(data["pareto"]["points"], points.iterrows(), strict=True):
        assert shown["N"] == row.N
        assert shown["design"]["c"] == pytest.approx(row.c, rel=1e-3)
        # The page's jump is simulated again: it lands with the front's air-time.
        assert shown["airtime_s"] == pytest.approx(row.airtime_s, abs=2e-4)


def test_every_kind_of_folder_is_recognised():
    kinds = {
        "results/thesis_optimum": ["solve"],
        "results/thesis_optimum/pareto": ["pareto"],
        "results/calibration/nonlinear_jumper": ["calibrate"],
        "results/thesis_optimum/sweep": ["sweep"],
    }
    for folder, expected in kinds.items():
        assert report_data(ROOT / folder)["kinds"] == expected


def test_a_folder_without_results_is_a_clear_input_error(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "no tmpopt results here" in capsys.readouterr().err


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (.ci/run installs it)")
def test_the_page_in_a_browser_hover_click_and_play(front_report):
    from playwright.sync_api import sync_playwright

    page_file, front = front_report
    points = _front_points(front)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1300, "height": 1000})
        errors = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        page.wait_for_selector("body[data-ready=yes]", timeout=60_000)
        trace = "document.getElementById('front').data.find(t => t.name.startsWith('front'))"
        assert page.evaluate(f"{trace}.x.length") == len(points)

        def pixel(i):
            """Where point i of the front is on the screen."""
            return page.evaluate(
                f"""(i) => {{
                    const gd = document.getElementById('front'), t = {trace};
                    const box = gd.querySelector('.nsewdrag').getBoundingClientRect();
                    const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
                    return [box.left + xa.l2p(t.x[i]), box.top + ya.l2p(t.y[i])];
                }}""",
                i,
            )

        target = 3  # not the knee, which the page opens on
        row = points.loc[target]
        page.mouse.move(*pixel(target))
        page.wait_for_selector(".hovertext", timeout=5_000)
        hover = page.evaluate("document.querySelector('.hovertext').textContent")
        assert f"c = {row.c * 1e3:.2f} mm" in hover and f"N = {int(row.N)}" in hover
        page.mouse.click(*pixel(target))
        page.wait_for_function(
            f"document.getElementById('pareto-design').dataset.index == {target}"
        )
        design = page.inner_text("#pareto-design")
        assert (
            f"l = {row.l * 1e3:.2f} mm" in design and f"alpha = {row.alpha_deg:.2f} deg" in design
        )
        title = page.evaluate("document.getElementById('pareto-jump').layout.title.text")
        assert f"m = {row.m * 1e3:.2f} mm" in title
        shown = float(title.split("air-time ")[1].split(" s")[0])  # 4 digits on the page
        assert shown == pytest.approx(row.airtime_s, abs=1e-4)

        upper = "document.querySelector('.side-view .upper').getAttribute('y')"
        before = page.evaluate(upper)
        page.click("button.play")
        page.wait_for_function("Number(document.querySelector('input.scrub').value) > 5")
        assert page.evaluate(upper) != before
        assert errors == []
        browser.close()


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (.ci/run installs it)")
def test_the_figures_fill_their_column_and_follow_the_window(front_report):
    from playwright.sync_api import sync_playwright

    page_file, _ = front_report
    run = json.loads((page_file.parent / "run.json").read_text())
    measure = """() => {
        const column = document.getElementById('content').getBoundingClientRect();
        const rows = [...document.querySelectorAll('#content .row')].map((row) => {
            const items = [...row.children].map((c) => c.getBoundingClientRect());
            const top = Math.min(...items.map((r) => r.top));
            const first = items.filter((r) => Math.abs(r.top - top) < 1);
            return Math.max(...first.map((r) => r.right)) - Math.min(...first.map((r) => r.left));
        });
        const width = (e) => e.getBoundingClientRect().width;
        const plots = [...document.querySelectorAll('#content .plot')].map((d) =>
            [width(d), width(d.querySelector('.main-svg'))]);
        return {column: column.width, rows, plots};
    }"""
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.goto(page_file.as_uri())
        page.wait_for_selector("body[data-ready=yes]", timeout=60_000)
        header = page.inner_text("header")
        assert "thesis_optimum" in page.inner_text("h1")
        assert " ".join(run["command"]) in header
        assert run["created_utc"][:10] in header
        sizes = {}
        for width in (1400, 900):
            page.set_viewport_size({"width": width, "height": 1000})
            # plotly's responsive config redraws on the window's resize event, debounced.
            page.wait_for_function(
                "[...document.querySelectorAll('#content .plot')].every((d) => Math.abs("
                "d.getBoundingClientRect().width - d.querySelector('.main-svg')"
                ".getBoundingClientRect().width) < 2)",
                timeout=10_000,
            )
            sizes[width] = page.evaluate(measure)
        browser.close()
    for width, size in sizes.items():
        # The page's column is the window less its padding, and each row of figures
        # spans it: the first line of every row fills the column to a pixel or two.
        assert size["column"] > 0.9 * width - 80
        for row in size["rows"]:
            assert row == pytest.approx(size["column"], abs=2), (width, size)
        for div, svg in size["plots"]:
            assert svg == pytest.approx(div, abs=2)
    # The figures followed the window: each was redrawn at its new width (the jump and
    # force figures wrap below the front at 900 px, and widen).
    for before, after in zip(sizes[1400]["plots"], sizes[900]["plots"], strict=True):
        assert abs(before[1] - after[1]) > 10
