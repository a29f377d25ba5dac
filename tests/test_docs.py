"""The documentation site builds without a warning, every internal link and image resolves, every public name is on
the reference page with its docstring, and the front page, a tutorial and the API page render in a real browser."""

from __future__ import annotations

import ast
import html
import importlib.util
import inspect
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from browser import ARGS, require

import piecewise_adaptive as pa

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "docs" / "site"
#: one page of each kind at least, and the pages other tests and the README link to
PAGES = ["index", "development", "tutorials/index", "tutorials/own-arm", "tutorials/log-to-bank",
         "tutorials/thesis-case", "howto/index", "howto/realtime-loop", "howto/save-bank", "explanation/index",
         "explanation/method", "explanation/architecture", "reference/index", "reference/api", "reference/scenario",
         "reference/cli", "reference/bank-format", "reference/errors", "auto_examples/index", "studies/index",
         *(f"studies/{s}" for s in ("reproduction", "comparison", "robustness", "realtime", "faults"))]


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


class Links(HTMLParser):
    """Every ``href`` and ``src`` of a page, and every ``id`` it defines."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for key, value in attrs:
            if value is None:
                continue
            if key in ("href", "src") and not (tag == "link" and key == "href" and value.startswith("http")):
                self.links.append(value)
            elif key in ("id", "name"):
                self.ids.add(value)


def parsed(page: Path) -> Links:
    links = Links()
    links.feed(page.read_text(encoding="utf-8"))
    return links


def broken_links(built: Path) -> list[str]:
    """Internal links of the built site whose file or anchor is missing, as "page -> link"."""
    pages = {page: parsed(page) for page in built.rglob("*.html")}
    broken = []
    for page, links in pages.items():
        for link in links.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:", "data:")):
                continue  # external: not this site's to check (the build machine has no network)
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            name = f"{page.relative_to(built)} -> {link}"
            if not target.is_file():
                broken.append(name)
            elif parts.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else parsed(target).ids
                if unquote(parts.fragment) not in ids:
                    broken.append(name)
    return broken


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("docs")
    build = subprocess.run(  # noqa: S603 (our own docs, with this interpreter's Sphinx)
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(out / "doctrees"), str(SITE), str(out / "html")],
        capture_output=True, text=True, timeout=900, check=False,
    )
    assert build.returncode == 0, f"sphinx-build failed:\n{build.stdout}\n{build.stderr}"
    assert build.stderr.strip() == "", build.stderr  # -W: a warning would have failed it, but be sure
    return out / "html"


@pytest.mark.slow
def test_the_site_builds_every_page(built: Path) -> None:
    for page in PAGES:
        assert (built / f"{page}.html").stat().st_size > 2_000, page
    for page in built.rglob("*.html"):  # a substitution MyST did not make shows as its literal source
        left = re.findall(r"\{\{[^{}]*\}\}", plain(page.read_text(encoding="utf-8")))
        assert not left, f"{page.relative_to(built)}: unrendered {left}"
    assert f"version {pa.__version__}" in plain((built / "index.html").read_text(encoding="utf-8"))
    method = plain((built / "explanation" / "method.html").read_text(encoding="utf-8"))
    assert "only the active" in method.lower()
    scenario = (built / "reference" / "scenario.html").read_text(encoding="utf-8")
    assert "initial_estimate" in scenario
    assert "torque_limit" in scenario
    reproduction = (built / "studies" / "reproduction.html").read_text(encoding="utf-8")
    assert "Reproduction of the thesis" in reproduction
    assert re.search(r'src="\.\./_images/fig_5_3\.png"', reproduction)
    assert (built / "_images" / "fig_5_3.png").stat().st_size > 1_000


@pytest.mark.slow
def test_every_internal_link_and_image_resolves(built: Path) -> None:
    assert broken_links(built) == []


def test_the_link_checker_finds_a_broken_link_and_a_missing_anchor(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "index.html").write_text('<p id="top"><a href="a/b.html#there">b</a> <a href="#top">up</a>'
                                         '<img src="_images/x.png"> <a href="https://example.org/">out</a></p>')
    (tmp_path / "a" / "b.html").write_text('<h1 id="there">b</h1><a href="../index.html#gone">back</a>')
    assert sorted(broken_links(tmp_path)) == ["a/b.html -> ../index.html#gone", "index.html -> _images/x.png"]


@pytest.mark.slow
def test_the_gallery_ran_every_example_and_shows_its_figures(built: Path) -> None:
    examples = sorted(p.stem for p in (ROOT / "examples").glob("*.py")
                      if not p.name.startswith("_") and p.name != "readme_pictures.py")
    assert examples
    for name in examples:
        page = (built / "auto_examples" / f"{name}.html").read_text(encoding="utf-8")
        assert re.search(r'<img[^>]+src="\.\./_images/sphx_glr_' + re.escape(name), page), f"{name}: no figure"


def api_pages(built: Path) -> str:
    """The API reference's pages, one after the other: the index and a page per part of the library."""
    pages = [built / "reference" / "api.html", *sorted((built / "reference" / "api").glob("*.html"))]
    return "\n".join(page.read_text(encoding="utf-8") for page in pages)


