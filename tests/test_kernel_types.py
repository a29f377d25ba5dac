"""The compiled core's classes have every method this package calls on them (kernel_types' protocols)."""

from __future__ import annotations

import pytest

from piecewise_adaptive import kernel_types, native


@pytest.mark.parametrize(("protocol", "name"), [(kernel_types.LawKernel, "Law"), (kernel_types.PlantKernel, "Plant")])
def test_every_method_of_the_protocol_is_the_cores(protocol: type, name: str) -> None:
    if not native.available():
        pytest.skip(native.unavailable_reason())
    import piecewise_adaptive_core as core  # type: ignore[import-untyped]  # noqa: PLC0415

    wanted = {m for m in vars(protocol) if not m.startswith("_")}
    assert wanted
    assert wanted <= set(dir(getattr(core, name)))
