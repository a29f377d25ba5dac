"""The API reference builds without a warning and shows every public name with its docstring."""

from __future__ import annotations

import ast
import html
import importlib.util
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

import piecewise_adaptive as pa

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["index", "method", "scenario", "studies", "reference", *(f"studies/{s}" for s in
         ("reproduction", "comparison", "robustness", "realtime"))]


def plain(markup: str) -> str:
    """Text of an HTML fragment (or of a docstring line), tags and rST literals dropped, spaces collapsed."""
    text = html.unescape(re.sub(r"<[^>]+>", "", markup)).replace("``", "")
    return " ".join(text.replace("¶", " ").split())


def sections(page: str, names: list[str]) -> dict[str, str]:
    """The HTML of each top-level ``piecewise_adaptive.<name>`` entry of a page, up to the next one."""
    starts = sorted((m.start(), name) for name in names
                    for m in re.finditer(rf'id="piecewise_adaptive\.{re.escape(name)}"', page))
    ends = [start for start, _ in starts[1:]] + [len(page)]
    return {name: page[start:end] for (start, name), end in zip(starts, ends, strict=True)}


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("docs")
    build = subprocess.run(  # noqa: S603 (our own docs, with this interpreter's Sphinx)
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(out / "doctrees"), str(ROOT / "docs" / "site"), str(out / "html")],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert build.returncode == 0, f"sphinx-build failed:\n{build.stdout}\n{build.stderr}"
    assert build.stderr.strip() == "", build.stderr  # -W: a warning would have failed it, but be sure
    return out / "html"


@pytest.mark.slow
def test_docs_build_every_page(built: Path) -> None:
    for page in PAGES:
        assert (built / f"{page}.html").stat().st_size > 2_000, page
    for page in built.rglob("*.html"):  # a substitution MyST did not make shows as its literal source
        left = re.findall(r"\{\{[^{}]*\}\}", plain(page.read_text(encoding="utf-8")))
        assert not left, f"{page.relative_to(built)}: unrendered {left}"
    assert f"version {pa.__version__}" in plain((built / "index.html").read_text(encoding="utf-8"))
    method = plain((built / "method.html").read_text(encoding="utf-8"))
    assert "only the active mode's estimate moves" in method.lower()  # the README section was included
    scenario = (built / "scenario.html").read_text(encoding="utf-8")
    assert "initial_estimate" in scenario  # the README's TOML block
    assert "torque_limit" in scenario
    reproduction = (built / "studies" / "reproduction.html").read_text(encoding="utf-8")
    assert "Reproduction of the thesis" in reproduction
    assert re.search(r'src="\.\./_images/fig_5_3\.png"', reproduction)
    assert (built / "_images" / "fig_5_3.png").stat().st_size > 1_000


@pytest.mark.slow
def test_reference_shows_every_public_name_with_its_docstring(built: Path) -> None:
    page = (built / "reference.html").read_text(encoding="utf-8")
    names = [name for name in pa.__all__ if name != "__version__"]
    found = sections(page, names)
    assert sorted(found) == sorted(names), "names of pa.__all__ missing from the reference"
    for name in ("Robot", "ModeBank", "Scenario", "RealtimeController", *names):
        doc = inspect.getdoc(getattr(pa, name))
        assert doc, f"pa.{name} has no docstring"
        assert plain(doc.splitlines()[0]) in plain(found[name]), f"pa.{name}: its docstring is not shown"
    assert 'id="piecewise_adaptive.__version__"' in page
    assert f"'{pa.__version__}'" in plain(page)


@pytest.mark.slow
def test_reference_shows_the_lazy_subpackages(built: Path) -> None:
    page = (built / "reference.html").read_text(encoding="utf-8")
    for module, function in (("piecewise_adaptive.plotting", "plot_result"), ("piecewise_adaptive.viz", "animate")):
        spec = importlib.util.find_spec(module)  # read, not imported: viz would import meshcat here
        assert spec is not None
        assert spec.origin is not None
        doc = ast.get_docstring(ast.parse(Path(spec.origin).read_text(encoding="utf-8")))
        assert doc
        assert f'id="module-{module}"' in page
        assert plain(doc.splitlines()[0]) in plain(page)
        assert f'id="{module}.{function}"' in page