@pytest.mark.slow
def test_reference_shows_every_public_name_with_its_docstring(built: Path) -> None:
    page = api_pages(built)
    names = [name for name in pa.__all__ if name != "__version__"]
    found = sections(page, names)
    assert sorted(found) == sorted(names), "names of pa.__all__ missing from the reference"
    index = (built / "reference" / "api.html").read_text(encoding="utf-8")
    for name in names:  # the index's summary table links every name to its entry on its page
        assert re.search(rf'href="api/\w+\.html#piecewise_adaptive\.{re.escape(name)}"', index), name
    for name in ("Robot", "ModeBank", "Scenario", "RealtimeController", *names):
        doc = inspect.getdoc(getattr(pa, name))
        assert doc, f"pa.{name} has no docstring"
        assert plain(doc.splitlines()[0]) in plain(found[name]), f"pa.{name}: its docstring is not shown"
    assert 'id="piecewise_adaptive.__version__"' in index
    assert f"'{pa.__version__}'" in plain(index)


@pytest.mark.slow
def test_reference_shows_the_lazy_subpackages(built: Path) -> None:
    page = api_pages(built)
    for module, function in (("piecewise_adaptive.plotting", "plot_result"), ("piecewise_adaptive.viz", "animate")):
        spec = importlib.util.find_spec(module)  # read, not imported: viz would import meshcat here
        assert spec is not None
        assert spec.origin is not None
        doc = ast.get_docstring(ast.parse(Path(spec.origin).read_text(encoding="utf-8")))
        assert doc
        assert f'id="module-{module}"' in page
        assert plain(doc.splitlines()[0]) in plain(page)
        assert re.search(rf'id="{re.escape(module)}(\.\w+)*\.{function}"', page), f"{module}.{function}"


@pytest.mark.slow
def test_the_architecture_page_is_the_tree_as_it_is(built: Path) -> None:
    page = plain((built / "explanation" / "architecture.html").read_text(encoding="utf-8"))
    package = ROOT / "src" / "piecewise_adaptive"
    for path in package.rglob("*.py"):
        if path.name != "__init__.py" and "__pycache__" not in path.parts:
            module = ".".join(path.relative_to(package).with_suffix("").parts)
            assert f"{module}:" in page, module


@pytest.mark.slow
@pytest.mark.parametrize("page", ["index", "tutorials/own-arm", "explanation/method", "reference/api"])
def test_a_reader_sees_the_page_rendered(built: Path, page: str, tmp_path: Path) -> None:
    """In headless Chromium: the page's text has no unrendered markup, its code is highlighted, every image loaded,
    no script failed, and the sidebar's title holds on one line."""
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 (a dev dependency)

    chrome_path = require()
    with sync_playwright() as p:
        chrome = p.chromium.launch(executable_path=str(chrome_path), args=ARGS, headless=True)
        try:
            view = chrome.new_page(viewport={"width": 1280, "height": 900})
            errors: list[str] = []
            view.on("pageerror", lambda error: errors.append(str(error)))
            view.goto((built / f"{page}.html").as_uri(), wait_until="load")
            text = view.inner_text("article")
            assert "{{" not in text
            assert "```" not in text  # a fence MyST did not parse
            assert len(text) > 300
            images = view.evaluate("Array.from(document.images).map(i => [i.src, i.complete && i.naturalWidth > 0])")
            assert all(ok for _, ok in images), [src for src, ok in images if not ok]
            blocks = view.evaluate("document.querySelectorAll('article div.highlight pre').length")
            colored = view.evaluate(
                "new Set(Array.from(document.querySelectorAll('article div.highlight pre span'))"
                ".slice(0, 400).map(s => getComputedStyle(s).color)).size")
            if page in ("index", "tutorials/own-arm"):  # pages with code
                assert blocks > 0
                assert colored >= 3, "code blocks are not highlighted"  # keywords, names, strings, comments
            if page == "explanation/method":  # the maths, typeset by the MathJax the site carries (no network)
                view.wait_for_selector("mjx-container", timeout=30_000)
                assert "\\dot" not in view.inner_text("article"), "maths shown as its LaTeX source"
            brand = view.evaluate("(() => { const b = document.querySelector('.sidebar-brand-text');"
                                  " const s = getComputedStyle(b); return [b.getBoundingClientRect().height,"
                                  " parseFloat(s.lineHeight) || parseFloat(s.fontSize) * 1.5]; })()")
            assert brand[0] <= 1.5 * brand[1], f"the sidebar title wraps: {brand}"
            view.screenshot(path=str(tmp_path / "page.png"), full_page=False)
            assert (tmp_path / "page.png").stat().st_size > 10_000
            assert errors == []
        finally:
            chrome.close()
