"""The catalogue of bundled arms: every name resolves to files that exist."""

from __future__ import annotations

import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.model import bundled as _examples


@pytest.mark.parametrize("name", _examples.names())
def test_every_bundled_arm_has_its_files(name: str) -> None:
    entry = _examples.lookup(name)
    assert entry.urdf.is_file()
    assert entry.srdf is None or entry.srdf.is_file()


def test_unknown_arm_lists_the_valid_names() -> None:
    with pytest.raises(pa.UnknownNameError, match="'two_link', 'ur10'"):
        _examples.lookup("ur7")
    assert pa.Robot.examples() == _examples.names()
    assert {"two_link", "ur5", "panda"} <= set(_examples.names())
