"""Issue floors on the UR5 cycle at the recommended settings, robust modifications, relative gains."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import consistency
from piecewise_adaptive.robustness import drift_scenario, sweep_scenario


def _rms(result: pa.Result) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for v in result.visits():
        out.setdefault(v.mode, []).append(v.rms_error)
    return out


@pytest.fixture(scope="module")
def runs() -> dict[str, pa.Result]:
    return {law: sweep_scenario(law, 1.0, 80.0).run() for law in ("mode_bank", "adaptive", "slotine_li_bank")}


@pytest.mark.parametrize("law", ["mode_bank", "slotine_li_bank"])
def test_bank_fifth_visit_is_at_most_a_quarter_of_the_first(runs: dict[str, pa.Result], law: str) -> None:
    for mode, rms in _rms(runs[law]).items():
        assert len(rms) == 5
        assert rms[4] <= 0.25 * rms[0], (law, mode, rms)


def test_single_estimate_stays_above_the_bank_after_the_first_two_visits(runs: dict[str, pa.Result]) -> None:
    bank, single = runs["mode_bank"].visits(), runs["adaptive"].visits()
    for b, s in list(zip(bank, single, strict=True))[2:]:
        assert s.rms_error > b.rms_error, (b.mode, b.number)


@pytest.mark.parametrize("law", ["mode_bank", "adaptive", "slotine_li_bank"])
def test_every_logged_estimate_is_physically_consistent(runs: dict[str, pa.Result], law: str) -> None:
    result = runs[law]
    inertial = result.theta_hat[:, :, : 10 * 6]
    lowest = np.linalg.eigvalsh(consistency.pseudo_inertias(inertial.reshape(-1)))[:, 0]
    assert lowest.min() > 0.0
    assert len(result.t) > 10_000


def test_without_the_metric_the_same_gain_breaks_the_estimate() -> None:
    """At 10× the recommended Γ the plain diagonal law makes D̂ indefinite within a second; the metric does not."""
    sc = sweep_scenario("mode_bank", 10.0, 1.0)
    plain = sc.replace(controller=dataclasses.replace(sc.controller, consistency="none"))
    with pytest.raises(pa.SingularInertiaError, match="not positive definite"):
        plain.run()
    assert sc.run().t[-1] == pytest.approx(1.0)


def test_sigma_modification_keeps_a_long_run_bounded() -> None:
    result = drift_scenario(0.1).run()
    assert result.t[-1] == pytest.approx(1000.0)
    norms = np.linalg.norm(result.theta_hat, axis=2)
    assert np.all(norms.max(axis=0) <= 1.5 * norms[0])
    assert np.abs(result.error).max() < 0.5


def _controller(**changes: object) -> pa.BankLaw:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    ctrl = sc.replace(controller=dataclasses.replace(sc.controller, **changes)).build_controller()  # type: ignore[arg-type]
    assert isinstance(ctrl, pa.BankLaw)
    return ctrl


def test_sigma_leaks_towards_the_entry_estimate() -> None:
    ctrl = _controller(sigma=0.5, dead_zone=10.0)  # dead zone: the gradient is off, only the leakage acts
    z0 = ctrl.begin_segment(0)
    z = z0 * 1.1
    dz = ctrl.update(z, np.ones_like(z), error_norm=0.0)
    assert np.allclose(dz, -0.5 * (z - z0))


def test_dead_zone_stops_adaptation() -> None:
    ctrl = _controller(dead_zone=0.01)
    z = ctrl.begin_segment(0)
    g = np.ones_like(z)
    assert np.array_equal(ctrl.update(z, g, error_norm=0.005), np.zeros_like(z))
    assert np.abs(ctrl.update(z, g, error_norm=0.02)).max() > 0


def test_bounds_are_enforced_after_each_step() -> None:
    ctrl = _controller(bounds={"wrist_3_link.m": [0.1, 3.5]})
    z = ctrl.begin_segment(1)
    index = ctrl.robot.parameter_names().index("wrist_3_link.m")
    z[index] = 12.0
    ctrl.post_step(z)
    assert z[index] == 3.5


def test_inconsistent_step_is_reported_as_too_coarse() -> None:
    ctrl = _controller()
    z = ctrl.begin_segment(0)
    z[0] = -1.0  # a negative mass
    with pytest.raises(pa.errors.EstimateConsistencyError, match="too coarse"):
        ctrl.post_step(z)


def test_relative_gamma_scales_with_the_initial_estimate() -> None:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    sc = sc.replace(controller=dataclasses.replace(sc.controller, gamma="relative", gamma_scale=2.0,
                                                   gamma_floor=0.1, consistency="none"))
    gam = sc.gamma_matrix([sc.modes[0]])[0]
    theta = np.abs(sc.initial_estimate(sc.modes[0]))
    masses = np.arange(0, 60, 10)
    floor = 0.1 * theta[masses].max()
    assert np.allclose(gam[masses], 2.0 * np.maximum(theta[masses], floor) ** 2)
    assert np.all(gam[sc.robot.layout.armature] == 0.0)  # frozen


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"consistency": "cholesky"}, pa.UnknownNameError, "'logdet', 'none'"),
        ({"sigma": -1.0}, pa.ConfigError, "sigma"),
        ({"gamma": [1.0, 2.0]}, pa.ConfigError, "gamma"),
        ({"gamma": "absolute"}, pa.UnknownNameError, "relative"),
        ({"bounds": {"wrist_3_link.mass": [0, 1]}}, pa.UnknownNameError, "wrist_3_link.m"),
        ({"bounds": {"wrist_3_link.m": [2, 1]}}, pa.ConfigError, "lower <= upper"),
        ({"freeze": ["wrist_3_link.m"]}, pa.ConfigError, "logdet"),
        ({"estimate_scale": -1.0}, pa.ConfigError, "physically consistent"),
    ],
)
def test_bad_adaptation_settings(changes: dict[str, object], error: type[Exception], match: str) -> None:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    with pytest.raises(error, match=match):
        sc.replace(controller=dataclasses.replace(sc.controller, **changes)).build_controller()  # type: ignore[arg-type]
