"""The tutorials and how-to guides run as written: each page's ```python blocks, in order, in one namespace, in an
empty folder (a fragment that needs a real robot or a cluster is a ``{code-block}`` instead, and is not run)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import matplotlib as mpl
import pytest

SITE = Path(__file__).resolve().parents[1] / "docs" / "site"
PAGES = sorted(p for kind in ("tutorials", "howto") for p in (SITE / kind).glob("*.md") if p.name != "index.md")
FENCE = re.compile(r"^```python\n(.*?)^```\n", re.S | re.M)


def blocks(page: Path) -> list[str]:
    """The runnable Python blocks of a page, in order."""
    return FENCE.findall(page.read_text(encoding="utf-8"))


def test_the_fence_finder_takes_python_blocks_only() -> None:
    text = "a\n```python\nx = 1\n```\n```{code-block} python\n# fragment: a robot\n```\n```bash\nls\n```\n"
    assert FENCE.findall(text) == ["x = 1\n"]


def test_every_tutorial_and_guide_is_found() -> None:
    names = {p.relative_to(SITE).as_posix() for p in PAGES}
    assert {"tutorials/own-arm.md", "tutorials/log-to-bank.md", "howto/realtime-loop.md"} <= names
    assert sum(len(blocks(p)) for p in PAGES) >= len(PAGES)


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(SITE).as_posix() for p in PAGES])
def test_the_page_runs_as_written(page: Path, tmp_path: Path) -> None:
    mpl.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    here = Path.cwd()
    os.chdir(tmp_path)
    names: dict[str, object] = {"__name__": "__page__"}
    try:
        for number, code in enumerate(blocks(page), 1):
            exec(compile(code, f"{page.name}, block {number}", "exec"), names)  # noqa: S102 (our own pages)
    finally:
        os.chdir(here)
        plt.close("all")
