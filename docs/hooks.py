"""mkdocs hooks: publish the figures under results/ with the site, and list the modules.

The guides show figures that tmpopt's own commands wrote into ``results/`` (the results
page says which command made each). They are not copied into ``docs/``, where they would
go stale; this hook adds every ``results/**/*.png`` to the site at build time under the
same relative path, so a guide links to ``results/...`` and ``mkdocs build --strict``
fails if a figure a guide names is missing.

The layout page's ``<!-- modules -->`` marker is replaced by a table of every module of
each layer with the first paragraph of its docstring, so the page cannot fall behind the
package.
"""

from __future__ import annotations

import ast
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("model", "numerics", "runtime", "design", "calibration", "report", "cli")


def on_files(files, config):
    for figure in sorted((ROOT / "results").rglob("*.png")):
        uri = figure.relative_to(ROOT).as_posix()
        files.append(File.generated(config, uri, abs_src_path=str(figure)))
    return files


def on_page_markdown(markdown, page, config, files):
    if "<!-- modules -->" not in markdown:
        return markdown
    return markdown.replace("<!-- modules -->", module_tables())


def module_tables() -> str:
    """One table per layer: each module and the first paragraph of its docstring."""
    parts = []
    for layer in LAYERS:
        base = ROOT / "tmpopt" / layer
        parts.append(f"## `tmpopt/{layer}/`\n\n| module | its job |\n|---|---|")
        # The layer's own modules first, then each folder (a family) with its modules.
        paths = sorted(base.rglob("*.py"), key=lambda q: (len(q.relative_to(base).parts), q))
        for path in paths:
            relative = path.relative_to(base)
            if path.name == "__init__.py" and len(relative.parts) == 1:
                continue
            name = f"{relative.parent.as_posix()}/" if path.name == "__init__.py" else relative
            parts.append(f"| `{name}` | {_first_paragraph(path)} |")
        parts.append("")
    return "\n".join(parts)


def _first_paragraph(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    return " ".join(doc.strip().split("\n\n")[0].split()).replace("|", "/")
