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


#: the order of the reference's groups: what a user meets first (the arm, a scenario, the loop), then the rest
ROOMS = ("model", "scenario", "loop", "estimators", "result", "controllers", "simulation", "reference", "modes",
         "sweep", "validation", "identification", "errors")


def _order(module: str) -> tuple[int, bool, str]:
    parts = module.split(".")
    room = parts[1] if len(parts) > 1 else ""
    first = module in ("piecewise_adaptive.model.robot", "piecewise_adaptive.loop.realtime")  # the room's main class
    return (ROOMS.index(room) if room in ROOMS else len(ROOMS), not first, module)


def reference_rst() -> str:
    """A summary table of every name in ``pa.__all__``, then their autodoc directives, grouped by defining submodule
    (the arm, scenarios and the loop first)."""
    groups: dict[str, list[str]] = {}
    for name in pa.__all__:
        obj = getattr(pa, name)
        groups.setdefault(_home(obj), []).append(name)
    modules = sorted(groups, key=_order)
    summary = [".. rubric:: Every public name", "", ".. autosummary::", "   :nosignatures:", ""]
    summary += [f"   ~piecewise_adaptive.{name}" for module in modules for name in groups[module]
                if name != "__version__"]
    parts: list[str] = [*summary, ""]
    for module in modules:
        title = f"From ``{module}``"
        parts += [title, "-" * len(title), "", *(_directive(n, getattr(pa, n)) for n in groups[module]), ""]
    return "\n".join(parts)


def _fill_reference(app: Sphinx, docname: str, source: list[str]) -> None:
    if docname == REFERENCE_DOC:
        if PLACEHOLDER not in source[0]:
            raise RuntimeError(f"{REFERENCE_DOC}.md lost its placeholder {PLACEHOLDER!r}")
        source[0] = source[0].replace(PLACEHOLDER, "```{eval-rst}\n" + reference_rst() + "\n```")


def _always_reread_reference(
    app: Sphinx, env: BuildEnvironment, added: set[str], changed: set[str], removed: set[str]
) -> list[str]:
    return [REFERENCE_DOC]  # pa.__all__ may have changed without the page's source changing


def setup(app: Sphinx) -> dict[str, bool]:
    """Register the generated reference page."""
    app.connect("source-read", _fill_reference)
    app.connect("env-get-outdated", _always_reread_reference)
    return {"parallel_read_safe": True}
