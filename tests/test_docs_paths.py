"""Every tmpopt source path the docs and the README name exists: a guide that points a
reader at a moved module is stale. Paths are written as `tmpopt/...py` or as a bare
module name beside one (`shooting.py`), and both are checked."""

from __future__ import annotations

import re

from .conftest import ROOT

PAGES = [*sorted((ROOT / "docs").rglob("*.md")), ROOT / "README.md"]
PATH = re.compile(r"tmpopt/[\w/]*\w+\.(?:py|js|yaml)\b")
BARE = re.compile(r"`(\w+\.py)`")


def test_every_tmpopt_path_in_the_docs_exists():
    missing = []
    for page in PAGES:
        for path in PATH.findall(page.read_text(encoding="utf-8")):
            if not (ROOT / path).exists():
                missing.append(f"{page.relative_to(ROOT)}: {path}")
    assert missing == []


def test_every_bare_module_name_in_the_docs_is_a_module():
    modules = {p.name for p in (ROOT / "tmpopt").rglob("*.py")}
    others = {p.name for p in ROOT.glob("*/**/*.py") if ".venv" not in p.parts}
    missing = []
    for page in PAGES:
        for name in BARE.findall(page.read_text(encoding="utf-8")):
            if name not in modules | others:
                missing.append(f"{page.relative_to(ROOT)}: {name}")
    assert missing == []


def test_the_docs_site_names_no_placeholder_repository():
    assert "example.invalid" not in (ROOT / "mkdocs.yml").read_text()


def test_every_list_in_the_docs_follows_a_blank_line():
    """Python-Markdown (mkdocs) renders a list that follows a line of text without a blank
    line between as part of that paragraph."""
    item = re.compile(r"^\s*(\* |- |\d+\. )")
    run_on = []
    for page in sorted((ROOT / "docs").rglob("*.md")):
        fence = False
        lines = page.read_text(encoding="utf-8").splitlines()
        for i, line in enumerate(lines):
            if line.strip().startswith("```"):
                fence = not fence
            elif not fence and i and re.match(r"^(\* |- |\d+\. )", line):
                before = lines[i - 1]
                if before.strip() and not item.match(before) and not before.startswith(("  ", "|")):
                    run_on.append(f"{page.relative_to(ROOT)}:{i + 1}")
    assert run_on == []
