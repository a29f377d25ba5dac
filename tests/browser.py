"""The browser the tests drive, from the package's one lookup (``piecewise_adaptive.viz.browser``)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from piecewise_adaptive.viz.browser import ARGS, HOW, find

__all__ = ["ARGS", "require"]


def require() -> Path:
    """The browser for a test: skips it without one, except under CI, where that fails it."""
    found = find()
    if found is None:
        why = f"no Chromium or Chrome found; to run the browser tests, {HOW}"
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser tests: {why}")
        pytest.skip(why)
    return found
