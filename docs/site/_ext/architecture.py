"""The ``package-tree`` directive: the package's subpackages and modules as they are, each with the first sentence of
its docstring, and which subpackages each one imports (read from the code's imports at build time)."""

from __future__ import annotations

import ast
from pathlib import Path

from markdown_directive import MarkdownDirective
from sphinx.application import Sphinx

import piecewise_adaptive

PACKAGE = Path(piecewise_adaptive.__file__).resolve().parent
NAME = "piecewise_adaptive"


def first_sentence(path: Path, limit: int = 160) -> str:
    """The first sentence of a module's docstring (up to its first full stop), on one line, cut at ``limit``
    characters."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    text = " ".join(doc.split("\n\n", 1)[0].split())
    text = text.split(". ", 1)[0].rstrip(".").replace("``", "`") + "."
    if len(text) > limit:
        text = text[: limit - 1].rsplit(" ", 1)[0]
        text += ("` …" if text.count("`") % 2 else " …")  # close a code span the cut left open
    return text


def room(path: Path) -> str:
    """The subpackage a module lives in ("" for the top level)."""
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else ""


def imported_rooms(path: Path) -> set[str]:
    """The subpackages (or top-level modules, by name) that a module imports from the package."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] if node.module != NAME else [f"{NAME}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == NAME and len(parts) > 1:
                target = PACKAGE / parts[1]
                found.add(parts[1] if target.is_dir() else "top level")
    return found


class PackageTree(MarkdownDirective):
    """Lists every subpackage with its modules and what it imports."""

    def lines(self) -> list[str]:
        modules = sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)
        rooms: dict[str, list[Path]] = {}
        for path in modules:
            rooms.setdefault(room(path), []).append(path)
        lines: list[str] = []
        for name in sorted(rooms, key=lambda r: (r != "", r)):
            paths = rooms[name]
            init = PACKAGE / name / "__init__.py"
            title = f"``{NAME}.{name}``" if name else "The top level"
            summary = first_sentence(init) if name and init.is_file() else ""
            uses = sorted(set().union(*(imported_rooms(p) for p in paths)) - {name or "top level"})
            lines += [f"**{title}**" + (f": {summary}" if summary else ""), ""]
            if uses:
                lines += ["*imports:* " + ", ".join(f"``{u}``" for u in uses), ""]
            for path in paths:
                if path.name == "__init__.py":
                    continue
                module = ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
                lines.append(f"- ``{module}``: {first_sentence(path)}")
            lines.append("")
        return lines


def setup(app: Sphinx) -> dict[str, bool]:
    """Register the directive; its page is read again at every build (the code may change, the page not)."""
    app.connect("env-get-outdated", lambda app, env, added, changed, removed: ["explanation/architecture"])
    app.add_directive("package-tree", PackageTree)
    return {"parallel_read_safe": True}
