"""Sphinx configuration of the documentation site: ``make docs`` builds it into docs/_build/html."""

from __future__ import annotations

import importlib.metadata
import inspect
import sys
from pathlib import Path

import sphinx.util.inspect
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment

import piecewise_adaptive as pa

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))  # this site's own directives

project = "piecewise_adaptive"
author = "the piecewise_adaptive developers"
copyright = "2026, the piecewise_adaptive developers"
release = importlib.metadata.version("piecewise_adaptive")
version = release

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "sphinx.ext.autosummary",
              "sphinx_gallery.gen_gallery",
              "architecture", "generated_reference", "bundled_arms",
              "sphinx-mathjax-offline"]  # MathJax 3 copied into the site: maths render offline too
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}  # .rst: the gallery's pages
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "sg_execution_times.rst",
                    "auto_examples/sg_execution_times.rst"]  # the gallery's timing tables, which pull scripts off CDNs
myst_heading_anchors = 3
# {{ release }} in a page is the installed version (MyST substitutes nothing without this)
myst_enable_extensions = ["substitution", "dollarmath", "amsmath", "colon_fence"]
myst_substitutions = {"release": release}
smartquotes = False  # the docstrings are full of code: keep their quotes and "..." as written

autodoc_typehints = "description"
autodoc_member_order = "bysource"
# Type hints as the sources write them: "ArrayLike", not numpy's ten-member union behind it.
autodoc_type_aliases = {"ArrayLike": "ArrayLike", "FloatArray": "FloatArray"}
# Sphinx 9.0 prints an alias inside a union as "TypeAliasForwardRef('ArrayLike') | None"; print its name.
sphinx.util.inspect.TypeAliasForwardRef.__repr__ = lambda self: self.name  # type: ignore[method-assign]
autodoc_default_options = {"members": True, "show-inheritance": True}

# furo: maintained, light and dark, a sidebar that holds the four kinds of pages and a page's own contents
html_theme = "furo"
html_title = "piecewise_adaptive"
html_static_path = ["_static"]
html_css_files = ["site.css"]
pygments_style = "friendly"
pygments_dark_style = "monokai"

# The gallery: every examples/*.py whose name does not start with "_" is run at build time, its figures kept;
# an example that raises fails the build. Outputs are cached by checksum in auto_examples/.
sphinx_gallery_conf = {
    "examples_dirs": "../../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/[^_][^/]*\.py$",
    "ignore_pattern": r"^_|^readme_pictures\.py$",  # matched against the bare file name: not listed, not run
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "matplotlib_animations": False,
    "remove_config_comments": True,
    "show_memory": False,
    "within_subsection_order": "FileNameSortKey",
    # as scikit-learn's gallery does: names of the package in an example's code link to the API reference
    "doc_module": ("piecewise_adaptive",),
    "reference_url": {"piecewise_adaptive": None},
}

# The page whose body is generated from ``piecewise_adaptive.__all__`` at every build.
REFERENCE_DOC = "reference/api"
PLACEHOLDER = "<!-- generated from piecewise_adaptive.__all__ by conf.py -->"


def _directive(name: str, obj: object) -> str:
    """The autodoc directive that documents ``pa.<name>``."""
    target = f"piecewise_adaptive.{name}"
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return f".. autoexception:: {target}\n"
    if inspect.isclass(obj):
        return f".. autoclass:: {target}\n"
    if callable(obj):
        return f".. autofunction:: {target}\n"
    return f".. py:data:: {target}\n   :value: {obj!r}\n\n   The installed distribution's version.\n"


def _home(obj: object) -> str:
    """The submodule that defines ``obj`` (where the reference groups it)."""
    module = getattr(obj, "__module__", None) if (inspect.isclass(obj) or callable(obj)) else None
    return module if isinstance(module, str) and module.startswith("piecewise_adaptive") else "piecewise_adaptive"


#: the page of the API reference each defining module's names go to (by the module's room; a top-level module by name)
API_PAGES = {"model": "model", "scenario": "scenario", "scenario_format": "scenario", "modes": "scenario",
             "loop": "loop", "estimators": "bank", "result": "result", "validation": "result",
             "controllers": "controllers", "simulation": "simulation", "reference": "references", "sweep": "sweep",
             "errors": "errors"}
#: the modules whose names open their page (the page's main class)
FIRST = ("piecewise_adaptive.model.robot", "piecewise_adaptive.loop.realtime", "piecewise_adaptive.scenario")
GENERATED = "<!-- generated: the names of pa.__all__ that live here, by conf.py -->"


def api_page(module: str) -> str:
    """The page (under reference/api/) that documents the names a module defines."""
    parts = module.split(".")
    page = API_PAGES.get(parts[1] if len(parts) > 1 else "")
    if page is None:
        raise RuntimeError(f"{module} defines a name of pa.__all__ but no API page takes it: add it to API_PAGES")
    return page


def api_groups() -> dict[str, dict[str, list[str]]]:
    """page -> defining module -> the names of ``pa.__all__`` it defines (``__version__`` aside), in page order."""
    pages: dict[str, dict[str, list[str]]] = {}
    for name in pa.__all__:
        if name != "__version__":
            module = _home(getattr(pa, name))
            pages.setdefault(api_page(module), {}).setdefault(module, []).append(name)
    return {page: dict(sorted(groups.items(), key=lambda kv: (kv[0] not in FIRST, kv[0])))
            for page, groups in pages.items()}


def summary_rst() -> str:
    """The table of every public name with its first line, linking to its entry, then the version."""
    lines = [".. rubric:: Every public name", "", ".. autosummary::", "   :nosignatures:", ""]
    order = list(dict.fromkeys(API_PAGES.values()))
    groups = api_groups()
    lines += [f"   ~piecewise_adaptive.{name}" for page in order for names in groups.get(page, {}).values()
              for name in names]
    return "\n".join([*lines, "", _directive("__version__", pa.__version__)])


def page_rst(page: str) -> str:
    """The autodoc directives of one API page, grouped by defining module."""
    parts: list[str] = []
    for module, names in api_groups().get(page, {}).items():
        title = f"From ``{module}``"
        parts += [title, "-" * len(title), "", *(_directive(n, getattr(pa, n)) for n in names), ""]
    return "\n".join(parts)


def _fill_reference(app: Sphinx, docname: str, source: list[str]) -> None:
    if docname == REFERENCE_DOC:
        if PLACEHOLDER not in source[0]:
            raise RuntimeError(f"{REFERENCE_DOC}.md lost its placeholder {PLACEHOLDER!r}")
        source[0] = source[0].replace(PLACEHOLDER, "```{eval-rst}\n" + summary_rst() + "\n```")
    elif docname.startswith(f"{REFERENCE_DOC}/") and GENERATED in source[0]:
        page = docname.rsplit("/", 1)[1]
        source[0] = source[0].replace(GENERATED, "```{eval-rst}\n" + page_rst(page) + "\n```")


def _always_reread_reference(
    app: Sphinx, env: BuildEnvironment, added: set[str], changed: set[str], removed: set[str]
) -> list[str]:
    # pa.__all__ may have changed without the pages' sources changing
    return [REFERENCE_DOC, *(f"{REFERENCE_DOC}/{page}" for page in set(API_PAGES.values()))]


def setup(app: Sphinx) -> dict[str, bool]:
    """Register the generated reference page."""
    app.connect("source-read", _fill_reference)
    app.connect("env-get-outdated", _always_reread_reference)
    return {"parallel_read_safe": True}
