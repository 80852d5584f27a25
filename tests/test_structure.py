"""The house rules of the package, measured the way a newcomer would (issue: layout).

Sizes by line count and by ``ast``, imports by ``ast``, the layer contract by
import-linter itself: each test reads the source tree and can fail on a change.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tmpopt"
MAX_MODULE_LINES = 450
LONG_FUNCTION_LINES = 80
MAX_LONG_FUNCTIONS = 3
#: A long function says why in the comment block right above its ``def`` (or decorators).
REASON = re.compile(r"^\s*#\s*Long:")


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _long_functions() -> list[tuple[str, str, int, bool]]:
    found = []
    for path in _modules():
        source = path.read_text()
        lines = source.splitlines()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > LONG_FUNCTION_LINES:
                    first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                    above = first - 2  # the line above, 0-based
                    while above >= 0 and lines[above].strip().startswith("#"):
                        if REASON.match(lines[above]):
                            break
                        above -= 1
                    reason = above >= 0 and bool(REASON.match(lines[above]))
                    found.append((str(path.relative_to(ROOT)), node.name, length, reason))
    return found


def test_no_module_is_longer_than_450_lines():
    long = {
        str(p.relative_to(ROOT)): n
        for p in _modules()
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert long == {}


def test_at_most_three_long_functions_each_with_its_reason():
    found = _long_functions()
    assert len(found) <= MAX_LONG_FUNCTIONS, found
    assert all(reason for *_, reason in found), found


def test_no_module_imports_another_modules_private_names():
    private = []
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("tmpopt"):
                private += [
                    f"{path.relative_to(ROOT)}: {node.module}.{a.name}"
                    for a in node.names
                    if a.name.startswith("_")
                ]
    assert private == []


def test_the_layers_contracts_hold():
    """The package's layers, and inside design/ the robust design above the front above the
    optimum search (both contracts of pyproject.toml, each reported kept)."""
    lint = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    if not Path(lint).exists():
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    done = subprocess.run([lint], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 kept, 0 broken" in done.stdout
    assert "Design: the robust design above the front above the optimum search KEPT" in done.stdout


def test_every_effect_is_one_class_listed_once():
    from tmpopt.calibration.effects import LIBRARY, Effect

    assert all(isinstance(e, Effect) for e in LIBRARY.values())
    assert all(name == e.name for name, e in LIBRARY.items())
    assert len({type(e) for e in LIBRARY.values()}) == len(LIBRARY)
    # No module outside effects.py switches on an effect's name.
    names = "|".join(re.escape(n) for n in LIBRARY)
    switch = re.compile(rf"==\s*[\"'](?:{names})[\"']")
    offenders = [
        str(p.relative_to(ROOT))
        for p in _modules()
        if p.name != "effects.py" and switch.search(p.read_text())
    ]
    assert offenders == []


def test_readme_is_at_most_12_kb_and_its_links_exist():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.encode()) <= 12 * 1024
    targets = re.findall(r"\]\(([^)#]+)", readme)
    assert targets
    missing = [t for t in targets if not t.startswith("http") and not (ROOT / t).exists()]
    assert missing == []


def test_no_import_cycles_not_even_for_type_checking():
    """No module imports, through any chain, a module that imports it: grimp's graph counts
    every import, those inside functions and under ``TYPE_CHECKING`` too (the integrator's
    loop and its compiled batches imported each other that way)."""
    import grimp

    graph = grimp.build_graph("tmpopt")
    cycles = sorted(
        {
            tuple(sorted((a, b)))
            for a in graph.modules
            for b in graph.find_modules_directly_imported_by(a)
            if graph.chain_exists(importer=b, imported=a)
        }
    )
    assert cycles == []
