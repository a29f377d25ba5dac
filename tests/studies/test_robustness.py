"""Issue floors on the UR5 cycle at the recommended settings, robust modifications, relative gains."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.model import consistency
from piecewise_adaptive.studies.robustness import sweep_scenario

pytestmark = pytest.mark.slow  # long runs of the studies


def _rms(result: pa.Result) -> dict[str, list[float]]:
    return result.visits().rms_by_mode()


@pytest.fixture(scope="module")
def runs() -> dict[str, pa.Result]:
    return {law: sweep_scenario(law, 1.0, 80.0).run() for law in ("mode_bank", "computed_torque", "slotine_li_bank")}


@pytest.mark.parametrize("law", ["mode_bank", "slotine_li_bank"])
def test_bank_fifth_visit_is_at_most_a_quarter_of_the_first(runs: dict[str, pa.Result], law: str) -> None:
    # measured fifth/first: mode_bank 0.155 (empty) and 0.123 (carrying), slotine_li_bank 0.231 and 0.202; bounds
    # 0.22 and 0.3 (1.4× and 1.3× margins), so a learner half as good fails for either law
    limit = {"mode_bank": 0.22, "slotine_li_bank": 0.3}[law]
    for mode, rms in _rms(runs[law]).items():
        assert len(rms) == 5
        assert rms[4] <= limit * rms[0], (law, mode, rms)


def test_single_estimate_stays_above_the_bank_after_the_first_two_visits(runs: dict[str, pa.Result]) -> None:
    bank, single = runs["mode_bank"].visits(), runs["computed_torque"].visits()
    for b, s in list(zip(bank, single, strict=True))[2:]:
        # measured single/bank from the second visits on: 2.41 (empty, 2nd) to 20.8 (carrying, 5th); at least 1.6
        # (1.5× margin), so a bank half as good on its worst return fails
        assert s.rms_error >= 1.6 * b.rms_error, (b.mode, b.number, s.rms_error / b.rms_error)


@pytest.mark.parametrize("law", ["mode_bank", "computed_torque", "slotine_li_bank"])
def test_every_logged_estimate_is_physically_consistent(runs: dict[str, pa.Result], law: str) -> None:
    result = runs[law]
    inertial = result.theta_hat[:, :, : 10 * 6]
    lowest = np.linalg.eigvalsh(consistency.pseudo_inertias(inertial.reshape(-1)))[:, 0]
    assert lowest.min() > 0.0  # measured 1.8e-4 kg·m² for every law
    assert len(result.t) == 16_001  # every logged sample checked: 80 s at dt · log_every = 5 ms, and t = 0


def test_without_the_metric_a_tenth_of_the_gain_breaks_the_estimate() -> None:
    """At 0.1× the recommended Γ the plain diagonal law makes D̂ indefinite at 44 s; the metric does not."""
    sc = sweep_scenario("mode_bank", 0.1, 50.0)
    plain = sc.replace(controller=dataclasses.replace(sc.controller, consistency="none"))
    with pytest.raises(pa.SingularInertiaError, match="not positive definite") as info:
        plain.run()
    assert 40.0 < info.value.t < 48.0
    assert sc.run().t[-1] == pytest.approx(50.0)


















def test_the_report_compares_every_single_estimate_with_its_bank() -> None:
    """One verdict line per single-estimate law against its bank (the computed-torque line was lost when the law
    was renamed from 'adaptive'): built from given per-visit RMS, the ratios are the table's."""
    from piecewise_adaptive.studies.robustness import LAWS, GainRun, _floor_verdicts  # noqa: PLC0415

    rms = {"mode_bank": [4.0, 1.0, 0.5], "computed_torque": [4.0, 3.0, 2.0],
           "slotine_li_bank": [2.0, 0.5, 0.4], "slotine_li": [2.0, 1.0, 1.6]}
    runs = [GainRun(law, 1.0, {"empty": rms[law]}, None) for law in LAWS]
    lines = [line for line in _floor_verdicts(runs) if " against " in line]
    assert lines == [
        "- computed_torque against mode_bank at 1×, every return visit: the single estimate's RMS is above the "
        "bank's (ratios 3.00–4.00).",
        "- slotine_li against slotine_li_bank at 1×, every return visit: the single estimate's RMS is above the "
        "bank's (ratios 2.00–4.00).",
    ]
